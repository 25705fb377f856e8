//! The CFD-DEM coupling end to end on a small case: drag and buoyancy act on the elements
//! and the fluid carries the reaction.

use fluidbed_sim::case_file::parse_case;
use fluidbed_sim::run::Simulation;

const CASE: &str = "[pipe]\nlength_m = 0.12\n[particles]\nshape = \"duo\"\ncount = 6\ninsert_z_min_m = 0.08\n[cfd]\ncells_across = 7\n[time]\nsettle_s = 1.0\nend_s = 1.0\n";

fn fastest_fall_after(fluid: bool, t_s: f64) -> f64 {
    let set = vec![format!("fluid.enabled={fluid}")];
    let case = parse_case(CASE, "coupled.toml", &set).unwrap();
    let mut sim = Simulation::new(&case, 1).unwrap();
    sim.advance((t_s / case.time.dem_dt_s) as u64);
    sim.dem
        .bodies
        .vel
        .iter()
        .map(|v| -v.z)
        .fold(f64::MIN, f64::max)
}

#[test]
fn elements_fall_through_still_water_at_their_settling_speed() {
    // After 0.1 s, dry duos fall at g t ≈ 0.98 m/s; in still water the Di Felice drag and
    // buoyancy hold them near the terminal speed of an isolated duo (Dallavalle: ≈ 0.4 m/s
    // for a sphere, less in the pipe), far below free fall. Bounds: dry > 0.9 m/s, wet < 0.6.
    let dry = fastest_fall_after(false, 0.1);
    let wet = fastest_fall_after(true, 0.1);
    assert!(dry > 0.9, "dry {dry}");
    assert!(wet < 0.6 && wet > 0.1, "in water {wet}");
    println!("fastest fall after 0.1 s: dry {dry:.3} m/s, in still water {wet:.3} m/s");
}

#[test]
fn the_fluid_feels_the_falling_elements() {
    // Falling elements push the still water down: a pressure excess at the bottom (Δp > 0),
    // bounded by their buoyant weight per cross-section.
    let case = parse_case(CASE, "coupled.toml", &[]).unwrap();
    let mut sim = Simulation::new(&case, 1).unwrap();
    sim.advance(60_000);
    let dp = sim.pressure_drop_pa().unwrap();
    let w = 12.0 * (2760.0 - 1000.0) * 9.81 * case.sphere_volume() / case.pipe_area();
    assert!(
        dp > 0.0 && dp < 1.5 * w,
        "Δp = {dp} Pa, buoyant weight {w} Pa"
    );
}

#[test]
fn the_fluid_step_on_its_own_thread_gives_the_same_bits() {
    // With 2 threads the fluid step runs beside the DEM (which keeps 1): the DEM reads only
    // forces taken before the step, so positions, velocities and the pressure must equal the
    // one-thread run's exactly, also across an advance that ends between two exchanges.
    let case = parse_case(CASE, "coupled.toml", &[]).unwrap();
    let runs: Vec<Simulation> = [1, 2]
        .into_iter()
        .map(|threads| {
            let mut sim = Simulation::new(&case, threads).unwrap();
            sim.advance(7_230);
            sim.advance(12_770);
            sim
        })
        .collect();
    let (one, two) = (&runs[0], &runs[1]);
    assert_eq!(one.dem.spheres.pos, two.dem.spheres.pos);
    assert_eq!(one.dem.bodies.vel, two.dem.bodies.vel);
    let (f1, f2) = (one.fluid.as_ref().unwrap(), two.fluid.as_ref().unwrap());
    assert_eq!(f1.flow.p, f2.flow.p);
    assert_eq!(f1.flow.w, f2.flow.w);
}

/// Downward speed of a lone sphere released at rest in still water after `t_s`, with added-mass
/// coefficient `c_add`.
fn lone_sphere_speed_after(c_add: f64, t_s: f64) -> f64 {
    let set = vec![
        "particles.shape=\"sphere\"".to_string(),
        "particles.count=1".to_string(),
        "particles.insert_z_min_m=0.06".to_string(),
        "particles.insert_z_max_m=0.07".to_string(),
        format!("fluid.added_mass_coefficient={c_add}"),
    ];
    let case = parse_case(CASE, "lone.toml", &set).unwrap();
    let mut sim = Simulation::new(&case, 1).unwrap();
    sim.advance((t_s / case.time.dem_dt_s).round() as u64);
    -sim.dem.bodies.vel[0].z
}

