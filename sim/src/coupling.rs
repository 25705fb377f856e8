//! CFD-DEM coupling (ARCHITECTURE.md §5, CFDEM's sequence, cfd-dem-anchors.md §1.2): every
//! `coupling_interval` DEM steps the spheres' void fraction and drag coefficients go to the
//! fluid (big-particle spreading), the fluid takes one step of `coupling_interval × dem_dt`,
//! and the fluid forces go back to the spheres. Between exchanges the drag is re-evaluated
//! every DEM step with the sphere's current velocity, F = β (u_f − u_p) (CFDEM's implicit
//! drag), while β, u_f and the pressure-gradient force are held.
//!
//! Forces on a sphere (Set II, CFDEM modelType A): Di Felice drag; −V ∇p of the dynamic
//! pressure; buoyancy ρ_f V g (the fluid solve carries no hydrostatic part); the viscous-stress
//! force V ρ_f ν ∇²u (`viscForce`); added mass C ρ_f V (Du/Dt − dv/dt) (`virtualMassForce`):
//! the fluid-acceleration part Du/Dt = ∂u/∂t + (u·∇)u here, the particle part by the DEM's
//! added-mass factor 1 + C ρ_f/ρ_p (LIGGGHTS `CAddRhoFluid`). Only the drag acts back on the
//! fluid, as in CFDEM's implicit coupling. A sphere reads the fluid (ε, u_f, ∇p and the
//! accelerations) as the mean over its spread cells, or from its centre cell as CFDEM's force
//! models with `interpolation false` (`cfd.fluid_sampling`); the mean keeps −V∇p summed over
//! the spheres equal to the fluid's ∫(1 − ε)∇p.

use crate::case::{Case, FluidSampling};
use crate::cfd::flow::{Flow, FlowParams};
use crate::cfd::grid::PipeGrid;
use crate::cfd::pressure::SolveStats;
use crate::cfd::voidfraction::{BigParticle, VoidFraction};
use crate::dem::DemState;
use crate::drag::{dallavalle_cd, di_felice_chi};
use nalgebra::Vector3;

/// The fluid and what it exchanges with the DEM.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Coupling {
    pub flow: Flow,
    pub void_fraction: VoidFraction,
    pub model: BigParticle,
    rho_f: f64,
    mu_f: f64,
    /// Added-mass coefficient C (0: off).
    added_mass: f64,
    /// Whether the viscous-stress force acts.
    viscous_force: bool,
    /// The cells a sphere reads the fluid from.
    sampling: FluidSampling,
    /// The fluid forces on each sphere, held between exchanges.
    held: HeldForces,
    /// Cell-centre fluid velocities at the previous exchange (for ∂u/∂t; empty before the
    /// first).
    prev_cell_velocity: Vec<[f64; 3]>,
    /// Statistics of the latest pressure solve (the blow-up guard reads them).
    pub last_solve: Option<SolveStats>,
    /// What the spheres read from each cell, filled at the cells they read (not serialized:
    /// refilled at every exchange).
    #[serde(skip)]
    readings: CellReadings,
    /// The DEM step at which `void_fraction` was last spread ahead of its exchange
    /// ([`SpreadAhead`]), and the grid copy that spreading uses while the flow is stepped on
    /// the other thread (not serialized: after a restart the exchange spreads again).
    #[serde(skip)]
    spread_at_step: Option<u64>,
    #[serde(skip)]
    spread_grid: Option<PipeGrid>,
    /// Fewest cells per thread worth a second reading thread ([`MIN_CELLS_PER_THREAD`]; a
    /// checkpoint restores the default).
    #[serde(skip, default = "min_cells_per_thread")]
    read_split_min: usize,
}

/// The next exchange's void fraction, spread by the DEM's thread once its steps are done and
/// the fluid step is still running (it depends on the spheres alone): it takes the spreading
/// off the exchange's serial part.
pub struct SpreadAhead<'a> {
    void_fraction: &'a mut VoidFraction,
    model: &'a BigParticle,
    grid: &'a PipeGrid,
    at_step: &'a mut Option<u64>,
}

