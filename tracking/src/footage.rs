//! Footage: camera frames at chosen times, from a movie (any [`crate::frames`] source, timed
//! by its camera's fps) or from a run's spheres — filmed by the [`crate::render::Renderer`]
//! through a camera, or drawn as a plain side projection (discs shaded by depth, no noise, no
//! blur) on the same camera's pixel grid. The figure commands (montage, movie replay) take
//! their frames from here, so a run and a movie are cut and replayed the same way.

use crate::camera::Camera;
use crate::frames::{self, FrameDecoder};
use crate::render::movie::MovieRunError;
use crate::render::{RenderSettings, Renderer, Sphere, SphereView};
use crate::spheres::{self, SnapshotCursor, SpheresReader};
use ndarray::Array2;
use std::path::{Path, PathBuf};

/// What [`Footage::frames_at`] calls for each frame: `(i, t_s, frame)`.
pub type FrameFn<'a> = dyn FnMut(usize, f64, &Array2<u8>) -> Result<(), MovieRunError> + 'a;

/// How a run's spheres become frames.
#[derive(Debug, Clone, PartialEq)]
pub enum RunLook {
    /// The renderer, with these settings (the experiment's look).
    Rendered(Box<RenderSettings>),
    /// A plain orthographic side projection: bright discs on a dark tube, nearer beads
    /// brighter and drawn over farther ones.
    Projected,
}

#[derive(Debug, Clone)]
enum Source {
    Run { spheres_csv: PathBuf, look: RunLook },
    Movie { path: PathBuf, frames: usize },
}

/// A run or a movie seen through a camera.
#[derive(Debug, Clone)]
pub struct Footage {
    camera: Camera,
    source: Source,
    start_s: f64,
    end_s: f64,
}

fn input(m: impl Into<String>) -> MovieRunError {
    MovieRunError::Input(m.into())
}

impl Footage {
    /// A run's `spheres.csv` filmed through `camera`; covers its first to last output time.
    pub fn run(spheres_csv: &Path, camera: Camera, look: RunLook) -> Result<Self, MovieRunError> {
        camera
            .validate()
            .map_err(|e| input(format!("camera: {e}")))?;
        let outputs = spheres::scan(spheres_csv).map_err(|e| input(e.to_string()))?;
        let (Some(first), Some(last)) = (outputs.first(), outputs.last()) else {
            return Err(input(format!(
                "{}: no output times, so no frames (expected rows of `fluidbed simulate`)",
                spheres_csv.display()
            )));
        };
        Ok(Footage {
            start_s: first.time_s,
            end_s: last.time_s,
            camera,
            source: Source::Run {
                spheres_csv: spheres_csv.to_path_buf(),
                look,
            },
        })
    }

    /// A movie (video file, frame folder, multipage TIFF) whose frame `i` is at `i / fps` s of
    /// `camera`; covers 0 to `frames / fps` s.
    pub fn movie(path: &Path, camera: Camera) -> Result<Self, MovieRunError> {
        camera
            .validate()
            .map_err(|e| input(format!("camera: {e}")))?;
        let mut dec = frames::open(path).map_err(|e| input(e.to_string()))?;
        let (w, h) = dec.size();
        if (w, h) != (camera.width_px as usize, camera.height_px as usize) {
            return Err(input(format!(
                "{}: frames of {w}×{h} px, but the camera is {}×{} px (expected the movie's own camera.toml)",
                path.display(),
                camera.width_px,
                camera.height_px
            )));
        }
        let frames = match dec.frame_count() {
            Some(n) => n,
            None => count_frames(dec.as_mut()),
        };
        if frames == 0 {
            return Err(input(format!("{}: no frames", path.display())));
        }
        Ok(Footage {
            start_s: 0.0,
            end_s: frames as f64 / camera.fps,
            camera,
            source: Source::Movie {
                path: path.to_path_buf(),
                frames,
            },
        })
    }

    /// The camera whose frames this footage gives.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// First time covered (s): the run's first output, or 0 for a movie.
    pub fn start_s(&self) -> f64 {
        self.start_s
    }

    /// End of the time covered (s): the run's last output, or frames / fps for a movie.
    pub fn end_s(&self) -> f64 {
        self.end_s
    }

