//! DEM of rigid clumps of spheres (LIGGGHTS semantics, ARCHITECTURE.md §5): velocity Verlet
//! for translation, a symplectic splitting for rotation with the full principal inertia,
//! Hertz–Mindlin contacts between spheres of different bodies and with the pipe walls,
//! linked-cell neighbour search, gravity and an external force per sphere (the fluid).
//!
//! State is structure-of-arrays; [`DemState::step`] advances one time step.

pub mod clump;
pub mod contact;
pub mod insert;
pub mod neighbor;
pub mod rotation;
pub mod walls;

use crate::team::SpinTeam;
use clump::ClumpTemplate;
use contact::{hertz_mindlin, ContactInput, ContactMaterial};
use nalgebra::{UnitQuaternion, Vector3};
use neighbor::{Domain, NeighborList};
use std::sync::{Arc, Mutex};
use walls::{PipeWalls, Wall, WALLS};

/// Parameters of the DEM. `Default` is the paper's aluminium beads in the 25.4 mm pipe.
#[derive(Debug, Clone)]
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
        }
    }
}

/// Rigid bodies (one per element).
#[derive(Debug, Clone, Default)]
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
#[derive(Debug, Clone, Default)]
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
#[derive(Debug, Clone)]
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
    /// Per-thread force/torque accumulators (reused every step).
    scratch: Vec<Vec<(Vector3<f64>, Vector3<f64>)>>,
    /// Worker threads when `params.threads > 1`.
    team: Option<Arc<SpinTeam>>,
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
            team: None,
        }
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
        self.kick_drift(dt);
        if self.neighbors.needs_rebuild(&self.spheres.pos) {
            self.rebuild_neighbors();
        }
        self.compute_forces();
        self.kick(0.5 * dt);
        self.steps += 1;
        // Step count × dt: no round-off drift over millions of steps.
        self.time_s = self.time_origin_s + (self.steps - self.steps_origin) as f64 * dt;
    }

    /// Recomputes sphere positions/velocities and forces without moving anything (after
    /// bodies were placed or edited by hand).
    pub fn refresh(&mut self) {
        self.kick_drift(0.0);
        self.rebuild_neighbors();
        self.compute_forces();
        self.kick(0.0);
    }

    fn rebuild_neighbors(&mut self) {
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
    }

    /// First half of velocity Verlet for every body, then its spheres' positions and
    /// velocities (with ω at the half step).
    fn kick_drift(&mut self, dt: f64) {
        let h = 0.5 * dt;
        let b = &mut self.bodies;
        let s = &mut self.spheres;
        let n_spheres = s.pos.len();
        for i in 0..b.pos.len() {
            // Work on local copies: reading back a just-stored Vector3 stalls store forwarding.
            let tpl = &self.templates[b.template[i] as usize];
            let v = b.vel[i] + b.force[i] * (h * tpl.inv_mass);
            let l = b.ang_mom[i] + b.torque[i] * h;
            let x = b.pos[i] + v * dt;
            let mut q = b.quat[i];
            rotation::drift(&mut q, &l, &tpl.inv_inertia, tpl.symmetry, dt);
            let rot = q.to_rotation_matrix().into_inner();
            let w = rotation::omega_from(&rot, &l, &tpl.inv_inertia, tpl.symmetry);
            b.vel[i] = v;
            b.ang_mom[i] = l;
            b.pos[i] = x;
            b.quat[i] = q;
            b.omega[i] = w;
            let end = b.first_sphere.get(i + 1).map_or(n_spheres, |&e| e as usize);
            for k in b.first_sphere[i] as usize..end {
                let arm = rot * s.offset[k];
                s.arm[k] = arm;
                s.pos[k] = x + arm;
                s.vel[k] = v + w.cross(&arm);
            }
        }
    }

    /// Second half kick; ω at the full step.
    fn kick(&mut self, h: f64) {
        let b = &mut self.bodies;
        for i in 0..b.pos.len() {
            let tpl = &self.templates[b.template[i] as usize];
            let l = b.ang_mom[i] + b.torque[i] * h;
            b.vel[i] += b.force[i] * (h * tpl.inv_mass);
            b.ang_mom[i] = l;
            let rot = b.quat[i].to_rotation_matrix().into_inner();
            b.omega[i] = rotation::omega_from(&rot, &l, &tpl.inv_inertia, tpl.symmetry);
        }
    }

    /// Contact forces on every sphere, then the totals per body (with gravity and the
    /// external force).
    fn compute_forces(&mut self) {
        let n = self.sphere_count();
        let threads = self.params.threads.max(1);
        if self.scratch.len() != threads {
            self.scratch = vec![Vec::new(); threads];
        }
        for buf in &mut self.scratch {
            buf.clear();
            buf.resize(n, (Vector3::zeros(), Vector3::zeros()));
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
            templates: &self.templates,
            body_template: &self.bodies.template,
            omega: &self.bodies.omega,
            sph_body: &self.spheres.body,
            radius: &self.spheres.radius,
            pos: &self.spheres.pos,
            vel: &self.spheres.vel,
            start: &nl.start,
            partner: &nl.partner,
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
        if threads == 1 {
            for (lo, hi, sh, wsh, buf) in jobs {
                ctx.run(lo, hi, sh, wsh, buf);
            }
        } else {
            let team = self
                .team
                .get_or_insert_with(|| Arc::new(SpinTeam::new(threads)))
                .clone();
            let jobs: Vec<Mutex<ForceJob>> = jobs.into_iter().map(Mutex::new).collect();
            team.run(&|w| {
                if let Some(job) = jobs.get(w) {
                    let mut job = job.lock().unwrap_or_else(|e| e.into_inner());
                    let (lo, hi, sh, wsh, buf) = &mut *job;
                    ctx.run(*lo, *hi, sh, wsh, buf);
                }
            });
        }
        // Reduce worker buffers in a fixed order (deterministic for a given thread count).
        let s = &mut self.spheres;
        for k in 0..n {
            let mut f = Vector3::zeros();
            let mut tq = Vector3::zeros();
            for buf in &self.scratch {
                f += buf[k].0;
                tq += buf[k].1;
            }
            s.force[k] = f;
            s.torque[k] = tq;
        }
        let g = self.params.gravity;
        let b = &mut self.bodies;
        for bi in 0..b.pos.len() {
            let m = self.templates[b.template[bi] as usize].mass_kg;
            let end = b.first_sphere.get(bi + 1).map_or(n, |&e| e as usize);
            let mut f = g * m;
            let mut tq = Vector3::zeros();
            for k in b.first_sphere[bi] as usize..end {
                let fk = s.force[k] + s.ext_force[k];
                f += fk;
                tq += s.arm[k].cross(&fk) + s.torque[k];
            }
            b.force[bi] = f;
            b.torque[bi] = tq;
        }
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
    pub fn max_relative_overlap(&self) -> f64 {
        let s = &self.spheres;
        let nl = &self.neighbors;
        let mut worst: f64 = 0.0;
        for i in 0..s.pos.len() {
            for k in nl.start[i]..nl.start[i + 1] {
                let j = nl.partner[k] as usize;
                let d = (s.pos[j] - s.pos[i]).norm();
                let ov = s.radius[i] + s.radius[j] - d;
                worst = worst.max(ov / (2.0 * s.radius[i].min(s.radius[j])));
            }
        }
        worst
    }
}

type ForceJob<'a> = (
    usize,
    usize,
    &'a mut [Vector3<f64>],
    &'a mut [[Vector3<f64>; WALLS]],
    &'a mut Vec<(Vector3<f64>, Vector3<f64>)>,
);

