//! Benchmark: fluidbed's tracker against trackpy on the same synthetic high-speed frames.
//!
//! ```text
//! cargo bench -p fluidbed-tracking --bench track_vs_trackpy -- [--frames 200] [--polarity bright|dark]
//!     [--rounds 3] [--out DIR] [--python python3] [--no-trackpy]
//! ```
//!
//! Writes 2496 × 216 frames (dense bed, ≈ 150 beads of ≈ 33 px, moving front, second layer,
//! highlights, noise) as 8-bit PNG plus truth.csv to DIR (a temporary directory by default),
//! loads them back (both trackers get the same preloaded 8-bit frames; decoding is not timed),
//! times fluidbed (detection + linking + velocities, all threads and one thread), runs
//! `trackpy_bench.py` (tp.batch + tp.link, numba), and scores both against the truth with the
//! same scorer. Prints frames per second, their ratio and both accuracies. Each side is timed
//! `--rounds` times and its fastest round compared (a round's time only rises with what else
//! the host does; the median and slowest are printed beside it).

#[path = "../tests/support/mod.rs"]
mod support;

use fluidbed_tracking::camera::Polarity;
use fluidbed_tracking::tracker::{run_in_memory, TrackerConfig};
use std::path::{Path, PathBuf};
use std::time::Instant;
use support::{obs_of_rows, score, Obs, Scene, SceneSpec};

struct Opts {
    frames: usize,
    polarity: Polarity,
    out: Option<PathBuf>,
    python: String,
    trackpy: bool,
    rounds: usize,
}

fn opts() -> Opts {
    let mut o = Opts {
        frames: 200,
        polarity: Polarity::Bright,
        out: None,
        python: "python3".into(),
        trackpy: true,
        rounds: 3,
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let val = args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--frames" => o.frames = val.parse().expect("--frames N"),
            "--polarity" => {
                o.polarity = if val == "dark" {
                    Polarity::Dark
                } else {
                    Polarity::Bright
                }
            }
            "--out" => o.out = Some(PathBuf::from(val)),
            "--rounds" => o.rounds = val.parse::<usize>().expect("--rounds N").max(1),
            "--python" => o.python = val,
            "--no-trackpy" => {
                o.trackpy = false;
                i += 1;
                continue;
            }
            _ => {
                // `cargo bench` passes `--bench`; ignore what is not ours.
                i += 1;
                continue;
            }
        }
        i += 2;
    }
    o
}

#[derive(serde::Deserialize)]
struct TpRow {
    frame: usize,
    particle: usize,
    x: f64,
    y: f64,
}

/// Fastest, median and slowest of the rounds' times (s).
fn spread(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2], v[v.len() - 1])
}

