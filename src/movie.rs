//! `fluidbed movie RUN|MOVIE --out FILE.mp4|.avi`: a playable movie of a run or a movie at
//! `--speed` × real time, with optional track overlays and a time stamp
//! (tracking/src/movie_replay.rs).

use crate::error::{CliError, CliResult};
use crate::figure_input::{cli_error, open, InputArgs};
use clap::Args;
use fluidbed_tracking::movie_replay::{replay, ReplayRequest};
use std::path::PathBuf;

#[derive(Debug, Args)]
#[command(
    after_help = "INPUT: as for `fluidbed montage` (a run, filmed through --camera, or a \
movie). Every camera frame between --from and --to is written once, at camera fps × --speed \
frames per second (the high-speed camera at 0.1×: 20 fps). .mp4/.m4v/.mov: H.264 where the \
system's FFmpeg has an encoder, else MPEG-4 part 2; .avi: Motion-JPEG. Overlay: tracks.csv of \
this footage (its `frame` counts camera frames from the footage's start): a circle of one bead \
diameter around each bead and its last 20 frames of path, one colour per track."
)]
pub struct MovieArgs {
    /// A run or a movie.
    pub input: PathBuf,
    /// Movie file to write (.mp4, .m4v, .mov or .avi).
    #[arg(long, value_name = "FILE.mp4|FILE.avi")]
    pub out: PathBuf,
    /// Playback speed over real time. Paper: 0.1.
    #[arg(long, default_value_t = 0.1)]
    pub speed: f64,
    /// First frame (s of the input's own time) [default: its start].
    #[arg(long, value_name = "S")]
    pub from: Option<f64>,
    /// Last frame at most (s) [default: its end].
    #[arg(long, value_name = "S")]
    pub to: Option<f64>,
    /// Draw these tracks over the frames.
    #[arg(long, value_name = "tracks.csv")]
    pub overlay: Option<PathBuf>,
    /// Leave out the time stamp.
    #[arg(long)]
    pub no_timestamp: bool,
    #[command(flatten)]
    pub input_look: InputArgs,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: &MovieArgs) -> CliResult {
    let footage = open(&a.input, &a.input_look)?;
    let overlay = match &a.overlay {
        Some(p) => Some(fluidbed_tracking::tracks::read_csv(p).map_err(CliError::Input)?),
        None => None,
    };
    let req = ReplayRequest {
        footage: &footage,
        from_s: a.from,
        to_s: a.to,
        speed: a.speed,
        overlay: overlay.as_deref(),
        timestamp: !a.no_timestamp,
    };
    let bar = crate::progress::bar(
        None,
        "movie {bar:40} {pos}/{len} frames, {per_sec}, eta {eta}",
        a.quiet,
    );
    let s = replay(&req, &a.out, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .map_err(cli_error)?;
    bar.finish_and_clear();
    println!(
        "wrote {}: {} frames of {}×{} px at {} fps ({}× real time), {}",
        a.out.display(),
        s.frames,
        s.width_px,
        s.height_px,
        s.fps,
        a.speed,
        s.codec
    );
    Ok(())
}
