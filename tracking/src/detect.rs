//! Bead detection for large (≈ 20–40 px) touching beads, bright on dark or dark on light.
//!
//! 1. Background model ([`BeadModel`]): the tube's transverse brightness profile (a low — or,
//!    for dark beads, high — percentile along the tube axis over a few frames), which removes the
//!    tube walls and uneven lighting without needing the beads to move; and the frame's noise
//!    level and typical rim contrast, so every threshold is relative (normalisation).
//! 2. Candidates: gradient voting (fast radial symmetry). Every pixel on a rim votes, with its
//!    gradient magnitude, for the point one bead radius along its gradient (inward for bright
//!    beads, outward for dark ones); votes pile up at bead centres whether or not the beads
//!    touch, and nowhere else. Votes are splatted into a half-resolution accumulator, smoothed
//!    with a separable binomial, and its local maxima kept at a minimum separation
//!    (0.7 diameters by default).
//! 3. Sub-pixel refinement on the rim, not the interior: rays from the candidate; on each, the
//!    sub-pixel position of the steepest bead→background step; a robust, strength-weighted
//!    least-squares circle through those rim points (rays that meet a touching or occluding
//!    neighbour, or the picture's edge, drop out as outliers). The specular highlight lies
//!    inside the disc, away from the rim, so it does not bias the centre.
//! 4. Quality: `mass` = background-subtracted brightness integrated over the disc (8-bit grey
//!    levels × px), and the fraction of the rim that was seen.

use crate::camera::Polarity;
use ndarray::Array2;

/// Detector parameters. Lengths in px of the picture.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectParams {
    /// Bead diameter in the picture (px). Paper: 4.8 mm × ≈ 6.9 px/mm ≈ 33 px (high-speed).
    pub diameter_px: f64,
    /// Minimum centre-to-centre distance of two detections, in diameters (default 0.7: beads
    /// at different depths overlap in the picture).
    pub min_separation: f64,
    /// Rays cast to find the rim (default 32).
    pub rays: usize,
    /// Minimum fraction of the rays that must find the rim (default 0.35).
    pub min_rim_fraction: f64,
    /// Minimum vote, as a fraction of a typical bead's vote (default 0.2).
    pub min_vote: f64,
}

