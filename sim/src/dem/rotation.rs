//! Rigid-body rotation over one time step, with the body's angular momentum L fixed in space.
//!
//! Spheres and symmetric tops (duos, straight trios: I_x = I_y) use the exact free motion:
//! H = |L|²/(2 I_x) + L_z² (1/I_z − 1/I_x)/2 splits into two commuting flows — a turn about L
//! at rate |L|/I_x and a turn about the body axis z at rate L_z (1/I_z − 1/I_x) — so their
//! composition is exact. Asymmetric bodies (bent trios) use the symplectic splitting of
//! Dullweber, Leimkuhler & McLachlan (1997). Both conserve L to rounding and keep the kinetic
//! energy error bounded, which a plain quaternion Euler update does not.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// How a body's principal moments are related; decides the rotation integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Symmetry {
    /// I_x = I_y = I_z.
    Spherical,
    /// I_x = I_y ≠ I_z (symmetry axis = body z).
    SymmetricTop,
    /// All different.
    Asymmetric,
}

impl Symmetry {
    pub fn of(inertia: &Vector3<f64>) -> Self {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
        match (close(inertia.x, inertia.y), close(inertia.y, inertia.z)) {
            (true, true) => Symmetry::Spherical,
            (true, false) => Symmetry::SymmetricTop,
            _ => Symmetry::Asymmetric,
        }
    }
}

/// Advances orientation `q` (body → space) over `dt_s` of free rotation.
#[inline]
pub fn drift(
    q: &mut UnitQuaternion<f64>,
    l_space: &Vector3<f64>,
    inv_inertia: &Vector3<f64>,
    sym: Symmetry,
    dt_s: f64,
) {
    match sym {
        Symmetry::Asymmetric => drift_split(q, l_space, inv_inertia, dt_s),
        Symmetry::Spherical | Symmetry::SymmetricTop => {
            // Turn about the space-fixed L by |L| dt / I_x.
            let mut qq = turn(l_space * (dt_s * inv_inertia.x)) * q.quaternion();
            if sym == Symmetry::SymmetricTop {
                // Turn about the body z axis by L_z dt (1/I_z − 1/I_x); L_z = L·e3 is a
                // constant of the free motion, so the old e3 serves.
                let (w, x, y, z) = (q.w, q.i, q.j, q.k);
                let e3 = Vector3::new(
                    2.0 * (x * z + w * y),
                    2.0 * (y * z - w * x),
                    1.0 - 2.0 * (x * x + y * y),
                );
                let lz = l_space.dot(&e3);
                qq *= turn(Vector3::new(
                    0.0,
                    0.0,
                    lz * dt_s * (inv_inertia.z - inv_inertia.x),
                ));
            }
            // One Newton step back to unit norm (no sqrt or division in the hot loop).
            let n2 = qq.norm_squared();
            *q = UnitQuaternion::new_unchecked(qq * (1.5 - 0.5 * n2));
        }
    }
}

/// Unit quaternion of the rotation by the vector `v` (axis × angle), from |v|² alone for
/// the small angles of a DEM step (Taylor series exact to rounding below 0.02 rad).
#[inline]
fn turn(v: Vector3<f64>) -> Quaternion<f64> {
    let t2 = v.norm_squared();
    if t2 < 4e-4 {
        // sin(θ/2)/θ and cos(θ/2) as series in x = (θ/2)² (constant reciprocals: no division).
        let x = t2 * 0.25;
        let s_over_t =
            0.5 * (1.0 - x * (1.0 / 6.0) * (1.0 - x * (1.0 / 20.0) * (1.0 - x * (1.0 / 42.0))));
        let c = 1.0
            - x * 0.5
                * (1.0 - x * (1.0 / 12.0) * (1.0 - x * (1.0 / 30.0) * (1.0 - x * (1.0 / 56.0))));
        Quaternion::new(c, v.x * s_over_t, v.y * s_over_t, v.z * s_over_t)
    } else {
        let t = t2.sqrt();
        let (s, c) = (0.5 * t).sin_cos();
        let k = s / t;
        Quaternion::new(c, v.x * k, v.y * k, v.z * k)
    }
}

/// The body z axis in space, R e_z: the third column of `q.to_rotation_matrix()` with the
/// same operations in the same order (bit-identical), without the other six entries. For
/// duos and straight trios (spheres on the body z axis) it is all the step needs.
#[inline]
pub fn body_z_axis(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (i, j, k, w) = (q.i, q.j, q.k, q.w);
    let (ww, ii, jj, kk) = (w * w, i * i, j * j, k * k);
    let (wj, ik, jk, wi) = (w * j * 2.0, i * k * 2.0, j * k * 2.0, w * i * 2.0);
    Vector3::new(wj + ik, jk - wi, ww - ii - jj + kk)
}

/// ω of a symmetric top from L and its body z axis `e3` (space frame): `omega_from`'s
/// formula.
#[inline]
pub fn omega_of_top(
    e3: &Vector3<f64>,
    l_space: &Vector3<f64>,
    inv_inertia: &Vector3<f64>,
) -> Vector3<f64> {
    l_space * inv_inertia.x + e3 * (l_space.dot(e3) * (inv_inertia.z - inv_inertia.x))
}

/// Angular velocity (space frame) from L, with R the body's rotation matrix:
/// ω = R I⁻¹ Rᵀ L.
#[inline]
pub fn omega_from(
    rot: &Matrix3<f64>,
    l_space: &Vector3<f64>,
    inv_inertia: &Vector3<f64>,
    sym: Symmetry,
) -> Vector3<f64> {
    match sym {
        Symmetry::Spherical => l_space * inv_inertia.x,
        Symmetry::SymmetricTop => omega_of_top(&rot.column(2).into_owned(), l_space, inv_inertia),
        Symmetry::Asymmetric => rot * (rot.transpose() * l_space).component_mul(inv_inertia),
    }
}

