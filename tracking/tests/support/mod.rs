//! Test support: a synthetic bead-movie generator with exact ground truth, and the scorer that
//! compares tracks against it. Shared by the tracking tests and the trackpy benchmark
//! (`tracking/benches/track_vs_trackpy.rs` includes this file).
//!
//! The scene is a dense bed in the tube: a hexagonal front layer of touching beads (gap
//! `gap_px`, one row touching the tube wall, some sites left empty), a second layer behind it
//! (seen through the gaps and the empty sites, so partly hidden by the front beads), a bed that
//! expands and contracts along the axis (its front moves by tens of px), a small wobble of every
//! bead, and free beads above the bed moving fast. Beads are shaded spheres (ambient +
//! Lambert + a Phong specular highlight up and to the left), 4×4 supersampled, painted far to
//! near, with Gaussian noise and 8-bit quantisation. The truth is each bead's exact centre,
//! velocity and visible fraction (occlusion by nearer beads and the picture's edges).

#![allow(dead_code)]

use fluidbed_tracking::camera::{Camera, Polarity};
use ndarray::Array2;
use rayon::prelude::*;

/// Small deterministic RNG (xorshift64*) with a Gaussian.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    pub fn gauss(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// One bead's motion: reference centre (px), depth (px behind the nearest layer), wobble, drift.
#[derive(Debug, Clone)]
pub struct Bead {
    pub x0: f64,
    pub y0: f64,
    pub depth: f64,
    /// Wobble amplitude (px), angular frequency (rad/frame) and phase, in x and y.
    pub wobble: [(f64, f64, f64); 2],
    /// Constant drift (px/frame), for free beads.
    pub drift: (f64, f64),
    /// True when the bed's expansion carries the bead.
    pub in_bed: bool,
}

/// A synthetic movie.
#[derive(Debug, Clone)]
pub struct Scene {
    pub camera: Camera,
    pub polarity: Polarity,
    pub frames: usize,
    /// Noise σ on the 0–1 grey scale (before 8-bit quantisation).
    pub noise: f64,
    pub beads: Vec<Bead>,
    /// Bed expansion: x(t) = bed_x0 + (x0 − bed_x0)·(1 + amp·(1 − cos(ω t + φ))/2).
    pub bed_x0: f64,
    pub expansion: (f64, f64, f64),
    pub seed: u64,
}

/// Ground truth of one bead in one frame.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub frame: usize,
    pub id: usize,
    pub x: f64,
    pub y: f64,
    /// Velocity (px/frame).
    pub vx: f64,
    pub vy: f64,
    pub visible: f64,
}

/// Scene options.
#[derive(Debug, Clone, Copy)]
pub struct SceneSpec {
    pub camera_preset: &'static str,
    pub polarity: Polarity,
    pub frames: usize,
    pub seed: u64,
    /// Bed length along the axis (px).
    pub bed_len_px: f64,
    /// Gap between neighbouring front beads (px).
    pub gap_px: f64,
    /// Fraction of front-layer sites left empty.
    pub vacancy: f64,
    /// Number of free beads above the bed.
    pub free: usize,
    /// Peak speed of the bed front (px/frame).
    pub front_speed: f64,
    pub noise: f64,
}

impl SceneSpec {
    /// The high-speed camera's dense bed: ≈ 150 beads of ≈ 33 px.
    pub fn high_speed(polarity: Polarity) -> Self {
        SceneSpec {
            camera_preset: "high-speed",
            polarity,
            frames: 30,
            seed: 7,
            bed_len_px: 640.0,
            gap_px: 1.0,
            vacancy: 0.12,
            free: 8,
            front_speed: 4.0,
            noise: 0.012,
        }
    }

    /// The trackpy benchmark's scene (`benches/track_vs_trackpy.rs`): the high-speed bed,
    /// longer and with more free beads (≈ 110 beads ≥ 50 % visible per frame).
    pub fn benchmark(polarity: Polarity) -> Self {
        SceneSpec {
            bed_len_px: 760.0,
            free: 10,
            ..SceneSpec::high_speed(polarity)
        }
    }

    /// The conventional camera (≈ 22 px beads, 60 Hz, so larger steps per frame).
    pub fn conventional(polarity: Polarity) -> Self {
        SceneSpec {
            camera_preset: "conventional",
            bed_len_px: 520.0,
            front_speed: 5.0,
            ..Self::high_speed(polarity)
        }
    }
}

