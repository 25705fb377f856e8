//! Replaying footage as a playable movie (the paper's movies at 0.1× real time): every frame
//! of the footage's camera between two times, played at `speed × fps` frames per second, with
//! optional track overlays (a circle of one bead diameter around each tracked bead and its
//! path over the last [`TAIL_FRAMES`] frames, one colour per track) and a time stamp.
//! Colour video through [`crate::movie_writer::ColorVideoWriter`]: H.264 MP4 where the
//! system's codecs allow, Motion-JPEG AVI otherwise.

use crate::diagram::register_fonts;
use crate::footage::Footage;
use crate::render::movie::MovieRunError;
use crate::tracks::TrackRow;
use crate::trajectories::PALETTE;
use ndarray::Array2;
use plotters::prelude::*;
use std::path::Path;

/// Frames of path drawn behind each tracked bead.
pub const TAIL_FRAMES: usize = 20;

/// What to replay.
#[derive(Debug, Clone)]
pub struct ReplayRequest<'a> {
    pub footage: &'a Footage,
    /// First frame time (s); default: the start of the footage.
    pub from_s: Option<f64>,
    /// Last frame time at most (s); default: the end of the footage.
    pub to_s: Option<f64>,
    /// Playback speed over real time (0.1: ten times slower). Output fps = camera fps × speed.
    pub speed: f64,
    /// Tracks to draw over the frames (tracks.csv of this footage: `frame` counts camera
    /// frames from the footage's start).
    pub overlay: Option<&'a [TrackRow]>,
    /// Print `t = … s` and the speed in the top-left corner.
    pub timestamp: bool,
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplaySummary {
    pub frames: u64,
    pub fps: f64,
    pub codec: &'static str,
    pub width_px: u32,
    pub height_px: u32,
}

/// Frame times of `req` (s): `from + i / fps` up to `to`.
pub fn replay_times(req: &ReplayRequest<'_>) -> Result<Vec<f64>, MovieRunError> {
    let f = req.footage;
    let fps = f.camera().fps;
    let from = req.from_s.unwrap_or(f.start_s());
    let to = req.to_s.unwrap_or(f.last_frame_s());
    if to.is_nan() || from.is_nan() || to < from {
        return Err(MovieRunError::Input(format!(
            "--to {to} s is before --from {from} s"
        )));
    }
    f.window(Some(from), (to - from).max(1e-12))?;
    if !(req.speed.is_finite() && req.speed > 0.0 && fps * req.speed >= 0.1) {
        return Err(MovieRunError::Input(format!(
            "--speed {}: expected a positive factor with camera fps × speed ≥ 0.1 Hz (camera: {fps} Hz)",
            req.speed
        )));
    }
    let last = to.min(f.last_frame_s());
    let n = ((last - from) * fps + 1e-6).floor().max(0.0) as usize + 1;
    if n > 10_000_000 {
        return Err(MovieRunError::Input(format!(
            "{n} frames: choose a shorter --from/--to window"
        )));
    }
    Ok((0..n).map(|i| from + i as f64 / fps).collect())
}

/// Writes the replay to `out` (its extension picks the container) through a temporary file
/// in the same directory. `progress(done, total)` counts frames.
#[cfg(feature = "video")]
pub fn replay(
    req: &ReplayRequest<'_>,
    out: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<ReplaySummary, MovieRunError> {
    use crate::movie_writer::{ColorVideoWriter, MovieError};
    let failed =
        |e: &dyn std::fmt::Display| MovieRunError::Failed(format!("{}: {e}", out.display()));
    let times = replay_times(req)?;
    let cam = req.footage.camera().clone();
    // H.264 in yuv420p wants even sizes: pad by a black row or column.
    let (w, h) = (
        cam.width_px + cam.width_px % 2,
        cam.height_px + cam.height_px % 2,
    );
    let fps = cam.fps * req.speed;
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| failed(&e))?;
    let ext = out
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let tmp = tempfile::Builder::new()
        .prefix(".fluidbed-movie-")
        .suffix(&ext)
        .tempfile_in(dir)
        .map_err(|e| failed(&e))?;
    let mut writer = ColorVideoWriter::create(tmp.path(), out, w, h, fps).map_err(|e| match e {
        MovieError::Unsupported(m) => MovieRunError::Input(m),
        e => failed(&e),
    })?;
    let codec = writer.codec();
    let by_frame = req.overlay.map(index_by_frame);
    let t0 = req.footage.start_s();
    let total = times.len() as u64;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    req.footage.frames_at(&times, &mut |i, t, grey| {
        fill_rgb(grey, w, &mut rgb);
        let frame_no = ((t - t0) * cam.fps).round().max(0.0) as usize;
        annotate(
            &mut rgb,
            (w, h),
            &cam,
            by_frame.as_ref().map(|b| (b, req.overlay.unwrap_or(&[]))),
            frame_no,
            req.timestamp.then_some((t, req.speed)),
        )
        .map_err(|e| failed(&e))?;
        writer.write_rgb(&rgb).map_err(|e| failed(&e))?;
        progress(i as u64 + 1, total);
        Ok(())
    })?;
    writer.finish().map_err(|e| failed(&e))?;
    crate::truth::world_readable(tmp.as_file()).map_err(|e| failed(&e))?;
    tmp.persist(out).map_err(|e| failed(&e.error))?;
    Ok(ReplaySummary {
        frames: total,
        fps,
        codec,
        width_px: w,
        height_px: h,
    })
}

