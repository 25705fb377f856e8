//! The tracking pipeline: frames → background model → detection (frames in parallel) →
//! linking (in frame order) → velocities → `tracks.csv` rows.

use crate::camera::{Camera, Polarity};
use crate::detect::{BeadModel, DetectParams, Detection, Workspace};
use crate::frames::{Frame, FrameDecoder, FrameError, FrameRange};
use crate::link::{LinkParams, Linker, Spot, Track};
use crate::tracks::{rows, RowSelection, TrackRow};
use crate::velocity::VelocityParams;
use ndarray::Array2;
use rayon::prelude::*;
use std::borrow::Borrow;

/// Everything `track` needs to know.
#[derive(Debug, Clone)]
pub struct TrackerConfig {
    /// Scale, frame rate and orientation of the picture.
    pub camera: Camera,
    /// Bead appearance; `None` decides from the first frames.
    pub polarity: Option<Polarity>,
    pub detect: DetectParams,
    pub link: LinkParams,
    pub velocity: VelocityParams,
    /// Frames to track.
    pub range: FrameRange,
    /// Frames used to estimate the background model (default 8).
    pub calibration_frames: usize,
    /// Frame whose image and detections are kept for a preview.
    pub preview_frame: Option<usize>,
    /// Which rows go into the output (default: every detection).
    pub select: RowSelection,
}

impl TrackerConfig {
    /// Defaults for `camera`: bead diameter in px from its `bead_diameter_mm × px_per_mm`.
    pub fn new(camera: Camera) -> Self {
        let d = camera.bead_diameter_mm * camera.px_per_mm;
        TrackerConfig {
            camera,
            polarity: None,
            detect: DetectParams::new(d),
            link: LinkParams::new(d),
            velocity: VelocityParams::default(),
            range: FrameRange::all(),
            calibration_frames: 8,
            preview_frame: None,
            select: RowSelection::default(),
        }
    }
}

/// Progress reports.
#[derive(Debug)]
pub enum Event<'a> {
    /// Tracking starts; the number of frames when known.
    Start { frames: Option<usize> },
    /// `done` frames processed so far.
    Progress { done: usize },
    /// A frame was skipped (corrupt), or something else the user should know.
    Warning(&'a str),
}

/// One frame kept for the preview.
#[derive(Debug, Clone)]
pub struct PreviewFrame {
    pub frame: usize,
    pub image: Array2<f32>,
    pub detections: Vec<Detection>,
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct TrackerOutput {
    /// `tracks.csv` rows, sorted by frame, particle.
    pub rows: Vec<TrackRow>,
    /// The tracks (index = particle id).
    pub tracks: Vec<Track>,
    /// The background model used (polarity as decided).
    pub model: BeadModel,
    /// Frames tracked.
    pub frames: usize,
    /// Frames skipped as corrupt.
    pub skipped: Vec<usize>,
    /// Detections before linking, summed over frames.
    pub detections: usize,
    pub preview: Option<PreviewFrame>,
}

/// Detects the beads of every frame, frames spread over the rayon pool.
pub fn detect_frames<B: Borrow<Array2<f32>> + Sync>(
    frames: &[B],
    model: &BeadModel,
    params: &DetectParams,
) -> Vec<Vec<Detection>> {
    frames
        .par_iter()
        .map_init(Workspace::default, |ws, f| {
            ws.detect(f.borrow(), model, params)
        })
        .collect()
}

/// Tracks a source of frames (decoded on its own thread, overlapped with detection).
pub fn run(
    decoder: Box<dyn FrameDecoder>,
    cfg: &TrackerConfig,
    on: &mut dyn FnMut(Event),
) -> Result<TrackerOutput, FrameError> {
    let path = decoder.path().to_path_buf();
    let (w, h) = decoder.size();
    if (w.min(h) as f64) < cfg.detect.diameter_px.max(8.0) {
        return Err(FrameError::Input {
            path,
            msg: format!(
                "frames are {w}×{h} px, too small for beads of {:.1} px",
                cfg.detect.diameter_px
            ),
        });
    }
    let stream = crate::frames::stream(decoder, cfg.range, 16);
    on(Event::Start {
        frames: stream.expected(),
    });
    let items = stream.map(|r| r.map(|f: Frame| (f.index, f.image)));
    run_frames(items, cfg, on).ok_or_else(|| FrameError::Input {
        path,
        msg: "no frame in the requested range could be decoded".into(),
    })?
}

/// Tracks frames already in memory, as `(index, image)` pairs in frame order.
pub fn run_in_memory<B: Borrow<Array2<f32>> + Send + Sync>(
    frames: impl IntoIterator<Item = (usize, B)>,
    cfg: &TrackerConfig,
) -> Option<TrackerOutput> {
    let items = frames.into_iter().map(Ok);
    run_frames(items, cfg, &mut |_| {}).and_then(Result::ok)
}

/// The pipeline over any iterator of frames; `None` when it yields no usable frame.
fn run_frames<B: Borrow<Array2<f32>> + Send + Sync>(
    mut items: impl Iterator<Item = Result<(usize, B), FrameError>>,
    cfg: &TrackerConfig,
    on: &mut dyn FnMut(Event),
) -> Option<Result<TrackerOutput, FrameError>> {
    let batch_len = (2 * rayon::current_num_threads())
        .max(cfg.calibration_frames)
        .max(2);
    let mut linker = Linker::new(cfg.link.clone());
    let mut model: Option<BeadModel> = None;
    let (mut done, mut detections) = (0usize, 0usize);
    let mut skipped = Vec::new();
    let mut preview = None;
    let mut batch: Vec<(usize, B)> = Vec::with_capacity(batch_len);
    let mut ended = false;
    while !ended {
        batch.clear();
        while batch.len() < batch_len {
            match items.next() {
                None => {
                    ended = true;
                    break;
                }
                Some(Ok(f)) => batch.push(f),
                Some(Err(e)) if e.is_recoverable() => {
                    if let FrameError::Corrupt { index, .. } = &e {
                        skipped.push(*index);
                    }
                    on(Event::Warning(&format!("{e}; frame skipped")));
                }
                Some(Err(e)) => return Some(Err(e)),
            }
        }
        if batch.is_empty() {
            break;
        }
        if model.is_none() {
            let sample: Vec<&Array2<f32>> = batch
                .iter()
                .take(cfg.calibration_frames.max(1))
                .map(|(_, b)| b.borrow())
                .collect();
            model =
                BeadModel::estimate(&sample, cfg.polarity, cfg.camera.horizontal(), &cfg.detect);
        }
        let m = model.as_ref()?;
        let images: Vec<&Array2<f32>> = batch.iter().map(|(_, b)| b.borrow()).collect();
        let found = detect_frames(&images, m, &cfg.detect);
        for ((index, image), dets) in batch.iter().zip(found) {
            detections += dets.len();
            let pts: Vec<Spot> = dets
                .iter()
                .map(|d| Spot {
                    x: d.x,
                    y: d.y,
                    mass: d.mass,
                    visible: d.match_fraction,
                })
                .collect();
            linker.push(*index, &pts);
            if cfg.preview_frame == Some(*index) {
                preview = Some(PreviewFrame {
                    frame: *index,
                    image: image.borrow().clone(),
                    detections: dets,
                });
            }
        }
        done += batch.len();
        on(Event::Progress { done });
    }
    let model = model?;
    let tracks = linker.finish();
    let rows = rows(&tracks, &cfg.camera, &cfg.velocity, cfg.select);
    Some(Ok(TrackerOutput {
        rows,
        tracks,
        model,
        frames: done,
        skipped,
        detections,
        preview,
    }))
}
