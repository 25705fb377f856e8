use fluidbed_sim::bed::measure_bed;
use fluidbed_sim::case::Shape;
use fluidbed_sim::dem::clump::ClumpTemplate;
use fluidbed_sim::dem::insert::{insert_random, InsertRegion};
use fluidbed_sim::dem::{DemParams, DemState};
use nalgebra::Vector3;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    if std::env::var("FTZ").is_ok() {
        #[allow(deprecated)]
        unsafe {
            use std::arch::x86_64::*;
            _mm_setcsr(_mm_getcsr() | 0x8040);
        }
    }
    let shape = match args[1].as_str() {
        "duo" => Shape::Duo,
        "trio" => Shape::Trio,
        _ => Shape::Sphere,
    };
    let n: usize = args[2].parse().unwrap();
    let threads: usize = args[3].parse().unwrap();
    let zmax: f64 = args[4].parse().unwrap();
    let water = std::env::var("WATER").is_ok();
    let mut p = DemParams::default();
    if let Ok(m) = std::env::var("MUPW") {
        p.pw.friction = m.parse().unwrap();
    }
    p.threads = threads;
    let mut s = DemState::new(p);
    let tpl = ClumpTemplate::new(shape, 4.8e-3, 2760.0, 0.0);
    s.add_template(tpl.clone());
    let reg = InsertRegion {
        pipe_radius_m: 0.0127,
        z_min_m: 0.005,
        z_max_m: zmax,
        pipe_length_m: 0.55,
    };
    for pl in insert_random(&tpl, n, &reg, 1).unwrap() {
        s.add_body(
            0,
            pl.pos,
            pl.quat,
            Vector3::new(0.0, 0.0, -0.5),
            Vector3::zeros(),
        );
    }
    s.refresh();
    {
        let t0 = Instant::now();
        let area = std::f64::consts::PI * 0.0127f64.powi(2);
        let loops: usize = args.get(5).map_or(6, |a| a.parse().unwrap());
        for k in 0..loops {
            let t1 = Instant::now();
            for _ in 0..50_000 {
                if water {
                    let vol = std::f64::consts::PI * 4.8e-3f64.powi(3) / 6.0;
                    for k in 0..s.sphere_count() {
                        let f = fluidbed_sim::drag::di_felice_force(
                            &Vector3::zeros(),
                            &s.spheres.vel[k],
                            1.0,
                            4.8e-3,
                            1000.0,
                            1e-3,
                        );
                        s.spheres.ext_force[k] = f + Vector3::new(0.0, 0.0, 1000.0 * 9.81 * vol);
                    }
                }
                s.step();
            }
            let m = measure_bed(&s.spheres.pos, &s.spheres.radius, area, 0.55);
            println!(
                "t={:.2} KE={:.3e} H={:.4} phi={:.3} bulk={:.3} us/step={:.2} builds={} pairs={}",
                s.time_s,
                s.kinetic_energy(),
                m.height_m,
                m.packing_fraction,
                m.bulk_fraction,
                t1.elapsed().as_secs_f64() / 50_000.0 * 1e6,
                s.neighbors.builds,
                s.neighbors.len()
            );
            let _ = k;
        }
        println!("total {:.1} s", t0.elapsed().as_secs_f64());
    }
}
