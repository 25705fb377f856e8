//! The solids-fraction field φ(z, t) along the tube: the input of the bed-wave analysis
//! (`waves.rs`). A simulation fills it from sphere centres and radii ([`PhiField::from_spheres`]);
//! image analysis of movies from the detected beads ([`PhiField::from_detections`]), so both go
//! through one analysis.
//!
//! φ of a bin is the exact volume of every sphere slice inside the slab of the bin divided by
//! the slab volume A·bin (A = π D²/4, D the tube's inner diameter) — the cross-section-averaged
//! solids fraction, the quantity from which the simulator also measures the bed height.
//!
//! File form, `phi.csv` (long format, one row per frame and bin, sorted by time then z):
//! `time_s,z_m,solids_fraction` — z the bin centre from the distributor (m). Every frame has
//! the same, uniformly spaced bins.

use crate::spheres::Snapshot;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Header of `phi.csv`.
pub const PHI_COLUMNS: [&str; 3] = ["time_s", "z_m", "solids_fraction"];

/// An error reading `phi.csv`; the message names the file, the line and the column.
#[derive(Debug, thiserror::Error)]
pub enum PhiError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: line {line}, column `{column}`: {message}", path.display())]
    Format {
        path: PathBuf,
        line: u64,
        column: String,
        message: String,
    },
}

/// φ(z, t) on uniform axial bins.
#[derive(Debug, Clone, PartialEq)]
pub struct PhiField {
    /// Bin centres along the axis, from the distributor (m), increasing by `bin_m`.
    pub z_m: Vec<f64>,
    /// Bin length along the axis (m).
    pub bin_m: f64,
    /// Frame times (s), increasing.
    pub times_s: Vec<f64>,
    /// Solids fraction (–), row-major `[frame][bin]`: `phi[frame * z_m.len() + bin]`.
    pub phi: Vec<f64>,
}

/// Volume of the part of a sphere of radius `r` centred at 0 below height `u`.
fn volume_below(u: f64, r: f64) -> f64 {
    let u = u.clamp(-r, r);
    PI * (r * r * (u + r) - (u * u * u + r * r * r) / 3.0)
}

/// Adds the solids fraction of a sphere (centre height `z_m`, radius `r_m`) to `row`, the bins
/// of length `bin_m` starting at `origin_m`, over the cross-section `area_m2`. The parts of the
/// sphere outside the bins are dropped.
pub fn add_sphere(row: &mut [f64], origin_m: f64, bin_m: f64, area_m2: f64, z_m: f64, r_m: f64) {
    if row.is_empty() {
        return;
    }
    let n = row.len();
    let lo = ((z_m - r_m - origin_m) / bin_m).floor();
    let hi = ((z_m + r_m - origin_m) / bin_m).floor();
    if hi < 0.0 || lo >= n as f64 || !lo.is_finite() || !hi.is_finite() {
        return;
    }
    let (lo, hi) = (lo.max(0.0) as usize, (hi as usize).min(n - 1));
    let cell = area_m2 * bin_m;
    for (b, v) in row.iter_mut().enumerate().take(hi + 1).skip(lo) {
        let z0 = origin_m + b as f64 * bin_m - z_m;
        *v += (volume_below(z0 + bin_m, r_m) - volume_below(z0, r_m)) / cell;
    }
}

impl PhiField {
    /// An empty field (no frames) with bins of `bin_m` covering [0, `length_m`].
    pub fn new(length_m: f64, bin_m: f64) -> Self {
        let n = ((length_m / bin_m).ceil().max(1.0)) as usize;
        PhiField {
            z_m: (0..n).map(|i| (i as f64 + 0.5) * bin_m).collect(),
            bin_m,
            times_s: Vec::new(),
            phi: Vec::new(),
        }
    }

    /// Number of bins per frame.
    pub fn bins(&self) -> usize {
        self.z_m.len()
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.times_s.len()
    }

    /// Lower edge of the first bin (m).
    pub fn origin_m(&self) -> f64 {
        self.z_m.first().map_or(0.0, |z| z - 0.5 * self.bin_m)
    }

    /// φ of frame `frame`, one value per bin.
    pub fn row(&self, frame: usize) -> &[f64] {
        let n = self.bins();
        &self.phi[frame * n..(frame + 1) * n]
    }