impl DetectParams {
    /// Defaults for beads of `diameter_px`.
    pub fn new(diameter_px: f64) -> Self {
        DetectParams {
            diameter_px,
            min_separation: 0.7,
            rays: 32,
            min_rim_fraction: 0.35,
            min_vote: 0.2,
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
}

impl BeadModel {
    /// Estimates the model from a few frames of the movie (the more the bed moves in them the
    /// better; 8 is plenty). `polarity: None` decides bright or dark from the frames.
    pub fn estimate(
        frames: &[&Array2<f32>],
        polarity: Option<Polarity>,
        horizontal: bool,
        params: &DetectParams,
    ) -> Option<Self> {
        let first = frames.first()?;
        let noise = noise_level(first);
        let polarity = match polarity {
            Some(p) => p,
            None => choose_polarity(frames, horizontal, noise, params),
        };
        let mut model = BeadModel {
            polarity,
            horizontal,
            profile: background_profile(frames, polarity, horizontal),
            noise,
            vote_ref: 0.0,
        };
        model.vote_ref = model.measure_vote_ref(frames, params);
        Some(model)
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
        (0.25 * std::f64::consts::TAU * params.radius()) as f32 * contrast
    }

    /// Typical rim step (0–1 grey) of a bead, from the reference vote.
    fn rim_ref(&self, params: &DetectParams) -> f32 {
        self.vote_ref / (std::f64::consts::TAU * params.radius()) as f32
    }

    fn measure_vote_ref(&self, frames: &[&Array2<f32>], params: &DetectParams) -> f32 {
        let floor = self.vote_floor(params);
        let mut ws = Workspace::default();
        let mut peaks = Vec::new();
        for f in frames {
            let cands = ws.candidates(f, self, params, None, floor);
            peaks.extend(cands.iter().map(|c| c.2));
        }
        if peaks.len() < 4 {
            return 4.0 * floor;
        }
        peaks.sort_by(f32::total_cmp);
        peaks[peaks.len() * 4 / 5].max(floor)
    }

    /// Background at row `y` and column `x` (px, fractional).
    #[inline]
    fn background(&self, x: f64, y: f64) -> f32 {
        let t = if self.horizontal { y } else { x };
        let n = self.profile.len();
        let t = t.clamp(0.0, (n - 1) as f64);
        let i = (t.floor() as usize).min(n.saturating_sub(2));
        let f = (t - i as f64) as f32;
        let a = self.profile[i];
        let b = self.profile.get(i + 1).copied().unwrap_or(a);
        a + f * (b - a)
    }
}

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
    (1.4826 * *m / 6f32.sqrt()).max(0.25 / 255.0)
}

/// The tube's background profile across the picture: per transverse line, a low (bright beads)
/// or high (dark beads) percentile of all pixels along the axis in all sample frames.
fn background_profile(frames: &[&Array2<f32>], polarity: Polarity, horizontal: bool) -> Vec<f32> {
    let (h, w) = frames[0].dim();
    let lines = if horizontal { h } else { w };
    let q = match polarity {
        Polarity::Bright => 0.05,
        Polarity::Dark => 0.95,
    };
    let mut buf = Vec::new();
    (0..lines)
        .map(|t| {
            buf.clear();
            for f in frames {
                if horizontal {
                    buf.extend(f.row(t).iter().copied());
                } else {
                    buf.extend(f.column(t).iter().copied());
                }
            }
            let k = ((buf.len() - 1) as f64 * q).round() as usize;
            *buf.select_nth_unstable_by(k, f32::total_cmp).1
        })
        .collect()
}

/// Bright or dark: whichever sign of gradient voting piles up the stronger peaks.
fn choose_polarity(
    frames: &[&Array2<f32>],
    horizontal: bool,
    noise: f32,
    params: &DetectParams,
) -> Polarity {
    let mut ws = Workspace::default();
    let score = |polarity: Polarity, ws: &mut Workspace| {
        let model = BeadModel {
            polarity,
            horizontal,
            profile: background_profile(frames, polarity, horizontal),
            noise,
            vote_ref: 0.0,
        };
        let floor = model.vote_floor(params);
        let mut total = 0.0f64;
        for f in frames.iter().take(3) {
            let mut v: Vec<f32> = ws
                .candidates(f, &model, params, None, floor)
                .iter()
                .map(|c| c.2)
                .collect();
            v.sort_by(|a, b| b.total_cmp(a));
            total += v.iter().take(30).map(|&x| f64::from(x)).sum::<f64>();
        }
        total
    };
    let bright = score(Polarity::Bright, &mut ws);
    let dark = score(Polarity::Dark, &mut ws);
    if dark > bright {
        Polarity::Dark
    } else {
        Polarity::Bright
    }
}

/// Reusable buffers for one thread of detection (hot loops allocate nothing after warm-up).
#[derive(Default)]
pub struct Workspace {
    acc: Vec<f32>,
    tmp: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    cands: Vec<(f64, f64, f32)>,
    profile: Vec<f32>,
    ray_r: Vec<f64>,
    ray_w: Vec<f64>,
    ray_c: Vec<(f64, f64)>,
    disc: Vec<(i32, i32)>,
    disc_r: f64,
}

impl Workspace {
    /// Bead candidates `(x, y, vote)` with vote ≥ `threshold`, strongest first, at least the
    /// minimum separation apart. `weight_cap` bounds one pixel's vote.
    fn candidates(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        weight_cap: Option<f32>,
        threshold: f32,
    ) -> &[(f64, f64, f32)] {
        self.vote(img, model, params, weight_cap);
        self.smooth(img.dim());
        self.peaks(img.dim(), params, threshold);
        &self.cands
    }

