//! Where the fluid holds a bed: from a run's checkpoint, the fluid force on the spheres over
//! their weight by layer from the bed top (total, −V∇p and drag; buoyancy is in the total),
//! and the fluid by grid layer (void fraction and superficial velocity in the core and in the
//! ring of cells within half a diameter of the wall, pressure gradient).
//!
//! ```text
//! cargo run --release -p fluidbed-sim --example force_profile -- RUN
//! ```

use fluidbed_sim::checkpoint::load;
use fluidbed_sim::run::Simulation;
use std::path::Path;

fn main() {
    let Some(dir) = std::env::args().nth(1) else {
        eprintln!("usage: force_profile RUN");
        std::process::exit(2);
    };
    let sim = match load(Path::new(&dir)) {
        Ok(Some(ck)) => ck.sim,
        Ok(None) => {
            eprintln!("{dir}: no checkpoint yet");
            std::process::exit(2);
        }
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    if sim.fluid.is_none() {
        eprintln!("{dir}: the run has no fluid");
        std::process::exit(2);
    }
    spheres_by_layer(&sim);
    fluid_by_layer(&sim);
}

/// Layers one diameter thick from the highest sphere down: mean fluid force over m g (total,
/// −V∇p, drag), the spread ε the spheres read, and the total of the wall spheres alone.
fn spheres_by_layer(sim: &Simulation) {
    let (s, fl) = (&sim.dem.spheres, sim.fluid.as_ref().expect("checked"));
    let (rho_p, rho_f, g) = (sim.case.particles.density, sim.case.fluid.density, 9.81);
    let r_pipe = 0.5 * sim.case.pipe.diameter_m;
    let top = s.pos.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    // Per layer: count, total, −V∇p, drag, ε read, wall count, wall total.
    let mut layers: Vec<[f64; 7]> = Vec::new();
    for k in 0..s.pos.len() {
        let (p, d) = (s.pos[k], 2.0 * s.radius[k]);
        let vol = std::f64::consts::PI / 6.0 * d * d * d;
        let weight = rho_p * vol * g;
        let cells = fl.void_fraction.cells_of(k);
        let n = cells.len().max(1) as f64;
        let mean = |f: &dyn Fn(usize) -> f64| cells.iter().map(|&c| f(c as usize)).sum::<f64>() / n;
        let total = s.ext_force[k].z / weight;
        let pgf = -mean(&|c| fl.flow.pressure_gradient(c)[2]) * rho_f * vol / weight;
        let drag = total - pgf - rho_f / rho_p;
        let eps = mean(&|c| fl.void_fraction.eps[c]);
        let i = ((top - p.z) / d).floor().max(0.0) as usize;
        if layers.len() <= i {
            layers.resize(i + 1, [0.0; 7]);
        }
        let wall = r_pipe - p.x.hypot(p.y) < 0.6 * d;
        let l = &mut layers[i];
        for (acc, v) in l.iter_mut().zip([1.0, total, pgf, drag, eps]) {
            *acc += v;
        }
        if wall {
            l[5] += 1.0;
            l[6] += total;
        }
    }
    println!(
        "t = {:.3} s; spheres by layer of d from the top: count, fluid force / m g (total, −V∇p, drag), ε read, wall spheres' total",
        sim.dem.time_s
    );
    for (i, l) in layers.iter().enumerate().filter(|(_, l)| l[0] > 0.0) {
        let n = l[0];
        println!(
            "{i:3}: n {n:3} total {:.3} −V∇p {:.3} drag {:.3} ε {:.3} wall {:.3}",
            l[1] / n,
            l[2] / n,
            l[3] / n,
            l[4] / n,
            l[6] / l[5].max(1.0)
        );
    }
}

/// Every second grid layer from just above the bed down: ε and superficial velocity ε w in
/// the core and in the wall ring, and the layer-mean pressure gradient.
fn fluid_by_layer(sim: &Simulation) {
    let (s, fl) = (&sim.dem.spheres, sim.fluid.as_ref().expect("checked"));
    let grid = &fl.flow.grid;
    let d = 2.0 * s.radius.first().copied().unwrap_or(0.0024);
    let top = s.pos.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    let layer_p = |k: usize| {
        fl.flow.p[k * grid.per_layer..(k + 1) * grid.per_layer]
            .iter()
            .sum::<f64>()
            / grid.per_layer as f64
    };
    println!(
        "fluid by layer (cells {:.2} mm): ε core / wall ring, superficial w core / ring (m/s), −dp/dz (Pa/m)",
        grid.dx_m * 1e3
    );
    let k_top = ((top / grid.dx_m) as usize + 3).min(grid.nz - 1);
    for k in (1..k_top).rev().step_by(2) {
        // [ε, ε w, count] for the core and the ring.
        let mut acc = [[0.0; 3]; 2];
        for c in k * grid.per_layer..(k + 1) * grid.per_layer {
            let [x, y, _] = grid.centre(c);
            let eps = fl.void_fraction.eps[c];
            let ring = usize::from(x.hypot(y) > grid.radius_m - 0.5 * d);
            let a = &mut acc[ring];
            a[0] += eps;
            a[1] += eps * fl.flow.cell_velocity(c)[2];
            a[2] += 1.0;
        }
        let grad = (layer_p(k - 1) - layer_p(k + 1)) * sim.case.fluid.density / (2.0 * grid.dx_m);
        let m = |a: [f64; 3], i: usize| a[i] / a[2].max(1.0);
        println!(
            "z {:6.1} mm: ε {:.3} / {:.3}  w {:.3} / {:.3}  −dp/dz {grad:6.0}",
            (k as f64 + 0.5) * grid.dx_m * 1e3,
            m(acc[0], 0),
            m(acc[1], 0),
            m(acc[0], 1),
            m(acc[1], 1)
        );
    }
}
