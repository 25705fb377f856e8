//! Hertz–Mindlin contact with tangential history and Coulomb limit, damping from the
//! restitution coefficient exactly as LIGGGHTS `gran model hertz tangential history`
//! (cfd-dem-anchors.md §2.1).

use nalgebra::Vector3;

/// Material constants of one kind of contact (particle–particle or particle–wall).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactMaterial {
    /// Effective Young's modulus Y* = 1 / [(1−ν_i²)/E_i + (1−ν_j²)/E_j] (Pa).
    pub y_eff_pa: f64,
    /// Effective shear modulus G* = 1 / [2(2−ν_i)(1+ν_i)/E_i + …] (Pa).
    pub g_eff_pa: f64,
    /// β = ln e / √(ln² e + π²) (negative for e < 1).
    pub beta: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Rolling friction coefficient (constant directional torque, LIGGGHTS `cdt`); 0 = off.
    pub rolling_friction: f64,
    /// −2 √(5/6) β, so γ_n = this × √(S_n m*).
    pub damping: f64,
    /// γ_t / γ_n = √(S_t / S_n) = √(4 G* / Y*).
    pub gamma_t_over_n: f64,
}

impl ContactMaterial {
    /// Contact between two bodies of the same material (E, ν), restitution e, friction μ.
    pub fn new(
        youngs_pa: f64,
        poisson: f64,
        restitution: f64,
        friction: f64,
        rolling: f64,
    ) -> Self {
        let y_eff_pa = 1.0 / (2.0 * (1.0 - poisson * poisson) / youngs_pa);
        let g_eff_pa = 1.0 / (2.0 * 2.0 * (2.0 - poisson) * (1.0 + poisson) / youngs_pa);
        let ln_e = restitution.ln();
        let beta = ln_e / (ln_e * ln_e + std::f64::consts::PI * std::f64::consts::PI).sqrt();
        ContactMaterial {
            y_eff_pa,
            g_eff_pa,
            beta,
            friction,
            rolling_friction: rolling,
            damping: -2.0 * (5.0f64 / 6.0).sqrt() * beta,
            gamma_t_over_n: (4.0 * g_eff_pa / y_eff_pa).sqrt(),
        }
    }

    /// Hertz contact duration (s) for an impact at `speed_m_s`, as LIGGGHTS'
    /// `check/timestep/gran`: t_H = 2.87 (m*² / (R* Y*² v))^0.2.
    pub fn hertz_time(&self, r_eff_m: f64, m_eff_kg: f64, speed_m_s: f64) -> f64 {
        2.87 * (m_eff_kg * m_eff_kg / (r_eff_m * self.y_eff_pa * self.y_eff_pa * speed_m_s))
            .powf(0.2)
    }
}

/// Geometry and kinematics of one contact, seen from body i.
#[derive(Debug, Clone, Copy)]
pub struct ContactInput {
    /// Unit normal from i toward j (or toward the wall).
    pub normal: Vector3<f64>,
    /// Overlap δ_n > 0 (m).
    pub overlap_m: f64,
    /// Velocity of j's contact point minus i's (m/s).
    pub rel_vel: Vector3<f64>,
    /// Relative angular velocity ω_j − ω_i (rad/s), for rolling friction.
    pub rel_omega: Vector3<f64>,
    /// Effective radius R* (m).
    pub r_eff_m: f64,
    /// Effective mass m* (kg), from the body masses.
    pub m_eff_kg: f64,
}

/// Force on body i (j gets the opposite) and the rolling-resistance torque on i.
#[derive(Debug, Clone, Copy)]
pub struct ContactForce {
    pub force: Vector3<f64>,
    pub rolling_torque: Vector3<f64>,
}

/// Hertz–Mindlin force for one step; updates the tangential history `shear` (m). The force
/// loop runs the same model on many contacts at once (`contact_batch`); this one-contact
/// form is its reference.
pub fn hertz_mindlin(
    mat: &ContactMaterial,
    c: &ContactInput,
    shear: &mut Vector3<f64>,
    dt_s: f64,
) -> ContactForce {
    let sqrt_rd = (c.r_eff_m * c.overlap_m).sqrt();
    let sqrt_sn_m = (2.0 * mat.y_eff_pa * sqrt_rd * c.m_eff_kg).sqrt();
    let n = c.normal;
    let s_n = 2.0 * mat.y_eff_pa * sqrt_rd;
    let s_t = 8.0 * mat.g_eff_pa * sqrt_rd;
    let k_n = (2.0 / 3.0) * s_n;
    let gamma_n = mat.damping * sqrt_sn_m;
    let gamma_t = gamma_n * mat.gamma_t_over_n;

    let vn = c.rel_vel.dot(&n);
    let vt = c.rel_vel - n * vn;
    // Normal force magnitude on i, positive = repulsive (pushes i along −n).
    let fn_mag = k_n * c.overlap_m - gamma_n * vn;

    // Shear history: accumulate, then project onto the tangent plane (LIGGGHTS projects).
    *shear += vt * dt_s;
    *shear -= n * shear.dot(&n);
    let ft_el = *shear * s_t;
    let ft_max = mat.friction * fn_mag.abs();
    let ft = if ft_el.norm_squared() > ft_max * ft_max {
        // Sliding: elastic part scaled to μ|F_n|, no damping, history reset to match.
        let scaled = ft_el * (ft_max / ft_el.norm());
        *shear = scaled / s_t;
        scaled
    } else {
        ft_el + vt * gamma_t
    };
    let force = -n * fn_mag + ft;

    let rolling_torque = if mat.rolling_friction > 0.0 {
        let w = c.rel_omega - n * c.rel_omega.dot(&n);
        let wn = w.norm();
        if wn > 1e-12 {
            w * (mat.rolling_friction * (k_n * c.overlap_m) * c.r_eff_m / wn)
        } else {
            Vector3::zeros()
        }
    } else {
        Vector3::zeros()
    };
    ContactForce {
        force,
        rolling_torque,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effective_moduli_match_the_anchor_values() {
        let m = ContactMaterial::new(71e9, 0.34, 0.5, 0.5, 0.0);
        // cfd-dem-anchors.md §0: Y* = 4.01e10 Pa, β(0.5) = −0.2155.
        assert!((m.y_eff_pa - 4.01e10).abs() / 4.01e10 < 0.002);
        assert!((m.beta + 0.2155).abs() < 1e-4);
    }

    #[test]
    fn hertz_time_matches_the_anchor() {
        // §0: pp contact time ≈ 17 µs at 0.5 m/s (R* = 1.2 mm, m* = 7.99e-5 kg).
        let m = ContactMaterial::new(71e9, 0.34, 0.5, 0.5, 0.0);
        let t = m.hertz_time(1.2e-3, 7.99e-5, 0.5);
        assert!((t - 17e-6).abs() < 1e-6, "{t}");
    }
}
