//! `shared/bench/openfoam/pipe36k` rebuilt on fluidbed's grid: water (ν = 1e-6 m²/s) at rest
//! in the 25.4 mm × 0.55 m pipe, a uniform inlet of 0.137 m/s switched on at t = 0, 1000 steps
//! of 5e-5 s. The figure of merit is the wall time per step; the continuity error is measured
//! as OpenFOAM reports it ("sum local" = Δt × volume-weighted mean |∇·u|) so that both
//! solvers can be held to the same mass balance.

use crate::cfd::flow::{Flow, FlowParams};
use crate::cfd::grid::PipeGrid;
use std::time::Instant;

/// The set-up (defaults = the OpenFOAM case).
#[derive(Debug, Clone)]
pub struct PipeFlowBench {
    /// Pipe diameter (m).
    pub diameter_m: f64,
    /// Pipe length (m).
    pub length_m: f64,
    /// Cells across the diameter: 13 gives 38 497 cells, the paper's 36 250 + 6 %.
    pub cells_across: usize,
    /// Inlet velocity (m/s).
    pub inlet_m_s: f64,
    /// Kinematic viscosity (m²/s).
    pub nu_m2_s: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Steps.
    pub steps: usize,
    /// Relative residual of the pressure solve, ‖r‖ ≤ tol ‖b‖.
    pub pressure_tolerance: f64,
}

impl Default for PipeFlowBench {
    fn default() -> Self {
        PipeFlowBench {
            diameter_m: 0.0254,
            length_m: 0.55,
            cells_across: 13,
            inlet_m_s: 0.137,
            nu_m2_s: 1e-6,
            dt_s: 5e-5,
            steps: 1000,
            pressure_tolerance: 1e-6,
        }
    }
}

/// What the run measured.
#[derive(Debug, Clone)]
pub struct PipeFlowResult {
    /// Fluid cells.
    pub cells: usize,
    /// Wall seconds per step, set-up excluded.
    pub s_per_step: f64,
    /// Mean pressure-solver (PCG) iterations per step.
    pub mean_pressure_iterations: f64,
    /// Largest iteration count of one solve.
    pub max_pressure_iterations: usize,
    /// Δt × mean |∇·u| after the last step (OpenFOAM's "sum local").
    pub continuity_sum_local: f64,
    /// Largest per-step value of the same over the run.
    pub max_continuity_sum_local: f64,
    /// Centreline axial velocity (m/s) at `z` (m) at the end, pairs (z, w).
    pub centreline: Vec<(f64, f64)>,
    /// Mean velocity through the top layer (m/s).
    pub outlet_mean_m_s: f64,
}

impl PipeFlowBench {
    /// Heights of OpenFOAM's `sampleOutlet` centreline probes (m).
    pub const PROBES_M: [f64; 5] = [0.0011, 0.1001, 0.2749, 0.4499, 0.5489];

    /// Builds the flow at rest with the inlet switched on.
    pub fn initial_flow(&self) -> Flow {
        let grid = PipeGrid::new(self.diameter_m, self.length_m, self.cells_across);
        let mut flow = Flow::new(
            grid,
            FlowParams {
                density: 1000.0,
                nu_m2_s: self.nu_m2_s,
                dt_s: self.dt_s,
                pressure_tolerance: self.pressure_tolerance,
                theta_min: 0.1,
            },
        );
        flow.set_inlet_mean_velocity(self.inlet_m_s);
        flow
    }

    /// Runs the steps and measures.
    pub fn run(&self) -> PipeFlowResult {
        let mut flow = self.initial_flow();
        let mut iterations = 0usize;
        let mut max_iterations = 0usize;
        let mut max_err = 0.0f64;
        let mut err = 0.0;
        let t0 = Instant::now();
        for _ in 0..self.steps {
            let st = flow.step();
            iterations += st.iterations;
            max_iterations = max_iterations.max(st.iterations);
            err = continuity_sum_local(&flow);
            max_err = max_err.max(err);
        }
        let wall = t0.elapsed().as_secs_f64();
        let g = &flow.grid;
        let dx = g.dx_m;
        // The axis lies on a cell centre for odd `cells_across`, on a corner for even.
        let mid = (g.n_across / 2) as i64;
        let centreline = Self::PROBES_M
            .iter()
            .filter_map(|&z| {
                // w lives on the +z face: face k is at (k + 1) dx.
                let k = ((z / dx) - 1.0).round().max(0.0) as i64;
                g.fluid_index(mid, mid, k).map(|c| (z, flow.w[c]))
            })
            .collect();
        let area = std::f64::consts::PI * 0.25 * self.diameter_m * self.diameter_m;
        PipeFlowResult {
            cells: g.len(),
            s_per_step: wall / self.steps.max(1) as f64,
            mean_pressure_iterations: iterations as f64 / self.steps.max(1) as f64,
            max_pressure_iterations: max_iterations,
            continuity_sum_local: err,
            max_continuity_sum_local: max_err,
            centreline,
            outlet_mean_m_s: flow.flow_rate(g.nz - 1) / area,
        }
    }
}

/// OpenFOAM's "time step continuity errors: sum local": Δt × volume-weighted mean |∇·u|
/// (the cells are equal, so the plain mean).
pub fn continuity_sum_local(flow: &Flow) -> f64 {
    let n = flow.grid.len();
    let sum: f64 = (0..n).map(|c| flow.divergence(c).abs()).sum();
    flow.params.dt_s * sum / n.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_pipe_run_keeps_mass_and_the_plug_velocity() {
        // 0.1 m of the benchmark pipe, 200 steps: mass balance to the solver tolerance and
        // the plug core at the inlet velocity within 5 % (boundary layers ≈ √(ν t) = 0.1 mm).
        let r = PipeFlowBench {
            length_m: 0.1,
            steps: 200,
            ..PipeFlowBench::default()
        }
        .run();
        assert!(r.max_continuity_sum_local < 1e-8, "{r:?}");
        assert!((r.outlet_mean_m_s / 0.137 - 1.0).abs() < 1e-3, "{r:?}");
        let (_, w) = r.centreline[1];
        assert!((w / 0.137 - 1.0).abs() < 0.05, "{r:?}");
    }
}
