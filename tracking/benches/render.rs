//! Renderer throughput: frames per second for the paper's high-speed camera (2496 × 216 px)
//! filming 600 spheres (300 duos packed in the tube's lower part, moving at ~0.05 m/s, so
//! motion blur is on), with sensor noise, on all of rayon's threads.
//!
//! Run: `cargo bench -p fluidbed-tracking --bench render` (add `-- --frames N` for more).
//! Target: ≥ 200 fps on 2 cores (faster than the camera records).

use fluidbed_tracking::camera::{Camera, Polarity, Projection};
use fluidbed_tracking::render::scene::{synthetic_bed, BedSpec};
use fluidbed_tracking::render::{RenderSettings, Renderer};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: u64 = args
        .iter()
        .position(|a| a == "--frames")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(400);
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
    for (name, cam) in cases {
        let mut r = match Renderer::new(&cam, RenderSettings::for_camera(&cam)) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: {e}");
                std::process::exit(1);
            }
        };
        let mut image = r.blank_frame();
        let mut views = Vec::new();
        // Warm-up.
        for f in 0..5 {
            r.render(&bed, f, &mut image, &mut views);
        }
        let start = Instant::now();
        let mut moving = bed.clone();
        for f in 0..frames {
            // Move the bed a little each frame, as a movie does.
            let dt = 1.0 / cam.fps;
            for (m, s) in moving.iter_mut().zip(&bed) {
                let k = (f % 20) as f64 * dt;
                for a in 0..3 {
                    m.center[a] = s.center[a] + s.velocity[a] * k;
                }
            }
            r.render(&moving, f, &mut image, &mut views);
        }
        let secs = start.elapsed().as_secs_f64();
        let seen = views.iter().filter(|v| v.in_picture).count();
        println!(
            "{name}: {:.1} fps ({:.2} ms/frame, {}×{} px, {seen} beads in picture) — target ≥ 200 fps",
            frames as f64 / secs,
            1e3 * secs / frames as f64,
            cam.width_px,
            cam.height_px
        );
    }
}
