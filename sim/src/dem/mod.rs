//! DEM of rigid clumps of spheres (LIGGGHTS semantics, ARCHITECTURE.md §5): velocity Verlet
//! for translation, a symplectic splitting for rotation with the full principal inertia,
//! Hertz–Mindlin contacts between spheres of different bodies and with the pipe walls,
//! linked-cell neighbour search, gravity and an external force per sphere (the fluid).
//!
//! State is structure-of-arrays; [`DemState::step`] advances one time step.

mod aos_lanes;
pub mod clump;
pub mod contact;
pub mod contact_batch;
pub mod insert;
mod integrate;
pub mod kick_lanes;
pub mod neighbor;
pub mod rotation;
pub mod simd;
pub mod step_timing;
pub mod walls;

use crate::team::SpinTeam;
use clump::ClumpTemplate;
use contact::ContactMaterial;
use contact_batch::{
    pair_r_eff, restage_pair, result_in, staged_radius_sum, ContactBatch, StagedContact,
};
use integrate::{BodyKind, BodyRange};
use nalgebra::{UnitQuaternion, Vector3};
use neighbor::{Domain, NeighborList};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use step_timing::{Lap, Phase, StepTimes};
use walls::{PipeWalls, Wall, WALLS};

/// Parameters of the DEM. `Default` is the paper's aluminium beads in the 25.4 mm pipe.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DemParams {
    /// Time step (s). Paper: 1e-6.
    pub dt_s: f64,
    /// Gravity (m/s²). Default (0, 0, −9.81).
    pub gravity: Vector3<f64>,
    /// Particle–particle contact material.
    pub pp: ContactMaterial,
    /// Particle–wall contact material.
    pub pw: ContactMaterial,
    /// Pipe walls.
    pub walls: PipeWalls,
    /// Neighbour skin (m). Default 0.6 mm, as the LIGGGHTS benchmark input.
    pub skin_m: f64,
    /// Worker threads for the force loop (1 = serial). Same count → identical results.
    pub threads: usize,
    /// Added-mass factor 1 + C ρ_f/ρ_p that divides every body's translational and angular
    /// momentum update (LIGGGHTS `fix multisphere … CAddRhoFluid`; the fluid-acceleration
    /// part C ρ_f V Du/Dt comes in the external force). Default 1: no fluid.
    pub added_mass_factor: f64,
}

impl Default for DemParams {
    fn default() -> Self {
        DemParams {
            dt_s: 1.0e-6,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            pp: ContactMaterial::new(71e9, 0.34, 0.5, 0.5, 0.0),
            pw: ContactMaterial::new(71e9, 0.34, 0.5, 0.9, 0.0),
            walls: PipeWalls {
                radius_m: 0.0127,
                top_m: 0.55,
                top: true,
            },
            skin_m: 0.6e-3,
            threads: 1,
            added_mass_factor: 1.0,
        }
    }
}

/// Rigid bodies (one per element).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Bodies {
    /// Index into [`DemState::templates`].
    pub template: Vec<u16>,
    /// Centre of mass (m).
    pub pos: Vec<Vector3<f64>>,
    /// Velocity (m/s).
    pub vel: Vec<Vector3<f64>>,
    /// Orientation, body → space.
    pub quat: Vec<UnitQuaternion<f64>>,
    /// Angular momentum about the centre of mass, space frame (kg·m²/s).
    pub ang_mom: Vec<Vector3<f64>>,
    /// Angular velocity, space frame (rad/s); derived from `ang_mom`.
    pub omega: Vec<Vector3<f64>>,
    /// Total force of the last step (N).
    pub force: Vec<Vector3<f64>>,
    /// Total torque about the centre of mass of the last step (N·m).
    pub torque: Vec<Vector3<f64>>,
    /// First sphere of each body; spheres of a body are contiguous.
    pub first_sphere: Vec<u32>,
}

/// Spheres (the constituents of the bodies).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Spheres {
    /// Owning body.
    pub body: Vec<u32>,
    /// Centre relative to the body's centre of mass, body frame (m).
    pub offset: Vec<Vector3<f64>>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Centre (m), updated every step.
    pub pos: Vec<Vector3<f64>>,
    /// Velocity of the centre (m/s).
    pub vel: Vec<Vector3<f64>>,
    /// Centre relative to the body's centre of mass, space frame (m).
    pub arm: Vec<Vector3<f64>>,
    /// Contact force of the last step (N).
    pub force: Vec<Vector3<f64>>,
    /// Contact torque about the sphere centre of the last step (N·m).
    pub torque: Vec<Vector3<f64>>,
    /// External force set by the caller (the fluid), applied at the centre (N).
    pub ext_force: Vec<Vector3<f64>>,
    /// Tangential history with the cylinder, bottom and top walls (m).
    pub wall_shear: Vec<[Vector3<f64>; WALLS]>,
}

/// The whole DEM state.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DemState {
    pub params: DemParams,
    pub templates: Vec<ClumpTemplate>,
    pub bodies: Bodies,
    pub spheres: Spheres,
    pub neighbors: NeighborList,
    /// Simulated time (s).
    pub time_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Time and step count when the time step was last set (time = origin + steps × dt).
    pub time_origin_s: f64,
    pub steps_origin: u64,
    /// Per-thread force-loop buffers (reused every step; hold nothing between steps).
    #[serde(skip)]
    scratch: Vec<ForceScratch>,
    /// Mass of each sphere's body (kg), refreshed at every neighbour rebuild.
    #[serde(skip)]
    sphere_mass: Vec<f64>,
    /// m* = m_i m_j / (m_i + m_j) of each listed pair (kg), refreshed with the list.
    #[serde(skip)]
    pair_m_eff: Vec<f64>,
    /// Spheres within reach of a wall until the next neighbour rebuild (ascending).
    #[serde(skip)]
    wall_reach: WallReach,
    /// Worker threads when `params.threads > 1` (started again after a resume).
    #[serde(skip)]
    team: Option<Arc<SpinTeam>>,
    /// Sum of the walls' forces over the steps since the last
    /// [`DemState::reset_wall_force_mean`] (N), and those steps. Not in checkpoints: the run
    /// resets them at every output, and checkpoints are written right after one.
    #[serde(skip)]
    wall_force_sum: [Vector3<f64>; WALLS],
    #[serde(skip)]
    wall_force_steps: u64,
    /// Wall time per phase of the steps since [`DemState::time_phases`] turned it on.
    #[serde(skip)]
    pub step_times: Option<StepTimes>,
}

