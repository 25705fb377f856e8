//! A sphere at a known 3-D position lands where the camera model projects its centre.

use fluidbed_tracking::camera::{Camera, Inlet, Polarity, Projection, Refraction};
use fluidbed_tracking::render::{Lighting, RenderSettings, Renderer, Sensor, Sphere};
use ndarray::Array2;

/// Noise-free, blur-free settings with the given lighting.
fn exact(cam: &Camera, lighting: Lighting) -> RenderSettings {
    RenderSettings {
        lighting,
        sensor: Sensor::noiseless(),
        motion_blur: false,
        ..RenderSettings::for_camera(cam)
    }
}

/// A matte bead lit evenly: a uniform disc (its centroid is its silhouette's centre).
fn flat_lighting() -> Lighting {
    Lighting {
        ambient: 150.0,
        diffuse: 0.0,
        specular: 0.0,
        rim: 0.0,
        albedo_spread: 0.0,
        ..Lighting::front_lit()
    }
}

fn render(r: &mut Renderer, spheres: &[Sphere]) -> Array2<u8> {
    let mut img = r.blank_frame();
    let mut views = Vec::new();
    r.render(spheres, 0, &mut img, &mut views);
    img
}

/// Intensity-weighted centroid of |image − background| in a window around (x, y).
fn centroid(img: &Array2<u8>, bg: &Array2<u8>, x: f64, y: f64, half: f64) -> (f64, f64) {
    let (h, w) = img.dim();
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let c0 = (x - half).floor().max(0.0) as usize;
    let c1 = ((x + half).ceil() as usize).min(w - 1);
    let r0 = (y - half).floor().max(0.0) as usize;
    let r1 = ((y + half).ceil() as usize).min(h - 1);
    for r in r0..=r1 {
        for c in c0..=c1 {
            let d = (f64::from(img[[r, c]]) - f64::from(bg[[r, c]])).abs();
            sw += d;
            sx += d * c as f64;
            sy += d * r as f64;
        }
    }
    assert!(sw > 0.0, "no blob near ({x}, {y})");
    (sx / sw, sy / sw)
}

/// Positions (m) spread over the field, at several depths and sub-pixel offsets.
const POSITIONS: [[f64; 3]; 5] = [
    [0.0013, 0.0021, 0.05123],
    [-0.0061, -0.0040, 0.20031],
    [0.0077, 0.0030, 0.33017],
    [0.0, 0.0, 0.18117],
    [-0.0030, 0.0075, 0.01279],
];

fn check(cam: &Camera, lighting: Lighting, tolerance_px: f64) -> f64 {
    let mut r = Renderer::new(cam, exact(cam, lighting)).unwrap();
    let bg = render(&mut r, &[]);
    let mut worst: f64 = 0.0;
    for (i, &p) in POSITIONS.iter().enumerate() {
        let sphere = Sphere {
            id: i as u64,
            center: p,
            radius: 2.4e-3,
            velocity: [0.0; 3],
        };
        let img = render(&mut r, &[sphere]);
        let (px, py) = cam.project(p).unwrap();
        let half = 2.4 * cam.px_per_mm * 1.3 + 4.0;
        let (cx, cy) = centroid(&img, &bg, px, py, half);
        let err = (cx - px).hypot(cy - py);
        worst = worst.max(err);
        assert!(
            err < tolerance_px,
            "{:?} {:?} at {p:?}: centroid ({cx:.3}, {cy:.3}) vs projection ({px:.3}, {py:.3}): {err:.3} px",
            cam.projection,
            cam.polarity
        );
    }
    worst
}

#[test]
fn orthographic_centroid_within_a_tenth_of_a_pixel() {
    // Tolerance: 0.1 px (issue 5), even-lit and coaxially lit beads, both looks and both
    // presets.
    for cam in [Camera::high_speed(), Camera::conventional()] {
        for polarity in [Polarity::Bright, Polarity::Dark] {
            let cam = Camera {
                polarity,
                ..cam.clone()
            };
            let a = check(&cam, flat_lighting(), 0.1);
            let b = check(&cam, Lighting::coaxial(), 0.1);
            println!("orthographic {polarity:?}: worst {a:.4} px (flat), {b:.4} px (coaxial)");
        }
    }
}

