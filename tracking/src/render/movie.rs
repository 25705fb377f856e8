//! Filming a run: `spheres.csv` → movie (AVI or numbered frames), `camera.toml` and
//! `truth.csv` in a movie directory. Frames are taken at `from + i / fps`; between output
//! times the spheres are interpolated ([`crate::spheres::interpolate`]). Rendering and
//! encoding overlap: a writer thread encodes while the next frame renders.

use super::{RenderSettings, Renderer, Sphere, SphereView};
use crate::camera::Camera;
use crate::movie_writer::{self, MovieError, MovieFormat};
use crate::spheres::{self, SnapshotCursor, SnapshotInfo, SpheresReader};
use crate::truth::{TruthRow, TruthWriter};
use ndarray::Array2;
use std::path::Path;
use std::sync::mpsc;

/// The camera file name inside a movie directory.
pub const CAMERA_FILE: &str = "camera.toml";
/// The ground-truth file name inside a movie directory.
pub const TRUTH_FILE: &str = "truth.csv";

/// What to film.
#[derive(Debug, Clone)]
pub struct MovieRequest<'a> {
    /// The run's `spheres.csv`.
    pub spheres_csv: &'a Path,
    pub camera: &'a Camera,
    pub settings: RenderSettings,
    /// First frame time (s); default: the first output time.
    pub from_s: Option<f64>,
    /// Last frame time at most (s); default: the last output time.
    pub to_s: Option<f64>,
    pub format: MovieFormat,
}

/// What was filmed.
#[derive(Debug, Clone, PartialEq)]
pub struct MovieSummary {
    pub frames: u64,
    pub first_s: f64,
    pub last_s: f64,
    pub truth_rows: u64,
}

/// Why filming stopped: bad input (exit code 2) or a failure writing the results.
#[derive(Debug, thiserror::Error)]
pub enum MovieRunError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Failed(String),
}

/// Frame times `from + i / fps` (s) within the output times of a run.
pub fn frame_times(
    outputs: &[SnapshotInfo],
    from_s: Option<f64>,
    to_s: Option<f64>,
    fps: f64,
) -> Result<Vec<f64>, String> {
    let (Some(first), Some(last)) = (outputs.first(), outputs.last()) else {
        return Err("the run has no output times".into());
    };
    let (first, last) = (first.time_s, last.time_s);
    let eps = 1e-9 * (1.0 + first.abs().max(last.abs()));
    let from = from_s.unwrap_or(first);
    let to = to_s.unwrap_or(last);
    for (flag, v) in [("--from", from), ("--to", to)] {
        if !v.is_finite() {
            return Err(format!("{flag}: expected a time in seconds, got {v}"));
        }
        if v < first - eps || v > last + eps {
            return Err(format!(
                "{flag} {v} s lies outside the run's output times {first} s to {last} s"
            ));
        }
    }
    if from > to {
        return Err(format!(
            "--from {from} s is after --to {to} s: expected from ≤ to"
        ));
    }
    let (from, to) = (from.max(first), to.min(last));
    let n = ((to - from) * fps + 1e-6).floor() as u64 + 1;
    if n > 50_000_000 {
        return Err(format!("{n} frames: choose a shorter --from/--to window"));
    }
    Ok((0..n).map(|i| (from + i as f64 / fps).min(to)).collect())
}

/// A truth row for a sphere the camera saw with its centre in the picture.
pub fn truth_row(frame: u64, time_s: f64, s: &Sphere, v: &SphereView) -> Option<TruthRow> {
    if !v.in_picture {
        return None;
    }
    let (axial_mm, transverse_mm) = Camera::world_to_tube(s.center);
    Some(TruthRow {
        frame,
        time_s,
        particle: s.id,
        x: v.x_px,
        y: v.y_px,
        axial_mm,
        transverse_mm,
        u_m_s: s.velocity[2],
        v_m_s: s.velocity[0],
        mass: v.visible_area_px,
        visible_fraction: v.visible_fraction,
    })
}

