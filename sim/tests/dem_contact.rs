//! Single-contact physics of the DEM against analytic results (tolerances stated per test).

use fluidbed_sim::case::Shape;
use fluidbed_sim::dem::clump::ClumpTemplate;
use fluidbed_sim::dem::contact::ContactMaterial;
use fluidbed_sim::dem::{DemParams, DemState};
use nalgebra::{UnitQuaternion, Vector3};

const D: f64 = 4.8e-3;
const RHO: f64 = 2760.0;

fn state(gravity: bool) -> DemState {
    let mut p = DemParams::default();
    if !gravity {
        p.gravity = Vector3::zeros();
    }
    p.walls.top_m = 0.2;
    p.walls.radius_m = 1.0; // far away: these tests are about the floor and pairs
    let mut s = DemState::new(p);
    s.add_template(ClumpTemplate::new(Shape::Sphere, D, RHO, 0.0));
    s
}

/// Contact duration of the damped Hertz model of LIGGGHTS for a normal impact at `v`, from
/// its equation of motion m* ẍ = −(4/3) Y* √R* x^{3/2} − γ_n(x) ẋ integrated by RK4 with
/// 20 000 steps per contact (independent of the DEM code's integrator). Returns (duration,
/// outgoing speed / incoming).
fn damped_hertz(s: &DemState, pp: bool, r_eff: f64, m_eff: f64, v: f64) -> (f64, f64) {
    let mat = if pp { s.params.pp } else { s.params.pw };
    let y = mat.y_eff_pa;
    let damp = -2.0 * (5.0f64 / 6.0).sqrt() * mat.beta;
    let acc = |x: f64, u: f64| -> f64 {
        let xp = x.max(0.0);
        let sn = 2.0 * y * (r_eff * xp).sqrt();
        let f = (2.0 / 3.0) * sn * xp + damp * (sn * m_eff).sqrt() * u;
        -f / m_eff
    };
    let h = mat.hertz_time(r_eff, m_eff, v) / 20_000.0;
    let (mut x, mut u, mut t) = (0.0f64, v, 0.0f64);
    loop {
        let (k1x, k1u) = (u, acc(x, u));
        let (k2x, k2u) = (u + 0.5 * h * k1u, acc(x + 0.5 * h * k1x, u + 0.5 * h * k1u));
        let (k3x, k3u) = (u + 0.5 * h * k2u, acc(x + 0.5 * h * k2x, u + 0.5 * h * k2u));
        let (k4x, k4u) = (u + h * k3u, acc(x + h * k3x, u + h * k3u));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        if xn < 0.0 && t > 0.0 {
            return (t + h * x / (x - xn), -un / v);
        }
        (x, u, t) = (xn, un, t + h);
    }
}

/// Steps until the contact ends. `overlap` is negative before and after the contact; the
/// start and end times are interpolated linearly between steps. Returns (|v_n out| / |v_n in|,
/// contact duration in s).
fn impact(
    s: &mut DemState,
    normal_speed: impl Fn(&DemState) -> f64,
    overlap: impl Fn(&DemState) -> f64,
) -> (f64, f64) {
    let v_in = normal_speed(s);
    let dt = s.params.dt_s;
    let mut prev = overlap(s);
    let mut t_start = None;
    for k in 0..200_000 {
        s.step();
        let now = overlap(s);
        let t_cross = (k as f64 + prev / (prev - now)) * dt;
        if prev <= 0.0 && now > 0.0 {
            t_start = Some(t_cross);
        }
        if prev > 0.0 && now <= 0.0 {
            let t0 = t_start.expect("contact started");
            return (normal_speed(s) / v_in, t_cross - t0);
        }
        prev = now;
    }
    panic!("contact did not end");
}

fn floor_impact(v: f64, restitution: f64) -> (DemState, f64, f64) {
    let mut s = state(false);
    s.params.pw = ContactMaterial::new(71e9, 0.34, restitution, 0.9, 0.0);
    s.add_body(
        0,
        Vector3::new(0.0, 0.0, 0.0024 + 2e-6),
        UnitQuaternion::identity(),
        Vector3::new(0.0, 0.0, -v),
        Vector3::zeros(),
    );
    s.refresh();
    let (e, t_c) = impact(
        &mut s,
        |s| s.bodies.vel[0].z.abs(),
        |s| 0.0024 - s.spheres.pos[0].z,
    );
    (s, e, t_c)
}

