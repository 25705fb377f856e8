//! The per-thread integration of bodies: the kick-drift that opens a velocity-Verlet step, the
//! final kick that closes it, and both in one pass when one step follows another
//! ([`DemState::run_steps`](super::DemState::run_steps)). Each thread takes a [`BodyRange`]: a
//! contiguous range of bodies and their spheres.

use super::aos_lanes::{self, Isa};
use super::clump::ClumpTemplate;
use super::contact_batch::LANES;
use super::kick_lanes::{self, kick_drift_block, KickBlock, KickConstants};
use super::rotation;
use super::{Bodies, ForceScratch, Spheres};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// `$f($args)` of the lane paths compiled for `$isa` (the modules `avx512` and `avx2` that
/// `lane_paths!` writes); unsafe unless `$isa` is what [`aos_lanes::isa`] gives for this CPU.
macro_rules! on_isa {
    ($isa:expr, $f:ident($($arg:expr),* $(,)?)) => {
        match $isa {
            Isa::Avx512 => avx512::$f($($arg),*),
            Isa::Avx2 => avx2::$f($($arg),*),
        }
    };
}

/// One thread's ranges of every body and sphere array.
pub(super) struct BodyRange<'a> {
    template: &'a [u16],
    first: &'a [u32],
    /// The range's first sphere and one past its last (global indices).
    pub(super) s_first: usize,
    s_end: usize,
    offset: &'a [Vector3<f64>],
    ext: &'a [Vector3<f64>],
    force: &'a mut [Vector3<f64>],
    torque: &'a mut [Vector3<f64>],
    vel: &'a mut [Vector3<f64>],
    ang: &'a mut [Vector3<f64>],
    pos: &'a mut [Vector3<f64>],
    quat: &'a mut [UnitQuaternion<f64>],
    omega: &'a mut [Vector3<f64>],
    arm: &'a mut [Vector3<f64>],
    /// The range's sphere centres (m).
    pub(super) spos: &'a mut [Vector3<f64>],
    svel: &'a mut [Vector3<f64>],
    sforce: &'a mut [Vector3<f64>],
    storque: &'a mut [Vector3<f64>],
}

impl<'a> BodyRange<'a> {
    /// The bodies split into `threads` ranges by [`body_ranges`].
    pub(super) fn split(b: &'a mut Bodies, s: &'a mut Spheres, threads: usize) -> Vec<Self> {
        let (bb, sb) = body_ranges(&b.first_sphere, s.pos.len(), threads);
        let mut force = split_mut(&mut b.force, &bb).into_iter();
        let mut torque = split_mut(&mut b.torque, &bb).into_iter();
        let mut vel = split_mut(&mut b.vel, &bb).into_iter();
        let mut ang = split_mut(&mut b.ang_mom, &bb).into_iter();
        let mut pos = split_mut(&mut b.pos, &bb).into_iter();
        let mut quat = split_mut(&mut b.quat, &bb).into_iter();
        let mut omega = split_mut(&mut b.omega, &bb).into_iter();
        let mut arm = split_mut(&mut s.arm, &sb).into_iter();
        let mut spos = split_mut(&mut s.pos, &sb).into_iter();
        let mut svel = split_mut(&mut s.vel, &sb).into_iter();
        let mut sforce = split_mut(&mut s.force, &sb).into_iter();
        let mut storque = split_mut(&mut s.torque, &sb).into_iter();
        let (template, first) = (&b.template, &b.first_sphere);
        let (offset, ext) = (&s.offset, &s.ext_force);
        (0..threads)
            .map_while(|t| {
                let (b0, b1, s0, s1) = (bb[t], bb[t + 1], sb[t], sb[t + 1]);
                Some(BodyRange {
                    template: &template[b0..b1],
                    first: &first[b0..b1],
                    s_first: s0,
                    s_end: s1,
                    offset: &offset[s0..s1],
                    ext: &ext[s0..s1],
                    force: force.next()?,
                    torque: torque.next()?,
                    vel: vel.next()?,
                    ang: ang.next()?,
                    pos: pos.next()?,
                    quat: quat.next()?,
                    omega: omega.next()?,
                    arm: arm.next()?,
                    spos: spos.next()?,
                    svel: svel.next()?,
                    sforce: sforce.next()?,
                    storque: storque.next()?,
                })
            })
            .collect()
    }

