//! `fluidbed montage INPUT... --out FIG.png`: the paper's snapshot figures — for each input a
//! panel of tube strips cut from frames every `--every` s over `--span` s, side by side in
//! time order (tracking/src/montage.rs has the layout).

use crate::error::{CliError, CliResult};
use crate::figure_input::{cli_error, open, InputArgs};
use clap::Args;
use fluidbed_tracking::montage::{
    montage, MontageOptions, AXIS_PX, GAP_PX, LABEL_PX, LEFT_PX, RIGHT_PX,
};
use std::path::PathBuf;

#[derive(Debug, Args)]
#[command(
    after_help = "INPUT: a run (directory with spheres.csv, or the file) — filmed through \
--camera (default high-speed) or, with --look projection, drawn as a plain side projection — or \
a movie: a `fluidbed render` directory (camera.toml + movie.avi or frames/), a video file, a \
frame folder or a multipage TIFF (timed by --camera or the camera.toml beside it).\n\n\
Layout (px): one panel per INPUT, stacked top to bottom; in each, n = ⌊span/every⌋ strips left \
to right at from + k·every. A strip is one frame's tube region (full axial length up to \
--axial-max-mm, the tube's inner width across), turned so the axis is vertical with the inlet \
at the bottom, scaled to --strip-height-px. Width = 64 + n·slot + (n−1)·2 + 14, height = \
panels·(30 + strip_h + 44); slot = the widest panel's strip width. Axial position in D on the \
left of each panel, time in s from the panel's first strip below it, the label above."
)]
pub struct MontageArgs {
    /// Runs or movies, one panel each, top to bottom.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Figure to write (PNG).
    #[arg(long, value_name = "FIG.png")]
    pub out: PathBuf,
    /// Time between strips (s). Paper: 0.2 s (1–1.5 s for the trio jams).
    #[arg(long, default_value_t = 0.2, value_name = "S")]
    pub every: f64,
    /// Time shown per panel (s); longer than an input is an error. Paper: 14 s.
    #[arg(long, default_value_t = 14.0, value_name = "S")]
    pub span: f64,
    /// Start of each panel (s of the input's own time) [default: each input's start].
    #[arg(long, value_name = "S")]
    pub from: Option<f64>,
    /// Panel labels, comma separated [default: the input names].
    #[arg(long, value_delimiter = ',')]
    pub labels: Vec<String>,
    #[command(flatten)]
    pub input_look: InputArgs,
    /// Strip height in the figure (px) [default: the first input's frame length, at most 720].
    #[arg(long, value_name = "PX")]
    pub strip_height_px: Option<u32>,
    /// Show the tube up to this axial position (mm from the distributor) [default: the whole
    /// picture].
    #[arg(long, value_name = "MM")]
    pub axial_max_mm: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: &MontageArgs) -> CliResult {
    if !a.labels.is_empty() && a.labels.len() != a.inputs.len() {
        return Err(CliError::Input(format!(
            "--labels: {} labels for {} inputs (expected one per input)",
            a.labels.len(),
            a.inputs.len()
        )));
    }
    let mut footage = Vec::new();
    for p in &a.inputs {
        footage.push(open(p, &a.input_look)?);
    }
    let inputs: Vec<(String, &_)> = footage
        .iter()
        .zip(&a.inputs)
        .enumerate()
        .map(|(i, (f, p))| {
            let label = a.labels.get(i).cloned().unwrap_or_else(|| {
                p.file_name()
                    .map_or(p.display().to_string(), |n| n.to_string_lossy().into())
            });
            (label, f)
        })
        .collect();
    let opts = MontageOptions {
        every_s: a.every,
        span_s: a.span,
        from_s: a.from,
        strip_height_px: a.strip_height_px,
        axial_max_mm: a.axial_max_mm,
    };
    let bar = crate::progress::bar(None, "montage {bar:40} {pos}/{len} strips", a.quiet);
    let layout = montage(&inputs, &opts, &a.out, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .map_err(cli_error)?;
    bar.finish_and_clear();
    let (w, h) = layout.size();
    debug_assert_eq!(
        w,
        LEFT_PX + layout.strips as u32 * (layout.slot_w + GAP_PX) - GAP_PX + RIGHT_PX
    );
    debug_assert_eq!(h % (LABEL_PX + AXIS_PX + layout.strip_h), 0);
    println!(
        "wrote {} ({w}×{h} px): {} panel(s) × {} strips of {}×{} px, every {} s",
        a.out.display(),
        layout.panels,
        layout.strips,
        layout.slot_w,
        layout.strip_h,
        a.every
    );
    Ok(())
}
