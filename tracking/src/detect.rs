//! Bead detection for large (≈ 20–40 px) touching beads, bright on dark or dark on light
//! (docs/tracking.md describes the method and its measured accuracy).
//!
//! 1. Background model ([`BeadModel`]): the tube's transverse brightness profile (a low — or,
//!    for dark beads, high — percentile along the tube axis over a few frames), which removes the
//!    tube walls and uneven lighting without needing the beads to move; the frames' noise level
//!    and typical rim contrast, so every threshold is relative (normalisation); the apparent
//!    outline radius, a prior for beads seen from one side.
//! 2. Candidates: gradient voting (fast radial symmetry) on the contrast plane (background
//!    subtracted, beads positive). Every pixel with a strong gradient votes, with its capped
//!    gradient magnitude, for the points one bead radius up and down its gradient (a bead's
//!    dark limb against a lit bead behind turns its outline's gradient outward); votes pile
//!    up at bead centres whether or not the beads touch. Votes are splatted into a
//!    half-resolution accumulator, smoothed with a separable binomial, and its local maxima
//!    kept 0.2 d apart (beads at different depths overlap in the picture).
//! 3. Sub-pixel refinement on the outline: rays from the candidate; on each, the sharp steps
//!    of the contrast (ramps such as a shaded bead's terminator are rejected); where the
//!    outside is flat, the outline as a clean-step integral (exact for an anti-aliased step of
//!    any height); a robust, strength-weighted least-squares circle with the radius prior.
//!    Straight from the vote when that fit is clean; otherwise from the circle of the movie's
//!    outline radius through most candidate steps (a small Hough search round the vote).
//! 4. Placement on the movie's bead template ([`crate::template`]): the median appearance of
//!    the well-seen beads of the calibration frames, fitted (centre, gain, offset) by robust
//!    Gauss–Newton over the disc from the outline fit (or the vote where the outline fit
//!    failed). Pixels covered by another bead are outliers; a candidate whose disc matches on
//!    less than 40 % (60 % without an outline fit) is dropped, and of detections closer than 0.3 d the better match is kept.
//! 5. Quality: `mass` = background-subtracted brightness integrated over the disc (8-bit grey
//!    levels × px), the fraction of the rim that was seen and of the disc that matched.

use crate::camera::Polarity;
use crate::order_key::{from_total_order_key, total_order_key};
use crate::template::{BeadTemplate, FitError, FitLimits, FitSchedule, TemplateFit};
use ndarray::Array2;
use rayon::prelude::*;

/// Detector parameters. Lengths in px of the picture.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectParams {
    /// Bead diameter in the picture (px). Paper: 4.8 mm × ≈ 6.9 px/mm ≈ 33 px (high-speed).
    pub diameter_px: f64,
    /// Minimum centre-to-centre distance of two detections, in diameters (default 0.3: a bead
    /// half hidden behind a nearer one sits 0.4 d from it in the picture).
    pub min_separation: f64,
    /// Minimum distance of two vote peaks, in diameters (default 0.2; each peak is refined
    /// and duplicates are removed at `min_separation`).
    pub vote_separation: f64,
    /// Rays cast to find the rim (default 32).
    pub rays: usize,
    /// Minimum fraction of the rays that must find the rim (default 0.25).
    pub min_rim_fraction: f64,
    /// Minimum vote, as a fraction of a typical bead's vote (default 0.08).
    pub min_vote: f64,
    /// Least share of its disc in which a bead must match the movie's bead template (default
    /// 0.4: beads half hidden match on about half; 0.2 more without an outline fit, since a
    /// vote alone also lands in the gaps between beads). On rendered movies of a simulated bed
    /// 0.4 finds 91 % of the beads 50–60 % visible where 0.5 found 82 % (bright), with no
    /// false detection more; 0.3 adds little and the first false ones.
    pub min_match: f64,
}

impl DetectParams {
    /// Defaults for beads of `diameter_px`.
    pub fn new(diameter_px: f64) -> Self {
        DetectParams {
            diameter_px,
            min_separation: 0.3,
            vote_separation: 0.2,
            rays: 32,
            min_rim_fraction: 0.25,
            min_vote: 0.08,
            min_match: 0.4,
        }
    }

    fn radius(&self) -> f64 {
        0.5 * self.diameter_px
    }
}

/// One bead found in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Centre column (px, 0 = centre of the first pixel).
    pub x: f64,
    /// Centre row (px).
    pub y: f64,
    /// Background-subtracted brightness over the disc (8-bit grey levels × px; positive).
    pub mass: f64,
    /// Fitted rim radius (px).
    pub radius: f64,
    /// Fraction of the rays that found the rim (0–1).
    pub rim_fraction: f64,
    /// Fraction of the disc that agrees with the movie's bead template (0–1, about the
    /// visible fraction; the rim fraction when there is no template).
    pub match_fraction: f64,
}

impl Detection {
    /// A bead placed by its template fit alone (no outline fit): its radius is the movie's
    /// outline radius, its rim fraction 0.
    fn from_template(m: &TemplateFit, mass: f64, radius: f64) -> Self {
        Detection {
            x: m.x,
            y: m.y,
            mass,
            radius,
            rim_fraction: 0.0,
            match_fraction: m.match_fraction,
        }
    }
}

/// What the detector knows about a movie: polarity, background profile, noise and contrast.
#[derive(Debug, Clone)]
pub struct BeadModel {
    /// Bead appearance.
    pub polarity: Polarity,
    /// True when the tube runs along the image rows (the profile is per row).
    pub horizontal: bool,
    /// Background brightness (0–1) per row (horizontal tube) or per column.
    pub profile: Vec<f32>,
    /// Pixel noise standard deviation (0–1 grey scale).
    pub noise: f32,
    /// Typical bead vote (rim contrast × rim length), from the sample frames.
    pub vote_ref: f32,
    /// Apparent outline radius (px) of well-seen beads in the sample frames: a prior for beads
    /// whose rim is seen from one side only.
    pub rim_radius: f64,
    /// The median bead's appearance (`None` when too few beads were well seen).
    pub template: Option<BeadTemplate>,
}

impl BeadModel {
    /// The model before anything is measured on the beads: the background profile and the
    /// noise, no vote scale, the nominal radius, no template.
    fn untrained(
        profile: Vec<f32>,
        polarity: Polarity,
        horizontal: bool,
        noise: f32,
        params: &DetectParams,
    ) -> Self {
        BeadModel {
            polarity,
            horizontal,
            profile,
            noise,
            vote_ref: 0.0,
            rim_radius: params.radius(),
            template: None,
        }
    }

    /// Estimates the model from a few frames of the movie (the more the bed moves in them the
    /// better; 8 is plenty). `polarity: None` decides bright or dark from the frames.
    pub fn estimate(
        frames: &[&Array2<f32>],
        polarity: Option<Polarity>,
        horizontal: bool,
        params: &DetectParams,
    ) -> Option<Self> {
        let first = frames.first()?;
        let (h, w) = first.dim();
        if h < 3 || w < 3 || frames.iter().any(|f| f.dim() != (h, w)) {
            return None;
        }
        let noise = noise_level(first);
        // Choosing the polarity builds both untrained models; the winner's is kept.
        let mut model = match polarity {
            Some(p) => {
                let [profile] = background_profiles(frames, [p], horizontal);
                BeadModel::untrained(profile, p, horizontal, noise, params)
            }
            None => choose_polarity(frames, horizontal, noise, params),
        };
        model.vote_ref = model.measure_vote_ref(frames, params);
        // The radius from the first few frames: its median is settled by then (a full
        // detection per frame, a quarter of the model's time with all eight).
        model.rim_radius =
            model.measure_rim_radius(&frames[..frames.len().min(RIM_FRAMES)], params);
        model.template = model.measure_template(frames, params);
        Some(model)
    }

    /// Pixels between two votes along an image row (alternate rows shifted by one: a
    /// checkerboard). A lit bead's shading gives several times the votes its rim alone
    /// does, so half of them place the peak as well (−13 % detection time, the same recall on
    /// the bright test movies); a dark bead has only its rim, and every pixel of it votes
    /// (on a checkerboard a dark bead in front of another landed 0.84 px off, between them).
    fn vote_stride(&self) -> usize {
        match self.polarity {
            Polarity::Bright => BRIGHT_VOTE_STRIDE,
            Polarity::Dark => 1,
        }
    }

    /// How the detection's template fits pass over a bead ([`FitSchedule`]).
    fn fit_schedule(&self) -> FitSchedule {
        match self.polarity {
            Polarity::Bright => FitSchedule::lit(),
            Polarity::Dark => FitSchedule::default(),
        }
    }

    fn sign(&self) -> f32 {
        match self.polarity {
            Polarity::Bright => 1.0,
            Polarity::Dark => -1.0,
        }
    }

    /// Smallest vote a real bead can have: a quarter of its rim at 8 noise σ of contrast.
    fn vote_floor(&self, params: &DetectParams) -> f32 {
        let contrast = (8.0 * self.noise).max(2.0 / 255.0);
        (0.2 * VOTE_RING * params.radius()) as f32 * contrast
    }

    /// Typical rim step (0–1 grey) of a bead, from the reference vote.
    fn rim_ref(&self, params: &DetectParams) -> f32 {
        self.vote_ref / (VOTE_RING * params.radius()) as f32
    }