impl SpreadAhead<'_> {
    /// Spreads the spheres of `dem` as they are now, for the exchange at this step.
    pub fn spread(self, dem: &DemState) {
        let s = &dem.spheres;
        self.void_fraction
            .compute(self.grid, self.model, &s.pos, &s.radius);
        *self.at_step = Some(dem.steps);
    }
}

/// The fluid forces on each sphere, held between exchanges (CFDEM's implicit drag: the drag
/// is re-evaluated every DEM step with the sphere's current velocity).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct HeldForces {
    /// Drag coefficient β (kg/s) and fluid velocity per sphere.
    beta: Vec<f64>,
    u_fluid: Vec<Vector3<f64>>,
    /// Buoyancy, pressure-gradient, viscous and added-mass (fluid part) force per sphere (N).
    static_force: Vec<Vector3<f64>>,
}

impl HeldForces {
    /// Sets each sphere's external force from the held β, u_f and static force, with the
    /// sphere's current velocity.
    pub fn apply(&self, dem: &mut DemState) {
        let s = &mut dem.spheres;
        for k in 0..s.pos.len().min(self.beta.len()) {
            s.ext_force[k] = (self.u_fluid[k] - s.vel[k]) * self.beta[k] + self.static_force[k];
        }
    }
}

/// What one fluid step takes from the spheres: the void fraction, the drag coefficient K and
/// the β-weighted particle velocity per cell, and the inlet's mean velocity (m/s).
#[derive(Debug, Clone)]
pub struct FlowInput {
    eps: Vec<f64>,
    ksl: Vec<f64>,
    us: Vec<[f64; 3]>,
    u_inlet_m_s: f64,
}

/// The fluid's half of an exchange, borrowed apart from the held forces so that it can run
/// on its own thread while the DEM steps on with those forces: nothing the DEM reads before
/// the next exchange depends on it (see [`Coupling::fluid_step`]).
pub struct FluidStep<'a> {
    flow: &'a mut Flow,
    last_solve: &'a mut Option<SolveStats>,
    input: FlowInput,
}

impl FluidStep<'_> {
    /// Sets the particles' fields and the inlet, and steps the flow.
    pub fn run(self) {
        let FlowInput {
            eps,
            ksl,
            us,
            u_inlet_m_s,
        } = self.input;
        self.flow.set_particles(eps, ksl, us);
        self.flow.set_inlet_mean_velocity(u_inlet_m_s);
        *self.last_solve = Some(self.flow.step());
    }
}

/// The fluid at the cells the spheres read, computed once per cell and exchange: several
/// spheres read each cell.
#[derive(Debug, Clone, Default)]
struct CellReadings {
    /// Per cell (valid at the cells of `cells` only).
    at: Vec<CellReading>,
    /// The cells read, each once, in grid order.
    cells: Vec<u32>,
    /// Whether a cell is in `cells`.
    listed: Vec<bool>,
}

/// What a sphere reads from one cell.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct CellReading {
    /// Interstitial velocity (m/s).
    velocity: Vector3<f64>,
    /// ∇(p/ρ) (m/s²).
    pressure_gradient: Vector3<f64>,
    /// C Du/Dt + ν∇²u (m/s²).
    acceleration: Vector3<f64>,
}

/// Below this many cells per thread a second thread costs more than it saves.
const MIN_CELLS_PER_THREAD: usize = 2000;

fn min_cells_per_thread() -> usize {
    MIN_CELLS_PER_THREAD
}

/// What reading the fluid at a cell needs (shared by the threads that read).
struct CellRead<'a> {
    flow: &'a Flow,
    /// Cell velocities now and at the previous exchange (empty when neither force acts, or
    /// before the first exchange).
    now: &'a [[f64; 3]],
    prev: &'a [[f64; 3]],
    added_mass: f64,
    viscous_force: bool,
    accelerations: bool,
}

