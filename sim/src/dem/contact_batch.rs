//! Hertz–Mindlin ([`super::contact`]) for all contacts of a step at once. The contacts are
//! staged as structure of arrays and the force runs as one branch-free loop (the Coulomb
//! limit and rolling resistance as selects), which the compiler spreads over SIMD lanes —
//! AVX2 or AVX-512 where the CPU has them, chosen at run time. No fused multiply-add is
//! used, so every CPU rounds the same and results do not depend on the lanes.

use super::contact::ContactMaterial;
use super::simd::on_widest_simd;
use nalgebra::Vector3;

/// Contacts per block: the SIMD width of AVX-512 in f64.
pub const LANES: usize = 8;

type Lanes = [f64; LANES];

/// Eight contacts, seen from sphere i: inputs, then the kernel's outputs (same lane). A
/// wall contact has no sphere j: its velocity, spin and lever arm are zero. One struct per
/// block (not one array per field) lets the compiler prove the lanes' loads and stores apart.
#[derive(Debug, Clone, Copy, Default)]
pub struct Block {
    /// Unit normal from i toward j or the wall. A pair is staged with x_j − x_i (m), which
    /// `pair_geometry` turns into the normal and `pair_forces` reads and leaves; a cylinder
    /// contact with the centre's (x, y, 0) (`cylinder_forces`).
    pub n: [Lanes; 3],
    /// Overlap δ_n (m). Staged r_i + r_j for a pair, R − r for a cylinder contact.
    pub overlap_m: Lanes,
    /// Lever arms from the centres of i and j to the contact point (m); staged r_i, r_j
    /// for a pair, r and 0 for a cylinder contact.
    pub arm_i_m: Lanes,
    pub arm_j_m: Lanes,
    /// Effective radius R* (m) and mass m* (kg).
    pub r_eff_m: Lanes,
    pub m_eff_kg: Lanes,
    /// Velocity of j's centre minus i's (m/s).
    pub dv: [Lanes; 3],
    /// Angular velocities of i and j (rad/s).
    pub w_i: [Lanes; 3],
    pub w_j: [Lanes; 3],
    /// Tangential history (m): read by the kernel, and written back by it.
    pub shear: [Lanes; 3],
    /// Force on i (N); j gets the opposite.
    pub force: [Lanes; 3],
    /// Torques on i and j about their centres (N·m).
    pub torque_i: [Lanes; 3],
    pub torque_j: [Lanes; 3],
}

/// The contacts of a step in blocks of [`LANES`].
#[derive(Debug, Clone, Default)]
pub struct ContactBatch {
    len: usize,
    blocks: Vec<Block>,
}

/// What the kernel of one contact reads (one lane of the batch).
pub struct StagedContact {
    pub n: Vector3<f64>,
    pub overlap_m: f64,
    pub arm_i_m: f64,
    pub arm_j_m: f64,
    pub r_eff_m: f64,
    pub m_eff_kg: f64,
    pub dv: Vector3<f64>,
    pub w_i: Vector3<f64>,
    pub w_j: Vector3<f64>,
    pub shear: Vector3<f64>,
}

/// A contact that fills the lanes after the last real one: finite everywhere, no force.
const IDLE: StagedContact = StagedContact {
    n: Vector3::new(1.0, 0.0, 0.0),
    overlap_m: 2.0,
    arm_i_m: 1.0,
    arm_j_m: 1.0,
    // `pair_r_eff` of its radii: a pair pass reads what the geometry pass would compute.
    r_eff_m: 0.5,
    m_eff_kg: 1.0,
    dv: Vector3::new(0.0, 0.0, 0.0),
    w_i: Vector3::new(0.0, 0.0, 0.0),
    w_j: Vector3::new(0.0, 0.0, 0.0),
    shear: Vector3::new(0.0, 0.0, 0.0),
};