    /// Appends a frame at `time_s` with the given row (must have [`Self::bins`] values).
    pub fn push_row(&mut self, time_s: f64, row: &[f64]) {
        debug_assert_eq!(row.len(), self.bins());
        self.times_s.push(time_s);
        self.phi.extend_from_slice(row);
    }

    /// Appends the frame of one snapshot of spheres in a tube of inner diameter
    /// `pipe_diameter_m`.
    pub fn push_snapshot(&mut self, snap: &Snapshot, pipe_diameter_m: f64) {
        let area = 0.25 * PI * pipe_diameter_m * pipe_diameter_m;
        let (origin, bin) = (self.origin_m(), self.bin_m);
        let mut row = vec![0.0; self.bins()];
        for s in &snap.spheres {
            add_sphere(&mut row, origin, bin, area, s.position[2], s.radius);
        }
        self.push_row(snap.time_s, &row);
    }

    /// φ of every snapshot, in bins of `bin_m` over [0, `length_m`] of a tube of inner diameter
    /// `pipe_diameter_m`.
    pub fn from_spheres<'a>(
        snapshots: impl IntoIterator<Item = &'a Snapshot>,
        pipe_diameter_m: f64,
        length_m: f64,
        bin_m: f64,
    ) -> Self {
        let mut f = PhiField::new(length_m, bin_m);
        for s in snapshots {
            f.push_snapshot(s, pipe_diameter_m);
        }
        f
    }

    /// φ estimated from the beads seen in images: each detection at axial position `z_m` counts
    /// as a sphere of radius `sphere_radius_m` in a tube of inner diameter `pipe_diameter_m`;
    /// `frames` gives each frame's time and detections. A camera sees the wall layer only, so
    /// this φ is the visible beads' share of the solids fraction — smaller than the bed's,
    /// by a factor that depends on the packing — while the bed height and the plugs, found
    /// relative to the bed's own bulk and contrast, do not depend on that scale.
    pub fn from_detections(
        frames: impl IntoIterator<Item = (f64, Vec<f64>)>,
        pipe_diameter_m: f64,
        length_m: f64,
        bin_m: f64,
        sphere_radius_m: f64,
    ) -> Self {
        let mut f = PhiField::new(length_m, bin_m);
        let area = 0.25 * PI * pipe_diameter_m * pipe_diameter_m;
        let (origin, bin) = (f.origin_m(), f.bin_m);
        for (t, zs) in frames {
            let mut row = vec![0.0; f.bins()];
            for z in zs {
                add_sphere(&mut row, origin, bin, area, z, sphere_radius_m);
            }
            f.push_row(t, &row);
        }
        f
    }

    /// The frames with `from_s ≤ t ≤ to_s` (either bound optional).
    pub fn window(&self, from_s: Option<f64>, to_s: Option<f64>) -> PhiField {
        let mut out = PhiField {
            z_m: self.z_m.clone(),
            bin_m: self.bin_m,
            times_s: Vec::new(),
            phi: Vec::new(),
        };
        for (k, &t) in self.times_s.iter().enumerate() {
            if from_s.is_none_or(|a| t >= a) && to_s.is_none_or(|b| t <= b) {
                out.push_row(t, self.row(k));
            }
        }
        out
    }

    /// `phi.csv` text (see the module documentation); numbers in shortest round-trip form.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(32 * self.phi.len() + 40);
        s.push_str(&PHI_COLUMNS.join(","));
        s.push('\n');
        for (k, &t) in self.times_s.iter().enumerate() {
            for (z, p) in self.z_m.iter().zip(self.row(k)) {
                let _ = writeln!(s, "{t},{z},{p}");
            }
        }
        s
    }

    /// Writes `phi.csv` atomically (a temporary file beside `path`, then a rename).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
        tmp.write_all(self.to_csv().as_bytes())?;
        tmp.flush()?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    }

    /// Reads a `phi.csv`, checking every field: numbers, non-negative finite φ, increasing
    /// times, and the same uniformly spaced bins in every frame.
    pub fn read_csv(path: &Path) -> Result<Self, PhiError> {
        let text = std::fs::read_to_string(path).map_err(|source| PhiError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_csv(&text, path)
    }

    /// Parses `phi.csv` text; `path` names the source in errors.
    pub fn parse_csv(text: &str, path: &Path) -> Result<Self, PhiError> {
        let err = |line: usize, column: &str, message: String| PhiError::Format {
            path: path.to_path_buf(),
            line: line as u64,
            column: column.to_string(),
            message,
        };
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        let header = lines.next().map(|(_, l)| l).unwrap_or("");
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let mut cols = [0usize; 3];
        for (slot, name) in cols.iter_mut().zip(PHI_COLUMNS) {
            *slot = names.iter().position(|h| *h == name).ok_or_else(|| {
                err(
                    1,
                    name,
                    format!(
                        "missing column: expected the header {}",
                        PHI_COLUMNS.join(",")
                    ),
                )
            })?;
        }
        let mut times: Vec<f64> = Vec::new();
        let mut phi: Vec<f64> = Vec::new();
        let mut z_first: Vec<f64> = Vec::new();
        let mut k_in_frame = 0usize;
        for (line, l) in lines {
            if l.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            let num = |k: usize, what: &str| -> Result<f64, PhiError> {
                let name = PHI_COLUMNS[k];
                let s = fields
                    .get(cols[k])
                    .ok_or_else(|| err(line, name, format!("missing: expected {what}")))?;
                match s.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(err(line, name, format!("expected {what}, got `{s}`"))),
                }
            };
            let t = num(0, "a time in seconds")?;
            let z = num(1, "an axial position in metres")?;
            let p = num(2, "a solids fraction (number ≥ 0)")?;
            if p < 0.0 {
                return Err(err(
                    line,
                    "solids_fraction",
                    format!("expected a solids fraction (number ≥ 0), got `{p}`"),
                ));
            }
            match times.last() {
                Some(&last) if t == last => k_in_frame += 1,
                Some(&last) if t < last => {
                    return Err(err(
                        line,
                        "time_s",
                        format!("expected times sorted increasing, got {t} s after {last} s"),
                    ))
                }
                Some(_) => {
                    if k_in_frame + 1 != z_first.len() {
                        return Err(err(
                            line,
                            "time_s",
                            format!(
                                "frame at {} s has {} bins, expected {} as the first frame",
                                times[times.len() - 1],
                                k_in_frame + 1,
                                z_first.len()
                            ),
                        ));
                    }
                    times.push(t);
                    k_in_frame = 0;
                }
                None => {
                    times.push(t);
                    k_in_frame = 0;
                }
            }
            if times.len() == 1 {
                if let Some(&prev) = z_first.last() {
                    if z <= prev {
                        return Err(err(
                            line,
                            "z_m",
                            format!("expected bin centres increasing within a frame, got {z} m after {prev} m"),
                        ));
                    }
                }
                z_first.push(z);
            } else {
                let expected = z_first.get(k_in_frame).copied();
                match expected {
                    Some(e) if (z - e).abs() <= 1e-9 * e.abs().max(1e-3) => {}
                    Some(e) => {
                        return Err(err(
                            line,
                            "z_m",
                            format!("expected {e} m, the same bins as the first frame, got {z} m"),
                        ))
                    }
                    None => {
                        return Err(err(
                            line,
                            "z_m",
                            format!(
                                "extra bin at {z} m: expected {} bins per frame as the first frame",
                                z_first.len()
                            ),
                        ))
                    }
                }
            }
            phi.push(p);
        }
        if times.is_empty() {
            return Err(err(
                2,
                "time_s",
                "no data rows: expected at least one".into(),
            ));
        }
        if k_in_frame + 1 != z_first.len() {
            return Err(err(
                text.lines().count(),
                "time_s",
                format!(
                    "last frame has {} bins, expected {}",
                    k_in_frame + 1,
                    z_first.len()
                ),
            ));
        }
        if z_first.len() < 2 {
            return Err(err(
                2,
                "z_m",
                "expected at least two bins per frame (the bin length is their spacing)".into(),
            ));
        }
        let bin_m = (z_first[z_first.len() - 1] - z_first[0]) / (z_first.len() - 1) as f64;
        for (i, w) in z_first.windows(2).enumerate() {
            if ((w[1] - w[0]) / bin_m - 1.0).abs() > 1e-6 {
                return Err(err(
                    i + 3,
                    "z_m",
                    format!(
                        "expected uniformly spaced bins ({bin_m} m apart), got {} m after {} m",
                        w[1], w[0]
                    ),
                ));
            }
        }
        Ok(PhiField {
            z_m: z_first,
            bin_m,
            times_s: times,
            phi,
        })
    }
}

