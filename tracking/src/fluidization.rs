//! The fluidization curve of a slow velocity ramp: bed height H and pressure drop Δp against
//! the superficial velocity U, the incipient-fluidization velocity U_if, and the
//! Richardson–Zaki law U = U_t ε^n of the expanded bed.
//!
//! U_if is found two ways:
//! - **by height** (the paper's, Section II: "determined experimentally by using image
//!   processing"): where the expanded bed's Richardson–Zaki line meets the fixed bed's height,
//!   U_if = U_t ε0^n with ε0 the void fraction at the start of the ramp. The bed has to be
//!   seen to rise first: the onset is the lowest U at which the bed, averaged over a
//!   velocity bin, stands `onset_rise` above its starting height (it lags U_if by the
//!   expansion that takes, ≈ 4 % for a 2 % rise);
//! - **by pressure** (the textbook one): where the fixed-bed branch Δp = a U + b U² (Ergun's
//!   form, fitted to the bins below `fixed_bed_fraction` of the plateau) meets the plateau of
//!   the fluidized bed (the median Δp of the top `plateau_fraction` of the velocity range).
//!
//! Richardson–Zaki: with ε = 1 − V_s / (A H) per bin, ln U = ln U_t + n ln ε fitted by least
//! squares over the bins with U ≥ `rz_min_u_over_uif` × the onset velocity.

use crate::diagram::{draw_legend, draw_png_atomic};
use plotters::prelude::*;
use std::path::Path;

/// One output row of a ramp run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampSample {
    /// Superficial (inlet mean) velocity U (m/s).
    pub velocity_m_s: f64,
    /// Bed height (m).
    pub bed_height_m: f64,
    /// Pressure drop over the bed (Pa).
    pub pressure_drop_pa: f64,
    /// Axial force of the walls on the bed per tube cross-section (Pa), when known: with Δp
    /// it carries the buoyant weight.
    pub walls_pa: Option<f64>,
}

/// Parameters; `Default` documents the values used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidizationParams {
    /// Width of a velocity bin (m/s). Default 0.004.
    pub bin_m_s: f64,
    /// Rise over the starting height that marks fluidization (fraction). Default 0.02: 1.5 mm,
    /// a third of a bead, for the paper's 150-duo bed.
    pub onset_rise: f64,
    /// Bins below this fraction of the plateau Δp form the fixed-bed branch. Default 0.8.
    pub fixed_bed_fraction: f64,
    /// The top fraction of the velocity range whose median Δp is the plateau. Default 0.3.
    pub plateau_fraction: f64,
    /// Richardson–Zaki bins start at this multiple of the onset velocity. Default 1.1.
    pub rz_min_u_over_uif: f64,
    /// Solid volume of the bed V_s (m³).
    pub solid_volume_m3: f64,
    /// Tube cross-section A (m²).
    pub area_m2: f64,
}

impl Default for FluidizationParams {
    fn default() -> Self {
        FluidizationParams {
            bin_m_s: 0.004,
            onset_rise: 0.02,
            fixed_bed_fraction: 0.8,
            plateau_fraction: 0.3,
            rz_min_u_over_uif: 1.1,
            solid_volume_m3: 0.0,
            area_m2: 0.0,
        }
    }
}

/// Means over one velocity bin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Mean U of the bin's samples (m/s).
    pub velocity_m_s: f64,
    pub bed_height_m: f64,
    pub pressure_drop_pa: f64,
    /// Solids fraction φ = V_s / (A H).
    pub solids_fraction: f64,
    /// Mean walls' force per area (Pa); NaN when the samples had none.
    pub walls_pa: f64,
    pub samples: usize,
}

/// Richardson–Zaki fit U = U_t ε^n.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RichardsonZaki {
    pub n: f64,
    /// Extrapolated velocity at ε = 1 (m/s).
    pub u_t_m_s: f64,
    /// Coefficient of determination of the log–log fit.
    pub r_squared: f64,
    /// Bins in the fit.
    pub points: usize,
}

