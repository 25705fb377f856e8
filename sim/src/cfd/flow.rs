//! Incompressible single-phase flow in the pipe on a staggered (MAC) grid: face velocities
//! u (+x faces), v (+y faces), w (+z faces) of the cells of [`PipeGrid`], advanced by an
//! explicit predictor (first-order upwind advection, central diffusion) and a pressure
//! projection. The curved wall enters the axial momentum through ghost values that put
//! w = 0 exactly on the circle (second-order Dirichlet, Gibou et al. 2002), so the staircase
//! of the mask does not set the flow's cross-section.
//!
//! With particles the equations are the volume-averaged "Set II" form (pressure gradient
//! shared by both phases), per unit fluid volume:
//! ∂u/∂t + (u·∇)u = −∇p/ρ + ν∇²u + K (u_s − u)/ε, with ∇·(ε u) = 0,
//! where K = Σβ/(ρ V_cell) is the drag coefficient of the particles in a cell and u_s their
//! β-weighted velocity. The drag is implicit in the predictor; the projection then solves
//! ∇·(ε a ∇φ) = ∇·(ε u*)/dt with a = 1/(1 + dt K/ε) and corrects u −= dt a ∇φ.

use super::grid::PipeGrid;
use super::pressure::{PressureOperator, SolveStats};

const NONE: u32 = u32::MAX;

/// Fluid parameters.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct FlowParams {
    /// Density (kg/m³).
    pub density: f64,
    /// Kinematic viscosity (m²/s).
    pub nu_m2_s: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Relative tolerance of the pressure solve.
    pub pressure_tolerance: f64,
    /// Smallest wall distance fraction used by the ghost values (stability).
    pub theta_min: f64,
}

/// State of the flow.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Flow {
    pub grid: PipeGrid,
    pub params: FlowParams,
    /// Face velocities (m/s): +x, +y, +z faces of each cell (0 on wall faces).
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub w: Vec<f64>,
    /// Kinematic pressure p/ρ at cell centres (m²/s²), 0 at the outlet.
    pub p: Vec<f64>,
    /// Velocity through the inlet faces (m/s), uniform (superficial: no particles below).
    pub w_inlet: f64,
    /// Void fraction ε per cell (1 without particles); set by [`Flow::set_particles`] only,
    /// which keeps the face values (`work`) in step with it.
    pub(crate) eps: Vec<f64>,
    /// Drag coefficient K = Σβ / (ρ V_cell) of the particles in each cell (1/s).
    pub(crate) ksl: Vec<f64>,
    /// β-weighted particle velocity in each cell (m/s).
    pub(crate) us: Vec<[f64; 3]>,
    nb: Vec<[u32; 6]>,
    /// Wall fraction θ ∈ (0, 1] toward −x, +x, −y, +y for the w faces (1 = fluid neighbour).
    wall_theta: Vec<[f64; 4]>,
    pressure: PressureOperator,
    time_s: f64,
    /// Face values and work arrays of the steps (not serialized: refilled when missing).
    #[serde(skip)]
    work: StepWork,
}

/// The factor 1 − 1/θ of the ghost value across the pipe wall at wall fraction θ: the linear
/// extrapolation through 0 on the circle.
#[inline]
fn wall_ghost_factor(theta: f64) -> f64 {
    1.0 - 1.0 / theta
}

/// Work arrays of [`Flow::step`], kept from step to step so that it neither allocates nor
/// recomputes a face value per use.
#[derive(Debug, Clone, Default)]
struct StepWork {
    /// ε at the + faces of each cell (see [`Flow::face`]), of the current `eps` (set by
    /// [`Flow::set_particles`]; empty when not yet computed).
    eps_face: Vec<[f64; 3]>,
    /// The implicit drag dt K_f / ε_f of each + face, and the projection's
    /// dt / (1 + dt K_f / ε_f), with the face values of K and ε: each is computed once per
    /// fluid step (divisions are what the step's loops wait on).
    drag_face: Vec<[f64; 3]>,
    projection_face: Vec<[f64; 3]>,
    /// Per cell and transverse direction, the wall ghost's factor 1 − 1/θ (see
    /// `wall_theta`): fixed with the grid.
    wall_ghost: Vec<[f64; 4]>,
    /// Superficial velocity through the + faces ([`Flow::face_flux`]) of the current field.
    flux: Vec<[f64; 3]>,
    /// Whether each cell is [`Flow::is_interior`]: fixed with the grid.
    interior: Vec<bool>,
    /// The predictor's new face velocities.
    u: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
}

