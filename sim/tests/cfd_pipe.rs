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
    // Developed flow: the viscous force per volume ρ ν ∇²w that `viscForce` gives a sphere
    // balances the pressure gradient, so its layer mean equals ∂p/∂z (3 %, the staircase).
    let (_, lap) = f.advection_and_laplacian(&f.cell_velocities());
    let layer = (k as usize) * g.per_layer..(k as usize + 1) * g.per_layer;
    let visc = layer.map(|c| nu * lap[c][2]).sum::<f64>() / g.per_layer as f64 * 1000.0;
    assert!(
        (-visc / grad - 1.0).abs() < 0.03,
        "layer mean ρν∇²w = {visc} Pa/m, −dp/dz = {grad} Pa/m"
    );
    println!(
        "w_c/2U = {ratio:.4}, dp/dz / HP = {:.4}, viscous force / pressure force = {:.4}",
        grad / hp,
        -visc / grad
    );
}

#[test]
fn porous_plug_pressure_drop_follows_the_drag_balance() {
    // A plug of ε = 0.5 and drag coefficient K = 40 1/s over z ∈ [0.03, 0.11] m, fixed
    // particles (u_s = 0), superficial U = 0.05 m/s. Set II momentum in the plug at steady
    // state: 0 = −∇p/ρ − K u/ε with interstitial u = U/ε, so Δp = ρ K U L / ε² (tolerance 3 %;
    // viscous wall friction over the plug is < 1 % of it here).
    let (d, len, u) = (0.0254, 0.16, 0.05);
    let grid = PipeGrid::new(d, len, 9);
    let dx = grid.dx_m;
    let mut f = Flow::new(
        grid,
        FlowParams {
            density: 1000.0,
            nu_m2_s: 1e-6,
            dt_s: 2e-3,
            pressure_tolerance: 1e-9,
            theta_min: 0.1,
        },
    );
    f.set_inlet_mean_velocity(u);
    let (k_drag, eps_plug) = (40.0, 0.5);
    let n = f.grid.len();
    let in_plug = |c: usize| {
        let z = f.grid.centre(c)[2];
        (0.03..0.11).contains(&z)
    };
    let eps: Vec<f64> = (0..n)
        .map(|c| if in_plug(c) { eps_plug } else { 1.0 })
        .collect();
    let ksl: Vec<f64> = (0..n)
        .map(|c| if in_plug(c) { k_drag } else { 0.0 })
        .collect();
    f.set_particles(eps, ksl, vec![[0.0; 3]; n]);
    while f.time_s() < 1.0 {
        f.step();
    }
    // ∇·(ε u) = 0 to the solver tolerance in every cell.
    let max_div = (0..n).map(|c| f.divergence(c).abs()).fold(0.0, f64::max);
    assert!(max_div * dx < 1e-9 * u, "{max_div}");
    let g = &f.grid;
    let cell = |z: f64| g.fluid_index(4, 4, (z / dx) as i64).unwrap();
    let plug_len = (0..g.nz)
        .filter(|&k| (0.03..0.11).contains(&((k as f64 + 0.5) * dx)))
        .count() as f64
        * dx;
    let dp = (f.p[cell(0.02)] - f.p[cell(0.125)]) * 1000.0;
    // The inlet velocity is set for the true circle; the cells carry U π R² / A_cells.
    let u_cells = f.w_inlet;
    let expect = 1000.0 * k_drag * u_cells * plug_len / (eps_plug * eps_plug);
    println!("plug Δp = {dp:.2} Pa, drag balance {expect:.2} Pa");
    assert!(
        (dp / expect - 1.0).abs() < 0.03,
        "Δp = {dp} Pa, drag balance {expect} Pa"
    );
    // Superficial flow conserved through the plug.
    let q0 = f.flow_rate(0);
    for k in 0..g.nz {
        assert!((f.flow_rate(k) / q0 - 1.0).abs() < 1e-6, "layer {k}");
    }
}
