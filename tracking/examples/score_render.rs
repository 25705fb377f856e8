//! Scores the tracker on a movie made by `fluidbed render --format png`: the movie directory's
//! frames, camera.toml and truth.csv, with the synthetic tests' scorer (tests/support).
//!
//! `cargo run --release -p fluidbed-tracking --example score_render -- MOVIE_DIR [MIN_LENGTH]`

#[path = "../tests/support/mod.rs"]
mod support;

use fluidbed_tracking::camera::Camera;
use fluidbed_tracking::frames::open;
use fluidbed_tracking::tracker::{run_in_memory, TrackerConfig};
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(
        args.get(1)
            .expect("usage: score_render MOVIE_DIR [MIN_LENGTH]"),
    );
    let cam = Camera::from_file(&dir.join("camera.toml")).expect("camera.toml");
    let truth = fluidbed_tracking::truth::read(&dir.join("truth.csv")).expect("truth.csv");
    let frames_dir = dir.join("frames");
    let input = if frames_dir.is_dir() {
        frames_dir
    } else {
        dir.join("movie.avi")
    };
    let mut dec = open(&input).expect("frames");
    let limit: usize = std::env::var("FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX);
    let mut frames = Vec::new();
    while let Some(f) = dec.next_frame() {
        frames.push(f.expect("frame").image);
        if frames.len() >= limit {
            break;
        }
    }
    let mut cfg = TrackerConfig::new(cam.clone());
    cfg.polarity = Some(cam.polarity);
    if let Some(n) = args.get(2) {
        cfg.link.min_length = n.parse().expect("MIN_LENGTH");
    }
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(v) = env("SEP") {
        cfg.detect.vote_separation = v;
    }
    if let Some(v) = env("FSEP") {
        cfg.detect.min_separation = v;
    }
    if let Some(v) = env("RIM") {
        cfg.detect.min_rim_fraction = v;
    }
    if let Some(v) = env("MATCH") {
        cfg.detect.min_match = v;
    }
    if let Some(v) = env("VOTE") {
        cfg.detect.min_vote = v;
    }
    let t0 = std::time::Instant::now();
    if let Some(v) = env("GATE") {
        cfg.link.max_disp_px = v;
    }
    let out = run_in_memory(frames.iter().enumerate(), &cfg).expect("tracks");
    let el = t0.elapsed().as_secs_f64();
    let m = &out.model;
    eprintln!(
        "model: noise {:.4} vote_ref {:.3} rim_radius {:.2} template {}",
        m.noise,
        m.vote_ref,
        m.rim_radius,
        m.template.is_some()
    );
    let n = frames.len() as u64;
    let truth: Vec<_> = truth.into_iter().filter(|r| r.frame < n).collect();
    let tr = support::truth_of_rows(&truth, &cam);
    let d = cfg.detect.diameter_px;
    let s = support::score(&tr, &support::obs_of_rows(&out.rows), &cam, 0.3 * d, 0.5);
    println!("{} frames in {el:.2} s: {s}", frames.len());
    if let Ok(path) = std::env::var("OUT") {
        fluidbed_tracking::tracks::write_csv(std::path::Path::new(&path), &out.rows)
            .expect("write tracks");
    }
}