impl CellRead<'_> {
    /// The readings of `cells` into `at`, whose index 0 is cell `offset`.
    fn fill(&self, cells: &[u32], at: &mut [CellReading], offset: usize) {
        let flow = self.flow;
        let (dt, nu) = (flow.params.dt_s, flow.params.nu_m2_s);
        let have_prev = self.prev.len() == self.now.len();
        for &c in cells {
            let c = c as usize;
            let (velocity, acceleration) = if self.accelerations {
                let now = self.now;
                let (adv, lap) = flow.advection_and_laplacian_at(now, c);
                let material = [0, 1, 2].map(|i| {
                    let ddt = if have_prev {
                        (now[c][i] - self.prev[c][i]) / dt
                    } else {
                        0.0
                    };
                    ddt + adv[i]
                });
                let viscous = if self.viscous_force {
                    lap.map(|v| nu * v)
                } else {
                    [0.0; 3]
                };
                (
                    now[c],
                    Vector3::from(material) * self.added_mass + Vector3::from(viscous),
                )
            } else {
                // Neither force acts: no finite differences.
                (flow.cell_velocity(c), Vector3::zeros())
            };
            at[c - offset] = CellReading {
                velocity: Vector3::from(velocity),
                pressure_gradient: Vector3::from(flow.pressure_gradient(c)),
                acceleration,
            };
        }
    }
}

impl Coupling {
    pub fn new(case: &Case) -> Self {
        let grid = PipeGrid::new(
            case.pipe.diameter_m,
            case.pipe.length_m,
            case.cfd.cells_across,
        );
        let params = FlowParams {
            density: case.fluid.density,
            nu_m2_s: case.fluid.viscosity / case.fluid.density,
            dt_s: case.time.fluid_dt_s(),
            pressure_tolerance: case.cfd.pressure_tolerance,
            theta_min: 0.1,
        };
        Coupling {
            flow: Flow::new(grid, params),
            void_fraction: VoidFraction::default(),
            model: BigParticle {
                alpha_min: case.cfd.void_fraction_min,
                porosity: case.cfd.spread_porosity,
            },
            rho_f: case.fluid.density,
            mu_f: case.fluid.viscosity,
            added_mass: case.fluid.added_mass_coefficient,
            viscous_force: case.fluid.viscous_force,
            sampling: case.cfd.fluid_sampling,
            held: HeldForces::default(),
            prev_cell_velocity: Vec::new(),
            last_solve: None,
            readings: CellReadings::default(),
            spread_at_step: None,
            spread_grid: None,
            read_split_min: MIN_CELLS_PER_THREAD,
        }
    }

    /// One exchange: void fraction and drag to the fluid, one fluid step with inlet mean
    /// velocity `u_inlet`, fluid forces back to the spheres.
    pub fn exchange(&mut self, dem: &mut DemState, u_inlet: f64) {
        let input = self.forces_from_flow(dem, u_inlet, 1);
        self.fluid_step(input, false).0.run();
    }