/// R1(h/2) R2(h/2) R3(h) R2(h/2) R1(h/2) of Dullweber, Leimkuhler & McLachlan (1997).
fn drift_split(
    q: &mut UnitQuaternion<f64>,
    l_space: &Vector3<f64>,
    inv_inertia: &Vector3<f64>,
    dt_s: f64,
) {
    let mut lb = q.inverse_transform_vector(l_space);
    let mut qq = *q.quaternion();
    let half = 0.5 * dt_s;
    for (axis, h) in [(0usize, half), (1, half), (2, dt_s), (1, half), (0, half)] {
        let theta = h * lb[axis] * inv_inertia[axis];
        let (s, c) = half_angle_sin_cos(theta);
        // q ← q ⊗ rot(axis, θ): body turns by θ about its own axis.
        let mut r = Quaternion::new(c, 0.0, 0.0, 0.0);
        r.coords[axis] = s; // coords = (i, j, k, w)
        qq *= r;
        // Body-frame L turns by −θ about the same axis.
        let (sf, cf) = (2.0 * s * c, c * c - s * s);
        let (a, b) = match axis {
            0 => (1, 2),
            1 => (2, 0),
            _ => (0, 1),
        };
        let (la, lb_) = (lb[a], lb[b]);
        lb[a] = cf * la + sf * lb_;
        lb[b] = -sf * la + cf * lb_;
    }
    *q = UnitQuaternion::new_normalize(qq);
}

/// sin(θ/2), cos(θ/2); Taylor series for the tiny angles of a DEM step (exact to rounding
/// below 1e-2 rad), libm otherwise.
#[inline]
fn half_angle_sin_cos(theta: f64) -> (f64, f64) {
    let x = 0.5 * theta;
    if x.abs() < 1e-2 {
        // Reciprocal constants: a division here would cost more than the whole series.
        const I6: f64 = 1.0 / 6.0;
        const I20: f64 = 1.0 / 20.0;
        const I42: f64 = 1.0 / 42.0;
        const I12: f64 = 1.0 / 12.0;
        const I30: f64 = 1.0 / 30.0;
        const I56: f64 = 1.0 / 56.0;
        let x2 = x * x;
        let s = x * (1.0 - x2 * I6 * (1.0 - x2 * I20 * (1.0 - x2 * I42)));
        let c = 1.0 - x2 * 0.5 * (1.0 - x2 * I12 * (1.0 - x2 * I30 * (1.0 - x2 * I56)));
        (s, c)
    } else {
        x.sin_cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_and_split_integrators_agree_for_a_symmetric_top() {
        let inertia = Vector3::new(1.0 / 2.8, 1.0 / 2.8, 1.0 / 0.8); // inverse moments
        let l = Vector3::new(0.3, -0.5, 0.9);
        let (mut a, mut b) = (
            UnitQuaternion::from_euler_angles(0.2, 0.4, -0.1),
            UnitQuaternion::identity(),
        );
        b *= a;
        for _ in 0..2000 {
            drift(&mut a, &l, &inertia, Symmetry::SymmetricTop, 1e-4);
            drift_split(&mut b, &l, &inertia, 1e-4);
        }
        assert!(a.angle_to(&b) < 1e-6, "{}", a.angle_to(&b));
    }

    #[test]
    fn body_z_axis_is_the_rotation_matrix_column_bit_for_bit() {
        for (r, p, y) in [
            (0.2, 0.4, -0.1),
            (-2.9, 1.1, 0.7),
            (0.0, 0.0, 0.0),
            (3.0, -1.5, 2.2),
        ] {
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let col = q.to_rotation_matrix().into_inner().column(2).into_owned();
            let e3 = body_z_axis(&q);
            for a in 0..3 {
                assert_eq!(e3[a].to_bits(), col[a].to_bits());
            }
            // And the arm of a sphere on the axis: R (0, 0, z) = z e3 exactly.
            let arm = q.to_rotation_matrix().into_inner() * Vector3::new(0.0, 0.0, 2.4e-3);
            assert_eq!(arm, e3 * 2.4e-3);
        }
    }

    #[test]
    fn turn_series_matches_libm() {
        for &t in &[1e-9, 1e-5, 3e-3, 1.9e-2] {
            let q = turn(Vector3::new(0.0, t, 0.0));
            assert!((q.j - (0.5 * t).sin()).abs() < 1e-17);
            assert!((q.w - (0.5 * t).cos()).abs() < 1e-16);
        }
    }

    #[test]
    fn small_angle_series_matches_libm() {
        for &t in &[1e-9, 1e-5, 3e-3, 1.9e-2] {
            let (s, c) = half_angle_sin_cos(t);
            assert!((s - (0.5 * t).sin()).abs() < 1e-17);
            assert!((c - (0.5 * t).cos()).abs() < 1e-16);
        }
    }

    #[test]
    fn rotation_about_a_principal_axis_is_exact() {
        // Spin about body z only: after time T the angle is ω T.
        let inertia = Vector3::new(0.5, 0.5, 1.0); // inverse moments
        let l = Vector3::new(0.0, 0.0, 3.0); // ω = 3 rad/s
        let mut q = UnitQuaternion::identity();
        for _ in 0..1000 {
            drift(&mut q, &l, &inertia, Symmetry::SymmetricTop, 1e-3);
        }
        assert!((q.angle() - 3.0).abs() < 1e-9);
    }
}
