//! Synthetic beds for benchmarks, documentation pictures and tests: clumps of touching
//! spheres (loose spheres, duos, trios in a line) dropped one by one into the tube.

use super::shading::{gaussian, splitmix64};
use super::Sphere;
use crate::spheres::particle_id;

/// What bed to build.
#[derive(Debug, Clone, PartialEq)]
pub struct BedSpec {
    /// Number of elements (clumps).
    pub elements: usize,
    /// Spheres per element: 1 (loose), 2 (duo), 3 (trio, in a line).
    pub spheres_per_element: usize,
    /// Sphere diameter (m). Paper: 4.8 mm.
    pub sphere_diameter_m: f64,
    /// Inner tube diameter (m). Paper: 25.4 mm.
    pub tube_diameter_m: f64,
    /// Height (m) of the bed's base (the distributor is at 0).
    pub bottom_m: f64,
    /// Standard deviation (m/s) of each velocity component, one velocity per element.
    pub speed_m_s: f64,
    /// Random drop positions tried per element; the lowest resting place wins.
    pub trials: usize,
    /// Random seed.
    pub seed: u64,
}

impl Default for BedSpec {
    /// The paper's 300 duos (600 spheres of 4.8 mm in the 25.4 mm tube), gently moving.
    fn default() -> Self {
        BedSpec {
            elements: 300,
            spheres_per_element: 2,
            sphere_diameter_m: 4.8e-3,
            tube_diameter_m: 25.4e-3,
            bottom_m: 0.0,
            speed_m_s: 0.05,
            trials: 24,
            seed: 1,
        }
    }
}

/// A counter-based random stream.
struct Stream(u64);

impl Stream {
    fn bits(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(1);
        splitmix64(self.0)
    }

    fn uniform(&mut self) -> f64 {
        (self.bits() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        f64::from(gaussian(self.bits()))
    }
}

/// Builds the bed by deposition: each element, with a random orientation and a random
/// position across the tube, falls until it touches the floor or a sphere already placed;
/// of `trials` random tries the lowest is kept, then as many small sideways moves are tried
/// and kept when they let it settle lower (a crude roll into the hollows). Spheres never
/// overlap and stay inside the tube. Ids are `element · 16 + sphere`.
pub fn synthetic_bed(spec: &BedSpec) -> Vec<Sphere> {
    let n = spec.spheres_per_element.max(1);
    let d = spec.sphere_diameter_m;
    let r = 0.5 * d;
    let big_r = 0.5 * spec.tube_diameter_m;
    let mut rng = Stream(splitmix64(spec.seed));
    let mut placed: Vec<Sphere> = Vec::with_capacity(spec.elements * n);
    let offsets = |axis: [f64; 3]| {
        (0..n).map(move |k| {
            let off = (k as f64 - 0.5 * (n - 1) as f64) * d;
            [off * axis[0], off * axis[1], off * axis[2]]
        })
    };
    // Height at which an element at (x, y) with this axis comes to rest; `None` if it does
    // not fit across the tube there.
    let rest = |placed: &[Sphere], x: f64, y: f64, axis: [f64; 3]| -> Option<f64> {
        let mut z = f64::NEG_INFINITY;
        for o in offsets(axis) {
            let p = [x + o[0], y + o[1], o[2]];
            if p[0].hypot(p[1]) > big_r - r {
                return None;
            }
            z = z.max(spec.bottom_m + r - p[2]);
            for q in placed {
                let dh2 = (q.center[0] - p[0]).powi(2) + (q.center[1] - p[1]).powi(2);
                if dh2 < d * d {
                    z = z.max(q.center[2] + (d * d - dh2).sqrt() - p[2]);
                }
            }
        }
        Some(z)
    };
    for element in 0..spec.elements {
        let mut best: Option<(f64, f64, f64, [f64; 3])> = None;
        for _ in 0..spec.trials.max(1) {
            let cz = 2.0 * rng.uniform() - 1.0;
            let phi = std::f64::consts::TAU * rng.uniform();
            let sz = (1.0 - cz * cz).sqrt();
            let axis = [sz * phi.cos(), sz * phi.sin(), cz];
            let room = big_r - r - 0.5 * (n - 1) as f64 * d * sz;
            if room < 0.0 {
                continue;
            }
            let rho = room * rng.uniform().sqrt();
            let ang = std::f64::consts::TAU * rng.uniform();
            let (x, y) = (rho * ang.cos(), rho * ang.sin());
            if let Some(z) = rest(&placed, x, y, axis) {
                if best.is_none_or(|b| z < b.0) {
                    best = Some((z, x, y, axis));
                }
            }
        }
        let Some((mut z, mut x, mut y, axis)) = best else {
            continue;
        };
        let mut step = 0.5 * r;
        for _ in 0..spec.trials {
            let (nx, ny) = (x + step * rng.normal(), y + step * rng.normal());
            if let Some(nz) = rest(&placed, nx, ny, axis) {
                if nz < z {
                    (x, y, z) = (nx, ny, nz);
                }
            }
            step *= 0.9;
        }
        let v = [
            spec.speed_m_s * rng.normal(),
            spec.speed_m_s * rng.normal(),
            spec.speed_m_s * rng.normal(),
        ];
        for (k, o) in offsets(axis).enumerate() {
            placed.push(Sphere {
                id: particle_id(element as u64, k as u32),
                center: [x + o[0], y + o[1], z + o[2]],
                radius: r,
                velocity: v,
            });
        }
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bed_has_no_overlaps_and_stays_in_the_tube() {
        // Tolerance: overlaps below 1e-9 m, walls respected to 1e-9 m.
        let spec = BedSpec {
            elements: 120,
            ..BedSpec::default()
        };
        let bed = synthetic_bed(&spec);
        assert_eq!(bed.len(), 240);
        let r = 0.5 * spec.sphere_diameter_m;
        for (i, a) in bed.iter().enumerate() {
            assert!(a.center[0].hypot(a.center[1]) <= 0.5 * spec.tube_diameter_m - r + 1e-9);
            assert!(a.center[2] >= r - 1e-9);
            for b in &bed[i + 1..] {
                let d2: f64 = (0..3).map(|k| (a.center[k] - b.center[k]).powi(2)).sum();
                assert!(d2.sqrt() >= 2.0 * r - 1e-9, "{} {}", a.id, b.id);
            }
        }
    }
}
