//! Single-phase laminar pipe flow against Hagen–Poiseuille (Re = U D / ν = 100).

use fluidbed_sim::cfd::flow::{Flow, FlowParams};
use fluidbed_sim::cfd::grid::PipeGrid;

#[test]
fn developed_laminar_flow_is_hagen_poiseuille() {
    // 25.4 mm pipe, 0.25 m long (entrance length ≈ 0.05 Re D = 0.13 m), 13 cells across as
    // the paper-size grid; uniform inlet U = 0.1 m/s, ν = U D / 100, run 1.6 s (steady).
    let (d, len, u) = (0.0254, 0.25, 0.1);
    let nu = u * d / 100.0;
    let grid = PipeGrid::new(d, len, 13);
    let dx = grid.dx_m;
    let dt = 0.2 * dx * dx / nu * 0.1 / 0.6; // explicit diffusion limit with θ_min = 0.1
    let mut f = Flow::new(
        grid,
        FlowParams {
            density: 1000.0,
            nu_m2_s: nu,
            dt_s: dt,
            pressure_tolerance: 1e-8,
            theta_min: 0.1,
        },
    );
    f.set_inlet_mean_velocity(u);
    while f.time_s() < 1.6 {
        f.step();
    }
    let g = &f.grid;
    let mid = 6; // the axis passes through the centre of cell column (6, 6)
    let k = (0.8 * len / dx) as i64;
    let c = g.fluid_index(mid, mid, k).unwrap();
    let c_up = g.fluid_index(mid, mid, k - 20).unwrap();
    // Centreline velocity within 3 % of 2U.
    let ratio = f.w[c] / (2.0 * u);
    assert!((ratio - 1.0).abs() < 0.03, "w_c / 2U = {ratio}");
    // Pressure gradient within 3 % of 32 μ U / D² (p is kinematic: × ρ).
    let grad = (f.p[c_up] - f.p[c]) / (20.0 * dx) * 1000.0;
    let hp = 32.0 * nu * 1000.0 * u / (d * d);
    assert!(
        (grad / hp - 1.0).abs() < 0.03,
        "dp/dz / (32 μ U / D²) = {}",
        grad / hp
    );
    // Mass: the flow rate through the true cross-section is U π R² in every layer (1e-6).
    let q = std::f64::consts::PI * 0.25 * d * d * u;
    for k in 0..f.grid.nz {
        assert!((f.flow_rate(k) / q - 1.0).abs() < 1e-6, "layer {k}");
    }
    println!("w_c/2U = {ratio:.4}, dp/dz / HP = {:.4}", grad / hp);
}