    /// `inv_added` = 1 / added-mass factor scales both half kicks. Runs of eight bodies of
    /// one lone-sphere or axial-top template go through SIMD lanes (`kick_lanes`, the same
    /// bits), the rest body by body.
    pub(super) fn kick_drift(
        &mut self,
        templates: &[ClumpTemplate],
        kinds: &[BodyKind],
        dt: f64,
        inv_added: f64,
    ) {
        let h = 0.5 * dt * inv_added;
        let mut i = 0;
        while i < self.vel.len() {
            let m = lane_span(self.template, kinds, i);
            self.kick_span(i, m, templates, kinds, dt, h);
            i += m;
        }
    }

    /// The kick-drift of bodies i..i + m (m = [`lane_span`]): through the lanes when they
    /// take the block, else body by body.
    fn kick_span(
        &mut self,
        i: usize,
        m: usize,
        templates: &[ClumpTemplate],
        kinds: &[BodyKind],
        dt: f64,
        h: f64,
    ) {
        let t = self.template[i] as usize;
        if m == LANES && self.kick_drift_lanes(i, &templates[t], kinds[t], dt, h) {
            return;
        }
        for b in i..i + m {
            self.kick_drift_one(b, templates, kinds, dt, h);
        }
    }

    /// Bodies i..i + LANES, all of template `tpl`; false (nothing written) when a lane turns
    /// too far for the small-angle series.
    fn kick_drift_lanes(
        &mut self,
        i: usize,
        tpl: &ClumpTemplate,
        kind: BodyKind,
        dt: f64,
        h: f64,
    ) -> bool {
        let c = kick_constants(tpl, kind, dt, h);
        #[cfg(target_arch = "x86_64")]
        if let Some(k0) = lane_spheres(
            self.first,
            self.s_first,
            self.arm.len(),
            i,
            tpl.offsets.len(),
        ) {
            if let Some(isa) = aos_lanes::isa() {
                let per = tpl.offsets.len();
                // SAFETY: the CPU has the ISA (given by `isa`).
                return unsafe { on_isa!(isa, kick_drift_lanes(self, i, k0, per, &c)) };
            }
        }
        let mut blk = KickBlock::default();
        for l in 0..LANES {
            let b = i + l;
            let q = self.quat[b];
            for a in 0..3 {
                blk.vel[a][l] = self.vel[b][a];
                blk.force[a][l] = self.force[b][a];
                blk.ang[a][l] = self.ang[b][a];
                blk.torque[a][l] = self.torque[b][a];
                blk.pos[a][l] = self.pos[b][a];
            }
            for (a, e) in [q.w, q.i, q.j, q.k].into_iter().enumerate() {
                blk.quat[a][l] = e;
            }
        }
        if !kick_drift_block(&mut blk, &c) {
            return false;
        }
        let lane = |v: &[[f64; LANES]; 3], l: usize| Vector3::new(v[0][l], v[1][l], v[2][l]);
        for l in 0..LANES {
            let b = i + l;
            let (v, x, w) = (lane(&blk.vel, l), lane(&blk.pos, l), lane(&blk.omega, l));
            self.vel[b] = v;
            self.ang[b] = lane(&blk.ang, l);
            self.pos[b] = x;
            self.omega[b] = w;
            self.quat[b] = UnitQuaternion::new_unchecked(Quaternion::new(
                blk.quat[0][l],
                blk.quat[1][l],
                blk.quat[2][l],
                blk.quat[3][l],
            ));
            let spheres = self.spheres_of(b);
            if kind == BodyKind::LoneSphere {
                self.place_lone(spheres.start, x, v);
            } else {
                self.place_on_axis(spheres, x, v, w, lane(&blk.e3, l));
            }
        }
        true
    }

    fn spheres_of(&self, i: usize) -> std::ops::Range<usize> {
        chunk_spheres(self.first, i, self.s_first, self.s_end)
    }

    /// A lone sphere `k` at its body's centre `x`, moving with it.
    fn place_lone(&mut self, k: usize, x: Vector3<f64>, v: Vector3<f64>) {
        self.arm[k] = Vector3::zeros();
        self.spos[k] = x;
        self.svel[k] = v;
    }

