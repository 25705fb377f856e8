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

use crate::order_key::{from_total_order_key, total_order_key};
use ndarray::Array2;
use rayon::prelude::*;

/// Template grid step (px).
const STEP: f64 = 0.5;
/// Pixels fitted: those within the bead radius less this (px), clear of the silhouette's
/// anti-aliased ramp, whose outside part belongs to whatever lies behind.
const EDGE_PX: f64 = 0.8;
/// Beads sampled together when the template is built (their keys of one point fill a cache line).
const BUILD_BLOCK: usize = 16;
/// Gauss–Newton iterations at most.
const ITERATIONS: usize = 12;

/// The passes of a template fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSchedule {
    /// Passes with Huber weights on a checkerboard of the disc's pixels, which only bring the
    /// fit near, before the Tukey passes on all of them.
    pub huber_passes: usize,
    /// A Tukey pass moving the centre less than this (px) ends the fit.
    pub converged_px: f64,
}

impl Default for FitSchedule {
    /// Three Huber passes, converged at 0.05 px: what backlit silhouettes need. The tracker's
    /// error is its bias (≈ 0.08 px on the benchmark scene then), not the last steps of the
    /// fit: 0.05 px needed a fifth fewer passes than 0.01 px with the same recall and
    /// precision, RMS 0.098 against 0.097 px on the benchmark, and every test movie's RMS
    /// within 0.003 px but the dark synthetic movie's occluded beads' (0.174 against 0.152 px,
    /// 212 beads).
    fn default() -> Self {
        FitSchedule {
            huber_passes: 3,
            converged_px: 0.05,
        }
    }
}

impl FitSchedule {
    /// Lit beads: brought near in two Huber passes (−4 to −8 % of the detection's time, the
    /// bright test movies' recall and RMS within one bead and 0.001 px; with two, a dark front
    /// bead of a nearly coincident pair stopped 1.15 px off and the rendered dark test run
    /// lost 9 beads, so silhouettes keep three).
    pub fn lit() -> Self {
        FitSchedule {
            huber_passes: 2,
            ..FitSchedule::default()
        }
    }
}

/// The appearance of one bead of the movie.
#[derive(Debug, Clone, PartialEq)]
pub struct BeadTemplate {
    /// Samples on an n × n grid (n = 2 half / STEP + 1) centred on the bead, split by column
    /// parity: `phases[p][v · half_n + i]` = sample (row v, column 2i + p), half_n = ⌈n / 2⌉,
    /// so the four bilinear neighbours of a row of pixels (template step ½ px) are four
    /// contiguous runs.
    phases: [Vec<f32>; 2],
    half_n: usize,
    /// The same samples split by column mod 4: `quarters[p][v · quarter_n + i]` = sample
    /// (row v, column 4i + p), quarter_n = ⌈n / 4⌉, so the neighbours of every other pixel of
    /// a row (the checkerboard passes) are contiguous runs too.
    quarters: [Vec<f32>; 4],
    quarter_n: usize,
    half_px: f64,
    /// Radius (px) inside which pixels are fitted.
    fit_radius_px: f64,
    /// Contrast of the template (its 95th − 5th percentile), for the residual scale.
    contrast: f32,
    /// How its fits pass over the disc (the bead model sets it per polarity).
    pub schedule: FitSchedule,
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

/// What bounds a template fit.
#[derive(Debug, Clone, Copy)]
pub struct FitLimits<'a> {
    /// Farthest the centre may move from the start (px).
    pub max_move_px: f64,
    /// Centres of beads in front of this one, and the radius (px) they hide around them.
    pub front: &'a [(f64, f64)],
    pub front_r_px: f64,
    /// Centres of beads already placed: a fit that comes within `claimed_r_px` of one once
    /// its robust passes begin is placing that bead again and stops.
    pub claimed: &'a [(f64, f64)],
    pub claimed_r_px: f64,
}

impl FitLimits<'_> {
    /// A free fit: moving at most `max_move_px`, nothing in front, nothing placed.
    pub fn moving(max_move_px: f64) -> Self {
        FitLimits {
            max_move_px,
            front: &[],
            front_r_px: 0.0,
            claimed: &[],
            claimed_r_px: 0.0,
        }
    }
}