    fn measure_vote_ref(&self, frames: &[&Array2<f32>], params: &DetectParams) -> f32 {
        let floor = self.vote_floor(params);

        let mut peaks: Vec<f32> = frames
            .par_iter()
            .map_init(Workspace::default, |ws, f| {
                ws.candidates(f, self, params, (None, true), floor)
                    .iter()
                    .map(|c| c.2)
                    .collect::<Vec<_>>()
            })
            .flatten_iter()
            .collect();
        if peaks.len() < 4 {
            return 4.0 * floor;
        }
        peaks.sort_by(f32::total_cmp);
        peaks[peaks.len() * 4 / 5].max(floor)
    }

    /// The template from the well-seen beads of the sample frames (complete rims), realigned
    /// twice on the template itself (every bead each time: templates from half the beads in
    /// the first two builds took the rendered bright test run's RMS from 0.103 to 0.120 px).
    fn measure_template(
        &self,
        frames: &[&Array2<f32>],
        params: &DetectParams,
    ) -> Option<BeadTemplate> {
        let mut centres: Vec<Vec<(f64, f64)>> = frames
            .par_iter()
            .map_init(Workspace::default, |ws, f| {
                ws.detect(f, self, params)
                    .iter()
                    .filter(|d| d.rim_fraction >= 0.75)
                    .map(|d| (d.x, d.y))
                    .collect()
            })
            .collect();
        let mut t = BeadTemplate::build(frames, &centres, self.rim_radius)?;
        for _ in 0..2 {
            // Frame by frame on the threads (each frame's fits are its own).
            frames
                .par_iter()
                .zip(centres.par_iter_mut())
                .for_each(|(f, cs)| {
                    *cs = cs
                        .iter()
                        .filter_map(|&c| t.fit(f, c, self.noise, &FitLimits::moving(2.0)).ok())
                        .filter(|m| m.match_fraction >= 0.9)
                        .map(|m| (m.x, m.y))
                        .collect();
                });
            t = BeadTemplate::build(frames, &centres, self.rim_radius)?;
        }
        // The model's own realignment fits above keep the default schedule.
        t.schedule = self.fit_schedule();
        Some(t)
    }

    fn measure_rim_radius(&self, frames: &[&Array2<f32>], params: &DetectParams) -> f64 {
        let mut radii: Vec<f64> = frames
            .par_iter()
            .map_init(Workspace::default, |ws, f| ws.detect(f, self, params))
            .flatten_iter()
            .filter(|d| d.rim_fraction >= 0.75)
            .map(|d| d.radius)
            .collect();
        if radii.len() < 5 {
            return params.radius();
        }
        let mid = radii.len() / 2;
        *radii.select_nth_unstable_by(mid, f64::total_cmp).1
    }
}

/// Sample frames the rim radius is measured on ([`BeadModel::estimate`]).
const RIM_FRAMES: usize = 3;

/// Vote stride along the rows for bright beads ([`BeadModel::vote_stride`]).
const BRIGHT_VOTE_STRIDE: usize = 2;

/// A bead's vote is its rim contrast times this many px per px of radius (the rim's length, 2π R).
const VOTE_RING: f64 = std::f64::consts::TAU;

/// Noise σ from second differences along rows (robust to smooth shading and edges).
fn noise_level(img: &Array2<f32>) -> f32 {
    let (h, w) = img.dim();
    let mut d = Vec::with_capacity(h * w / 3 + 1);
    for y in (0..h).step_by(3) {
        let row = img.row(y);
        for x in 1..w.saturating_sub(1) {
            d.push((row[x - 1] - 2.0 * row[x] + row[x + 1]).abs());
        }
    }
    if d.is_empty() {
        return 1.0 / 255.0;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f32::total_cmp);
    // At least 1 grey level: compressed video (MJPEG) flattens the noise of most blocks, and
    // a smaller σ would turn every block edge into a bead rim.
    (1.4826 * *m / 6f32.sqrt()).max(1.0 / 255.0)
}

/// The percentile of the pixels along the axis that a polarity's background profile takes:
/// a low one under bright beads, a high one behind dark beads.
fn profile_quantile(polarity: Polarity) -> f64 {
    match polarity {
        Polarity::Bright => 0.05,
        Polarity::Dark => 0.95,
    }
}

/// The tube's background profiles across the picture, one per polarity asked for: per
/// transverse line, the polarity's percentile ([`profile_quantile`]) of all pixels along the
/// axis in all sample frames. The line's pixels are gathered once for all of them.
fn background_profiles<const N: usize>(
    frames: &[&Array2<f32>],
    polarities: [Polarity; N],
    horizontal: bool,
) -> [Vec<f32>; N] {
    let (h, w) = frames[0].dim();
    let lines = if horizontal { h } else { w };
    let count = frames.len() * if horizontal { w } else { h };
    let ranks = polarities.map(|p| ((count - 1) as f64 * profile_quantile(p)).round() as usize);
    // Highest rank first: each selection leaves the lower ranks in the part before it.
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by(|&a, &b| ranks[b].cmp(&ranks[a]));
    let per_line: Vec<[f32; N]> = (0..lines)
        .into_par_iter()
        .map_init(Vec::new, |buf, t| {
            buf.clear();
            for f in frames {
                if horizontal {
                    buf.extend(f.row(t).iter().copied().map(total_order_key));
                } else {
                    buf.extend(f.column(t).iter().copied().map(total_order_key));
                }
            }
            // The percentiles in `f32::total_cmp`'s order, selected on integer keys.
            let mut out = [0.0f32; N];
            let mut end = buf.len();
            for &i in &order {
                out[i] = from_total_order_key(*buf[..end].select_nth_unstable(ranks[i]).1);
                end = ranks[i];
            }
            out
        })
        .collect();
    std::array::from_fn(|i| per_line.iter().map(|line| line[i]).collect())
}

/// Bright or dark: whichever sign of gradient voting piles up the stronger peaks; returns the
/// untrained model of that polarity (built for the scoring, not built again).
fn choose_polarity(
    frames: &[&Array2<f32>],
    horizontal: bool,
    noise: f32,
    params: &DetectParams,
) -> BeadModel {
    // Peaks half a diameter apart: a ring of votes round a bead of the wrong sign must not
    // count as several beads.
    let params = &DetectParams {
        vote_separation: 0.5,
        ..params.clone()
    };
    let [lit_profile, backlit_profile] =
        background_profiles(frames, [Polarity::Bright, Polarity::Dark], horizontal);
    let score = |polarity: Polarity, profile: Vec<f32>| {
        let mut ws = Workspace::default();
        let model = BeadModel::untrained(profile, polarity, horizontal, noise, params);
        let floor = model.vote_floor(params);
        let mut total = 0.0f64;
        for f in frames.iter().take(3) {
            let mut v: Vec<f32> = ws
                .candidates(f, &model, params, (None, false), floor)
                .iter()
                .map(|c| c.2)
                .collect();
            v.sort_by(|a, b| b.total_cmp(a));
            total += v.iter().take(30).map(|&x| f64::from(x)).sum::<f64>();
        }
        (total, model)
    };
    // The two scores on two threads (each its own workspace).
    let ((bright, lit), (dark, backlit)) = rayon::join(
        || score(Polarity::Bright, lit_profile),
        || score(Polarity::Dark, backlit_profile),
    );
    if dark > bright {
        backlit
    } else {
        lit
    }
}

/// Reusable buffers for one thread of detection (hot loops allocate nothing after warm-up).
#[derive(Default)]
pub struct Workspace {
    con: Contrast,
    acc: Vec<f32>,
    tmp: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    gm: Vec<f32>,
    cands: Vec<(f64, f64, f32)>,
    profile: Vec<f32>,
    ray_r: Vec<f64>,
    ray_w: Vec<f64>,
    used: Vec<(f64, f64)>,
    used_k: Vec<usize>,
    inlier: Vec<bool>,
    edges: Vec<(usize, f64, f64, f64)>,
    scratch: ConsensusScratch,
    ray_c: Vec<(f64, f64)>,
    /// The rows of the disc of radius `disc_r` (px) for [`Workspace::disc_mass`]: (dy, s),
    /// the pixels dx = −s..=s with dx² + dy² ≤ r².
    disc_rows: Vec<(i32, i32)>,
    disc_r: f64,
}

impl Workspace {
    /// Bead candidates `(x, y, vote)` with vote ≥ `threshold`, strongest first, at least the
    /// minimum separation apart. `weight_cap` bounds one pixel's vote; `both_ways` votes
    /// down the gradient as well (not when choosing the polarity, which that would blind).
    fn candidates(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        (weight_cap, both_ways): (Option<f32>, bool),
        threshold: f32,
    ) -> &[(f64, f64, f32)] {
        // The per-pixel passes on the widest SIMD lanes of this CPU (the same rounding).
        crate::simd::on_widest_simd(
            #[inline(always)]
            || {
                self.con.fill(img, model);
                self.vote(model, params, weight_cap, both_ways);
                self.smooth(img.dim());
            },
        );
        self.peaks(img.dim(), params, threshold);
        &self.cands
    }

