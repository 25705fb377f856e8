//! A simulation run: a case turned into a DEM state (insertion), stepped to the end time with
//! outputs at fixed intervals and a health check at each output.

use crate::bed::{measure_bed, BedMeasure};
use crate::case::Case;
use crate::coupling::Coupling;
use crate::dem::clump::ClumpTemplate;
use crate::dem::contact::ContactMaterial;
use crate::dem::insert::{insert_random, InsertRegion};
use crate::dem::walls::PipeWalls;
use crate::dem::{DemParams, DemState};
use crate::output::RunWriter;
use nalgebra::Vector3;
use std::fmt;
use std::path::Path;
use std::time::Instant;

/// Why a run could not start or had to stop.
#[derive(Debug)]
pub enum SimError {
    /// The insertion region is too full for the requested count.
    Insertion { placed: usize, count: usize },
    /// The case needs a part of the solver this build does not have.
    Unsupported(String),
    /// The state became unphysical (NaN, overlap, element outside the pipe).
    BlowUp {
        time_s: f64,
        element: usize,
        cause: String,
    },
    /// Writing the run directory failed.
    Io(std::io::Error),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Insertion { placed, count } => write!(
                f,
                "could place only {placed} of {count} elements without overlap in the insertion region: enlarge particles.insert_z_max_m or lower particles.count"
            ),
            SimError::Unsupported(m) => f.write_str(m),
            SimError::BlowUp { time_s, element, cause } => {
                write!(f, "simulation blew up at t = {time_s:.6} s, element {element}: {cause}")
            }
            SimError::Io(e) => write!(f, "writing the run failed: {e}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<std::io::Error> for SimError {
    fn from(e: std::io::Error) -> Self {
        SimError::Io(e)
    }
}

/// DEM parameters of a case.
pub fn dem_params(case: &Case, threads: usize) -> DemParams {
    let p = &case.particles;
    DemParams {
        dt_s: case.time.dem_dt_s,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        pp: ContactMaterial::new(
            p.youngs_modulus_pa,
            p.poisson,
            p.restitution,
            p.friction_pp,
            p.rolling_friction,
        ),
        pw: ContactMaterial::new(
            p.youngs_modulus_pa,
            p.poisson,
            p.restitution,
            p.friction_pw,
            p.rolling_friction,
        ),
        walls: PipeWalls {
            radius_m: 0.5 * case.pipe.diameter_m,
            top_m: case.pipe.length_m,
            top: true,
        },
        skin_m: 0.125 * p.sphere_diameter_m,
        threads: threads.max(1),
    }
}

/// A running simulation.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub case: Case,
    pub dem: DemState,
    /// The fluid, when `fluid.enabled`.
    pub fluid: Option<Coupling>,
}

/// What the caller is told at every output.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub time_s: f64,
    pub end_s: f64,
    pub bed: BedMeasure,
    /// Pressure drop less hydrostatic (Pa), when there is a fluid.
    pub pressure_drop_pa: Option<f64>,
    pub wall_s: f64,
}

/// Summary of a finished run.
#[derive(Debug, Clone, Copy)]
pub struct RunSummary {
    pub bed: BedMeasure,
    pub steps: u64,
    pub wall_s: f64,
}

impl Simulation {
    /// Builds the DEM of `case` and inserts its elements (seeded, without overlap).
    pub fn new(case: &Case, threads: usize) -> Result<Self, SimError> {
        let p = &case.particles;
        let mut dem = DemState::new(dem_params(case, threads));
        let tpl = ClumpTemplate::new(p.shape, p.sphere_diameter_m, p.density, p.bent_angle_deg);
        let t = dem.add_template(tpl.clone());
        let region = InsertRegion {
            pipe_radius_m: 0.5 * case.pipe.diameter_m,
            z_min_m: p.insert_z_min_m,
            z_max_m: case.insert_z_max(),
            pipe_length_m: case.pipe.length_m,
        };
        let placed = insert_random(&tpl, p.count, &region, p.seed).map_err(|placed| {
            SimError::Insertion {
                placed,
                count: p.count,
            }
        })?;
        for pl in placed {
            dem.add_body(t, pl.pos, pl.quat, Vector3::zeros(), Vector3::zeros());
        }
        let fluid = case.fluid.enabled.then(|| Coupling::new(case));
        dem.refresh();
        Ok(Simulation {
            case: case.clone(),
            dem,
            fluid,
        })
    }