fn pair_impact(v: f64, restitution: f64) -> (DemState, f64, f64) {
    let mut s = state(false);
    s.params.pp = ContactMaterial::new(71e9, 0.34, restitution, 0.5, 0.0);
    let z = 0.05;
    s.add_body(
        0,
        Vector3::new(-0.0024 - 1e-6, 0.0, z),
        UnitQuaternion::identity(),
        Vector3::new(0.5 * v, 0.0, 0.0),
        Vector3::zeros(),
    );
    s.add_body(
        0,
        Vector3::new(0.0024 + 1e-6, 0.0, z),
        UnitQuaternion::identity(),
        Vector3::new(-0.5 * v, 0.0, 0.0),
        Vector3::zeros(),
    );
    s.refresh();
    let (e, t_c) = impact(
        &mut s,
        |s| (s.bodies.vel[1].x - s.bodies.vel[0].x).abs(),
        |s| D - (s.spheres.pos[1] - s.spheres.pos[0]).norm(),
    );
    (s, e, t_c)
}

#[test]
fn elastic_impacts_last_the_hertz_contact_time() {
    // e = 1 (no damping): duration within 3 % of t_H = 2.87 (m*²/(R* Y*² v))^(1/5), and the
    // rebound speed equals the impact speed within 0.5 %.
    for v in [0.05, 0.1, 0.5, 1.0] {
        let (s, e, t_c) = floor_impact(v, 1.0);
        let t_h = s.params.pw.hertz_time(0.0024, s.body_mass(0), v);
        assert!(
            (t_c / t_h - 1.0).abs() < 0.03,
            "wall v = {v}: t_c = {t_c:e}, Hertz {t_h:e}"
        );
        assert!((e - 1.0).abs() < 0.005, "wall v = {v}: e = {e}");
        let (s, e, t_c) = pair_impact(v, 1.0);
        let t_h = s.params.pp.hertz_time(0.0012, 0.5 * s.body_mass(0), v);
        assert!(
            (t_c / t_h - 1.0).abs() < 0.03,
            "pair v = {v}: t_c = {t_c:e}, Hertz {t_h:e}"
        );
        assert!((e - 1.0).abs() < 0.005, "pair v = {v}: e = {e}");
    }
}

#[test]
fn damped_impacts_restitution_half_and_damped_hertz_duration() {
    // e = 0.5: measured restitution 0.5 ± 0.02 (sphere–wall and sphere–sphere, 0.05–1 m/s);
    // duration within 5 % of the damped Hertz equation of motion (≈ 1.08 t_H at e = 0.5).
    for v in [0.05, 0.1, 0.5, 1.0] {
        let (s, e, t_c) = floor_impact(v, 0.5);
        let (t_ode, e_ode) = damped_hertz(&s, false, 0.0024, s.body_mass(0), v);
        assert!(
            (e - 0.5).abs() <= 0.02,
            "wall v = {v}: e = {e} (ODE {e_ode})"
        );
        assert!(
            (t_c / t_ode - 1.0).abs() <= 0.05,
            "wall v = {v}: t_c = {t_c:e}, ODE {t_ode:e}"
        );
        let (s, e, t_c) = pair_impact(v, 0.5);
        let (t_ode, e_ode) = damped_hertz(&s, true, 0.0012, 0.5 * s.body_mass(0), v);
        assert!(
            (e - 0.5).abs() <= 0.02,
            "pair v = {v}: e = {e} (ODE {e_ode})"
        );
        assert!(
            (t_c / t_ode - 1.0).abs() <= 0.05,
            "pair v = {v}: t_c = {t_c:e}, ODE {t_ode:e}"
        );
        // Momentum conserved to rounding.
        assert!((s.bodies.vel[0].x + s.bodies.vel[1].x).abs() < 1e-12);
    }
}