impl Scene {
    pub fn new(spec: SceneSpec) -> Self {
        let mut camera = Camera::preset(spec.camera_preset).expect("preset");
        camera.polarity = spec.polarity;
        let mut rng = Rng::new(spec.seed);
        let d = camera.bead_diameter_mm * camera.px_per_mm;
        let r = 0.5 * d;
        let tube_r = 0.5 * camera.tube_diameter_mm * camera.px_per_mm;
        let axis = camera.tube_axis_px;
        let sx = d + spec.gap_px;
        let sy = sx * 3f64.sqrt() / 2.0;
        let wobble_amp = 0.3 * spec.gap_px;
        let wob = |rng: &mut Rng| {
            [
                (wobble_amp, rng.range(0.2, 0.6), rng.range(0.0, 6.3)),
                (wobble_amp, rng.range(0.2, 0.6), rng.range(0.0, 6.3)),
            ]
        };
        let mut beads = Vec::new();
        // Front layer: hexagonal rows, the lowest row touching the tube wall (image bottom).
        let y_max = axis + tube_r - r - 0.3;
        let bed_x0 = 0.6 * r;
        let mut row = 0;
        loop {
            let y = y_max - row as f64 * sy;
            if y < axis - tube_r + r + 0.3 {
                break;
            }
            let off = if row % 2 == 1 { 0.5 * sx } else { 0.0 };
            let mut x = bed_x0 + off;
            while x < bed_x0 + spec.bed_len_px {
                if rng.uniform() >= spec.vacancy {
                    beads.push(Bead {
                        x0: x,
                        y0: y,
                        depth: 0.0,
                        wobble: wob(&mut rng),
                        drift: (0.0, 0.0),
                        in_bed: true,
                    });
                }
                x += sx;
            }
            row += 1;
        }
        // Back layer at the interstitial sites, deep enough not to touch the front beads.
        let back_depth = 0.85 * d;
        let n_front = beads.len();
        for b in 0..n_front {
            let (x, y) = (beads[b].x0, beads[b].y0);
            let (bx, by) = (x + 0.5 * sx, y - sy / 3.0);
            if by > axis - tube_r + r && bx < bed_x0 + spec.bed_len_px && rng.uniform() < 0.5 {
                beads.push(Bead {
                    x0: bx,
                    y0: by,
                    depth: back_depth,
                    wobble: wob(&mut rng),
                    drift: (0.0, 0.0),
                    in_bed: true,
                });
            }
        }
        // Free beads above the bed, one per lane so that they never meet.
        let lanes = ((2.0 * (tube_r - r)) / (d + 2.0)).floor().max(1.0) as usize;
        for k in 0..spec.free {
            let lane = k % lanes;
            let y = axis - tube_r + r + 1.0 + lane as f64 * (d + 2.0);
            let x = bed_x0
                + spec.bed_len_px
                + 3.0 * d
                + (k / lanes) as f64 * 6.0 * d
                + rng.range(0.0, 2.0 * d);
            beads.push(Bead {
                x0: x,
                y0: y,
                depth: 0.0,
                wobble: [(0.0, 0.0, 0.0); 2],
                drift: (rng.range(-6.0, 6.0), 0.0),
                in_bed: false,
            });
        }
        // Expansion whose front (at bed_len_px) peaks at `front_speed` px/frame.
        let omega = 0.15;
        let amp = 2.0 * spec.front_speed / (omega * spec.bed_len_px);
        Scene {
            camera,
            polarity: spec.polarity,
            frames: spec.frames,
            noise: spec.noise,
            beads,
            bed_x0,
            expansion: (amp, omega, rng.range(0.0, 6.3)),
            seed: spec.seed,
        }
    }

    pub fn diameter_px(&self) -> f64 {
        self.camera.bead_diameter_mm * self.camera.px_per_mm
    }

