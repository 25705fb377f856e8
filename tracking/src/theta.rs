//! Granular temperature of wall particles (Eq. 3 of the paper), its cross-section averages
//! along the tube, the rms velocity of Eq. 4, and jams.
//!
//! Ensemble mean: the paper computes fluctuations "at each instant" as deviations from the
//! ensemble average; here the ensemble is the set of particles in the same axial bin in the
//! same frame. For each (frame, bin) with n ≥ `min_count` particles:
//! ⟨u⟩, ⟨v⟩ = bin means; u' = u − ⟨u⟩, v' = v − ⟨v⟩; θ = mean over the bin of ½(u'² + v'²).
//! (No n/(n−1) correction: the paper's estimator as written.)

/// One tracked position with its velocity (the tracks.csv columns the analysis uses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub frame: u64,
    pub time_s: f64,
    /// Axial position from the distributor (mm).
    pub axial_mm: f64,
    /// Transverse position from the axis (mm).
    pub transverse_mm: f64,
    /// Axial velocity (m/s, positive with the flow).
    pub u_m_s: f64,
    /// Transverse velocity (m/s).
    pub v_m_s: f64,
}

/// Parameters of the θ analysis. `Default` is the paper's bin of 2 D = 50.8 mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThetaParams {
    /// Bin length along the axis (mm).
    pub bin_mm: f64,
    /// Axial position of the first bin's lower edge (mm).
    pub origin_mm: f64,
    /// Fewest particles in a (frame, bin) for a θ value.
    pub min_count: usize,
}

impl Default for ThetaParams {
    fn default() -> Self {
        ThetaParams {
            bin_mm: 2.0 * 25.4,
            origin_mm: 0.0,
            min_count: 2,
        }
    }
}

/// One row of theta.csv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThetaRow {
    pub frame: u64,
    pub time_s: f64,
    pub bin: usize,
    pub axial_lo_mm: f64,
    pub axial_hi_mm: f64,
    pub n: usize,
    pub theta_m2_s2: f64,
}

/// θ per frame and bin. `samples` need not be sorted; rows come out sorted by frame, bin.
pub fn theta(samples: &[Sample], p: &ThetaParams) -> Vec<ThetaRow> {
    let bin_of = |a: f64| ((a - p.origin_mm) / p.bin_mm).floor();
    let mut keyed: Vec<(u64, usize, usize)> = samples
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let b = bin_of(s.axial_mm);
            (b >= 0.0 && b.is_finite()).then_some((s.frame, b as usize, i))
        })
        .collect();
    keyed.sort_unstable();
    let mut out = Vec::new();
    let mut start = 0;
    while start < keyed.len() {
        let (frame, bin, _) = keyed[start];
        let mut end = start;
        while end < keyed.len() && keyed[end].0 == frame && keyed[end].1 == bin {
            end += 1;
        }
        let group: Vec<&Sample> = keyed[start..end].iter().map(|k| &samples[k.2]).collect();
        let n = group.len();
        if n >= p.min_count {
            let nf = n as f64;
            let mu = group.iter().map(|s| s.u_m_s).sum::<f64>() / nf;
            let mv = group.iter().map(|s| s.v_m_s).sum::<f64>() / nf;
            let th = group
                .iter()
                .map(|s| 0.5 * ((s.u_m_s - mu).powi(2) + (s.v_m_s - mv).powi(2)))
                .sum::<f64>()
                / nf;
            let lo = p.origin_mm + bin as f64 * p.bin_mm;
            out.push(ThetaRow {
                frame,
                time_s: group[0].time_s,
                bin,
                axial_lo_mm: lo,
                axial_hi_mm: lo + p.bin_mm,
                n,
                theta_m2_s2: th,
            });
        }
        start = end;
    }
    out
}

/// Frame interval of a record (s): the smallest positive step between its distinct times
/// (1 s when there is a single time).
pub fn frame_interval(times: impl IntoIterator<Item = f64>) -> f64 {
    let mut t: Vec<f64> = times.into_iter().collect();
    t.sort_by(f64::total_cmp);
    t.dedup();
    t.windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .reduce(f64::min)
        .unwrap_or(1.0)
}

/// Eq. 4: V_rms = √(⟨U_p²⟩ + ⟨V_p²⟩) over the given samples (one frame's ensemble).
pub fn vrms(samples: &[Sample]) -> Option<f64> {
    if samples.is_empty() {
        return None;
    }
    let n = samples.len() as f64;
    let uu = samples.iter().map(|s| s.u_m_s * s.u_m_s).sum::<f64>() / n;
    let vv = samples.iter().map(|s| s.v_m_s * s.v_m_s).sum::<f64>() / n;
    Some((uu + vv).sqrt())
}

