//! Snapshot montages, the look of the paper's snapshot figures: for each input a panel; in a
//! panel, strips cut from frames every `every_s` over `span_s`, side by side in time order.
//!
//! A strip is the tube region of one frame — the whole axial length of the picture (up to
//! `axial_max_mm` when given), the tube's inner width across — turned so that the tube axis
//! is vertical, the inlet at the bottom and transverse +x (world x) to the right; then scaled
//! (area filter) to the montage's strip height. Layout ([`MontageLayout`], all in px):
//!
//! ```text
//! width  = LEFT_PX + n·slot_w + (n − 1)·GAP_PX + RIGHT_PX
//! height = panels · (LABEL_PX + strip_h + AXIS_PX)
//! strip k of panel p: left = LEFT_PX + k·(slot_w + GAP_PX) + (slot_w − w_p)/2,
//!                     top  = p·(LABEL_PX + strip_h + AXIS_PX) + LABEL_PX
//! ```
//!
//! `n` = number of strips (the same in every panel: the time axis is shared, strip k of
//! every panel at `from + k·every_s`), `strip_h` the common strip height, `w_p` the strip
//! width of panel p and `slot_w` the widest. Above each panel its label; left of it the axial
//! position in tube diameters D (from the distributor); below it the time in s from the
//! panel's first strip.

use crate::camera::{Camera, Inlet};
use crate::diagram::register_fonts;
use crate::footage::Footage;
use crate::render::movie::MovieRunError;
use image::{GrayImage, RgbImage};
use ndarray::Array2;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Left margin (px): the axial axis in D.
pub const LEFT_PX: u32 = 64;
/// Right margin (px).
pub const RIGHT_PX: u32 = 14;
/// Band above each panel (px): the panel's label.
pub const LABEL_PX: u32 = 30;
/// Band below each panel (px): the time axis.
pub const AXIS_PX: u32 = 44;
/// Gap between two strips (px).
pub const GAP_PX: u32 = 2;
/// Default height of a strip in the montage (px), when the frames are taller.
pub const DEFAULT_STRIP_HEIGHT_PX: u32 = 720;

/// Which frame rows and columns make a strip, and how it is turned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripGeometry {
    /// Strip height (px): pixels along the axis kept.
    pub rows: usize,
    /// Strip width (px): pixels across the tube kept.
    pub cols: usize,
    /// First pixel across the tube (row for a horizontal tube, column for a vertical one).
    across_lo: usize,
    /// Axial position (mm) of the strip's bottom and top edges.
    pub axial_lo_mm: f64,
    pub axial_hi_mm: f64,
}

impl StripGeometry {
    /// The tube region of `cam`'s pictures, axially up to `axial_max_mm` (mm from the
    /// distributor) when given.
    pub fn new(cam: &Camera, axial_max_mm: Option<f64>) -> Result<Self, String> {
        let (w, h) = (cam.width_px as usize, cam.height_px as usize);
        let (along, across) = if cam.horizontal() { (w, h) } else { (h, w) };
        let half = 0.5 * cam.tube_diameter_mm * cam.px_per_mm;
        let lo = (cam.tube_axis_px - half).ceil().max(0.0) as usize;
        let hi = ((cam.tube_axis_px + half).floor().max(0.0) as usize).min(across - 1);
        if lo > hi {
            return Err("the tube is outside the picture (check tube_axis_px)".into());
        }
        let mut rows = along;
        if let Some(max) = axial_max_mm {
            let keep = ((max - cam.axial_origin_mm) * cam.px_per_mm).floor();
            if keep.is_nan() || keep < 1.0 {
                return Err(format!(
                    "--axial-max-mm {max}: the picture starts at {} mm",
                    cam.axial_origin_mm
                ));
            }
            rows = rows.min(keep as usize);
        }
        Ok(StripGeometry {
            rows,
            cols: hi - lo + 1,
            across_lo: lo,
            axial_lo_mm: cam.axial_origin_mm,
            axial_hi_mm: cam.axial_origin_mm + rows as f64 / cam.px_per_mm,
        })
    }

    /// The strip of `frame` (rows × columns of `cam`): `strip[[r, j]]` is the frame pixel
    /// `a = rows − 1 − r` pixels from the inlet edge and `j` pixels across from the tube's
    /// −x side.
    pub fn cut(&self, cam: &Camera, frame: &Array2<u8>) -> Array2<u8> {
        let (h, w) = frame.dim();
        let across_hi = self.across_lo + self.cols - 1;
        Array2::from_shape_fn((self.rows, self.cols), |(r, j)| {
            let a = self.rows - 1 - r;
            let (y, x) = match cam.inlet {
                Inlet::Left => (across_hi - j, a),
                Inlet::Right => (across_hi - j, w - 1 - a),
                Inlet::Top => (a, self.across_lo + j),
                Inlet::Bottom => (h - 1 - a, self.across_lo + j),
            };
            frame[[y.min(h - 1), x.min(w - 1)]]
        })
    }
}