fn main() {
    let o = opts();
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = o.out.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    let frames_dir = out.join("frames");
    let mut spec = SceneSpec::benchmark(o.polarity);
    spec.frames = o.frames;
    let scene = Scene::new(spec);
    let (w, h) = (scene.camera.width_px, scene.camera.height_px);
    eprintln!(
        "rendering {} frames of {w}×{h} px, {} beads of {:.1} px ({:?}) into {}",
        o.frames,
        scene.beads.len(),
        scene.diameter_px(),
        o.polarity,
        out.display()
    );
    let (rendered, truth) = scene.render_all();
    support::write_png_frames(&frames_dir, &rendered);
    drop(rendered);
    {
        let mut csv = String::from("frame,id,x,y,vx_px,vy_px,visible_fraction\n");
        for t in &truth {
            csv += &format!(
                "{},{},{},{},{},{},{}\n",
                t.frame, t.id, t.x, t.y, t.vx, t.vy, t.visible
            );
        }
        std::fs::write(out.join("truth.csv"), csv).expect("truth.csv");
    }
    let frames = support::read_png_frames(&frames_dir);
    let per_frame = truth.iter().filter(|t| t.visible >= 0.5).count() as f64 / o.frames as f64;
    let cfg = TrackerConfig::new(scene.camera.clone());
    let d = scene.diameter_px();

    // fluidbed: all threads, then one thread, `rounds` runs each.
    let mut times = Vec::new();
    let mut result = None;
    for _ in 0..o.rounds {
        let t0 = Instant::now();
        let r = run_in_memory(frames.iter().enumerate(), &cfg).expect("frames");
        times.push(t0.elapsed().as_secs_f64());
        result = Some(r);
    }
    let (t_all, t_all_median, t_all_slowest) = spread(times);
    let threads = rayon::current_num_threads();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let (t_one, _, _) = spread(one.install(|| {
        (0..o.rounds)
            .map(|_| {
                let t0 = Instant::now();
                run_in_memory(frames.iter().enumerate(), &cfg).expect("frames");
                t0.elapsed().as_secs_f64()
            })
            .collect()
    }));
    let ours = result.expect("a run");
    let s_ours = score(
        &truth,
        &obs_of_rows(&ours.rows),
        &scene.camera,
        0.3 * d,
        0.5,
    );
    let fps_ours = o.frames as f64 / t_all;

    println!(
        "frames: {} of {w}×{h} px, {per_frame:.0} beads ≥ 50 % visible per frame ({} beads in all)",
        o.frames,
        scene.beads.len()
    );
    let fps = |t: f64| o.frames as f64 / t;
    println!(
        "fluidbed: {fps_ours:.1} fps on {threads} threads ({:.2} ms/frame; fastest of {} rounds, \
         median {:.1}, slowest {:.1} fps), {:.1} fps on 1 thread",
        1e3 * t_all / o.frames as f64,
        o.rounds,
        fps(t_all_median),
        fps(t_all_slowest),
        fps(t_one)
    );
    println!("fluidbed accuracy: {s_ours}");

    if !o.trackpy {
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/trackpy_bench.py");
    let polarity = match o.polarity {
        Polarity::Bright => "bright",
        Polarity::Dark => "dark",
    };
    let run = std::process::Command::new(&o.python)
        .arg(&script)
        .arg(&out)
        .arg(format!("{d}"))
        .arg(polarity)
        .arg(o.rounds.to_string())
        .output();
    let run = match run {
        Ok(r) if r.status.success() => r,
        Ok(r) => {
            println!("trackpy: failed: {}", String::from_utf8_lossy(&r.stderr));
            return;
        }
        Err(e) => {
            println!(
                "trackpy: cannot run {}: {e} (pip install trackpy numba pandas)",
                o.python
            );
            return;
        }
    };
    let line = String::from_utf8_lossy(&run.stdout).trim().to_string();
    let fps_tp = line
        .split("\"fps\": ")
        .nth(1)
        .and_then(|t| t.split([',', '}']).next())
        .and_then(|t| t.trim().parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    let mut rdr = csv::Reader::from_path(out.join("trackpy_tracks.csv")).expect("trackpy csv");
    let tp_obs: Vec<Obs> = rdr
        .deserialize::<TpRow>()
        .map(|r| {
            let r = r.expect("trackpy row");
            Obs {
                frame: r.frame,
                particle: r.particle,
                x: r.x,
                y: r.y,
                u: f64::NAN,
                v: f64::NAN,
            }
        })
        .collect();
    let s_tp = score(&truth, &tp_obs, &scene.camera, 0.3 * d, 0.5);
    println!("trackpy: {fps_tp:.1} fps  {line}");
    println!("trackpy accuracy: {s_tp}");
    println!(
        "ratio fluidbed / trackpy: {:.1}× (fluidbed {fps_ours:.1} fps, trackpy {fps_tp:.1} fps); \
         RMS {:.3} px vs {:.3} px, recall {:.4} vs {:.4}, precision {:.4} vs {:.4}, link accuracy {:.4} vs {:.4}",
        fps_ours / fps_tp,
        s_ours.rms_px,
        s_tp.rms_px,
        s_ours.recall,
        s_tp.recall,
        s_ours.precision,
        s_tp.precision,
        s_ours.link_accuracy,
        s_tp.link_accuracy
    );
}