    /// Spheres on the body z axis `e3` of a body at `x`, `v`, `w`: arm = z e3, the same bits
    /// as R (0, 0, z).
    fn place_on_axis(
        &mut self,
        spheres: std::ops::Range<usize>,
        x: Vector3<f64>,
        v: Vector3<f64>,
        w: Vector3<f64>,
        e3: Vector3<f64>,
    ) {
        for k in spheres {
            let arm = e3 * self.offset[k].z;
            self.arm[k] = arm;
            self.spos[k] = x + arm;
            self.svel[k] = v + w.cross(&arm);
        }
    }

    /// Body i alone.
    fn kick_drift_one(
        &mut self,
        i: usize,
        templates: &[ClumpTemplate],
        kinds: &[BodyKind],
        dt: f64,
        h: f64,
    ) {
        // Local copies: reading back a just-stored Vector3 stalls store forwarding.
        let t = self.template[i] as usize;
        let tpl = &templates[t];
        let v = self.vel[i] + self.force[i] * (h * tpl.inv_mass);
        let l = self.ang[i] + self.torque[i] * h;
        let x = self.pos[i] + v * dt;
        let mut q = self.quat[i];
        rotation::drift(&mut q, &l, &tpl.inv_inertia, tpl.symmetry, dt);
        self.vel[i] = v;
        self.ang[i] = l;
        self.pos[i] = x;
        self.quat[i] = q;
        let spheres = self.spheres_of(i);
        match kinds[t] {
            BodyKind::LoneSphere => {
                // Its centre is the body's; no rotation matrix needed.
                self.omega[i] = l * tpl.inv_inertia.x;
                self.place_lone(spheres.start, x, v);
            }
            BodyKind::AxialTop => {
                let e3 = rotation::body_z_axis(&q);
                let w = rotation::omega_of_top(&e3, &l, &tpl.inv_inertia);
                self.omega[i] = w;
                self.place_on_axis(spheres, x, v, w, e3);
            }
            BodyKind::General => {
                let rot = q.to_rotation_matrix().into_inner();
                let w = rotation::omega_from(&rot, &l, &tpl.inv_inertia, tpl.symmetry);
                self.omega[i] = w;
                for k in spheres {
                    let arm = rot * self.offset[k];
                    self.arm[k] = arm;
                    self.spos[k] = x + arm;
                    self.svel[k] = v + w.cross(&arm);
                }
            }
        }
    }

    /// The final kick. Runs of eight bodies of one lone-sphere or duo template go through SIMD
    /// lanes moved in and out by AVX-512 or AVX2 transposes where the CPU has them (the same bits),
    /// the rest body by body.
    pub(super) fn finish(
        &mut self,
        templates: &[ClumpTemplate],
        kinds: &[BodyKind],
        scratch: &[ForceScratch],
        g: Vector3<f64>,
        h: f64,
    ) {
        self.gather_sphere_forces(scratch);
        let mut i = 0;
        while i < self.force.len() {
            let m = lane_span(self.template, kinds, i);
            self.finish_span(i, m, templates, g, h);
            i += m;
        }
    }

    /// This step's final kick and the next step's kick-drift in one pass, block by block
    /// while the bodies are in registers and cache: the same bits as [`Self::finish`] then
    /// [`Self::kick_drift`]. `h_final`: the final kick's (already divided by the added-mass
    /// factor), `inv_added` as in [`Self::kick_drift`].
    #[allow(clippy::too_many_arguments)]
    pub(super) fn finish_kick_drift(
        &mut self,
        templates: &[ClumpTemplate],
        kinds: &[BodyKind],
        scratch: &[ForceScratch],
        g: Vector3<f64>,
        h_final: f64,
        dt: f64,
        inv_added: f64,
    ) {
        self.gather_sphere_forces(scratch);
        let h = 0.5 * dt * inv_added;
        let mut i = 0;
        while i < self.vel.len() {
            let m = lane_span(self.template, kinds, i);
            let t = self.template[i] as usize;
            #[cfg(target_arch = "x86_64")]
            if let (LANES, Some(isa)) = (m, aos_lanes::isa()) {
                let tpl = &templates[t];
                let per = tpl.offsets.len();
                if let Some(k0) = lane_spheres(self.first, self.s_first, self.sforce.len(), i, per)
                {
                    let c = kick_constants(tpl, kinds[t], dt, h);
                    // SAFETY: the CPU has the ISA (given by `isa`).
                    let kicked = unsafe {
                        on_isa!(isa, finish_kick_lanes(self, i, k0, tpl, g, h_final, &c))
                    };
                    if !kicked {
                        for b in i..i + m {
                            self.kick_drift_one(b, templates, kinds, dt, h);
                        }
                    }
                    i += m;
                    continue;
                }
            }
            self.finish_span(i, m, templates, g, h_final);
            self.kick_span(i, m, templates, kinds, dt, h);
            i += m;
        }
    }

