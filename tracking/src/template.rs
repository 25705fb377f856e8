//! The movie's bead appearance as a template, and the robust template fit that places a bead
//! on it.
//!
//! Under one lighting and an orthographic view every bead of a movie looks the same: the same
//! highlight, limb shading and rim at the same place relative to its centre, up to its
//! reflectivity and the illumination along the tube (a gain and an offset). The template is the
//! per-point median of the well-seen beads of the calibration frames (aligned on their rim
//! fits, then on the template itself), sampled every 0.5 px inside the disc. A bead is then
//! placed by Gauss–Newton on `I(p) ≈ a·T(p − c) + b` over the pixels inside its disc, with
//! robust (Huber, then Tukey) weights: pixels where another bead covers it, or where the bead
//! behind shows through, are outliers and drop out. This is what separates touching beads at
//! different depths whose outlines have little or inverted contrast (a dark limb against a
//! lit bead behind), where an outline fit alone finds several circles.

use ndarray::Array2;

/// Template grid step (px).
const STEP: f64 = 0.5;
/// Pixels fitted: those within the bead radius less this (px), clear of the silhouette's
/// anti-aliased ramp, whose outside part belongs to whatever lies behind.
const EDGE_PX: f64 = 0.8;
/// Gauss–Newton iterations at most, and the first ones with Huber weights.
const ITERATIONS: usize = 12;
const HUBER_ITERATIONS: usize = 3;

/// The appearance of one bead of the movie.
#[derive(Debug, Clone, PartialEq)]
pub struct BeadTemplate {
    /// Samples on a (2 half / STEP + 1)² grid centred on the bead, row-major (y, then x).
    values: Vec<f32>,
    n: usize,
    half_px: f64,
    /// Radius (px) inside which pixels are fitted.
    fit_radius_px: f64,
    /// Contrast of the template (its 95th − 5th percentile), for the residual scale.
    contrast: f32,
}

/// Result of a template fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemplateFit {
    /// Centre (px).
    pub x: f64,
    pub y: f64,
    /// Fraction of the disc's pixels that agree with the template (0–1): about the bead's
    /// visible fraction.
    pub match_fraction: f64,
    /// Gain a of the fit (1 = as bright as the median bead).
    pub gain: f64,
}

/// Reusable buffers of [`BeadTemplate::fit`].
#[derive(Default)]
pub struct FitScratch {
    res: Vec<f32>,
    jac: Vec<[f32; 3]>,
}

/// Bilinear sample of an image; `None` outside it.
fn sample(img: &Array2<f32>, x: f64, y: f64) -> Option<f32> {
    let (h, w) = img.dim();
    if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
        return None;
    }
    let (ix, iy) = ((x as usize).min(w - 2), (y as usize).min(h - 2));
    let (fx, fy) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
    let top = img[[iy, ix]] + fx * (img[[iy, ix + 1]] - img[[iy, ix]]);
    let bot = img[[iy + 1, ix]] + fx * (img[[iy + 1, ix + 1]] - img[[iy + 1, ix]]);
    Some(top + fy * (bot - top))
}

impl BeadTemplate {
    /// The median appearance of the beads centred at `centres[k]` in `frames[k]`; `None` with
    /// fewer than 5 beads.
    pub fn build(
        frames: &[&Array2<f32>],
        centres: &[Vec<(f64, f64)>],
        radius_px: f64,
    ) -> Option<Self> {
        let count: usize = centres.iter().map(Vec::len).sum();
        if count < 5 {
            return None;
        }
        let half_px = radius_px + 1.0;
        let n = (2.0 * half_px / STEP).round() as usize + 1;
        let mut values = vec![0.0f32; n * n];
        let mut column: Vec<f32> = Vec::with_capacity(count);
        for j in 0..n {
            for i in 0..n {
                let (qx, qy) = (i as f64 * STEP - half_px, j as f64 * STEP - half_px);
                if qx.hypot(qy) > radius_px + 0.5 {
                    continue;
                }
                column.clear();
                for (img, cs) in frames.iter().zip(centres) {
                    column.extend(
                        cs.iter()
                            .filter_map(|&(cx, cy)| sample(img, cx + qx, cy + qy)),
                    );
                }
                if column.is_empty() {
                    continue;
                }
                let mid = column.len() / 2;
                values[j * n + i] = *column.select_nth_unstable_by(mid, f32::total_cmp).1;
            }
        }
        let mut inside: Vec<f32> = (0..n * n)
            .filter(|&k| {
                let (i, j) = (k % n, k / n);
                (i as f64 * STEP - half_px).hypot(j as f64 * STEP - half_px) <= radius_px - EDGE_PX
            })
            .map(|k| values[k])
            .collect();
        inside.sort_by(f32::total_cmp);
        let pct = |q: f64| inside[((inside.len() - 1) as f64 * q) as usize];
        let contrast = (pct(0.95) - pct(0.05)).max(1e-3);
        Some(BeadTemplate {
            values,
            n,
            half_px,
            fit_radius_px: radius_px - EDGE_PX,
            contrast,
        })
    }