    /// Gradient voting into the half-resolution accumulator.
    fn vote(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        cap: Option<f32>,
    ) {
        let (h, w) = img.dim();
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        self.acc.clear();
        self.acc.resize(hw * hh, 0.0);
        self.gx.resize(w, 0.0);
        self.gy.resize(w, 0.0);
        if h < 3 || w < 3 {
            return;
        }
        let Some(data) = img.as_slice() else {
            return;
        };
        let s = model.sign();
        let sigma_g = 0.433 * model.noise;
        let thr = (4.0 * sigma_g).max(0.15 * 0.5 * model.rim_ref(params));
        let thr2 = thr * thr;
        let cap = cap.unwrap_or(f32::INFINITY);
        let rv = (params.radius() - 0.5) as f32;
        // Background gradient per line (the profile is constant along the tube).
        let bg = &model.profile;
        let bgrad = |t: usize| 0.5 * (bg[(t + 1).min(bg.len() - 1)] - bg[t.saturating_sub(1)]);
        for y in 1..h - 1 {
            let up = &data[(y - 1) * w..y * w];
            let mid = &data[y * w..(y + 1) * w];
            let dn = &data[(y + 1) * w..(y + 2) * w];
            let (gx, gy) = (&mut self.gx, &mut self.gy);
            for x in 1..w - 1 {
                gx[x] = 0.125
                    * ((up[x + 1] - up[x - 1])
                        + 2.0 * (mid[x + 1] - mid[x - 1])
                        + (dn[x + 1] - dn[x - 1]));
                gy[x] = 0.125
                    * ((dn[x - 1] + 2.0 * dn[x] + dn[x + 1])
                        - (up[x - 1] + 2.0 * up[x] + up[x + 1]));
            }
            if model.horizontal {
                let b = bgrad(y);
                gy[1..w - 1].iter_mut().for_each(|g| *g -= b);
            } else {
                for (x, g) in gx.iter_mut().enumerate().take(w - 1).skip(1) {
                    *g -= bgrad(x);
                }
            }
            for x in 1..w - 1 {
                let (ax, ay) = (gx[x], gy[x]);
                let g2 = ax * ax + ay * ay;
                if g2 <= thr2 {
                    continue;
                }
                let g = g2.sqrt();
                let k = s * rv / g;
                let tx = x as f32 + k * ax;
                let ty = y as f32 + k * ay;
                let u = (tx - 0.5) * 0.5;
                let v = (ty - 0.5) * 0.5;
                if u < 0.0 || v < 0.0 {
                    continue;
                }
                let (iu, iv) = (u as usize, v as usize);
                if iu + 1 >= hw || iv + 1 >= hh {
                    continue;
                }
                let (fu, fv) = (u - iu as f32, v - iv as f32);
                let wgt = g.min(cap);
                let o = iv * hw + iu;
                self.acc[o] += wgt * (1.0 - fu) * (1.0 - fv);
                self.acc[o + 1] += wgt * fu * (1.0 - fv);
                self.acc[o + hw] += wgt * (1.0 - fu) * fv;
                self.acc[o + hw + 1] += wgt * fu * fv;
            }
        }
    }

    /// Separable binomial [1 4 6 4 1]/16 on the accumulator.
    fn smooth(&mut self, (h, w): (usize, usize)) {
        let (hw, hh) = (w.div_ceil(2), h.div_ceil(2));
        self.tmp.clear();
        self.tmp.resize(hw * hh, 0.0);
        let k = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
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
        let sep = params.min_separation * params.diameter_px;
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
            self.disc = (-ri..=ri)
                .flat_map(|dy| (-ri..=ri).map(move |dx| (dx, dy)))
                .filter(|&(dx, dy)| f64::from(dx * dx + dy * dy) <= radius * radius)
                .collect();
            self.disc_r = radius;
        }
    }

    /// Refines one candidate on its rim; `None` when too little rim is seen.
    fn refine(
        &mut self,
        img: &Array2<f32>,
        model: &BeadModel,
        params: &DetectParams,
        start: (f64, f64),
    ) -> Option<Detection> {
        let radius = params.radius();
        let n = params.rays.max(8);
        self.ensure_rays(n, radius);
        let half = (0.25 * radius).max(3.5);
        let step = 0.5;
        let ns = (2.0 * half / step).round() as usize + 1;
        let min_step = (5.0 * 0.7 * model.noise).max(0.3 * model.rim_ref(params));
        let min_rays = ((params.min_rim_fraction * n as f64).ceil() as usize).max(6);
        let (mut cx, mut cy) = start;
        let mut fit = None;
        for _ in 0..3 {
            self.ray_r.clear();
            self.ray_w.clear();
            let mut used = Vec::with_capacity(n);
            for k in 0..n {
                let (c, s) = self.ray_c[k];
                if let Some((r, strength)) = rim_on_ray(
                    img,
                    model,
                    (cx, cy),
                    (c, s),
                    radius - half,
                    step,
                    ns,
                    &mut self.profile,
                ) {
                    if strength >= f64::from(min_step) {
                        self.ray_r.push(r);
                        self.ray_w.push(strength);
                        used.push(k);
                    }
                }
            }
            if used.len() < min_rays {
                return None;
            }
            let dirs: Vec<(f64, f64)> = used.iter().map(|&k| self.ray_c[k]).collect();
            let (dx, dy, rho, inliers) = robust_circle(&dirs, &self.ray_r, &self.ray_w)?;
            if inliers < min_rays {
                return None;
            }
            cx += dx;
            cy += dy;
            fit = Some((rho, inliers));
            if dx * dx + dy * dy < 0.01 {
                break;
            }
        }
        let (rho, inliers) = fit?;
        if !(0.75 * radius..=1.25 * radius).contains(&rho) {
            return None;
        }
        let (h, w) = img.dim();
        if !(cx > -0.5 && cy > -0.5 && cx < w as f64 - 0.5 && cy < h as f64 - 0.5) {
            return None;
        }
        let s = model.sign();
        let (ix, iy) = (cx.round() as i32, cy.round() as i32);
        let mut mass = 0.0f64;
        for &(dx, dy) in &self.disc {
            let (x, y) = (ix + dx, iy + dy);
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                let v = img[[y as usize, x as usize]];
                mass += f64::from(s * (v - model.background(f64::from(x), f64::from(y))));
            }
        }
        Some(Detection {
            x: cx,
            y: cy,
            mass: 255.0 * mass,
            radius: rho,
            rim_fraction: inliers as f64 / n as f64,
        })
    }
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

