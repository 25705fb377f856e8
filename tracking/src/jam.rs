//! Jams (ARCHITECTURE.md §6): intervals during which the particles of an axial bin stay
//! nearly motionless — the bin's mean speed below a threshold for longer than a duration.

use crate::theta::Sample;

/// Parameters of jam detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JamParams {
    /// Bin length along the axis (mm). Default 2 D = 50.8 mm.
    pub bin_mm: f64,
    /// Axial position of the first bin's lower edge (mm).
    pub origin_mm: f64,
    /// A bin is jammed while its mean speed |(u, v)| is below this (m/s). Default 5 mm/s.
    pub speed_threshold_m_s: f64,
    /// Shortest jam (s). Default 1 s.
    pub min_duration_s: f64,
}

impl Default for JamParams {
    fn default() -> Self {
        JamParams {
            bin_mm: 2.0 * 25.4,
            origin_mm: 0.0,
            speed_threshold_m_s: 5e-3,
            min_duration_s: 1.0,
        }
    }
}

/// One row of jams.csv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jam {
    pub start_s: f64,
    pub end_s: f64,
    pub axial_lo_mm: f64,
    pub axial_hi_mm: f64,
}

/// Jams sorted by bin, then start time.
pub fn jams(samples: &[Sample], p: &JamParams) -> Vec<Jam> {
    // Mean speed per (bin, frame).
    let mut keyed: Vec<(usize, u64, f64, f64)> = samples
        .iter()
        .filter_map(|s| {
            let b = ((s.axial_mm - p.origin_mm) / p.bin_mm).floor();
            (b >= 0.0 && b.is_finite())
                .then(|| (b as usize, s.frame, s.time_s, s.u_m_s.hypot(s.v_m_s)))
        })
        .collect();
    keyed.sort_by_key(|k| (k.0, k.1));
    let mut series: Vec<(usize, f64, f64)> = Vec::new(); // (bin, time, mean speed)
    let mut i = 0;
    while i < keyed.len() {
        let (bin, frame, t, _) = keyed[i];
        let mut j = i;
        let mut sum = 0.0;
        while j < keyed.len() && keyed[j].0 == bin && keyed[j].1 == frame {
            sum += keyed[j].3;
            j += 1;
        }
        series.push((bin, t, sum / (j - i) as f64));
        i = j;
    }
    let mut out = Vec::new();
    let mut k = 0;
    while k < series.len() {
        let bin = series[k].0;
        let mut run_start: Option<f64> = None;
        let mut last_t = series[k].1;
        while k < series.len() && series[k].0 == bin {
            let (_, t, speed) = series[k];
            if speed < p.speed_threshold_m_s {
                run_start.get_or_insert(t);
            } else if let Some(t0) = run_start.take() {
                push_jam(&mut out, bin, t0, last_t, p);
            }
            last_t = t;
            k += 1;
        }
        if let Some(t0) = run_start {
            push_jam(&mut out, bin, t0, last_t, p);
        }
    }
    out
}

fn push_jam(out: &mut Vec<Jam>, bin: usize, t0: f64, t1: f64, p: &JamParams) {
    if t1 - t0 >= p.min_duration_s {
        let lo = p.origin_mm + bin as f64 * p.bin_mm;
        out.push(Jam {
            start_s: t0,
            end_s: t1,
            axial_lo_mm: lo,
            axial_hi_mm: lo + p.bin_mm,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prescribed_jam_is_found_in_its_bin_and_time() {
        // Bins 0..6 of 2 D; bin 3 freezes from t = 4.0 s to 7.5 s (200 Hz frames), the rest
        // keep moving at ~0.05 m/s. Found within one bin and 0.1 s.
        let p = JamParams::default();
        let mut s = vec![];
        for frame in 0..2000u64 {
            let t = frame as f64 * 0.005;
            for b in 0..6 {
                for k in 0..3 {
                    let jammed = b == 3 && (4.0..=7.5).contains(&t);
                    let speed = if jammed { 1e-4 } else { 0.05 + 0.01 * k as f64 };
                    s.push(Sample {
                        frame,
                        time_s: t,
                        axial_mm: (b as f64 + 0.3 + 0.2 * k as f64) * p.bin_mm,
                        transverse_mm: 0.0,
                        u_m_s: speed * (0.7 * t + k as f64).cos(),
                        v_m_s: speed * (0.7 * t + k as f64).sin(),
                    });
                }
            }
        }
        let j = jams(&s, &p);
        assert_eq!(j.len(), 1, "{j:?}");
        assert!((j[0].axial_lo_mm - 3.0 * p.bin_mm).abs() <= p.bin_mm);
        assert!(
            (j[0].start_s - 4.0).abs() <= 0.1 && (j[0].end_s - 7.5).abs() <= 0.1,
            "{j:?}"
        );
    }
}
