//! The first half of velocity Verlet ([`super::rotation::drift`] included) for eight bodies
//! of one lone-sphere or axial-top template at once, one body per SIMD lane. Scalar, the
//! step of one duo is a single chain of dependent operations (two small-angle turns, two
//! quaternion products, a renormalisation): the core waits on it. Side by side in lanes the
//! eight chains run in parallel. Every lane does the scalar path's operations in the same
//! order and without fused multiply-add, so the results are the same bits (tested below).

use super::contact_batch::LANES;
use super::simd::on_widest_simd;

type Lanes = [f64; LANES];

/// Largest |turn|² (rad²) of the small-angle series, as `rotation::turn`.
const SERIES_LIMIT: f64 = 4e-4;

/// One block's inputs; the outputs overwrite them in place.
#[derive(Debug, Clone, Copy, Default)]
pub struct KickBlock {
    /// Velocity (m/s) in, kicked velocity out.
    pub vel: [Lanes; 3],
    /// Total force of the last step (N).
    pub force: [Lanes; 3],
    /// Angular momentum (kg·m²/s) in, kicked out.
    pub ang: [Lanes; 3],
    /// Torque of the last step (N·m).
    pub torque: [Lanes; 3],
    /// Centre of mass (m) in, drifted out.
    pub pos: [Lanes; 3],
    /// Orientation (w, i, j, k) in, drifted out.
    pub quat: [Lanes; 4],
    /// Out: angular velocity at the half step (rad/s).
    pub omega: [Lanes; 3],
    /// Out: body z axis in space (axial tops only).
    pub e3: [Lanes; 3],
}

/// The template's constants a block needs.
#[derive(Debug, Clone, Copy)]
pub struct KickConstants {
    /// h / m: half step over the mass (s/kg).
    pub h_inv_mass: f64,
    /// Half step (s), torque → angular momentum.
    pub h: f64,
    /// Full step (s).
    pub dt: f64,
    /// Inverse principal moments (1/(kg·m²)).
    pub inv_inertia: [f64; 3],
    /// False: a lone sphere (one turn, no body axis); true: an axial symmetric top.
    pub top: bool,
}

/// Kicks and drifts the block; false (and the block untouched in its outputs' meaning) when
/// some lane turns by more than the series covers — then the caller takes the scalar path.
pub fn kick_drift_block(b: &mut KickBlock, c: &KickConstants) -> bool {
    on_widest_simd(
        #[inline(always)]
        || block(b, c),
    )
}

/// sin(θ/2)/θ and cos(θ/2) from x = θ²/4: `rotation::turn`'s series, same operations.
#[inline(always)]
fn series(x: f64) -> (f64, f64) {
    let s_over_t =
        0.5 * (1.0 - x * (1.0 / 6.0) * (1.0 - x * (1.0 / 20.0) * (1.0 - x * (1.0 / 42.0))));
    let c = 1.0
        - x * 0.5 * (1.0 - x * (1.0 / 12.0) * (1.0 - x * (1.0 / 30.0) * (1.0 - x * (1.0 / 56.0))));
    (s_over_t, c)
}

/// a ⊗ b with quaternions as (w, i, j, k): nalgebra's formula and order.
#[inline(always)]
fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let ([aw, ai, aj, ak], [bw, bi, bj, bk]) = (a, b);
    [
        aw * bw - ai * bi - aj * bj - ak * bk,
        aw * bi + ai * bw + aj * bk - ak * bj,
        aw * bj - ai * bk + aj * bw + ak * bi,
        aw * bk + ai * bj - aj * bi + ak * bw,
    ]
}

/// [`kick_drift_block`] for a caller already compiled for the SIMD it wants (inlined there,
/// the block can stay in registers).
#[inline(always)]
pub fn block(b: &mut KickBlock, c: &KickConstants) -> bool {
    // The template's kind picked once for the block: tested inside the lane loop, it became
    // masked stores of e3 and ω (slow on AMD's cores: 15 % of the kick-drift there).
    if c.top {
        block_of::<true>(b, c)
    } else {
        block_of::<false>(b, c)
    }
}

