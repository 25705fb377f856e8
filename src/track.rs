//! `fluidbed track INPUT --out tracks.csv`: find and link the beads of a movie (a video file, a
//! directory of frames or a multipage TIFF) and write their tracks (ARCHITECTURE.md §3, §4).

use crate::error::{CliError, CliResult};
use clap::{Args, ValueEnum};
use fluidbed_tracking::camera::{Camera, Inlet, Polarity};
use fluidbed_tracking::frames::{self, FrameRange};
use fluidbed_tracking::tracker::{self, Event, TrackerConfig};
use fluidbed_tracking::{preview, tracks};
use indicatif::ProgressBar;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PolarityArg {
    /// Bright beads on a dark background.
    Bright,
    /// Dark beads on a light background (backlit).
    Dark,
    /// Decide from the first frames.
    Auto,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum InletArg {
    Left,
    Right,
    Top,
    Bottom,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Scale: give --camera (camera.toml written by `fluidbed render`, or a preset \
                  `high-speed` | `conventional`), or both --px-per-mm and --fps.\n\
                  Output columns: frame,time_s,particle,x,y,axial_mm,transverse_mm,u_m_s,v_m_s,mass \
                  (x, y in px; u axial, positive with the flow)."
)]
pub struct TrackArgs {
    /// The movie: a video file (AVI, MP4, MOV … anything OpenCV reads), a directory of TIFF/PNG/JPEG
    /// frames (sorted by name) or a multipage TIFF.
    pub input: PathBuf,
    /// Where to write tracks.csv (replaced atomically).
    #[arg(long, value_name = "tracks.csv")]
    pub out: PathBuf,
    /// Camera file (camera.toml) or preset (`high-speed`, `conventional`): scale, frame rate,
    /// orientation and bead polarity of the picture.
    #[arg(long, value_name = "FILE|PRESET", conflicts_with_all = ["px_per_mm", "fps"])]
    pub camera: Option<String>,
    /// Scale at the tube's mid-plane (px/mm), when there is no camera file. Paper: ≈ 6.9
    /// (high-speed), ≈ 4.6 (conventional).
    #[arg(long, value_name = "F", requires = "fps")]
    pub px_per_mm: Option<f64>,
    /// Frame rate (Hz), when there is no camera file. Paper: 200 (high-speed), 60 (conventional).
    #[arg(long, value_name = "F", requires = "px_per_mm")]
    pub fps: Option<f64>,
    /// Bead diameter (mm) [default: the camera's, else 4.8].
    #[arg(long, value_name = "F")]
    pub diameter_mm: Option<f64>,
    /// Bead appearance [default: the camera file's, else auto].
    #[arg(long, value_enum)]
    pub polarity: Option<PolarityArg>,
    /// Image side where the flow enters [default: the camera's, else left].
    #[arg(long, value_enum)]
    pub inlet: Option<InletArg>,
    /// Frames to track, 0-based: A..B (B excluded), A..=B, A.. or ..B [default: all].
    #[arg(long, value_name = "A..B")]
    pub frames: Option<FrameRange>,
    /// Frames a bead may go unseen and still keep its track [default: 2].
    #[arg(long, value_name = "N")]
    pub memory: Option<usize>,
    /// Shortest track kept, in detections [default: 7, the velocity kernel's span].
    #[arg(long, value_name = "N")]
    pub min_length: Option<usize>,
    /// Width w of the Gaussian-derivative velocity kernel exp(−k²/w²) (frames) [default: 1,
    /// Kelley & Ouellette's]. Wider averages out position noise, and fast fluctuations with it.
    #[arg(long, value_name = "FRAMES")]
    pub velocity_width: Option<f64>,
    /// Half-span L of the velocity kernel (frames) [default: 3, Kelley & Ouellette's; with
    /// --velocity-width alone, 3 w rounded up].
    #[arg(long, value_name = "FRAMES")]
    pub velocity_span: Option<usize>,
    /// Largest distance (px) between a bead's predicted and found position [default: half a
    /// bead diameter].
    #[arg(long, value_name = "PX")]
    pub max_disp_px: Option<f64>,
    /// Leave out the rows of beads seen on less than this share of their disc (0–1; the
    /// detector's template match): 0.95 keeps the beads nothing hides, as the grains in
    /// contact with the tube wall are. Tracks are still linked, and velocities taken, with
    /// every detection (0: all rows).
    #[arg(long, value_name = "F", default_value_t = 0.0)]
    pub min_visible: f64,
    /// Leave out the tracks seen (rows kept by --min-visible) on fewer than N frames, as
    /// trackpy's `filter_stubs`: a bead in contact with the wall stays in view, one glimpsed
    /// through a gap of the wall layer does not. `demo` uses 80 (0.4 s at 200 fps) with
    /// --min-visible 0.95 (0: every track).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub min_seen_frames: usize,
    /// Write a preview of this frame (detections and track tails) to --preview-out.
    #[arg(long, value_name = "FRAME", requires = "preview_out")]
    pub preview: Option<usize>,
    /// PNG file for --preview.
    #[arg(long, value_name = "PNG", requires = "preview")]
    pub preview_out: Option<PathBuf>,
    /// No progress bar or summary (warnings and errors are still printed).
    #[arg(long)]
    pub quiet: bool,
}