    /// Time of the last frame (s): the run's last output, or (frames − 1) / fps for a movie.
    pub fn last_frame_s(&self) -> f64 {
        match &self.source {
            Source::Run { .. } => self.end_s,
            Source::Movie { frames, .. } => (*frames as f64 - 1.0) / self.camera.fps,
        }
    }

    /// The file or directory the frames come from.
    pub fn path(&self) -> &Path {
        match &self.source {
            Source::Run { spheres_csv, .. } => spheres_csv,
            Source::Movie { path, .. } => path,
        }
    }

    /// Checks that `[from, from + span]` (s) lies inside the footage; `from` defaults to the
    /// start. Returns `from`.
    pub fn window(&self, from_s: Option<f64>, span_s: f64) -> Result<f64, MovieRunError> {
        let from = from_s.unwrap_or(self.start_s);
        let eps = 1e-9 * (1.0 + self.end_s.abs());
        if !(from.is_finite() && from >= self.start_s - eps && from <= self.end_s + eps) {
            return Err(input(format!(
                "--from {from} s lies outside {} (it covers {} s to {} s)",
                self.path().display(),
                self.start_s,
                self.end_s
            )));
        }
        if !(span_s.is_finite() && span_s > 0.0) {
            return Err(input(format!(
                "--span {span_s} s: expected a positive time"
            )));
        }
        if from + span_s > self.end_s + eps + 1e-9 * span_s {
            return Err(input(format!(
                "--span {span_s} s from {from} s is longer than {}, which covers {} s to {} s ({:.4} s); choose --span ≤ {:.4} s",
                self.path().display(),
                self.start_s,
                self.end_s,
                self.end_s - self.start_s,
                self.end_s - from
            )));
        }
        Ok(from)
    }

    /// Calls `each(i, t, frame)` for the frame at every time of `times_s` (s, non-decreasing,
    /// inside the footage). A movie gives the frame shown at `t`, frame `⌊t·fps⌋`.
    pub fn frames_at(&self, times_s: &[f64], each: &mut FrameFn<'_>) -> Result<(), MovieRunError> {
        match &self.source {
            Source::Run { spheres_csv, look } => self.run_frames(spheres_csv, look, times_s, each),
            Source::Movie { path, frames } => self.movie_frames(path, *frames, times_s, each),
        }
    }

    fn run_frames(
        &self,
        spheres_csv: &Path,
        look: &RunLook,
        times_s: &[f64],
        each: &mut FrameFn<'_>,
    ) -> Result<(), MovieRunError> {
        let err = |e: spheres::SpheresError| input(e.to_string());
        let mut cursor = SnapshotCursor::new(SpheresReader::open(spheres_csv).map_err(err)?);
        let mut renderer = match look {
            RunLook::Rendered(s) => Some(
                Renderer::new(&self.camera, (**s).clone())
                    .map_err(|e| input(format!("camera: {e}")))?,
            ),
            RunLook::Projected => None,
        };
        let (w, h) = (
            self.camera.width_px as usize,
            self.camera.height_px as usize,
        );
        let mut image = Array2::<u8>::zeros((h, w));
        let mut spheres: Vec<Sphere> = Vec::new();
        let mut views: Vec<SphereView> = Vec::new();
        for (i, &t) in times_s.iter().enumerate() {
            let t = t.clamp(self.start_s, self.end_s);
            if !cursor.spheres_at(t, &mut spheres).map_err(err)? {
                return Err(input(format!(
                    "{}: no output around t = {t} s",
                    spheres_csv.display()
                )));
            }
            match renderer.as_mut() {
                Some(r) => r.render(&spheres, i as u64, &mut image, &mut views),
                None => project(&self.camera, &spheres, &mut image),
            }
            each(i, t, &image)?;
        }
        Ok(())
    }