/// Writes this step's offset, velocity and spins of pair `k` in `blocks`
/// ([`ContactBatch::blocks_mut`]; staged as by [`ContactBatch::push`] at an earlier step),
/// keeping its radii, m* and the history the kernel left in its lane
/// ([`ContactBatch::pair_forces`] reads the radii and leaves them).
#[inline(always)]
pub fn restage_pair(
    blocks: &mut [Block],
    k: usize,
    offset: Vector3<f64>,
    dv: Vector3<f64>,
    w_i: Vector3<f64>,
    w_j: Vector3<f64>,
) {
    let b = &mut blocks[k / LANES];
    let l = k % LANES;
    put(&mut b.n, l, offset);
    put(&mut b.dv, l, dv);
    put(&mut b.w_i, l, w_i);
    put(&mut b.w_j, l, w_j);
}

/// r_i + r_j of pair `k` in `blocks`, as staged ([`ContactBatch::pair_forces`] leaves it).
#[inline(always)]
pub fn staged_radius_sum(blocks: &[Block], k: usize) -> f64 {
    blocks[k / LANES].overlap_m[k % LANES]
}

/// R* = r_i r_j / (r_i + r_j) of a pair of radii r_i, r_j (m), `rsum` = r_i + r_j: what a
/// pair is staged with for [`ContactBatch::pair_forces`], and what
/// [`ContactBatch::pair_geometry`] computes (the same operations, so the same bits).
#[inline(always)]
pub fn pair_r_eff(ri: f64, rj: f64, rsum: f64) -> f64 {
    ri * rj * (1.0 / rsum)
}

/// [`ContactBatch::result`] of contact `k` in `blocks` ([`ContactBatch::blocks`]).
#[inline(always)]
pub fn result_in(blocks: &[Block], k: usize) -> [Vector3<f64>; 4] {
    let (b, l) = (&blocks[k / LANES], k % LANES);
    [
        get(&b.force, l),
        get(&b.torque_i, l),
        get(&b.torque_j, l),
        get(&b.shear, l),
    ]
}

#[inline(always)]
fn put(v: &mut [Lanes; 3], l: usize, x: Vector3<f64>) {
    v[0][l] = x.x;
    v[1][l] = x.y;
    v[2][l] = x.z;
}

#[inline(always)]
fn get(v: &[Lanes; 3], l: usize) -> Vector3<f64> {
    Vector3::new(v[0][l], v[1][l], v[2][l])
}

impl ContactBatch {
    /// Contacts staged, padding lanes included.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Empties the batch (keeps its memory).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends a contact; returns its index.
    #[inline(always)]
    pub fn push(&mut self, c: &StagedContact) -> usize {
        let k = self.len;
        let (blk, l) = (k / LANES, k % LANES);
        if blk == self.blocks.len() {
            self.blocks.push(Block::default());
        }
        let b = &mut self.blocks[blk];
        put(&mut b.n, l, c.n);
        b.overlap_m[l] = c.overlap_m;
        b.arm_i_m[l] = c.arm_i_m;
        b.arm_j_m[l] = c.arm_j_m;
        b.r_eff_m[l] = c.r_eff_m;
        b.m_eff_kg[l] = c.m_eff_kg;
        put(&mut b.dv, l, c.dv);
        put(&mut b.w_i, l, c.w_i);
        put(&mut b.w_j, l, c.w_j);
        put(&mut b.shear, l, c.shear);
        self.len = k + 1;
        k
    }

    /// Drops the contacts from `len` on (their memory stays; the lanes below keep what they
    /// hold, histories included).
    pub fn truncate(&mut self, len: usize) {
        self.len = self.len.min(len);
    }

    /// The blocks, writable, for [`restage_pair`] in a loop.
    pub fn blocks_mut(&mut self) -> &mut [Block] {
        &mut self.blocks
    }

    /// Fills the last block with idle lanes, so the next contact starts a block; returns
    /// the new length. Pairs and wall contacts (different materials) start blocks apart.
    pub fn pad(&mut self) -> usize {
        while !self.len.is_multiple_of(LANES) {
            self.push(&IDLE);
        }
        self.len
    }

    /// Force on i, torque on i, torque on j and the updated history of contact `k`.
    #[inline(always)]
    pub fn result(&self, k: usize) -> [Vector3<f64>; 4] {
        result_in(&self.blocks, k)
    }