fn input(msg: impl Into<String>) -> CliError {
    CliError::Input(msg.into())
}

/// Camera from the arguments, checked against the frame size.
fn camera(args: &TrackArgs, (w, h): (usize, usize)) -> Result<(Camera, bool), CliError> {
    let (mut cam, from_file) = match (&args.camera, args.px_per_mm, args.fps) {
        (Some(c), _, _) => {
            let path = Path::new(c);
            if path.exists() {
                (Camera::from_file(path).map_err(input)?, true)
            } else if let Some(p) = Camera::preset(c) {
                (p, true)
            } else {
                return Err(input(format!(
                    "{c}: no such camera file (and not a preset: expected `high-speed` or `conventional`)"
                )));
            }
        }
        (None, Some(px), Some(fps)) => {
            for (name, v) in [("--px-per-mm", px), ("--fps", fps)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(input(format!("{name} must be a positive number, got {v}")));
                }
            }
            let mut cam = Camera {
                px_per_mm: px,
                fps,
                width_px: w as u32,
                height_px: h as u32,
                ..Camera::high_speed()
            };
            cam.tube_axis_px = if cam.horizontal() {
                (h as f64 - 1.0) / 2.0
            } else {
                (w as f64 - 1.0) / 2.0
            };
            (cam, false)
        }
        _ => {
            return Err(input(
                "no scale: give --camera camera.toml (or a preset), or both --px-per-mm and --fps",
            ))
        }
    };
    if let Some(i) = args.inlet {
        let horizontal_before = cam.horizontal();
        cam.inlet = match i {
            InletArg::Left => Inlet::Left,
            InletArg::Right => Inlet::Right,
            InletArg::Top => Inlet::Top,
            InletArg::Bottom => Inlet::Bottom,
        };
        if !from_file && cam.horizontal() != horizontal_before {
            cam.tube_axis_px = if cam.horizontal() {
                (h as f64 - 1.0) / 2.0
            } else {
                (w as f64 - 1.0) / 2.0
            };
        }
    }
    if let Some(d) = args.diameter_mm {
        if !(d.is_finite() && d > 0.0) {
            return Err(input(format!(
                "--diameter-mm must be a positive number, got {d}"
            )));
        }
        cam.bead_diameter_mm = d;
    }
    cam.validate().map_err(input)?;
    if (cam.width_px as usize, cam.height_px as usize) != (w, h) {
        return Err(input(format!(
            "{}: frames are {w}×{h} px but the camera says {}×{} px",
            args.input.display(),
            cam.width_px,
            cam.height_px
        )));
    }
    Ok((cam, from_file))
}

fn progress_bar(quiet: bool, total: Option<usize>) -> ProgressBar {
    crate::progress::bar(
        total.map(|n| n as u64),
        "{spinner} tracking [{elapsed_precise}] {bar:40} {pos}/{len} frames ({per_sec}, eta {eta})",
        quiet,
    )
}