/// The constants of one [`Flow::step`].
#[derive(Debug, Clone, Copy)]
struct StepConsts {
    dt: f64,
    nu: f64,
    inv_dx: f64,
    inv_dx2: f64,
}

impl Flow {
    pub fn new(grid: PipeGrid, params: FlowParams) -> Self {
        let n = grid.len();
        let mut nb = vec![[NONE; 6]; n];
        let mut wall_theta = vec![[1.0; 4]; n];
        let r = grid.radius_m;
        let dx = grid.dx_m;
        for c in 0..n {
            let [i, j, k] = grid.cells[c].map(i64::from);
            let ids = [
                (i - 1, j, k),
                (i + 1, j, k),
                (i, j - 1, k),
                (i, j + 1, k),
                (i, j, k - 1),
                (i, j, k + 1),
            ];
            for (d, (a, b, cc)) in ids.into_iter().enumerate() {
                if let Some(x) = grid.fluid_index(a, b, cc) {
                    nb[c][d] = x as u32;
                }
            }
            let [x, y, _] = grid.centre(c);
            for d in 0..4 {
                if nb[c][d] == NONE {
                    // Distance along the axis direction from the centre to the circle.
                    let (along, across, sign) = match d {
                        0 => (x, y, -1.0),
                        1 => (x, y, 1.0),
                        2 => (y, x, -1.0),
                        _ => (y, x, 1.0),
                    };
                    let reach = (r * r - across * across).max(0.0).sqrt();
                    let dist = reach - sign * along;
                    wall_theta[c][d] = (dist / dx).clamp(params.theta_min, 1.0);
                }
            }
        }
        let pressure = PressureOperator::new(&grid, |_, _| 1.0);
        Flow {
            eps: vec![1.0; n],
            ksl: vec![0.0; n],
            us: vec![[0.0; 3]; n],
            u: vec![0.0; n],
            v: vec![0.0; n],
            w: vec![0.0; n],
            p: vec![0.0; n],
            w_inlet: 0.0,
            nb,
            wall_theta,
            pressure,
            grid,
            params,
            time_s: 0.0,
            work: StepWork::default(),
        }
    }

    /// Sets the particle fields (ε, K, u_s per cell) for the next steps and rebuilds the
    /// pressure operator with D = ε_f a_f.
    pub fn set_particles(&mut self, eps: Vec<f64>, ksl: Vec<f64>, us: Vec<[f64; 3]>) {
        self.eps = eps;
        self.ksl = ksl;
        self.us = us;
        let mut work = std::mem::take(&mut self.work);
        self.fill_faces(&mut work);
        let (eps_face, drag_face) = (&work.eps_face, &work.drag_face);
        self.pressure.set_coefficients(&self.grid, |c, axis| {
            eps_face[c][axis] / (1.0 + drag_face[c][axis])
        });
        self.work = work;
    }

    /// Value of a cell field at the + face of c along `axis` (mean of the two cells; the
    /// cell's own value on the outlet face).
    #[inline]
    fn face(&self, field: &[f64], c: usize, axis: usize) -> f64 {
        match self.nb[c][2 * axis + 1] {
            NONE => field[c],
            x => 0.5 * (field[c] + field[x as usize]),
        }
    }

    /// Superficial velocity ε u through the + face of c along `axis` (m/s): the flux that
    /// continuity, the flow rate and the conservative advection all use.
    #[inline]
    fn face_flux(&self, c: usize, axis: usize) -> f64 {
        let vel = match axis {
            0 => &self.u,
            1 => &self.v,
            _ => &self.w,
        };
        self.face(&self.eps, c, axis) * vel[c]
    }

