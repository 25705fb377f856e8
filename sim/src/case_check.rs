//! Physical checks of a case before anything runs: impossible values are reported with the
//! key they belong to.

use crate::case::Case;
use crate::dem::clump::ClumpTemplate;
use crate::dem::contact::ContactMaterial;

/// Random close packing: no more solid than this fraction fits in a volume.
const MAX_PACKING: f64 = 0.64;

/// `Err((dotted_key, message))` for the first impossible value.
pub fn check(c: &Case) -> Result<(), (String, String)> {
    let err = |k: &str, m: String| Err((k.to_string(), m));
    let positive = [
        ("pipe.diameter_m", c.pipe.diameter_m),
        ("pipe.length_m", c.pipe.length_m),
        ("fluid.density", c.fluid.density),
        ("fluid.viscosity", c.fluid.viscosity),
        ("particles.sphere_diameter_m", c.particles.sphere_diameter_m),
        ("particles.density", c.particles.density),
        ("particles.youngs_modulus_pa", c.particles.youngs_modulus_pa),
        ("time.dem_dt_s", c.time.dem_dt_s),
        ("time.output_interval_s", c.time.output_interval_s),
        ("cfd.pressure_tolerance", c.cfd.pressure_tolerance),
        ("cfd.spread_porosity", c.cfd.spread_porosity),
    ];
    for (k, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return err(k, format!("must be a positive number, got {v}"));
        }
    }
    let non_negative = [
        (
            "fluid.superficial_velocity_m_s",
            c.fluid.superficial_velocity_m_s,
        ),
        ("fluid.ramp_s", c.fluid.ramp_s),
        (
            "fluid.added_mass_coefficient",
            c.fluid.added_mass_coefficient,
        ),
        ("particles.friction_pp", c.particles.friction_pp),
        ("particles.friction_pw", c.particles.friction_pw),
        ("particles.rolling_friction", c.particles.rolling_friction),
        ("particles.insert_z_min_m", c.particles.insert_z_min_m),
        ("particles.insert_z_max_m", c.particles.insert_z_max_m),
        ("time.settle_s", c.time.settle_s),
        ("time.end_s", c.time.end_s),
        ("output.checkpoint_s", c.output.checkpoint_s),
        ("output.fluid_vtk_s", c.output.fluid_vtk_s),
    ];
    for (k, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return err(k, format!("must be a number ≥ 0, got {v}"));
        }
    }
    let p = &c.particles;
    if !(p.poisson > -1.0 && p.poisson < 0.5) {
        return err(
            "particles.poisson",
            format!("must lie in (−1, 0.5), got {}", p.poisson),
        );
    }
    if !(p.restitution > 0.0 && p.restitution <= 1.0) {
        return err(
            "particles.restitution",
            format!("must lie in (0, 1], got {}", p.restitution),
        );
    }
    if p.count == 0 {
        return err("particles.count", "must be at least 1".into());
    }
    if c.time.coupling_interval == 0 {
        return err(
            "time.coupling_interval",
            "must be at least 1 DEM step".into(),
        );
    }
    if c.cfd.cells_across < 4 {
        return err(
            "cfd.cells_across",
            format!("must be at least 4, got {}", c.cfd.cells_across),
        );
    }
    if c.cfd.correctors == 0 {
        return err("cfd.correctors", "must be at least 1".into());
    }
    if !(c.cfd.void_fraction_min > 0.0 && c.cfd.void_fraction_min < 1.0) {
        return err(
            "cfd.void_fraction_min",
            format!("must lie in (0, 1), got {}", c.cfd.void_fraction_min),
        );
    }
    if c.time.end_s < c.time.settle_s && c.fluid.enabled {
        return err(
            "time.end_s",
            format!(
                "({}) is before time.settle_s ({})",
                c.time.end_s, c.time.settle_s
            ),
        );
    }
    let tpl = ClumpTemplate::new(p.shape, p.sphere_diameter_m, p.density, p.bent_angle_deg);
    if 2.0 * tpl.radius_m >= c.pipe.diameter_m {
        return err(
            "particles.sphere_diameter_m",
            format!(
                "({} m) does not fit in the pipe (diameter {} m)",
                p.sphere_diameter_m, c.pipe.diameter_m
            ),
        );
    }
    // dt ≤ t_H / 10 for the fastest expected impact: free fall over the insertion height.
    let mat = ContactMaterial::new(
        p.youngs_modulus_pa,
        p.poisson,
        p.restitution,
        p.friction_pp,
        0.0,
    );
    let v_impact = (2.0 * 9.81 * c.insert_z_max()).sqrt().max(1.0);
    let t_hertz = mat.hertz_time(0.5 * tpl.radius_m, 0.5 * tpl.mass_kg, v_impact);
    if c.time.check_time_step && c.time.dem_dt_s > 0.1 * t_hertz {
        return err(
            "time.dem_dt_s",
            format!(
                "{:.3e} s is larger than a tenth of the Hertz contact time ({:.3e} s at {:.2} m/s impacts): use ≤ {:.2e} s (or time.check_time_step = false for a stability study)",
                c.time.dem_dt_s,
                t_hertz,
                v_impact,
                0.1 * t_hertz
            ),
        );
    }
    let volume = c.pipe_area() * c.pipe.length_m;
    if c.solid_volume() > MAX_PACKING * volume {
        return err(
            "particles.count",
            format!(
                "{} elements ({:.3e} m³ of solid) do not fit in the pipe ({:.3e} m³ at most at packing {MAX_PACKING})",
                p.count,
                c.solid_volume(),
                MAX_PACKING * volume
            ),
        );
    }
    if c.insert_z_max() > c.pipe.length_m || c.particles.insert_z_min_m >= c.insert_z_max() {
        return err(
            "particles.insert_z_max_m",
            format!(
                "insertion region [{}, {}] m must lie inside the pipe (0, {}] m",
                c.particles.insert_z_min_m,
                c.insert_z_max(),
                c.pipe.length_m
            ),
        );
    }
    Ok(())
}
