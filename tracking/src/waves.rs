//! Bed waves from the solids-fraction field φ(z, t) (`phi_field.rs`): the quantities of the
//! paper's Table 3 — average bed height H, average upward and downward celerities of the bed's
//! top c_up and c_down, average plug length λ — and the frequency of the top's oscillation
//! (≈ 1.5 Hz in the paper, Section III.A). Simulation and image analysis feed the same field.
//!
//! - H(t): [`crate::phi_field::bed_height_m`] per frame (the simulator's definition, so bed.csv agrees).
//! - c_up, c_down: H(t) is lightly smoothed ([`smooth_series`]), cut into rising and falling
//!   legs between turning points found with a hysteresis of `min_swing_m` ([`top_celerities`]);
//!   c_up = Σ rise / Σ rising time over the rising legs, c_down likewise (negative, as Table 3);
//!   the top's swing = Σ rise / number of rising legs.
//!   Why: the mean of the frame-to-frame derivative counts every jitter of one frame as a rise
//!   and a fall, so it grows with frame noise; the height gained over a whole leg does not, and
//!   for H = H0 + A sin 2πft it is exactly 2A per half period, c = ±4Af.
//! - Plugs: dense runs of φ inside the bed (bins below H(t)) bounded by dilute gaps
//!   ([`detect_plugs`]); edges where φ crosses the threshold, interpolated between bin centres.
//!   λ = mean plug length over all detections.
//! - Top frequency: peak of the periodogram of the top's rate dH/dt (the detrended,
//!   Hann-windowed H(t)'s power × f², [`top_frequency_hz`]), a direct DFT on a fine frequency
//!   grid with parabolic refinement: the rises and falls as plugs pass, not the slow drift.

use crate::phi_field::PhiField;
use std::f64::consts::PI;

/// Parameters of the bed-wave analysis. `Default` is for the paper's beds (d = 4.8 mm spheres,
/// top oscillating at ≈ 1.5 Hz, plugs of order D = 25.4 mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveParams {
    /// Sphere diameter d (m) [4.8e-3, the paper's]: the bed height's smoothing window and the
    /// lower bound of its bulk region (`bed_height_m`).
    pub sphere_diameter_m: f64,
    /// Width of the centred moving average applied to H(t) before the celerities (s) [0.05:
    /// removes one-frame jitter; attenuates a 1.5 Hz oscillation by only 1 %].
    pub smooth_s: f64,
    /// Hysteresis of the turning points of H(t) (m) [2.4e-3 = d/2: a change of the top by less
    /// than half a sphere is one element arriving or leaving, not a wave].
    pub min_swing_m: f64,
    /// Lowest frequency searched for the top's oscillation (Hz) [0.2: below it is the slow
    /// drift of a record of tens of seconds, not the plug passage at ≈ 1.5 Hz].
    pub min_frequency_hz: f64,
    /// Highest frequency searched (Hz) [10, or the Nyquist frequency if lower].
    pub max_frequency_hz: f64,
    /// φ above which a bin is dense (part of a plug; then every gap below it separates plugs)
    /// [None: [`plug_threshold`] — the midpoint between the 10th and 90th percentiles of φ
    /// inside the bed over the record, so the edge of a plug is where φ is halfway between gap
    /// and plug whatever the calibration of φ (images, simulation)].
    pub plug_phi: Option<f64>,
    /// Smallest 90th − 10th percentile spread of φ inside the bed for plugs to be sought when
    /// `plug_phi` is None (–) [0.15: above the bin-to-bin scatter of a packed bed on bins of d
    /// (≈ 0.10 in the simulated settled duo150 and trio200 beds), below the plug/gap contrast
    /// of a plugging bed (≈ 0.3: plugs near packing, gaps of a few tenths)].
    pub min_contrast: f64,
    /// Shortest plug (m) [4.8e-3 = d: a plug holds at least one element].
    pub min_plug_m: f64,
    /// The layer of this thickness on the distributor (m) is no gap: a dense run needs a
    /// dilute bin above it to be a plug [4.8e-3 = d: the first layer of spheres on the
    /// distributor is less dense than the bulk (wall ordering: φ ≈ 0.33–0.40 against ≈ 0.45),
    /// which would otherwise make a settled bed one long plug].
    pub bottom_margin_m: f64,
    /// How many of the highest sphere centres make the grains' top ([`grain_top_m`], for a
    /// run's spheres) [5: the level of the highest grains, the edge an image of the bed shows;
    /// five average out a lone grain above it].
    pub grain_top_spheres: usize,
}