    /// Gradient voting (on the contrast plane) into the half-resolution accumulator.
    #[inline(always)]
    fn vote(
        &mut self,
        model: &BeadModel,
        params: &DetectParams,
        cap: Option<f32>,
        both_ways: bool,
    ) {
        let (w, h) = (self.con.w, self.con.h);
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        self.acc.clear();
        self.acc.resize(hw * hh, 0.0);
        self.gx.resize(w, 0.0);
        self.gy.resize(w, 0.0);
        self.gm.resize(w, 0.0);
        if h < 3 || w < 3 {
            return;
        }
        let data = &self.con.data;
        let sigma_g = 0.433 * model.noise;
        let thr = (4.0 * sigma_g).max(0.15 * model.rim_ref(params));
        let thr2 = thr * thr;
        let cap = cap.unwrap_or(f32::INFINITY);
        let rv = (params.radius() - 0.5) as f32;
        let stride = model.vote_stride();
        let stride_weight = stride as f32;
        for y in 1..h - 1 {
            let up = &data[(y - 1) * w..y * w];
            let mid = &data[y * w..(y + 1) * w];
            let dn = &data[(y + 1) * w..(y + 2) * w];
            let (gx, gy) = (&mut self.gx[..w], &mut self.gy[..w]);
            let gm = &mut self.gm[..w];
            // Sobel over x = 1..w − 1, on slices of one length (no bounds checks: SIMD).
            let n = w - 2;
            let (ul, uc, ur) = (&up[..n], &up[1..n + 1], &up[2..]);
            let (ml, mr) = (&mid[..n], &mid[2..]);
            let (dl, dc, dr) = (&dn[..n], &dn[1..n + 1], &dn[2..]);
            let (gxs, gys, gms) = (&mut gx[1..n + 1], &mut gy[1..n + 1], &mut gm[1..n + 1]);
            for i in 0..n {
                let ax = 0.125 * ((ur[i] - ul[i]) + 2.0 * (mr[i] - ml[i]) + (dr[i] - dl[i]));
                let ay = 0.125 * ((dl[i] + 2.0 * dc[i] + dr[i]) - (ul[i] + 2.0 * uc[i] + ur[i]));
                gxs[i] = ax;
                gys[i] = ay;
                gms[i] = ax * ax + ay * ay;
            }
            // Every pixel (dark) or a checkerboard of them at twice the weight (bright).
            for x in (1 + y % stride..w - 1).step_by(stride) {
                let g2 = gm[x];
                if g2 <= thr2 {
                    continue;
                }
                let (ax, ay) = (gx[x], gy[x]);
                let g = g2.sqrt();
                let k = rv / g;
                let wgt = stride_weight * g.min(cap);
                let u = (x as f32 + k * ax - 0.5) * 0.5;
                let v = (y as f32 + k * ay - 0.5) * 0.5;
                if !splat(&mut self.acc, (hw, hh), (u, v), wgt) {
                    continue;
                }
                // Also the other way: a bead's dark limb against a lit bead behind it turns
                // its outline's gradient outward.
                if both_ways {
                    let u = (x as f32 - k * ax - 0.5) * 0.5;
                    let v = (y as f32 - k * ay - 0.5) * 0.5;
                    splat(&mut self.acc, (hw, hh), (u, v), wgt);
                }
            }
        }
    }

    /// Separable binomial [1 4 6 4 1]/6 on the accumulator: unit weight at the centre, so a
    /// peak's value is about the bead's total vote, not a density.
    #[inline(always)]
    fn smooth(&mut self, (h, w): (usize, usize)) {
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        self.tmp.clear();
        self.tmp.resize(hw * hh, 0.0);
        let k = [1.0 / 6.0, 4.0 / 6.0, 1.0, 4.0 / 6.0, 1.0 / 6.0];
        for r in 0..hh {
            let src = &self.acc[r * hw..(r + 1) * hw];
            let dst = &mut self.tmp[r * hw..(r + 1) * hw];
            for x in 2..hw.saturating_sub(2) {
                dst[x] = k[0] * (src[x - 2] + src[x + 2])
                    + k[1] * (src[x - 1] + src[x + 1])
                    + k[2] * src[x];
            }
        }
        self.acc.iter_mut().for_each(|v| *v = 0.0);
        for r in 2..hh.saturating_sub(2) {
            for x in 0..hw {
                let t = |dr: usize| self.tmp[(r + dr - 2) * hw + x];
                self.acc[r * hw + x] = k[0] * (t(0) + t(4)) + k[1] * (t(1) + t(3)) + k[2] * t(2);
            }
        }
    }

    /// Local maxima ≥ threshold, sub-cell interpolated, then non-maximum suppression.
    fn peaks(&mut self, (h, w): (usize, usize), params: &DetectParams, threshold: f32) {
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        self.cands.clear();
        let a = &self.acc;
        for r in 1..hh.saturating_sub(1) {
            for x in 1..hw - 1 {
                let c = a[r * hw + x];
                if c < threshold {
                    continue;
                }
                let at = |dr: isize, dx: isize| {
                    a[(r as isize + dr) as usize * hw + (x as isize + dx) as usize]
                };
                // Strict on one side, non-strict on the other: plateaus give one peak.
                if !(c > at(0, -1)
                    && c >= at(0, 1)
                    && c > at(-1, -1)
                    && c > at(-1, 0)
                    && c > at(-1, 1)
                    && c >= at(1, -1)
                    && c >= at(1, 0)
                    && c >= at(1, 1))
                {
                    continue;
                }
                let sub = |l: f32, m: f32, rr: f32| {
                    let den = l - 2.0 * m + rr;
                    if den < 0.0 {
                        (0.5 * (l - rr) / den).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                let dx = sub(at(0, -1), c, at(0, 1));
                let dy = sub(at(-1, 0), c, at(1, 0));
                let fx = 2.0 * (x as f64 + f64::from(dx)) + 0.5;
                let fy = 2.0 * (r as f64 + f64::from(dy)) + 0.5;
                self.cands.push((fx, fy, c));
            }
        }
        self.cands.sort_by(|p, q| q.2.total_cmp(&p.2));
        let sep = params.vote_separation * params.diameter_px;
        suppress(&mut self.cands, sep, |c| (c.0, c.1));
    }

    fn ensure_rays(&mut self, n: usize, radius: f64) {
        if self.ray_c.len() != n {
            self.ray_c = (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    (a.cos(), a.sin())
                })
                .collect();
        }
        if self.disc_r != radius {
            let ri = radius.ceil() as i32;
            let inside = |dx: i32, dy: i32| f64::from(dx * dx + dy * dy) <= radius * radius;
            self.disc_rows = (-ri..=ri)
                .filter(|&dy| inside(0, dy))
                .map(|dy| {
                    (
                        dy,
                        (0..=ri).take_while(|&dx| inside(dx, dy)).count() as i32 - 1,
                    )
                })
                .collect();
            self.disc_r = radius;
        }
    }

    /// Refines one candidate on its rim; `None` when too little rim is seen.
    ///
    /// Fast path: the rim fit straight from the vote, kept when it is clean (most rays on a
    /// circle of the expected radius near the vote). Otherwise every strong drop on every ray
    /// is a rim candidate (a shaded bead's terminator, a neighbour's highlight and the true
    /// outline all give drops); the circle through the most of them (a small Hough search
    /// around the vote) picks the outline, and the rim fit starts from it.
    fn refine(
        &mut self,
        con: &Contrast,
        model: &BeadModel,
        params: &DetectParams,
        start: (f64, f64),
    ) -> Option<Detection> {
        let radius = params.radius();
        let n = params.rays.max(8);
        self.ensure_rays(n, radius);
        let quick = self
            .rim_fit(
                con,
                model,
                params,
                (start.0, start.1, model.rim_radius),
                CLEAN_RAYS,
            )
            .filter(|&(cx, cy, rho, inl, gap)| {
                inl as f64 >= CLEAN_RAYS * n as f64
                    && gap as f64 <= CLEAN_GAP * n as f64
                    && (rho - model.rim_radius).abs() <= CLEAN_RADIUS_PX
                    && (cx - start.0).hypot(cy - start.1) <= NEAR_PX
            });
        let (cx, cy, rho, inliers) = match quick.map(|(a, b, c, d, e)| (a, b, c, (d, e))) {
            Some(fit) => fit,
            None => {
                let circle = self.wide_consensus(con, model, params, start)?;
                let (a, b, c, d, e) = self.rim_fit(con, model, params, circle, 0.0)?;
                (a, b, c, (d, e))
            }
        };
        let (cx, cy, rho, inliers) = (cx, cy, rho, inliers.0);
        if !(0.8 * radius..=1.2 * radius).contains(&rho) {
            return None;
        }
        let (w, h) = (con.w, con.h);
        if !(cx > -0.5 && cy > -0.5 && cx < w as f64 - 0.5 && cy < h as f64 - 0.5) {
            return None;
        }
        let mass = self.disc_mass(con, (cx, cy), radius);
        Some(Detection {
            x: cx,
            y: cy,
            mass,
            radius: rho,
            rim_fraction: inliers as f64 / n as f64,
            match_fraction: inliers as f64 / n as f64,
        })
    }

    /// The runs of the contrast plane (w × h) that the disc of [`Workspace::disc_rows`]
    /// centred on the pixel nearest `c` covers inside the picture: one index range a row.
    fn disc_runs(
        &self,
        c: (f64, f64),
        (w, h): (usize, usize),
    ) -> impl Iterator<Item = std::ops::RangeInclusive<usize>> + '_ {
        let (w, h) = (w as i64, h as i64);
        let (ix, iy) = (c.0.round() as i64, c.1.round() as i64);
        self.disc_rows.iter().filter_map(move |&(dy, span)| {
            let y = iy + i64::from(dy);
            let (x0, x1) = (
                (ix - i64::from(span)).max(0),
                (ix + i64::from(span)).min(w - 1),
            );
            (y >= 0 && y < h && x0 <= x1).then(|| ((y * w + x0) as usize)..=((y * w + x1) as usize))
        })
    }

    /// Contrast summed over the disc of `radius` at `c` (8-bit grey levels × px), in f64
    /// over four partial sums.
    fn disc_mass(&mut self, con: &Contrast, c: (f64, f64), radius: f64) -> f64 {
        self.ensure_rays(params_rays(&self.ray_c), radius);
        let mut sums = [0.0f64; 4];
        for run in self.disc_runs(c, (con.w, con.h)) {
            let mut quads = con.data[run].chunks_exact(4);
            for q in &mut quads {
                for (s, &v) in sums.iter_mut().zip(q) {
                    *s += f64::from(v);
                }
            }
            for (s, &v) in sums.iter_mut().zip(quads.remainder()) {
                *s += f64::from(v);
            }
        }
        255.0 * sums.iter().sum::<f64>()
    }

