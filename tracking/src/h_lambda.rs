//! The paper's Fig. 9: bed height H, H/h_if, plug wavelength λ and λ/D against U/U_if, one
//! point per case, ours beside the paper's. `reproduce` calls [`draw_h_lambda`] with one
//! [`CasePoint`] per case it ran and the paper's values of the same cases.

use crate::diagram::{draw_legend, draw_png_atomic};
use plotters::prelude::*;
use std::path::Path;

/// One case's numbers. NaN marks a value not known (e.g. no plugs, so no λ): not drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct CasePoint {
    /// Case name, e.g. `duo150_u0.137`.
    pub label: String,
    /// Superficial velocity over the incipient-fluidization velocity U_if (Table 1).
    pub u_over_uif: f64,
    /// Bed height H (m).
    pub h_m: f64,
    /// H over the bed height at incipient fluidization h_if (Table 1).
    pub h_over_hif: f64,
    /// Plug wavelength λ (m).
    pub lambda_m: f64,
    /// λ over the tube diameter D.
    pub lambda_over_d: f64,
}

/// Points drawn in each panel (a) H, (b) H/h_if, (c) λ, (d) λ/D.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Drawn {
    pub ours: [usize; 4],
    pub paper: [usize; 4],
}

const PANELS: [(&str, &str); 4] = [
    ("(a) bed height", "H (m)"),
    ("(b) bed height / h_if", "H / h_if"),
    ("(c) wavelength", "λ (m)"),
    ("(d) wavelength / D", "λ / D"),
];

fn value(p: &CasePoint, panel: usize) -> f64 {
    match panel {
        0 => p.h_m,
        1 => p.h_over_hif,
        2 => p.lambda_m,
        _ => p.lambda_over_d,
    }
}

fn finite_range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    (lo <= hi).then(|| {
        let pad = 0.08 * (hi - lo).max(0.05 * hi.abs()).max(1e-6);
        (lo - pad, hi + pad)
    })
}

/// Draws the four panels to `out` (PNG, 1200 × 900 px, atomically): ours as filled blue
/// circles labelled by case, the paper's as open red triangles. Returns what was drawn.
pub fn draw_h_lambda(ours: &[CasePoint], paper: &[CasePoint], out: &Path) -> Result<Drawn, String> {
    let all = || ours.iter().chain(paper);
    let Some((x_lo, x_hi)) = finite_range(all().map(|p| p.u_over_uif)) else {
        return Err("no case with a finite U/U_if to draw".into());
    };
    // Room on the right for the labels of the rightmost cases (≈ 100 px of a 520 px panel).
    let x_hi = x_hi + 0.2 * (x_hi - x_lo);
    draw_png_atomic(out, (1200, 900), |root| {
        let e = |x: DrawingAreaErrorKind<_>| format!("{}: {x}", out.display());
        let mut drawn = Drawn::default();
        for (k, area) in root.split_evenly((2, 2)).iter().enumerate() {
            let (y_lo, y_hi) = finite_range(all().map(|p| value(p, k))).unwrap_or((0.0, 1.0));
            let mut chart = ChartBuilder::on(area)
                .caption(PANELS[k].0, ("sans-serif", 17))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("U / U_if")
                .y_desc(PANELS[k].1)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(e)?;
            let pts = |set: &[CasePoint]| -> Vec<(f64, f64, String)> {
                set.iter()
                    .map(|p| (p.u_over_uif, value(p, k), p.label.clone()))
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect()
            };
            let mine = pts(ours);
            let theirs = pts(paper);
            drawn.ours[k] = mine.len();
            drawn.paper[k] = theirs.len();
            chart
                .draw_series(
                    theirs
                        .iter()
                        .map(|p| TriangleMarker::new((p.0, p.1), 8, RED.stroke_width(2))),
                )
                .map_err(e)?
                .label("paper")
                .legend(|(x, y)| TriangleMarker::new((x + 9, y), 7, RED.stroke_width(2)));
            chart
                .draw_series(
                    mine.iter()
                        .map(|p| Circle::new((p.0, p.1), 6, BLUE.filled())),
                )
                .map_err(e)?
                .label("fluidbed")
                .legend(|(x, y)| Circle::new((x + 9, y), 5, BLUE.filled()));
            chart
                .draw_series(
                    // The label starts right of the marker (6 px radius), not under it.
                    mine.iter().map(|p| {
                        EmptyElement::at((p.0, p.1))
                            + Text::new(p.2.clone(), (9, -6), ("sans-serif", 11).into_font())
                    }),
                )
                .map_err(e)?;
            draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13)?;
        }
        Ok(drawn)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(label: &str, u: f64, h: f64, lambda: f64) -> CasePoint {
        CasePoint {
            label: label.into(),
            u_over_uif: u,
            h_m: h,
            h_over_hif: h / 0.075,
            lambda_m: lambda,
            lambda_over_d: lambda / 0.0254,
        }
    }

    #[test]
    fn one_point_per_case_in_every_panel() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("h_lambda.png");
        let ours = [
            case("duo150_u0.137", 1.15, 0.09, 0.05),
            case("duo150_u0.165", 1.39, 0.10, 0.06),
            case("duo150_u0.192", 1.61, 0.11, f64::NAN),
        ];
        let paper = [
            case("c", 1.15, 0.095, 0.055),
            case("c2", 1.39, 0.105, 0.065),
        ];
        let d = draw_h_lambda(&ours, &paper, &out).unwrap();
        assert_eq!(d.ours, [3, 3, 2, 2]);
        assert_eq!(d.paper, [2, 2, 2, 2]);
        let img = image::open(&out).unwrap();
        assert_eq!((img.width(), img.height()), (1200, 900));
        assert!(draw_h_lambda(&[], &[], &out).is_err());
    }
}