    /// The spheres' half of an exchange: their void fraction, and the fluid forces on them
    /// from the current flow (CFDEM's sequence: before the fluid step), applied to `dem` and
    /// held; returns what the fluid step takes. `threads` (1 or 2) read the flow at the
    /// spheres' cells: the same readings either way.
    pub fn forces_from_flow(
        &mut self,
        dem: &mut DemState,
        u_inlet: f64,
        threads: usize,
    ) -> FlowInput {
        let s = &dem.spheres;
        let n = s.pos.len();
        let grid = &self.flow.grid;
        if self.spread_at_step.take() != Some(dem.steps) {
            self.void_fraction
                .compute(grid, &self.model, &s.pos, &s.radius);
        }
        let ncell = grid.len();
        let vcell = grid.cell_volume();
        let mut ksl = vec![0.0; ncell];
        let mut us_sum = vec![[0.0; 3]; ncell];
        self.held.beta.resize(n, 0.0);
        self.held.u_fluid.resize(n, Vector3::zeros());
        self.held.static_force.resize(n, Vector3::zeros());
        self.read_cells(threads);
        let readings = &self.readings.at;
        for k in 0..n {
            let cells = self.void_fraction.cells_of(k);
            let inv = 1.0 / cells.len().max(1) as f64;
            // The cells this sphere reads the fluid from, each with weight 1/len.
            let centre = [self.void_fraction.centre_of(k)];
            let seen: &[u32] = match self.sampling {
                FluidSampling::Spread => cells,
                FluidSampling::Centre => &centre,
            };
            let inv_seen = 1.0 / seen.len().max(1) as f64;
            let mut eps = 0.0;
            let mut uf = Vector3::zeros();
            let mut grad = Vector3::zeros();
            let mut accel = Vector3::zeros();
            for &c in seen {
                let c = c as usize;
                let at = &readings[c];
                eps += self.void_fraction.eps[c];
                uf += at.velocity;
                grad += at.pressure_gradient;
                accel += at.acceleration;
            }
            // CFDEM clamps the drag's void fraction to [0.3, 1].
            let eps = (eps * inv_seen).clamp(0.3, 1.0);
            uf *= inv_seen;
            let d = 2.0 * s.radius[k];
            let ur = (uf - s.vel[k]).norm();
            let re = (self.rho_f * d * eps * ur / self.mu_f).max(1e-6);
            let area = std::f64::consts::PI * d * d / 4.0;
            let beta = 0.5
                * dallavalle_cd(re)
                * self.rho_f
                * area
                * eps
                * eps
                * ur
                * eps.powf(-di_felice_chi(re));
            self.held.beta[k] = beta;
            self.held.u_fluid[k] = uf;
            let vol = std::f64::consts::PI * d * d * d / 6.0;
            // −V ∇p (p = ρ × kinematic pressure), buoyancy ρ_f V g, and ρ_f V (C Du/Dt + ν∇²u).
            self.held.static_force[k] =
                (accel * inv_seen - grad * inv_seen - dem.params.gravity) * (vol * self.rho_f);
            for &c in cells {
                let c = c as usize;
                ksl[c] += beta * inv / (self.rho_f * vcell);
                for (sum, v) in us_sum[c].iter_mut().zip(s.vel[k].iter()) {
                    *sum += beta * inv * v;
                }
            }
        }
        let us: Vec<[f64; 3]> = (0..ncell)
            .map(|c| {
                let b = ksl[c] * self.rho_f * vcell;
                if b > 0.0 {
                    us_sum[c].map(|v| v / b)
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        self.held.apply(dem);
        FlowInput {
            eps: self.void_fraction.eps.clone(),
            ksl,
            us,
            u_inlet_m_s: u_inlet,
        }
    }

    /// The fluid's half of an exchange (run it with [`FluidStep::run`]), the forces the DEM
    /// steps with meanwhile, up to the next exchange, and, with `spread_ahead`, the spreading
    /// of the spheres for that exchange, to be done once they are there (the grid copy it
    /// needs is made only then).
    pub fn fluid_step(
        &mut self,
        input: FlowInput,
        spread_ahead: bool,
    ) -> (FluidStep<'_>, &HeldForces, Option<SpreadAhead<'_>>) {
        let ahead = spread_ahead.then(|| {
            let grid = self
                .spread_grid
                .get_or_insert_with(|| self.flow.grid.clone());
            SpreadAhead {
                void_fraction: &mut self.void_fraction,
                model: &self.model,
                grid,
                at_step: &mut self.spread_at_step,
            }
        });
        (
            FluidStep {
                flow: &mut self.flow,
                last_solve: &mut self.last_solve,
                input,
            },
            &self.held,
            ahead,
        )
    }

    /// The cells the spheres read (their spread cells, or their centre cells) into
    /// `readings.cells`, and what they read there into `readings.at`: the velocity, the
    /// pressure gradient, and C Du/Dt + ν∇²u, with the material acceleration Du/Dt = ∂u/∂t +
    /// (u·∇)u since the previous exchange and the viscous acceleration ν∇²u (0 when its force
    /// is off), on `threads` threads (1 or 2). Keeps the cell velocities for the next
    /// exchange's ∂u/∂t.
    fn read_cells(&mut self, threads: usize) {
        let ncell = self.flow.grid.len();
        let r = &mut self.readings;
        r.at.resize(ncell, CellReading::default());
        r.listed.clear();
        r.listed.resize(ncell, false);
        r.cells.clear();
        for k in 0..self.void_fraction.len() {
            let centre = [self.void_fraction.centre_of(k)];
            let seen: &[u32] = match self.sampling {
                FluidSampling::Spread => self.void_fraction.cells_of(k),
                FluidSampling::Centre => &centre,
            };
            for &c in seen {
                r.listed[c as usize] = true;
            }
        }
        // In grid order: the cells' neighbours are then read from memory in order.
        r.cells
            .extend((0..ncell as u32).filter(|&c| r.listed[c as usize]));
        let accelerations = self.added_mass != 0.0 || self.viscous_force;
        let now = if accelerations {
            self.flow.cell_velocities()
        } else {
            Vec::new()
        };
        let read = CellRead {
            flow: &self.flow,
            now: &now,
            prev: &self.prev_cell_velocity,
            added_mass: self.added_mass,
            viscous_force: self.viscous_force,
            accelerations,
        };
        let cells = &r.cells;
        if threads > 1 && cells.len() >= 2 * self.read_split_min.max(1) {
            // Cells in grid order: the first half's readings lie below the second half's
            // first cell, so the two halves write apart. Each cell's reading is computed
            // alone, so the result does not depend on the split.
            let (lo, hi) = cells.split_at(cells.len() / 2);
            let (at_lo, at_hi) = r.at.split_at_mut(hi[0] as usize);
            let offset = hi[0] as usize;
            std::thread::scope(|scope| {
                let other = scope.spawn(|| read.fill(hi, at_hi, offset));
                read.fill(lo, at_lo, 0);
                if let Err(panic) = other.join() {
                    std::panic::resume_unwind(panic);
                }
            });
        } else {
            read.fill(cells, &mut r.at, 0);
        }
        if accelerations {
            self.prev_cell_velocity = now;
        }
    }

    /// Sets each sphere's external force from the held forces (see [`HeldForces::apply`]).
    pub fn apply_forces(&self, dem: &mut DemState) {
        self.held.apply(dem);
    }

    /// Dynamic pressure difference between the inlet layer and the outlet (Pa), as the
    /// axial pressure force over the pipe's cross-section πR²: the bed's buoyant weight per
    /// cross-section once fluidized. The bottom layer's centre is where the fluid's discrete
    /// momentum balance starts (the first axial unknown sits above it), so this is the Δp
    /// that balances the drag and the walls' force (tests/coupled.rs). The pressure acts on
    /// the grid's staircase of cells ([`PipeGrid::layer_area_m2`], a few per cent off πR²),
    /// so the mean pressure is scaled by A_cells / πR²: divided by πR² unscaled it misstated
    /// the force on the bed by that much.
    pub fn pressure_drop_pa(&self) -> f64 {
        let g = &self.flow.grid;
        let mean_bottom = self.flow.p[..g.per_layer].iter().sum::<f64>() / g.per_layer as f64;
        mean_bottom * self.rho_f * (g.layer_area_m2() / g.circle_area_m2())
    }
}

#[cfg(test)]
mod tests {
    use crate::case_file::parse_case;
    use crate::run::Simulation;

    /// The cells read on two threads give the one thread's readings, bit for bit (the split
    /// forced down to a few cells, so that a small case takes it).
    #[test]
    fn two_threads_read_the_cells_as_one() {
        let case = "[pipe]\nlength_m = 0.1\n[particles]\nshape = \"duo\"\ncount = 12\n\
            [cfd]\ncells_across = 7\n[time]\nsettle_s = 0.02\nend_s = 0.04\n";
        let case = parse_case(case, "split.toml", &[]).unwrap();
        let mut sim = Simulation::new(&case, 1).unwrap();
        sim.advance(20_000);
        let base = sim.fluid.clone().unwrap();
        let read = |threads: usize| {
            let mut c = base.clone();
            c.read_split_min = 4;
            c.read_cells(threads);
            c
        };
        let (one, two) = (read(1), read(2));
        assert!(
            one.readings.cells.len() >= 8,
            "{} cells",
            one.readings.cells.len()
        );
        assert_eq!(one.readings.cells, two.readings.cells);
        for &c in &one.readings.cells {
            let c = c as usize;
            assert_eq!(one.readings.at[c], two.readings.at[c], "cell {c}");
        }
        assert_eq!(one.prev_cell_velocity, two.prev_cell_velocity);
    }
}