impl Default for WaveParams {
    fn default() -> Self {
        WaveParams {
            sphere_diameter_m: 4.8e-3,
            smooth_s: 0.05,
            min_swing_m: 2.4e-3,
            min_frequency_hz: 0.2,
            max_frequency_hz: 10.0,
            plug_phi: None,
            min_contrast: 0.15,
            min_plug_m: 4.8e-3,
            bottom_margin_m: 4.8e-3,
            grain_top_spheres: 5,
        }
    }
}

/// One plug seen in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plug {
    /// Frame time (s).
    pub time_s: f64,
    /// Lower edge, from the distributor (m).
    pub z_lo_m: f64,
    /// Upper edge (m).
    pub z_hi_m: f64,
}

impl Plug {
    /// Length along the axis (m).
    pub fn length_m(&self) -> f64 {
        self.z_hi_m - self.z_lo_m
    }
}

/// Celerities of the bed's top from H(t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Celerities {
    /// Mean upward celerity over the rising legs (m/s, > 0); None without a full rising leg.
    pub c_up_m_s: Option<f64>,
    /// Mean downward celerity over the falling legs (m/s, < 0); None without a full falling leg.
    pub c_down_m_s: Option<f64>,
    /// Mean height gained per rising leg, the top's swing (m, > 0); None without a full
    /// rising leg. With the celerities it gives the period of a plug passage:
    /// swing/c_up + swing/|c_down|.
    pub swing_m: Option<f64>,
    /// Number of full rising legs.
    pub rises: usize,
    /// Number of full falling legs.
    pub falls: usize,
}

/// Result of [`analyse_waves`].
#[derive(Debug, Clone, PartialEq)]
pub struct WaveSummary {
    /// Frame times (s).
    pub times_s: Vec<f64>,
    /// Bed height per frame (m).
    pub height_m: Vec<f64>,
    /// Mean bed height H (m); NaN without frames.
    pub mean_height_m: f64,
    /// Celerities of the top.
    pub celerities: Celerities,
    /// Frequency of the top's oscillation (Hz); None for a record too short or a top that does
    /// not swing by `min_swing_m` at least twice.
    pub top_frequency_hz: Option<f64>,
    /// φ threshold the plugs were found with; None when the bed showed no plugs.
    pub plug_phi: Option<f64>,
    /// φ a gap between plugs must fall below (see [`PlugLevels`]).
    pub gap_phi: Option<f64>,
    /// Every plug in every frame.
    pub plugs: Vec<Plug>,
    /// Mean plug length λ (m); None without plugs.
    pub lambda_m: Option<f64>,
    /// Mean distance between the centres of neighbouring plugs of a frame (m).
    pub plug_spacing_m: Option<f64>,
}

