//! Centroid trajectories of chosen elements (the paper's trajectory figures): from a run (the
//! centroid of each element's spheres in `spheres.csv`) or from `tracks.csv` (each track is
//! one "element"), drawn as one polyline per element, one colour each — axial position
//! against transverse position (`Side`) or against time (`Time`), lengths in tube diameters D.

use crate::diagram::{draw_legend, draw_png_atomic};
use crate::spheres::{SpheresError, SpheresReader};
use crate::tracks::TrackRow;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// One point of a path: time (s), axial position (mm from the distributor), transverse
/// position (mm from the axis, world x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub time_s: f64,
    pub axial_mm: f64,
    pub transverse_mm: f64,
}

/// Paths by element (or track) id, points in time order.
pub type Paths = BTreeMap<u64, Vec<PathPoint>>;

/// Element centroids (mean of the element's sphere centres) at every output time of a run.
pub fn paths_from_spheres(spheres_csv: &Path) -> Result<Paths, SpheresError> {
    let mut reader = SpheresReader::open(spheres_csv)?;
    let mut paths = Paths::new();
    while let Some(snap) = reader.next_snapshot()? {
        let mut sums: BTreeMap<u64, ([f64; 3], usize)> = BTreeMap::new();
        for s in &snap.spheres {
            let e = sums.entry(s.element).or_insert(([0.0; 3], 0));
            for k in 0..3 {
                e.0[k] += s.position[k];
            }
            e.1 += 1;
        }
        for (id, (p, n)) in sums {
            let n = n as f64;
            paths.entry(id).or_default().push(PathPoint {
                time_s: snap.time_s,
                axial_mm: 1e3 * p[2] / n,
                transverse_mm: 1e3 * p[0] / n,
            });
        }
    }
    Ok(paths)
}

/// Track paths from `tracks.csv` rows (id = `particle`).
pub fn paths_from_tracks(rows: &[TrackRow]) -> Paths {
    let mut paths = Paths::new();
    for r in rows {
        paths.entry(r.particle as u64).or_default().push(PathPoint {
            time_s: r.time_s,
            axial_mm: r.axial_mm,
            transverse_mm: r.transverse_mm,
        });
    }
    for p in paths.values_mut() {
        p.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    }
    paths
}

/// Which elements to draw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Selection {
    /// This many, spread evenly over the ids present in the window.
    Count(usize),
    /// These ids.
    Ids(Vec<u64>),
}

/// Time range covered by `paths` (s): first and last time of any point.
pub fn time_range(paths: &Paths) -> Option<(f64, f64)> {
    let ts = paths.values().flatten().map(|p| p.time_s);
    let lo = ts.clone().fold(f64::INFINITY, f64::min);
    let hi = ts.fold(f64::NEG_INFINITY, f64::max);
    (lo <= hi).then_some((lo, hi))
}

/// The chosen paths, cut to `[from, from + span]` (s); `from` defaults to the first time and
/// `span` to the rest of the input. Errors (bad input): no data, a window outside the input or
/// longer than it, unknown ids (named, with the ids there are).
pub fn choose(
    paths: &Paths,
    selection: &Selection,
    from_s: Option<f64>,
    span_s: Option<f64>,
) -> Result<Vec<(u64, Vec<PathPoint>)>, String> {
    let Some((t0, t1)) = time_range(paths) else {
        return Err("no positions in the input".into());
    };
    let eps = 1e-9 * (1.0 + t1.abs());
    let from = from_s.unwrap_or(t0);
    if !(from.is_finite() && from >= t0 - eps && from <= t1 + eps) {
        return Err(format!(
            "--from {from} s lies outside the input's times {t0} s to {t1} s"
        ));
    }
    let span = span_s.unwrap_or(t1 - from);
    if !(span.is_finite() && span >= 0.0) {
        return Err(format!("--span {span} s: expected a time ≥ 0"));
    }
    if from + span > t1 + eps {
        return Err(format!(
            "--span {span} s from {from} s is longer than the input, which covers {t0} s to {t1} s; choose --span ≤ {} s",
            t1 - from
        ));
    }
    let to = from + span + eps;
    let window = |p: &[PathPoint]| -> Vec<PathPoint> {
        p.iter()
            .filter(|q| q.time_s >= from - eps && q.time_s <= to)
            .copied()
            .collect()
    };
    let present: Vec<u64> = paths
        .iter()
        .filter(|(_, p)| !window(p).is_empty())
        .map(|(id, _)| *id)
        .collect();
    let ids: Vec<u64> = match selection {
        Selection::Count(0) => return Err("--elements 0: expected at least 1".into()),
        Selection::Count(n) => {
            if *n > present.len() {
                return Err(format!(
                    "--elements {n}: the input has only {} elements in the window",
                    present.len()
                ));
            }
            if *n == 1 {
                vec![present[0]]
            } else {
                (0..*n)
                    .map(|i| present[(i * (present.len() - 1) + (n - 1) / 2) / (n - 1)])
                    .collect()
            }
        }
        Selection::Ids(ids) => {
            let unknown: Vec<String> = ids
                .iter()
                .filter(|id| !present.contains(id))
                .map(|id| id.to_string())
                .collect();
            if !unknown.is_empty() {
                let known = match (present.first(), present.last()) {
                    (Some(a), Some(b)) => format!("{} ids from {a} to {b}", present.len()),
                    _ => "none".into(),
                };
                return Err(format!(
                    "--ids: unknown element id(s) {} in the window (the input has {known})",
                    unknown.join(", ")
                ));
            }
            ids.clone()
        }
    };
    Ok(ids
        .into_iter()
        .filter_map(|id| paths.get(&id).map(|p| (id, window(p))))
        .collect())
}