    /// The blocks, for [`result_in`] in a loop (a slice: its pointer and length stay in
    /// registers across the loop's stores, which a `Vec` behind a reference does not).
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// Turns the pairs of the blocks covering `range` (staged with n = x_j − x_i, overlap =
    /// r_i + r_j, arms = r_i, r_j) into unit normal, overlap, lever arms and R*. `range`
    /// starts at a block boundary and its last block is padded.
    pub fn pair_geometry(&mut self, range: std::ops::Range<usize>) {
        dispatch(self.blocks_of(range), &Geometry);
    }

    /// Runs Hertz–Mindlin with material `mat` on the blocks covering `range`.
    pub fn hertz_mindlin(
        &mut self,
        mat: &ContactMaterial,
        range: std::ops::Range<usize>,
        dt_s: f64,
    ) {
        self.hertz_mindlin_from::<GIVEN>(mat, range, dt_s);
    }

    /// [`ContactBatch::pair_geometry`] and [`ContactBatch::hertz_mindlin`] in one pass over
    /// the blocks (the geometry stays in registers: n, overlap, arms and R* are not written
    /// back), with the same arithmetic, so the same forces, torques and histories. The pairs
    /// are staged with R* too ([`pair_r_eff`]; one division per pair at staging instead of
    /// one per step while a pair stays staged).
    pub fn pair_forces(&mut self, mat: &ContactMaterial, range: std::ops::Range<usize>, dt_s: f64) {
        self.hertz_mindlin_from::<PAIR>(mat, range, dt_s);
    }

    /// Hertz–Mindlin on cylinder contacts staged with n = (x, y, 0) of the sphere's centre,
    /// overlap = R − r, arm_i = r (see [`super::walls::PipeWalls::cylinder_reach`]): the
    /// normal, overlap and arm of [`super::walls::PipeWalls::contacts`] on the way.
    pub fn cylinder_forces(
        &mut self,
        mat: &ContactMaterial,
        range: std::ops::Range<usize>,
        dt_s: f64,
    ) {
        self.hertz_mindlin_from::<CYLINDER>(mat, range, dt_s);
    }

    fn hertz_mindlin_from<const GEOM: u8>(
        &mut self,
        mat: &ContactMaterial,
        range: std::ops::Range<usize>,
        dt_s: f64,
    ) {
        let blocks = self.blocks_of(range);
        if mat.rolling_friction > 0.0 {
            dispatch(blocks, &HertzMindlin::<true, GEOM> { mat, dt_s });
        } else {
            dispatch(blocks, &HertzMindlin::<false, GEOM> { mat, dt_s });
        }
    }

    fn blocks_of(&mut self, range: std::ops::Range<usize>) -> &mut [Block] {
        debug_assert!(range.start.is_multiple_of(LANES));
        &mut self.blocks[range.start / LANES..range.end.div_ceil(LANES)]
    }
}

impl Block {
    /// Lane l's unit normal, overlap, lever arms and R* from its staged offset and radii;
    /// with `STAGED_R_EFF`, R* as staged ([`pair_r_eff`]) instead of computed again.
    #[inline(always)]
    fn geometry_of<const STAGED_R_EFF: bool>(&self, l: usize) -> ([f64; 3], f64, f64, f64, f64) {
        let (dx, dy, dz) = (self.n[0][l], self.n[1][l], self.n[2][l]);
        let dist = (dx * dx + dy * dy + dz * dz).sqrt();
        let inv = 1.0 / dist;
        let (ri, rj, rsum) = (self.arm_i_m[l], self.arm_j_m[l], self.overlap_m[l]);
        let overlap = rsum - dist;
        let r_eff = if STAGED_R_EFF {
            self.r_eff_m[l]
        } else {
            pair_r_eff(ri, rj, rsum)
        };
        (
            [dx * inv, dy * inv, dz * inv],
            overlap,
            ri - 0.5 * overlap,
            rj - 0.5 * overlap,
            r_eff,
        )
    }

    #[inline(always)]
    fn pair_geometry(&mut self) {
        for l in 0..LANES {
            let (n, overlap, arm_i, arm_j, r_eff) = self.geometry_of::<false>(l);
            self.n[0][l] = n[0];
            self.n[1][l] = n[1];
            self.n[2][l] = n[2];
            self.overlap_m[l] = overlap;
            self.arm_i_m[l] = arm_i;
            self.arm_j_m[l] = arm_j;
            self.r_eff_m[l] = r_eff;
        }
    }

