//! The INPUT of the figure commands (`montage`, `movie`): a run or a movie, resolved to
//! [`Footage`]. A run: a directory holding `spheres.csv`, or the file itself — filmed through
//! `--camera` (default: the high-speed preset) or drawn as a plain side projection. A movie: a
//! movie directory of `fluidbed render` (camera.toml with movie.avi or frames/), a video
//! file, a frame folder or a multipage TIFF — timed by `--camera`, else by the camera.toml
//! beside it.

use crate::error::CliError;
use clap::{Args, ValueEnum};
use fluidbed_tracking::camera::Camera;
use fluidbed_tracking::footage::{Footage, RunLook};
use fluidbed_tracking::movie_writer::{FRAMES_DIR, MOVIE_FILE};
use fluidbed_tracking::render::movie::{MovieRunError, CAMERA_FILE};
use fluidbed_tracking::render::RenderSettings;
use std::path::{Path, PathBuf};

/// How a run's spheres become frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LookArg {
    /// Filmed by the renderer through --camera (the experiment's look, sensor noise, blur).
    Rendered,
    /// A plain orthographic side projection on the camera's pixel grid (discs shaded by
    /// depth, no noise).
    Projection,
}

/// How INPUT is seen: the camera and, for runs, the look.
#[derive(Debug, Args)]
pub struct InputArgs {
    /// Camera for runs (preset or camera.toml) or for movies without a camera.toml.
    #[arg(long, value_name = "high-speed|conventional|FILE.toml")]
    pub camera: Option<String>,
    /// How runs are drawn.
    #[arg(long, value_enum, default_value = "rendered")]
    pub look: LookArg,
}

pub fn cli_error(e: MovieRunError) -> CliError {
    match e {
        MovieRunError::Input(m) => CliError::Input(m),
        MovieRunError::Failed(m) => CliError::Failed(m),
    }
}

fn camera_beside(path: &Path) -> Option<PathBuf> {
    let mut dirs = Vec::new();
    if path.is_dir() {
        dirs.push(path.to_path_buf());
    }
    if let Some(p) = path.parent() {
        dirs.push(if p.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            p.to_path_buf()
        });
    }
    dirs.into_iter()
        .map(|d| d.join(CAMERA_FILE))
        .find(|c| c.is_file())
}

/// Resolves INPUT (see the module documentation).
pub fn open(input: &Path, how: &InputArgs) -> Result<Footage, CliError> {
    let (camera, look) = (how.camera.as_deref(), how.look);
    if !input.exists() {
        return Err(CliError::Input(format!(
            "{}: no such run, movie or frame folder",
            input.display()
        )));
    }
    let is_run = input.join("spheres.csv").is_file()
        || (input.is_file() && input.extension().is_some_and(|e| e == "csv"));
    if is_run {
        let spheres = crate::render::spheres_csv(input)?;
        let cam = crate::render::camera(camera.unwrap_or("high-speed"))?;
        let look = match look {
            LookArg::Rendered => RunLook::Rendered(Box::new(RenderSettings::for_camera(&cam))),
            LookArg::Projection => RunLook::Projected,
        };
        return Footage::run(&spheres, cam, look).map_err(cli_error);
    }
    let movie = if input.is_dir() && input.join(MOVIE_FILE).is_file() {
        input.join(MOVIE_FILE)
    } else if input.is_dir() && input.join(FRAMES_DIR).is_dir() {
        input.join(FRAMES_DIR)
    } else if input.is_dir() && input.join("elements.csv").is_file() {
        return Err(CliError::Input(format!(
            "{}: a run without spheres.csv has no frames to show (simulate with output.spheres_csv = true)",
            input.display()
        )));
    } else {
        input.to_path_buf()
    };
    let cam = match camera {
        Some(c) => crate::render::camera(c)?,
        None => match camera_beside(&movie).or_else(|| camera_beside(input)) {
            Some(c) => Camera::from_file(&c).map_err(CliError::Input)?,
            None => {
                return Err(CliError::Input(format!(
                    "{}: no camera.toml beside this movie: give --camera FILE.toml (or a preset) for its scale and fps",
                    input.display()
                )))
            }
        },
    };
    Footage::movie(&movie, cam).map_err(cli_error)
}