    /// Each sphere's contact force and torque: the workers' buffers summed in worker order
    /// (deterministic for a given thread count).
    fn gather_sphere_forces(&mut self, scratch: &[ForceScratch]) {
        for k in 0..self.sforce.len() {
            let kg = self.s_first + k;
            let mut f = Vector3::zeros();
            let mut tq = Vector3::zeros();
            // Worker by worker in order (the same sums): a worker's `acc` holds nothing
            // below its first sphere, and adding its zeros changed no bit.
            for buf in scratch.iter().filter(|b| kg >= b.from) {
                f += buf.acc[kg].0;
                tq += buf.acc[kg].1;
            }
            self.sforce[k] = f;
            self.storque[k] = tq;
        }
    }

    /// The final kick of bodies i..i + m (m = [`lane_span`]).
    fn finish_span(
        &mut self,
        i: usize,
        m: usize,
        templates: &[ClumpTemplate],
        g: Vector3<f64>,
        h: f64,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let (LANES, Some(isa)) = (m, aos_lanes::isa()) {
            let tpl = &templates[self.template[i] as usize];
            let per = tpl.offsets.len();
            if let Some(k0) = lane_spheres(self.first, self.s_first, self.sforce.len(), i, per) {
                // SAFETY: the CPU has the ISA (given by `isa`).
                unsafe { on_isa!(isa, finish_lanes(self, i, k0, tpl, g, h)) };
                return;
            }
        }
        for b in i..i + m {
            self.finish_one(b, &templates[self.template[b] as usize], g, h);
        }
    }

    /// Body i: its force and torque from its spheres', gravity, the second half kick, ω.
    fn finish_one(&mut self, i: usize, tpl: &ClumpTemplate, g: Vector3<f64>, h: f64) {
        let mut f = g * tpl.mass_kg;
        let mut tq = Vector3::zeros();
        for k in chunk_spheres(self.first, i, self.s_first, self.s_end) {
            let fk = self.sforce[k] + self.ext[k];
            f += fk;
            tq += self.arm[k].cross(&fk) + self.storque[k];
        }
        self.force[i] = f;
        self.torque[i] = tq;
        let l = self.ang[i] + tq * h;
        self.vel[i] += f * (h * tpl.inv_mass);
        self.ang[i] = l;
        self.omega[i] = match tpl.symmetry {
            rotation::Symmetry::Spherical => l * tpl.inv_inertia.x,
            rotation::Symmetry::SymmetricTop => {
                rotation::omega_of_top(&rotation::body_z_axis(&self.quat[i]), &l, &tpl.inv_inertia)
            }
            rotation::Symmetry::Asymmetric => {
                let rot = self.quat[i].to_rotation_matrix().into_inner();
                rotation::omega_from(&rot, &l, &tpl.inv_inertia, tpl.symmetry)
            }
        };
    }
}

