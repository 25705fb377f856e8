//! Preview image: one frame with its detections (circles of the fitted radius) and the tracks'
//! tails up to that frame, so a user can see what was found.

use crate::link::Track;
use crate::tracker::PreviewFrame;
use plotters::prelude::*;
use std::path::Path;

/// Frames of tail drawn behind each bead.
pub const TAIL_FRAMES: usize = 20;

/// Renders the preview as an RGB image (width × height × 3 bytes).
pub fn render(p: &PreviewFrame, tracks: &[Track]) -> Result<(u32, u32, Vec<u8>), String> {
    let (h, w) = p.image.dim();
    let (lo, hi) = p
        .image
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1e-6);
    let mut buf: Vec<u8> = p
        .image
        .iter()
        .flat_map(|&v| {
            let g = (255.0 * (v - lo) / span).round().clamp(0.0, 255.0) as u8;
            [g, g, g]
        })
        .collect();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| e.to_string();
        for (id, t) in tracks.iter().enumerate() {
            let tail: Vec<(i32, i32)> = t
                .points
                .iter()
                .filter(|q| q.frame <= p.frame && q.frame + TAIL_FRAMES >= p.frame)
                .map(|q| (q.x.round() as i32, q.y.round() as i32))
                .collect();
            if tail.len() >= 2 {
                let colour = Palette99::pick(id).to_rgba();
                root.draw(&PathElement::new(tail, colour.stroke_width(2)))
                    .map_err(err)?;
            }
        }
        for d in &p.detections {
            let c = (d.x.round() as i32, d.y.round() as i32);
            root.draw(&Circle::new(
                c,
                d.radius.round() as i32,
                GREEN.stroke_width(1),
            ))
            .map_err(err)?;
            root.draw(&Circle::new(c, 2, RED.filled())).map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok((w as u32, h as u32, buf))
}

/// Writes the preview PNG atomically.
pub fn write_png(path: &Path, p: &PreviewFrame, tracks: &[Track]) -> Result<(), String> {
    let (w, h, buf) = render(p, tracks)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    let tmp = tempfile::Builder::new()
        .suffix(".png")
        .tempfile_in(dir)
        .map_err(io)?;
    image::save_buffer_with_format(
        tmp.path(),
        &buf,
        w,
        h,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}
