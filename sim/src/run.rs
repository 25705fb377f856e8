//! A simulation run: a case turned into a DEM state (insertion), stepped to the end time with
//! outputs at fixed intervals and a health check at each output.

use crate::bed::{measure_bed, BedMeasure};
use crate::case::Case;
use crate::checkpoint;
use crate::coupling::Coupling;
use crate::dem::clump::ClumpTemplate;
use crate::dem::contact::ContactMaterial;
use crate::dem::insert::{insert_random, InsertRegion};
use crate::dem::step_timing::StepTimes;
use crate::dem::walls::PipeWalls;
use crate::dem::{DemParams, DemState};
use crate::exchange_timing::ExchangeTimes;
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
    /// The state became unphysical (NaN, overlap, element outside the pipe, diverging
    /// pressure solve).
    BlowUp {
        time_s: f64,
        /// The element at fault, when one is.
        element: Option<usize>,
        cause: String,
        /// Time of the last good checkpoint, kept in RUN/checkpoint.
        last_checkpoint_s: Option<f64>,
    },
    /// A checkpoint that cannot be read or does not fit the run directory.
    Checkpoint(String),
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
            SimError::BlowUp {
                time_s,
                element,
                cause,
                last_checkpoint_s,
            } => {
                write!(f, "simulation blew up at t = {time_s:.6} s")?;
                if let Some(e) = element {
                    write!(f, ", element {e}")?;
                }
                write!(f, ": {cause}")?;
                if let Some(t) = last_checkpoint_s {
                    write!(f, " (the last good checkpoint, t = {t:.6} s, is kept in RUN/checkpoint)")?;
                }
                Ok(())
            }
            SimError::Checkpoint(m) => f.write_str(m),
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

/// How `threads` are spent: the DEM's worker count, and whether the fluid step runs on a
/// thread of its own beside the DEM (with the fluid on and two threads or more, one goes to the
/// fluid: the DEM then gets `threads − 1`). `threads = 0` picks the default: 2 with the fluid
/// on (1 on a one-core machine), 1 without — the fastest on two cores, and a coupled run gives
/// the same output with 1 thread or 2.
pub fn split_threads(case: &Case, threads: usize) -> (usize, bool) {
    let threads = match threads {
        0 if case.fluid.enabled => {
            std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
        }
        0 => 1,
        t => t,
    };
    if case.fluid.enabled && threads >= 2 {
        (threads - 1, true)
    } else {
        (threads, false)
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
        added_mass_factor: if case.fluid.enabled {
            1.0 + case.fluid.added_mass_coefficient * case.fluid.density / p.density
        } else {
            1.0
        },
    }
}

/// A running simulation.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Simulation {
    pub case: Case,
    pub dem: DemState,
    /// The fluid, when `fluid.enabled`.
    pub fluid: Option<Coupling>,
    /// Whether the fluid step may run on its own thread beside the DEM ([`split_threads`]; not
    /// checkpointed: set from the thread count at every start), and whether it does.
    #[serde(skip)]
    fluid_thread: bool,
    #[serde(skip)]
    overlap: OverlapChoice,
    /// The exchanges' parts timed since the start of this call (not checkpointed).
    #[serde(skip)]
    exchange_times: ExchangeTimes,
}

/// Whether the fluid step runs beside the DEM, chosen by timing both ways: it pays where the
/// DEM's share of an exchange is large (duo300 on its paper grid: 1.4–1.6× faster here), and
/// costs where the fluid step dominates and the second vCPU slows the first (the demo case:
/// 1.35× slower when forced). Both ways give the same bits, so the choice changes only the
/// wall time. Exchanges alternate between the two until each way has
/// [`OverlapChoice::TRIAL`] timings; the faster by the median is kept (beside only when at
/// least 5 % faster), and the trial is repeated every [`OverlapChoice::RETRIAL`] exchanges as
/// the bed and the machine's load change.
#[derive(Debug, Clone, Default)]
struct OverlapChoice {
    /// Per way (one after the other, beside): wall seconds of the exchanges timed in the
    /// current trial.
    trial: [Vec<f64>; 2],
    /// The way chosen and the exchanges left before the next trial (`None` while trying).
    chosen: Option<(bool, u32)>,
}

impl OverlapChoice {
    const TRIAL: usize = 16;
    const RETRIAL: u32 = 2000;
    const MARGIN: f64 = 0.95;

    /// Whether the next exchange's fluid step runs beside the DEM.
    fn beside(&self) -> bool {
        match self.chosen {
            Some((beside, _)) => beside,
            None => self.trial[1].len() < self.trial[0].len(),
        }
    }