impl DemState {
    pub fn new(params: DemParams) -> Self {
        let skin = params.skin_m;
        DemState {
            params,
            templates: Vec::new(),
            bodies: Bodies::default(),
            spheres: Spheres::default(),
            neighbors: NeighborList::new(skin),
            time_s: 0.0,
            steps: 0,
            time_origin_s: 0.0,
            steps_origin: 0,
            scratch: Vec::new(),
            sphere_mass: Vec::new(),
            pair_m_eff: Vec::new(),
            wall_reach: WallReach::default(),
            team: None,
            wall_force_sum: [Vector3::zeros(); WALLS],
            wall_force_steps: 0,
            step_times: None,
        }
    }

    /// Starts (afresh) or stops timing the phases of each step ([`DemState::step_times`]).
    pub fn time_phases(&mut self, on: bool) {
        self.step_times = on.then(StepTimes::default);
    }

    /// Sets the worker thread count (a team of a different size is started when needed).
    pub fn set_threads(&mut self, threads: usize) {
        let threads = threads.max(1);
        if threads != self.params.threads {
            self.team = None;
        }
        self.params.threads = threads;
    }

    /// Registers a clump template; returns its index.
    pub fn add_template(&mut self, t: ClumpTemplate) -> u16 {
        self.templates.push(t);
        (self.templates.len() - 1) as u16
    }

    /// Adds a body of template `t` at `pos` with orientation `q`, velocity and angular velocity.
    pub fn add_body(
        &mut self,
        t: u16,
        pos: Vector3<f64>,
        q: UnitQuaternion<f64>,
        vel: Vector3<f64>,
        omega: Vector3<f64>,
    ) -> usize {
        let tpl = &self.templates[t as usize];
        let b = &mut self.bodies;
        let id = b.pos.len();
        // L = R I Rᵀ ω.
        let l_body = tpl
            .inertia
            .component_mul(&q.inverse_transform_vector(&omega));
        b.template.push(t);
        b.pos.push(pos);
        b.vel.push(vel);
        b.quat.push(q);
        b.ang_mom.push(q.transform_vector(&l_body));
        b.omega.push(omega);
        b.force.push(Vector3::zeros());
        b.torque.push(Vector3::zeros());
        b.first_sphere.push(self.spheres.body.len() as u32);
        let s = &mut self.spheres;
        for off in &tpl.offsets {
            let arm = q.transform_vector(off);
            s.body.push(id as u32);
            s.offset.push(*off);
            s.radius.push(tpl.radius_m);
            s.pos.push(pos + arm);
            s.vel.push(vel + omega.cross(&arm));
            s.arm.push(arm);
            s.force.push(Vector3::zeros());
            s.torque.push(Vector3::zeros());
            s.ext_force.push(Vector3::zeros());
            s.wall_shear.push([Vector3::zeros(); WALLS]);
        }
        self.neighbors.invalidate();
        id
    }

    pub fn body_count(&self) -> usize {
        self.bodies.pos.len()
    }

    pub fn sphere_count(&self) -> usize {
        self.spheres.pos.len()
    }

    /// Spheres of body `b`.
    pub fn body_spheres(&self, b: usize) -> std::ops::Range<usize> {
        let start = self.bodies.first_sphere[b] as usize;
        let end = self
            .bodies
            .first_sphere
            .get(b + 1)
            .map_or(self.sphere_count(), |&e| e as usize);
        start..end
    }

    pub fn body_mass(&self, b: usize) -> f64 {
        self.templates[self.bodies.template[b] as usize].mass_kg
    }

    /// One DEM step (velocity Verlet): half kick, drift, contact forces at the new positions,
    /// half kick.
    pub fn step(&mut self) {
        let dt = self.params.dt_s;
        let mut lap = Lap::start(self.step_times.is_some());
        let kinds = self.body_kinds();
        let moved_far = self.kick_drift_as(dt, &kinds);
        lap.done(&mut self.step_times, Phase::KickDrift);
        self.keep_neighbors(moved_far);
        lap.done(&mut self.step_times, Phase::Neighbors);
        self.compute_forces();
        lap.done(&mut self.step_times, Phase::Forces);
        self.add_wall_forces();
        self.finish_step_as(0.5 * dt, &kinds);
        lap.done(&mut self.step_times, Phase::FinalKick);
        if let Some(t) = self.step_times.as_mut() {
            t.steps += 1;
        }
        self.count_step();
    }

    /// `n` steps, the same bits as `n` calls of [`Self::step`]: each step's final kick and the
    /// next one's kick-drift run in one pass over the bodies (one hand-over to the workers
    /// instead of two, the bodies read once). Nothing can be changed between these steps, so
    /// a caller that sets forces every step (the fluid's) calls [`Self::step`]. With the phase
    /// clock on ([`Self::time_phases`]), step by step.
    pub fn run_steps(&mut self, n: u64) {
        if n == 0 {
            return;
        }
        if self.step_times.is_some() {
            for _ in 0..n {
                self.step();
            }
            return;
        }
        let dt = self.params.dt_s;
        let kinds = self.body_kinds();
        let moved_far = self.kick_drift_as(dt, &kinds);
        self.keep_neighbors(moved_far);
        for k in 1..=n {
            self.compute_forces();
            self.add_wall_forces();
            if k == n {
                self.finish_step_as(0.5 * dt, &kinds);
                self.count_step();
            } else {
                let moved_far = self.finish_kick_drift_as(dt, &kinds);
                self.count_step();
                self.keep_neighbors(moved_far);
            }
        }
    }

    /// Rebuilds the neighbour list when a sphere moved past half its skin (or there is none).
    fn keep_neighbors(&mut self, moved_far: bool) {
        if moved_far || !self.neighbors.lists(self.spheres.pos.len()) {
            self.rebuild_neighbors();
        }
    }