/// What the ramp gave.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidizationCurve {
    pub points: Vec<CurvePoint>,
    /// Bed height at the start of the ramp (m): the mean of the first bin.
    pub start_height_m: f64,
    /// Lowest U at which the bed stood `onset_rise` above its start (m/s); None when it
    /// never rose.
    pub onset_m_s: Option<f64>,
    /// U_if by height: the Richardson–Zaki line at the starting void fraction (m/s); None
    /// without a fit.
    pub u_if_height_m_s: Option<f64>,
    /// U_if where the fixed-bed branch meets the plateau (m/s); None without both.
    pub u_if_pressure_m_s: Option<f64>,
    /// Median Δp of the top of the velocity range (Pa).
    pub plateau_pa: f64,
    /// Median of Δp + the walls' force per area over the same bins (Pa): the bed's whole
    /// support, which should be its buoyant weight; NaN without wall forces.
    pub plateau_with_walls_pa: f64,
    /// Fixed-bed branch Δp = a U + b U²: (a in Pa s/m, b in Pa s²/m²).
    pub fixed_bed_ab: Option<(f64, f64)>,
    pub richardson_zaki: Option<RichardsonZaki>,
}

/// Bins the samples by velocity (samples at U ≤ 0 are dropped) and analyses the curve.
pub fn fluidization_curve(
    samples: &[RampSample],
    p: &FluidizationParams,
) -> Result<FluidizationCurve, String> {
    if !(p.bin_m_s > 0.0 && p.solid_volume_m3 > 0.0 && p.area_m2 > 0.0) {
        return Err("bin width, solid volume and area must be positive".into());
    }
    let points = bin_by_velocity(samples, p);
    if points.len() < 4 {
        return Err(format!(
            "{} velocity bins of {} m/s with samples: expected at least 4 (a ramp run)",
            points.len(),
            p.bin_m_s
        ));
    }
    let start_height_m = points[0].bed_height_m;
    let onset_m_s = points
        .iter()
        .find(|q| q.bed_height_m >= start_height_m * (1.0 + p.onset_rise))
        .map(|q| q.velocity_m_s);
    let u_max = points.last().map_or(0.0, |q| q.velocity_m_s);
    let top: Vec<&CurvePoint> = points
        .iter()
        .filter(|q| q.velocity_m_s >= (1.0 - p.plateau_fraction) * u_max)
        .collect();
    let plateau_pa = median(&mut top.iter().map(|q| q.pressure_drop_pa).collect::<Vec<_>>());
    let mut support: Vec<f64> = top
        .iter()
        .map(|q| q.pressure_drop_pa + q.walls_pa)
        .filter(|v| v.is_finite())
        .collect();
    let plateau_with_walls_pa = median(&mut support);
    let fixed: Vec<&CurvePoint> = points
        .iter()
        .take_while(|q| q.pressure_drop_pa < p.fixed_bed_fraction * plateau_pa)
        .collect();
    let fixed_bed_ab = fit_ergun_form(&fixed);
    let u_if_pressure_m_s = fixed_bed_ab.and_then(|(a, b)| positive_root(b, a, -plateau_pa));
    let richardson_zaki = onset_m_s.and_then(|onset| {
        let pts: Vec<(f64, f64)> = points
            .iter()
            .filter(|q| q.velocity_m_s >= p.rz_min_u_over_uif * onset)
            .filter(|q| q.solids_fraction > 0.0 && q.solids_fraction < 1.0)
            .map(|q| ((1.0 - q.solids_fraction).ln(), q.velocity_m_s.ln()))
            .collect();
        fit_log_log(&pts, 3)
    });
    let eps0 = 1.0 - points[0].solids_fraction;
    let u_if_height_m_s = richardson_zaki.map(|rz| rz.u_t_m_s * eps0.powf(rz.n));
    Ok(FluidizationCurve {
        points,
        start_height_m,
        onset_m_s,
        u_if_height_m_s,
        u_if_pressure_m_s,
        plateau_pa,
        plateau_with_walls_pa,
        fixed_bed_ab,
        richardson_zaki,
    })
}