    /// Position (px) and velocity (px/frame) of bead `b` at frame `t`.
    pub fn state(&self, b: &Bead, t: f64) -> (f64, f64, f64, f64) {
        let (amp, om, ph) = self.expansion;
        let (mut x, mut vx) = (b.x0, 0.0);
        if b.in_bed {
            let s = 1.0 + amp * (1.0 - (om * t + ph).cos()) / 2.0;
            let ds = amp * om * (om * t + ph).sin() / 2.0;
            x = self.bed_x0 + (b.x0 - self.bed_x0) * s;
            vx = (b.x0 - self.bed_x0) * ds;
        }
        let [(ax, wx, px), (ay, wy, py)] = b.wobble;
        x += ax * (wx * t + px).sin() + b.drift.0 * t;
        vx += ax * wx * (wx * t + px).cos() + b.drift.0;
        let y = b.y0 + ay * (wy * t + py).sin() + b.drift.1 * t;
        let vy = ay * wy * (wy * t + py).cos() + b.drift.1;
        (x, y, vx, vy)
    }

    fn background(&self, y: f64) -> f64 {
        let cam = &self.camera;
        let tube_r = 0.5 * cam.tube_diameter_mm * cam.px_per_mm;
        let dy = (y - cam.tube_axis_px).abs();
        let q = (dy / tube_r).min(1.0);
        match self.polarity {
            Polarity::Bright if dy <= tube_r => 0.08 + 0.05 * (1.0 - q * q),
            Polarity::Bright if dy <= tube_r + 2.0 => 0.40,
            Polarity::Bright => 0.22,
            Polarity::Dark if dy <= tube_r => 0.85 - 0.10 * q * q,
            Polarity::Dark if dy <= tube_r + 2.0 => 0.30,
            Polarity::Dark => 0.55,
        }
    }

    fn shade(&self, nx: f64, ny: f64, depth: f64) -> f64 {
        let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
        let l = {
            let (a, b, c) = (-0.35f64, -0.35f64, 1.0f64);
            let n = (a * a + b * b + c * c).sqrt();
            (a / n, b / n, c / n)
        };
        let hv = {
            let (a, b, c) = (l.0, l.1, l.2 + 1.0);
            let n = (a * a + b * b + c * c).sqrt();
            (a / n, b / n, c / n)
        };
        let diffuse = (nx * l.0 + ny * l.1 + nz * l.2).max(0.0);
        let spec = (nx * hv.0 + ny * hv.1 + nz * hv.2).max(0.0).powi(60);
        let dim = 1.0 - 0.2 * (depth / self.diameter_px()).min(1.0);
        match self.polarity {
            Polarity::Bright => dim * (0.8 * (0.25 + 0.6 * diffuse)) + 0.7 * spec,
            Polarity::Dark => 0.10 + 0.12 * diffuse * dim + 0.8 * spec,
        }
    }