/// The lane paths of the kick-drift and the final kick for one ISA of [`aos_lanes`]
/// (`$isa`, compiled with `$feature`): blocks of eight bodies moved in and out of the lanes by
/// that ISA's transposes. The callers check the CPU ([`aos_lanes::isa`]).
macro_rules! lane_paths {
    ($isa:ident, $feature:literal) => {
        #[cfg(target_arch = "x86_64")]
        mod $isa {
            use super::*;
            use aos_lanes::$isa::{
                load3, load3_pairs, load_quat, store3, store3_pairs, store_quat,
            };
            use aos_lanes::{lanes, Lanes};

            /// [`BodyRange::kick_drift_lanes`] with the block moved in and out by the
            /// transposes (the same bits): bodies i..i + LANES, their spheres from chunk index
            /// `k0`, `per` each.
            #[inline]
            #[target_feature(enable = $feature)]
            pub(super) fn kick_drift_lanes(
                r: &mut BodyRange,
                i: usize,
                k0: usize,
                per: usize,
                c: &KickConstants,
            ) -> bool {
                let mut blk = KickBlock {
                    vel: load3(r.vel, i),
                    force: load3(r.force, i),
                    ang: load3(r.ang, i),
                    torque: load3(r.torque, i),
                    pos: load3(r.pos, i),
                    quat: load_quat(r.quat, i),
                    ..KickBlock::default()
                };
                kick_block(r, i, k0, per, c, &mut blk)
            }

            /// Kicks and drifts `blk` (bodies i..i + LANES, loaded) and stores it and the bodies'
            /// spheres; false, with nothing stored, as [`kick_lanes::block`].
            ///
            #[inline]
            #[target_feature(enable = $feature)]
            fn kick_block(
                r: &mut BodyRange,
                i: usize,
                k0: usize,
                per: usize,
                c: &KickConstants,
                blk: &mut KickBlock,
            ) -> bool {
                // Inlined here (this function is compiled for the ISA), the block stays in
                // registers.
                if !kick_lanes::block(blk, c) {
                    return false;
                }
                store3(r.vel, i, &blk.vel);
                store3(r.ang, i, &blk.ang);
                store3(r.pos, i, &blk.pos);
                store3(r.omega, i, &blk.omega);
                store_quat(r.quat, i, &blk.quat);
                if per == 1 {
                    // `place_lone`.
                    store3(r.arm, k0, &[[0.0; LANES]; 3]);
                    store3(r.spos, k0, &blk.pos);
                    store3(r.svel, k0, &blk.vel);
                    return true;
                }
                // `place_on_axis`: arm = z e3, x + arm, v + ω × arm, per sphere of each body.
                let off = load3_pairs(r.offset, k0);
                let (e3, w) = (&blk.e3, &blk.omega);
                let mut arm = [[[0.0; LANES]; 3]; 2];
                let (mut spos, mut svel) = (arm, arm);
                for s in 0..2 {
                    let z = &off[s][2];
                    let a: [Lanes; 3] = std::array::from_fn(|d| lanes(|l| e3[d][l] * z[l]));
                    let cross = [
                        lanes(|l| w[1][l] * a[2][l] - w[2][l] * a[1][l]),
                        lanes(|l| w[2][l] * a[0][l] - w[0][l] * a[2][l]),
                        lanes(|l| w[0][l] * a[1][l] - w[1][l] * a[0][l]),
                    ];
                    spos[s] = std::array::from_fn(|d| lanes(|l| blk.pos[d][l] + a[d][l]));
                    svel[s] = std::array::from_fn(|d| lanes(|l| blk.vel[d][l] + cross[d][l]));
                    arm[s] = a;
                }
                store3_pairs(r.arm, k0, &arm);
                store3_pairs(r.spos, k0, &spos);
                store3_pairs(r.svel, k0, &svel);
                true
            }

            /// [`finish_lanes`] then [`kick_drift_lanes`] in one function
            /// compiled for the ISA, the block kept in registers between them (ω at the full step,
            /// which the kick-drift overwrites, not computed). False when the kick-drift's lanes
            /// fail: then the final kick is stored and the kick-drift is left to be done.
            #[target_feature(enable = $feature)]
            pub(super) fn finish_kick_lanes(
                r: &mut BodyRange,
                i: usize,
                k0: usize,
                tpl: &ClumpTemplate,
                g: Vector3<f64>,
                h_final: f64,
                c: &KickConstants,
            ) -> bool {
                let [f, tq, v, am] = final_kick(r, i, k0, tpl, g, h_final);
                store3(r.force, i, &f);
                store3(r.torque, i, &tq);
                let mut blk = KickBlock {
                    vel: v,
                    force: f,
                    ang: am,
                    torque: tq,
                    pos: load3(r.pos, i),
                    quat: load_quat(r.quat, i),
                    ..KickBlock::default()
                };
                if kick_block(r, i, k0, tpl.offsets.len(), c, &mut blk) {
                    return true;
                }
                store3(r.vel, i, &v);
                store3(r.ang, i, &am);
                false
            }

            /// [`BodyRange::finish_one`] for bodies i..i + LANES of template `tpl` (a lone
            /// sphere or a symmetric top of two spheres on its axis), their spheres from chunk
            /// index `k0`: the same operations in the same order, lane by lane.
            #[inline]
            #[target_feature(enable = $feature)]
            pub(super) fn finish_lanes(
                r: &mut BodyRange,
                i: usize,
                k0: usize,
                tpl: &ClumpTemplate,
                g: Vector3<f64>,
                h: f64,
            ) {
                let [f, tq, v, am] = final_kick(r, i, k0, tpl, g, h);
                let inv = tpl.inv_inertia;
                let w: [Lanes; 3] = if tpl.symmetry == rotation::Symmetry::SymmetricTop {
                    // `rotation::body_z_axis`, then `rotation::omega_of_top`.
                    let [qw, qi, qj, qk] = load_quat(r.quat, i);
                    let e3 = [
                        lanes(|l| qw[l] * qj[l] * 2.0 + qi[l] * qk[l] * 2.0),
                        lanes(|l| qj[l] * qk[l] * 2.0 - qw[l] * qi[l] * 2.0),
                        lanes(|l| qw[l] * qw[l] - qi[l] * qi[l] - qj[l] * qj[l] + qk[l] * qk[l]),
                    ];
                    let k = lanes(|l| {
                        (am[0][l] * e3[0][l] + am[1][l] * e3[1][l] + am[2][l] * e3[2][l])
                            * (inv.z - inv.x)
                    });
                    std::array::from_fn(|d| lanes(|l| am[d][l] * inv.x + e3[d][l] * k[l]))
                } else {
                    std::array::from_fn(|d| lanes(|l| am[d][l] * inv.x))
                };
                let out = [f, tq, v, am, w];
                store3(r.force, i, &out[0]);
                store3(r.torque, i, &out[1]);
                store3(r.vel, i, &out[2]);
                store3(r.ang, i, &out[3]);
                store3(r.omega, i, &out[4]);
            }

            /// The final kick of bodies i..i + LANES in lanes, nothing stored: their forces,
            /// torques, velocities and angular momenta.
            ///
            #[inline]
            #[target_feature(enable = $feature)]
            fn final_kick(
                r: &BodyRange,
                i: usize,
                k0: usize,
                tpl: &ClumpTemplate,
                g: Vector3<f64>,
                h: f64,
            ) -> [[Lanes; 3]; 4] {
                let per = tpl.offsets.len();
                let spheres = |v: &[Vector3<f64>]| -> [[Lanes; 3]; 2] {
                    if per == 1 {
                        [load3(v, k0), [[0.0; LANES]; 3]]
                    } else {
                        load3_pairs(v, k0)
                    }
                };
                let (sf, ext, arm, stq) = (
                    spheres(r.sforce),
                    spheres(r.ext),
                    spheres(r.arm),
                    spheres(r.storque),
                );
                let (vel, ang) = (load3(r.vel, i), load3(r.ang, i));
                let hm = h * tpl.inv_mass;
                // Every line below is one operation over the eight lanes.
                let mut f: [Lanes; 3] = std::array::from_fn(|d| [g[d] * tpl.mass_kg; LANES]);
                let mut tq = [[0.0; LANES]; 3];
                for s in 0..per {
                    let fk: [Lanes; 3] =
                        std::array::from_fn(|d| lanes(|l| sf[s][d][l] + ext[s][d][l]));
                    let a = &arm[s];
                    let cross = [
                        lanes(|l| a[1][l] * fk[2][l] - a[2][l] * fk[1][l]),
                        lanes(|l| a[2][l] * fk[0][l] - a[0][l] * fk[2][l]),
                        lanes(|l| a[0][l] * fk[1][l] - a[1][l] * fk[0][l]),
                    ];
                    for d in 0..3 {
                        f[d] = lanes(|l| f[d][l] + fk[d][l]);
                        tq[d] = lanes(|l| tq[d][l] + (cross[d][l] + stq[s][d][l]));
                    }
                }
                let am: [Lanes; 3] = std::array::from_fn(|d| lanes(|l| ang[d][l] + tq[d][l] * h));
                let v: [Lanes; 3] = std::array::from_fn(|d| lanes(|l| vel[d][l] + f[d][l] * hm));
                [f, tq, v, am]
            }
        }
    };
}

