//! Figures (PNG, plotters' bitmap backend with an embedded DejaVu Sans): the paper's
//! spatio-temporal diagram of 10·log θ — time in s across, axial position in tube diameters
//! from the inlet up, colour bar in dB — and the same diagram of the solids fraction φ with
//! the bed height over it (bed waves, `waves.rs`).

use crate::phi_field::PhiField;
use crate::theta::{frame_interval, theta_db, ThetaRow};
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

/// Draws the legend of `chart`'s labelled series at `position`: a black border on a
/// translucent white box, labels in `font_px` sans-serif — the look of every fluidbed plot.
pub fn draw_legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
    font_px: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .label_font(("sans-serif", font_px))
        .draw()
        .map_err(|e| format!("legend: {e}"))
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

/// The axes every spatio-temporal diagram shares: time (s) across, axial position in tube
/// diameters from the inlet up, no grid.
fn time_axial_chart<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    time_s: std::ops::Range<f64>,
    axial_d: std::ops::Range<f64>,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    String,
>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(time_s, axial_d)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (s)")
        .y_desc("axial position (D from the inlet)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    Ok(chart)
}

/// A drawing area in pixels.
type Area<DB> = DrawingArea<DB, plotters::coord::Shift>;

/// Width of a diagram's colour-bar strip (px).
const COLOUR_BAR_PX: u32 = 110;

/// `area` cleared to white and split into the diagram (left) and its colour-bar strip
/// ([`colour_bar`], right).
fn diagram_and_bar<DB: DrawingBackend>(area: &Area<DB>) -> Result<(Area<DB>, Area<DB>), String>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE).map_err(|x| x.to_string())?;
    Ok(area.split_horizontally(area.dim_in_pixel().0.saturating_sub(COLOUR_BAR_PX)))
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
    let (main, bar) = diagram_and_bar(area)?;
    let mut chart = time_axial_chart(&main, title, s.t0_s..s.t1_s, s.z0_d..s.z1_d)?;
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
    colour_bar(&bar, s.db_lo, s.db_hi, "10 log θ (dB)")
}

/// Draws a vertical colour bar of [`ramp`] from `lo` to `hi` labelled `label` into `area` (the
/// right-hand strip of a diagram).
pub fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let mut cb = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(50)
        .margin_right(45)
        .y_label_area_size(0)
        .right_y_label_area_size(40)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    let n = 100;
    let span = hi - lo;
    cb.draw_series((0..n).map(|i| {
        let (a, b) = (
            lo + span * i as f64 / n as f64,
            lo + span * (i + 1) as f64 / n as f64,
        );
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            ramp((i as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(e)?;
    Ok(())
}

/// Draws the spatio-temporal diagram of the solids fraction φ(z, t) to `path` (PNG): time in s
/// across, axial position in tube diameters `pipe_diameter_m` up, colour = φ (0 to its 99.5th
/// percentile, at least 0.1), colour bar, and the bed height `height_m` (one per frame) as a
/// red line.
pub fn phi_diagram(
    path: &Path,
    field: &PhiField,
    height_m: &[f64],
    pipe_diameter_m: f64,
    title: &str,
) -> Result<(), String> {
    register_fonts();
    let root = BitMapBackend::new(path, (1000, 420)).into_drawing_area();
    draw_phi(&root, field, height_m, pipe_diameter_m, title)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    root.present()
        .map_err(|e| format!("{}: {e}", path.display()))
}

fn draw_phi<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    field: &PhiField,
    height_m: &[f64],
    d_m: f64,
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (main, bar) = diagram_and_bar(area)?;
    let t = &field.times_s;
    let dt = frame_interval(t.iter().copied());
    let (t0, t1) = match (t.first(), t.last()) {
        (Some(a), Some(b)) => (*a, *b + dt),
        _ => (0.0, 1.0),
    };
    let z_top = field.z_m.last().map_or(1.0, |z| z + 0.5 * field.bin_m);
    let h_max = height_m.iter().cloned().fold(0.0, f64::max);
    let y1 = if h_max > 0.0 {
        (1.25 * h_max + d_m).min(z_top)
    } else {
        z_top
    } / d_m;
    let y0 = field.origin_m() / d_m;
    let mut sorted = field.phi.clone();
    sorted.sort_by(f64::total_cmp);
    let hi = sorted
        .get(((sorted.len().max(1) - 1) as f64 * 0.995).round() as usize)
        .copied()
        .unwrap_or(0.0)
        .max(0.1);
    let mut chart = time_axial_chart(&main, title, t0..t1.max(t0 + 1e-9), y0..y1.max(y0 + 1e-9))?;
    let half = 0.5 * field.bin_m;
    let bins = field
        .z_m
        .iter()
        .enumerate()
        .filter(|(_, z)| (*z - half) / d_m < y1);
    for (k, &tk) in t.iter().enumerate() {
        let row = field.row(k);
        chart
            .draw_series(bins.clone().map(|(i, z)| {
                Rectangle::new(
                    [(tk, (z - half) / d_m), (tk + dt, (z + half) / d_m)],
                    ramp(row[i] / hi).filled(),
                )
            }))
            .map_err(e)?;
    }
    chart
        .draw_series(LineSeries::new(
            t.iter()
                .zip(height_m)
                .map(|(tk, h)| (tk + 0.5 * dt, h / d_m)),
            RED.stroke_width(2),
        ))
        .map_err(e)?;
    colour_bar(&bar, 0.0, hi, "solids fraction φ")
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

    #[test]
    fn phi_diagram_writes_a_png() {
        let mut f = PhiField::new(0.2, 0.0048);
        let mut h = vec![];
        for k in 0..60 {
            let row: Vec<f64> = f
                .z_m
                .iter()
                .map(|z| if *z < 0.1 { 0.5 } else { 0.0 })
                .collect();
            f.push_row(k as f64 * 0.01, &row);
            h.push(0.1);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("phi.png");
        phi_diagram(&p, &f, &h, 0.0254, "φ").unwrap();
        let img = image::open(&p).unwrap();
        assert_eq!((img.width(), img.height()), (1000, 420));
    }
}