/// Axes of a trajectory figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Axial position (D) up, transverse position (D) across: the tube seen from the camera.
    Side,
    /// Axial position (D) up, time (s) across.
    Time,
}

/// Ten distinct colours (matplotlib's "tab10"), reused in order.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Draws `paths` to `out` (PNG, atomically): one polyline per path, colour `PALETTE[i % 10]`.
/// Returns the number of polylines drawn.
pub fn draw_trajectories(
    paths: &[(u64, Vec<PathPoint>)],
    view: View,
    tube_diameter_mm: f64,
    title: &str,
    out: &Path,
) -> Result<usize, String> {
    let d = tube_diameter_mm;
    let pts = || paths.iter().flat_map(|(_, p)| p.iter());
    let z_lo = pts().map(|p| p.axial_mm / d).fold(f64::INFINITY, f64::min);
    let z_hi = pts()
        .map(|p| p.axial_mm / d)
        .fold(f64::NEG_INFINITY, f64::max);
    if z_lo.is_nan() || z_hi.is_nan() || z_lo > z_hi {
        return Err("no positions to draw".into());
    }
    let pad = 0.05 * (z_hi - z_lo).max(0.5);
    let (z_lo, z_hi) = (z_lo - pad, z_hi + pad);
    let (t_lo, t_hi) = (
        pts().map(|p| p.time_s).fold(f64::INFINITY, f64::min),
        pts().map(|p| p.time_s).fold(f64::NEG_INFINITY, f64::max),
    );
    let size = match view {
        View::Side => (560, 900),
        View::Time => (1100, 600),
    };
    draw_png_atomic(out, size, |root| {
        let e = |x: DrawingAreaErrorKind<_>| format!("{}: {x}", out.display());
        let mut drawn = 0;
        let (x_lo, x_hi, x_desc) = match view {
            View::Side => (-0.5, 0.5, "transverse position x/D"),
            View::Time => (t_lo, t_hi.max(t_lo + 1e-6), "time (s)"),
        };
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .margin_right(if view == View::Time { 150 } else { 12 })
            .x_label_area_size(42)
            .y_label_area_size(55)
            .build_cartesian_2d(x_lo..x_hi, z_lo..z_hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("axial position z/D (from the distributor)")
            .label_style(("sans-serif", 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        for (i, (id, p)) in paths.iter().enumerate() {
            let c = PALETTE[i % PALETTE.len()];
            let line: Vec<(f64, f64)> = p
                .iter()
                .map(|q| match view {
                    View::Side => (q.transverse_mm / d, q.axial_mm / d),
                    View::Time => (q.time_s, q.axial_mm / d),
                })
                .collect();
            let last = line.last().copied();
            chart
                .draw_series(LineSeries::new(line, c.stroke_width(2)))
                .map_err(e)?
                .label(format!("{id}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                });
            if let Some(l) = last {
                chart
                    .draw_series(std::iter::once(Circle::new(l, 4, c.filled())))
                    .map_err(e)?;
            }
            drawn += 1;
        }
        if paths.len() <= 20 {
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
        }
        Ok(drawn)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paths() -> Paths {
        (0..10u64)
            .map(|id| {
                let p = (0..=20)
                    .map(|k| PathPoint {
                        time_s: k as f64 * 0.1,
                        axial_mm: 10.0 * id as f64 + k as f64,
                        transverse_mm: (k as f64).sin(),
                    })
                    .collect();
                (id, p)
            })
            .collect()
    }

    #[test]
    fn chooses_spread_counts_known_ids_and_checks_the_window() {
        let p = paths();
        let c = choose(&p, &Selection::Count(3), None, None).unwrap();
        assert_eq!(c.iter().map(|x| x.0).collect::<Vec<_>>(), vec![0, 5, 9]);
        let c = choose(&p, &Selection::Ids(vec![2, 7]), Some(0.5), Some(1.0)).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].1.len(), 11);
        let e = choose(&p, &Selection::Ids(vec![2, 42]), None, None).unwrap_err();
        assert!(e.contains("42") && e.contains("0 to 9"), "{e}");
        let e = choose(&p, &Selection::Count(2), None, Some(3.0)).unwrap_err();
        assert!(e.contains("longer than the input"), "{e}");
    }

    #[test]
    fn draws_one_polyline_per_path() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("t.png");
        let c = choose(&paths(), &Selection::Count(4), None, None).unwrap();
        assert_eq!(
            draw_trajectories(&c, View::Side, 25.4, "t", &out).unwrap(),
            4
        );
        assert_eq!(image::open(&out).unwrap().width(), 560);
        assert_eq!(
            draw_trajectories(&c, View::Time, 25.4, "t", &out).unwrap(),
            4
        );
    }
}