    /// Inlet mean velocity at time `t_s`: still liquid while settling, then a linear ramp
    /// to U over `fluid.ramp_s` (paper: 1 s).
    pub fn inlet_velocity(&self, t_s: f64) -> f64 {
        let f = &self.case.fluid;
        let since = t_s - self.case.time.settle_s;
        if since <= 0.0 {
            0.0
        } else if since >= f.ramp_s || f.ramp_s == 0.0 {
            f.superficial_velocity_m_s
        } else {
            f.superficial_velocity_m_s * since / f.ramp_s
        }
    }

    /// Pressure drop over the pipe less the hydrostatic part (Pa), when there is a fluid.
    pub fn pressure_drop_pa(&self) -> Option<f64> {
        self.fluid.as_ref().map(Coupling::pressure_drop_pa)
    }

    /// Current bed height and packing.
    pub fn bed(&self) -> BedMeasure {
        measure_bed(
            &self.dem.spheres.pos,
            &self.dem.spheres.radius,
            self.case.pipe_area(),
            self.case.pipe.length_m,
        )
    }

    /// Advances `n` DEM steps, exchanging with the fluid every `time.coupling_interval`.
    pub fn advance(&mut self, n: u64) {
        let every = self.case.time.coupling_interval.max(1) as u64;
        for _ in 0..n {
            if self.fluid.is_some() {
                let u_in = self.inlet_velocity(self.dem.time_s);
                if let Some(fluid) = self.fluid.as_mut() {
                    if self.dem.steps.is_multiple_of(every) {
                        fluid.exchange(&mut self.dem, u_in);
                    } else {
                        fluid.apply_forces(&mut self.dem);
                    }
                }
            }
            self.dem.step();
        }
    }

    /// Checks for NaN, elements outside the pipe and overlaps beyond 5 % of a diameter.
    pub fn check_health(&self) -> Result<(), SimError> {
        let s = &self.dem.spheres;
        let r_pipe = 0.5 * self.case.pipe.diameter_m;
        let len = self.case.pipe.length_m;
        let blow = |k: usize, cause: String| SimError::BlowUp {
            time_s: self.dem.time_s,
            element: s.body[k] as usize,
            cause,
        };
        for k in 0..s.pos.len() {
            let p = s.pos[k];
            if !(p.x.is_finite()
                && p.y.is_finite()
                && p.z.is_finite()
                && s.vel[k].norm().is_finite())
            {
                return Err(blow(k, "position or velocity is not a number".into()));
            }
            let r = s.radius[k];
            if p.x.hypot(p.y) > r_pipe + r || p.z < -r || p.z > len + r {
                return Err(blow(
                    k,
                    format!(
                        "sphere left the pipe at ({:.4}, {:.4}, {:.4}) m",
                        p.x, p.y, p.z
                    ),
                ));
            }
        }
        let ov = self.dem.max_relative_overlap();
        if ov > 0.05 {
            return Err(SimError::BlowUp {
                time_s: self.dem.time_s,
                element: 0,
                cause: format!(
                    "overlap of {:.1} % of a diameter (limit 5 %): time step too large?",
                    100.0 * ov
                ),
            });
        }
        Ok(())
    }

    /// Runs to `time.end_s`, writing outputs into `dir` (which must exist) every
    /// `time.output_interval_s`; `progress` is called after each output.
    pub fn run_to_dir(
        &mut self,
        dir: &Path,
        case_toml: &str,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<RunSummary, SimError> {
        let start = Instant::now();
        let c = &self.case;
        let dt = c.time.dem_dt_s;
        let total = (c.time.end_s / dt).round() as u64;
        let every = ((c.time.output_interval_s / dt).round() as u64).max(1);
        let kind = c.particles.shape.name();
        let end_s = c.time.end_s;
        let mut out = RunWriter::create(dir, case_toml, c.output.vtk, c.output.spheres_csv)?;
        let mut bed = self.bed();
        out.write_frame(&self.dem, kind, &bed, self.pressure_drop_pa())?;
        let mut done = 0;
        while done < total {
            let n = every.min(total - done);
            self.advance(n);
            done += n;
            self.check_health()?;
            bed = self.bed();
            let dp = self.pressure_drop_pa();
            out.write_frame(&self.dem, kind, &bed, dp)?;
            progress(&Progress {
                time_s: self.dem.time_s,
                end_s,
                bed,
                pressure_drop_pa: dp,
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        out.finish()?;
        Ok(RunSummary {
            bed,
            steps: done,
            wall_s: start.elapsed().as_secs_f64(),
        })
    }
}
