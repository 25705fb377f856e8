//! Depth order and visible fractions: nearer beads hide farther ones.

use fluidbed_tracking::camera::{Camera, Projection, Refraction};
use fluidbed_tracking::render::{
    RenderSettings, Renderer, Sensor, ShadowParams, Sphere, SphereView,
};

const R: f64 = 2.4e-3;

fn cameras() -> Vec<Camera> {
    vec![
        Camera::high_speed(),
        Camera {
            projection: Projection::Perspective,
            ..Camera::high_speed()
        },
        Camera {
            refraction: Some(Refraction::default()),
            ..Camera::high_speed()
        },
    ]
}

fn views(cam: &Camera, spheres: &[Sphere]) -> Vec<SphereView> {
    let settings = RenderSettings {
        sensor: Sensor::noiseless(),
        ..RenderSettings::for_camera(cam)
    };
    let mut r = Renderer::new(cam, settings).unwrap();
    let mut img = r.blank_frame();
    let mut v = Vec::new();
    r.render(spheres, 0, &mut img, &mut v);
    v
}

fn sphere(id: u64, center: [f64; 3]) -> Sphere {
    Sphere {
        id,
        center,
        radius: R,
        velocity: [0.0; 3],
    }
}

#[test]
fn a_lone_bead_is_fully_visible() {
    // Tolerance: visible fraction ≥ 0.99; visible area within 2 % of π R² (orthographic).
    for cam in cameras() {
        let v = views(&cam, &[sphere(0, [0.002, 0.001, 0.1])]);
        assert!(v[0].in_picture);
        assert!(
            v[0].visible_fraction > 0.99,
            "{:?}: {:?}",
            cam.projection,
            v[0]
        );
    }
    let cam = Camera::high_speed();
    let v = views(&cam, &[sphere(0, [0.002, 0.001, 0.1])]);
    let want = std::f64::consts::PI * (1e3 * R * cam.px_per_mm).powi(2);
    assert!(
        (v[0].visible_area_px / want - 1.0).abs() < 0.02,
        "{:?}",
        v[0]
    );
}

#[test]
fn a_bead_hidden_behind_another_is_mostly_invisible() {
    // Tolerance: the hidden bead's visible fraction < 0.5 (issue 5); here it is ~0, and the
    // front bead stays ≥ 0.99 whatever the input order. The back bead sits 7 mm further
    // along the line of sight through the front bead's centre.
    for cam in cameras() {
        for order in [false, true] {
            let c = [0.001, -0.004, 0.12];
            let (u, v) = cam.project(c).unwrap();
            let ray = cam.pixel_ray(u, v).unwrap();
            let t = (0..3)
                .map(|k| (c[k] - ray.origin[k]) * ray.direction[k])
                .sum::<f64>();
            let front = sphere(1, c);
            let back = sphere(2, ray.at(t + 0.007));
            let list = if order { [back, front] } else { [front, back] };
            let v = views(&cam, &list);
            let (vf, vb) = if order { (v[1], v[0]) } else { (v[0], v[1]) };
            assert!(
                vb.visible_fraction < 0.05,
                "{:?}: back {vb:?}",
                cam.projection
            );
            assert!(
                vf.visible_fraction > 0.99,
                "{:?}: front {vf:?}",
                cam.projection
            );
        }
    }
}

#[test]
fn a_half_covered_bead_is_partly_visible() {
    // Offset by one radius along the axis: the covered part of the back disc is the lens
    // of two discs at distance R, 1 − (2π/3 − √3/2)/π ≈ 0.61 of it stays visible
    // (tolerance 0.05); always below 1 and above the hidden case.
    let want = 1.0 - (2.0 * std::f64::consts::PI / 3.0 - 3f64.sqrt() / 2.0) / std::f64::consts::PI;
    let cam = Camera::high_speed();
    let v = views(
        &cam,
        &[
            sphere(1, [0.0, -0.004, 0.12]),
            sphere(2, [0.0, 0.003, 0.12 + R]),
        ],
    );
    assert!(
        (v[1].visible_fraction - want).abs() < 0.05,
        "{:?} vs {want}",
        v[1]
    );
    assert!(v[0].visible_fraction > 0.99);
}