lane_paths!(avx512, "avx512f");
lane_paths!(avx2, "avx2");

/// How a template's step can be taken: the fast paths need fewer operations and give the
/// same bits as the general one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum BodyKind {
    /// One sphere at the centre of mass.
    LoneSphere,
    /// A symmetric top whose spheres all lie on the body z axis (duo, straight trio).
    AxialTop,
    /// Anything else (bent trio).
    General,
}

impl BodyKind {
    pub(super) fn of(tpl: &ClumpTemplate) -> Self {
        let on_axis = tpl.offsets.iter().all(|o| o.x == 0.0 && o.y == 0.0);
        match tpl.symmetry {
            rotation::Symmetry::Spherical
                if tpl.offsets.len() == 1 && on_axis && tpl.offsets[0].z == 0.0 =>
            {
                BodyKind::LoneSphere
            }
            rotation::Symmetry::SymmetricTop if on_axis => BodyKind::AxialTop,
            _ => BodyKind::General,
        }
    }
}

/// The half kick's constants for a block of template `tpl`.
fn kick_constants(tpl: &ClumpTemplate, kind: BodyKind, dt: f64, h: f64) -> KickConstants {
    KickConstants {
        h_inv_mass: h * tpl.inv_mass,
        h,
        dt,
        inv_inertia: [tpl.inv_inertia.x, tpl.inv_inertia.y, tpl.inv_inertia.z],
        top: kind == BodyKind::AxialTop,
    }
}