    fn movie_frames(
        &self,
        path: &Path,
        frames: usize,
        times_s: &[f64],
        each: &mut FrameFn<'_>,
    ) -> Result<(), MovieRunError> {
        let mut dec = frames::open(path).map_err(|e| input(e.to_string()))?;
        let mut next = 0usize;
        let mut current: Option<(usize, Array2<u8>)> = None;
        for (i, &t) in times_s.iter().enumerate() {
            let want = ((t * self.camera.fps + 1e-6).floor().max(0.0) as usize).min(frames - 1);
            if current.as_ref().is_none_or(|c| c.0 != want) {
                if want < next {
                    return Err(MovieRunError::Failed(
                        "internal: movie frames asked out of order".into(),
                    ));
                }
                dec.skip(want - next).map_err(|e| input(e.to_string()))?;
                let frame = match dec.next_frame() {
                    Some(Ok(f)) => f,
                    Some(Err(e)) => return Err(input(e.to_string())),
                    None => {
                        return Err(input(format!(
                            "{}: ended before frame {want} (t = {t} s)",
                            path.display()
                        )))
                    }
                };
                next = frame.index + 1;
                let grey = frame
                    .image
                    .mapv(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8);
                current = Some((frame.index, grey));
            }
            if let Some((_, img)) = &current {
                each(i, t, img)?;
            }
        }
        Ok(())
    }
}

fn count_frames(dec: &mut dyn FrameDecoder) -> usize {
    let mut n = 0;
    while let Some(f) = dec.next_frame() {
        if f.is_err() {
            break;
        }
        n += 1;
    }
    n
}

/// Grey level of the tube behind the beads in a projection.
const PROJECTION_BACKGROUND: u8 = 24;

/// Draws `spheres` as an orthographic side projection onto `image` (the camera's grid):
/// farther spheres first, each a disc of grey 90–230 by depth (nearer brighter), darkened
/// towards its rim.
pub fn project(cam: &Camera, spheres: &[Sphere], image: &mut Array2<u8>) {
    let (h, w) = image.dim();
    image.fill(PROJECTION_BACKGROUND);
    let r_tube = cam.inner_radius_m();
    let mut order: Vec<&Sphere> = spheres.iter().collect();
    order.sort_by(|a, b| b.center[1].total_cmp(&a.center[1]));
    for s in order {
        let (axial_mm, transverse_mm) = Camera::world_to_tube(s.center);
        let (cx, cy) = cam.tube_to_image(axial_mm, transverse_mm);
        let r_px = s.radius * 1e3 * cam.px_per_mm;
        if !(cx.is_finite() && cy.is_finite() && r_px > 0.0) {
            continue;
        }
        let near = (0.5 - 0.5 * s.center[1] / r_tube).clamp(0.0, 1.0);
        let peak = 90.0 + 140.0 * near;
        let x0 = (cx - r_px).floor().max(0.0) as usize;
        let y0 = (cy - r_px).floor().max(0.0) as usize;
        let x1 = ((cx + r_px).ceil().max(0.0) as usize).min(w.saturating_sub(1));
        let y1 = ((cy + r_px).ceil().max(0.0) as usize).min(h.saturating_sub(1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                let rho2 = (dx * dx + dy * dy) / (r_px * r_px);
                if rho2 <= 1.0 {
                    let v = peak * (0.55 + 0.45 * (1.0 - rho2).sqrt());
                    image[[y, x]] = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_draws_nearer_spheres_over_farther_ones() {
        let cam = Camera::high_speed();
        let mut img = Array2::zeros((cam.height_px as usize, cam.width_px as usize));
        let s = |y: f64, id: u64| Sphere {
            id,
            center: [0.0, y, 0.05],
            radius: 0.0024,
            velocity: [0.0; 3],
        };
        project(&cam, &[s(-0.008, 0), s(0.008, 1)], &mut img);
        let (cx, cy) = cam.tube_to_image(50.0, 0.0);
        let centre = img[[cy.round() as usize, cx.round() as usize]];
        // The nearer sphere (y = −8 mm) is the brighter one and lies on top.
        let mut far_only = img.clone();
        project(&cam, &[s(0.008, 1)], &mut far_only);
        let far = far_only[[cy.round() as usize, cx.round() as usize]];
        assert!(
            centre > far && far > PROJECTION_BACKGROUND,
            "{centre} {far}"
        );
        assert_eq!(img[[0, 0]], PROJECTION_BACKGROUND);
    }
}