fn bin_by_velocity(samples: &[RampSample], p: &FluidizationParams) -> Vec<CurvePoint> {
    let mut sums: Vec<[f64; 6]> = Vec::new();
    for s in samples.iter().filter(|s| s.velocity_m_s > 0.0) {
        let b = (s.velocity_m_s / p.bin_m_s) as usize;
        if sums.len() <= b {
            sums.resize(b + 1, [0.0; 6]);
        }
        let acc = &mut sums[b];
        acc[0] += s.velocity_m_s;
        acc[1] += s.bed_height_m;
        acc[2] += s.pressure_drop_pa;
        acc[3] += 1.0;
        if let Some(w) = s.walls_pa {
            acc[4] += w;
            acc[5] += 1.0;
        }
    }
    sums.iter()
        .filter(|a| a[3] > 0.0)
        .map(|a| {
            let h = a[1] / a[3];
            CurvePoint {
                velocity_m_s: a[0] / a[3],
                bed_height_m: h,
                pressure_drop_pa: a[2] / a[3],
                solids_fraction: p.solid_volume_m3 / (p.area_m2 * h),
                walls_pa: if a[5] > 0.0 { a[4] / a[5] } else { f64::NAN },
                samples: a[3] as usize,
            }
        })
        .collect()
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Least squares of Δp = a U + b U² (no constant: Δp = 0 at rest).
fn fit_ergun_form(pts: &[&CurvePoint]) -> Option<(f64, f64)> {
    if pts.len() < 2 {
        return None;
    }
    let (mut s2, mut s3, mut s4, mut sy1, mut sy2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for q in pts {
        let (u, y) = (q.velocity_m_s, q.pressure_drop_pa);
        s2 += u * u;
        s3 += u * u * u;
        s4 += u * u * u * u;
        sy1 += y * u;
        sy2 += y * u * u;
    }
    let det = s2 * s4 - s3 * s3;
    if det.abs() <= 1e-12 * s2 * s4 {
        // Collinear in (U, U²): a line through the origin.
        return Some((sy1 / s2, 0.0));
    }
    Some(((sy1 * s4 - sy2 * s3) / det, (s2 * sy2 - s3 * sy1) / det))
}

/// Positive root of b x² + a x + c = 0 (c < 0), the smaller when both are.
fn positive_root(b: f64, a: f64, c: f64) -> Option<f64> {
    if b.abs() < 1e-12 {
        return (a > 0.0).then(|| -c / a);
    }
    let disc = a * a - 4.0 * b * c;
    if disc < 0.0 {
        return None;
    }
    let r = [
        (-a + disc.sqrt()) / (2.0 * b),
        (-a - disc.sqrt()) / (2.0 * b),
    ];
    r.into_iter().filter(|x| *x > 0.0).min_by(f64::total_cmp)
}

/// Richardson–Zaki law U = U_t ε^n fitted to beds in steady fluidization, one point (U in m/s,
/// mean void fraction ε) per velocity — e.g. the mean bed heights of Table 3's runs of one
/// bed, ε = 1 − V_s / (A H). ln U = ln U_t + n ln ε by least squares; None for fewer than two
/// points or a single ε.
pub fn richardson_zaki_of_steady_beds(points: &[(f64, f64)]) -> Option<RichardsonZaki> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(u, eps)| *u > 0.0 && *eps > 0.0 && *eps < 1.0)
        .map(|(u, eps)| (eps.ln(), u.ln()))
        .collect();
    fit_log_log(&pts, 2)
}

/// The law through points (ln ε, ln U), from at least `min_points`.
fn fit_log_log(pts: &[(f64, f64)], min_points: usize) -> Option<RichardsonZaki> {
    fit_line(pts, min_points).map(|(slope, intercept, r_squared)| RichardsonZaki {
        n: slope,
        u_t_m_s: intercept.exp(),
        r_squared,
        points: pts.len(),
    })
}