/// Strip times `from + k·every` for k = 0 … n − 1, n = ⌊span / every⌋.
pub fn strip_times(from_s: f64, every_s: f64, span_s: f64) -> Result<Vec<f64>, String> {
    if !(every_s.is_finite() && every_s > 0.0) {
        return Err(format!("--every {every_s} s: expected a positive time"));
    }
    let n = (span_s / every_s + 1e-9).floor();
    if n.is_nan() || n < 1.0 {
        return Err(format!(
            "--span {span_s} s is shorter than --every {every_s} s: no strip"
        ));
    }
    if n > 2000.0 {
        return Err(format!(
            "{n} strips: choose a larger --every or a shorter --span (at most 2000)"
        ));
    }
    Ok((0..n as usize)
        .map(|k| from_s + k as f64 * every_s)
        .collect())
}

/// Layout of a montage (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct MontageLayout {
    pub panels: usize,
    pub strips: usize,
    /// Common strip height (px).
    pub strip_h: u32,
    /// Strip width of each panel (px).
    pub strip_w: Vec<u32>,
    /// Width of a strip's slot: the widest strip (px).
    pub slot_w: u32,
}

impl MontageLayout {
    /// Image size (width, height) in px.
    pub fn size(&self) -> (u32, u32) {
        let n = self.strips as u32;
        (
            LEFT_PX + n * self.slot_w + n.saturating_sub(1) * GAP_PX + RIGHT_PX,
            self.panels as u32 * self.panel_h(),
        )
    }

    fn panel_h(&self) -> u32 {
        LABEL_PX + self.strip_h + AXIS_PX
    }

    /// Top-left pixel (x, y) of strip `k` of panel `p`.
    pub fn strip_origin(&self, p: usize, k: usize) -> (u32, u32) {
        let x = LEFT_PX + k as u32 * (self.slot_w + GAP_PX) + (self.slot_w - self.strip_w[p]) / 2;
        (x, p as u32 * self.panel_h() + LABEL_PX)
    }
}

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct MontageOptions {
    /// Time between strips (s). Paper: 0.2 s (1–1.5 s for the long trio jams).
    pub every_s: f64,
    /// Time covered by each panel (s). Paper: 14 s.
    pub span_s: f64,
    /// Start of each panel (s); default: the start of each input.
    pub from_s: Option<f64>,
    /// Strip height in the figure (px); default: the first input's frame length, at most
    /// [`DEFAULT_STRIP_HEIGHT_PX`].
    pub strip_height_px: Option<u32>,
    /// Keep the tube up to this axial position (mm from the distributor); default: all of it.
    pub axial_max_mm: Option<f64>,
}

impl Default for MontageOptions {
    fn default() -> Self {
        MontageOptions {
            every_s: 0.2,
            span_s: 14.0,
            from_s: None,
            strip_height_px: None,
            axial_max_mm: None,
        }
    }
}

/// One panel's strips.
struct Panel {
    label: String,
    geometry: StripGeometry,
    tube_diameter_mm: f64,
    strips: Vec<GrayImage>,
}

fn failed(path: &Path, e: impl std::fmt::Display) -> MovieRunError {
    MovieRunError::Failed(format!("{}: {e}", path.display()))
}

