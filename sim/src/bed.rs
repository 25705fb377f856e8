//! Bed height and packing fraction from sphere positions.
//!
//! The paper measured h_if from images as the position of the bed's top and defined
//! φ0 = N V_p / (A h_if) (Section II; its text inverts the ratio, Table 1 shows the meaning).
//! From a simulation we take the top as the height where the cross-section-averaged solids
//! fraction φ(z), smoothed over one sphere diameter, falls to half its value in the bulk of the
//! bed: for a bed with a rough top this is the mean level of the top layer, which is what an
//! image of the bed's edge shows. The packing fraction is then N V_p / (A H), as in the paper.

use nalgebra::Vector3;

/// Axial solids-fraction profile: exact volume of every sphere slice in bins of `dz_m`
/// from z = 0, divided by the bin volume (pipe area × dz).
pub fn solids_fraction_profile(
    pos: &[Vector3<f64>],
    radius: &[f64],
    pipe_area_m2: f64,
    length_m: f64,
    dz_m: f64,
) -> Vec<f64> {
    let nbins = ((length_m / dz_m).ceil() as usize).max(1);
    let mut vol = vec![0.0; nbins];
    // Volume of the part of a sphere (radius r, centre 0) below height u.
    let below = |u: f64, r: f64| -> f64 {
        let u = u.clamp(-r, r);
        std::f64::consts::PI * (r * r * (u + r) - (u * u * u + r * r * r) / 3.0)
    };
    for (p, &r) in pos.iter().zip(radius) {
        let lo = (((p.z - r) / dz_m).floor().max(0.0) as usize).min(nbins - 1);
        let hi = (((p.z + r) / dz_m).floor().max(0.0) as usize).min(nbins - 1);
        for (b, v) in vol.iter_mut().enumerate().take(hi + 1).skip(lo) {
            let (z0, z1) = (b as f64 * dz_m - p.z, (b + 1) as f64 * dz_m - p.z);
            *v += below(z1, r) - below(z0, r);
        }
    }
    let cell = pipe_area_m2 * dz_m;
    vol.iter().map(|v| v / cell).collect()
}

/// Bed height and packing measured from sphere positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedMeasure {
    /// Bed height H (m): where the smoothed φ(z) falls to half the bulk value.
    pub height_m: f64,
    /// Packing fraction by the paper's definition, N V_p / (A H).
    pub packing_fraction: f64,
    /// Solids fraction in the bulk of the bed (between d and 1.2 × the centroid height).
    pub bulk_fraction: f64,
}

/// Measures the bed (see the module documentation for the definition).
pub fn measure_bed(
    pos: &[Vector3<f64>],
    radius: &[f64],
    pipe_area_m2: f64,
    length_m: f64,
) -> BedMeasure {
    let none = BedMeasure {
        height_m: 0.0,
        packing_fraction: 0.0,
        bulk_fraction: 0.0,
    };
    if pos.is_empty() {
        return none;
    }
    let d = 2.0 * radius.iter().cloned().fold(0.0, f64::max);
    let dz = d / 8.0;
    let phi = solids_fraction_profile(pos, radius, pipe_area_m2, length_m, dz);
    // Moving average over one diameter (8 bins).
    let w = 8usize;
    let smooth: Vec<f64> = (0..phi.len())
        .map(|i| {
            let a = i.saturating_sub(w / 2);
            let b = (i + w / 2).min(phi.len());
            phi[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    let volume: f64 = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    let z_centroid = pos
        .iter()
        .zip(radius)
        .map(|(p, r)| p.z * r * r * r)
        .sum::<f64>()
        / radius.iter().map(|r| r * r * r).sum::<f64>();
    let (b0, b1) = (
        (d / dz) as usize,
        ((1.2 * z_centroid / dz) as usize).min(phi.len()),
    );
    let bulk = if b1 > b0 {
        phi[b0..b1].iter().sum::<f64>() / (b1 - b0) as f64
    } else {
        smooth.iter().cloned().fold(0.0, f64::max)
    };
    let half = 0.5 * bulk;
    let Some(top) = smooth.iter().rposition(|&f| f >= half) else {
        return none;
    };
    // Interpolate the crossing between bin centres `top` and `top + 1`.
    let z_of = |i: usize| (i as f64 + 0.5) * dz;
    let height_m = match smooth.get(top + 1) {
        Some(&next) if smooth[top] > next => {
            z_of(top) + dz * (smooth[top] - half) / (smooth[top] - next)
        }
        _ => z_of(top),
    };
    BedMeasure {
        height_m,
        packing_fraction: volume / (pipe_area_m2 * height_m),
        bulk_fraction: bulk,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_conserves_the_solid_volume() {
        let pos = vec![
            Vector3::new(0.0, 0.0, 0.0101),
            Vector3::new(0.003, 0.0, 0.0177),
        ];
        let radius = vec![0.0024, 0.0024];
        let area = 5.0e-4;
        let dz = 0.0007;
        let phi = solids_fraction_profile(&pos, &radius, area, 0.05, dz);
        let v: f64 = phi.iter().sum::<f64>() * area * dz;
        let exact = 2.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.0024f64.powi(3);
        assert!((v / exact - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_uniform_column_has_its_true_height() {
        // Spheres on a fine lattice filling z ∈ [0, 0.1] m uniformly: H = 0.1 m within 2 %.
        let mut pos = vec![];
        let r = 0.0005;
        let mut z = r;
        while z < 0.1 {
            for i in 0..4 {
                for j in 0..4 {
                    pos.push(Vector3::new(i as f64 * 0.001, j as f64 * 0.001, z));
                }
            }
            z += 0.001;
        }
        let radius = vec![r; pos.len()];
        let m = measure_bed(&pos, &radius, 1.6e-5, 0.2);
        assert!((m.height_m / 0.1 - 1.0).abs() < 0.02, "{m:?}");
    }
}