fn failed(e: impl std::fmt::Display) -> MovieRunError {
    MovieRunError::Failed(e.to_string())
}

/// Films a run into the existing directory `dir`: the movie, `camera.toml` and `truth.csv`.
/// `progress(done, total)` is called after each frame.
pub fn render_movie(
    req: &MovieRequest<'_>,
    dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<MovieSummary, MovieRunError> {
    let input = |e: spheres::SpheresError| MovieRunError::Input(e.to_string());
    let outputs = spheres::scan(req.spheres_csv).map_err(input)?;
    let times = frame_times(&outputs, req.from_s, req.to_s, req.camera.fps)
        .map_err(|e| MovieRunError::Input(format!("{}: {e}", req.spheres_csv.display())))?;
    let mut renderer = Renderer::new(req.camera, req.settings.clone())
        .map_err(|e| MovieRunError::Input(format!("camera: {e}")))?;
    let cam = renderer.camera().clone();
    cam.write(&dir.join(CAMERA_FILE))
        .map_err(|e| failed(format!("{}: {e}", dir.join(CAMERA_FILE).display())))?;
    let sink = movie_writer::create(req.format, dir, cam.width_px, cam.height_px, cam.fps)
        .map_err(|e| match e {
            MovieError::Unsupported(m) => MovieRunError::Input(m),
            e => failed(e),
        })?;
    let mut truth = TruthWriter::create(&dir.join(TRUTH_FILE)).map_err(failed)?;
    let mut cursor = SnapshotCursor::new(SpheresReader::open(req.spheres_csv).map_err(input)?);
    let total = times.len() as u64;
    let mut truth_rows = 0u64;

    let (to_writer, frames_in) = mpsc::sync_channel::<Array2<u8>>(3);
    let (recycle, recycled) = mpsc::channel::<Array2<u8>>();
    std::thread::scope(|scope| -> Result<(), MovieRunError> {
        let writer = scope.spawn(move || -> Result<(), MovieError> {
            let mut sink = sink;
            for frame in frames_in {
                sink.write_frame(&frame)?;
                // The renderer may have finished; a lost buffer is fine.
                let _ = recycle.send(frame);
            }
            sink.finish()
        });
        let mut spheres: Vec<Sphere> = Vec::new();
        let mut views: Vec<SphereView> = Vec::new();
        let mut rows: Vec<TruthRow> = Vec::new();
        let mut stopped = false;
        let mut result = Ok(());
        for (i, &t) in times.iter().enumerate() {
            match cursor.spheres_at(t, &mut spheres) {
                Ok(true) => {}
                Ok(false) => {
                    result = Err(MovieRunError::Input(format!(
                        "{}: no output around t = {t} s (the file changed while rendering?)",
                        req.spheres_csv.display()
                    )));
                    break;
                }
                Err(e) => {
                    result = Err(input(e));
                    break;
                }
            }
            let mut image = recycled
                .try_recv()
                .unwrap_or_else(|_| renderer.blank_frame());
            renderer.render(&spheres, i as u64, &mut image, &mut views);
            rows.clear();
            rows.extend(
                spheres
                    .iter()
                    .zip(&views)
                    .filter_map(|(s, v)| truth_row(i as u64, t, s, v)),
            );
            truth_rows += rows.len() as u64;
            if let Err(e) = truth.write_frame(&mut rows) {
                result = Err(failed(e));
                break;
            }
            if to_writer.send(image).is_err() {
                stopped = true;
                break;
            }
            progress(i as u64 + 1, total);
        }
        drop(to_writer);
        let written = writer
            .join()
            .map_err(|_| failed("the movie writer thread panicked"))?;
        written.map_err(failed)?;
        if stopped {
            return Err(failed("the movie writer stopped early"));
        }
        result
    })?;
    truth.finish().map_err(failed)?;
    Ok(MovieSummary {
        frames: total,
        first_s: times.first().copied().unwrap_or(0.0),
        last_s: times.last().copied().unwrap_or(0.0),
        truth_rows,
    })
}
