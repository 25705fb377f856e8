//! `fluidbed render RUN --out MOVIE`: film a run's spheres with a virtual camera, writing the
//! movie, the camera file and the ground truth (ARCHITECTURE.md §3, §4).

use crate::error::{CliError, CliResult};
use clap::{Args, ValueEnum};
use fluidbed_tracking::camera::{Camera, Polarity};
use fluidbed_tracking::movie_writer::{MovieFormat, FRAMES_DIR, MOVIE_FILE};
use fluidbed_tracking::render::movie::{
    render_movie, MovieRequest, MovieRunError, CAMERA_FILE, TRUTH_FILE,
};
use fluidbed_tracking::render::{RenderSettings, ShadowParams};
use std::path::{Path, PathBuf};

/// Output container.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// movie.avi, Motion-JPEG (OpenCV).
    Avi,
    /// frames/000000.png, … (8-bit grey).
    Png,
    /// frames/000000.tiff, … (8-bit grey).
    Tiff,
}

/// Bead look.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PolarityArg {
    /// Front-lit bright beads on a dark tube.
    Bright,
    /// Backlit dark beads on a light tube.
    Dark,
}

const DEFAULT_FORMAT: &str = if cfg!(feature = "video") {
    "avi"
} else {
    "png"
};

#[derive(Debug, Args)]
#[command(
    after_help = "Units: times in seconds of simulation time, lengths in the camera \
file in mm, positions in spheres.csv in metres. Frames are taken at FROM + i/fps; between the \
run's output times the spheres are interpolated (cubic Hermite from positions and velocities). \
MOVIE/truth.csv holds, per frame, every sphere whose centre is in the picture: the tracks.csv \
columns (x, y in px; axial_mm, transverse_mm; u = axial and v = transverse velocity in m/s; \
mass = visible area in px²) plus visible_fraction; particle = element·16 + sphere."
)]
pub struct RenderArgs {
    /// Run directory holding spheres.csv (or the spheres.csv file itself).
    pub run: PathBuf,
    /// Movie directory to write: movie.avi or frames/, camera.toml, truth.csv.
    #[arg(long, value_name = "MOVIE")]
    pub out: PathBuf,
    /// Camera: `high-speed` (2496×216 px, 200 Hz, ≈ 6.9 px/mm, 1 ms exposure),
    /// `conventional` (1910×116 px, 60 Hz, ≈ 4.6 px/mm, 2 ms exposure), or a camera.toml
    /// file (fields in mm, Hz, s; see `fluidbed camera`).
    #[arg(
        long,
        default_value = "high-speed",
        value_name = "high-speed|conventional|FILE.toml"
    )]
    pub camera: String,
    /// First frame time (s); default: the run's first output time.
    #[arg(long, value_name = "S")]
    pub from: Option<f64>,
    /// Last frame time at most (s); default: the run's last output time.
    #[arg(long, value_name = "S")]
    pub to: Option<f64>,
    /// Output container.
    #[arg(long, value_enum, default_value = DEFAULT_FORMAT)]
    pub format: FormatArg,
    /// Bead look; default: the camera's `polarity` (bright for the presets).
    #[arg(long, value_enum)]
    pub polarity: Option<PolarityArg>,
    /// Seed of the sensor noise (the same seed gives the same frames).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Beads shadow each other from the lamps: a bead seen through a gap of the wall layer is
    /// lit only through the gaps and looks dim, as under the paper's LED lamps beside the
    /// camera (key lamp: a cone of 0.35 rad half-angle round the key light; ambient: the
    /// camera-side hemisphere; 12 rays each per bead) [default: every bead fully lit].
    #[arg(long)]
    pub shadows: bool,
    /// Replace the results in a non-empty MOVIE directory (other files there are kept).
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The `spheres.csv` of a run argument.
pub(crate) fn spheres_csv(run: &Path) -> Result<PathBuf, CliError> {
    if run.is_dir() {
        let p = run.join("spheres.csv");
        if !p.is_file() {
            return Err(CliError::Input(format!(
                "{}: no spheres.csv in this run directory (expected the output of `fluidbed simulate`)",
                run.display()
            )));
        }
        Ok(p)
    } else if run.is_file() {
        Ok(run.to_path_buf())
    } else {
        Err(CliError::Input(format!(
            "{}: no such run directory or spheres.csv file",
            run.display()
        )))
    }
}