/// Why a template fit failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FitError {
    /// Too few pixels, a singular system, a gain out of range or a non-finite centre.
    Diverged,
    /// The centre left the circle of `max_move_px`, heading for this point (a bead there,
    /// not at the start).
    Heading(f64, f64),
    /// The gain turned negative: the pixels look like the bead's negative, a gap between
    /// beads (NaN gains are [`FitError::Diverged`]).
    Inverted,
    /// The fit reached a bead already placed ([`FitLimits::claimed`]).
    Claimed,
}

/// Pixels of a disc row handled together: fixed-size lane arrays the compiler vectorizes
/// (one AVX-512 register of f32; a disc row of a 34 px bead is three chunks, every other
/// pixel of it two).
const LANES: usize = 16;

/// Weighted sums of the Gauss–Newton normal equations of the fit in (cx, cy, a, b), per lane:
/// the Jacobian's first three entries vary per pixel, the offset's is 1. Lanes hold f32 (a
/// few hundred terms each), reduced in f64.
#[derive(Default)]
struct LaneSums {
    /// Σ w j_p j_q, p ≤ q < 3.
    jj: [[f32; LANES]; 6],
    /// Σ w j_p.
    j: [[f32; LANES]; 3],
    /// Σ w r j_p.
    rj: [[f32; LANES]; 3],
    /// Σ w r, Σ w.
    r: [f32; LANES],
    w: [f32; LANES],
    /// Pixels fitted, and those within the inlier bound.
    fitted: [f32; LANES],
    inliers: [f32; LANES],
}

/// One chunk of up to [`LANES`] pixels of a disc row, laid out for [`LaneSums::add`].
struct Chunk {
    img: [f32; LANES],
    /// Bilinear neighbours in the template: (u, v), (u + 1, v), (u, v + 1), (u + 1, v + 1).
    ta: [f32; LANES],
    tb: [f32; LANES],
    tc: [f32; LANES],
    td: [f32; LANES],
    /// 1 for the pixels fitted, 0 for the lanes past the row's end, hidden or off the
    /// checkerboard.
    on: [f32; LANES],
}

/// The per-iteration constants of [`LaneSums::add`].
struct Pass {
    /// Bilinear weights, the same for every pixel.
    fu: f32,
    fv: f32,
    gain: f32,
    offset: f32,
    /// Robust weight's threshold c, the inlier bound, and Tukey (else Huber).
    c: f32,
    inlier_bound: f32,
    tukey: bool,
}

impl LaneSums {
    /// One chunk's terms; `TUKEY` is the pass's weight (else Huber), a constant so that each
    /// pass's loop computes only its own weight.
    #[inline(always)]
    fn add<const TUKEY: bool>(&mut self, k: &Chunk, p: &Pass) {
        let inv_step = (1.0 / STEP) as f32;
        for l in 0..LANES {
            let (ta, tb, tc, td) = (k.ta[l], k.tb[l], k.tc[l], k.td[l]);
            let t = (1.0 - p.fv) * (ta + p.fu * (tb - ta)) + p.fv * (tc + p.fu * (td - tc));
            let tx = ((1.0 - p.fv) * (tb - ta) + p.fv * (td - tc)) * inv_step;
            let ty = ((tc - ta) + p.fu * ((td - tc) - (tb - ta))) * inv_step;
            let res = k.img[l] - (p.gain * t + p.offset);
            let e = res.abs();
            let on = k.on[l];
            let wgt = if TUKEY {
                let q = 1.0 - (e / p.c) * (e / p.c);
                if e < p.c {
                    q * q
                } else {
                    0.0
                }
            } else if e <= p.c {
                1.0
            } else {
                p.c / e
            };
            let wgt = wgt * on;
            let inlier = if e <= p.inlier_bound { on } else { 0.0 };
            let j = [-p.gain * tx, -p.gain * ty, t];
            let wj = [wgt * j[0], wgt * j[1], wgt * j[2]];
            let wr = wgt * res;
            self.jj[0][l] += wj[0] * j[0];
            self.jj[1][l] += wj[0] * j[1];
            self.jj[2][l] += wj[0] * j[2];
            self.jj[3][l] += wj[1] * j[1];
            self.jj[4][l] += wj[1] * j[2];
            self.jj[5][l] += wj[2] * j[2];
            for q in 0..3 {
                self.j[q][l] += wj[q];
                self.rj[q][l] += wr * j[q];
            }
            self.r[l] += wr;
            self.w[l] += wgt;
            self.fitted[l] += on;
            self.inliers[l] += inlier;
        }
    }