    /// Counts a full exchange interval that took `wall_s` one way or the other.
    fn record(&mut self, beside: bool, wall_s: f64) {
        match &mut self.chosen {
            Some((_, left)) => {
                *left = left.saturating_sub(1);
                if *left == 0 {
                    *self = OverlapChoice::default();
                }
            }
            None => {
                self.trial[usize::from(beside)].push(wall_s);
                if self.trial.iter().all(|t| t.len() >= Self::TRIAL) {
                    // Medians, and beside only when clearly faster: single exchanges'
                    // timings jump with the machine's other work.
                    let [one, two] = self.trial.clone().map(|mut t| {
                        t.sort_by(f64::total_cmp);
                        t[t.len() / 2]
                    });
                    self.chosen = Some((two < Self::MARGIN * one, Self::RETRIAL));
                }
            }
        }
    }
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
    /// Wall time of the DEM steps by phase over this call (on the DEM's thread).
    pub dem_phases: StepTimes,
    /// Wall time of the fluid exchanges' parts over this call (none without fluid).
    pub exchanges: ExchangeTimes,
}

impl Simulation {
    /// Builds the DEM of `case` and inserts its elements (seeded, without overlap).
    pub fn new(case: &Case, threads: usize) -> Result<Self, SimError> {
        let p = &case.particles;
        let (dem_threads, fluid_thread) = split_threads(case, threads);
        let mut dem = DemState::new(dem_params(case, dem_threads));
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
            fluid_thread,
            overlap: OverlapChoice::default(),
            exchange_times: ExchangeTimes::default(),
        })
    }

    /// Sets `time.coupling_interval` (DEM steps per fluid step) and the fluid step with it,
    /// from the next exchange on; the flow field carries over.
    pub fn set_coupling_interval(&mut self, steps: usize) {
        self.case.time.coupling_interval = steps.max(1);
        if let Some(fluid) = self.fluid.as_mut() {
            fluid.flow.params.dt_s = self.case.time.fluid_dt_s();
        }
    }

    /// Inlet mean velocity at time `t_s` (see [`Case::inlet_velocity_m_s`]).
    pub fn inlet_velocity(&self, t_s: f64) -> f64 {
        self.case.inlet_velocity_m_s(t_s)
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
    ///
    /// With a fluid thread ([`split_threads`]) the fluid step of an exchange may run on it
    /// while the DEM steps on to the next exchange (where timing shows that this is faster:
    /// [`OverlapChoice`]): the DEM reads only the forces the exchange took from the flow
    /// before that step (CFDEM's sequence), and the next exchange waits for it. The result is
    /// the same, bit for bit, as stepping one after the other.
    pub fn advance(&mut self, n: u64) {
        let every = self.case.time.coupling_interval.max(1) as u64;
        let mut left = n;
        while left > 0 {
            // The inlet velocity only where an exchange takes it (not every DEM step).
            let exchange = (self.fluid.is_some() && self.dem.steps.is_multiple_of(every))
                .then(|| self.inlet_velocity(self.dem.time_s));
            let (Some(fluid), Some(u_in)) = (self.fluid.as_mut(), exchange) else {
                let Some(fluid) = self.fluid.as_ref() else {
                    // Dry: nothing to set between the steps.
                    self.dem.run_steps(left);
                    break;
                };
                fluid.apply_forces(&mut self.dem);
                self.dem.step();
                left -= 1;
                continue;
            };
            // From this exchange to the next one, or as far as asked.
            let chunk = left.min(every);
            let beside = self.fluid_thread && self.overlap.beside();
            let start = Instant::now();
            // The fluid's thread is idle while the exchange reads the new flow: it reads half
            // the cells (the same readings as one thread, cell by cell).
            let read_threads = if self.fluid_thread { 2 } else { 1 };
            let input = fluid.forces_from_flow(&mut self.dem, u_in, read_threads);
            let forces_s = start.elapsed().as_secs_f64();
            // Beside a running fluid step, the DEM's thread also spreads the spheres for the
            // next exchange when its steps end there.
            let (fluid_step, held, ahead) = fluid.fluid_step(input, beside && chunk == every);
            let dem = &mut self.dem;
            let dem_steps = move || {
                let t = Instant::now();
                for k in 0..chunk {
                    if k > 0 {
                        held.apply(dem);
                    }
                    dem.step();
                }
                if let Some(ahead) = ahead {
                    ahead.spread(dem);
                }
                t.elapsed().as_secs_f64()
            };
            let timed_fluid_step = move || {
                let t = Instant::now();
                fluid_step.run();
                t.elapsed().as_secs_f64()
            };
            let (fluid_s, dem_s) = if beside {
                std::thread::scope(|scope| {
                    let fluid = scope.spawn(timed_fluid_step);
                    let dem_s = dem_steps();
                    match fluid.join() {
                        Ok(fluid_s) => (fluid_s, dem_s),
                        Err(panic) => std::panic::resume_unwind(panic),
                    }
                })
            } else {
                (timed_fluid_step(), dem_steps())
            };
            let wall_s = start.elapsed().as_secs_f64();
            if self.fluid_thread && chunk == every {
                self.overlap.record(beside, wall_s);
            }
            let t = &mut self.exchange_times;
            t.exchanges += 1;
            t.beside += u64::from(beside);
            t.forces_from_flow_s += forces_s;
            t.fluid_step_s += fluid_s;
            t.dem_steps_s += dem_s;
            t.wall_s += wall_s;
            left -= chunk;
        }
    }

    /// Checks for NaN, elements outside the pipe and overlaps beyond 5 % of a diameter.
    pub fn check_health(&self) -> Result<(), SimError> {
        let s = &self.dem.spheres;
        let r_pipe = 0.5 * self.case.pipe.diameter_m;
        let len = self.case.pipe.length_m;
        let blow = |k: usize, cause: String| SimError::BlowUp {
            time_s: self.dem.time_s,
            element: Some(s.body[k] as usize),
            cause,
            last_checkpoint_s: None,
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
        let (ov, element) = self.dem.max_relative_overlap();
        if ov > 0.05 {
            return Err(SimError::BlowUp {
                time_s: self.dem.time_s,
                element: Some(element),
                cause: format!(
                    "overlap of {:.1} % of a diameter (limit 5 %): time step too large?",
                    100.0 * ov
                ),
                last_checkpoint_s: None,
            });
        }
        if let Some(st) = self.fluid.as_ref().and_then(|f| f.last_solve) {
            // Converged solves end at the tolerance; a residual far above it is divergence.
            let limit = (1e3 * self.case.cfd.pressure_tolerance).max(1e-3);
            if st.relative_residual.is_nan() || st.relative_residual > limit {
                return Err(SimError::BlowUp {
                    time_s: self.dem.time_s,
                    element: None,
                    cause: format!(
                        "the pressure solve diverged (relative residual {:.2e} after {} iterations, limit {limit:.0e})",
                        st.relative_residual, st.iterations
                    ),
                    last_checkpoint_s: None,
                });
            }
        }
        Ok(())
    }

    /// Runs to `time.end_s`, writing outputs into `dir` (which must exist) every
    /// `time.output_interval_s` and a checkpoint every `output.checkpoint_s`; `progress` is
    /// called after each output.
    pub fn run_to_dir(
        &mut self,
        dir: &Path,
        case_toml: &str,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<RunSummary, SimError> {
        let c = &self.case;
        let mut out = RunWriter::create(dir, case_toml, c.output.vtk, c.output.spheres_csv)?;
        let bed = self.bed();
        out.write_frame(
            &self.dem,
            c.particles.shape.name(),
            &bed,
            self.pressure_drop_pa(),
        )?;
        self.write_fluid_if_due(&mut out, 0)?;
        checkpoint::save(dir, self, 0, &out.state()?)?;
        self.continue_in_dir(dir, out, 0, progress)
    }

    /// Writes the fluid fields when the run has a fluid, `output.vtk` and `output.fluid_vtk_s`
    /// are on and `done` steps is a multiple of the fluid-file interval (a whole number of
    /// output intervals).
    fn write_fluid_if_due(&self, out: &mut RunWriter, done: u64) -> std::io::Result<()> {
        let o = &self.case.output;
        let (Some(fluid), true) = (self.fluid.as_ref(), o.vtk && o.fluid_vtk_s > 0.0) else {
            return Ok(());
        };
        let t = &self.case.time;
        let per_output = ((t.output_interval_s / t.dem_dt_s).round() as u64).max(1);
        let outputs = ((o.fluid_vtk_s / t.output_interval_s).round() as u64).max(1);
        if done.is_multiple_of(per_output * outputs) {
            out.write_fluid(self.dem.time_s, &fluid.flow, self.case.fluid.density)?;
        }
        Ok(())
    }

    /// Reopens a run directory at its last checkpoint: the simulation, its writer and the
    /// steps done. `Ok(None)` when the run has no checkpoint yet (start it again).
    /// `threads` replaces the thread count (the same count gives identical output).
    pub fn resume_dir(
        dir: &Path,
        threads: usize,
    ) -> Result<Option<(Simulation, RunWriter, u64)>, SimError> {
        let Some(ck) = checkpoint::load(dir).map_err(SimError::Checkpoint)? else {
            return Ok(None);
        };
        let mut sim = ck.sim;
        let (dem_threads, fluid_thread) = split_threads(&sim.case, threads);
        sim.dem.set_threads(dem_threads);
        sim.fluid_thread = fluid_thread;
        let out = RunWriter::resume(dir, &ck.writer, sim.case.output.vtk).map_err(|e| {
            SimError::Checkpoint(format!(
                "{}: cannot reopen the run tables: {e}",
                dir.display()
            ))
        })?;
        Ok(Some((sim, out, ck.done_steps)))
    }

    /// Goes on from `done` steps with the tables of `out`, to `time.end_s`.
    pub fn continue_in_dir(
        &mut self,
        dir: &Path,
        mut out: RunWriter,
        mut done: u64,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<RunSummary, SimError> {
        let start = Instant::now();
        let first = done;
        let c = &self.case;
        let dt = c.time.dem_dt_s;
        let total = (c.time.end_s / dt).round() as u64;
        let every = ((c.time.output_interval_s / dt).round() as u64).max(1);
        // 0 = a checkpoint only at the end.
        let ck_every = if c.output.checkpoint_s > 0.0 {
            ((c.output.checkpoint_s / dt).round() as u64).max(1)
        } else {
            u64::MAX
        };
        let kind = c.particles.shape.name();
        let end_s = c.time.end_s;
        let mut last_ck = (done, self.dem.time_s);
        let mut bed = self.bed();
        // The phase clock costs ≈ 0.1 µs of a 40–60 µs step and changes no result.
        self.dem.time_phases(true);
        while done < total {
            // Outputs stay on the grid of multiples of `every`, also after a resume.
            let n = (every - done % every).min(total - done);
            self.advance(n);
            done += n;
            self.check_health().map_err(|e| match e {
                SimError::BlowUp {
                    time_s,
                    element,
                    cause,
                    ..
                } => SimError::BlowUp {
                    time_s,
                    element,
                    cause,
                    last_checkpoint_s: Some(last_ck.1),
                },
                other => other,
            })?;
            bed = self.bed();
            let dp = self.pressure_drop_pa();
            out.write_frame(&self.dem, kind, &bed, dp)?;
            self.dem.reset_wall_force_mean();
            self.write_fluid_if_due(&mut out, done)?;
            if done - last_ck.0 >= ck_every {
                checkpoint::save(dir, self, done, &out.state()?)?;
                last_ck = (done, self.dem.time_s);
            }
            progress(&Progress {
                time_s: self.dem.time_s,
                end_s,
                bed,
                pressure_drop_pa: dp,
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        if last_ck.0 != done {
            checkpoint::save(dir, self, done, &out.state()?)?;
        }
        out.finish()?;
        Ok(RunSummary {
            bed,
            steps: done - first,
            wall_s: start.elapsed().as_secs_f64(),
            dem_phases: self.dem.step_times.take().unwrap_or_default(),
            exchanges: std::mem::take(&mut self.exchange_times),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{OverlapChoice, Simulation};

    /// A new coupling interval sets the fluid step to interval × DEM step.
    #[test]
    fn the_coupling_interval_sets_the_fluid_step() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cases/default.toml");
        let case = crate::case_file::load_case(&path, &["time.coupling_interval=50".into()])
            .expect("the default case loads");
        let mut sim = Simulation::new(&case, 1).expect("the default case builds");
        let dt_of = |sim: &Simulation| sim.fluid.as_ref().map(|f| f.flow.params.dt_s);
        assert_eq!(dt_of(&sim), Some(50.0 * case.time.dem_dt_s));
        sim.set_coupling_interval(20);
        assert_eq!(sim.case.time.coupling_interval, 20);
        assert_eq!(dt_of(&sim), Some(20.0 * case.time.dem_dt_s));
    }

    /// Feeds `n` exchanges that take `one_s` one after the other and `beside_s` beside.
    fn feed(choice: &mut OverlapChoice, n: usize, one_s: f64, beside_s: f64) {
        for _ in 0..n {
            let beside = choice.beside();
            choice.record(beside, if beside { beside_s } else { one_s });
        }
    }

    #[test]
    fn the_fluid_step_goes_beside_the_dem_only_when_clearly_faster() {
        let mut c = OverlapChoice::default();
        // The trial alternates, starting one after the other.
        assert!(!c.beside());
        feed(&mut c, 2 * OverlapChoice::TRIAL, 0.040, 0.030);
        assert!(c.beside(), "25 % faster beside: kept");
        let mut c = OverlapChoice::default();
        feed(&mut c, 2 * OverlapChoice::TRIAL, 0.040, 0.039);
        assert!(
            !c.beside(),
            "2.5 % faster beside: within the noise, not taken"
        );
        // An outlier does not decide it: medians.
        let mut c = OverlapChoice::default();
        c.record(false, 1.0);
        feed(&mut c, 2 * OverlapChoice::TRIAL - 1, 0.040, 0.045);
        assert!(!c.beside());
        // After RETRIAL exchanges the ways are timed again.
        feed(&mut c, OverlapChoice::RETRIAL as usize, 0.040, 0.030);
        assert!(c.chosen.is_none());
        feed(&mut c, 2 * OverlapChoice::TRIAL, 0.040, 0.030);
        assert!(c.beside());
    }
}