/// Reads a theta.csv written by `fluidbed theta`; errors name the file, line and column.
pub fn read_theta_csv(path: &std::path::Path) -> Result<Vec<ThetaRow>, String> {
    let file = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
    let mut lines = text.lines();
    let head = "frame,time_s,bin,axial_lo_mm,axial_hi_mm,n,theta_m2_s2";
    if lines.next().map(str::trim) != Some(head) {
        return Err(format!("{file}: line 1: expected the header `{head}`"));
    }
    let names: Vec<&str> = head.split(',').collect();
    lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let c: Vec<&str> = l.split(',').collect();
            let num = |k: usize| -> Result<f64, String> {
                let cell = c.get(k).copied().unwrap_or("").trim();
                cell.parse::<f64>().map_err(|_| {
                    format!(
                        "{file}: line {}, column `{}`: expected a number, got `{cell}`",
                        i + 2,
                        names[k]
                    )
                })
            };
            Ok(ThetaRow {
                frame: num(0)? as u64,
                time_s: num(1)?,
                bin: num(2)? as usize,
                axial_lo_mm: num(3)?,
                axial_hi_mm: num(4)?,
                n: num(5)? as usize,
                theta_m2_s2: num(6)?,
            })
        })
        .collect()
}

/// Time-averaged 10 log θ per bin: (bin, axial_lo_mm, axial_hi_mm, mean dB).
pub fn mean_db_profile(rows: &[ThetaRow]) -> Vec<(usize, f64, f64, f64)> {
    let nb = rows.iter().map(|r| r.bin + 1).max().unwrap_or(0);
    let mut acc = vec![(0.0, 0usize, 0.0, 0.0); nb];
    for r in rows {
        let a = &mut acc[r.bin];
        a.0 += theta_db(r.theta_m2_s2);
        a.1 += 1;
        a.2 = r.axial_lo_mm;
        a.3 = r.axial_hi_mm;
    }
    acc.iter()
        .enumerate()
        .filter(|(_, a)| a.1 > 0)
        .map(|(b, a)| (b, a.2, a.3, a.0 / a.1 as f64))
        .collect()
}

/// 10 log10 θ (dB re 1 m²/s²), the quantity of the paper's spatio-temporal diagrams; θ below
/// 1e-12 m²/s² (beads at rest, e.g. the inserted state of a run) counts as −120 dB.
pub fn theta_db(theta_m2_s2: f64) -> f64 {
    10.0 * theta_m2_s2.max(1e-12).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(frame: u64, axial_mm: f64, u: f64, v: f64) -> Sample {
        Sample {
            frame,
            time_s: frame as f64 * 0.005,
            axial_mm,
            transverse_mm: 0.0,
            u_m_s: u,
            v_m_s: v,
        }
    }

    #[test]
    fn prescribed_fluctuations_give_their_theta_per_bin() {
        // Bin b carries a mean flow (0.1 b, −0.02) plus fluctuations ±a_b in u and ±a_b/2 in v
        // with zero sample mean: θ = ½(a² + a²/4) exactly (tolerance 1e-12 relative).
        let p = ThetaParams::default();
        let mut s = vec![];
        for frame in 0..5 {
            for b in 0..4 {
                let a = 0.01 * (b + 1) as f64;
                for (k, sign) in [1.0, -1.0, 1.0, -1.0].iter().enumerate() {
                    let axial = (b as f64 + 0.2 + 0.15 * k as f64) * p.bin_mm;
                    s.push(sample(
                        frame,
                        axial,
                        0.1 * b as f64 + sign * a,
                        -0.02 + sign * 0.5 * a,
                    ));
                }
            }
        }
        let rows = theta(&s, &p);
        assert_eq!(rows.len(), 20);
        for r in rows {
            let a = 0.01 * (r.bin + 1) as f64;
            let expect = 0.5 * (a * a + 0.25 * a * a);
            assert!((r.theta_m2_s2 / expect - 1.0).abs() < 1e-12, "{r:?}");
            assert_eq!(r.n, 4);
        }
    }

    #[test]
    fn vrms_matches_equation_4_by_hand() {
        // U = (0.3, −0.1), V = (0.4, 0.0): √((0.09 + 0.01)/2 + (0.16 + 0)/2) = √0.13.
        let s = [sample(0, 10.0, 0.3, 0.4), sample(0, 20.0, -0.1, 0.0)];
        assert!((vrms(&s).unwrap() - 0.13f64.sqrt()).abs() < 1e-15);
        assert_eq!(vrms(&[]), None);
    }

    #[test]
    fn db_scale() {
        assert!((theta_db(1e-4) + 40.0).abs() < 1e-12);
    }
}