    /// Adds the latest force evaluation's wall forces to the running mean's sums.
    fn add_wall_forces(&mut self) {
        let walls = self.wall_forces_n();
        for (sum, f) in self.wall_force_sum.iter_mut().zip(walls) {
            *sum += f;
        }
        self.wall_force_steps += 1;
    }

    /// Counts a finished step and sets the time from the count.
    fn count_step(&mut self) {
        let dt = self.params.dt_s;
        self.steps += 1;
        // Step count × dt: no round-off drift over millions of steps. When 1/dt is an
        // integer (1e-6 s → 1e6), divide by it so output times print as 0.2, not 0.19999….
        let n = (self.steps - self.steps_origin) as f64;
        let per_s = (1.0 / dt).round();
        let elapsed = if ((1.0 / dt) / per_s - 1.0).abs() < 1e-12 {
            n / per_s
        } else {
            n * dt
        };
        self.time_s = self.time_origin_s + elapsed;
    }

    /// Recomputes sphere positions/velocities and forces without moving anything (after
    /// bodies were placed or edited by hand).
    pub fn refresh(&mut self) {
        self.kick_drift(0.0);
        self.rebuild_neighbors();
        self.compute_forces();
        self.finish_step(0.0);
    }

    /// Mass of each sphere's body, looked up once instead of per contact.
    fn refresh_sphere_mass(&mut self) {
        let (b, t) = (&self.bodies, &self.templates);
        self.sphere_mass.clear();
        self.sphere_mass.extend(
            self.spheres
                .body
                .iter()
                .map(|&k| t[b.template[k as usize] as usize].mass_kg),
        );
    }

    fn rebuild_neighbors(&mut self) {
        self.refresh_sphere_mass();
        let dom = Domain {
            half_width_m: self.params.walls.radius_m,
            length_m: self.params.walls.top_m,
        };
        self.neighbors.build(
            &self.spheres.pos,
            &self.spheres.radius,
            &self.spheres.body,
            dom,
        );
        self.refresh_pair_m_eff();
    }

    /// Effective mass of each listed pair: one division per pair and rebuild instead of
    /// per contact and step.
    fn refresh_pair_m_eff(&mut self) {
        let (nl, m) = (&self.neighbors, &self.sphere_mass);
        self.pair_m_eff.clear();
        for i in 0..nl.start.len().saturating_sub(1) {
            let mi = m[i];
            self.pair_m_eff
                .extend(nl.partner[nl.start[i]..nl.start[i + 1]].iter().map(|&j| {
                    let mj = m[j as usize];
                    mi * mj * (1.0 / (mi + mj))
                }));
        }
    }

    /// First half of velocity Verlet for every body, then its spheres' positions and
    /// velocities (with ω at the half step). Bodies are independent: with several threads,
    /// each takes a contiguous range of bodies and their spheres.
    fn kick_drift(&mut self, dt: f64) {
        self.kick_drift_as(dt, &self.body_kinds());
    }

    /// Each template's path through the kick-drift and the final kick.
    fn body_kinds(&self) -> Vec<BodyKind> {
        self.templates.iter().map(BodyKind::of).collect()
    }

    /// [`Self::kick_drift`] with each template's path given (tests force the general one).
    /// Each worker then checks its spheres against the neighbour list's reference
    /// positions while they are in its cache: true when one moved more than skin/2
    /// ([`NeighborList::needs_rebuild`]'s test, on the threads).
    fn kick_drift_as(&mut self, dt: f64, kinds: &[BodyKind]) -> bool {
        let threads = self.params.threads.max(1);
        let chunks = BodyRange::split(&mut self.bodies, &mut self.spheres, threads);
        let (templates, nl) = (&self.templates, &self.neighbors);
        let inv_added = 1.0 / self.params.added_mass_factor;
        let moved_far = AtomicBool::new(false);
        run_chunks(&mut self.team, threads, chunks, |c| {
            c.kick_drift(templates, kinds, dt, inv_added);
            if nl.moved_far(c.s_first, c.spos) {
                moved_far.store(true, Ordering::Relaxed);
            }
        });
        moved_far.into_inner()
    }

    /// Sums the force-loop buffers per sphere (fixed order: deterministic for a given thread
    /// count), totals per body with gravity and the external force, then the second half
    /// kick by `h` and ω at the full step — in parallel over body ranges.
    fn finish_step(&mut self, h: f64) {
        self.finish_step_as(h, &self.body_kinds());
    }

    /// [`Self::finish_step`] with each template's path given (tests force the general one).
    fn finish_step_as(&mut self, h: f64, kinds: &[BodyKind]) {
        let threads = self.params.threads.max(1);
        let chunks = BodyRange::split(&mut self.bodies, &mut self.spheres, threads);
        let (templates, scratch, g) = (&self.templates, &self.scratch, self.params.gravity);
        let h_kick = h / self.params.added_mass_factor;
        run_chunks(&mut self.team, threads, chunks, |c| {
            c.finish(templates, kinds, scratch, g, h_kick)
        });
    }

    /// This step's final kick ([`Self::finish_step_as`] by dt/2) and the next step's
    /// kick-drift ([`Self::kick_drift_as`]) in one hand-over to the workers and one pass over
    /// the bodies: the same bits. True as [`Self::kick_drift_as`].
    fn finish_kick_drift_as(&mut self, dt: f64, kinds: &[BodyKind]) -> bool {
        let threads = self.params.threads.max(1);
        let chunks = BodyRange::split(&mut self.bodies, &mut self.spheres, threads);
        let (templates, scratch, g) = (&self.templates, &self.scratch, self.params.gravity);
        let nl = &self.neighbors;
        let added = self.params.added_mass_factor;
        let (h_final, inv_added) = (0.5 * dt / added, 1.0 / added);
        let moved_far = AtomicBool::new(false);
        run_chunks(&mut self.team, threads, chunks, |c| {
            c.finish_kick_drift(templates, kinds, scratch, g, h_final, dt, inv_added);
            if nl.moved_far(c.s_first, c.spos) {
                moved_far.store(true, Ordering::Relaxed);
            }
        });
        moved_far.into_inner()
    }

