//! Times the whole in-memory tracker (model, detection, linking, velocities) on a directory
//! of PNG frames, on the current rayon pool.
#[path = "../tests/support/mod.rs"]
mod support;
use fluidbed_tracking::camera::Polarity;
use fluidbed_tracking::tracker::{run_in_memory, TrackerConfig};
use ndarray::Array2;
use std::path::PathBuf;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(&args[1]);
    let mut spec = support::SceneSpec::high_speed(Polarity::Bright);
    spec.frames = 200;
    spec.bed_len_px = 760.0;
    spec.free = 10;
    let cam = support::Scene::new(spec).camera.clone();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let frames: Vec<Array2<f32>> = files.iter().map(|f| {
        let img = image::open(f).unwrap().to_luma32f();
        let (w, h) = (img.width() as usize, img.height() as usize);
        Array2::from_shape_vec((h, w), img.into_raw()).unwrap()
    }).collect();
    let cfg = TrackerConfig::new(cam);
    for _ in 0..3 {
        let t = Instant::now();
        let r = run_in_memory(frames.iter().enumerate(), &cfg).unwrap();
        let s = t.elapsed().as_secs_f64();
        println!("{:.2} ms/frame, {} rows", s * 1e3 / frames.len() as f64, r.rows.len());
    }
}