    /// Interstitial fluid velocity at the centre of cell c (mean of its two faces per axis).
    pub fn cell_velocity(&self, c: usize) -> [f64; 3] {
        let nbc = self.nb[c];
        let below = |d: usize, vel: &[f64], wall: f64| match nbc[d] {
            NONE => wall,
            x => vel[x as usize],
        };
        [
            0.5 * (self.u[c] + below(0, &self.u, 0.0)),
            0.5 * (self.v[c] + below(2, &self.v, 0.0)),
            0.5 * (self.w[c] + below(4, &self.w, self.w_inlet)),
        ]
    }

    /// Interstitial velocity at the centre of every cell (m/s).
    pub fn cell_velocities(&self) -> Vec<[f64; 3]> {
        (0..self.grid.len())
            .map(|c| self.cell_velocity(c))
            .collect()
    }

    /// Advection (u·∇)u and Laplacian ∇²u of cell-centre velocities `uc` at every cell centre
    /// (1/s·m/s and 1/(m·s)), by central differences. Missing neighbours take ghost values:
    /// across the pipe wall the linear extrapolation through 0 on the circle (as the
    /// predictor), at the inlet the reflection about the inlet velocity, at the outlet the
    /// cell's own value (zero gradient).
    pub fn advection_and_laplacian(&self, uc: &[[f64; 3]]) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        (0..self.grid.len())
            .map(|c| self.advection_and_laplacian_at(uc, c))
            .unzip()
    }

    /// [`Flow::advection_and_laplacian`] at cell c alone.
    pub fn advection_and_laplacian_at(&self, uc: &[[f64; 3]], c: usize) -> ([f64; 3], [f64; 3]) {
        let inv_dx = 1.0 / self.grid.dx_m;
        let inlet = [0.0, 0.0, self.w_inlet];
        let (mut adv, mut lap) = ([0.0; 3], [0.0; 3]);
        let nbc = self.nb[c];
        let me = uc[c];
        let neighbour = |d: usize| -> [f64; 3] {
            match (nbc[d], d) {
                (NONE, 0..=3) => me.map(|v| v * wall_ghost_factor(self.wall_theta[c][d])),
                (NONE, 4) => [0, 1, 2].map(|i| 2.0 * inlet[i] - me[i]),
                (NONE, _) => me,
                (x, _) => uc[x as usize],
            }
        };
        for axis in 0..3 {
            let (lo, hi) = (neighbour(2 * axis), neighbour(2 * axis + 1));
            for i in 0..3 {
                let d1 = (hi[i] - lo[i]) * 0.5 * inv_dx;
                adv[i] += me[axis] * d1;
                lap[i] += (hi[i] - 2.0 * me[i] + lo[i]) * inv_dx * inv_dx;
            }
        }
        (adv, lap)
    }

    /// Pressure gradient ∂(p/ρ)/∂(x, y, z) at the centre of cell c (m/s²), central where both
    /// neighbours are fluid, one-sided otherwise (0 across the wall).
    pub fn pressure_gradient(&self, c: usize) -> [f64; 3] {
        let nbc = self.nb[c];
        let dx = self.grid.dx_m;
        let pc = self.p[c];
        [0, 1, 2].map(|axis| {
            let (m, p) = (nbc[2 * axis], nbc[2 * axis + 1]);
            match (m, p) {
                (NONE, NONE) => 0.0,
                (NONE, x) => (self.p[x as usize] - pc) / dx,
                (_, NONE) if axis == 2 => (0.0 - pc) * 2.0 / dx, // outlet face at p = 0
                (x, NONE) => (pc - self.p[x as usize]) / dx,
                (a, b) => (self.p[b as usize] - self.p[a as usize]) / (2.0 * dx),
            }
        })
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Sets the inlet so that the mean velocity over the true circular cross-section is
    /// `u_mean` (the staircase area of the mask differs from πR²).
    pub fn set_inlet_mean_velocity(&mut self, u_mean: f64) {
        self.w_inlet = u_mean * self.grid.circle_area_m2() / self.grid.layer_area_m2();
    }

    /// Volume flow through the +z faces of axial layer `k` (m³/s).
    pub fn flow_rate(&self, k: usize) -> f64 {
        let a = self.grid.dx_m * self.grid.dx_m;
        let range = k * self.grid.per_layer..(k + 1) * self.grid.per_layer;
        range.map(|c| self.face_flux(c, 2)).sum::<f64>() * a
    }

    /// The face values of ε, the drag and the projection factor into `work` (see
    /// [`StepWork`]). They change only with the particles: [`Flow::set_particles`] fills
    /// them, and a step when they are missing (a new or deserialized flow).
    fn fill_faces(&self, work: &mut StepWork) {
        let n = self.grid.len();
        let dt = self.params.dt_s;
        work.eps_face.clear();
        work.drag_face.clear();
        work.projection_face.clear();
        for c in 0..n {
            let e = [0, 1, 2].map(|axis| self.face(&self.eps, c, axis));
            let k = [0, 1, 2].map(|axis| self.face(&self.ksl, c, axis));
            let drag = [0, 1, 2].map(|axis| dt * k[axis] / e[axis]);
            work.eps_face.push(e);
            work.drag_face.push(drag);
            work.projection_face.push(drag.map(|d| dt / (1.0 + d)));
        }
    }

    /// The fluxes ε_f u through the + faces of the current face velocities into `work.flux`.
    fn fill_fluxes(&self, work: &mut StepWork) {
        work.flux.clear();
        work.flux.extend(
            work.eps_face
                .iter()
                .zip(self.u.iter().zip(&self.v).zip(&self.w))
                .map(|(e, ((u, v), w))| [e[0] * u, e[1] * v, e[2] * w]),
        );
    }

    /// One time step: predictor, then projection. Returns the pressure-solve statistics.
    pub fn step(&mut self) -> SolveStats {
        let n = self.grid.len();
        let dx = self.grid.dx_m;
        let dt = self.params.dt_s;
        let nu = self.params.nu_m2_s;
        let inv_dx = 1.0 / dx;
        let inv_dx2 = inv_dx * inv_dx;
        let mut work = std::mem::take(&mut self.work);
        if work.eps_face.len() != n {
            self.fill_faces(&mut work);
        }
        if work.wall_ghost.len() != n {
            work.wall_ghost.clear();
            work.wall_ghost
                .extend(self.wall_theta.iter().map(|th| th.map(wall_ghost_factor)));
        }
        self.fill_fluxes(&mut work);
        for buf in [&mut work.u, &mut work.v, &mut work.w] {
            buf.resize(n, 0.0);
        }
        if work.interior.len() != n {
            work.interior = (0..n).map(|c| self.is_interior(c)).collect();
        }
        let mut out = [&mut work.u, &mut work.v, &mut work.w].map(std::mem::take);
        let consts = StepConsts {
            dt,
            nu,
            inv_dx,
            inv_dx2,
        };
        for c in 0..n {
            let faces = if work.interior[c] {
                self.predict_faces::<true>(c, &work, &consts)
            } else {
                self.predict_faces::<false>(c, &work, &consts)
            };
            for (o, f) in out.iter_mut().zip(faces) {
                o[c] = f;
            }
        }
        [work.u, work.v, work.w] = out;
        std::mem::swap(&mut self.u, &mut work.u);
        std::mem::swap(&mut self.v, &mut work.v);
        std::mem::swap(&mut self.w, &mut work.w);
        // Projection: A φ = −∇·u*/dt, then u −= dt ∇φ.
        self.fill_fluxes(&mut work);
        let source: Vec<f64> = (0..n)
            .map(|c| self.divergence_with(c, |x, axis| work.flux[x][axis]) / dt)
            .collect();
        let b = self.pressure.rhs(&source, 0.0);
        let stats = self
            .pressure
            .solve(&b, &mut self.p, self.params.pressure_tolerance, 5000);
        for c in 0..n {
            let nbc = self.nb[c];
            let pc = self.p[c];
            let a = work.projection_face[c];
            if nbc[1] != NONE {
                self.u[c] -= a[0] * (self.p[nbc[1] as usize] - pc) * inv_dx;
            }
            if nbc[3] != NONE {
                self.v[c] -= a[1] * (self.p[nbc[3] as usize] - pc) * inv_dx;
            }
            let grad = if nbc[5] != NONE {
                (self.p[nbc[5] as usize] - pc) * inv_dx
            } else {
                (0.0 - pc) * 2.0 * inv_dx
            };
            self.w[c] -= a[2] * grad;
        }
        self.work = work;
        self.time_s += dt;
        stats
    }

    /// Whether cell c and the cell above it have every neighbour the predictor reads: then
    /// [`Flow::predict_faces`] runs without a boundary test.
    fn is_interior(&self, c: usize) -> bool {
        let nbc = self.nb[c];
        nbc.iter().all(|&d| d != NONE) && {
            let above = self.nb[nbc[5] as usize];
            above[0] != NONE && above[2] != NONE
        }
    }

    /// The predictor's new velocities at the +x, +y and +z faces of cell c (0 on wall
    /// faces). With `INTERIOR` (c is [`Flow::is_interior`]) every neighbour test folds away;
    /// the arithmetic is the same, in the same order, either way.
    #[inline(always)]
    fn predict_faces<const INTERIOR: bool>(
        &self,
        c: usize,
        work: &StepWork,
        k: &StepConsts,
    ) -> [f64; 3] {
        let StepConsts {
            dt,
            nu,
            inv_dx,
            inv_dx2,
        } = *k;
        let flux = &work.flux;
        let nbc = self.nb[c];
        // The neighbour across face slot `d` of a cell's list, if any.
        let side = |x: u32| (INTERIOR || x != NONE).then_some(x as usize);
        let face_us = |axis: usize| match side(nbc[2 * axis + 1]) {
            None => self.us[c][axis],
            Some(x) => 0.5 * (self.us[c][axis] + self.us[x][axis]),
        };
        // --- axial velocity at the +z face of c.
        let wc = self.w[c];
        let w_below = side(nbc[4]).map_or(self.w_inlet, |x| self.w[x]);
        let w_above = side(nbc[5]).map_or(wc, |x| self.w[x]);
        let mut lap = (w_above - 2.0 * wc + w_below) * inv_dx2;
        for (&nd, &ghost) in nbc[..4].iter().zip(&work.wall_ghost[c]) {
            // Linear through 0 at the wall.
            let wn = side(nd).map_or(wc * ghost, |x| self.w[x]);
            lap += (wn - wc) * inv_dx2;
        }
        // Advection in the conservative upwind form of the volume-averaged equations,
        // ε (u·∇)w = ∇·(ε u w) − w ∇·(ε u), on the w cell (from the centre of c to the
        // centre of the cell above): its face fluxes are the means of the two cells'
        // ε-weighted face fluxes, so they balance exactly where the projection made
        // ∇·(ε u) = 0, and the inflowing side's w is carried. The interstitial form
        // w ∂w/∂z + ū ∂w/∂x + v̄ ∂w/∂y does not conserve momentum where ε varies (bed
        // top, plug edges): there it put ≈ 10 % of the bed's weight into the pressure
        // drop.
        let (e, drag) = (work.eps_face[c][2], work.drag_face[c][2]);
        let above = side(nbc[5]);
        let f_below = side(nbc[4]).map_or(self.w_inlet, |x| flux[x][2]);
        let mean = |here: f64, up: Option<f64>| up.map_or(here, |u| 0.5 * (here + u));
        let f_here = flux[c][2];
        let flux_bottom = 0.5 * (f_below + f_here);
        let flux_top = mean(f_here, above.map(|a| flux[a][2]));
        let mut inflow = flux_bottom.max(0.0) * (wc - w_below) + flux_top.min(0.0) * (w_above - wc);
        for axis in 0..2 {
            let f = |x: usize| flux[x][axis];
            // + side: the +faces of c and of the cell above.
            let plus = mean(f(c), above.map(f));
            if let Some(nb) = side(nbc[2 * axis + 1]) {
                inflow += plus.min(0.0) * (self.w[nb] - wc);
            }
            // − side: the +faces of the − neighbours of c and of the cell above.
            if let Some(nb) = side(nbc[2 * axis]) {
                let up = above.and_then(|a| side(self.nb[a][2 * axis]));
                let minus = mean(f(nb), up.map(f));
                inflow += minus.max(0.0) * (wc - self.w[nb]);
            }
        }
        let advection = inflow * inv_dx / e;
        let w_new = (wc + dt * (nu * lap - advection) + drag * face_us(2)) / (1.0 + drag);
        // --- transverse velocities at the +x and +y faces (0 on wall faces).
        let [u_new, v_new] = [(&self.u, 1usize, 0usize), (&self.v, 3, 1)].map(|(vel, d, axis)| {
            let Some(across) = side(nbc[d]) else {
                return 0.0;
            };
            let vc = vel[c];
            let mut lap = 0.0;
            for (dd, &nd) in nbc.iter().enumerate() {
                let vn = match side(nd) {
                    None if dd == 4 => 0.0, // inlet: no transverse flow
                    None if dd == 5 => vc,  // outlet: zero gradient
                    None => -vc,            // staircase wall at the face
                    Some(x) => vel[x],
                };
                lap += (vn - vc) * inv_dx2;
            }
            let wbar = 0.5 * (wc + self.w[across]);
            // First-order upwind ∂v/∂z for the advecting wbar (0 beyond the inlet/outlet).
            let get = |d: usize| side(nbc[d]).map_or(0.0, |x| vel[x]);
            let dvdz = (if wbar > 0.0 { vc - get(4) } else { get(5) - vc }) * inv_dx;
            let drag = work.drag_face[c][axis];
            (vc + dt * (nu * lap - wbar * dvdz) + drag * face_us(axis)) / (1.0 + drag)
        });
        [u_new, v_new, w_new]
    }

    /// ∇·(ε u) of cell c (1/s).
    pub fn divergence(&self, c: usize) -> f64 {
        self.divergence_with(c, |x, axis| self.face_flux(x, axis))
    }

    /// ∇·(ε u) of cell c (1/s) from the + face fluxes `flux(cell, axis)`.
    #[inline]
    fn divergence_with(&self, c: usize, flux: impl Fn(usize, usize) -> f64) -> f64 {
        let nbc = self.nb[c];
        // Flux in through the − face: the − neighbour's + face (0 at the wall, U at the inlet).
        let inflow = |axis: usize| match nbc[2 * axis] {
            NONE if axis == 2 => self.w_inlet,
            NONE => 0.0,
            x => flux(x as usize, axis),
        };
        // Summed in this order (x, y, z) so results stay bit-for-bit those of earlier runs.
        (flux(c, 0) - inflow(0) + flux(c, 1) - inflow(1) + flux(c, 2) - inflow(2)) / self.grid.dx_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Water-like parameters with kinematic viscosity `nu_m2_s`, step `dt_s` and a tight
    /// pressure tolerance.
    fn water(nu_m2_s: f64, dt_s: f64) -> FlowParams {
        FlowParams {
            density: 1000.0,
            nu_m2_s,
            dt_s,
            pressure_tolerance: 1e-10,
            theta_min: 0.1,
        }
    }

    #[test]
    fn projection_leaves_a_divergence_free_field() {
        let grid = PipeGrid::new(0.0254, 0.05, 9);
        let params = water(1e-4, 1e-3);
        let mut f = Flow::new(grid, params);
        f.set_inlet_mean_velocity(0.05);
        for _ in 0..5 {
            f.step();
        }
        let max_div = (0..f.grid.len())
            .map(|c| f.divergence(c).abs())
            .fold(0.0, f64::max);
        // Mass conserved to the solver tolerance: |∇·u| dx ≪ U.
        assert!(max_div * f.grid.dx_m < 1e-8, "{max_div}");
        // Same flow through every layer.
        let q0 = f.flow_rate(0);
        for k in 1..f.grid.nz {
            assert!((f.flow_rate(k) / q0 - 1.0).abs() < 1e-8);
        }
    }

    /// The predictor's two instantiations agree bit for bit on every interior cell, with
    /// particles (drag, ε < 1, particle velocity) and a flow whose fluxes change sign: the
    /// interior one only drops tests that cannot fail there.
    #[test]
    fn interior_predictor_gives_the_general_ones_bits() {
        let grid = PipeGrid::new(0.0254, 0.04, 13);
        let params = water(1e-6, 5e-4);
        let mut f = Flow::new(grid, params);
        let n = f.grid.len();
        let wave = |c: usize, k: usize| ((c * 7919 + k * 104_729) % 1000) as f64 / 1000.0 - 0.5;
        let eps = (0..n).map(|c| 0.4 + 0.6 * (wave(c, 1) + 0.5)).collect();
        let ksl = (0..n).map(|c| 50.0 * (wave(c, 2) + 0.5)).collect();
        let us = (0..n)
            .map(|c| [wave(c, 3), wave(c, 4), 0.2 * wave(c, 5)])
            .collect();
        f.set_particles(eps, ksl, us);
        f.set_inlet_mean_velocity(0.1);
        // One step fills the work arrays that stay with the grid.
        f.step();
        for c in 0..n {
            f.u[c] = 0.05 * wave(c, 6);
            f.v[c] = 0.05 * wave(c, 7);
            f.w[c] = 0.1 + 0.2 * wave(c, 8);
        }
        let mut work = std::mem::take(&mut f.work);
        f.fill_fluxes(&mut work);
        let consts = StepConsts {
            dt: 5e-4,
            nu: 1e-6,
            inv_dx: 1.0 / f.grid.dx_m,
            inv_dx2: 1.0 / (f.grid.dx_m * f.grid.dx_m),
        };
        let mut interior = 0;
        for c in (0..n).filter(|&c| f.is_interior(c)) {
            interior += 1;
            let fast = f.predict_faces::<true>(c, &work, &consts);
            let general = f.predict_faces::<false>(c, &work, &consts);
            assert_eq!(
                fast.map(f64::to_bits),
                general.map(f64::to_bits),
                "cell {c}"
            );
        }
        assert!(interior > n / 2, "{interior} of {n}");
    }

    #[test]
    fn laplacian_and_advection_are_exact_on_quadratic_fields_away_from_the_wall() {
        // u = (0.3 z, 0, w) with Poiseuille w = 2U(1 − r²/R²): ∇²w = −8U/R²; central
        // differences are exact for quadratics, so cells whose six neighbours are all fluid
        // must match to round-off (1e-9).
        let grid = PipeGrid::new(0.0254, 0.03, 11);
        let params = water(1e-6, 1e-3);
        let f = Flow::new(grid, params);
        let (u, r) = (0.1, f.grid.radius_m);
        let uc: Vec<[f64; 3]> = (0..f.grid.len())
            .map(|c| {
                let [x, y, z] = f.grid.centre(c);
                [0.3 * z, 0.0, 2.0 * u * (1.0 - (x * x + y * y) / (r * r))]
            })
            .collect();
        let (adv, lap) = f.advection_and_laplacian(&uc);
        let mut interior = 0;
        for c in 0..f.grid.len() {
            if f.nb[c].contains(&NONE) {
                continue;
            }
            interior += 1;
            let [x, _, z] = f.grid.centre(c);
            let dwdx = -4.0 * u * x / (r * r);
            // (u·∇)u: u_x ∂/∂x of (0.3 z, 0, w) → (0, 0, 0.3 z ∂w/∂x); w ∂/∂z → (0.3 w, 0, 0).
            let w = uc[c][2];
            let want_adv = [0.3 * w, 0.0, 0.3 * z * dwdx];
            for i in 0..3 {
                assert!((adv[c][i] - want_adv[i]).abs() < 1e-9, "adv {:?}", adv[c]);
            }
            assert!((lap[c][2] / (-8.0 * u / (r * r)) - 1.0).abs() < 1e-9);
            assert!(lap[c][0].abs() < 1e-9 && lap[c][1].abs() < 1e-9);
        }
        assert!(interior > 100, "{interior} interior cells");
    }
}