    /// Contact forces on every sphere, then the totals per body (with gravity and the
    /// external force).
    fn compute_forces(&mut self) {
        let n = self.sphere_count();
        if self.sphere_mass.len() != n {
            self.refresh_sphere_mass();
        }
        if self.pair_m_eff.len() != self.neighbors.partner.len() {
            self.refresh_pair_m_eff();
        }
        // The margin is the list's own skin, the one its rebuilds are judged by.
        self.wall_reach.refresh(
            self.neighbors.builds,
            &self.params.walls,
            &self.spheres,
            self.neighbors.skin_m,
        );
        let threads = self.params.threads.max(1);
        if self.scratch.len() != threads {
            self.scratch = vec![ForceScratch::default(); threads];
        }
        // Split spheres into `threads` ranges with about equal numbers of pairs.
        let nl = &mut self.neighbors;
        let total = nl.len() + n;
        let mut bounds = vec![0usize; threads + 1];
        let mut t = 1;
        for i in 0..n {
            if t < threads && nl.start[i] + i >= total * t / threads {
                bounds[t] = i;
                t += 1;
            }
        }
        for b in bounds.iter_mut().skip(t) {
            *b = n;
        }
        bounds[threads] = n;

        let ctx = ForceContext {
            params: &self.params,
            sphere_mass: &self.sphere_mass,
            pair_m_eff: &self.pair_m_eff,
            omega: &self.bodies.omega,
            sph_body: &self.spheres.body,
            radius: &self.spheres.radius,
            pos: &self.spheres.pos,
            vel: &self.spheres.vel,
            start: &nl.start,
            partner: &nl.partner,
            wall_reach: &self.wall_reach.spheres,
            builds: nl.builds,
        };
        // Hand each worker its own slices of pair and wall histories.
        let mut shear_rest: &mut [Vector3<f64>] = &mut nl.shear;
        let mut wall_rest: &mut [[Vector3<f64>; WALLS]] = &mut self.spheres.wall_shear;
        let mut jobs = Vec::with_capacity(threads);
        let mut consumed_pairs = 0;
        for (w, buf) in self.scratch.iter_mut().enumerate() {
            let (lo, hi) = (bounds[w], bounds[w + 1]);
            let pair_hi = ctx.start[hi];
            let (mine, rest) = shear_rest.split_at_mut(pair_hi - consumed_pairs);
            shear_rest = rest;
            consumed_pairs = pair_hi;
            let (wmine, wrest) = wall_rest.split_at_mut(hi - lo);
            wall_rest = wrest;
            jobs.push((lo, hi, mine, wmine, buf));
        }
        run_chunks(&mut self.team, threads, jobs, |(lo, hi, sh, wsh, buf)| {
            // The staging and the adding of results compiled for this CPU's SIMD too: the
            // scalar code in VEX form (three operands, fewer copies).
            simd::on_widest_simd(
                #[inline(always)]
                || ctx.run(*lo, *hi, sh, wsh, buf),
            )
        });
    }

    /// Force of each wall ([`Wall`] order: cylinder, distributor, top) on all spheres in the
    /// latest force evaluation (N). With the fluid's pressure drop it closes the bed's
    /// momentum balance: Δp A = buoyant weight + the walls' downward force.
    pub fn wall_forces_n(&self) -> [Vector3<f64>; WALLS] {
        let mut total = [Vector3::zeros(); WALLS];
        for buf in &self.scratch {
            for (t, f) in total.iter_mut().zip(&buf.wall_force) {
                *t += f;
            }
        }
        total
    }

    /// Mean force of each wall on all spheres over the steps since the last
    /// [`DemState::reset_wall_force_mean`] (N) — contact forces are impulsive, so a sample at
    /// one step says little; the latest force when no step was taken since.
    pub fn mean_wall_forces_n(&self) -> [Vector3<f64>; WALLS] {
        if self.wall_force_steps == 0 {
            return self.wall_forces_n();
        }
        let n = self.wall_force_steps as f64;
        self.wall_force_sum.map(|f| f / n)
    }

    /// Starts a new averaging interval of [`DemState::mean_wall_forces_n`].
    pub fn reset_wall_force_mean(&mut self) {
        self.wall_force_sum = [Vector3::zeros(); WALLS];
        self.wall_force_steps = 0;
    }

    /// Total kinetic energy, translational + rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        let b = &self.bodies;
        (0..b.pos.len())
            .map(|i| {
                let m = self.body_mass(i);
                0.5 * m * b.vel[i].norm_squared() + 0.5 * b.ang_mom[i].dot(&b.omega[i])
            })
            .sum()
    }

    /// Largest overlap between spheres of different bodies, relative to the smaller diameter.
    /// Largest overlap between listed sphere pairs as a fraction of the smaller diameter,
    /// with the element (body) of the first sphere of that pair.
    pub fn max_relative_overlap(&self) -> (f64, usize) {
        let s = &self.spheres;
        let nl = &self.neighbors;
        let (mut worst, mut element) = (0.0f64, 0usize);
        for i in 0..s.pos.len() {
            for k in nl.start[i]..nl.start[i + 1] {
                let j = nl.partner[k] as usize;
                let d = (s.pos[j] - s.pos[i]).norm();
                let ov = (s.radius[i] + s.radius[j] - d) / (2.0 * s.radius[i].min(s.radius[j]));
                if ov > worst {
                    (worst, element) = (ov, s.body[i] as usize);
                }
            }
        }
        (worst, element)
    }
}

/// Runs `f` on every chunk: in order on this thread when `threads == 1`, else chunk w on
/// worker w of the (lazily started) spin team.
fn run_chunks<C: Send>(
    team: &mut Option<Arc<SpinTeam>>,
    threads: usize,
    mut chunks: Vec<C>,
    f: impl Fn(&mut C) + Sync,
) {
    if threads == 1 {
        chunks.iter_mut().for_each(f);
        return;
    }
    let team = team
        .get_or_insert_with(|| Arc::new(SpinTeam::new(threads)))
        .clone();
    let chunks: Vec<Mutex<C>> = chunks.into_iter().map(Mutex::new).collect();
    team.run(&|w| {
        if let Some(c) = chunks.get(w) {
            f(&mut c.lock().unwrap_or_else(|e| e.into_inner()));
        }
    });
}