pub fn run(args: &TrackArgs) -> CliResult {
    if args.out.is_dir() {
        return Err(input(format!(
            "--out {}: is a directory; expected a file name such as tracks.csv",
            args.out.display()
        )));
    }
    for out in std::iter::once(&args.out).chain(args.preview_out.as_ref()) {
        let dir = out.parent().filter(|d| !d.as_os_str().is_empty());
        if dir.is_some_and(|d| !d.is_dir()) {
            return Err(input(format!(
                "{}: the directory to write into does not exist",
                out.display()
            )));
        }
    }
    let decoder = frames::open(&args.input).map_err(|e| input(e.to_string()))?;
    let (cam, from_file) = camera(args, decoder.size())?;
    let range = args.frames.unwrap_or_default();
    if let Some(n) = decoder.frame_count() {
        if range.start >= n {
            return Err(input(format!(
                "--frames: the input has {n} frames (0..{n}), none in {}..",
                range.start
            )));
        }
    }
    if let Some(p) = args.preview {
        if !range.contains(p) || decoder.frame_count().is_some_and(|n| p >= n) {
            return Err(input(format!(
                "--preview {p}: frame is not among the frames tracked"
            )));
        }
    }
    let mut cfg = TrackerConfig::new(cam.clone());
    cfg.polarity = match args.polarity {
        Some(PolarityArg::Bright) => Some(Polarity::Bright),
        Some(PolarityArg::Dark) => Some(Polarity::Dark),
        Some(PolarityArg::Auto) => None,
        None if from_file => Some(cam.polarity),
        None => None,
    };
    cfg.range = range;
    cfg.preview_frame = args.preview;
    if !(0.0..=1.0).contains(&args.min_visible) {
        return Err(input(format!(
            "--min-visible must be a share between 0 and 1, got {}",
            args.min_visible
        )));
    }
    cfg.select.min_visible = args.min_visible;
    cfg.select.min_seen_frames = args.min_seen_frames;
    if let Some(m) = args.memory {
        cfg.link.memory = m;
    }
    if let Some(m) = args.min_length {
        cfg.link.min_length = m.max(1);
    }
    if let Some(w) = args.velocity_width {
        if !(w.is_finite() && w > 0.0) {
            return Err(input(format!(
                "--velocity-width must be a positive number of frames, got {w}"
            )));
        }
        cfg.velocity.filter_width = w;
        cfg.velocity.fit_width = (3.0 * w).ceil() as usize;
    }
    if let Some(l) = args.velocity_span {
        if l == 0 {
            return Err(input(
                "--velocity-span must be at least 1 frame".to_string(),
            ));
        }
        cfg.velocity.fit_width = l;
    }
    if let Some(d) = args.max_disp_px {
        if !(d.is_finite() && d > 0.0) {
            return Err(input(format!(
                "--max-disp-px must be a positive number, got {d}"
            )));
        }
        cfg.link.max_disp_px = d;
    }
    let mut pb = None;
    let quiet = args.quiet;
    let out = tracker::run(decoder, &cfg, &mut |ev| match ev {
        Event::Start { frames } => pb = Some(progress_bar(quiet, frames)),
        Event::Progress { done } => {
            if let Some(pb) = &pb {
                pb.set_position(done as u64);
            }
        }
        Event::Warning(w) => match &pb {
            Some(pb) => pb.suspend(|| eprintln!("warning: {w}")),
            None => eprintln!("warning: {w}"),
        },
    })
    .map_err(|e| input(e.to_string()))?;
    if let Some(pb) = &pb {
        pb.finish_and_clear();
    }
    tracks::write_csv(&args.out, &out.rows).map_err(|e| {
        CliError::Failed(format!("{}: cannot write tracks: {e}", args.out.display()))
    })?;
    if let (Some(p), Some(png)) = (args.preview, &args.preview_out) {
        match &out.preview {
            Some(frame) => preview::write_png(png, frame, &out.tracks).map_err(CliError::Failed)?,
            None => eprintln!("warning: frame {p} could not be decoded; no preview written"),
        }
    }
    if out.rows.is_empty() {
        eprintln!(
            "warning: no bead tracks found (check --camera/--px-per-mm, --diameter-mm and --polarity)"
        );
    }
    if !quiet {
        let polarity = match out.model.polarity {
            Polarity::Bright => "bright",
            Polarity::Dark => "dark",
        };
        eprintln!(
            "tracked {} frames ({} skipped): {} detections, {} tracks, {} rows, {polarity} beads → {}",
            out.frames,
            out.skipped.len(),
            out.detections,
            out.tracks.len(),
            out.rows.len(),
            args.out.display()
        );
    }
    Ok(())
}