/// Median step between consecutive times (s); None for fewer than two.
fn median_step(times_s: &[f64]) -> Option<f64> {
    let mut d: Vec<f64> = times_s.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// Centred moving average over `window_s` (in samples: the window over the median time step,
/// odd; narrowed symmetrically at the ends so no end is biased).
pub fn smooth_series(times_s: &[f64], values: &[f64], window_s: f64) -> Vec<f64> {
    let n = values.len();
    let Some(dt) = median_step(times_s).filter(|d| *d > 0.0) else {
        return values.to_vec();
    };
    let half = ((window_s / dt - 1.0) / 2.0).round().max(0.0) as usize;
    (0..n)
        .map(|i| {
            let h = half.min(i).min(n - 1 - i);
            values[i - h..=i + h].iter().sum::<f64>() / (2 * h + 1) as f64
        })
        .collect()
}

/// Indices of the turning points of `x` with hysteresis `swing`: a maximum is confirmed once `x`
/// has fallen `swing` below it, a minimum once it has risen `swing` above it. The first
/// sample is not a turning point (the record may start mid-leg).
pub fn turning_points(x: &[f64], swing: f64) -> Vec<usize> {
    let mut out = Vec::new();
    if x.is_empty() {
        return out;
    }
    let (mut lo, mut hi) = (0usize, 0usize);
    // 0: direction not known yet; 1: rising (ext = running max); -1: falling.
    let mut dir = 0i8;
    let mut ext = 0usize;
    for i in 1..x.len() {
        match dir {
            0 => {
                if x[i] > x[hi] {
                    hi = i;
                }
                if x[i] < x[lo] {
                    lo = i;
                }
                if x[i] - x[lo] >= swing {
                    if lo > 0 {
                        out.push(lo);
                    }
                    dir = 1;
                    ext = i;
                } else if x[hi] - x[i] >= swing {
                    if hi > 0 {
                        out.push(hi);
                    }
                    dir = -1;
                    ext = i;
                }
            }
            1 => {
                if x[i] > x[ext] {
                    ext = i;
                } else if x[ext] - x[i] >= swing {
                    out.push(ext);
                    dir = -1;
                    ext = i;
                }
            }
            _ => {
                if x[i] < x[ext] {
                    ext = i;
                } else if x[i] - x[ext] >= swing {
                    out.push(ext);
                    dir = 1;
                    ext = i;
                }
            }
        }
    }
    out
}

/// The grains' top (m): the mean of the `count` highest of the sphere centre heights `z_m`
/// (of all of them when fewer; None when there are none), found in place (`z_m` is
/// reordered). It moves with the grains: the half-bulk H ([`crate::phi_field::bed_height_m`])
/// drops by a plug's length in one frame when a thinning plug at the top falls below half the
/// bulk φ, which no grain does.
pub fn grain_top_m(z_m: &mut [f64], count: usize) -> Option<f64> {
    if z_m.is_empty() || count == 0 {
        return None;
    }
    let k = count.min(z_m.len());
    let cut = z_m.len() - k;
    if cut > 0 {
        z_m.select_nth_unstable_by(cut, f64::total_cmp);
    }
    Some(z_m[cut..].iter().sum::<f64>() / k as f64)
}

/// c_up and c_down of the bed's top from H(t): smoothed over `smooth_s`, cut at the turning
/// points of hysteresis `min_swing_m`; each celerity is the height gained (lost) over its full
/// legs divided by their duration (see the module documentation for why).
pub fn top_celerities(
    times_s: &[f64],
    height_m: &[f64],
    smooth_s: f64,
    min_swing_m: f64,
) -> Celerities {
    let h = smooth_series(times_s, height_m, smooth_s);
    let tp = turning_points(&h, min_swing_m);
    let (mut up, mut up_t, mut down, mut down_t, mut rises, mut falls) = (0.0, 0.0, 0.0, 0.0, 0, 0);
    for w in tp.windows(2) {
        let (dh, dt) = (h[w[1]] - h[w[0]], times_s[w[1]] - times_s[w[0]]);
        if dt <= 0.0 {
            continue;
        }
        if dh > 0.0 {
            up += dh;
            up_t += dt;
            rises += 1;
        } else {
            down += dh;
            down_t += dt;
            falls += 1;
        }
    }
    Celerities {
        c_up_m_s: (rises > 0).then(|| up / up_t),
        c_down_m_s: (falls > 0).then(|| down / down_t),
        swing_m: (rises > 0).then(|| up / rises as f64),
        rises,
        falls,
    }
}

/// Frequency (Hz) of the largest peak of the periodogram of the rate d`values`/dt between
/// `min_hz` and `max_hz` (capped at the Nyquist frequency of the median step): linear trend
/// removed, Hann window, DFT evaluated on a grid of 1/(10 T) (T the record length), power
/// × f² (the rate's spectrum), peak refined by a parabola through its three grid points. The
/// paper's top frequency (≈ 1.5 Hz) is that of the top's rises and falls as plugs pass; the
/// height itself also drifts slowly with a larger amplitude (a 20 s duo150 record peaks at
/// 0.15 Hz), which the rate's spectrum weighs down. None for fewer than 8 samples, an empty
/// band, a flat signal or a maximum at an edge of the band.
pub fn top_frequency_hz(times_s: &[f64], values: &[f64], min_hz: f64, max_hz: f64) -> Option<f64> {
    let n = values.len().min(times_s.len());
    if n < 8 {
        return None;
    }
    let (t, v) = (&times_s[..n], &values[..n]);
    let dt = median_step(t)?;
    let span = t[n - 1] - t[0];
    if !(dt > 0.0 && span > 0.0) {
        return None;
    }
    let max_hz = max_hz.min(0.5 / dt);
    if max_hz.is_nan() || max_hz <= min_hz {
        return None;
    }
    // Detrend (least squares line), then Hann window over the record.
    let nf = n as f64;
    let tm = t.iter().sum::<f64>() / nf;
    let vm = v.iter().sum::<f64>() / nf;
    let stt: f64 = t.iter().map(|x| (x - tm).powi(2)).sum();
    let slope = if stt > 0.0 {
        t.iter()
            .zip(v)
            .map(|(x, y)| (x - tm) * (y - vm))
            .sum::<f64>()
            / stt
    } else {
        0.0
    };
    let y: Vec<f64> = t
        .iter()
        .zip(v)
        .map(|(x, val)| {
            let w = 0.5 - 0.5 * (2.0 * PI * (x - t[0]) / span).cos();
            w * (val - vm - slope * (x - tm))
        })
        .collect();
    if y.iter().all(|x| x.abs() < 1e-15) {
        return None;
    }
    let df = 0.1 / span;
    let m = ((max_hz - min_hz) / df).floor() as usize + 1;
    let power = |f: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for (x, yy) in t.iter().zip(&y) {
            let (s, c) = (2.0 * PI * f * (x - t[0])).sin_cos();
            re += yy * c;
            im -= yy * s;
        }
        re * re + im * im
    };
    let p: Vec<f64> = (0..m).map(|k| power(min_hz + k as f64 * df)).collect();
    let rate = |k: usize| p[k] * (min_hz + k as f64 * df).powi(2);
    let mut k = (0..m).max_by(|&a, &b| rate(a).total_cmp(&rate(b)))?;
    // The rate's spectrum picks the peak; its centre is read on the height's own, which f²
    // would tilt (+2 % on a 4 s record of a pure sine).
    while k + 1 < m && p[k + 1] > p[k] {
        k += 1;
    }
    while k > 0 && p[k - 1] > p[k] {
        k -= 1;
    }
    // A maximum at an edge of the band is drift or noise leaking in, not an oscillation.
    if k == 0 || k + 1 >= m {
        return None;
    }
    let (a, b, c) = (p[k - 1], p[k], p[k + 1]);
    let den = a - 2.0 * b + c;
    let shift = if den < 0.0 { 0.5 * (a - c) / den } else { 0.0 };
    Some(min_hz + (k as f64 + shift) * df)
}