/// Bilinear sample of the sign-corrected, background-subtracted image; `None` outside.
#[inline]
fn sample(img: &Array2<f32>, model: &BeadModel, x: f64, y: f64) -> Option<f32> {
    let (h, w) = img.dim();
    if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
        return None;
    }
    let (ix, iy) = ((x as usize).min(w - 2), (y as usize).min(h - 2));
    let (fx, fy) = ((x - ix as f64) as f32, (y - iy as f64) as f32);
    let a = img[[iy, ix]];
    let b = img[[iy, ix + 1]];
    let c = img[[iy + 1, ix]];
    let d = img[[iy + 1, ix + 1]];
    let v = (a + fx * (b - a)) + fy * ((c + fx * (d - c)) - (a + fx * (b - a)));
    Some(model.sign() * (v - model.background(x, y)))
}

/// Sub-pixel radius of the steepest inside→outside drop along one ray and its step height.
#[allow(clippy::too_many_arguments)]
fn rim_on_ray(
    img: &Array2<f32>,
    model: &BeadModel,
    (cx, cy): (f64, f64),
    (c, s): (f64, f64),
    r0: f64,
    step: f64,
    ns: usize,
    prof: &mut Vec<f32>,
) -> Option<(f64, f64)> {
    prof.clear();
    for j in 0..ns {
        let r = r0 + step * j as f64;
        prof.push(sample(img, model, cx + r * c, cy + r * s)?);
    }
    // Drop across 2 px between 1-px means: D_j = (P[j-2]+P[j-1]) - (P[j+1]+P[j+2]).
    let d = |j: usize| f64::from((prof[j - 2] + prof[j - 1]) - (prof[j + 1] + prof[j + 2]));
    let (mut best, mut bj) = (f64::NEG_INFINITY, 0);
    for j in 2..ns - 2 {
        let v = d(j);
        if v > best {
            best = v;
            bj = j;
        }
    }
    if bj < 3 || bj > ns - 4 {
        return None; // the steepest drop is at the window's edge: no rim in the window
    }
    let (l, m, r) = (d(bj - 1), best, d(bj + 1));
    let den = l - 2.0 * m + r;
    let off = if den < 0.0 {
        (0.5 * (l - r) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Some((r0 + step * (bj as f64 + off), 0.5 * best))
}

/// Weighted least-squares circle r_k = ρ + δx cos φ_k + δy sin φ_k with outlier rejection;
/// returns (δx, δy, ρ, inliers).
fn robust_circle(dirs: &[(f64, f64)], r: &[f64], w: &[f64]) -> Option<(f64, f64, f64, usize)> {
    let mut inlier = vec![true; r.len()];
    let mut sol = None;
    for _ in 0..4 {
        let (mut m, mut b) = ([[0.0f64; 3]; 3], [0.0f64; 3]);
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
            .zip(&inlier)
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
        let threshold = model
            .vote_floor(params)
            .max(params.min_vote as f32 * model.vote_ref);
        let cap = model.rim_ref(params);
        let cands = self
            .candidates(img, model, params, Some(cap), threshold)
            .to_vec();
        let mut found: Vec<(Detection, f32)> = cands
            .iter()
            .filter_map(|&(x, y, v)| self.refine(img, model, params, (x, y)).map(|d| (d, v)))
            .collect();
        // Two candidates may converge on one bead: keep the one with more rim seen.
        found.sort_by(|a, b| {
            (b.0.rim_fraction, b.1)
                .partial_cmp(&(a.0.rim_fraction, a.1))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        suppress(&mut found, 0.5 * params.diameter_px, |d| (d.0.x, d.0.y));
        let mut out: Vec<Detection> = found.into_iter().map(|d| d.0).collect();
        out.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        out
    }
}

/// Detects the beads of one frame with fresh buffers (see [`Workspace::detect`] to reuse them).
pub fn detect(img: &Array2<f32>, model: &BeadModel, params: &DetectParams) -> Vec<Detection> {
    Workspace::default().detect(img, model, params)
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
        let (dx, dy, rho, inl) = robust_circle(&dirs, &r, &w).unwrap();
        assert!((dx - 0.4).abs() < 1e-9 && (dy + 0.3).abs() < 1e-9 && (rho - 16.0).abs() < 1e-9);
        assert_eq!(inl, n - 2);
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