    fn min_step(model: &BeadModel, params: &DetectParams) -> f64 {
        f64::from((5.0 * 0.7 * model.noise).max(0.15 * model.rim_ref(params)))
    }

    /// Every strong drop on every ray from `start` within ±(SEARCH_PX + 15 %) of the radius,
    /// then the consensus circle through them.
    fn wide_consensus(
        &mut self,
        con: &Contrast,
        model: &BeadModel,
        params: &DetectParams,
        (x0, y0): (f64, f64),
    ) -> Option<(f64, f64, f64)> {
        let radius = params.radius();
        let min_step = Self::min_step(model, params);
        let lo = (0.85 * radius - SEARCH_PX).max(1.0);
        let hi = 1.15 * radius + SEARCH_PX;
        self.edges.clear();
        for k in 0..self.ray_c.len() {
            let dir = self.ray_c[k];
            let edges = &mut self.edges;
            ray_drops(
                con,
                (x0, y0),
                dir,
                (lo, hi),
                min_step,
                &mut self.profile,
                |r, st| {
                    edges.push((k, x0 + r * dir.0, y0 + r * dir.1, st));
                },
            );
        }
        consensus(&self.edges, (x0, y0), model.rim_radius, &mut self.scratch)
    }

    /// The rim fit from a circle: rays from its centre, on each the drop nearest the circle
    /// (as a clean-step integral where the outside is flat), a robust least-squares circle;
    /// twice, the second time in a narrower band; stops early when fewer than `give_up_below`
    /// of the rays are inliers. Returns (x, y, radius, inlier rays, widest gap in rays).
    fn rim_fit(
        &mut self,
        con: &Contrast,
        model: &BeadModel,
        params: &DetectParams,
        (mut cx, mut cy, mut rho): (f64, f64, f64),
        give_up_below: f64,
    ) -> Option<(f64, f64, f64, usize, usize)> {
        let n = self.ray_c.len();
        let min_step = Self::min_step(model, params);
        let min_rays = ((params.min_rim_fraction * n as f64).ceil() as usize).max(6);
        let mut inliers = 0;
        for pass in 0..2 {
            let near = if pass == 0 { NEAR_PX } else { FINAL_NEAR_PX };
            self.ray_r.clear();
            self.ray_w.clear();
            self.used.clear();
            self.used_k.clear();
            for k in 0..n {
                let dir = self.ray_c[k];
                let mut best: Option<(f64, f64)> = None;
                ray_drops(
                    con,
                    (cx, cy),
                    dir,
                    (rho - NEAR_PX - 1.0, rho + NEAR_PX + 1.0),
                    min_step,
                    &mut self.profile,
                    |r, st| {
                        if (r - rho).abs() <= near
                            && best.is_none_or(|(br, _)| (r - rho).abs() < (br - rho).abs())
                        {
                            best = Some((r, st));
                        }
                    },
                );
                let clean = best
                    .and_then(|(r, _)| clean_step(&self.profile, rho - NEAR_PX - 2.0, r, min_step))
                    .filter(|(r, _)| (r - rho).abs() <= near);
                let pick = match (clean, best) {
                    (Some((r, st)), _) => Some((r, st)),
                    (None, Some((r, st))) => Some((r, UNCLEAN_WEIGHT * st)),
                    (None, None) => None,
                };
                if let Some((r, st)) = pick {
                    self.ray_r.push(r);
                    self.ray_w.push(st);
                    self.used.push(dir);
                    self.used_k.push(k);
                }
            }
            if self.used.len() < min_rays {
                return None;
            }
            let (dx, dy, r, inl) = robust_circle(
                &self.used,
                &self.ray_r,
                &self.ray_w,
                model.rim_radius,
                &mut self.inlier,
            )?;
            if inl < min_rays || dx.hypot(dy) > if pass == 0 { SEARCH_PX } else { NEAR_PX } {
                return None;
            }
            cx += dx;
            cy += dy;
            rho = r;
            inliers = inl;
            if (inl as f64) < give_up_below * n as f64 {
                return None;
            }
            if pass > 0 && dx * dx + dy * dy < 0.0025 {
                break;
            }
        }
        // Widest run of rays (in ray steps) without an inlier: a rim seen from one side only.
        let ks: Vec<usize> = self
            .used_k
            .iter()
            .zip(&self.inlier)
            .filter(|(_, &i)| i)
            .map(|(&k, _)| k)
            .collect();
        let gap = match (ks.first(), ks.last()) {
            (Some(&a), Some(&b)) => ks
                .windows(2)
                .map(|p| p[1] - p[0])
                .chain(std::iter::once(a + n - b))
                .max()
                .unwrap_or(n),
            _ => n,
        };
        Some((cx, cy, rho, inliers, gap))
    }
}

/// Rays already set up (32 when none yet): the disc alone is rebuilt for a new radius.
fn params_rays(rays: &[(f64, f64)]) -> usize {
    if rays.is_empty() {
        32
    } else {
        rays.len()
    }
}

/// A bead refitted behind nearer ones may match this much less of its disc: the nearer
/// discs are masked with their anti-aliased ring.
const BEHIND_SLACK: f64 = 0.1;

/// Extra share of the disc a candidate must match when its outline fit failed.
const NO_RIM_MATCH: f64 = 0.2;

/// The outline consensus tries radii within this (px) of the movie's outline radius: every
/// bead has that radius in an orthographic picture, and smaller circles through a shaded
/// bead's terminator or a bead behind would otherwise win.
const CONSENSUS_RADIUS_PX: f32 = 0.6;

/// How far (px) the template fit may move a bead from its outline fit or vote.
const TEMPLATE_MOVE_PX: f64 = 6.0;

/// A fit straight from the vote is kept when at least this fraction of the rays agree …
const CLEAN_RAYS: f64 = 0.6;
/// … with no run of rays longer than this fraction of the circle missing the rim …
const CLEAN_GAP: f64 = 0.25;
/// … on a radius within this (px) of the movie's typical outline radius.
const CLEAN_RADIUS_PX: f64 = 0.4;

/// How far (px) beyond ±15 % of the radius the first search looks for the rim, and how far
/// the consensus centre may lie from the vote.
const SEARCH_PX: f64 = 3.0;
/// Half-width (px) of the band around the consensus circle in which a ray's drop counts.
const NEAR_PX: f64 = 1.5;
/// The same band in the later passes, once the circle is close.
const FINAL_NEAR_PX: f64 = 0.75;

/// Weight, relative to a clean step, of a ray whose outline is only a drop or rise among
/// other structure (a touching neighbour, a bead behind).
const UNCLEAN_WEIGHT: f64 = 0.25;

/// The outline along a ray where it is a clean step from the bead to a flat, darker outside
/// (a gap, the tube, a dimmer bead behind): the integral of the profile normalised between
/// the outside level and the bead's level extrapolated from just inside (so the limb's
/// darkening does not pull it in), which puts an anti-aliased step exactly at its edge
/// whatever its height. `prof` holds samples every 0.5 px from radius `r0`; `rho` is where
/// the step's steepest part lies on this ray. Returns (radius, step height).
fn clean_step(prof: &[f32], r0: f64, rho: f64, min_step: f64) -> Option<(f64, f64)> {
    const STEP: f64 = 0.5;
    // Sample index of the step; everything below is whole samples (0.5 px) from it.
    let jb = ((rho - r0) / STEP).round();
    if jb < 5.0 || jb as usize + 5 >= prof.len() {
        return None;
    }
    let jb = jb as usize;
    let at = |j: usize| f64::from(prof[j]);
    let (l1, l2) = (at(jb - 3), at(jb - 5));
    let (o1, o2) = (at(jb + 4), at(jb + 5));
    let out = 0.5 * (o1 + o2);
    let step = l1 - out;
    if step < min_step || (o1 - o2).abs() > 0.25 * step || l2 < l1 - 0.5 * step {
        return None;
    }
    // Near a sphere's limb its normal's view component, and with it the shading, goes as
    // √(distance from the limb): the bead's level l(d) = α + β √d, d px inside the edge, is
    // fitted (least squares) to the samples 1.5, 2 and 2.5 px inside and taken to the edge.
    // A straight line through two of them stays too bright at the limb and pulls the lit
    // side's outline in (docs/tracking.md, run O).
    let root = [1.5f64.sqrt(), 2.0f64.sqrt(), 2.5f64.sqrt()];
    let level = [l1, at(jb - 4), l2];
    let (mean_root, mean_level) = (
        root.iter().sum::<f64>() / 3.0,
        level.iter().sum::<f64>() / 3.0,
    );
    let (mut s_rl, mut s_rr) = (0.0, 0.0);
    for (r, l) in root.iter().zip(level) {
        s_rl += (r - mean_root) * (l - mean_level);
        s_rr += (r - mean_root) * (r - mean_root);
    }
    // The fall from 1.5 px inside to the edge, β √1.5, is capped.
    let beta = (s_rl / s_rr).clamp(0.0, LIMB_DROP_MAX * step / root[0]);
    let alpha = mean_level - beta * mean_root;
    let base = r0 + STEP * jb as f64;
    let mut r_e = base - 1.25;
    for (k, j) in (jb - 2..=jb + 5).enumerate() {
        // The bead's level at this sample: √d of the two samples 1 and 0.5 px inside the
        // step; the others lie at the edge or past it (the limb's level α).
        let root_d = match k {
            0 => 1.0,
            1 => std::f64::consts::FRAC_1_SQRT_2,
            _ => 0.0,
        };
        let inside = alpha + beta * root_d;
        let w = ((at(j) - out) / (inside - out)).clamp(0.0, 1.0);
        r_e += w * STEP;
    }
    Some((r_e, step))
}