    /// Renders frame `t`: the 8-bit-quantised image (0–1) and the truth.
    pub fn render(&self, t: usize) -> (Array2<f32>, Vec<Truth>) {
        const SS: usize = 4;
        let (w, h) = (
            self.camera.width_px as usize,
            self.camera.height_px as usize,
        );
        let (sw, sh) = (w * SS, h * SS);
        let r = 0.5 * self.diameter_px();
        let states: Vec<(f64, f64, f64, f64)> =
            self.beads.iter().map(|b| self.state(b, t as f64)).collect();
        let mut order: Vec<usize> = (0..self.beads.len()).collect();
        order.sort_by(|&a, &b| self.beads[b].depth.total_cmp(&self.beads[a].depth));
        let sub = |i: usize| (i as f64 + 0.5) / SS as f64 - 0.5;
        let mut val = vec![0f32; sw * sh];
        let mut owner = vec![u32::MAX; sw * sh];
        val.par_chunks_mut(sw)
            .zip(owner.par_chunks_mut(sw))
            .enumerate()
            .for_each(|(sy, (vrow, orow))| {
                let y = sub(sy);
                let bgv = self.background(y) as f32;
                vrow.iter_mut().for_each(|v| *v = bgv);
                for &k in &order {
                    let (cx, cy, _, _) = states[k];
                    let dy = y - cy;
                    if dy.abs() > r {
                        continue;
                    }
                    let half = (r * r - dy * dy).sqrt();
                    let x_lo = (((cx - half + 0.5) * SS as f64 - 0.5).ceil().max(0.0)) as usize;
                    let x_hi = (((cx + half + 0.5) * SS as f64 - 0.5).floor()).min(sw as f64 - 1.0);
                    if x_hi < 0.0 {
                        continue;
                    }
                    for sx in x_lo..=(x_hi as usize) {
                        let dx = sub(sx) - cx;
                        if dx * dx + dy * dy <= r * r {
                            vrow[sx] = self.shade(dx / r, dy / r, self.beads[k].depth) as f32;
                            orow[sx] = k as u32;
                        }
                    }
                }
            });
        let mut rng = Rng::new(self.seed * 1_000_003 + t as u64);
        let mut img = Array2::<f32>::zeros((h, w));
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0f32;
                for j in 0..SS {
                    let row = &val[(y * SS + j) * sw + x * SS..(y * SS + j) * sw + x * SS + SS];
                    s += row.iter().sum::<f32>();
                }
                let v = f64::from(s) / (SS * SS) as f64 + self.noise * rng.gauss();
                img[[y, x]] = ((v.clamp(0.0, 1.0) * 255.0).round() / 255.0) as f32;
            }
        }
        let mut seen = vec![0usize; self.beads.len()];
        for &o in &owner {
            if o != u32::MAX {
                seen[o as usize] += 1;
            }
        }
        let disc = std::f64::consts::PI * r * r * (SS * SS) as f64;
        let truth = states
            .iter()
            .enumerate()
            .filter(|(_, s)| {
                s.0 >= -0.5 && s.0 < w as f64 - 0.5 && s.1 >= -0.5 && s.1 < h as f64 - 0.5
            })
            .map(|(id, s)| Truth {
                frame: t,
                id,
                x: s.0,
                y: s.1,
                vx: s.2,
                vy: s.3,
                visible: (seen[id] as f64 / disc).min(1.0),
            })
            .collect();
        (img, truth)
    }

    /// Every frame and the truth of all of them.
    pub fn render_all(&self) -> (Vec<Array2<f32>>, Vec<Truth>) {
        let mut frames = Vec::with_capacity(self.frames);
        let mut truth = Vec::new();
        for t in 0..self.frames {
            let (img, tr) = self.render(t);
            frames.push(img);
            truth.extend(tr);
        }
        (frames, truth)
    }
}

/// One tracked position to score (from fluidbed's rows or trackpy's).
#[derive(Debug, Clone, Copy)]
pub struct Obs {
    pub frame: usize,
    pub particle: usize,
    pub x: f64,
    pub y: f64,
    /// Velocity (m/s), NaN when the tracker gives none.
    pub u: f64,
    pub v: f64,
}

/// Issue 6's acceptance thresholds besides recall (each test states its recall bound).
pub const MIN_PRECISION: f64 = 0.99;
pub const MAX_RMS_PX: f64 = 0.3;
pub const MIN_LINK_ACCURACY: f64 = 0.99;

/// Accuracy against the truth.
#[derive(Debug, Clone, Copy, Default)]
pub struct Score {
    /// Truth beads scored (visible fraction ≥ `min_visible`), over all frames.
    pub truth: usize,
    pub found: usize,
    pub detections: usize,
    pub false_pos: usize,
    pub recall: f64,
    pub precision: f64,
    /// RMS of the 2-D position error (px), bias included, over scored beads.
    pub rms_px: f64,
    /// Mean error (px) in x and y.
    pub bias: (f64, f64),
    /// Median, 95th percentile and largest 2-D position error (px) over scored beads.
    pub err_pct: (f64, f64, f64),
    /// Partly hidden beads (min_visible ≤ visible < 0.95): count, recall, RMS (px).
    pub occluded: (usize, f64, f64),
    /// Output links between consecutive frames whose two ends are the same bead.
    pub links: usize,
    pub link_accuracy: f64,
    /// Truth bead-to-next-frame pairs that appear as an output link.
    pub link_recall: f64,
    /// RMS velocity error (m/s) and RMS true speed (m/s).
    pub vel_rms: f64,
    pub speed_rms: f64,
    /// Distinct tracks per scored truth bead (1 = no fragmentation).
    pub tracks_per_bead: f64,
}

impl Score {
    /// Panics unless recall ≥ `min_recall` and precision, RMS and link accuracy meet issue 6's
    /// thresholds ([`MIN_PRECISION`], [`MAX_RMS_PX`], [`MIN_LINK_ACCURACY`]).
    pub fn assert_meets(&self, min_recall: f64) {
        assert!(self.recall >= min_recall, "recall {}", self.recall);
        assert!(
            self.precision >= MIN_PRECISION,
            "precision {}",
            self.precision
        );
        assert!(self.rms_px <= MAX_RMS_PX, "RMS {} px", self.rms_px);
        assert!(
            self.link_accuracy >= MIN_LINK_ACCURACY,
            "link accuracy {}",
            self.link_accuracy
        );
    }
}