    /// Lane l of a cylinder contact: normal, overlap, arms and R* from the centre's (x, y),
    /// R − r and r, with the operations of [`super::walls::PipeWalls::contacts`].
    #[inline(always)]
    fn cylinder_geometry_of(&self, l: usize) -> ([f64; 3], f64, f64, f64, f64) {
        let (x, y) = (self.n[0][l], self.n[1][l]);
        let (reach, ri) = (self.overlap_m[l], self.arm_i_m[l]);
        let rho = (x * x + y * y).sqrt();
        let overlap = rho - reach;
        (
            [x / rho, y / rho, 0.0],
            overlap,
            ri - overlap,
            self.arm_j_m[l],
            self.r_eff_m[l],
        )
    }

    /// LIGGGHTS `hertz tangential history` with the Coulomb limit, as
    /// [`super::contact::hertz_mindlin`], written with selects instead of branches.
    /// `GEOM`: what the lanes hold — the geometry ([`GIVEN`]), offsets and radii ([`PAIR`])
    /// or a cylinder contact's centre and reach ([`CYLINDER`]), turned into it on the way.
    #[inline(always)]
    fn hertz_mindlin<const ROLLING: bool, const GEOM: u8>(
        &mut self,
        mat: &ContactMaterial,
        dt: f64,
    ) {
        let two_y = 2.0 * mat.y_eff_pa;
        let eight_g = 8.0 * mat.g_eff_pa;
        let (mu, rf, damping, gt_n) = (
            mat.friction,
            mat.rolling_friction,
            mat.damping,
            mat.gamma_t_over_n,
        );
        for l in 0..LANES {
            let ([n0, n1, n2], overlap, ci, cj, r_eff) = if GEOM == PAIR {
                // R* as staged: a pair's radii do not change while it stays staged.
                self.geometry_of::<true>(l)
            } else if GEOM == CYLINDER {
                self.cylinder_geometry_of(l)
            } else {
                (
                    [self.n[0][l], self.n[1][l], self.n[2][l]],
                    self.overlap_m[l],
                    self.arm_i_m[l],
                    self.arm_j_m[l],
                    self.r_eff_m[l],
                )
            };
            let sqrt_rd = (r_eff * overlap).sqrt();
            let s_n = two_y * sqrt_rd;
            let s_t = eight_g * sqrt_rd;
            let k_n = (2.0 / 3.0) * s_n;
            let gamma_n = damping * (s_n * self.m_eff_kg[l]).sqrt();
            let gamma_t = gamma_n * gt_n;
            // Velocity of j's contact point minus i's: Δv − (a_i ω_i + a_j ω_j) × n.
            let (wi, wj) = (&self.w_i, &self.w_j);
            let ax = ci * wi[0][l] + cj * wj[0][l];
            let ay = ci * wi[1][l] + cj * wj[1][l];
            let az = ci * wi[2][l] + cj * wj[2][l];
            let vx = self.dv[0][l] - (ay * n2 - az * n1);
            let vy = self.dv[1][l] - (az * n0 - ax * n2);
            let vz = self.dv[2][l] - (ax * n1 - ay * n0);
            let vn = vx * n0 + vy * n1 + vz * n2;
            let (vtx, vty, vtz) = (vx - n0 * vn, vy - n1 * vn, vz - n2 * vn);
            // Normal force magnitude on i, positive = repulsive (pushes i along −n).
            let fn_mag = k_n * overlap - gamma_n * vn;
            // Shear history: accumulate, then project onto the tangent plane.
            let sh = &self.shear;
            let (hx, hy, hz) = (
                sh[0][l] + vtx * dt,
                sh[1][l] + vty * dt,
                sh[2][l] + vtz * dt,
            );
            let hn = hx * n0 + hy * n1 + hz * n2;
            let (hx, hy, hz) = (hx - n0 * hn, hy - n1 * hn, hz - n2 * hn);
            let (ex, ey, ez) = (hx * s_t, hy * s_t, hz * s_t);
            let e2 = ex * ex + ey * ey + ez * ez;
            let ft_max = mu * fn_mag.abs();
            // Sliding: the elastic part scaled to μ|F_n|, no damping, history scaled alike.
            let slide = e2 > ft_max * ft_max;
            let ratio = ft_max / e2.sqrt();
            let scale = if slide { ratio } else { 1.0 };
            let g = if slide { 0.0 } else { gamma_t };
            let (ftx, fty, ftz) = (
                ex * scale + vtx * g,
                ey * scale + vty * g,
                ez * scale + vtz * g,
            );
            self.shear[0][l] = hx * scale;
            self.shear[1][l] = hy * scale;
            self.shear[2][l] = hz * scale;
            let (f0, f1, f2) = (ftx - n0 * fn_mag, fty - n1 * fn_mag, ftz - n2 * fn_mag);
            self.force[0][l] = f0;
            self.force[1][l] = f1;
            self.force[2][l] = f2;
            // Lever-arm torques (n a) × F, plus rolling resistance M_r on i (−M_r on j).
            let (mut mx, mut my, mut mz) = (0.0, 0.0, 0.0);
            if ROLLING {
                let rx = wj[0][l] - wi[0][l];
                let ry = wj[1][l] - wi[1][l];
                let rz = wj[2][l] - wi[2][l];
                let rn = rx * n0 + ry * n1 + rz * n2;
                let (rx, ry, rz) = (rx - n0 * rn, ry - n1 * rn, rz - n2 * rn);
                let wn = (rx * rx + ry * ry + rz * rz).sqrt();
                let k_roll = rf * (k_n * overlap) * r_eff / wn;
                let k = if wn > 1e-12 { k_roll } else { 0.0 };
                (mx, my, mz) = (rx * k, ry * k, rz * k);
            }
            let cx = n1 * f2 - n2 * f1;
            let cy = n2 * f0 - n0 * f2;
            let cz = n0 * f1 - n1 * f0;
            self.torque_i[0][l] = cx * ci + mx;
            self.torque_i[1][l] = cy * ci + my;
            self.torque_i[2][l] = cz * ci + mz;
            self.torque_j[0][l] = cx * cj - mx;
            self.torque_j[1][l] = cy * cj - my;
            self.torque_j[2][l] = cz * cj - mz;
        }
    }
}