#[test]
fn added_mass_slows_the_start_of_a_released_sphere() {
    // Released at rest, drag ≈ 0 for the first 2 ms (v ≈ 1 cm/s: drag / buoyant weight
    // ≈ 2e-3), so a = g (ρ_p − ρ_f) / (ρ_p + C ρ_f): 5.30 m/s² with C = 0.5, 6.25 without.
    // Tolerance 2 %.
    let (rho_p, rho_f, g, t) = (2760.0, 1000.0, 9.81, 2e-3);
    for c_add in [0.0, 0.5] {
        let a = lone_sphere_speed_after(c_add, t) / t;
        let want = g * (rho_p - rho_f) / (rho_p + c_add * rho_f);
        println!("C = {c_add}: a = {a:.3} m/s², theory {want:.3}");
        assert!(
            (a / want - 1.0).abs() < 0.02,
            "C = {c_add}: a = {a}, want {want}"
        );
    }
}

#[test]
fn a_lone_sphere_settles_at_the_drag_curve_terminal_velocity() {
    // One 4.8 mm Al sphere falling through still water in a wide (60 mm, d/D = 0.08) tube:
    // Dallavalle's drag curve gives u_t ≈ 0.454 m/s (Re ≈ 2200; the paper quotes Re_t ≈ 2269).
    // Tolerance 10 % (issue 3). Unresolved CFD-DEM wants cells of a few diameters: here 10 mm
    // (2 d), where the sphere's own volume leaves ε ≈ 0.94 in its cell and Di Felice's
    // ε^(2−χ) adds ≈ 10 % drag (u_t ≈ 4 % low). On 6 mm cells the sphere covers two cells
    // and sees ε = 0.87: 0.396 m/s (−13 %); on cells smaller than the sphere the big-particle
    // spreading gives ε ≈ 1 − 1/spread_porosity (0.8 at the default 5) — the method's lone-particle limit.
    let case_text = "[pipe]\ndiameter_m = 0.06\nlength_m = 0.4\n[particles]\nshape = \"sphere\"\ncount = 1\ninsert_z_min_m = 0.35\ninsert_z_max_m = 0.37\n[cfd]\ncells_across = 6\n[time]\nsettle_s = 2.0\nend_s = 2.0\n";
    // Both ways of reading the fluid (the spread cells' mean, the centre cell) must give it.
    for sampling in ["spread", "centre"] {
        let set = [format!("cfd.fluid_sampling={sampling}")];
        let case = parse_case(case_text, "terminal.toml", &set).unwrap();
        let mut sim = Simulation::new(&case, 1).unwrap();
        let chunk = (0.01 / case.time.dem_dt_s).round() as u64;
        let mut speeds = Vec::new();
        while sim.dem.time_s < 0.6 && sim.dem.bodies.pos[0].z > 0.03 {
            sim.advance(chunk);
            speeds.push(-sim.dem.bodies.vel[0].z);
        }
        // Mean over the last 0.1 s (the speed has levelled off after ≈ 4 relaxation times).
        let last = &speeds[speeds.len().saturating_sub(10)..];
        let u_t = last.iter().sum::<f64>() / last.len() as f64;
        let spread = last.iter().fold(0.0_f64, |m, v| m.max((v - u_t).abs()));
        println!(
            "{sampling}: terminal velocity {u_t:.4} m/s (± {spread:.4} over the last 0.1 s) after {:.2} s, drag curve 0.454",
            sim.dem.time_s
        );
        let fl = sim.fluid.as_ref().unwrap();
        let cells = fl.void_fraction.cells_of(0);
        let eps_seen = cells
            .iter()
            .map(|&c| fl.void_fraction.eps[c as usize])
            .sum::<f64>()
            / cells.len() as f64;
        println!("void fraction seen by the sphere: {eps_seen:.3}");
        assert!(
            (u_t / 0.454 - 1.0).abs() < 0.10,
            "{sampling}: u_t = {u_t} m/s"
        );
        assert!(spread < 0.02 * u_t, "still accelerating: {speeds:?}");
    }
}