#[test]
fn oblique_sliding_impact_follows_coulomb() {
    // Tangential speed far above 3.5 μ (1+e) v_n: the sphere slides through the whole contact.
    // Coulomb: |F_t| = μ |F_n| at every step of contact, so the tangential impulse equals
    // μ ∫|F_n| dt (tolerance 1 %), and the spin follows from the same impulse (1 %).
    let (vn, vt) = (0.3, 3.0);
    let mut s = state(false);
    s.add_body(
        0,
        Vector3::new(0.0, 0.0, 0.0024 + 1e-6),
        UnitQuaternion::identity(),
        Vector3::new(vt, 0.0, -vn),
        Vector3::zeros(),
    );
    s.refresh();
    let mu = s.params.pw.friction;
    let m = s.body_mass(0);
    let mut normal_impulse_abs = 0.0;
    for _ in 0..1000 {
        s.step();
        let f = s.spheres.force[0];
        if f.norm() > 0.0 {
            let ratio = f.x.hypot(f.y) / f.z.abs();
            assert!((ratio - mu).abs() < 1e-9, "|F_t|/|F_n| = {ratio}");
            normal_impulse_abs += f.z.abs() * s.params.dt_s;
        }
    }
    let dvt = vt - s.bodies.vel[0].x;
    assert!(
        (m * dvt / (mu * normal_impulse_abs) - 1.0).abs() < 0.01,
        "Δv_t = {dvt}"
    );
    let w = s.bodies.omega[0].y;
    assert!((w / (2.5 * dvt / 0.0024) - 1.0).abs() < 0.01, "ω = {w}");
    assert!(s.bodies.vel[0].z > 0.0, "bounced");
}

#[test]
fn sphere_launched_sliding_ends_rolling_at_five_sevenths() {
    let mut s = state(true);
    s.add_body(
        0,
        Vector3::new(0.0, 0.0, 0.0024),
        UnitQuaternion::identity(),
        Vector3::zeros(),
        Vector3::zeros(),
    );
    s.refresh();
    for _ in 0..20_000 {
        s.step(); // rest on the floor
    }
    let v0 = 0.5;
    s.bodies.vel[0] = Vector3::new(v0, 0.0, 0.0);
    s.bodies.vel[0].z = 0.0;
    // Sliding lasts (2/7) v0 / (μ g) ≈ 16 ms; run 40 ms.
    for _ in 0..40_000 {
        s.step();
    }
    let v = s.bodies.vel[0].x;
    // Tolerance ±2 % of 5/7 v0.
    assert!(
        (v / (5.0 / 7.0 * v0) - 1.0).abs() < 0.02,
        "v = {v}, 5/7 v0 = {}",
        5.0 / 7.0 * v0
    );
    // Rolling without slip: v = ω r.
    assert!((s.bodies.omega[0].y * 0.0024 / v - 1.0).abs() < 0.01);
}

#[test]
fn free_spinning_duo_and_trio_conserve_angular_momentum_and_energy() {
    for shape in [Shape::Duo, Shape::Trio, Shape::TrioBent] {
        let p = DemParams {
            gravity: Vector3::zeros(),
            ..Default::default()
        };
        let mut s = DemState::new(p);
        s.add_template(ClumpTemplate::new(shape, D, RHO, 120.0));
        let q = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        s.add_body(
            0,
            Vector3::new(0.0, 0.0, 0.1),
            q,
            Vector3::zeros(),
            Vector3::new(40.0, -25.0, 60.0),
        );
        s.refresh();
        let l0 = s.bodies.ang_mom[0];
        let e0 = s.kinetic_energy();
        for _ in 0..100_000 {
            s.step();
        }
        let dl = (s.bodies.ang_mom[0] - l0).norm() / l0.norm();
        let de = (s.kinetic_energy() - e0).abs() / e0;
        // Tolerance: 1e-6 relative for both.
        assert!(dl < 1e-6, "{shape:?}: |ΔL|/L = {dl:e}");
        assert!(de < 1e-6, "{shape:?}: |ΔE|/E = {de:e}");
        // The body really tumbled (not a spin about a principal axis).
        assert!(s.bodies.quat[0].angle_to(&q) > 0.1);
    }
}