/// One pass over the blocks: what it does to each block.
trait Pass {
    fn block(&self, b: &mut Block);
}

/// Offsets and radii → unit normal, overlap, lever arms, R*.
struct Geometry;

impl Pass for Geometry {
    #[inline(always)]
    fn block(&self, b: &mut Block) {
        b.pair_geometry()
    }
}

/// What a block's lanes hold when Hertz–Mindlin runs: the geometry itself, …
const GIVEN: u8 = 0;
/// … a pair's offset x_j − x_i, radii and R* (see [`ContactBatch::pair_forces`]), …
const PAIR: u8 = 1;
/// … or a cylinder contact's centre (x, y), R − r and r.
const CYLINDER: u8 = 2;

/// Hertz–Mindlin with one material, with or without rolling resistance, on lanes holding
/// `GEOM`.
struct HertzMindlin<'a, const ROLLING: bool, const GEOM: u8> {
    mat: &'a ContactMaterial,
    dt_s: f64,
}

impl<const ROLLING: bool, const GEOM: u8> Pass for HertzMindlin<'_, ROLLING, GEOM> {
    #[inline(always)]
    fn block(&self, b: &mut Block) {
        b.hertz_mindlin::<ROLLING, GEOM>(self.mat, self.dt_s)
    }
}

#[inline(always)]
fn run_pass<P: Pass>(blocks: &mut [Block], pass: &P) {
    for b in blocks {
        pass.block(b);
    }
}

