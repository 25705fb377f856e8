//! µs per DEM step on a settled bed of the LIGGGHTS benchmarks, with a hash of every sphere's
//! position and velocity — to check that an optimisation leaves the results bit-for-bit the
//! same. The settled bed is computed once and kept in the temporary directory.
//!
//! `cargo run --release -p fluidbed-sim --example dem_timing -- spheres|duos [THREADS] [STEPS]`
//! (with `DEM_PHASES=1` in the environment, also the time of each phase of the step)

use fluidbed_sim::bench::dem::SettleBench;
use fluidbed_sim::dem::DemState;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("spheres");
    let threads: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let steps: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let path = std::env::temp_dir().join(format!("fluidbed_settled_{which}.bin"));
    let mut dem: DemState = match std::fs::read(&path) {
        Ok(bytes) => bincode::deserialize(&bytes).expect("decode the saved settled bed"),
        Err(_) => {
            let bench = if which == "duos" {
                SettleBench::duos300()
            } else {
                SettleBench::spheres600()
            };
            let mut d = bench.initial_state();
            for _ in 0..bench.settle_steps {
                d.step();
            }
            std::fs::write(&path, bincode::serialize(&d).expect("encode")).expect("save");
            d
        }
    };
    dem.set_threads(threads);
    for _ in 0..1000 {
        dem.step();
    }
    // DEM_PHASES=1: time each phase of the step too (a clock read per phase).
    let phases = std::env::var_os("DEM_PHASES").is_some();
    dem.time_phases(phases);
    let t = Instant::now();
    dem.run_steps(steps);
    let us = t.elapsed().as_secs_f64() * 1e6 / steps as f64;
    let mut hash: u64 = 0;
    for (p, v) in dem.spheres.pos.iter().zip(&dem.spheres.vel) {
        for x in p.iter().chain(v.iter()) {
            hash = hash.rotate_left(5) ^ x.to_bits();
        }
    }
    println!("{which}, {threads} thread(s): {us:.2} µs/step, state hash {hash:016x}");
    if let Some(t) = dem.step_times.as_ref() {
        println!("  {}", t.summary());
    }
}