/// The spheres the force loop checks against the walls: those that could touch one before
/// the next neighbour rebuild (a sphere moves less than half the skin between rebuilds; the
/// margin is the whole skin). About half of a settled bed in the pipe.
#[derive(Debug, Clone, Default)]
struct WallReach {
    spheres: Vec<u32>,
    /// The neighbour build, walls and sphere count the list was made for.
    made_for: Option<(u64, PipeWalls, usize)>,
}

impl WallReach {
    /// Lists the spheres again when the neighbour list or the walls changed.
    fn refresh(&mut self, build: u64, walls: &PipeWalls, spheres: &Spheres, margin_m: f64) {
        let key = Some((build, *walls, spheres.pos.len()));
        if self.made_for == key {
            return;
        }
        self.spheres.clear();
        self.spheres.extend(
            (0..spheres.pos.len())
                .filter(|&i| walls.within_reach(&spheres.pos[i], spheres.radius[i], margin_m))
                .map(|i| i as u32),
        );
        self.made_for = key;
    }
}

/// Per-thread buffers of the force loop, reused every step. Aligned to two cache lines so
/// that one worker's pushes (which write the Vec lengths here) do not evict the line of the
/// next worker's buffer: false sharing doubled the force loop's cost on two threads.
#[derive(Debug, Clone, Default)]
#[repr(align(128))]
struct ForceScratch {
    /// Force and torque accumulated on each sphere, from sphere `from` on.
    acc: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// The worker's first sphere: it writes its own spheres and their partners j > i only,
    /// so `acc` below `from` is stale and never read (nor cleared).
    from: usize,
    /// Total force of each wall on this worker's spheres (N).
    wall_force: [Vector3<f64>; WALLS],
    /// This step's contacts: sphere pairs first, then wall contacts.
    batch: ContactBatch,
    /// Per contact: sphere i; j (pairs) or the wall (walls); and where its history lives,
    /// the pair index (pairs) or this worker's sphere (walls). One push per contact.
    who: Vec<[u32; 3]>,
    /// Sphere pairs at the head of `batch` and `who` (the pairs that touched at the last step).
    pairs: usize,
    /// The listed pairs that were apart at the last step.
    apart: Vec<ApartPair>,
    /// The neighbour list build and sphere range the staged pairs belong to.
    staged_for: Option<(u64, usize, usize)>,
    /// Steps before the next try to restage, and the wait after the next failed one.
    reuse_wait: u8,
    reuse_backoff: u8,
    /// Steps whose pairs were restaged (not staged afresh).
    restaged: u64,
}

/// A listed pair found apart at staging: spheres i < j and (r_i + r_j)² (m²), the squared
/// distance below which they touch.
#[derive(Debug, Clone, Copy)]
struct ApartPair {
    i: u32,
    j: u32,
    touch_d2_m2: f64,
}

/// Read-only view of what the force loop needs.
struct ForceContext<'a> {
    params: &'a DemParams,
    /// Mass of each sphere's body (kg).
    sphere_mass: &'a [f64],
    /// Effective mass of each listed pair (kg).
    pair_m_eff: &'a [f64],
    omega: &'a [Vector3<f64>],
    sph_body: &'a [u32],
    radius: &'a [f64],
    pos: &'a [Vector3<f64>],
    vel: &'a [Vector3<f64>],
    start: &'a [usize],
    partner: &'a [u32],
    /// Spheres within reach of a wall (ascending).
    wall_reach: &'a [u32],
    /// Neighbour list builds so far: staged pairs from another build are stale.
    builds: u64,
}