#[test]
fn a_bead_on_the_picture_edge_is_half_visible() {
    // Centre on the first column: about half of the disc is in the picture (tolerance 0.05).
    let cam = Camera::high_speed();
    let (a, _) = cam.image_to_tube(0.0, 100.0);
    let v = views(&cam, &[sphere(0, [0.0, 0.0, 1e-3 * a])]);
    assert!(v[0].in_picture, "{:?}", v[0]);
    assert!((v[0].visible_fraction - 0.5).abs() < 0.05, "{:?}", v[0]);
    // Outside the picture: no truth, nothing seen.
    let v = views(&cam, &[sphere(0, [0.0, 0.0, 0.5])]);
    assert!(!v[0].in_picture && v[0].visible_fraction == 0.0);
}

#[test]
fn perspective_area_is_the_exact_ellipse() {
    // A lone bead far off the optical axis (≈ 19°): its rendered area Σα equals the exact
    // central projection of a sphere, π·a·b with a = f sin α cos α/(cos²θ − sin²α),
    // b = f sin α/√(cos²θ − sin²α) (tolerance 1 %), and its visible fraction is 1 (0.01).
    let cam = Camera {
        projection: Projection::Perspective,
        ..Camera::high_speed()
    };
    let eye = cam.pinhole_m();
    for z in [0.01, 0.09, 0.35] {
        let c = [0.004, -0.006, z];
        let v = views(&cam, &[sphere(0, c)]);
        let e = [c[0] - eye[0], c[1] - eye[1], c[2] - eye[2]];
        let l = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        let (sa, ct) = (R / l, e[1] / l);
        let q = ct * ct - sa * sa;
        let f = cam.camera_distance_mm * cam.px_per_mm;
        let want =
            std::f64::consts::PI * (f * sa * (1.0 - sa * sa).sqrt() / q) * (f * sa / q.sqrt());
        assert!(
            (v[0].visible_area_px / want - 1.0).abs() < 0.01,
            "z {z}: {:?} vs {want}",
            v[0]
        );
        assert!(v[0].visible_fraction > 0.99, "{:?}", v[0]);
    }
}

/// Mean grey level of the picture's pixels within `r_px` of (u, v).
fn disc_mean(img: &ndarray::Array2<u8>, (u, v): (f64, f64), r_px: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0.0);
    for ((row, col), &p) in img.indexed_iter() {
        if (col as f64 - u).hypot(row as f64 - v) < r_px {
            sum += f64::from(p);
            n += 1.0;
        }
    }
    sum / n
}

#[test]
fn with_shadows_a_bead_seen_between_wall_beads_is_dimmer() {
    // A bead on the axis seen through the gap of four wall beads in front of it (centres 1.1 R
    // off its line of sight): with `shadows` the lamp beside the camera reaches it only through
    // the gap; what is seen of it (the gap's middle) is then at least 30 % darker, while a
    // wall bead's middle keeps its brightness within 2 %.
    let cam = Camera::high_speed();
    let z = 0.1;
    let mut beads = vec![sphere(0, [0.0, 0.0, z])];
    for (i, (dx, dz)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
        .into_iter()
        .enumerate()
    {
        beads.push(sphere(
            1 + i as u64,
            [1.1 * R * dx, -0.0075, z + 1.1 * R * dz],
        ));
    }
    let mean_at = |shadows: bool, c: [f64; 3]| {
        let settings = RenderSettings {
            sensor: Sensor::noiseless(),
            shadows: shadows.then(ShadowParams::default),
            ..RenderSettings::for_camera(&cam)
        };
        let mut r = Renderer::new(&cam, settings).unwrap();
        let mut img = r.blank_frame();
        let mut v = Vec::new();
        r.render(&beads, 0, &mut img, &mut v);
        disc_mean(&img, cam.project(c).unwrap(), 2.0)
    };
    let gap = [0.0, 0.0, z];
    let (open, shaded) = (mean_at(false, gap), mean_at(true, gap));
    assert!(shaded < 0.7 * open, "gap: {shaded} vs {open} unshadowed");
    let wall = [1.1 * R, -0.0075, z + 1.1 * R];
    let (open, shaded) = (mean_at(false, wall), mean_at(true, wall));
    assert!(
        (shaded / open - 1.0).abs() < 0.02,
        "wall bead: {shaded} vs {open} unshadowed"
    );
}