/// Time means over `samples` intervals of `every` DEM steps of Δp A (at the interval's end),
/// the walls' axial force on the spheres (cylinder + distributor + top, mean over every
/// step) and the buoyant weight (N).
fn momentum_balance(sim: &mut Simulation, samples: usize, every: u64) -> (f64, f64, f64) {
    let case = sim.case.clone();
    let (mut dp_a, mut walls) = (0.0, 0.0);
    for _ in 0..samples {
        sim.dem.reset_wall_force_mean();
        sim.advance(every);
        dp_a += sim.pressure_drop_pa().unwrap() * case.pipe_area();
        walls += sim
            .dem
            .mean_wall_forces_n()
            .iter()
            .map(|f| f.z)
            .sum::<f64>();
    }
    let n = samples as f64;
    (
        dp_a / n,
        walls / n,
        case.buoyant_weight_pa() * case.pipe_area(),
    )
}

/// The bed of 20 duos on the coupled test's grid (7 cells across, 0.12 m), the inlet ramped
/// to `u_m_s` over 0.1 s after 0.5 s of settling; (Δp A + F_walls,z) / W over 0.8–1.4 s.
fn bed_momentum_ratio(u_m_s: f64) -> f64 {
    let set = [
        format!("fluid.superficial_velocity_m_s={u_m_s}"),
        "fluid.ramp_s=0.1".into(),
        "time.settle_s=0.5".into(),
        "time.end_s=1.4".into(),
        "particles.count=20".into(),
        "particles.insert_z_min_m=0.01".into(),
    ];
    let case = parse_case(CASE, "coupled.toml", &set).unwrap();
    let mut sim = Simulation::new(&case, 1).unwrap();
    sim.advance((0.8 / case.time.dem_dt_s).round() as u64);
    let (dp_a, walls, w) = momentum_balance(&mut sim, 600, 1000);
    println!(
        "U = {u_m_s} m/s: Δp A = {dp_a:.5} N, walls on spheres {walls:.5} N, buoyant weight {w:.5} N: Δp A / W = {:.4}, (Δp A + walls) / W = {:.4}",
        dp_a / w,
        (dp_a + walls) / w
    );
    assert!(
        dp_a > 0.2 * w,
        "the flow carries part of the bed: Δp A = {dp_a} N"
    );
    (dp_a + walls) / w
}

#[test]
fn pressure_drop_and_wall_forces_carry_the_buoyant_weight() {
    // Momentum of the whole bed: Δp A + F_walls,z = buoyant weight (Set II: the pressure
    // gradient acts on both phases, the drag is internal). Δp is the pressure force on the
    // grid's 37 cells per layer over πR² (they cover 0.961 πR²; without that scaling the
    // fluidized ratio read 4 % higher). Measured over 0.6 s: at rest on the distributor with
    // water flowing through it at half U_if, 0.976 (tolerance 5 %); fluidized at 0.2 m/s,
    // 1.057 (tolerance 10 %; a chaotic bed: the thread count or a rounding change moves it
    // by ± 0.03). The fluidized budget, each as a fraction of W, time means over the same
    // window (a probe of every term, 2026-12-15): the fluid's wall shear +0.035 (the model's
    // empty pipe with its plug inlet: 0.029), the net axial momentum flux out of the pipe
    // +0.035 (empty pipe: 0.002), the spheres' added-mass and viscous forces, not returned to
    // the fluid as in CFDEM, +0.020, the non-conservative ε ∂w/∂t +0.007, the bottom half
    // cell below the first axial unknown (its drag and its solid's pressure force never
    // reach the fluid) −0.037, the bed slowing down −0.011. Drag and pressure force close
    // to 1e-4 W face by face above that half cell. With the interstitial (non-conservative)
    // advection the fluidized ratio was ≈ 1.24.
    for (u, tol) in [(0.06, 0.05), (0.2, 0.10)] {
        let r = bed_momentum_ratio(u);
        assert!(
            (r - 1.0).abs() < tol,
            "U = {u} m/s: (Δp A + walls) / W = {r}, expected 1 ± {tol}"
        );
    }
}
