//! Renderer throughput: frames per second for the paper's high-speed camera (2496 × 216 px)
//! filming 600 spheres (300 duos packed in the tube's lower part, moving at ~0.05 m/s, so
//! motion blur is on), with sensor noise: best of three runs, on all of rayon's threads and
//! on one (the machine is shared, so the one-thread figure is the steadier one).
//!
//! Run: `cargo bench -p fluidbed-tracking --bench render` (add `-- --frames N` for more).
//! Target: ≥ 200 fps on 2 cores (faster than the camera records).

use fluidbed_tracking::camera::{Camera, Polarity, Projection};
use fluidbed_tracking::render::scene::{synthetic_bed, BedSpec};
use fluidbed_tracking::render::{RenderSettings, Renderer, Sphere};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: u64 = args
        .iter()
        .position(|a| a == "--frames")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let mut bed = synthetic_bed(&BedSpec::default());
    // Put the bed in the middle of the field of view.
    for s in &mut bed {
        s.center[2] += 0.09;
    }
    println!(
        "renderer benchmark: {} spheres, {} rayon threads, {frames} frames per case",
        bed.len(),
        rayon::current_num_threads()
    );
    let cases = [
        ("high-speed, orthographic, bright", Camera::high_speed()),
        (
            "high-speed, orthographic, dark (backlit)",
            Camera {
                polarity: Polarity::Dark,
                ..Camera::high_speed()
            },
        ),
        (
            "high-speed, perspective",
            Camera {
                projection: Projection::Perspective,
                ..Camera::high_speed()
            },
        ),
        (
            "high-speed, refraction (water box)",
            Camera {
                refraction: Some(Default::default()),
                ..Camera::high_speed()
            },
        ),
    ];
    let one = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("cannot build a one-thread pool: {e}");
            std::process::exit(1);
        }
    };
    for (name, cam) in cases {
        let mut r = match Renderer::new(&cam, RenderSettings::for_camera(&cam)) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: {e}");
                std::process::exit(1);
            }
        };
        let all = best_fps(&mut r, &bed, frames);
        let single = one.install(|| best_fps(&mut r, &bed, frames / 2));
        println!(
            "{name}: {all:.1} fps on {} threads, {single:.1} fps on 1 thread ({:.2} ms/frame) — target ≥ 200 fps on 2 cores",
            rayon::current_num_threads(),
            1e3 / single
        );
    }
}

/// Best of three runs of `frames` frames of a bed moving as in a movie (fps).
fn best_fps(r: &mut Renderer, bed: &[Sphere], frames: u64) -> f64 {
    let mut image = r.blank_frame();
    let mut views = Vec::new();
    let dt = 1.0 / r.camera().fps;
    let mut moving = bed.to_vec();
    // Warm-up.
    for f in 0..5 {
        r.render(bed, f, &mut image, &mut views);
    }
    let mut best: f64 = 0.0;
    for _ in 0..3 {
        let start = Instant::now();
        for f in 0..frames {
            let k = (f % 20) as f64 * dt;
            for (m, s) in moving.iter_mut().zip(bed) {
                for a in 0..3 {
                    m.center[a] = s.center[a] + s.velocity[a] * k;
                }
            }
            r.render(&moving, f, &mut image, &mut views);
        }
        best = best.max(frames as f64 / start.elapsed().as_secs_f64());
    }
    best
}
