//! Figures (PNG, plotters' bitmap backend with an embedded DejaVu Sans): the paper's
//! spatio-temporal diagram of 10·log θ — time in s across, axial position in tube diameters
//! from the inlet up, colour bar in dB.

use crate::theta::{theta_db, ThetaRow};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded font as "sans-serif" (once per process).
pub fn register_fonts() {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Draws a `size` (px) PNG figure with `draw` and writes it to `out` atomically (temporary
/// file in the same directory, then rename), readable by all like the other results.
pub fn draw_png_atomic<T>(
    out: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<T, String>,
) -> Result<T, String> {
    register_fonts();
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let fail = |e: &dyn std::fmt::Display| format!("{}: {e}", out.display());
    let tmp = tempfile::Builder::new()
        .prefix(".fluidbed-fig-")
        .suffix(".png")
        .tempfile_in(dir)
        .map_err(|e| fail(&e))?;
    crate::truth::world_readable(tmp.as_file()).map_err(|e| fail(&e))?;
    let result = {
        let root = BitMapBackend::new(tmp.path(), size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let r = draw(&root)?;
        root.present().map_err(|e| fail(&e))?;
        r
    };
    tmp.persist(out).map_err(|e| fail(&e.error))?;
    Ok(result)
}

/// A colour for `x` ∈ [0, 1] on a perceptual blue→green→yellow ramp (viridis-like).
pub fn ramp(x: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let x = x.clamp(0.0, 1.0);
    let k = STOPS.iter().position(|s| s.0 >= x).unwrap_or(4).max(1);
    let (a, b) = (STOPS[k - 1], STOPS[k]);
    let f = (x - a.0) / (b.0 - a.0);
    let c = |i: usize| (a.1[i] + f * (b.1[i] - a.1[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// Axes and colour scale of a θ diagram (shared by `compare` so both panels match).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagramScale {
    pub t0_s: f64,
    pub t1_s: f64,
    pub z0_d: f64,
    pub z1_d: f64,
    pub db_lo: f64,
    pub db_hi: f64,
}

impl DiagramScale {
    /// The range covering `rows` (axial in units of `d_mm`), dB from the 2nd to 98th percentile.
    pub fn covering(rows: &[ThetaRow], d_mm: f64, frame_dt_s: f64) -> Option<Self> {
        if rows.is_empty() {
            return None;
        }
        let t0 = rows.iter().map(|r| r.time_s).fold(f64::MAX, f64::min);
        let t1 = rows.iter().map(|r| r.time_s).fold(f64::MIN, f64::max) + frame_dt_s;
        let z0 = rows.iter().map(|r| r.axial_lo_mm).fold(f64::MAX, f64::min) / d_mm;
        let z1 = rows.iter().map(|r| r.axial_hi_mm).fold(f64::MIN, f64::max) / d_mm;
        let mut db: Vec<f64> = rows.iter().map(|r| theta_db(r.theta_m2_s2)).collect();
        db.sort_by(f64::total_cmp);
        let q = |p: f64| db[((db.len() - 1) as f64 * p).round() as usize];
        let (lo, hi) = (q(0.02), q(0.98));
        Some(DiagramScale {
            t0_s: t0,
            t1_s: t1.max(t0 + frame_dt_s),
            z0_d: z0,
            z1_d: z1.max(z0 + 1e-9),
            db_lo: lo,
            db_hi: if hi > lo { hi } else { lo + 1.0 },
        })
    }
}

/// Draws the spatio-temporal diagram of 10 log θ to `path` (PNG).
pub fn theta_diagram(
    path: &Path,
    rows: &[ThetaRow],
    d_mm: f64,
    frame_dt_s: f64,
    scale: &DiagramScale,
    title: &str,
) -> Result<(), String> {
    register_fonts();
    let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
    draw(&root, rows, d_mm, frame_dt_s, scale, title)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    root.present()
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Draws one diagram with its colour bar into `area` (used for side-by-side figures).
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    rows: &[ThetaRow],
    d_mm: f64,
    frame_dt_s: f64,
    s: &DiagramScale,
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    area.fill(&WHITE).map_err(e)?;
    let (main, bar) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(110));
    let mut chart = ChartBuilder::on(&main)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(s.t0_s..s.t1_s, s.z0_d..s.z1_d)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (s)")
        .y_desc("axial position (D from the inlet)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let span = s.db_hi - s.db_lo;
    chart
        .draw_series(rows.iter().map(|r| {
            let c = ramp((theta_db(r.theta_m2_s2) - s.db_lo) / span);
            Rectangle::new(
                [
                    (r.time_s, r.axial_lo_mm / d_mm),
                    (r.time_s + frame_dt_s, r.axial_hi_mm / d_mm),
                ],
                c.filled(),
            )
        }))
        .map_err(e)?;
    // Colour bar.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(45)
        .y_label_area_size(0)
        .right_y_label_area_size(40)
        .build_cartesian_2d(0.0..1.0, s.db_lo..s.db_hi)
        .map_err(e)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc("10 log θ (dB)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    let n = 100;
    cb.draw_series((0..n).map(|i| {
        let (a, b) = (
            s.db_lo + span * i as f64 / n as f64,
            s.db_lo + span * (i + 1) as f64 / n as f64,
        );
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            ramp((i as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_of_the_expected_size() {
        let rows: Vec<ThetaRow> = (0..50)
            .flat_map(|f| {
                (0..5).map(move |b| ThetaRow {
                    frame: f,
                    time_s: f as f64 * 0.005,
                    bin: b,
                    axial_lo_mm: b as f64 * 50.8,
                    axial_hi_mm: (b + 1) as f64 * 50.8,
                    n: 4,
                    theta_m2_s2: 1e-4 * (1.0 + b as f64),
                })
            })
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("theta.png");
        let s = DiagramScale::covering(&rows, 25.4, 0.005).unwrap();
        theta_diagram(&p, &rows, 25.4, 0.005, &s, "test").unwrap();
        let img = image::open(&p).unwrap();
        assert_eq!((img.width(), img.height()), (1000, 420));
        assert!((s.z1_d - 10.0).abs() < 1e-9 && (s.db_hi - s.db_lo) > 0.0);
    }
}