/// [`block`] for an axial top (`TOP`) or a lone sphere.
#[inline(always)]
fn block_of<const TOP: bool>(b: &mut KickBlock, c: &KickConstants) -> bool {
    let [ix, _, iz] = c.inv_inertia;
    let mut ok = true;
    for l in 0..LANES {
        let v = [0, 1, 2].map(|a| b.vel[a][l] + b.force[a][l] * c.h_inv_mass);
        let am = [0, 1, 2].map(|a| b.ang[a][l] + b.torque[a][l] * c.h);
        let x = [0, 1, 2].map(|a| b.pos[a][l] + v[a] * c.dt);
        let q = [0, 1, 2, 3].map(|a| b.quat[a][l]);
        // Turn about the space-fixed L by |L| dt / I_x.
        let dti = c.dt * ix;
        let t = am.map(|m| m * dti);
        let t2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
        ok &= t2 < SERIES_LIMIT;
        let (s, co) = series(t2 * 0.25);
        let mut qq = qmul([co, t[0] * s, t[1] * s, t[2] * s], q);
        if TOP {
            // Turn about the old body z axis by L_z dt (1/I_z − 1/I_x).
            let [w, qi, qj, qk] = q;
            let e3_old = [
                2.0 * (qi * qk + w * qj),
                2.0 * (qj * qk - w * qi),
                1.0 - 2.0 * (qi * qi + qj * qj),
            ];
            let lz = am[0] * e3_old[0] + am[1] * e3_old[1] + am[2] * e3_old[2];
            // A turn about z alone: |t|² = t_z² and zero x, y parts, exactly as the general
            // vector turn computes them (0 + 0 + t_z², 0 · s).
            let tz = lz * c.dt * (iz - ix);
            let tz2 = tz * tz;
            ok &= tz2 < SERIES_LIMIT;
            let (sz, cz) = series(tz2 * 0.25);
            qq = qmul(qq, [cz, 0.0, 0.0, tz * sz]);
        }
        // One Newton step back to unit norm; |q|² summed in nalgebra's order (i² + k²) +
        // (j² + w²), found by comparing bits over 10⁵ random quaternions.
        let n2 = (qq[1] * qq[1] + qq[3] * qq[3]) + (qq[2] * qq[2] + qq[0] * qq[0]);
        let f = 1.5 - 0.5 * n2;
        let qn = qq.map(|e| e * f);
        for a in 0..3 {
            b.vel[a][l] = v[a];
            b.ang[a][l] = am[a];
            b.pos[a][l] = x[a];
        }
        for (lanes, e) in b.quat.iter_mut().zip(qn) {
            lanes[l] = e;
        }
        if TOP {
            // `rotation::body_z_axis` and `rotation::omega_of_top`.
            let [w, qi, qj, qk] = qn;
            let (ww, ii, jj, kk) = (w * w, qi * qi, qj * qj, qk * qk);
            let (wj, ik, jk, wi) = (w * qj * 2.0, qi * qk * 2.0, qj * qk * 2.0, w * qi * 2.0);
            let e3 = [wj + ik, jk - wi, ww - ii - jj + kk];
            let le = am[0] * e3[0] + am[1] * e3[1] + am[2] * e3[2];
            let k = le * (iz - ix);
            for a in 0..3 {
                b.e3[a][l] = e3[a];
                b.omega[a][l] = am[a] * ix + e3[a] * k;
            }
        } else {
            for (lanes, m) in b.omega.iter_mut().zip(am) {
                lanes[l] = m * ix;
            }
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::rotation::{self, Symmetry};
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    use rand::{RngExt, SeedableRng};

    /// Random bodies through the block and through `rotation::drift` + `omega_of_top`:
    /// the same bits.
    #[test]
    fn lanes_give_the_scalar_paths_bits() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for top in [false, true] {
            let inv_inertia = if top {
                Vector3::new(2.1e8, 2.1e8, 6.0e8)
            } else {
                Vector3::new(4.0e8, 4.0e8, 4.0e8)
            };
            let sym = if top {
                Symmetry::SymmetricTop
            } else {
                Symmetry::Spherical
            };
            for _ in 0..200 {
                let (dt, h_inv_mass, h) = (1e-6, 0.5e-6 / 3.3e-4, 0.5e-6);
                let c = KickConstants {
                    h_inv_mass,
                    h,
                    dt,
                    inv_inertia: [inv_inertia.x, inv_inertia.y, inv_inertia.z],
                    top,
                };
                let mut b = KickBlock::default();
                let mut r = |s: f64| rng.random_range(-s..s);
                for l in 0..LANES {
                    for a in 0..3 {
                        b.vel[a][l] = r(0.5);
                        b.force[a][l] = r(1e-2);
                        b.ang[a][l] = r(1e-9);
                        b.torque[a][l] = r(1e-6);
                        b.pos[a][l] = r(0.1);
                    }
                    let q = UnitQuaternion::from_euler_angles(r(3.0), r(1.5), r(3.0));
                    for (a, e) in [q.w, q.i, q.j, q.k].into_iter().enumerate() {
                        b.quat[a][l] = e;
                    }
                }
                let before = b;
                assert!(kick_drift_block(&mut b, &c));
                for l in 0..LANES {
                    let g = |v: &[Lanes; 3]| Vector3::new(v[0][l], v[1][l], v[2][l]);
                    let v = g(&before.vel) + g(&before.force) * h_inv_mass;
                    let am = g(&before.ang) + g(&before.torque) * h;
                    let x = g(&before.pos) + v * dt;
                    let mut q = UnitQuaternion::new_unchecked(Quaternion::new(
                        before.quat[0][l],
                        before.quat[1][l],
                        before.quat[2][l],
                        before.quat[3][l],
                    ));
                    rotation::drift(&mut q, &am, &inv_inertia, sym, dt);
                    let w = if top {
                        let e3 = rotation::body_z_axis(&q);
                        assert_eq!(e3, g(&b.e3));
                        rotation::omega_of_top(&e3, &am, &inv_inertia)
                    } else {
                        am * inv_inertia.x
                    };
                    let bits = |v: Vector3<f64>| v.map(f64::to_bits);
                    assert_eq!(bits(v), bits(g(&b.vel)));
                    assert_eq!(bits(am), bits(g(&b.ang)));
                    assert_eq!(bits(x), bits(g(&b.pos)));
                    assert_eq!(bits(w), bits(g(&b.omega)));
                    let qb = [q.w, q.i, q.j, q.k].map(f64::to_bits);
                    let ql = [0, 1, 2, 3].map(|a| b.quat[a][l].to_bits());
                    assert_eq!(qb, ql, "top {top}, lane {l}");
                }
            }
        }
    }

    #[test]
    fn a_turn_beyond_the_series_is_refused() {
        let mut b = KickBlock::default();
        b.quat[0] = [1.0; LANES];
        b.ang[0][3] = 1.0; // |L| dt / I = 1e-6 · 4e8 = 400 rad
        let c = KickConstants {
            h_inv_mass: 0.0,
            h: 0.0,
            dt: 1e-6,
            inv_inertia: [4e8; 3],
            top: false,
        };
        assert!(!kick_drift_block(&mut b, &c));
    }
}