/// Bed height (m) of one φ profile, by the simulator's definition (`sim/src/bed.rs`, which
/// writes bed.csv; both follow it so they agree): φ smoothed by a moving average over one
/// sphere diameter `sphere_diameter_m` (⌊d/bin⌉ bins, at least one); the bulk value is the mean
/// raw φ between d and 1.2 × the centroid height of the solids; H is where the smoothed φ last
/// falls to half the bulk value, interpolated linearly between bin centres. 0 for an empty
/// profile. For a bed with a rough top this is the mean level of the top layer, which is what
/// an image of the bed's edge shows (the paper measured H from images).
///
/// The simulator's bins are d/8 from z = 0 and its centroid is that of the sphere centres;
/// here the centroid is that of the binned φ, so on bins of d/8 both heights agree to a small
/// fraction of d (see the CLI's tests).
pub fn bed_height_m(row: &[f64], z_m: &[f64], bin_m: f64, sphere_diameter_m: f64) -> f64 {
    let n = row.len().min(z_m.len());
    if n == 0 {
        return 0.0;
    }
    let (row, z_m) = (&row[..n], &z_m[..n]);
    let w = ((sphere_diameter_m / bin_m).round() as usize).max(1);
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            let a = i.saturating_sub(w / 2);
            let b = (i + w - w / 2).min(n);
            row[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let mass: f64 = row.iter().sum();
    if mass.is_nan() || mass <= 0.0 {
        return 0.0;
    }
    let z_centroid = row.iter().zip(z_m).map(|(p, z)| p * z).sum::<f64>() / mass;
    let origin = z_m[0] - 0.5 * bin_m;
    let index = |z: f64| ((z - origin) / bin_m).max(0.0) as usize;
    let (b0, b1) = (index(sphere_diameter_m), index(1.2 * z_centroid).min(n));
    let bulk = if b1 > b0 {
        row[b0..b1].iter().sum::<f64>() / (b1 - b0) as f64
    } else {
        smooth.iter().cloned().fold(0.0, f64::max)
    };
    let half = 0.5 * bulk;
    let Some(top) = smooth.iter().rposition(|&f| f >= half) else {
        return 0.0;
    };
    match smooth.get(top + 1) {
        Some(&next) if smooth[top] > next => {
            z_m[top] + bin_m * (smooth[top] - half) / (smooth[top] - next)
        }
        _ => z_m[top],
    }
}

impl PhiField {
    /// Bed height of every frame (m), by [`bed_height_m`].
    pub fn bed_heights_m(&self, sphere_diameter_m: f64) -> Vec<f64> {
        (0..self.frames())
            .map(|k| bed_height_m(self.row(k), &self.z_m, self.bin_m, sphere_diameter_m))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spheres::SphereRecord;

    fn snapshot(t: f64, spheres: &[([f64; 3], f64)]) -> Snapshot {
        Snapshot {
            frame: 0,
            time_s: t,
            spheres: spheres
                .iter()
                .enumerate()
                .map(|(i, &(position, radius))| SphereRecord {
                    element: i as u64,
                    sphere: 0,
                    position,
                    radius,
                    velocity: [0.0; 3],
                })
                .collect(),
        }
    }

    #[test]
    fn detections_give_the_bed_height_whatever_their_share() {
        // 1, 3 or 5 visible beads per layer of d = 4.8 mm, 21 layers (centres at (j + ½) d): H
        // within d/4 of the top 21 d, whatever the number per layer.
        let d: f64 = 0.0048;
        let heights: Vec<f64> = [1usize, 3, 5]
            .iter()
            .map(|&per_layer| {
                let layers = (0.1 / d).round() as usize;
                let zs: Vec<f64> = (0..layers)
                    .flat_map(|j| std::iter::repeat_n((j as f64 + 0.5) * d, per_layer))
                    .collect();
                let f = PhiField::from_detections([(0.0, zs)], 0.0254, 0.2, d / 4.0, d / 2.0);
                f.bed_heights_m(d)[0] - layers as f64 * d
            })
            .collect();
        for h in &heights {
            assert!(h.abs() < d / 4.0, "H − top: {heights:?}");
        }
    }

    #[test]
    fn from_spheres_conserves_the_solid_volume() {
        // Spheres of several radii straddling bin edges, all inside [0, L]: Σ φ·A·bin equals
        // the spheres' volume to 1e-9 (relative).
        let d_pipe = 0.0254;
        let sph: Vec<([f64; 3], f64)> = (0..40)
            .map(|i| {
                let r = 0.0015 + 0.0001 * (i % 7) as f64;
                ([0.003, -0.002, 0.004 + 0.0037 * i as f64], r)
            })
            .collect();
        let snaps = [snapshot(0.0, &sph), snapshot(0.01, &sph[..10])];
        let f = PhiField::from_spheres(&snaps, d_pipe, 0.2, 0.0048);
        let area = 0.25 * PI * d_pipe * d_pipe;
        for (k, set) in [&sph[..], &sph[..10]].iter().enumerate() {
            let v: f64 = f.row(k).iter().sum::<f64>() * area * f.bin_m;
            let exact: f64 = set.iter().map(|s| 4.0 / 3.0 * PI * s.1.powi(3)).sum();
            assert!((v / exact - 1.0).abs() < 1e-9, "frame {k}: {v} vs {exact}");
        }
        assert_eq!(f.frames(), 2);
        assert_eq!(f.bins(), 42);
    }

    #[test]
    fn phi_csv_round_trip_is_exact() {
        let mut f = PhiField::new(0.05, 0.0048);
        for k in 0..3 {
            let row: Vec<f64> = (0..f.bins())
                .map(|i| 0.1 * i as f64 / 7.0 + k as f64 * 1e-3)
                .collect();
            f.push_row(0.01 * k as f64 + 0.1, &row);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("phi.csv");
        f.write_csv(&p).unwrap();
        let g = PhiField::read_csv(&p).unwrap();
        assert_eq!(g.z_m, f.z_m);
        assert_eq!(g.times_s, f.times_s);
        assert_eq!(g.phi, f.phi);
        assert!((g.bin_m / f.bin_m - 1.0).abs() < 1e-12);
        // No temporary file left beside it.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_bad_phi_csv_names_line_and_column() {
        let p = Path::new("bad/phi.csv");
        let text = "time_s,z_m,solids_fraction\n0,0.0024,0.5\n0,0.0072,0.4\n0.01,0.0024,0.5\n0.01,0.0072,abc\n";
        let e = PhiField::parse_csv(text, p).unwrap_err().to_string();
        assert!(
            e.contains("bad/phi.csv") && e.contains("line 5") && e.contains("solids_fraction"),
            "{e}"
        );
        assert!(e.contains("expected a solids fraction"), "{e}");
        let text = "time_s,z_m,solids_fraction\n0,0.0024,0.5\n0,0.0072,0.4\n0.01,0.0024,0.5\n0.01,0.0080,0.4\n";
        let e = PhiField::parse_csv(text, p).unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("`z_m`"), "{e}");
        let e = PhiField::parse_csv("time,z_m,solids_fraction\n", p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1") && e.contains("time_s"), "{e}");
        let text = "time_s,z_m,solids_fraction\n0.02,0.0024,0.5\n0.01,0.0024,0.5\n";
        let e = PhiField::parse_csv(text, p).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("time_s"), "{e}");
    }

    #[test]
    fn bed_height_of_a_uniform_column() {
        // φ = 0.5 on [0, 0.1234] m exactly (partial last bin): H within 0.1 bin of the truth,
        // plus half a bin where the smoothing window has an even number of bins (the window
        // i − w/2 .. i + w/2 of the simulator's definition is centred half a bin low).
        for bin in [0.0048, 0.0006] {
            let mut f = PhiField::new(0.3, bin);
            let h = 0.1234;
            let row: Vec<f64> = f
                .z_m
                .iter()
                .map(|z| 0.5 * ((h - (z - 0.5 * bin)) / bin).clamp(0.0, 1.0))
                .collect();
            f.push_row(0.0, &row);
            let got = f.bed_heights_m(0.0048)[0];
            let w = (0.0048 / bin).round() as usize;
            let tol = 0.1 * bin + if w.is_multiple_of(2) { 0.5 * bin } else { 0.0 };
            assert!((got - h).abs() < tol, "bin {bin}: {got}");
        }
        assert_eq!(
            bed_height_m(&[0.0; 5], &[0.1, 0.2, 0.3, 0.4, 0.5], 0.1, 0.1),
            0.0
        );
    }
}