#[test]
fn every_inlet_side_within_a_tenth_of_a_pixel() {
    // Tolerance: 0.1 px; the tube along the rows (left, right) or the columns (top, bottom).
    for inlet in [Inlet::Right, Inlet::Top, Inlet::Bottom] {
        let (w, h) = if matches!(inlet, Inlet::Top | Inlet::Bottom) {
            (216, 2496)
        } else {
            (2496, 216)
        };
        let cam = Camera {
            inlet,
            width_px: w,
            height_px: h,
            ..Camera::high_speed()
        };
        for projection in [Projection::Orthographic, Projection::Perspective] {
            let cam = Camera {
                projection,
                ..cam.clone()
            };
            check(&cam, flat_lighting(), 0.1);
        }
        check(&cam, Lighting::coaxial(), 0.1);
    }
}

#[test]
fn perspective_centroid_within_a_tenth_of_a_pixel() {
    // Tolerance: 0.1 px (issue 5); a pinhole 500 mm from the axis, beads up to ±7.5 mm deep.
    let cam = Camera {
        projection: Projection::Perspective,
        ..Camera::high_speed()
    };
    let worst = check(&cam, flat_lighting(), 0.1);
    println!("perspective: worst {worst:.4} px");
}

#[test]
fn perspective_magnifies_near_beads() {
    // A bead 7 mm nearer than the mid-plane appears D/(D − 7) larger (0.5 % tolerance).
    let cam = Camera {
        projection: Projection::Perspective,
        ..Camera::high_speed()
    };
    let mut r = Renderer::new(&cam, exact(&cam, flat_lighting())).unwrap();
    let mut img = r.blank_frame();
    let mut views = Vec::new();
    let mid = cam.pinhole_m();
    let area = |y: f64, r: &mut Renderer, img: &mut Array2<u8>, views: &mut Vec<_>| {
        let s = Sphere {
            id: 0,
            center: [mid[0], y, mid[2]],
            radius: 2.4e-3,
            velocity: [0.0; 3],
        };
        r.render(&[s], 0, img, views);
        let v: &fluidbed_tracking::render::SphereView = &views[0];
        v.visible_area_px
    };
    let a0 = area(0.0, &mut r, &mut img, &mut views);
    let a1 = area(-0.007, &mut r, &mut img, &mut views);
    let want = (500.0 / 493.0f64).powi(2);
    assert!(
        (a1 / a0 - want).abs() < 0.005 * want,
        "{} vs {want}",
        a1 / a0
    );
}

#[test]
fn water_box_refraction_barely_moves_beads_near_the_axis() {
    // With the paper's water box the curved PMMA wall shifts a bead 3 mm off the axis by
    // less than 0.5 px from its straight projection (tolerance 0.5 px).
    let straight = Camera::high_speed();
    let cam = Camera {
        refraction: Some(Refraction::default()),
        ..Camera::high_speed()
    };
    let p = [0.003, -0.002, 0.15];
    let (sx, sy) = straight.project(p).unwrap();
    let (rx, ry) = cam.project(p).unwrap();
    assert!(
        (sx - rx).hypot(sy - ry) < 0.5,
        "({sx}, {sy}) vs ({rx}, {ry})"
    );
    // And the rendered blob's centroid stays within 0.5 px of the refracted projection.
    let mut r = Renderer::new(&cam, exact(&cam, flat_lighting())).unwrap();
    let bg = render(&mut r, &[]);
    let img = render(
        &mut r,
        &[Sphere {
            id: 0,
            center: p,
            radius: 2.4e-3,
            velocity: [0.0; 3],
        }],
    );
    let (cx, cy) = centroid(&img, &bg, rx, ry, 25.0);
    assert!(
        (cx - rx).hypot(cy - ry) < 0.5,
        "({cx}, {cy}) vs ({rx}, {ry})"
    );
}