/// Largest darkening of the limb, from 1.5 px inside to the edge, that [`clean_step`]
/// extrapolates, as a fraction of the step (a steeper fall is a neighbour's shading, not the
/// limb's).
const LIMB_DROP_MAX: f64 = 0.6;

/// Edges more than this far (px) inside a candidate circle count against it …
const INSIDE_PX: f64 = 1.5;
/// … with this weight each (a rim edge on the circle counts 1).
const INSIDE_PENALTY: f32 = 0.2;

/// The circle (centre, radius) through the most rim candidates `(ray, x, y, strength)`: a
/// coarse-to-fine search of centres within `SEARCH_PX` of `start`, radii within ±20 % of
/// `radius`, each candidate voting with a triangular weight for the radius it implies, less
/// `INSIDE_PENALTY` for each candidate well inside the circle.
fn consensus(
    edges: &[(usize, f64, f64, f64)],
    start: (f64, f64),
    radius: f64,
    scratch: &mut ConsensusScratch,
) -> Option<(f64, f64, f64)> {
    if edges.len() < 6 {
        return None;
    }
    const BIN: f32 = 0.25;
    let r_lo = radius as f32 - CONSENSUS_RADIUS_PX;
    let nb = ((2.0 * CONSENSUS_RADIUS_PX) / BIN).ceil() as usize + 1;
    let inside_bins = (INSIDE_PX as f32 / BIN).round() as usize;
    let ConsensusScratch { ex, ey, bins, hist } = scratch;
    ex.clear();
    ey.clear();
    ex.extend(edges.iter().map(|e| (e.1 - start.0) as f32));
    ey.extend(edges.iter().map(|e| (e.2 - start.1) as f32));
    let mut score = |dx: f32, dy: f32| {
        // Radius bin of every candidate (a loop the compiler vectorises) …
        bins.clear();
        bins.extend(ex.iter().zip(ey.iter()).map(|(&x, &y)| {
            let (u, v) = (x - dx, y - dy);
            ((u * u + v * v).sqrt() - r_lo) / BIN + 1.0
        }));
        // … then a histogram with linear splitting; bin 0 collects everything inside.
        hist.clear();
        hist.resize(nb + 2, 0.0);
        let mut below = 0.0f32;
        for &f in bins.iter() {
            if f < 0.0 {
                below += 1.0;
            } else if f < (nb + 1) as f32 {
                let i = f as usize;
                let t = f - i as f32;
                hist[i] += 1.0 - t;
                hist[i + 1] += t;
            }
        }
        // Bins 3 wide (±0.375 … ±0.625 px): a triangular window over radius.
        let mut best = (f32::NEG_INFINITY, 0.0f32);
        let mut inside = below;
        for i in 1..=nb {
            if i > inside_bins {
                inside += hist[i - 1 - inside_bins];
            }
            let v = 0.5 * hist[i - 1] + hist[i] + 0.5 * hist[i + 1] - INSIDE_PENALTY * inside;
            if v > best.0 {
                best = (v, r_lo + (i as f32 - 1.0) * BIN);
            }
        }
        best
    };
    let mut best = (f32::NEG_INFINITY, 0.0f32, 0.0f32, radius as f32);
    let coarse = SEARCH_PX as i32;
    for iy in -coarse..=coarse {
        for ix in -coarse..=coarse {
            let (dx, dy) = (ix as f32, iy as f32);
            let (v, r) = score(dx, dy);
            if v > best.0 {
                best = (v, dx, dy, r);
            }
        }
    }
    let (bx, by) = (best.1, best.2);
    for iy in -2..=2 {
        for ix in -2..=2 {
            let (dx, dy) = (bx + 0.25 * ix as f32, by + 0.25 * iy as f32);
            let (v, r) = score(dx, dy);
            if v > best.0 {
                best = (v, dx, dy, r);
            }
        }
    }
    Some((
        start.0 + f64::from(best.1),
        start.1 + f64::from(best.2),
        f64::from(best.3),
    ))
}

/// Buffers of [`consensus`].
#[derive(Default)]
struct ConsensusScratch {
    ex: Vec<f32>,
    ey: Vec<f32>,
    bins: Vec<f32>,
    hist: Vec<f32>,
}

/// Keeps items (sorted strongest first) that lie at least `sep` from every stronger kept one.
fn suppress<T>(items: &mut Vec<T>, sep: f64, pos: impl Fn(&T) -> (f64, f64)) {
    let sep2 = sep * sep;
    let mut kept: Vec<(f64, f64)> = Vec::with_capacity(items.len());
    items.retain(|it| {
        let (x, y) = pos(it);
        let clash = kept
            .iter()
            .any(|&(kx, ky)| (kx - x) * (kx - x) + (ky - y) * (ky - y) < sep2);
        if !clash {
            kept.push((x, y));
        }
        !clash
    });
}

/// The frame as bead contrast: sign-corrected, background-subtracted (beads positive).
#[derive(Default)]
struct Contrast {
    data: Vec<f32>,
    w: usize,
    h: usize,
}

impl Contrast {
    #[inline(always)]
    fn fill(&mut self, img: &Array2<f32>, model: &BeadModel) {
        let (h, w) = img.dim();
        (self.w, self.h) = (w, h);
        self.data.clear();
        self.data.reserve(w * h);
        let s = model.sign();
        let prof = &model.profile;
        for (y, row) in img.rows().into_iter().enumerate() {
            if model.horizontal {
                let b = prof[y.min(prof.len() - 1)];
                match row.as_slice() {
                    // A contiguous row: a plain slice loop (SIMD).
                    Some(px) => self.data.extend(px.iter().map(|&v| s * (v - b))),
                    None => self.data.extend(row.iter().map(|&v| s * (v - b))),
                }
            } else {
                match row.as_slice() {
                    Some(px) if prof.len() >= px.len() => self
                        .data
                        .extend(px.iter().zip(&prof[..px.len()]).map(|(&v, &b)| s * (v - b))),
                    _ => self.data.extend(
                        row.iter()
                            .zip(prof.iter().chain(std::iter::repeat(&0.0)))
                            .map(|(&v, &b)| s * (v - b)),
                    ),
                }
            }
        }
    }

    /// Bilinear sample; `None` outside the picture.
    #[inline]
    fn sample(&self, x: f64, y: f64) -> Option<f32> {
        let (w, h) = (self.w, self.h);
        if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
            return None;
        }
        let (ix, iy) = ((x as usize).min(w - 2), (y as usize).min(h - 2));
        let (fx, fy) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
        let o = iy * w + ix;
        let d = &self.data;
        let top = d[o] + fx * (d[o + 1] - d[o]);
        let bot = d[o + w] + fx * (d[o + w + 1] - d[o + w]);
        Some(top + fy * (bot - top))
    }
}

/// Calls `found(r, step)` for every strong inside→outside drop along one ray between radii
/// `lo..hi`: local maxima of the 2-px drop D_j = (P[j−2] + P[j−1]) − (P[j+1] + P[j+2]) of the
/// profile P sampled every 0.5 px, at least `min_step` high and `DROP_FRACTION` of the ray's
/// strongest, at sub-sample radius (parabola through the maximum). Rays leaving the picture
/// give nothing.
#[allow(clippy::too_many_arguments)]
fn ray_drops(
    con: &Contrast,
    (cx, cy): (f64, f64),
    (c, s): (f64, f64),
    (lo, hi): (f64, f64),
    min_step: f64,
    prof: &mut Vec<f32>,
    mut found: impl FnMut(f64, f64),
) {
    const STEP: f64 = 0.5;
    let r0 = lo - 2.0 * STEP;
    let ns = ((hi - lo) / STEP).ceil() as usize + 5;
    prof.clear();
    for j in 0..ns {
        let r = r0 + STEP * j as f64;
        match con.sample(cx + r * c, cy + r * s) {
            Some(v) => prof.push(v),
            None => return,
        }
    }
    // |D|: the outline of a bead against a darker background or a darker neighbour is a drop,
    // against a brighter touching neighbour a rise.
    let d = |j: usize| f64::from((prof[j - 2] + prof[j - 1]) - (prof[j + 1] + prof[j + 2])).abs();
    let strongest = (2..ns - 2).map(d).fold(0.0, f64::max);
    let floor = (2.0 * min_step).max(DROP_FRACTION * strongest);
    for j in 3..ns - 3 {
        let m = d(j);
        if m < floor || m < d(j - 1) || m <= d(j + 1) {
            continue;
        }
        // A rim is sharp: nearly all of the change over ±2.5 px happens within ±1 px. A
        // terminator or a limb's shading is a ramp and fails this.
        let wide = (j.checked_sub(5).map(|a| prof[a]), prof.get(j + 5).copied());
        if let (Some(a), Some(b)) = wide {
            if m < SHARPNESS * 2.0 * f64::from(a - b).abs() {
                continue;
            }
        }
        let (l, r) = (d(j - 1), d(j + 1));
        let den = l - 2.0 * m + r;
        let off = if den < 0.0 {
            (0.5 * (l - r) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        found(r0 + STEP * (j as f64 + off), 0.5 * m);
    }
}

/// Least ratio of a rim candidate's 2-px change to its 5-px change (1 for a sharp step).
const SHARPNESS: f64 = 0.5;

/// A drop along a ray is a rim candidate when at least this fraction of the ray's strongest.
const DROP_FRACTION: f64 = 0.25;

/// Weight of the radius prior, in rays of average weight.
const PRIOR_RAYS: f64 = 6.0;

/// Weighted least-squares circle r_k = ρ + δx cos φ_k + δy sin φ_k with outlier rejection;
/// returns (δx, δy, ρ, inliers).
fn robust_circle(
    dirs: &[(f64, f64)],
    r: &[f64],
    w: &[f64],
    rho_prior: f64,
    inlier: &mut Vec<bool>,
) -> Option<(f64, f64, f64, usize)> {
    inlier.clear();
    inlier.resize(r.len(), true);
    let mut sol = None;
    let prior_w = PRIOR_RAYS * w.iter().sum::<f64>() / w.len().max(1) as f64;
    for _ in 0..4 {
        let (mut m, mut b) = ([[0.0f64; 3]; 3], [0.0f64; 3]);
        m[0][0] += prior_w;
        b[0] += prior_w * rho_prior;
        for k in 0..r.len() {
            if !inlier[k] {
                continue;
            }
            let a = [1.0, dirs[k].0, dirs[k].1];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += w[k] * a[i] * a[j];
                }
                b[i] += w[k] * a[i] * r[k];
            }
        }
        let x = solve3(m, b)?;
        let res: Vec<f64> = (0..r.len())
            .map(|k| r[k] - (x[0] + x[1] * dirs[k].0 + x[2] * dirs[k].1))
            .collect();
        let mut abs: Vec<f64> = res
            .iter()
            .zip(inlier.iter())
            .filter(|(_, &i)| i)
            .map(|(e, _)| e.abs())
            .collect();
        let mid = abs.len() / 2;
        let mad = *abs.select_nth_unstable_by(mid, f64::total_cmp).1;
        let limit = (2.5 * 1.4826 * mad).clamp(0.6, 2.0);
        let mut changed = false;
        for k in 0..r.len() {
            let keep = res[k].abs() <= limit;
            changed |= keep != inlier[k];
            inlier[k] = keep;
        }
        sol = Some((x[1], x[2], x[0]));
        if !changed {
            break;
        }
    }
    let (dx, dy, rho) = sol?;
    Some((dx, dy, rho, inlier.iter().filter(|&&i| i).count()))
}