impl ForceContext<'_> {
    /// Stages every touching listed pair of spheres lo..hi, clears the histories of the
    /// others and notes them as apart.
    #[inline(always)]
    fn stage_pairs(&self, lo: usize, hi: usize, shear: &mut [Vector3<f64>], sc: &mut ForceScratch) {
        let pair_base = self.start[lo];
        let batch = &mut sc.batch;
        batch.clear();
        sc.who.clear();
        sc.apart.clear();
        for i in lo..hi {
            let (pi, ri, vi) = (self.pos[i], self.radius[i], self.vel[i]);
            let wi = self.omega[self.sph_body[i] as usize];
            for k in self.start[i]..self.start[i + 1] {
                let j = self.partner[k] as usize;
                debug_assert!(j > i, "the list holds pairs i < j (ForceScratch::from)");
                let d = self.pos[j] - pi;
                let rj = self.radius[j];
                let rsum = ri + rj;
                if d.norm_squared() >= rsum * rsum {
                    shear[k - pair_base] = Vector3::zeros();
                    sc.apart.push(ApartPair {
                        i: i as u32,
                        j: j as u32,
                        touch_d2_m2: rsum * rsum,
                    });
                    continue;
                }
                // Staged raw (and R*); `pair_forces` turns offset and radii into n, δ, arms.
                batch.push(&StagedContact {
                    n: d,
                    overlap_m: rsum,
                    arm_i_m: ri,
                    arm_j_m: rj,
                    r_eff_m: pair_r_eff(ri, rj, rsum),
                    m_eff_kg: self.pair_m_eff[k],
                    dv: self.vel[j] - vi,
                    w_i: wi,
                    w_j: self.omega[self.sph_body[j] as usize],
                    shear: shear[k - pair_base],
                });
                sc.who.push([i as u32, j as u32, (k - pair_base) as u32]);
            }
        }
        sc.pairs = batch.len();
    }

    /// Restages the pairs staged at the last step (their radii, m* and history are still in
    /// their lanes), with the same arithmetic as
    /// [`ForceContext::stage_pairs`]; false when a pair then apart touches now or one then
    /// touching is apart (nothing usable staged: `stage_pairs` must run).
    #[inline(always)]
    fn restage_pairs(&self, sc: &mut ForceScratch) -> bool {
        // Both lists run in ascending i: sphere i's values are loaded once for its pairs.
        // The radii's sums come from staging: the apart list's, and the touching pairs'
        // in their lanes.
        let mut cur = usize::MAX;
        let mut pi = Vector3::zeros();
        for a in &sc.apart {
            let (i, j) = (a.i as usize, a.j as usize);
            if i != cur {
                (cur, pi) = (i, self.pos[i]);
            }
            if (self.pos[j] - pi).norm_squared() < a.touch_d2_m2 {
                return false;
            }
        }
        cur = usize::MAX;
        let (mut vi, mut wi) = (Vector3::zeros(), Vector3::zeros());
        let blocks = sc.batch.blocks_mut();
        for (c, &[i, j, _]) in sc.who[..sc.pairs].iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            if i != cur {
                (cur, pi) = (i, self.pos[i]);
                (vi, wi) = (self.vel[i], self.omega[self.sph_body[i] as usize]);
            }
            let d = self.pos[j] - pi;
            let rsum = staged_radius_sum(blocks, c);
            if d.norm_squared() >= rsum * rsum {
                return false;
            }
            restage_pair(
                blocks,
                c,
                d,
                self.vel[j] - vi,
                wi,
                self.omega[self.sph_body[j] as usize],
            );
        }
        true
    }

    /// Pair and wall forces of spheres lo..hi into `sc.acc` (force, torque about the centre).
    /// Three stages: stage the contacts, run Hertz–Mindlin on all of them in one SIMD
    /// pass, then add the results to the spheres and write the histories back.
    #[inline(always)]
    fn run(
        &self,
        lo: usize,
        hi: usize,
        shear: &mut [Vector3<f64>],
        wall_shear: &mut [[Vector3<f64>; WALLS]],
        sc: &mut ForceScratch,
    ) {
        let dt = self.params.dt_s;
        // Each worker clears its own buffer (its lines stay in that core's cache), from its
        // first sphere on: it writes nothing below.
        sc.acc
            .resize(self.pos.len(), (Vector3::zeros(), Vector3::zeros()));
        sc.acc[lo..].fill((Vector3::zeros(), Vector3::zeros()));
        sc.from = lo;
        sc.wall_force = [Vector3::zeros(); WALLS];
        // In a bed at rest the touching pairs stay the same for tens of steps: those of the
        // last step are restaged in their lanes (radii, m* and history stay there) while no
        // pair has come into or out of contact. A moving bed changes its contacts every few
        // steps: after a failed try the next ones wait 1, 3, 7 … up to 15 steps.
        let key = (self.builds, lo, hi);
        let reused = if sc.staged_for == Some(key) && sc.reuse_wait == 0 {
            let ok = self.restage_pairs(sc);
            sc.reuse_backoff = if ok {
                0
            } else {
                (2 * sc.reuse_backoff + 1).min(15)
            };
            sc.restaged += u64::from(ok);
            sc.reuse_wait = sc.reuse_backoff;
            ok
        } else {
            sc.reuse_wait = sc.reuse_wait.saturating_sub(1);
            false
        };
        if !reused {
            self.stage_pairs(lo, hi, shear, sc);
        }
        sc.staged_for = Some(key);
        let pairs = sc.pairs;
        let batch = &mut sc.batch;
        batch.truncate(pairs);
        sc.who.truncate(pairs);
        let walls_from = batch.pad();
        // Only spheres within reach can touch a wall; the others' histories are zero. The
        // cylinder's contacts first, staged raw (their square roots and divisions then run
        // on the lanes), then the planes'; R* = r and m* = the body's mass, the wall still.
        let reach = self.wall_reach;
        let (r0, r1) = (
            reach.partition_point(|&i| (i as usize) < lo),
            reach.partition_point(|&i| (i as usize) < hi),
        );
        let walls = &self.params.walls;
        let wall_contact = |i: usize, n, overlap_m, arm_i_m, shear| StagedContact {
            n,
            overlap_m,
            arm_i_m,
            arm_j_m: 0.0,
            r_eff_m: self.radius[i],
            m_eff_kg: self.sphere_mass[i],
            dv: -self.vel[i],
            w_i: self.omega[self.sph_body[i] as usize],
            w_j: Vector3::zeros(),
            shear,
        };
        for &i in &reach[r0..r1] {
            let i = i as usize;
            let (pi, ri) = (self.pos[i], self.radius[i]);
            let hist = &mut wall_shear[i - lo][Wall::Cylinder as usize];
            match walls.cylinder_reach(&pi, ri) {
                Some(reach) => {
                    let centre = Vector3::new(pi.x, pi.y, 0.0);
                    batch.push(&wall_contact(i, centre, reach, ri, *hist));
                    sc.who
                        .push([i as u32, Wall::Cylinder as u32, (i - lo) as u32]);
                }
                None => *hist = Vector3::zeros(),
            }
        }
        let cylinder = walls_from..batch.len();
        let planes_from = batch.pad();
        let mut plane_hits = [(Wall::Bottom, Vector3::zeros(), 0.0); WALLS - 1];
        for &i in &reach[r0..r1] {
            let i = i as usize;
            let (pi, ri) = (self.pos[i], self.radius[i]);
            let hist = &mut wall_shear[i - lo];
            let hits = walls.plane_contacts(&pi, ri, &mut plane_hits);
            let mut touched = [false; WALLS];
            for &(wall, n, overlap) in &plane_hits[..hits] {
                touched[wall as usize] = true;
                batch.push(&wall_contact(
                    i,
                    n,
                    overlap,
                    ri - overlap,
                    hist[wall as usize],
                ));
                sc.who.push([i as u32, wall as u32, (i - lo) as u32]);
            }
            for w in [Wall::Bottom, Wall::Top] {
                if !touched[w as usize] {
                    hist[w as usize] = Vector3::zeros();
                }
            }
        }
        let planes = planes_from..batch.len();
        let all = batch.pad();
        batch.pair_forces(&self.params.pp, 0..walls_from, dt);
        batch.cylinder_forces(&self.params.pw, walls_from..planes_from, dt);
        batch.hertz_mindlin(&self.params.pw, planes_from..all, dt);
        // Slices, not the `Vec`s: their pointers and lengths stay in registers.
        let acc: &mut [(Vector3<f64>, Vector3<f64>)] = &mut sc.acc;
        let blocks = sc.batch.blocks();
        let (who, shear) = (&sc.who[..], &mut shear[..]);
        // A sphere's pairs are consecutive: sum them here, add to `acc` once.
        let (mut cur, mut f_i, mut tq_sum) = (usize::MAX, Vector3::zeros(), Vector3::zeros());
        for (c, w) in who[..pairs].iter().enumerate() {
            let [i, j, slot] = w.map(|v| v as usize);
            if i != cur {
                if let Some(a) = acc.get_mut(cur) {
                    a.0 += f_i;
                    a.1 += tq_sum;
                }
                (cur, f_i, tq_sum) = (i, Vector3::zeros(), Vector3::zeros());
            }
            let [f, tq_i, tq_j, sh] = result_in(blocks, c);
            shear[slot] = sh;
            f_i += f;
            tq_sum += tq_i;
            acc[j].0 -= f;
            acc[j].1 += tq_j;
        }
        if let Some(a) = acc.get_mut(cur) {
            a.0 += f_i;
            a.1 += tq_sum;
        }
        // The cylinder's contacts, then the planes': for each sphere and each wall, the order
        // of `PipeWalls::contacts`.
        let lanes = cylinder.chain(planes);
        for (w, k) in who[pairs..].iter().zip(lanes) {
            let [i, wall, slot] = w.map(|v| v as usize);
            let [f, tq_i, _, sh] = result_in(blocks, k);
            wall_shear[slot][wall] = sh;
            sc.wall_force[wall] += f;
            acc[i].0 += f;
            acc[i].1 += tq_i;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Shape;
    use rand::{RngExt, SeedableRng};

    /// The phase clock changes nothing: a pile of spheres stepped with it on and off ends in
    /// the same bits, and every step is counted.
    #[test]
    fn timing_the_phases_leaves_the_results_alone() {
        let mut dem = DemState::new(DemParams::default());
        let t = dem.add_template(ClumpTemplate::new(Shape::Sphere, 4.8e-3, 2760.0, 0.0));
        for k in 0..12 {
            let pos = Vector3::new(
                0.005 * ((k % 3) as f64 - 1.0),
                0.005 * ((k / 3 % 2) as f64),
                0.003 + 0.005 * (k / 6) as f64,
            );
            dem.add_body(
                t,
                pos,
                UnitQuaternion::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
            );
        }
        dem.refresh();
        let mut timed = dem.clone();
        timed.time_phases(true);
        for _ in 0..20_000 {
            dem.step();
            timed.step();
        }
        let bits = |d: &DemState| -> Vec<u64> {
            d.spheres
                .pos
                .iter()
                .flat_map(|p| [p.x, p.y, p.z].map(f64::to_bits))
                .collect()
        };
        assert_eq!(bits(&dem), bits(&timed));
        // 20 ms of fall from 3–8 mm: the lower layer is on the floor, in contact.
        assert!(dem.spheres.pos.iter().all(|p| p.z.is_finite() && p.z > 0.0));
        assert!(dem.spheres.pos.iter().any(|p| p.z < 2.41e-3));
        let times = timed.step_times.expect("timing is on");
        assert_eq!(times.steps, 20_000);
        assert!(times.phase.iter().all(|d| !d.is_zero()), "{times:?}");
        assert!(dem.step_times.is_none());
    }

    /// `run_steps(n)` (each final kick fused with the next kick-drift) ends in the bits of n
    /// calls of `step`, on 1 and 2 threads, for a pile that takes every path: lone spheres and
    /// duos (lanes), straight and bent trios (general), neighbour rebuilds between steps.
    #[test]
    fn run_steps_gives_single_steps_bits() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for threads in [1, 2] {
            let mut dem = DemState::new(DemParams::default());
            let t: Vec<u16> = [Shape::Sphere, Shape::Duo, Shape::Trio, Shape::TrioBent]
                .iter()
                .map(|&s| dem.add_template(ClumpTemplate::new(s, 4.8e-3, 2760.0, 0.0)))
                .collect();
            for b in 0..40 {
                let mut r = |s: f64| rng.random_range(-s..s);
                let pos = Vector3::new(r(0.006), r(0.006), 0.006 + 0.012 * b as f64);
                let q = UnitQuaternion::from_euler_angles(r(3.0), r(1.5), r(3.0));
                // Falling at 0–2 m/s: the column closes up and piles on the floor.
                let v = Vector3::new(r(0.2), r(0.2), r(1.0) - 1.0);
                dem.add_body(t[(b * 7 / 3) % 4], pos, q, v, Vector3::zeros());
            }
            dem.refresh();
            dem.set_threads(threads);
            let mut single = dem.clone();
            single.set_threads(threads);
            // Uneven batches, so a batch can end anywhere between rebuilds.
            let mut touching = 0u64;
            for n in [1, 7, 250, 3, 20_000, 1, 19_739] {
                dem.run_steps(n);
                for _ in 0..n {
                    single.step();
                    touching += single.spheres.force.iter().any(|x| x.norm() > 0.0) as u64;
                }
            }
            let bits = |v: &[Vector3<f64>]| -> Vec<[u64; 3]> {
                v.iter()
                    .map(|x| [x.x, x.y, x.z].map(f64::to_bits))
                    .collect()
            };
            assert!(
                touching > 1_000,
                "{threads} threads: {touching} steps with contacts"
            );
            let (a, b) = (&dem.bodies, &single.bodies);
            assert_eq!(bits(&a.pos), bits(&b.pos), "{threads} threads");
            assert_eq!(bits(&a.vel), bits(&b.vel), "{threads} threads");
            assert_eq!(bits(&a.ang_mom), bits(&b.ang_mom), "{threads} threads");
            assert_eq!(bits(&a.omega), bits(&b.omega), "{threads} threads");
            assert_eq!(bits(&a.force), bits(&b.force), "{threads} threads");
            assert_eq!(bits(&dem.spheres.vel), bits(&single.spheres.vel));
            assert_eq!(dem.steps, single.steps);
            assert_eq!(dem.time_s.to_bits(), single.time_s.to_bits());
        }
    }

    /// Duos and lone spheres poured onto the floor, stepped through the fast paths (SIMD
    /// lanes, AVX-512 or AVX2 transposes where the CPU has them, the last step's contacts restaged)
    /// and through the general paths for the whole step (kick-drift and final kick, contacts
    /// staged afresh): the same bits, with contact forces and torques acting.
    #[test]
    fn fast_paths_step_a_pile_to_the_general_paths_bits() {
        use crate::bench::dem::SettleBench;
        for (shape, count) in [(Shape::Duo, 24), (Shape::Sphere, 60)] {
            let bench = SettleBench {
                shape,
                count,
                insert_top_m: 0.1,
                ..SettleBench::spheres600()
            };
            let mut fast = bench.initial_state();
            assert_eq!(fast.body_count(), count);
            for v in &mut fast.bodies.vel {
                v.z = -1.5;
            }
            fast.refresh();
            let mut general = fast.clone();
            // The general state stages its contacts afresh every step; the fast one restages
            // the last step's while they hold (a settled pile, most of these steps).
            let all_general = vec![BodyKind::General; fast.templates.len()];
            let dt = fast.params.dt_s;
            let kinds = fast.body_kinds();
            for _ in 0..60_000 {
                for s in &mut general.scratch {
                    s.staged_for = None;
                }
                for (d, k) in [(&mut fast, &kinds), (&mut general, &all_general)] {
                    d.kick_drift_as(dt, k);
                    if d.neighbors.needs_rebuild(&d.spheres.pos) {
                        d.rebuild_neighbors();
                    }
                    d.compute_forces();
                    d.finish_step_as(0.5 * dt, k);
                }
            }
            let restaged = fast.scratch.iter().map(|s| s.restaged).sum::<u64>();
            assert!(restaged > 20_000, "{shape:?}: {restaged} steps restaged");
            assert!(general.scratch.iter().all(|s| s.restaged == 0));
            let bits = |v: &[Vector3<f64>]| -> Vec<[u64; 3]> {
                v.iter()
                    .map(|x| [x.x, x.y, x.z].map(f64::to_bits))
                    .collect()
            };
            let (f, g) = (&fast.bodies, &general.bodies);
            let touching = fast.spheres.force.iter().filter(|x| x.norm() > 0.0).count();
            assert!(
                touching > count / 2,
                "{shape:?}: {touching} spheres in contact"
            );
            assert_eq!(bits(&f.force), bits(&g.force), "{shape:?}");
            assert_eq!(bits(&f.torque), bits(&g.torque), "{shape:?}");
            assert_eq!(bits(&f.vel), bits(&g.vel), "{shape:?}");
            assert_eq!(bits(&f.ang_mom), bits(&g.ang_mom), "{shape:?}");
            assert_eq!(bits(&f.omega), bits(&g.omega), "{shape:?}");
            assert_eq!(bits(&f.pos), bits(&g.pos), "{shape:?}");
        }
    }

    /// A mixed bed (duos, lone spheres, straight trios, in an order that leaves partial
    /// lane blocks, one duo spinning too fast for the small-angle series) kicked and drifted
    /// by the fast paths and by the general rotation-matrix path: the same bits.
    #[test]
    fn lane_and_axis_paths_give_the_general_paths_bits() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut dem = DemState::new(DemParams::default());
        let shapes = [Shape::Duo, Shape::Sphere, Shape::Trio];
        let t: Vec<u16> = shapes
            .iter()
            .map(|&s| dem.add_template(ClumpTemplate::new(s, 4.8e-3, 2760.0, 0.0)))
            .collect();
        for b in 0..60 {
            let kind = match b {
                0..=20 => 0,
                21..=31 => 1,
                32..=40 => 2,
                _ => b % 3,
            };
            let mut r = |s: f64| rng.random_range(-s..s);
            let pos = Vector3::new(r(0.008), r(0.008), 0.01 + 0.02 * b as f64);
            let q = UnitQuaternion::from_euler_angles(r(3.0), r(1.5), r(3.0));
            let spin = if b == 5 { 3e4 } else { 50.0 };
            let (v, w) = (
                Vector3::new(r(0.3), r(0.3), r(0.3)),
                Vector3::new(r(spin), r(spin), r(spin)),
            );
            dem.add_body(t[kind], pos, q, v, w);
        }
        dem.refresh();
        for b in 0..dem.body_count() {
            let mut r = |s: f64| rng.random_range(-s..s);
            dem.bodies.force[b] = Vector3::new(r(1e-2), r(1e-2), r(1e-2));
            dem.bodies.torque[b] = Vector3::new(r(1e-6), r(1e-6), r(1e-6));
        }
        let mut general = dem.clone();
        let all_general = vec![BodyKind::General; dem.templates.len()];
        for _ in 0..50 {
            dem.kick_drift(1e-6);
            general.kick_drift_as(1e-6, &all_general);
        }
        let bits = |v: &[Vector3<f64>]| -> Vec<[u64; 3]> {
            v.iter()
                .map(|x| [x.x, x.y, x.z].map(f64::to_bits))
                .collect()
        };
        assert_eq!(bits(&dem.bodies.pos), bits(&general.bodies.pos));
        assert_eq!(bits(&dem.bodies.vel), bits(&general.bodies.vel));
        assert_eq!(bits(&dem.bodies.ang_mom), bits(&general.bodies.ang_mom));
        assert_eq!(bits(&dem.bodies.omega), bits(&general.bodies.omega));
        assert_eq!(bits(&dem.spheres.pos), bits(&general.spheres.pos));
        assert_eq!(bits(&dem.spheres.vel), bits(&general.spheres.vel));
        // Equal values; the general path's R·0 may carry the sign of a zero.
        assert_eq!(dem.spheres.arm, general.spheres.arm);
        let q = |d: &DemState| -> Vec<[u64; 4]> {
            d.bodies
                .quat
                .iter()
                .map(|q| [q.w, q.i, q.j, q.k].map(f64::to_bits))
                .collect()
        };
        assert_eq!(q(&dem), q(&general));
    }
}
