//! Fluid–particle drag on one sphere: the Di Felice (1994) law as CFDEM implements it
//! (cfd-dem-anchors.md §1.5) — Dallavalle's drag coefficient with the voidage correction
//! ε^(−χ), χ = 3.7 − 0.65 exp(−(1.5 − log10 Re)²/2).

use nalgebra::Vector3;

/// Dallavalle's drag coefficient C_d = (0.63 + 4.8/√Re)².
#[inline]
pub fn dallavalle_cd(re: f64) -> f64 {
    let a = 0.63 + 4.8 / re.max(1e-12).sqrt();
    a * a
}

/// Di Felice exponent χ(Re).
#[inline]
pub fn di_felice_chi(re: f64) -> f64 {
    let l = re.max(1e-12).log10();
    3.7 - 0.65 * (-(1.5 - l) * (1.5 - l) / 2.0).exp()
}

/// Drag on a sphere of diameter `d_m` with velocity `u_p` in fluid of local velocity `u_f`
/// and void fraction `eps` (N): F = ½ C_d ρ_f (π d²/4) ε² |u_r| u_r ε^(−χ), u_r = u_f − u_p,
/// Re = ρ_f d ε |u_r| / μ.
pub fn di_felice_force(
    u_f: &Vector3<f64>,
    u_p: &Vector3<f64>,
    eps: f64,
    d_m: f64,
    rho_f: f64,
    mu_f: f64,
) -> Vector3<f64> {
    let ur = u_f - u_p;
    let mag = ur.norm();
    if mag == 0.0 {
        return Vector3::zeros();
    }
    let re = rho_f * d_m * eps * mag / mu_f;
    let cd = dallavalle_cd(re);
    let area = std::f64::consts::PI * d_m * d_m / 4.0;
    ur * (0.5 * cd * rho_f * area * eps * eps * mag * eps.powf(-di_felice_chi(re)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_velocity_of_the_paper_bead_is_on_the_drag_curve() {
        // Balance drag and buoyant weight for d = 4.8 mm Al in water: Dallavalle gives
        // u_t ≈ 0.454 m/s (cfd-dem-anchors.md §0); bisection on the force, tolerance 1 %.
        let (d, rho_p, rho_f, mu) = (4.8e-3, 2760.0, 1000.0, 1e-3);
        let w = (rho_p - rho_f) * 9.81 * std::f64::consts::PI * d * d * d / 6.0;
        let (mut lo, mut hi) = (0.01, 2.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let f = di_felice_force(
                &Vector3::zeros(),
                &Vector3::new(0.0, 0.0, -mid),
                1.0,
                d,
                rho_f,
                mu,
            );
            if f.z > w {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        assert!((lo / 0.454 - 1.0).abs() < 0.01, "u_t = {lo}");
    }
}