/// Without video support there is no movie to write.
#[cfg(not(feature = "video"))]
pub fn replay(
    _req: &ReplayRequest<'_>,
    out: &Path,
    _progress: &mut dyn FnMut(u64, u64),
) -> Result<ReplaySummary, MovieRunError> {
    Err(MovieRunError::Input(format!(
        "{}: this build has no video support (cargo feature `video`)",
        out.display()
    )))
}

fn fill_rgb(grey: &Array2<u8>, w: u32, rgb: &mut [u8]) {
    rgb.fill(0);
    let w = w as usize;
    for ((y, x), &v) in grey.indexed_iter() {
        let k = 3 * (y * w + x);
        rgb[k..k + 3].copy_from_slice(&[v, v, v]);
    }
}

/// Row indices of `rows` by frame.
fn index_by_frame(rows: &[TrackRow]) -> Vec<Vec<usize>> {
    let n = rows.iter().map(|r| r.frame + 1).max().unwrap_or(0);
    let mut by = vec![Vec::new(); n];
    for (i, r) in rows.iter().enumerate() {
        by[r.frame].push(i);
    }
    by
}

type Overlay<'a> = (&'a Vec<Vec<usize>>, &'a [TrackRow]);

fn annotate(
    rgb: &mut [u8],
    size: (u32, u32),
    cam: &crate::camera::Camera,
    overlay: Option<Overlay<'_>>,
    frame_no: usize,
    stamp: Option<(f64, f64)>,
) -> Result<(), String> {
    if overlay.is_none() && stamp.is_none() {
        return Ok(());
    }
    register_fonts();
    let root = BitMapBackend::with_buffer(rgb, size).into_drawing_area();
    let e = |x: DrawingAreaErrorKind<_>| x.to_string();
    if let Some((by_frame, rows)) = overlay {
        let r_px = (0.5 * cam.bead_diameter_mm * cam.px_per_mm).round() as i32;
        let colour = |p: usize| PALETTE[p % PALETTE.len()];
        let lo = frame_no.saturating_sub(TAIL_FRAMES);
        let mut tails: std::collections::BTreeMap<usize, Vec<(i32, i32)>> = Default::default();
        for f in lo..=frame_no {
            for &i in by_frame.get(f).map_or(&[][..], |v| v.as_slice()) {
                let r = &rows[i];
                tails
                    .entry(r.particle)
                    .or_default()
                    .push((r.x.round() as i32, r.y.round() as i32));
            }
        }
        for (p, tail) in &tails {
            root.draw(&PathElement::new(tail.clone(), colour(*p).stroke_width(2)))
                .map_err(e)?;
        }
        for &i in by_frame.get(frame_no).map_or(&[][..], |v| v.as_slice()) {
            let r = &rows[i];
            root.draw(&Circle::new(
                (r.x.round() as i32, r.y.round() as i32),
                r_px,
                colour(r.particle).stroke_width(2),
            ))
            .map_err(e)?;
        }
    }
    if let Some((t, speed)) = stamp {
        let text = format!("t = {t:.3} s   ({speed}× real time)");
        root.draw(&Rectangle::new(
            [(4, 4), (20 + 9 * text.chars().count() as i32, 28)],
            BLACK.mix(0.6).filled(),
        ))
        .map_err(e)?;
        root.draw_text(
            &text,
            &("sans-serif", 16).into_font().color(&WHITE),
            (10, 8),
        )
        .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}