/// Solves a 3×3 symmetric system by Cramer's rule; `None` when ill-conditioned (rim seen from
/// one side only).
fn solve3(m: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    let scale = m[0][0].powi(3);
    if d.is_nan() || d.abs() <= 1e-4 * scale {
        return None;
    }
    let mut x = [0.0; 3];
    for (i, xi) in x.iter_mut().enumerate() {
        let mut mi = m;
        for r in 0..3 {
            mi[r][i] = b[r];
        }
        *xi = det(&mi) / d;
    }
    Some(x)
}

impl Workspace {
    /// Detects the beads of one frame.
    pub fn detect(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
    ) -> Vec<Detection> {
        let (h, w) = img.dim();
        if h < 3 || w < 3 || model.profile.len() != if model.horizontal { h } else { w } {
            return Vec::new();
        }
        let threshold = model
            .vote_floor(params)
            .max(params.min_vote as f32 * model.vote_ref);
        let cap = model.rim_ref(params);
        let cands = self
            .candidates(img, model, params, (Some(cap), true), threshold)
            .to_vec();
        let con = std::mem::take(&mut self.con);
        // Beads placed so far (strongest votes first): a weaker vote beside one, whose fit
        // walks onto it, stops there instead of placing it a second time.
        let mut claimed: Vec<(f64, f64)> = Vec::new();
        // Those of them seen whole.
        let mut whole: Vec<(f64, f64)> = Vec::new();
        let claimed_r_px = CLAIMED * params.diameter_px;
        let inside_whole_px = INSIDE_WHOLE * params.diameter_px;
        let (weak_vote, weak_inside_px) =
            (WEAK_VOTE * model.vote_ref, WEAK_INSIDE * params.diameter_px);
        let diverged_near_px = DIVERGED_NEAR * params.diameter_px;
        let no_rim_need = params.min_match + NO_RIM_MATCH;
        let (ring_px, ring_clear_px) = (
            RING_START * params.diameter_px,
            RING_CLEAR * params.diameter_px,
        );
        let mut found: Vec<(Detection, f32)> = Vec::new();
        let mut not_gaps: Vec<(f64, f64, f32)> = Vec::with_capacity(cands.len());
        // Votes, not weak, that neither fit could place (strongest first).
        let mut unplaced: Vec<(f64, f64)> = Vec::new();
        for &(x, y, v) in &cands {
            let Some(t) = &model.template else {
                // Without a template (the model's own passes, or a movie too sparse to build
                // one) a weak vote gets no outline fit either, as one whose template fit failed.
                if v >= weak_vote {
                    found.extend(self.refine(&con, model, params, (x, y)).map(|d| (d, v)));
                }
                continue;
            };
            // A bead centred this close to one seen whole would be hidden on more than half
            // its disc (its fit would only slide onto the nearer bead): not fitted.
            if near(&whole, (x, y), inside_whole_px)
                || (v < weak_vote && near(&claimed, (x, y), weak_inside_px))
            {
                continue;
            }
            let limits = FitLimits {
                claimed: &claimed,
                claimed_r_px,
                ..FitLimits::moving(TEMPLATE_MOVE_PX)
            };
            let fit_from = |at| t.fit(img, at, model.noise, &limits);
            // The peak sits between beads and its fit ran off toward one (often a bead in
            // front of two half-hidden ones, whose votes outweigh its own): fit again from
            // there, as a bead with no outline fit.
            let from_vote = match fit_from((x, y)) {
                Err(FitError::Heading(hx, hy)) => fit_from((hx, hy)),
                m => m,
            };
            // A gap's vote gets no second chance either (its masked fit is a gap again).
            if from_vote != Err(FitError::Inverted) {
                not_gaps.push((x, y, v));
            }
            // Template first: a bead matching well enough to stand without an outline fit
            // needs none (the outline fit cost as much as the template fit and only gave it a
            // start). The outline is fitted only for the beads that need its evidence: those
            // matching on less, mostly half hidden, and those whose fit from the vote failed
            // (on small beads a vote off the centre; skipping these lost 0.9 % of the
            // conventional camera's dark beads).
            let mut outline_tried = false;
            let detection = match from_vote {
                Ok(m) if m.match_fraction >= no_rim_need => {
                    // Backlit beads are silhouettes: a dark bead in front of one whose
                    // centre lies a few pixels away shows the same outline as the pair's
                    // middle, and its fit can stop there (3.7–5 px off, matching on ≈ 0.89
                    // where the front bead's own place matches on 1.0). Fitted again from
                    // around, it moves where a fit matches clearly better.
                    let m = if model.polarity == Polarity::Dark
                        && (RESTART_MATCH.0..RESTART_MATCH.1).contains(&m.match_fraction)
                    {
                        let need = m.match_fraction + RESTART_GAIN;
                        best_fit_around((m.x, m.y), ring_px, RESTARTS, need, fit_from).unwrap_or(m)
                    } else {
                        m
                    };
                    let mass = self.disc_mass(&con, (m.x, m.y), params.radius());
                    Some(Detection::from_template(&m, mass, model.rim_radius))
                }
                // A negative gain is a gap: on the conventional camera's test movies 45 % of
                // the failed fits, and of them one in 700 found a bead by its outline.
                Err(FitError::Claimed | FitError::Inverted) => None,
                // A fit that diverged on the disc of a bead already placed is that bead's
                // shading or the gap beside it: the high-speed benchmark's diverged fits (a
                // quarter of its votes) lie there three times in four, 1 % of them found a
                // bead by the outline fit (which costs three template fits), and that bead
                // was nearly always found again from another vote.
                Err(FitError::Diverged) if near(&claimed, (x, y), diverged_near_px) => None,
                // Nor does a weak vote whose fit diverged or ran off: on the high-speed
                // benchmark 20 such outline fits a frame found nothing.
                Err(_) if v < weak_vote => None,
                _ => {
                    outline_tried = true;
                    self.refine(&con, model, params, (x, y)).and_then(|rim| {
                        let m = match fit_from((rim.x, rim.y)) {
                            Ok(m) => m,
                            Err(FitError::Heading(hx, hy)) => fit_from((hx, hy))
                                .ok()
                                .filter(|m| m.match_fraction >= no_rim_need)?,
                            Err(_) => return None,
                        };
                        (m.match_fraction >= params.min_match).then_some(Detection {
                            x: m.x,
                            y: m.y,
                            match_fraction: m.match_fraction,
                            ..rim
                        })
                    })
                }
            };
            if detection.is_none() && outline_tried && v >= weak_vote {
                unplaced.push((x, y));
            }
            if let Some(d) = detection {
                if d.match_fraction >= WHOLE_MATCH {
                    whole.push((d.x, d.y));
                }
                claimed.push((d.x, d.y));
                found.push((d, v));
            }
        }
        // A vote, not weak, that neither fit could place, with no bead placed near it: two beads
        // a few pixels apart in the picture (one mostly behind the other) leave one merged
        // peak between their centres, too far from either for the template fit. Fitted from
        // starts around it once every vote has had its own fits (so that it cannot take a
        // bead another vote places better); the best match that stands without an outline
        // fit is kept.
        if let Some(t) = &model.template {
            for &(x, y) in &unplaced {
                if near(&claimed, (x, y), ring_clear_px) {
                    continue;
                }
                let limits = FitLimits {
                    claimed: &claimed,
                    claimed_r_px,
                    ..FitLimits::moving(TEMPLATE_MOVE_PX)
                };
                let fit = |at| t.fit(img, at, model.noise, &limits);
                if let Some(m) = best_fit_around((x, y), ring_px, RING_STARTS, no_rim_need, fit) {
                    let mass = self.disc_mass(&con, (m.x, m.y), params.radius());
                    let d = Detection::from_template(&m, mass, model.rim_radius);
                    claimed.push((d.x, d.y));
                    found.push((d, 0.0));
                }
            }
        }
        self.con = con;
        // Two candidates may converge on one bead: keep the one that fits it best.
        found.sort_by(|a, b| {
            (b.0.match_fraction, b.1)
                .partial_cmp(&(a.0.match_fraction, a.1))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        suppress(
            &mut found,
            params.min_separation * params.diameter_px,
            |d| (d.0.x, d.0.y),
        );
        let mut out: Vec<Detection> = found.into_iter().map(|d| d.0).collect();
        if let Some(t) = &model.template {
            out = self.behind_front_beads(img, model, params, t, out);
            self.second_chance(img, model, params, t, &not_gaps, &mut out);
        }
        self.drop_faint(&mut out, img.dim());
        out.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        out
    }

    /// Drops detections whose mass per disc pixel inside the picture is below
    /// [`MIN_MASS_SHARE`] of the frame's median — as trackpy's `minmass`, but relative, so it
    /// needs no setting. Beads, hidden or not, carry their disc's contrast (127–135 k in a
    /// backlit 150-duo bed); what passes the shape tests with a fraction of it is a vote where
    /// a bead's outline meets the tube wall (12–21 k).
    fn drop_faint(&mut self, out: &mut Vec<Detection>, (h, w): (usize, usize)) {
        if out.len() < 5 {
            return;
        }
        let inside = |d: &Detection| {
            let n: usize = self
                .disc_runs((d.x, d.y), (w, h))
                .map(|r| r.end() + 1 - r.start())
                .sum();
            d.mass / n.max(1) as f64
        };
        let density: Vec<f64> = out.iter().map(inside).collect();
        let mut sorted = density.clone();
        let mid = sorted.len() / 2;
        let (_, median, _) = sorted.select_nth_unstable_by(mid, f64::total_cmp);
        let floor = MIN_MASS_SHARE * *median;
        let mut keep = density.iter().map(|&m| m >= floor);
        out.retain(|_| keep.next().unwrap_or(true));
    }

    /// Depth order: best matches first (nothing covers them); a bead overlapping one kept
    /// before it lies behind it and is refitted on what it shows outside the nearer discs,
    /// kept only if that still matches enough. Without this a bead mostly hidden borrows the
    /// shading of the one in front and its position wanders from frame to frame.
    fn behind_front_beads(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        t: &BeadTemplate,
        by_match: Vec<Detection>,
    ) -> Vec<Detection> {
        let mut kept: Vec<Detection> = Vec::with_capacity(by_match.len());
        let mut front: Vec<(f64, f64)> = Vec::new();
        for mut d in by_match {
            overlapping(&kept, (d.x, d.y), model.rim_radius, &mut front);
            if front.is_empty() {
                kept.push(d);
                continue;
            }
            let m = self
                .fit_behind(img, model, t, (d.x, d.y), &front)
                .filter(|m| m.match_fraction >= params.min_match - BEHIND_SLACK)
                .or_else(|| self.fit_behind_whole_only(img, model, params, t, (d.x, d.y), &kept));
            if let Some(m) = m {
                (d.x, d.y, d.match_fraction) = (m.x, m.y, m.match_fraction);
                kept.push(d);
            }
        }
        kept
    }

    /// Template fit from `at` on what a bead shows outside the nearer discs centred at
    /// `front` (their anti-aliased ring included), moving at most a quarter radius.
    fn fit_behind(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        t: &BeadTemplate,
        at: (f64, f64),
        front: &[(f64, f64)],
    ) -> Option<TemplateFit> {
        let r = model.rim_radius;
        let limits = FitLimits {
            front,
            front_r_px: r + 0.5,
            ..FitLimits::moving(0.25 * r)
        };
        t.fit(img, at, model.noise, &limits).ok()
    }

    /// The fallback when a bead fails with every overlapping detection masked: the order by
    /// match is unsure among beads that are all partly hidden (in backlit movies dark
    /// covers dark, and each matches on ≈ 0.95), so mask only the beads seen whole (match ≥
    /// [`WHOLE_MATCH`]); kept if it then matches on ≥ `min_match` and lands clear of every
    /// detection. `None` when no overlapping detection is less than whole.
    fn fit_behind_whole_only(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        t: &BeadTemplate,
        at: (f64, f64),
        kept: &[Detection],
    ) -> Option<TemplateFit> {
        let r = model.rim_radius;
        let near: Vec<&Detection> = kept.iter().filter(|k| overlaps(k, at, r)).collect();
        if near.iter().all(|k| k.match_fraction >= WHOLE_MATCH) {
            return None;
        }
        let whole: Vec<(f64, f64)> = near
            .iter()
            .filter(|k| k.match_fraction >= WHOLE_MATCH)
            .map(|k| (k.x, k.y))
            .collect();
        self.fit_behind(img, model, t, at, &whole)
            .filter(|m| m.match_fraction >= params.min_match && lands_clear(kept, m, params))
    }

    /// Vote peaks that left no detection near them (their fit slid onto the nearer bead that
    /// half hides them, or failed on its pixels): each is fitted again from its peak with the
    /// nearer beads' discs masked, as in [`Workspace::behind_front_beads`], and kept if it
    /// matches on ≥ `min_match` and lands clear of every detection. Strongest votes first.
    fn second_chance(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        t: &BeadTemplate,
        cands: &[(f64, f64, f32)],
        kept: &mut Vec<Detection>,
    ) {
        let r = model.rim_radius;
        let mut orphans: Vec<(f64, f64, f32)> = cands
            .iter()
            .copied()
            .filter(|&(x, y, v)| {
                v >= WEAK_VOTE * model.vote_ref
                    && kept
                        .iter()
                        .all(|k| !within(k.x - x, k.y - y, ORPHAN_CLEAR * params.diameter_px))
            })
            .collect();
        orphans.sort_by(|a, b| b.2.total_cmp(&a.2));
        let mut front: Vec<(f64, f64)> = Vec::new();
        let con = std::mem::take(&mut self.con);
        for (x, y, _) in orphans {
            overlapping(kept, (x, y), r, &mut front);
            if front.is_empty() {
                continue;
            }
            let m = self
                .fit_behind(img, model, t, (x, y), &front)
                .filter(|m| m.match_fraction >= params.min_match && lands_clear(kept, m, params))
                .or_else(|| self.fit_behind_whole_only(img, model, params, t, (x, y), kept));
            let Some(m) = m else {
                continue;
            };
            let mass = self.disc_mass(&con, (m.x, m.y), params.radius());
            kept.push(Detection::from_template(&m, mass, r));
        }
        self.con = con;
    }
}

/// Whether the offset (dx, dy) is shorter than `r` — `hypot(dx, dy) < r` without the call
/// (these scans run for every vote against every bead placed; hypot is a libm call).
#[inline]
pub(crate) fn within(dx: f64, dy: f64, r: f64) -> bool {
    r > 0.0 && dx * dx + dy * dy < r * r
}

/// Whether a point of `at` lies within `r` of `p`.
fn near(at: &[(f64, f64)], p: (f64, f64), r: f64) -> bool {
    at.iter().any(|&(x, y)| within(p.0 - x, p.1 - y, r))
}

/// Whether detection `k`'s disc (radius `r`) overlaps that of a bead at `at` by over a pixel.
fn overlaps(k: &Detection, at: (f64, f64), r: f64) -> bool {
    within(k.x - at.0, k.y - at.1, 2.0 * r - 1.0)
}

/// Centres of the detections of `kept` whose discs (radius `r`) overlap a bead at `at`:
/// the nearer beads that may hide it, into `front`.
fn overlapping(kept: &[Detection], at: (f64, f64), r: f64, front: &mut Vec<(f64, f64)>) {
    front.clear();
    front.extend(
        kept.iter()
            .filter(|k| overlaps(k, at, r))
            .map(|k| (k.x, k.y)),
    );
}

/// The best-matching of the fits `fit` from `n` starts at `r_px` around `at` that match on at
/// least `min_match` (of equal matches, the last).
fn best_fit_around(
    at: (f64, f64),
    r_px: f64,
    n: usize,
    min_match: f64,
    fit: impl Fn((f64, f64)) -> Result<TemplateFit, FitError>,
) -> Option<TemplateFit> {
    (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            (at.0 + r_px * a.cos(), at.1 + r_px * a.sin())
        })
        .filter_map(|start| fit(start).ok())
        .filter(|m| m.match_fraction >= min_match)
        .max_by(|a, b| a.match_fraction.total_cmp(&b.match_fraction))
}

/// Whether fit `m` lands at least the minimum separation from every detection of `kept`.
fn lands_clear(kept: &[Detection], m: &TemplateFit, params: &DetectParams) -> bool {
    let clear = params.min_separation * params.diameter_px;
    kept.iter().all(|k| !within(k.x - m.x, k.y - m.y, clear))
}

/// A vote, not weak, that neither fit places is fitted again from [`RING_STARTS`] starts
/// [`RING_START`] diameters around it (on the high-speed camera one start then lies within
/// the fit's reach, 6 px, of a centre up to 12 px away; on the rendered dark test run 0.12 d
/// left 8 more beads unfound, 0.22–0.25 d found none more) …
const RING_STARTS: usize = 6;
const RING_START: f64 = 0.18;
/// … unless a bead was placed within this many diameters of it.
const RING_CLEAR: f64 = 0.5;

/// A dark bead placed on a match in this range is fitted again from [`RESTARTS`] starts
/// [`RING_START`] diameters around it, and moved where a fit matches on [`RESTART_GAIN`]
/// more (on the rendered dark test run: recall 0.9947 → 0.9962; the range 0.75–0.95 or
/// 0.8–0.93 found the same beads, three starts 2 fewer; on bright beads, whose shading tells
/// the front bead from the one behind, nothing changed, so they are not refitted).
const RESTART_MATCH: (f64, f64) = (0.85, 0.95);
const RESTARTS: usize = 4;
const RESTART_GAIN: f64 = 0.05;

/// Least mass per disc pixel of a detection, as a share of the frame's median.
const MIN_MASS_SHARE: f64 = 0.5;

/// A detection matching on this share of its disc is seen whole: nothing hides it.
const WHOLE_MATCH: f64 = 0.97;

/// A candidate's fit that comes this close (in diameters) to a bead already placed, once its
/// robust passes begin, is placing that bead again.
const CLAIMED: f64 = 0.15;

/// A vote closer than this (diameters) to a bead already placed and seen whole is not fitted:
/// a bead centred there would be hidden on more than 55 % of its disc (0.4 d: 50 %).
const INSIDE_WHOLE: f64 = 0.35;

/// A vote weaker than this share of the reference vote is weak: it gets no outline fit after
/// a failed template fit and no second chance (on the high-speed benchmark every bead a second
/// chance found had ≥ 0.21, and 96 % of its fits, a quarter of the frame's, were on weaker
/// votes, none of which found a bead) ...
const WEAK_VOTE: f32 = 0.2;

/// ... and is not fitted this close (diameters) to a bead already placed: on the high-speed
/// benchmark such fits (a sixth of the frame's) found a bead once in 400 (a bead centred
/// there is mostly hidden).
const WEAK_INSIDE: f64 = 0.45;

/// A template fit from a vote that diverged this close (diameters) to a bead already placed
/// gets no outline fit (the gap between touching beads lies at 0.5–0.58 d from them).
const DIVERGED_NEAR: f64 = 0.5;

/// A vote peak this far (in diameters) from every detection gets a second chance, unless it
/// is weak ([`WEAK_VOTE`]).
const ORPHAN_CLEAR: f64 = 0.35;

/// Detects the beads of one frame with fresh buffers (see [`Workspace::detect`] to reuse them).
pub fn detect(img: &Array2<f32>, model: &BeadModel, params: &DetectParams) -> Vec<Detection> {
    Workspace::default().detect(img, model, params)
}

/// Adds `wgt` bilinearly at the half-resolution point (u, v) of the `hw × hh` accumulator;
/// false (nothing added) when the point falls off it. Always inlined, into the voting loop's
/// SIMD build (called, it is a baseline function behind a `vzeroupper`: 2 % of the detection).
#[inline(always)]
fn splat(acc: &mut [f32], (hw, hh): (usize, usize), (u, v): (f32, f32), wgt: f32) -> bool {
    if u < 0.0 || v < 0.0 {
        return false;
    }
    let (iu, iv) = (u as usize, v as usize);
    if iu + 1 >= hw || iv + 1 >= hh {
        return false;
    }
    let (fu, fv) = (u - iu as f32, v - iv as f32);
    let o = iv * hw + iu;
    acc[o] += wgt * (1.0 - fu) * (1.0 - fv);
    acc[o + 1] += wgt * fu * (1.0 - fv);
    acc[o + hw] += wgt * (1.0 - fu) * fv;
    acc[o + hw + 1] += wgt * fu * fv;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_fit_recovers_offset_and_radius() {
        let n = 24;
        let dirs: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                (a.cos(), a.sin())
            })
            .collect();
        // Rim of radius 16 centred at (0.4, -0.3) seen from the origin, two outliers.
        let mut r: Vec<f64> = dirs
            .iter()
            .map(|&(c, s)| 16.0 + 0.4 * c - 0.3 * s)
            .collect();
        r[3] -= 5.0;
        r[10] += 4.0;
        let w = vec![1.0; n];
        let (dx, dy, rho, inl) = robust_circle(&dirs, &r, &w, 16.0, &mut Vec::new()).unwrap();
        assert!((dx - 0.4).abs() < 1e-9 && (dy + 0.3).abs() < 1e-9 && (rho - 16.0).abs() < 1e-9);
        assert_eq!(inl, n - 2);
    }

    /// A ray's profile (samples every 0.5 px from `r0`, interpolated linearly between pixel
    /// centres) across the edge at `edge` of a disc whose level, d px inside the edge, is
    /// `limb + rise √d`, on an outside level of 0.1; pixels are box averages.
    fn edge_profile(edge: f64, limb: f64, rise: f64, r0: f64) -> Vec<f32> {
        let level = |r: f64| {
            if r < edge {
                limb + rise * (edge - r).sqrt()
            } else {
                0.1
            }
        };
        let pixel = |p: f64| {
            (0..400)
                .map(|i| level(p - 0.5 + (i as f64 + 0.5) / 400.0))
                .sum::<f64>()
                / 400.0
        };
        (0..40)
            .map(|j| {
                let r = r0 + 0.5 * j as f64;
                let (p, f) = (r.floor(), r - r.floor());
                (pixel(p) * (1.0 - f) + pixel(p + 1.0) * f) as f32
            })
            .collect()
    }

    /// An anti-aliased step with a flat inside is placed at its edge whatever its height and
    /// sub-pixel position (to 0.002 px); one whose inside brightens as √d away from the edge
    /// (a limb's shading) within 0.1 px — the extrapolation along √d puts it 0.02–0.08 px
    /// out on this profile (a straight line would put it within 0.03 px; on shaded beads in
    /// two dimensions both err by tenths of a pixel per ray, docs/tracking.md, run O).
    #[test]
    fn clean_step_places_an_antialiased_edge() {
        for edge in [20.1, 20.35, 20.6, 20.85] {
            for limb in [0.25, 0.4, 0.9] {
                let prof = edge_profile(edge, limb, 0.0, 10.0);
                let (r, step) = clean_step(&prof, 10.0, edge + 0.2, 0.01).expect("a clean step");
                assert!((r - edge).abs() < 0.002, "flat {limb}: {r} for {edge}");
                assert!((step - (limb - 0.1)).abs() < 0.01, "step {step}");
            }
            for rise in [0.05, 0.1] {
                let prof = edge_profile(edge, 0.4, rise, 10.0);
                let (r, _) = clean_step(&prof, 10.0, edge + 0.2, 0.01).expect("a clean step");
                assert!((r - edge).abs() < 0.1, "√d rise {rise}: {r} for {edge}");
            }
        }
    }

    /// The disc's mass counts each pixel with dx² + dy² ≤ r² once, inside the picture only:
    /// against a brute-force count over the square, whole and clipped at two edges.
    #[test]
    fn disc_mass_counts_the_disc_pixels_inside_the_picture() {
        let (w, h) = (60usize, 40usize);
        let con = Contrast {
            data: (0..w * h).map(|k| (k % 7) as f32 * 0.01).collect(),
            w,
            h,
        };
        let mut ws = Workspace::default();
        for (c, radius) in [((30.2, 19.7), 8.5), ((2.4, 3.6), 6.0), ((58.0, 38.4), 4.3)] {
            let got = ws.disc_mass(&con, c, radius);
            let (ix, iy) = (c.0.round() as i64, c.1.round() as i64);
            let ri = radius.ceil() as i64;
            let mut want = 0.0f64;
            for dy in -ri..=ri {
                for dx in -ri..=ri {
                    let (x, y) = (ix + dx, iy + dy);
                    let inside = (dx * dx + dy * dy) as f64 <= radius * radius;
                    if inside && x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                        want += f64::from(con.data[y as usize * w + x as usize]);
                    }
                }
            }
            assert!(
                (got - 255.0 * want).abs() < 1e-9 * got.abs().max(1.0),
                "{c:?}: {got} vs {}",
                255.0 * want
            );
        }
    }

    #[test]
    fn single_disc_is_found_at_its_centre() {
        let (h, w) = (80, 120);
        let (cx, cy, r) = (57.3, 38.6, 16.0);
        let img = Array2::from_shape_fn((h, w), |(y, x)| {
            // 4×4 supersampled disc, 0.1 on 0.8.
            let mut cov = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let px = x as f64 - 0.375 + 0.25 * f64::from(sx);
                    let py = y as f64 - 0.375 + 0.25 * f64::from(sy);
                    if (px - cx).powi(2) + (py - cy).powi(2) <= r * r {
                        cov += 1.0 / 16.0;
                    }
                }
            }
            (0.1 + 0.7 * cov) as f32
        });
        let params = DetectParams::new(2.0 * r);
        let model = BeadModel::estimate(&[&img], None, true, &params).unwrap();
        assert_eq!(model.polarity, Polarity::Bright);
        let d = detect(&img, &model, &params);
        assert_eq!(d.len(), 1, "{d:?}");
        assert!(
            (d[0].x - cx).abs() < 0.05 && (d[0].y - cy).abs() < 0.05,
            "{:?}",
            d[0]
        );
        assert!((d[0].radius - r).abs() < 0.6);
        // 8-bit grey levels × px: 0.7 × 255 × π r².
        let ideal = 0.7 * 255.0 * std::f64::consts::PI * r * r;
        assert!((d[0].mass / ideal - 1.0).abs() < 0.1, "{}", d[0].mass);
    }
}