/// Least-squares line y = slope x + intercept and its R², from at least `min_points`.
fn fit_line(pts: &[(f64, f64)], min_points: usize) -> Option<(f64, f64, f64)> {
    if pts.len() < min_points.max(2) {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Some((slope, my - slope * mx, r2))
}

/// Draws the curve to `out` (PNG, 1200 × 500 px, atomically): (a) Δp over the buoyant weight
/// per area `buoyant_weight_pa` against U with the fixed-bed fit and the plateau, (b) H over
/// the starting height with the Richardson–Zaki line; dashed verticals at the two U_if and,
/// when given, a red one at the paper's (`reference_u_if_m_s`).
pub fn draw_fluidization(
    c: &FluidizationCurve,
    buoyant_weight_pa: f64,
    reference_u_if_m_s: Option<f64>,
    out: &Path,
) -> Result<(), String> {
    let u_max = c.points.last().map_or(0.2, |q| q.velocity_m_s) * 1.05;
    let w = buoyant_weight_pa;
    let dp: Vec<(f64, f64)> = c
        .points
        .iter()
        .map(|q| (q.velocity_m_s, q.pressure_drop_pa / w))
        .collect();
    let h: Vec<(f64, f64)> = c
        .points
        .iter()
        .map(|q| (q.velocity_m_s, q.bed_height_m / c.start_height_m))
        .collect();
    let top = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(1.2f64, f64::max) * 1.08;
    draw_png_atomic(out, (1200, 500), |root| {
        let e = |x: DrawingAreaErrorKind<_>| format!("{}: {x}", out.display());
        let panels = root.split_evenly((1, 2));
        for (k, area) in panels.iter().enumerate() {
            let (pts, y_desc, caption) = if k == 0 {
                (&dp, "Δp / buoyant weight per area", "(a) pressure drop")
            } else {
                (&h, "H / H at ramp start", "(b) bed height")
            };
            let y_hi = top(pts);
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 17))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..u_max, 0.0..y_hi)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("U (m/s)")
                .y_desc(y_desc)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(e)?;
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, BLUE.filled())))
                .map_err(e)?
                .label("ramp, per velocity bin")
                .legend(|(x, y)| Circle::new((x + 9, y), 3, BLUE.filled()));
            let curve: Vec<(f64, f64)> = if k == 0 {
                let Some((a, b)) = c.fixed_bed_ab else {
                    continue;
                };
                let u_end = c.u_if_pressure_m_s.unwrap_or(u_max).min(u_max);
                let mut v: Vec<(f64, f64)> = (0..=50)
                    .map(|i| u_end * i as f64 / 50.0)
                    .map(|u| (u, (a * u + b * u * u) / w))
                    .collect();
                v.push((u_max, c.plateau_pa / w));
                v
            } else {
                let Some(rz) = c.richardson_zaki else {
                    continue;
                };
                let a = c.start_height_m * c.points[0].solids_fraction;
                let u0 = c.u_if_height_m_s.unwrap_or(0.0);
                (0..=50)
                    .map(|i| u0 + (u_max - u0) * i as f64 / 50.0)
                    .map(|u| {
                        let eps = (u / rz.u_t_m_s).powf(1.0 / rz.n).min(0.999);
                        (u, a / (1.0 - eps) / c.start_height_m)
                    })
                    .collect()
            };
            let label = if k == 0 {
                "Δp = aU + bU², then the plateau".to_string()
            } else {
                let rz = c.richardson_zaki.map_or(f64::NAN, |r| r.n);
                format!("Richardson–Zaki, n = {rz:.2}")
            };
            chart
                .draw_series(LineSeries::new(curve, BLACK.stroke_width(2)))
                .map_err(e)?
                .label(label)
                .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2)));
            let u_if = if k == 0 {
                c.u_if_pressure_m_s
            } else {
                c.u_if_height_m_s
            };
            let lines = [(u_if, BLACK.mix(0.6)), (reference_u_if_m_s, RED.mix(0.8))];
            for (u, colour) in lines.into_iter() {
                let Some(u) = u else { continue };
                chart
                    .draw_series(DashedLineSeries::new(
                        [(u, 0.0), (u, y_hi)],
                        6,
                        4,
                        colour.stroke_width(2),
                    ))
                    .map_err(e)?;
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic ramp: a fixed bed of height h0 (Δp = a U + b U²) up to U_if, then
    /// Δp = W and H from U = U_t ε^n, with a little deterministic noise.
    fn ramp(u_if: f64, n: f64, w: f64, p: &FluidizationParams) -> Vec<RampSample> {
        let h0 = 0.075;
        let eps0 = 1.0 - p.solid_volume_m3 / (p.area_m2 * h0);
        let u_t = u_if / eps0.powf(n);
        let a = 0.6 * w / u_if;
        let b = 0.4 * w / (u_if * u_if);
        (0..2000)
            .map(|i| {
                let u = 0.22 * i as f64 / 2000.0;
                let wiggle = 1.0 + 0.01 * ((i as f64) * 0.7).sin();
                let (h, dp) = if u < u_if {
                    (h0, a * u + b * u * u)
                } else {
                    let eps = (u / u_t).powf(1.0 / n);
                    (p.solid_volume_m3 / (p.area_m2 * (1.0 - eps)), w)
                };
                RampSample {
                    velocity_m_s: u,
                    bed_height_m: h * wiggle,
                    pressure_drop_pa: dp * wiggle,
                    walls_pa: Some(w - dp * wiggle),
                }
            })
            .collect()
    }

    fn params() -> FluidizationParams {
        FluidizationParams {
            solid_volume_m3: 300.0 * std::f64::consts::PI * 0.0048f64.powi(3) / 6.0,
            area_m2: std::f64::consts::PI * 0.0127 * 0.0127,
            ..FluidizationParams::default()
        }
    }

    #[test]
    fn recovers_u_if_and_the_richardson_zaki_exponent() {
        let p = params();
        let c = fluidization_curve(&ramp(0.119, 2.39, 300.0, &p), &p).unwrap();
        // U_if within 5 % either way (the bin is 0.004 m/s); the onset lags it.
        let onset = c.onset_m_s.unwrap();
        assert!(onset > 0.119 && onset < 0.119 * 1.1, "{onset}");
        let by_h = c.u_if_height_m_s.unwrap();
        assert!((by_h / 0.119 - 1.0).abs() < 0.05, "{by_h}");
        let by_p = c.u_if_pressure_m_s.unwrap();
        assert!((by_p / 0.119 - 1.0).abs() < 0.05, "{by_p}");
        // The plateau is W within the 1 % wiggle.
        assert!(
            (c.plateau_pa / 300.0 - 1.0).abs() < 0.01,
            "{}",
            c.plateau_pa
        );
        // n within 5 % of the prescribed 2.39, and a straight log–log line.
        let rz = c.richardson_zaki.unwrap();
        assert!((rz.n / 2.39 - 1.0).abs() < 0.05, "{rz:?}");
        assert!(rz.r_squared > 0.98, "{rz:?}");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("fluidization.png");
        draw_fluidization(&c, 300.0, Some(0.119), &out).unwrap();
        let img = image::open(&out).unwrap();
        assert_eq!((img.width(), img.height()), (1200, 500));
    }

    #[test]
    fn steady_beds_on_a_richardson_zaki_law_give_its_exponent() {
        // Three beds on U = 0.3 ε^2.39 exactly: n and U_t to 1e-9; one bed is no fit.
        let pts: Vec<(f64, f64)> = [0.72, 0.78, 0.84]
            .iter()
            .map(|&eps: &f64| (0.3 * eps.powf(2.39), eps))
            .collect();
        let rz = richardson_zaki_of_steady_beds(&pts).unwrap();
        assert!(
            (rz.n - 2.39).abs() < 1e-9 && (rz.u_t_m_s - 0.3).abs() < 1e-9,
            "{rz:?}"
        );
        assert_eq!(rz.points, 3);
        assert!(richardson_zaki_of_steady_beds(&pts[..1]).is_none());
    }

    #[test]
    fn a_bed_that_never_rises_has_no_height_onset() {
        let p = params();
        let mut s = ramp(0.5, 2.39, 300.0, &p);
        s.truncate(1500);
        let c = fluidization_curve(&s, &p).unwrap();
        assert_eq!(c.onset_m_s, None);
        assert_eq!(c.u_if_height_m_s, None);
        assert!(c.richardson_zaki.is_none());
        assert!(fluidization_curve(&s[..3], &p).is_err());
    }
}