impl std::fmt::Display for Score {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "recall {:.4} ({}/{}), precision {:.4} ({} false of {}), RMS {:.3} px (bias {:+.3}, {:+.3}; median {:.3}, p95 {:.3}, max {:.2}), \
             occluded n={} recall {:.4} RMS {:.3} px, link accuracy {:.4} of {}, link recall {:.4}, \
             velocity RMS error {:.4} m/s (RMS speed {:.4} m/s), tracks/bead {:.3}",
            self.recall,
            self.found,
            self.truth,
            self.precision,
            self.false_pos,
            self.detections,
            self.rms_px,
            self.bias.0,
            self.bias.1,
            self.err_pct.0,
            self.err_pct.1,
            self.err_pct.2,
            self.occluded.0,
            self.occluded.1,
            self.occluded.2,
            self.link_accuracy,
            self.links,
            self.link_recall,
            self.vel_rms,
            self.speed_rms,
            self.tracks_per_bead
        )
    }
}

/// Scores `obs` against `truth`: a detection matches the nearest free truth bead (any
/// visibility) within `match_px`; recall, RMS and links are counted over beads at least
/// `min_visible` visible; a detection matching no bead is a false positive.
pub fn score(
    truth: &[Truth],
    obs: &[Obs],
    camera: &Camera,
    match_px: f64,
    min_visible: f64,
) -> Score {
    use std::collections::HashMap;
    let frames = truth
        .iter()
        .map(|t| t.frame)
        .chain(obs.iter().map(|o| o.frame))
        .max()
        .map_or(0, |m| m + 1);
    let mut by_frame_t: Vec<Vec<&Truth>> = vec![Vec::new(); frames];
    for t in truth {
        by_frame_t[t.frame].push(t);
    }
    let mut by_frame_o: Vec<Vec<&Obs>> = vec![Vec::new(); frames];
    for o in obs {
        by_frame_o[o.frame].push(o);
    }
    let mut s = Score::default();
    // (frame, particle) → truth id.
    let mut matched: HashMap<(usize, usize), usize> = HashMap::new();
    // (frame, truth id) → particle.
    let mut particle_of: HashMap<(usize, usize), usize> = HashMap::new();
    let (mut se, mut sx, mut sy, mut n_err) = (0.0, 0.0, 0.0, 0usize);
    let mut errs: Vec<f64> = Vec::new();
    let (mut occ_n, mut occ_found, mut occ_se) = (0usize, 0usize, 0.0);
    let (mut sv, mut ss, mut nv) = (0.0, 0.0, 0usize);
    let mut tracks_of: HashMap<usize, std::collections::HashSet<usize>> = HashMap::new();
    for f in 0..frames {
        let ts = &by_frame_t[f];
        let os = &by_frame_o[f];
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, o) in os.iter().enumerate() {
            for (j, t) in ts.iter().enumerate() {
                let d2 = (o.x - t.x).powi(2) + (o.y - t.y).powi(2);
                if d2 <= match_px * match_px {
                    pairs.push((d2, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut used_o, mut used_t) = (vec![false; os.len()], vec![false; ts.len()]);
        for (d2, i, j) in pairs {
            if used_o[i] || used_t[j] {
                continue;
            }
            used_o[i] = true;
            used_t[j] = true;
            let (o, t) = (os[i], ts[j]);
            matched.insert((f, o.particle), t.id);
            particle_of.insert((f, t.id), o.particle);
            if t.visible >= min_visible {
                se += d2;
                errs.push(d2.sqrt());
                sx += o.x - t.x;
                sy += o.y - t.y;
                n_err += 1;
                if t.visible < 0.95 {
                    occ_found += 1;
                    occ_se += d2;
                }
                tracks_of.entry(t.id).or_default().insert(o.particle);
                if o.u.is_finite() {
                    let (ut, vt) = camera.velocity_to_tube(t.vx, t.vy);
                    sv += (o.u - ut).powi(2) + (o.v - vt).powi(2);
                    ss += ut * ut + vt * vt;
                    nv += 1;
                }
            }
        }
        s.detections += os.len();
        s.false_pos += used_o.iter().filter(|u| !**u).count();
        for t in ts.iter().filter(|t| t.visible >= min_visible) {
            s.truth += 1;
            if t.visible < 0.95 {
                occ_n += 1;
            }
        }
    }
    s.found = n_err;
    s.recall = n_err as f64 / s.truth.max(1) as f64;
    s.precision = (s.detections - s.false_pos) as f64 / s.detections.max(1) as f64;
    s.rms_px = (se / n_err.max(1) as f64).sqrt();
    s.bias = (sx / n_err.max(1) as f64, sy / n_err.max(1) as f64);
    errs.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        errs.get(((errs.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    s.err_pct = (pct(0.5), pct(0.95), pct(1.0));
    s.occluded = (
        occ_n,
        occ_found as f64 / occ_n.max(1) as f64,
        (occ_se / occ_found.max(1) as f64).sqrt(),
    );
    // Links: consecutive observations of one particle.
    let mut by_particle: HashMap<usize, Vec<&Obs>> = HashMap::new();
    for o in obs {
        by_particle.entry(o.particle).or_default().push(o);
    }
    let (mut links, mut good) = (0usize, 0usize);
    for v in by_particle.values_mut() {
        v.sort_by_key(|o| o.frame);
        for w in v.windows(2) {
            if let (Some(a), Some(b)) = (
                matched.get(&(w[0].frame, w[0].particle)),
                matched.get(&(w[1].frame, w[1].particle)),
            ) {
                links += 1;
                if a == b {
                    good += 1;
                }
            }
        }
    }
    s.links = links;
    s.link_accuracy = good as f64 / links.max(1) as f64;
    let visible: HashMap<(usize, usize), f64> =
        truth.iter().map(|t| ((t.frame, t.id), t.visible)).collect();
    let (mut pairs, mut kept) = (0usize, 0usize);
    for t in truth.iter().filter(|t| t.visible >= min_visible) {
        if visible
            .get(&(t.frame + 1, t.id))
            .is_some_and(|&v| v >= min_visible)
        {
            pairs += 1;
            if let (Some(p), Some(q)) = (
                particle_of.get(&(t.frame, t.id)),
                particle_of.get(&(t.frame + 1, t.id)),
            ) {
                if p == q {
                    kept += 1;
                }
            }
        }
    }
    s.link_recall = kept as f64 / pairs.max(1) as f64;
    s.vel_rms = (sv / nv.max(1) as f64).sqrt();
    s.speed_rms = (ss / nv.max(1) as f64).sqrt();
    s.tracks_per_bead =
        tracks_of.values().map(|v| v.len()).sum::<usize>() as f64 / tracks_of.len().max(1) as f64;
    s
}

/// fluidbed's rows as observations.
pub fn obs_of_rows(rows: &[fluidbed_tracking::tracks::TrackRow]) -> Vec<Obs> {
    rows.iter()
        .map(|r| Obs {
            frame: r.frame,
            particle: r.particle,
            x: r.x,
            y: r.y,
            u: r.u_m_s,
            v: r.v_m_s,
        })
        .collect()
}

/// 8-bit grey bytes of a 0–1 frame.
pub fn to_u8(img: &Array2<f32>) -> Vec<u8> {
    img.iter()
        .map(|&v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
        .collect()
}

/// Writes frames as `frame_00000.png` … into `dir`, removing the `frame_*.png` already there.
pub fn write_png_frames(dir: &std::path::Path, frames: &[Array2<f32>]) {
    std::fs::create_dir_all(dir).expect("frame dir");
    // A longer movie written here before would leave its later frames behind, and a reader of
    // the folder would take them as part of this one.
    for entry in std::fs::read_dir(dir).expect("frame dir").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("frame_") && name.ends_with(".png") {
            std::fs::remove_file(entry.path()).expect("old frame");
        }
    }
    for (i, f) in frames.iter().enumerate() {
        let (h, w) = f.dim();
        image::save_buffer(
            dir.join(format!("frame_{i:05}.png")),
            &to_u8(f),
            w as u32,
            h as u32,
            image::ExtendedColorType::L8,
        )
        .expect("png");
    }
}

/// The `*.png` frames of `dir` in name order as 0–1 grey (what [`write_png_frames`] wrote).
pub fn read_png_frames(dir: &std::path::Path) -> Vec<Array2<f32>> {
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .expect("frames dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let img = image::open(f).expect("png").to_luma32f();
            let (w, h) = (img.width() as usize, img.height() as usize);
            Array2::from_shape_vec((h, w), img.into_raw()).expect("shape")
        })
        .collect()
}

/// Writes frames as a Motion-JPEG AVI (RIFF, one video stream, idx1 index), the container
/// cameras and OpenCV write, without needing OpenCV to write it.
pub fn write_mjpeg_avi(path: &std::path::Path, frames: &[Array2<f32>], fps: u32) {
    let (h, w) = frames[0].dim();
    let jpegs: Vec<Vec<u8>> = frames
        .iter()
        .map(|f| {
            let mut buf = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 95)
                .encode(&to_u8(f), w as u32, h as u32, image::ExtendedColorType::L8)
                .expect("jpeg");
            buf
        })
        .collect();
    let le = |v: u32| v.to_le_bytes();
    let chunk = |id: &[u8; 4], data: &[u8]| {
        let mut c = id.to_vec();
        c.extend(le(data.len() as u32));
        c.extend(data);
        if data.len() % 2 == 1 {
            c.push(0);
        }
        c
    };
    let list = |kind: &[u8; 4], body: &[u8]| {
        let mut d = kind.to_vec();
        d.extend(body);
        chunk(b"LIST", &d)
    };
    let n = frames.len() as u32;
    let max = jpegs.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let mut avih = Vec::new();
    for v in [
        1_000_000 / fps,
        max * fps,
        0,
        0x10,
        n,
        0,
        1,
        max,
        w as u32,
        h as u32,
        0,
        0,
        0,
        0,
    ] {
        avih.extend(le(v));
    }
    let mut strh = b"vidsMJPG".to_vec();
    for v in [0u32, 0, 0, 1, fps, 0, n, max, u32::MAX, 0] {
        strh.extend(le(v));
    }
    for v in [0u16, 0, w as u16, h as u16] {
        strh.extend(v.to_le_bytes());
    }
    let mut strf = Vec::new();
    strf.extend(le(40));
    strf.extend(le(w as u32));
    strf.extend(le(h as u32));
    strf.extend(1u16.to_le_bytes());
    strf.extend(24u16.to_le_bytes());
    strf.extend(b"MJPG");
    for v in [(w * h * 3) as u32, 0, 0, 0, 0] {
        strf.extend(le(v));
    }
    let strl = list(
        b"strl",
        &[chunk(b"strh", &strh), chunk(b"strf", &strf)].concat(),
    );
    let hdrl = list(b"hdrl", &[chunk(b"avih", &avih), strl].concat());
    let mut movi_body = Vec::new();
    let mut idx = Vec::new();
    for j in &jpegs {
        let offset = 4 + movi_body.len() as u32; // from the 'movi' fourcc
        idx.extend(b"00dc");
        idx.extend(le(0x10));
        idx.extend(le(offset));
        idx.extend(le(j.len() as u32));
        movi_body.extend(chunk(b"00dc", j));
    }
    let movi = list(b"movi", &movi_body);
    let mut riff = b"AVI ".to_vec();
    riff.extend(hdrl);
    riff.extend(movi);
    riff.extend(chunk(b"idx1", &idx));
    std::fs::write(path, chunk(b"RIFF", &riff)).expect("avi");
}

/// The rows of a renderer's `truth.csv` as scorer truth: velocity from m/s back to px/frame
/// (the inverse of `Camera::velocity_to_tube`, linear in the image displacement).
pub fn truth_of_rows(rows: &[fluidbed_tracking::truth::TruthRow], camera: &Camera) -> Vec<Truth> {
    let (ax, tx) = camera.velocity_to_tube(1.0, 0.0);
    let (ay, ty) = camera.velocity_to_tube(0.0, 1.0);
    let det = ax * ty - ay * tx;
    rows.iter()
        .map(|r| {
            let (u, v) = (r.u_m_s, r.v_m_s);
            Truth {
                frame: r.frame as usize,
                id: r.particle as usize,
                x: r.x,
                y: r.y,
                vx: (u * ty - v * ay) / det,
                vy: (ax * v - tx * u) / det,
                visible: r.visible_fraction,
            }
        })
        .collect()
}