/// φ levels of plugs: a bin is dense from `plug_phi`; two dense runs are one plug unless the
/// gap between them falls below `gap_phi` (≤ `plug_phi`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlugLevels {
    pub plug_phi: f64,
    pub gap_phi: f64,
}

/// The φ levels of plugs from the 10th (lo) and 90th (hi) percentiles of φ in the bins wholly
/// inside the bed (above the first layer `bottom_margin_m` on the distributor, below H of the
/// frame) over the record: `plug_phi` the midpoint, `gap_phi` a
/// quarter of the way up (a gap must be nearer the dilute level than the plug edge is, so the
/// layering of a packed plug, a few hundredths in φ, does not cut it). None when hi − lo is
/// below `min_contrast` or the bed is empty.
pub fn plug_threshold(
    field: &PhiField,
    height_m: &[f64],
    min_contrast: f64,
    bottom_margin_m: f64,
) -> Option<PlugLevels> {
    let half = 0.5 * field.bin_m;
    let mut v: Vec<f64> = Vec::new();
    for (k, &h) in height_m.iter().enumerate().take(field.frames()) {
        v.extend(
            field
                .z_m
                .iter()
                .zip(field.row(k))
                .filter(|(z, _)| **z - half >= bottom_margin_m - 1e-12 && **z + half <= h)
                .map(|(_, p)| *p),
        );
    }
    if v.len() < 2 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    let (lo, hi) = (q(0.1), q(0.9));
    (hi - lo >= min_contrast).then_some(PlugLevels {
        plug_phi: 0.5 * (lo + hi),
        gap_phi: lo + 0.25 * (hi - lo),
    })
}