/// How many bodies from i go through a step together: [`LANES`] when they can share the lanes
/// ([`lane_block`]), else one.
fn lane_span(template: &[u16], kinds: &[BodyKind], i: usize) -> usize {
    if lane_block(template, kinds, i) {
        LANES
    } else {
        1
    }
}

/// Whether bodies i..i + LANES all exist and share one template with a fast path (a lone
/// sphere or an axial top), so they can go through the lanes together.
fn lane_block(template: &[u16], kinds: &[BodyKind], i: usize) -> bool {
    let Some(block) = template.get(i..i + LANES) else {
        return false;
    };
    let t = block[0];
    kinds[t as usize] != BodyKind::General && block.iter().all(|&u| u == t)
}

/// The chunk index of body i's first sphere when bodies i..i + LANES hold `per` (1 or 2)
/// spheres each, one after another — the layout the transposes of [`aos_lanes`] read. `first`:
/// the chunk's bodies' first spheres (global), `s_first`: the chunk's first sphere,
/// `spheres`: the chunk's sphere count.
fn lane_spheres(
    first: &[u32],
    s_first: usize,
    spheres: usize,
    i: usize,
    per: usize,
) -> Option<usize> {
    let k0 = (*first.get(i)? as usize).checked_sub(s_first)?;
    let laid_out =
        (1..LANES).all(|l| first.get(i + l).map(|&f| f as usize) == Some(s_first + k0 + per * l));
    (matches!(per, 1 | 2) && laid_out && k0 + per * LANES <= spheres).then_some(k0)
}

/// A chunk's indices of its body i's spheres, from the chunk's `first` sphere of each body
/// (global indices) and the chunk's sphere range `s_first..s_end`.
fn chunk_spheres(first: &[u32], i: usize, s_first: usize, s_end: usize) -> std::ops::Range<usize> {
    let k0 = first[i] as usize - s_first;
    let k1 = first.get(i + 1).map_or(s_end, |&e| e as usize) - s_first;
    k0..k1
}

/// Contiguous body ranges, one per thread, and the sphere ranges they own. Inner bounds fall
/// on multiples of [`LANES`] bodies: every chunk's lane blocks are whole (no bodies left to
/// the one-by-one path at a bound), and the two workers beside a bound share fewer cache lines.
fn body_ranges(first_sphere: &[u32], n_spheres: usize, threads: usize) -> (Vec<usize>, Vec<usize>) {
    let nb = first_sphere.len();
    let bodies: Vec<usize> = (0..=threads)
        .map(|t| {
            if t == threads {
                nb
            } else {
                nb * t / threads / LANES * LANES
            }
        })
        .collect();
    let spheres = bodies
        .iter()
        .map(|&b| first_sphere.get(b).map_or(n_spheres, |&f| f as usize))
        .collect();
    (bodies, spheres)
}

/// Splits `v` at `bounds` (`bounds[0] = 0`, last = len) into disjoint mutable ranges.
fn split_mut<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (head, rest) = std::mem::take(&mut v).split_at_mut(w[1] - w[0]);
        out.push(head);
        v = rest;
    }
    out
}
