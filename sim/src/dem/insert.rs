//! Seeded random insertion of clumps without overlap (as LIGGGHTS `insert/pack` with
//! `overlapcheck yes all_in yes`): uniform positions in a cylindrical region, uniform random
//! orientations, rejected when a sphere would leave the pipe or overlap an earlier one.

use super::clump::ClumpTemplate;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Where to insert.
#[derive(Debug, Clone, Copy)]
pub struct InsertRegion {
    /// Pipe inner radius (m).
    pub pipe_radius_m: f64,
    /// Lowest and highest centre-of-mass height (m).
    pub z_min_m: f64,
    pub z_max_m: f64,
    /// Pipe length (m): spheres must stay below it.
    pub pipe_length_m: f64,
}

/// A placed element.
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    pub pos: Vector3<f64>,
    pub quat: UnitQuaternion<f64>,
}

/// Places `count` elements; `Err(placed)` when the region is too full to place them all
/// within a bounded number of tries.
pub fn insert_random(
    tpl: &ClumpTemplate,
    count: usize,
    region: &InsertRegion,
    seed: u64,
) -> Result<Vec<Placement>, usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let r = tpl.radius_m;
    let min_d2 = (2.0 * r) * (2.0 * r);
    let mut placed: Vec<Placement> = Vec::with_capacity(count);
    let mut centres: Vec<Vector3<f64>> = Vec::with_capacity(count * tpl.offsets.len());
    // Coarse bins along z keep the overlap test cheap.
    let bin_h = 2.0 * tpl.bounding_radius_m;
    let nbins = ((region.pipe_length_m / bin_h).ceil() as usize).max(1);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nbins];
    let bin_of = |z: f64| ((z / bin_h).floor().max(0.0) as usize).min(nbins - 1);
    let max_tries = 200_000 + 2000 * count;
    let mut tries = 0;
    let mut trial: Vec<Vector3<f64>> = Vec::with_capacity(tpl.offsets.len());
    while placed.len() < count {
        tries += 1;
        if tries > max_tries {
            return Err(placed.len());
        }
        let quat = random_orientation(&mut rng);
        let reach = region.pipe_radius_m - r;
        let rho = reach * rng.random::<f64>().sqrt();
        let phi = std::f64::consts::TAU * rng.random::<f64>();
        let z = region.z_min_m + (region.z_max_m - region.z_min_m) * rng.random::<f64>();
        let pos = Vector3::new(rho * phi.cos(), rho * phi.sin(), z);
        trial.clear();
        trial.extend(tpl.offsets.iter().map(|o| pos + quat.transform_vector(o)));
        let inside = trial.iter().all(|c| {
            c.x * c.x + c.y * c.y <= reach * reach && c.z >= r && c.z <= region.pipe_length_m - r
        });
        if !inside {
            continue;
        }
        let clear = trial.iter().all(|c| {
            let b = bin_of(c.z);
            (b.saturating_sub(1)..=(b + 1).min(nbins - 1)).all(|bb| {
                bins[bb]
                    .iter()
                    .all(|&k| (centres[k as usize] - c).norm_squared() >= min_d2)
            })
        });
        if !clear {
            continue;
        }
        for c in &trial {
            bins[bin_of(c.z)].push(centres.len() as u32);
            centres.push(*c);
        }
        placed.push(Placement { pos, quat });
    }
    Ok(placed)
}

/// Uniform random rotation (Shoemake 1992).
fn random_orientation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let tau = std::f64::consts::TAU;
    UnitQuaternion::new_normalize(Quaternion::new(
        b * (tau * u3).cos(),
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::Shape;

    #[test]
    fn inserted_trios_neither_overlap_nor_leave_the_pipe() {
        let tpl = ClumpTemplate::new(Shape::Trio, 4.8e-3, 2760.0, 0.0);
        let region = InsertRegion {
            pipe_radius_m: 0.0127,
            z_min_m: 0.005,
            z_max_m: 0.5,
            pipe_length_m: 0.55,
        };
        let p = insert_random(&tpl, 200, &region, 7).unwrap();
        let centres: Vec<Vector3<f64>> = p
            .iter()
            .flat_map(|pl| {
                tpl.offsets
                    .iter()
                    .map(move |o| pl.pos + pl.quat.transform_vector(o))
            })
            .collect();
        for (i, a) in centres.iter().enumerate() {
            assert!(a.x.hypot(a.y) <= 0.0127 - 2.4e-3 + 1e-12);
            for b in &centres[i + 1..] {
                // Spheres of one trio touch at exactly d; others are farther.
                assert!((a - b).norm() >= 4.8e-3 - 1e-12);
            }
        }
        // Same seed, same placement.
        let q = insert_random(&tpl, 200, &region, 7).unwrap();
        assert_eq!(p[199].pos, q[199].pos);
    }
}