/// The pass over the blocks, compiled for the widest SIMD of this CPU.
fn dispatch<P: Pass>(blocks: &mut [Block], pass: &P) {
    on_widest_simd(
        #[inline(always)]
        || run_pass(blocks, pass),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::contact::{hertz_mindlin, ContactInput};

    /// The batch kernel gives the scalar Hertz–Mindlin's force, torques and history (to
    /// rounding) on sticking and sliding contacts, with and without rolling resistance.
    #[test]
    fn batch_matches_the_scalar_contact() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for rolling in [0.0, 0.02] {
            let mat = ContactMaterial::new(71e9, 0.34, 0.5, 0.5, rolling);
            let mut batch = ContactBatch::default();
            let mut want = Vec::new();
            let mut sliding = 0;
            for _ in 0..64 {
                let v = |rng: &mut rand_chacha::ChaCha8Rng, s: f64| {
                    Vector3::new(
                        rng.random_range(-s..s),
                        rng.random_range(-s..s),
                        rng.random_range(-s..s),
                    )
                };
                let n = v(&mut rng, 1.0).normalize();
                let (ri, rj) = (2.4e-3, 2.4e-3);
                let overlap: f64 = rng.random_range(1e-8..2e-6);
                let (ci, cj) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
                let (vi, vj, wi, wj) = (
                    v(&mut rng, 0.5),
                    v(&mut rng, 0.5),
                    v(&mut rng, 200.0),
                    v(&mut rng, 200.0),
                );
                let shear0 = v(&mut rng, 3e-6);
                let m = 1.2e-4;
                let r_eff = ri * rj / (ri + rj);
                let input = ContactInput {
                    normal: n,
                    overlap_m: overlap,
                    rel_vel: (vj + wj.cross(&(n * -cj))) - (vi + wi.cross(&(n * ci))),
                    rel_omega: wj - wi,
                    r_eff_m: r_eff,
                    m_eff_kg: m,
                };
                let mut sh = shear0;
                let cf = hertz_mindlin(&mat, &input, &mut sh, 1e-6);
                let tq_i = (n * ci).cross(&cf.force) + cf.rolling_torque;
                let tq_j = (n * cj).cross(&cf.force) - cf.rolling_torque;
                let f_n = cf.force.dot(&n);
                if ((cf.force - n * f_n).norm() - 0.5 * f_n.abs()).abs() < 1e-9 * f_n.abs() {
                    sliding += 1;
                }
                want.push([cf.force, tq_i, tq_j, sh]);
                batch.push(&StagedContact {
                    n,
                    overlap_m: overlap,
                    arm_i_m: ci,
                    arm_j_m: cj,
                    r_eff_m: r_eff,
                    m_eff_kg: m,
                    dv: vj - vi,
                    w_i: wi,
                    w_j: wj,
                    shear: shear0,
                });
            }
            let padded = batch.pad();
            batch.hertz_mindlin(&mat, 0..padded, 1e-6);
            assert!(sliding > 5, "the sample has sliding contacts ({sliding})");
            for (k, w) in want.iter().enumerate() {
                let got = batch.result(k);
                for (g, w) in got.iter().zip(w) {
                    let tol = 1e-9 * w.norm().max(1e-30);
                    assert!((g - w).norm() <= tol, "contact {k}: {g:?} vs {w:?}");
                }
            }
        }
    }

    /// The fused pass gives the two passes' forces, torques and histories to the bit.
    #[test]
    fn pair_forces_are_geometry_then_hertz_mindlin() {
        use rand::{RngExt, SeedableRng};
        for rolling in [0.0, 0.05] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let mat = ContactMaterial::new(71e9, 0.34, 0.5, 0.5, rolling);
            let mut two = ContactBatch::default();
            for _ in 0..37 {
                let r = |rng: &mut rand_chacha::ChaCha8Rng, s: f64| {
                    Vector3::new(
                        rng.random_range(-s..s),
                        rng.random_range(-s..s),
                        rng.random_range(-s..s),
                    )
                };
                let (ri, rj) = (rng.random_range(2e-3..3e-3), rng.random_range(2e-3..3e-3));
                let d = r(&mut rng, 1.0).normalize() * (ri + rj - rng.random_range(0.0..2e-5));
                two.push(&StagedContact {
                    n: d,
                    overlap_m: ri + rj,
                    arm_i_m: ri,
                    arm_j_m: rj,
                    r_eff_m: pair_r_eff(ri, rj, ri + rj),
                    m_eff_kg: rng.random_range(1e-4..2e-4),
                    dv: r(&mut rng, 0.5),
                    w_i: r(&mut rng, 200.0),
                    w_j: r(&mut rng, 200.0),
                    shear: r(&mut rng, 3e-6),
                });
            }
            let padded = two.pad();
            let mut fused = two.clone();
            two.pair_geometry(0..padded);
            two.hertz_mindlin(&mat, 0..padded, 1e-6);
            fused.pair_forces(&mat, 0..padded, 1e-6);
            let bits = |v: [Vector3<f64>; 4]| v.map(|x| [x.x, x.y, x.z].map(f64::to_bits));
            for k in 0..padded {
                assert_eq!(bits(two.result(k)), bits(fused.result(k)), "contact {k}");
            }
            assert!((0..37).all(|k| two.result(k)[0].norm() > 0.0));
        }
    }

    /// Cylinder contacts staged raw give the forces of contacts staged with the geometry of
    /// `PipeWalls::contacts`, to the bit.
    #[test]
    fn cylinder_forces_are_the_wall_contacts_forces() {
        use crate::dem::walls::{PipeWalls, Wall, WALLS};
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let walls = PipeWalls {
            radius_m: 0.0127,
            top_m: 0.5,
            top: false,
        };
        let mat = ContactMaterial::new(71e9, 0.34, 0.5, 0.9, 0.0);
        let (mut given, mut raw) = (ContactBatch::default(), ContactBatch::default());
        let mut hits = [(Wall::Cylinder, Vector3::zeros(), 0.0); WALLS];
        while given.len() < 21 {
            let r = 2.4e-3;
            let angle = rng.random_range(0.0..std::f64::consts::TAU);
            let rho = walls.radius_m - r + rng.random_range(0.0..1e-5);
            let p = Vector3::new(rho * angle.cos(), rho * angle.sin(), 0.1);
            let reach = walls.cylinder_reach(&p, r).expect("touches the cylinder");
            assert_eq!(walls.contacts(&p, r, &mut hits), 1);
            let (_, n, overlap) = hits[0];
            let v = Vector3::new(rng.random_range(-0.1..0.1), 0.05, -0.2);
            let w = Vector3::new(20.0, rng.random_range(-50.0..50.0), 3.0);
            let staged = |n, overlap_m, arm_i_m| StagedContact {
                n,
                overlap_m,
                arm_i_m,
                arm_j_m: 0.0,
                r_eff_m: r,
                m_eff_kg: 1.5e-4,
                dv: -v,
                w_i: w,
                w_j: Vector3::zeros(),
                shear: Vector3::new(1e-7, -2e-7, 3e-8),
            };
            given.push(&staged(n, overlap, r - overlap));
            raw.push(&staged(Vector3::new(p.x, p.y, 0.0), reach, r));
        }
        let padded = given.pad();
        raw.pad();
        given.hertz_mindlin(&mat, 0..padded, 1e-6);
        raw.cylinder_forces(&mat, 0..padded, 1e-6);
        let bits = |v: [Vector3<f64>; 4]| v.map(|x| [x.x, x.y, x.z].map(f64::to_bits));
        for k in 0..21 {
            assert_eq!(bits(given.result(k)), bits(raw.result(k)), "contact {k}");
            assert!(given.result(k)[0].norm() > 0.0);
        }
    }

    /// Pair geometry from centre offsets: unit normal, overlap, half-overlap arms and R*.
    #[test]
    fn pair_geometry_of_two_touching_spheres() {
        let mut batch = ContactBatch::default();
        batch.push(&StagedContact {
            n: Vector3::new(0.0, 3.0e-3, 4.0e-3),
            overlap_m: 5.1e-3,
            arm_i_m: 3.0e-3,
            arm_j_m: 2.1e-3,
            r_eff_m: 0.0,
            m_eff_kg: 1.0,
            dv: Vector3::zeros(),
            w_i: Vector3::zeros(),
            w_j: Vector3::zeros(),
            shear: Vector3::zeros(),
        });
        let padded = batch.pad();
        batch.pair_geometry(0..padded);
        let b = &batch.blocks[0];
        assert!((b.n[1][0] - 0.6).abs() < 1e-15 && (b.n[2][0] - 0.8).abs() < 1e-15);
        assert!((b.overlap_m[0] - 1e-4).abs() < 1e-15);
        assert!((b.arm_i_m[0] - 2.95e-3).abs() < 1e-15);
        assert!((b.arm_j_m[0] - 2.05e-3).abs() < 1e-15);
        assert!((b.r_eff_m[0] - 3.0e-3 * 2.1e-3 / 5.1e-3).abs() < 1e-15);
    }
}