    /// Pixels fitted and inliers.
    fn counts(&self) -> (usize, usize) {
        let sum = |x: &[f32; LANES]| x.iter().map(|&v| v as usize).sum();
        (sum(&self.fitted), sum(&self.inliers))
    }

    /// The 4×4 normal matrix (upper triangle) and right-hand side.
    fn into_system(self) -> ([[f64; 4]; 4], [f64; 4]) {
        let sum = |x: &[f32; LANES]| x.iter().map(|&v| f64::from(v)).sum::<f64>();
        let jj = self.jj.each_ref().map(sum);
        let j = self.j.each_ref().map(sum);
        let m = [
            [jj[0], jj[1], jj[2], j[0]],
            [0.0, jj[3], jj[4], j[1]],
            [0.0, 0.0, jj[5], j[2]],
            [0.0, 0.0, 0.0, sum(&self.w)],
        ];
        let rj = self.rj.each_ref().map(sum);
        (m, [rj[0], rj[1], rj[2], sum(&self.r)])
    }
}

/// A bead the template is built from: its frame's pixels (rows), the frame's (width, height)
/// and the bead's centre (px).
type SampledBead<'a> = (&'a [f32], (usize, usize), (f64, f64));

/// Bilinear sample of an image; `None` outside it.
fn sample(img: &[f32], (w, h): (usize, usize), x: f64, y: f64) -> Option<f32> {
    if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
        return None;
    }
    let (ix, iy) = ((x as usize).min(w - 2), (y as usize).min(h - 2));
    let (fx, fy) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
    let (row, next) = img[iy * w + ix..].split_at(w);
    let top = row[0] + fx * (row[1] - row[0]);
    let bot = next[0] + fx * (next[1] - next[0]);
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
        // The template's points: (grid index, offset from the centre in px).
        let points: Vec<(usize, f64, f64)> = (0..n * n)
            .filter_map(|k| {
                let (qx, qy) = (
                    (k % n) as f64 * STEP - half_px,
                    (k / n) as f64 * STEP - half_px,
                );
                (qx.hypot(qy) <= radius_px + 0.5).then_some((k, qx, qy))
            })
            .collect();
        // Sampled bead by bead (one bead's pixels stay in cache), BUILD_BLOCK beads at a time
        // on the threads: per block and point the keys of the beads that sample there, first.
        let images: Vec<_> = frames.iter().map(|f| f.as_standard_layout()).collect();
        let beads: Vec<SampledBead> = images
            .iter()
            .zip(centres)
            .flat_map(|(img, cs)| {
                let ((h, w), data) = (img.dim(), img.as_slice().unwrap_or_default());
                cs.iter().map(move |&c| (data, (w, h), c))
            })
            .collect();
        let block_len = points.len() * BUILD_BLOCK;
        let mut keys = vec![0i32; beads.len().div_ceil(BUILD_BLOCK) * block_len];
        let mut counts = vec![0u8; beads.len().div_ceil(BUILD_BLOCK) * points.len()];
        keys.par_chunks_mut(block_len)
            .zip(counts.par_chunks_mut(points.len()))
            .zip(beads.par_chunks(BUILD_BLOCK))
            .for_each(|((keys, counts), block)| {
                for &(img, size, (cx, cy)) in block {
                    for (p, &(_, qx, qy)) in points.iter().enumerate() {
                        if let Some(v) = sample(img, size, cx + qx, cy + qy) {
                            keys[p * BUILD_BLOCK + usize::from(counts[p])] = total_order_key(v);
                            counts[p] += 1;
                        }
                    }
                }
            });
        // Each point's median in `f32::total_cmp`'s order, selected on the integer keys.
        let mut values = vec![0.0f32; n * n];
        let medians: Vec<Option<f32>> = (0..points.len())
            .into_par_iter()
            .map_init(
                || Vec::with_capacity(beads.len()),
                |column: &mut Vec<i32>, p| {
                    column.clear();
                    for (keys, counts) in keys.chunks(block_len).zip(counts.chunks(points.len())) {
                        let slot = &keys[p * BUILD_BLOCK..];
                        column.extend_from_slice(&slot[..usize::from(counts[p])]);
                    }
                    let mid = column.len() / 2;
                    (!column.is_empty())
                        .then(|| from_total_order_key(*column.select_nth_unstable(mid).1))
                },
            )
            .collect();
        for (&(k, _, _), m) in points.iter().zip(medians) {
            if let Some(v) = m {
                values[k] = v;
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
        let (half_n, quarter_n) = (n.div_ceil(2), n.div_ceil(4));
        // Columns k·i + p of every row, i < per_row (0 past the row's end).
        let phase = |k: usize, per_row: usize, p: usize| -> Vec<f32> {
            values
                .chunks(n)
                .flat_map(|row| (0..per_row).map(move |i| row.get(k * i + p).map_or(0.0, |&x| x)))
                .collect()
        };
        Some(BeadTemplate {
            phases: [0, 1].map(|p| phase(2, half_n, p)),
            half_n,
            quarters: [0, 1, 2, 3].map(|p| phase(4, quarter_n, p)),
            quarter_n,
            half_px,
            fit_radius_px: radius_px - EDGE_PX,
            contrast,
            schedule: FitSchedule::default(),
        })
    }

    /// Fits the template to the bead near `start` in `img`. `noise` is the frames' noise σ
    /// (0–1 grey). Pixels within `limits.front_r_px` of a centre in `limits.front` (beads in
    /// front of this one) are not fitted and count as unmatched.
    pub fn fit(
        &self,
        img: &Array2<f32>,
        start: (f64, f64),
        noise: f32,
        limits: &FitLimits,
    ) -> Result<TemplateFit, FitError> {
        crate::simd::on_widest_simd(
            #[inline(always)]
            || self.fit_lanes(img, start, noise, limits),
        )
    }

    /// [`BeadTemplate::fit`]'s body, inlined into the SIMD builds of [`crate::simd::on_widest_simd`].
    #[inline(always)]
    fn fit_lanes(
        &self,
        img: &Array2<f32>,
        start: (f64, f64),
        noise: f32,
        limits: &FitLimits,
    ) -> Result<TemplateFit, FitError> {
        let (front, front_r) = (limits.front, limits.front_r_px);
        let max_move_px = limits.max_move_px;
        let front_r2 = front_r * front_r;
        let (h, w) = img.dim();
        let (mut cx, mut cy) = start;
        let (mut a, mut b) = (1.0f64, 0.0f64);
        let r = self.fit_radius_px;
        let ri = r.ceil() as i64;
        let mut inliers = 0usize;
        let mut disc = 0usize;
        let mut last_step = (0.0f64, 0.0f64);
        // The image's rows as one contiguous slice (frames are standard layout; a view that
        // is not is copied once).
        let owned;
        let pix: &[f32] = match img.as_slice() {
            Some(p) => p,
            None => {
                owned = img.as_standard_layout().into_owned();
                owned.as_slice().unwrap_or(&[])
            }
        };
        for it in 0..=ITERATIONS {
            // Residual scale: noise plus a small relative mismatch of the median shape.
            let sigma = 2.0 * noise + 0.03 * (a.abs() as f32) * self.contrast;
            let tukey = it >= self.schedule.huber_passes;
            let inlier_bound = 3.0 * sigma;
            disc = 0;
            let mut acc = LaneSums::default();
            let (x0, y0) = (cx.round() as i64, cy.round() as i64);
            // The Huber passes only bring the fit near: every other pixel (a checkerboard)
            // does that at half the cost; the Tukey passes, and the match, use them all.
            let sparse = !tukey;
            // Template coordinates u = (px − cx + half) / STEP: with STEP = ½ px, u = 2 px +
            // u0, so the bilinear weights are the same for every pixel of the fit (no clamp:
            // the fit disc lies 1.8 px inside the template). With u0 = 2k + p the pixel px
            // reads phase p at column px + k and phase 1 − p at px + k + p.
            let (u0, v0) = ((self.half_px - cx) / STEP, (self.half_px - cy) / STEP);
            let (iu0, iv0) = (u0.floor(), v0.floor());
            let pass = Pass {
                fu: (u0 - iu0) as f32,
                fv: (v0 - iv0) as f32,
                gain: a as f32,
                offset: b as f32,
                c: if tukey { 4.685 * sigma } else { 1.345 * sigma },
                inlier_bound,
                tukey,
            };
            let (iu0, iv0) = (iu0 as i64, iv0 as i64);
            // The checkerboard passes read every other pixel of a row, whose template
            // neighbours are contiguous in the column-mod-4 split; the full passes read every
            // pixel, contiguous in the parity split.
            let (split, per_row, step): (&[Vec<f32>], i64, i64) = if sparse {
                (&self.quarters, self.quarter_n as i64, 2)
            } else {
                (&self.phases, self.half_n as i64, 1)
            };
            // Steps and splits are powers of two: shifts and masks, not the integer divisions
            // (tens of cycles each, several per disc row) that run-time divisors compile to.
            debug_assert!(split.len().is_power_of_two() && (step == 1 || step == 2));
            let (parts_log2, step_log2) = (split.len().trailing_zeros(), (step - 1) as u32);
            let parts_mask = split.len() as i64 - 1;
            for py in y0 - ri..=y0 + ri {
                let qy = py as f64 - cy;
                let span2 = r * r - qy * qy;
                if span2 < 0.0 {
                    continue;
                }
                // The disc's pixels on this row: |px − cx| ≤ √(r² − qy²).
                let half_w = span2.sqrt();
                let lo = ceil_i64(cx - half_w).max(x0 - ri);
                let hi = floor_i64(cx + half_w).min(x0 + ri);
                if hi < lo {
                    continue;
                }
                // Pixels with px + py even in lo..=hi for the checkerboard.
                let first_of = |lo: i64| {
                    if sparse {
                        lo + (lo + py).rem_euclid(2)
                    } else {
                        lo
                    }
                };
                let first = first_of(lo);
                disc += if first > hi {
                    0
                } else {
                    (((hi - first) >> step_log2) + 1) as usize
                };
                if py < 0 || py >= h as i64 {
                    continue;
                }
                let first = first_of(lo.max(0));
                let hi = hi.min(w as i64 - 1);
                if hi < first {
                    continue;
                }
                let count = (((hi - first) >> step_log2) + 1) as usize;
                let row = &pix[py as usize * w..(py as usize + 1) * w];
                // The first pass brings the disc's pixels in from the frame (which does not fit
                // the core's cache): ask for the row two ahead while this one is summed.
                #[cfg(target_arch = "x86_64")]
                if it == 0 {
                    let ahead = (py as usize + 2) * w + first as usize;
                    for a in (ahead..ahead + (hi - first) as usize + 1).step_by(16) {
                        // SAFETY: a prefetch only hints the cache; it never faults.
                        unsafe {
                            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                                pix.as_ptr().wrapping_add(a) as *const i8,
                            );
                        }
                    }
                }
                // Template column of the left neighbours of pixel `first`: u = 2 px + u0.
                let col = 2 * first + iu0;
                let v = 2 * py + iv0;
                let t_run = |col: i64, v: i64| {
                    // col.div_euclid(parts) and col.rem_euclid(parts), negative col included.
                    let start = (v * per_row + (col >> parts_log2)) as usize;
                    &split[(col & parts_mask) as usize][start..]
                };
                let (a_run, b_run) = (t_run(col, v), t_run(col + 1, v));
                let (c_run, d_run) = (t_run(col, v + 1), t_run(col + 1, v + 1));
                let fy = py as f64;
                let mut done = 0;
                while done < count {
                    let len = (count - done).min(LANES);
                    let base = first + step * done as i64;
                    let mut k = Chunk {
                        img: [0.0; LANES],
                        ta: [0.0; LANES],
                        tb: [0.0; LANES],
                        tc: [0.0; LANES],
                        td: [0.0; LANES],
                        on: [0.0; LANES],
                    };
                    if sparse {
                        load_every_other(&mut k.img, &row[base as usize..], len);
                    } else {
                        load_lanes(&mut k.img, &row[base as usize..], len);
                    }
                    load_lanes(&mut k.ta, &a_run[done..], len);
                    load_lanes(&mut k.tb, &b_run[done..], len);
                    load_lanes(&mut k.tc, &c_run[done..], len);
                    load_lanes(&mut k.td, &d_run[done..], len);
                    for on in &mut k.on[..len] {
                        *on = 1.0;
                    }
                    // Beads in front: lane distances in f32 relative to each centre (a few
                    // tens of px), so the test runs on the lanes too.
                    for &(ox, oy) in front {
                        let dy2 = ((fy - oy) * (fy - oy)) as f32;
                        let dx0 = (base as f64 - ox) as f32;
                        for (l, on) in k.on.iter_mut().enumerate() {
                            let dx = dx0 + (step as usize * l) as f32;
                            if dx * dx + dy2 < front_r2 as f32 {
                                *on = 0.0;
                            }
                        }
                    }
                    if pass.tukey {
                        acc.add::<true>(&k, &pass);
                    } else {
                        acc.add::<false>(&k, &pass);
                    }
                    done += LANES;
                }
            }
            let (fitted, inl) = acc.counts();
            inliers = inl;
            if fitted < 20 {
                return Err(FitError::Diverged);
            }
            let (mut m, g) = acc.into_system();
            (m[1][0], m[2][0], m[3][0]) = (m[0][1], m[0][2], m[0][3]);
            (m[2][1], m[3][1], m[3][2]) = (m[1][2], m[1][3], m[2][3]);
            if it == ITERATIONS {
                break;
            }
            let mut d = solve4(m, g).ok_or(FitError::Diverged)?;
            // A robust pass that turns the centre back (the Tukey weights or the disc's
            // pixels flipping between two states) goes half way: a fit caught in a two-cycle
            // settles at its middle instead of running out its passes.
            if tukey && d[0] * last_step.0 + d[1] * last_step.1 < 0.0 {
                d = d.map(|v| 0.5 * v);
            }
            last_step = (d[0], d[1]);
            cx += d[0];
            cy += d[1];
            a += d[2];
            b += d[3];
            if a <= 0.0 {
                return Err(FitError::Inverted);
            }
            if !(cx.is_finite() && cy.is_finite() && a > 0.2 && a < 5.0) {
                return Err(FitError::Diverged);
            }
            if (cx - start.0).hypot(cy - start.1) > max_move_px {
                return Err(FitError::Heading(cx, cy));
            }
            // Once the Huber passes have brought it near, a fit on a bead already placed
            // (a weaker vote beside it) would only place it again: two thirds of the full
            // fits of a dense bed did.
            if it + 1 == self.schedule.huber_passes
                && limits
                    .claimed
                    .iter()
                    .any(|&(ox, oy)| crate::detect::within(cx - ox, cy - oy, limits.claimed_r_px))
            {
                return Err(FitError::Claimed);
            }
            if tukey && d[0].hypot(d[1]) < self.schedule.converged_px {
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

/// Every other one of the first 2 `len` − 1 values of `src` (`len` ≤ [`LANES`]) into
/// `lanes`: a whole chunk at fixed size, which compiles to vector loads and shuffles.
#[inline(always)]
fn load_every_other(lanes: &mut [f32; LANES], src: &[f32], len: usize) {
    if src.len() >= 2 * LANES {
        for (l, v) in lanes.iter_mut().enumerate() {
            *v = src[2 * l];
        }
    } else {
        for (l, v) in lanes.iter_mut().enumerate().take(len) {
            *v = src[2 * l];
        }
    }
}

/// The first `len` (≤ [`LANES`]) values of `src` into `lanes`. A whole chunk is copied at
/// fixed size, which compiles to vector loads (a copy of run-time length calls memcpy).
#[inline(always)]
fn load_lanes(lanes: &mut [f32; LANES], src: &[f32], len: usize) {
    if len == LANES {
        lanes.copy_from_slice(&src[..LANES]);
    } else {
        lanes[..len].copy_from_slice(&src[..len]);
    }
}

/// `v.ceil() as i64` without the libm call the baseline x86-64 target makes of `ceil` (no
/// SSE4.1 rounding instruction): two per disc row of every fit pass.
#[inline(always)]
fn ceil_i64(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) < v {
        t.saturating_add(1)
    } else {
        t
    }
}

/// `v.floor() as i64`, as [`ceil_i64`].
#[inline(always)]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v {
        t.saturating_sub(1)
    } else {
        t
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

#[cfg(test)]
mod tests {
    #[test]
    fn integer_ceil_and_floor_match_the_library() {
        for v in [
            -2.5,
            -2.0,
            -1.5,
            -0.5,
            -0.0,
            0.0,
            0.25,
            1.0,
            1.5,
            7.999,
            1e15 + 0.5,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(super::ceil_i64(v), v.ceil() as i64, "ceil {v}");
            assert_eq!(super::floor_i64(v), v.floor() as i64, "floor {v}");
        }
    }
}
