//! Velocities along a track by a Gaussian-derivative kernel (Kelley & Ouellette).
//!
//! Kelley & Ouellette convolve each track with `k·exp(−k²/w²)`, k = −L..L (filter width w = 1,
//! fit width L = 3 frames), normalised by the continuous integral, and trim L points off each
//! end. Here the same kernel is applied as a Gaussian-weighted local linear fit: at sample t,
//! `v = Σ w_k (k − k̄)(x_{t+k} − x̄) / Σ w_k (k − k̄)²` with `w_k = exp(−k²/w²)` over the samples
//! within ±L frames. In a track's interior this *is* the Gaussian-derivative kernel, discretely
//! normalised (so a constant velocity is returned exactly instead of 0.15 % low); near the
//! ends and across gaps (memory) it uses the samples there are, so no point is trimmed.

/// Kernel parameters (frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityParams {
    /// Gaussian width w (frames). Kelley & Ouellette: 1.
    pub filter_width: f64,
    /// Half-span L of the kernel (frames). Kelley & Ouellette: 3.
    pub fit_width: usize,
}

impl Default for VelocityParams {
    fn default() -> Self {
        VelocityParams {
            filter_width: 1.0,
            fit_width: 3,
        }
    }
}

impl VelocityParams {
    /// Frequency response of the interior kernel relative to a true derivative, at `f` cycles per
    /// frame (1 at f → 0; documents how much fast fluctuation the kernel removes).
    pub fn response(&self, f: f64) -> f64 {
        let (num, den) = self.taps().fold((0.0, 0.0), |(n, d), (k, w)| {
            (
                n + w * k * (std::f64::consts::TAU * f * k).sin(),
                d + w * k * k,
            )
        });
        if f == 0.0 {
            1.0
        } else {
            num / (den * std::f64::consts::TAU * f)
        }
    }

    fn taps(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let l = self.fit_width as i64;
        (-l..=l).map(move |k| {
            let k = k as f64;
            (
                k,
                (-(k * k) / (self.filter_width * self.filter_width)).exp(),
            )
        })
    }
}

/// Derivative (units of `values` per frame) at every sample of a track sampled at `frames`
/// (strictly increasing). A track of one point gets velocity 0.
pub fn derivative(frames: &[usize], values: &[f64], p: &VelocityParams) -> Vec<f64> {
    let n = frames.len().min(values.len());
    let l = p.fit_width.max(1);
    let w2 = p.filter_width * p.filter_width;
    let mut out = Vec::with_capacity(n);
    let mut lo = 0;
    for t in 0..n {
        while frames[t] - frames[lo] > l {
            lo += 1;
        }
        let (mut sw, mut sk, mut sx) = (0.0, 0.0, 0.0);
        let mut hi = t;
        while hi < n && frames[hi] - frames[t] <= l {
            hi += 1;
        }
        for j in lo..hi {
            let k = frames[j] as f64 - frames[t] as f64;
            let wk = (-(k * k) / w2).exp();
            sw += wk;
            sk += wk * k;
            sx += wk * values[j];
        }
        let (kbar, xbar) = (sk / sw, sx / sw);
        let (mut num, mut den) = (0.0, 0.0);
        for j in lo..hi {
            let k = frames[j] as f64 - frames[t] as f64;
            let wk = (-(k * k) / w2).exp();
            num += wk * (k - kbar) * (values[j] - xbar);
            den += wk * (k - kbar) * (k - kbar);
        }
        out.push(if den > 0.0 { num / den } else { 0.0 });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_on_linear_motion_with_gaps_and_ends() {
        let frames = [0, 1, 2, 4, 5, 6, 7, 8, 11, 12];
        let x: Vec<f64> = frames.iter().map(|&f| 3.0 - 1.25 * f as f64).collect();
        for v in derivative(&frames, &x, &VelocityParams::default()) {
            assert!((v + 1.25).abs() < 1e-12, "{v}");
        }
    }

    #[test]
    fn interior_kernel_matches_kelley_ouellette_shape() {
        // Interior response: the Gaussian-derivative kernel with w = 1, L = 3 passes
        // 0.1 cycles/frame at ≈ 0.90 and 0.2 at ≈ 0.67 (tracking-anchors.md §1.5).
        let p = VelocityParams::default();
        assert!(
            (p.response(0.1) - 0.903).abs() < 0.01,
            "{}",
            p.response(0.1)
        );
        assert!(
            (p.response(0.2) - 0.667).abs() < 0.01,
            "{}",
            p.response(0.2)
        );
        let frames: Vec<usize> = (0..40).collect();
        let f = 0.1;
        let x: Vec<f64> = frames
            .iter()
            .map(|&t| (std::f64::consts::TAU * f * t as f64).sin())
            .collect();
        let v = derivative(&frames, &x, &p);
        let t = 20usize;
        let ideal = std::f64::consts::TAU * f * (std::f64::consts::TAU * f * t as f64).cos();
        assert!((v[t] / ideal - p.response(f)).abs() < 1e-9);
    }
}