/// Draws the montage of `inputs` (label, footage) to `out` (PNG, written atomically).
/// `progress(done, total)` counts strips.
pub fn montage(
    inputs: &[(String, &Footage)],
    opts: &MontageOptions,
    out: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<MontageLayout, MovieRunError> {
    let bad = |m: String| MovieRunError::Input(m);
    if inputs.is_empty() {
        return Err(bad("no input".into()));
    }
    // Check every input before cutting any frame.
    let mut plans = Vec::new();
    for (label, f) in inputs {
        let from = f.window(opts.from_s, opts.span_s)?;
        let times = strip_times(from, opts.every_s, opts.span_s).map_err(bad)?;
        let geometry = StripGeometry::new(f.camera(), opts.axial_max_mm)
            .map_err(|e| bad(format!("{}: {e}", f.path().display())))?;
        plans.push((label.clone(), *f, times, geometry));
    }
    let strip_h = opts
        .strip_height_px
        .unwrap_or((plans[0].3.rows as u32).min(DEFAULT_STRIP_HEIGHT_PX));
    if !(8..=20_000).contains(&strip_h) {
        return Err(bad(format!(
            "--strip-height-px {strip_h}: expected 8 to 20000 px"
        )));
    }
    let total = plans.iter().map(|p| p.2.len() as u64).sum();
    let mut done = 0u64;
    let mut panels = Vec::new();
    for (label, f, times, geometry) in plans {
        let scale = f64::from(strip_h) / geometry.rows as f64;
        let w = ((geometry.cols as f64 * scale).round() as u32).max(1);
        let mut strips = Vec::with_capacity(times.len());
        f.frames_at(&times, &mut |_, _, frame| {
            let s = geometry.cut(f.camera(), frame);
            let (rows, cols) = s.dim();
            let img = GrayImage::from_raw(cols as u32, rows as u32, s.into_raw_vec_and_offset().0)
                .ok_or_else(|| MovieRunError::Failed("internal: strip buffer".into()))?;
            let img = if (cols as u32, rows as u32) == (w, strip_h) {
                img
            } else {
                image::imageops::resize(&img, w, strip_h, image::imageops::FilterType::Triangle)
            };
            strips.push(img);
            done += 1;
            progress(done, total);
            Ok(())
        })?;
        panels.push(Panel {
            label,
            geometry,
            tube_diameter_mm: f.camera().tube_diameter_mm,
            strips,
        });
    }
    let layout = MontageLayout {
        panels: panels.len(),
        strips: panels[0].strips.len(),
        strip_h,
        strip_w: panels
            .iter()
            .map(|p| p.strips.first().map_or(1, |s| s.width()))
            .collect(),
        slot_w: panels
            .iter()
            .filter_map(|p| p.strips.first().map(|s| s.width()))
            .max()
            .unwrap_or(1),
    };
    let (width, height) = layout.size();
    let mut canvas = RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    for (p, panel) in panels.iter().enumerate() {
        for (k, s) in panel.strips.iter().enumerate() {
            let (x0, y0) = layout.strip_origin(p, k);
            for (x, y, px) in s.enumerate_pixels() {
                let v = px.0[0];
                canvas.put_pixel(x0 + x, y0 + y, image::Rgb([v, v, v]));
            }
        }
    }
    draw_axes(&mut canvas, &layout, &panels, opts.every_s).map_err(|e| failed(out, e))?;
    save_png_atomic(&canvas, out)?;
    Ok(layout)
}

/// Writes `img` to `out` as PNG through a temporary file in the same directory.
pub fn save_png_atomic(img: &RgbImage, out: &Path) -> Result<(), MovieRunError> {
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| failed(dir, e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".fluidbed-fig-")
        .suffix(".png")
        .tempfile_in(dir)
        .map_err(|e| failed(dir, e))?;
    crate::truth::world_readable(tmp.as_file()).map_err(|e| failed(out, e))?;
    let encoder = image::codecs::png::PngEncoder::new_with_quality(
        std::io::BufWriter::new(tmp.as_file_mut()),
        image::codecs::png::CompressionType::Best,
        image::codecs::png::FilterType::Adaptive,
    );
    img.write_with_encoder(encoder)
        .map_err(|e| failed(out, e))?;
    tmp.persist(out).map_err(|e| failed(out, e.error))?;
    Ok(())
}

/// A tick step from `{1, 2, 5} × 10^k` giving at least `min_gap_px` between labels.
pub fn tick_step(units_per_px: f64, min_gap_px: f64) -> f64 {
    let raw = units_per_px * min_gap_px;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

fn draw_axes(
    canvas: &mut RgbImage,
    layout: &MontageLayout,
    panels: &[Panel],
    every_s: f64,
) -> Result<(), String> {
    register_fonts();
    let (w, h) = layout.size();
    let root = BitMapBackend::with_buffer(canvas.as_mut(), (w, h)).into_drawing_area();
    let e = |x: DrawingAreaErrorKind<_>| x.to_string();
    let font = |size: u32| ("sans-serif", size).into_font().color(&BLACK);
    let n = layout.strips;
    let pitch = f64::from(layout.slot_w + GAP_PX);
    for (p, panel) in panels.iter().enumerate() {
        let (_, top) = layout.strip_origin(p, 0);
        let (top, bottom) = (top as i32, (top + layout.strip_h) as i32);
        let left = LEFT_PX as i32;
        let right = (LEFT_PX as f64 + n as f64 * pitch - f64::from(GAP_PX)) as i32;
        root.draw_text(
            &panel.label,
            &font(17).pos(Pos::new(HPos::Left, VPos::Center)),
            (left, top - LABEL_PX as i32 / 2),
        )
        .map_err(e)?;
        // Axial axis in D.
        let g = &panel.geometry;
        let d = panel.tube_diameter_mm;
        let (z0, z1) = (g.axial_lo_mm / d, g.axial_hi_mm / d);
        let px_per_d = f64::from(layout.strip_h) / (z1 - z0);
        let step = tick_step(1.0 / px_per_d, 28.0);
        let axis = left - 4;
        root.draw(&PathElement::new(vec![(axis, top), (axis, bottom)], BLACK))
            .map_err(e)?;
        let mut z = (z0 / step).ceil() * step;
        while z <= z1 + 1e-9 {
            let y = bottom - ((z - z0) * px_per_d).round() as i32;
            root.draw(&PathElement::new(vec![(axis - 5, y), (axis, y)], BLACK))
                .map_err(e)?;
            root.draw_text(
                &format!("{}", (z * 100.0).round() / 100.0),
                &font(13).pos(Pos::new(HPos::Right, VPos::Center)),
                (axis - 8, y),
            )
            .map_err(e)?;
            z += step;
        }
        root.draw_text(
            "z/D",
            &font(13).pos(Pos::new(HPos::Right, VPos::Center)),
            (left - 12, top - LABEL_PX as i32 / 2),
        )
        .map_err(e)?;
        // Time axis in s from the panel's first strip (strip centres).
        let axis_y = bottom + 4;
        root.draw(&PathElement::new(
            vec![(left, axis_y), (right, axis_y)],
            BLACK,
        ))
        .map_err(e)?;
        let k_step = (tick_step(every_s / pitch, 44.0) / every_s)
            .round()
            .max(1.0) as usize;
        for k in (0..n).step_by(k_step) {
            let x = (LEFT_PX as f64 + (k as f64 + 0.5) * pitch - 0.5 * f64::from(GAP_PX)).round()
                as i32;
            root.draw(&PathElement::new(vec![(x, axis_y), (x, axis_y + 5)], BLACK))
                .map_err(e)?;
            let t = (k as f64 * every_s * 1000.0).round() / 1000.0;
            root.draw_text(
                &format!("{t}"),
                &font(13).pos(Pos::new(HPos::Center, VPos::Top)),
                (x, axis_y + 7),
            )
            .map_err(e)?;
        }
        root.draw_text(
            "t (s)",
            &font(13).pos(Pos::new(HPos::Right, VPos::Top)),
            (left - 8, axis_y + 7),
        )
        .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_strip_is_the_tube_region_turned_inlet_down() {
        let cam = Camera {
            width_px: 40,
            height_px: 12,
            px_per_mm: 1.0,
            tube_diameter_mm: 6.0,
            tube_axis_px: 5.5,
            ..Camera::high_speed()
        };
        let frame = Array2::from_shape_fn((12, 40), |(y, x)| (y * 40 + x) as u8);
        let g = StripGeometry::new(&cam, None).unwrap();
        assert_eq!((g.rows, g.cols), (40, 6));
        let s = g.cut(&cam, &frame);
        // Bottom-left of the strip: the inlet column, the −x (bottom) tube row.
        assert_eq!(s[[39, 0]], frame[[8, 0]]);
        // Top-right: the far column, the +x (top) tube row.
        assert_eq!(s[[0, 5]], frame[[3, 39]]);
        let g = StripGeometry::new(&cam, Some(20.0)).unwrap();
        assert_eq!(g.rows, 20);
        assert!((g.axial_hi_mm - 20.0).abs() < 1e-12);
    }

    #[test]
    fn strip_times_and_layout_size() {
        let t = strip_times(1.0, 0.2, 14.0).unwrap();
        assert_eq!(t.len(), 70);
        assert!((t[69] - 14.8).abs() < 1e-9);
        assert!(strip_times(0.0, 0.2, 0.1).is_err());
        let l = MontageLayout {
            panels: 2,
            strips: 3,
            strip_h: 100,
            strip_w: vec![20, 10],
            slot_w: 20,
        };
        assert_eq!(
            l.size(),
            (
                LEFT_PX + 3 * 20 + 2 * GAP_PX + RIGHT_PX,
                2 * (LABEL_PX + 100 + AXIS_PX)
            )
        );
        assert_eq!(
            l.strip_origin(1, 2),
            (LEFT_PX + 2 * 22 + 5, LABEL_PX + 100 + AXIS_PX + LABEL_PX)
        );
    }

    #[test]
    fn tick_steps_are_round() {
        assert_eq!(tick_step(0.01, 44.0), 0.5);
        assert_eq!(tick_step(0.2 / 30.0, 44.0), 0.5);
        assert_eq!(tick_step(0.05, 28.0), 2.0);
    }
}
