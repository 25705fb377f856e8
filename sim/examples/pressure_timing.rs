//! ms per pressure solve on the paper pipe (17 cells across, 0.55 m) with face coefficients
//! varying as ε a does in a bed, and a hash of the answer — to check that an optimisation of
//! the solver leaves its results bit-for-bit the same.
//!
//! `cargo run --release -p fluidbed-sim --example pressure_timing -- [SOLVES] [TOLERANCE]`

use fluidbed_sim::cfd::grid::PipeGrid;
use fluidbed_sim::cfd::pressure::PressureOperator;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let solves: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(50);
    let tol: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1e-6);
    let grid = PipeGrid::new(0.0254, 0.55, 17);
    let n = grid.len();
    // Deterministic pseudo-random coefficients in [0.3, 1] and right-hand sides in [−1, 1].
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let d: Vec<f64> = (0..3 * n).map(|_| 0.3 + 0.7 * next()).collect();
    let op = PressureOperator::new(&grid, |c, axis| d[3 * c + axis]);
    let rhs: Vec<Vec<f64>> = (0..4)
        .map(|_| (0..n).map(|_| 2.0 * next() - 1.0).collect())
        .collect();
    let mut p = vec![0.0; n];
    let (mut iterations, mut hash) = (0usize, 0xcbf2_9ce4_8422_2325_u64);
    let t = Instant::now();
    for s in 0..solves {
        p.iter_mut().for_each(|x| *x = 0.0);
        let st = op.solve(&rhs[s % rhs.len()], &mut p, tol, 5000);
        iterations += st.iterations;
        for x in &p {
            hash = hash.wrapping_mul(0x0100_0000_01b3) ^ x.to_bits();
        }
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / solves as f64;
    println!(
        "{n} cells: {ms:.3} ms per solve, {:.1} iterations, {:.3} ms per iteration, hash {hash:016x}",
        iterations as f64 / solves as f64,
        ms * solves as f64 / iterations as f64
    );
}