/// Read-only view of what the force loop needs.
struct ForceContext<'a> {
    params: &'a DemParams,
    templates: &'a [ClumpTemplate],
    body_template: &'a [u16],
    omega: &'a [Vector3<f64>],
    sph_body: &'a [u32],
    radius: &'a [f64],
    pos: &'a [Vector3<f64>],
    vel: &'a [Vector3<f64>],
    start: &'a [usize],
    partner: &'a [u32],
}

impl ForceContext<'_> {
    #[inline]
    fn mass(&self, sphere: usize) -> f64 {
        self.templates[self.body_template[self.sph_body[sphere] as usize] as usize].mass_kg
    }

    /// Pair and wall forces of spheres lo..hi into `buf` (force, torque about the centre).
    fn run(
        &self,
        lo: usize,
        hi: usize,
        shear: &mut [Vector3<f64>],
        wall_shear: &mut [[Vector3<f64>; WALLS]],
        buf: &mut [(Vector3<f64>, Vector3<f64>)],
    ) {
        let dt = self.params.dt_s;
        let pair_base = self.start[lo];
        let mut wall_hits = [(Wall::Cylinder, Vector3::zeros(), 0.0); WALLS];
        for i in lo..hi {
            let (pi, ri, vi) = (self.pos[i], self.radius[i], self.vel[i]);
            let wi = self.omega[self.sph_body[i] as usize];
            let mi = self.mass(i);
            for k in self.start[i]..self.start[i + 1] {
                let j = self.partner[k] as usize;
                let dvec = self.pos[j] - pi;
                let d2 = dvec.norm_squared();
                let rsum = ri + self.radius[j];
                let sh = &mut shear[k - pair_base];
                if d2 >= rsum * rsum {
                    *sh = Vector3::zeros();
                    continue;
                }
                let dist = d2.sqrt();
                let n = dvec * (1.0 / dist);
                let overlap = rsum - dist;
                let rj = self.radius[j];
                let (ci, cj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
                let wj = self.omega[self.sph_body[j] as usize];
                let v_ci = vi + wi.cross(&(n * ci));
                let v_cj = self.vel[j] + wj.cross(&(n * -cj));
                let mj = self.mass(j);
                let input = ContactInput {
                    normal: n,
                    overlap_m: overlap,
                    rel_vel: v_cj - v_ci,
                    rel_omega: wj - wi,
                    r_eff_m: ri * rj * (1.0 / rsum),
                    m_eff_kg: mi * mj * (1.0 / (mi + mj)),
                };
                let cf = hertz_mindlin(&self.params.pp, &input, sh, dt);
                let tq_i = (n * ci).cross(&cf.force) + cf.rolling_torque;
                let tq_j = (n * cj).cross(&cf.force) - cf.rolling_torque;
                buf[i].0 += cf.force;
                buf[i].1 += tq_i;
                buf[j].0 -= cf.force;
                buf[j].1 += tq_j;
            }
            // Walls.
            let hist = &mut wall_shear[i - lo];
            let hits = self.params.walls.contacts(&pi, ri, &mut wall_hits);
            let mut touched = [false; WALLS];
            for &(wall, n, overlap) in &wall_hits[..hits] {
                touched[wall as usize] = true;
                let ci = ri - overlap;
                let v_ci = vi + wi.cross(&(n * ci));
                let input = ContactInput {
                    normal: n,
                    overlap_m: overlap,
                    rel_vel: -v_ci,
                    rel_omega: -wi,
                    r_eff_m: ri,
                    m_eff_kg: mi,
                };
                let cf = hertz_mindlin(&self.params.pw, &input, &mut hist[wall as usize], dt);
                buf[i].0 += cf.force;
                buf[i].1 += (n * ci).cross(&cf.force) + cf.rolling_torque;
            }
            for (w, t) in touched.iter().enumerate() {
                if !t {
                    hist[w] = Vector3::zeros();
                }
            }
        }
    }
}
