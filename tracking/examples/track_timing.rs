//! ms per frame of the tracker on a folder of PNG frames of the benchmark scene (as written by
//! `cargo bench -p fluidbed-tracking --bench track_vs_trackpy -- --out DIR`), best of a few
//! rounds on the current rayon pool (`RAYON_NUM_THREADS=1` for one thread).
//!
//! - `detect`: the detection alone, frame by frame, with a hash of every detection — to check
//!   that an optimisation leaves the detections bit-for-bit the same;
//! - `model`: the bead model alone (from the first 8 frames; FRAMES then only sets the ms per
//!   frame it is spread over);
//! - `track`: the whole in-memory tracker (model, detection, linking, velocities).
//!
//! `cargo run --release -p fluidbed-tracking --example track_timing -- detect|model|track FRAMES_DIR
//! [FRAMES] [ROUNDS]`

#[path = "../tests/support/mod.rs"]
mod support;

use fluidbed_tracking::camera::Polarity;
use fluidbed_tracking::detect::{BeadModel, Workspace};
use fluidbed_tracking::tracker::{run_in_memory, TrackerConfig};
use ndarray::Array2;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: track_timing detect|model|track FRAMES_DIR [FRAMES] [ROUNDS]";
    let mode = args.get(1).expect(usage).as_str();
    let dir = PathBuf::from(args.get(2).expect(usage));
    let count: usize = args.get(3).map_or(60, |s| s.parse().expect(usage));
    let rounds: usize = args.get(4).map_or(3, |s| s.parse().expect(usage));
    let mut frames = support::read_png_frames(&dir);
    frames.truncate(count);
    // The benchmark's scene, for its camera.
    let spec = support::SceneSpec::benchmark(Polarity::Bright);
    let cfg = TrackerConfig::new(support::Scene::new(spec).camera.clone());
    let mut best = f64::INFINITY;
    let mut summary = String::new();
    for _ in 0..rounds {
        let t = Instant::now();
        summary = match mode {
            "detect" => {
                let sample: Vec<&Array2<f32>> = frames.iter().take(8).collect();
                let model = BeadModel::estimate(&sample, None, true, &cfg.detect).expect("model");
                let t_model = t.elapsed();
                let mut ws = Workspace::default();
                let (mut n, mut hash) = (0usize, 0xcbf2_9ce4_8422_2325_u64);
                for frame in &frames {
                    for d in ws.detect(frame, &model, &cfg.detect) {
                        n += 1;
                        hash = hash.wrapping_mul(0x0100_0000_01b3)
                            ^ d.x.to_bits()
                            ^ d.y.to_bits().rotate_left(17);
                    }
                }
                best = best.min((t.elapsed() - t_model).as_secs_f64());
                format!(
                    "{n} detections, hash {hash:016x}; the model took {:.0} ms",
                    t_model.as_secs_f64() * 1e3
                )
            }
            "model" => {
                let sample: Vec<&Array2<f32>> = frames.iter().take(8).collect();
                let model = BeadModel::estimate(&sample, None, true, &cfg.detect).expect("model");
                best = best.min(t.elapsed().as_secs_f64());
                format!(
                    "model of the first 8 frames: rim radius {:.4} px, vote {:.4}",
                    model.rim_radius, model.vote_ref
                )
            }
            "track" => {
                let out = run_in_memory(frames.iter().enumerate(), &cfg).expect("frames");
                best = best.min(t.elapsed().as_secs_f64());
                format!("{} rows", out.rows.len())
            }
            _ => panic!("{usage}"),
        };
    }
    let ms = best * 1e3 / frames.len().max(1) as f64;
    println!("{mode}: {ms:.2} ms/frame (best of {rounds}), {summary}");
}