/// Plugs of every frame: runs of bins with φ ≥ `plug_phi`, merged across gaps whose φ stays
/// at or above `gap_phi`; kept when they rest on a gap (a bin under `gap_phi` below them and
/// wholly above `bottom_margin_m` — a run without one is the bed resting on the distributor,
/// not a plug), the lower edge is inside the bed (below H of the frame) and at least
/// `bottom_margin_m` up, and the plug is at least `min_plug_m` long. Edges interpolated linearly to
/// where φ crosses `plug_phi`.
pub fn detect_plugs(
    field: &PhiField,
    height_m: &[f64],
    levels: PlugLevels,
    min_plug_m: f64,
    bottom_margin_m: f64,
) -> Vec<Plug> {
    let PlugLevels { plug_phi, gap_phi } = levels;
    let mut out = Vec::new();
    let (n, bin) = (field.bins(), field.bin_m);
    let z = &field.z_m;
    // The first bin wholly above the bottom margin.
    let first = z
        .iter()
        .position(|&zc| zc - 0.5 * bin >= bottom_margin_m - 1e-12)
        .unwrap_or(n);
    // Runs of one frame: (first bin, last bin, lower edge, upper edge).
    let mut runs: Vec<(usize, usize, f64, f64)> = Vec::new();
    for (k, &h) in height_m.iter().enumerate().take(field.frames()) {
        let row = field.row(k);
        runs.clear();
        let mut i = 1;
        while i < n {
            if row[i] >= plug_phi && row[i - 1] < plug_phi {
                let z_lo = z[i - 1] + bin * (plug_phi - row[i - 1]) / (row[i] - row[i - 1]);
                let mut j = i;
                while j + 1 < n && row[j + 1] >= plug_phi {
                    j += 1;
                }
                let z_hi = if j + 1 < n {
                    z[j] + bin * (row[j] - plug_phi) / (row[j] - row[j + 1])
                } else {
                    z[j] + 0.5 * bin
                };
                match runs.last_mut() {
                    Some(last) if row[last.1 + 1..i].iter().all(|&p| p >= gap_phi) => {
                        last.1 = j;
                        last.3 = z_hi;
                    }
                    _ => runs.push((i, j, z_lo, z_hi)),
                }
                i = j + 1;
            } else {
                i += 1;
            }
        }
        for (r, &(i0, _, z_lo, z_hi)) in runs.iter().enumerate() {
            // Runs after the first are parted from the one below by a bin under `gap_phi`
            // (else they were merged); the first needs such a bin below it and above the
            // bottom margin, or it is the bed resting on the distributor.
            let on_gap = r > 0 || row[first..i0].iter().any(|&p| p < gap_phi);
            if on_gap && z_lo < h && z_lo >= bottom_margin_m && z_hi - z_lo >= min_plug_m {
                out.push(Plug {
                    time_s: field.times_s[k],
                    z_lo_m: z_lo,
                    z_hi_m: z_hi,
                });
            }
        }
    }
    out
}