/// A camera preset name or a camera.toml path.
pub(crate) fn camera(arg: &str) -> Result<Camera, CliError> {
    if let Some(c) = Camera::preset(arg) {
        return Ok(c);
    }
    let path = Path::new(arg);
    if !path.is_file() {
        return Err(CliError::Input(format!(
            "--camera `{arg}`: expected `high-speed`, `conventional` or a camera.toml file"
        )));
    }
    Camera::from_file(path).map_err(CliError::Input)
}

/// Moves the finished results from `tmp` into `out`: a rename of the whole directory when
/// `out` does not exist, else one rename per artefact (old artefacts of either format
/// removed first).
fn publish(tmp: tempfile::TempDir, out: &Path) -> CliResult {
    let failed =
        |what: &Path, e: std::io::Error| CliError::Failed(format!("{}: {e}", what.display()));
    if !out.exists() {
        std::fs::rename(tmp.path(), out).map_err(|e| failed(out, e))?;
        // The directory is in place under its new name; nothing is left to clean up.
        let _ = tmp.keep();
        return Ok(());
    }
    for name in [MOVIE_FILE, FRAMES_DIR, CAMERA_FILE, TRUTH_FILE] {
        let old = out.join(name);
        if old.is_dir() {
            std::fs::remove_dir_all(&old).map_err(|e| failed(&old, e))?;
        } else if old.exists() {
            std::fs::remove_file(&old).map_err(|e| failed(&old, e))?;
        }
        let new = tmp.path().join(name);
        if new.exists() {
            std::fs::rename(&new, &old).map_err(|e| failed(&old, e))?;
        }
    }
    Ok(())
}

pub fn run(args: &RenderArgs) -> CliResult {
    let spheres = spheres_csv(&args.run)?;
    let mut cam = camera(&args.camera)?;
    if let Some(p) = args.polarity {
        cam.polarity = match p {
            PolarityArg::Bright => Polarity::Bright,
            PolarityArg::Dark => Polarity::Dark,
        };
    }
    crate::outdir::check_out_dir(&args.out, args.force)?;
    let format = match args.format {
        FormatArg::Avi => MovieFormat::Avi,
        FormatArg::Png => MovieFormat::Png,
        FormatArg::Tiff => MovieFormat::Tiff,
    };
    let mut settings = RenderSettings::for_camera(&cam);
    settings.sensor.seed = args.seed;
    if args.shadows {
        settings.shadows = Some(ShadowParams::default());
    }

    let parent = match args.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .map_err(|e| CliError::Failed(format!("{}: {e}", parent.display())))?;
    let tmp = tempfile::Builder::new()
        .prefix(".fluidbed-render-")
        .tempdir_in(&parent)
        .map_err(|e| CliError::Failed(format!("{}: {e}", parent.display())))?;

    let bar = crate::progress::bar(
        None,
        "rendering {bar:40} {pos}/{len} frames, {per_sec}, eta {eta}",
        args.quiet,
    );
    let req = MovieRequest {
        spheres_csv: &spheres,
        camera: &cam,
        settings,
        from_s: args.from,
        to_s: args.to,
        format,
    };
    let summary = render_movie(&req, tmp.path(), &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .map_err(|e| match e {
        MovieRunError::Input(m) => CliError::Input(m),
        MovieRunError::Failed(m) => CliError::Failed(m),
    })?;
    bar.finish_and_clear();
    publish(tmp, &args.out)?;
    println!(
        "rendered {} frames ({} s to {} s, {}×{} px at {} Hz) into {}: {}, {CAMERA_FILE}, {TRUTH_FILE} ({} rows)",
        summary.frames,
        summary.first_s,
        summary.last_s,
        cam.width_px,
        cam.height_px,
        cam.fps,
        args.out.display(),
        format.artefact(),
        summary.truth_rows
    );
    Ok(())
}