    /// Fits the template to the bead near `start` in `img`. `noise` is the frames' noise σ
    /// (0–1 grey). Pixels within `front.1` px of a centre in `front.0` (beads in front of
    /// this one) are not fitted and count as unmatched. Fails with `Err(Some(p))` when the fit
    /// leaves the circle of `max_move_px` heading for `p` (a bead there, not at `start`), with
    /// `Err(None)` when it diverges.
    pub fn fit(
        &self,
        img: &Array2<f32>,
        start: (f64, f64),
        noise: f32,
        max_move_px: f64,
        front: (&[(f64, f64)], f64),
        s: &mut FitScratch,
    ) -> Result<TemplateFit, Option<(f64, f64)>> {
        let (front, front_r) = front;
        let front_r2 = front_r * front_r;
        let (h, w) = img.dim();
        let (mut cx, mut cy) = start;
        let (mut a, mut b) = (1.0f64, 0.0f64);
        let r = self.fit_radius_px;
        let ri = r.ceil() as i64;
        let mut inliers = 0usize;
        let mut disc = 0usize;
        for it in 0..=ITERATIONS {
            // Residual scale: noise plus a small relative mismatch of the median shape.
            let sigma = 2.0 * noise + 0.03 * (a.abs() as f32) * self.contrast;
            s.res.clear();
            s.jac.clear();
            disc = 0;
            let (x0, y0) = (cx.round() as i64, cy.round() as i64);
            // The Huber passes only bring the fit near: every other pixel (a checkerboard)
            // does that at half the cost; the Tukey passes, and the match, use them all.
            let sparse = it < HUBER_ITERATIONS;
            // Template coordinates u = (px − cx + half) / STEP: with STEP = ½ px, u = 2 px +
            // u0, so the bilinear weights are the same for every pixel of the fit (no clamp:
            // the fit disc lies 1.8 px inside the template).
            let (u0, v0) = ((self.half_px - cx) / STEP, (self.half_px - cy) / STEP);
            let (iu0, iv0) = (u0.floor(), v0.floor());
            let (fu, fv) = ((u0 - iu0) as f32, (v0 - iv0) as f32);
            let (iu0, iv0) = (iu0 as i64, iv0 as i64);
            let n = self.n as i64;
            let (ga, gb) = (a as f32, b as f32);
            for py in y0 - ri..=y0 + ri {
                let qy = py as f64 - cy;
                let span2 = r * r - qy * qy;
                if span2 < 0.0 {
                    continue;
                }
                // The disc's pixels on this row: |px − cx| ≤ √(r² − qy²).
                let half_w = span2.sqrt();
                let lo = ((cx - half_w).ceil() as i64).max(x0 - ri);
                let hi = ((cx + half_w).floor() as i64).min(x0 + ri);
                if hi < lo {
                    continue;
                }
                let inside_row = py >= 0 && py < h as i64;
                let row_v = 2 * py + iv0;
                for px in lo..=hi {
                    if sparse && (px + py) & 1 == 1 {
                        continue;
                    }
                    disc += 1;
                    if !inside_row || px < 0 || px >= w as i64 {
                        continue;
                    }
                    let (fx, fy) = (px as f64, py as f64);
                    if !front.is_empty()
                        && front.iter().any(|&(ox, oy)| {
                            (fx - ox) * (fx - ox) + (fy - oy) * (fy - oy) < front_r2
                        })
                    {
                        continue;
                    }
                    let o = (row_v * n + 2 * px + iu0) as usize;
                    let vals = &self.values;
                    let (ta, tb, tc, td) =
                        (vals[o], vals[o + 1], vals[o + self.n], vals[o + self.n + 1]);
                    let t = (1.0 - fv) * (ta + fu * (tb - ta)) + fv * (tc + fu * (td - tc));
                    let tx = ((1.0 - fv) * (tb - ta) + fv * (td - tc)) / STEP as f32;
                    let ty = ((tc - ta) + fu * ((td - tc) - (tb - ta))) / STEP as f32;
                    s.res.push(img[[py as usize, px as usize]] - (ga * t + gb));
                    s.jac.push([-ga * tx, -ga * ty, t]);
                }
            }
            if s.res.len() < 20 {
                return Err(None);
            }
            let tukey = it >= HUBER_ITERATIONS;
            let c = if tukey { 4.685 * sigma } else { 1.345 * sigma };
            let mut m = [[0.0f64; 4]; 4];
            let mut g = [0.0f64; 4];
            inliers = 0;
            for (res, j) in s.res.iter().zip(&s.jac) {
                let e = res.abs();
                if e <= 3.0 * sigma {
                    inliers += 1;
                }
                let wgt = if tukey {
                    if e >= c {
                        0.0
                    } else {
                        let q = 1.0 - (e / c) * (e / c);
                        q * q
                    }
                } else if e <= c {
                    1.0
                } else {
                    c / e
                };
                if wgt == 0.0 {
                    continue;
                }
                let wgt = f64::from(wgt);
                // The normal matrix is symmetric: its upper triangle, mirrored below. The
                // offset's Jacobian entry is 1, so its row is the weighted sums alone.
                let jf = [f64::from(j[0]), f64::from(j[1]), f64::from(j[2])];
                let wr = wgt * f64::from(*res);
                for p in 0..3 {
                    g[p] += wr * jf[p];
                    let wj = wgt * jf[p];
                    for q in p..3 {
                        m[p][q] += wj * jf[q];
                    }
                    m[p][3] += wj;
                }
                g[3] += wr;
                m[3][3] += wgt;
            }
            (m[1][0], m[2][0], m[3][0]) = (m[0][1], m[0][2], m[0][3]);
            (m[2][1], m[3][1], m[3][2]) = (m[1][2], m[1][3], m[2][3]);
            if it == ITERATIONS {
                break;
            }
            let d = solve4(m, g).ok_or(None)?;
            cx += d[0];
            cy += d[1];
            a += d[2];
            b += d[3];
            if !(cx.is_finite() && cy.is_finite() && a > 0.2 && a < 5.0) {
                return Err(None);
            }
            if (cx - start.0).hypot(cy - start.1) > max_move_px {
                return Err(Some((cx, cy)));
            }
            if tukey && d[0].hypot(d[1]) < 0.003 {
                break;
            }
        }
        Ok(TemplateFit {
            x: cx,
            y: cy,
            match_fraction: inliers as f64 / disc.max(1) as f64,
            gain: a,
        })
    }
}

/// Solves a 4×4 symmetric positive system by Gaussian elimination with partial pivoting;
/// `None` when singular.
fn solve4(mut m: [[f64; 4]; 4], mut g: [f64; 4]) -> Option<[f64; 4]> {
    for col in 0..4 {
        let piv = (col..4).max_by(|&p, &q| m[p][col].abs().total_cmp(&m[q][col].abs()))?;
        if m[piv][col].abs() < 1e-12 {
            return None;
        }
        m.swap(col, piv);
        g.swap(col, piv);
        let pivot_row = m[col];
        for row in col + 1..4 {
            let f = m[row][col] / pivot_row[col];
            for (v, p) in m[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *v -= f * p;
            }
            g[row] -= f * g[col];
        }
    }
    let mut x = [0.0; 4];
    for row in (0..4).rev() {
        let s: f64 = (row + 1..4).map(|k| m[row][k] * x[k]).sum();
        x[row] = (g[row] - s) / m[row][row];
    }
    Some(x)
}