/// Mean distance between the centres of neighbouring plugs of the same frame (m).
fn mean_spacing(plugs: &[Plug]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for w in plugs.windows(2) {
        if w[0].time_s == w[1].time_s {
            sum += 0.5 * (w[1].z_lo_m + w[1].z_hi_m - w[0].z_lo_m - w[0].z_hi_m);
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// The whole bed-wave analysis of a φ field (see the module documentation).
pub fn analyse_waves(field: &PhiField, p: &WaveParams) -> WaveSummary {
    let height_m = field.bed_heights_m(p.sphere_diameter_m);
    let times_s = field.times_s.clone();
    let mean_height_m = height_m.iter().sum::<f64>() / height_m.len() as f64;
    let celerities = top_celerities(&times_s, &height_m, p.smooth_s, p.min_swing_m);
    // A top that never swings by `min_swing_m` does not oscillate: no frequency (the spectrum
    // of a resting bed's jitter has a maximum somewhere, which would mean nothing).
    let oscillates = celerities.rises + celerities.falls >= 2;
    let top_frequency_hz = oscillates
        .then(|| top_frequency_hz(&times_s, &height_m, p.min_frequency_hz, p.max_frequency_hz))
        .flatten();
    let levels = match p.plug_phi {
        Some(t) => Some(PlugLevels {
            plug_phi: t,
            gap_phi: t,
        }),
        None => plug_threshold(field, &height_m, p.min_contrast, p.bottom_margin_m),
    };
    let plugs = levels
        .map(|l| detect_plugs(field, &height_m, l, p.min_plug_m, p.bottom_margin_m))
        .unwrap_or_default();
    let lambda_m = (!plugs.is_empty())
        .then(|| plugs.iter().map(Plug::length_m).sum::<f64>() / plugs.len() as f64);
    let plug_spacing_m = mean_spacing(&plugs);
    WaveSummary {
        times_s,
        height_m,
        mean_height_m,
        celerities,
        top_frequency_hz,
        plug_phi: levels.map(|l| l.plug_phi),
        gap_phi: levels.map(|l| l.gap_phi),
        plugs,
        lambda_m,
        plug_spacing_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// φ of a box [a, b] of value `inside` over `outside`, averaged exactly over bin `z ± bin/2`.
    fn box_avg(z: f64, bin: f64, a: f64, b: f64) -> f64 {
        let (lo, hi) = (z - 0.5 * bin, z + 0.5 * bin);
        ((hi.min(b) - lo.max(a)).max(0.0)) / bin
    }

    /// A deterministic noise in [−1, 1].
    fn noise(i: usize) -> f64 {
        let x = (i as u64)
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn oscillating_top_gives_mean_height_frequency_and_celerities() {
        // φ = 0.5 on [0, H(t)], H = H0 + A sin 2πft, sampled at 100 Hz for 20 s on bins of d:
        // mean H within 1 %, f within 2 %, c_up = 4Af and c_down = −4Af within 5 %.
        let (h0, amp, f) = (0.15, 0.02, 1.5);
        let bin = 0.0048;
        let mut field = PhiField::new(0.4, bin);
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            let h = h0 + amp * (2.0 * PI * f * t).sin();
            let row: Vec<f64> = field
                .z_m
                .iter()
                .map(|&z| 0.5 * box_avg(z, bin, 0.0, h))
                .collect();
            field.push_row(t, &row);
        }
        let s = analyse_waves(&field, &WaveParams::default());
        assert!(
            (s.mean_height_m / h0 - 1.0).abs() < 0.01,
            "H {}",
            s.mean_height_m
        );
        let fr = s.top_frequency_hz.unwrap();
        assert!((fr / f - 1.0).abs() < 0.02, "f {fr}");
        let c = 4.0 * amp * f;
        let up = s.celerities.c_up_m_s.unwrap();
        let down = s.celerities.c_down_m_s.unwrap();
        assert!((up / c - 1.0).abs() < 0.05, "c_up {up} vs {c}");
        assert!((down / -c - 1.0).abs() < 0.05, "c_down {down} vs {}", -c);
        // Each rising leg gains 2A (within 5 %).
        let swing = s.celerities.swing_m.unwrap();
        assert!((swing / (2.0 * amp) - 1.0).abs() < 0.05, "swing {swing}");
        assert!(
            s.celerities.rises >= 25 && s.celerities.falls >= 25,
            "{:?}",
            s.celerities
        );
        // A uniform bed has no plugs.
        assert!(s.plugs.is_empty() && s.lambda_m.is_none());
    }

    #[test]
    fn grain_top_is_the_mean_of_the_highest_centres() {
        let z = [0.01, 0.05, 0.03, 0.04, 0.02];
        let top = |count| grain_top_m(&mut z.clone(), count);
        assert!((top(2).unwrap() - 0.045).abs() < 1e-15);
        assert!((top(1).unwrap() - 0.05).abs() < 1e-15);
        // Fewer spheres than asked: all of them.
        assert!((top(9).unwrap() - 0.03).abs() < 1e-15);
        assert_eq!(grain_top_m(&mut [], 5), None);
        assert_eq!(top(0), None);
    }

    #[test]
    fn celerities_and_frequency_survive_frame_noise() {
        // H(t) with ±1 mm uniform noise per frame (a fifth of a sphere): the same tolerances
        // (c within 5 %, f within 2 %).
        let (h0, amp, f) = (0.2, 0.025, 1.3);
        let t: Vec<f64> = (0..3000).map(|k| k as f64 * 0.005).collect();
        let h: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| h0 + amp * (2.0 * PI * f * t).sin() + 1e-3 * noise(i))
            .collect();
        let p = WaveParams::default();
        let c = top_celerities(&t, &h, p.smooth_s, p.min_swing_m);
        let want = 4.0 * amp * f;
        let (up, down) = (c.c_up_m_s.unwrap(), c.c_down_m_s.unwrap());
        assert!((up / want - 1.0).abs() < 0.05, "c_up {up} vs {want}");
        assert!(
            (down / -want - 1.0).abs() < 0.05,
            "c_down {down} vs {}",
            -want
        );
        let fr = top_frequency_hz(&t, &h, 0.2, 10.0).unwrap();
        assert!((fr / f - 1.0).abs() < 0.02, "f {fr}");
    }

    #[test]
    fn the_top_frequency_is_that_of_its_oscillation_not_of_its_drift() {
        // A top oscillating at 1.5 Hz (± 3 mm) on a slow 0.15 Hz swing three times as large,
        // 20 s at 100 Hz: the height's own periodogram peaks at 0.15 Hz (power 100 : 9), the
        // rate's at 1.5 Hz (2.25 : 20.25). Tolerance 2 %.
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.01).collect();
        let h: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                0.12 + 0.010 * (2.0 * PI * 0.15 * t).sin()
                    + 0.003 * (2.0 * PI * 1.5 * t).sin()
                    + 1e-4 * noise(i)
            })
            .collect();
        let fr = top_frequency_hz(&t, &h, 0.1, 10.0).unwrap();
        assert!((fr / 1.5 - 1.0).abs() < 0.02, "f {fr}");
    }

    #[test]
    fn a_resting_top_has_no_celerity_and_no_frequency() {
        // A settled bed: H = 0.1 m with ±1 mm frame jitter (below the d/2 hysteresis).
        let mut field = PhiField::new(0.3, 0.0048);
        for k in 0..500 {
            let h = 0.1 + 1e-3 * noise(k);
            let row: Vec<f64> = field
                .z_m
                .iter()
                .map(|&z| 0.55 * box_avg(z, 0.0048, 0.0, h))
                .collect();
            field.push_row(k as f64 * 0.01, &row);
        }
        let s = analyse_waves(&field, &WaveParams::default());
        assert!(
            (s.mean_height_m / 0.1 - 1.0).abs() < 0.01,
            "H {}",
            s.mean_height_m
        );
        assert_eq!(s.celerities.rises + s.celerities.falls, 0);
        assert!(s.celerities.c_up_m_s.is_none() && s.top_frequency_hz.is_none());
    }

    #[test]
    fn layering_does_not_cut_a_plug() {
        // Three dilute bins (φ = 0.2) under a packed column whose layers alternate 0.32 / 0.5
        // up to 0.07 m: the 0.32 layers fall below the plug level (0.35) but not below the gap
        // level (0.275), so each frame has exactly one plug, from ≈ 14.4 mm to 0.07 m (within
        // a bin).
        let mut field = PhiField::new(0.2, 0.0048);
        for k in 0..50 {
            let row: Vec<f64> = (0..field.bins())
                .map(|i| match i {
                    0..=2 => 0.2,
                    _ if field.z_m[i] < 0.07 => [0.5, 0.32][i % 2],
                    _ => 0.0,
                })
                .collect();
            field.push_row(k as f64 * 0.01, &row);
        }
        let s = analyse_waves(&field, &WaveParams::default());
        assert_eq!(s.plugs.len(), 50, "{:?} {:?}", s.plug_phi, s.gap_phi);
        let p = s.plugs[0];
        assert!((p.z_lo_m - 0.0144).abs() < 0.0048, "{p:?}");
        assert!((p.z_hi_m - 0.07).abs() < 0.0048, "{p:?}");
    }

    #[test]
    fn a_settled_bed_on_the_distributor_is_no_plug() {
        // φ on bins of d of settled beds (simulation): duo150 at t = 2 s, whose looser first
        // layer would make the whole bed one plug; the demo case's 60 duos at t = 0.77 s, whose
        // first layer (0.33) is even below the gap level and puts the lower edge 4.83 mm up.
        let duo150 = [
            0.3988, 0.4609, 0.4191, 0.4860, 0.4614, 0.5046, 0.4541, 0.4836, 0.4907, 0.4846, 0.4922,
            0.4754, 0.4594, 0.4730, 0.3318, 0.2422, 0.0247,
        ];
        let duo60 = [
            0.3348, 0.4518, 0.4097, 0.4061, 0.4355, 0.4844, 0.3091, 0.0255,
        ];
        // The settled trio200 bed at t = 4 s: its random bin-to-bin scatter (0.29–0.43) is
        // not a sequence of plugs (below `min_contrast`).
        let trio200 = [
            0.328, 0.353, 0.342, 0.379, 0.391, 0.367, 0.296, 0.360, 0.407, 0.361, 0.293, 0.322,
            0.321, 0.354, 0.400, 0.427, 0.379, 0.357, 0.337, 0.357, 0.336, 0.374, 0.377, 0.326,
            0.336, 0.304, 0.353, 0.337, 0.412, 0.313, 0.298, 0.370, 0.360, 0.419, 0.352, 0.327,
            0.373, 0.350, 0.334, 0.384, 0.112, 0.007,
        ];
        // H: the simulator's bed.csv gave 74.8 mm for the duo150 frame (bins of d/8).
        let cases = [
            (&duo150[..], Some(0.0748)),
            (&duo60[..], None),
            (&trio200[..], None),
        ];
        for (profile, bed_csv_m) in cases {
            if profile.len() == duo60.len() {
                // The levels the whole demo record gave (plug 0.394, gap 0.357).
                let mut field = PhiField::new(0.2, 0.0048);
                let mut row = vec![0.0; field.bins()];
                row[..profile.len()].copy_from_slice(profile);
                field.push_row(0.0, &row);
                let levels = PlugLevels {
                    plug_phi: 0.394,
                    gap_phi: 0.357,
                };
                let plugs = detect_plugs(&field, &[0.0329], levels, 0.0048, 0.0048);
                assert!(plugs.is_empty(), "{plugs:?}");
            }
            let mut field = PhiField::new(0.3, 0.0048);
            let mut row = vec![0.0; field.bins()];
            row[..profile.len()].copy_from_slice(profile);
            for k in 0..50 {
                field.push_row(k as f64 * 0.01, &row);
            }
            let s = analyse_waves(&field, &WaveParams::default());
            assert!(s.plugs.is_empty(), "{:?}", &s.plugs[..1]);
            if let Some(h) = bed_csv_m {
                // Within d/8.
                assert!(
                    (s.mean_height_m - h).abs() < 0.0006,
                    "H {}",
                    s.mean_height_m
                );
            }
        }
    }

    #[test]
    fn plugs_of_known_length_moving_up() {
        // Gaps of φ = 0.2 in a bed [0, 0.25] m; three plugs of φ = 0.6 and length 33 mm
        // (1.3 D) at 80 mm spacing moving up at 0.02 m/s for 1 s, on bins of d = 4.8 mm:
        // λ within 5 %, spacing within 5 %, three plugs every frame.
        let bin = 0.0048;
        let (len, gap, speed) = (0.033, 0.08, 0.02);
        let mut field = PhiField::new(0.4, bin);
        let frames = 100;
        for k in 0..frames {
            let t = k as f64 * 0.01;
            let row: Vec<f64> = field
                .z_m
                .iter()
                .map(|&z| {
                    let mut p = 0.2 * box_avg(z, bin, 0.0, 0.25);
                    for j in 0..3 {
                        let a = 0.03 + j as f64 * gap + speed * t;
                        p += 0.4 * box_avg(z, bin, a, a + len);
                    }
                    p
                })
                .collect();
            field.push_row(t, &row);
        }
        let s = analyse_waves(&field, &WaveParams::default());
        let thr = s.plug_phi.unwrap();
        assert!((thr - 0.4).abs() < 0.02, "threshold {thr}");
        assert_eq!(
            s.plugs.len(),
            3 * frames,
            "{:?}",
            &s.plugs[..6.min(s.plugs.len())]
        );
        let lam = s.lambda_m.unwrap();
        assert!((lam / len - 1.0).abs() < 0.05, "λ {lam}");
        let sp = s.plug_spacing_m.unwrap();
        assert!((sp / gap - 1.0).abs() < 0.05, "spacing {sp}");
        // The plugs move: the first plug's lower edge rises by speed × 0.99 s within a bin/4.
        let first: Vec<&Plug> = s.plugs.iter().step_by(3).collect();
        let rise = first[frames - 1].z_lo_m - first[0].z_lo_m;
        assert!((rise - speed * 0.99).abs() < 0.25 * bin, "rise {rise}");
    }

    #[test]
    fn turning_points_ignore_small_wiggles() {
        let x = [0.0, 1.0, 0.9, 2.0, 1.0, 0.0, 0.05, -1.0, 0.5];
        assert_eq!(turning_points(&x, 0.5), vec![3, 7]);
        assert!(turning_points(&[], 1.0).is_empty());
    }
}
