//! Beads shadowing beads: how much of the lamps each bead sees past the others.
//!
//! Under the paper's lighting (LED lamps beside the camera, opaque aluminium beads) a bead
//! seen through a gap of the wall layer is lit only through the gaps: it looks dim, while the
//! wall layer in front looks bright. Per bead, rays leave the surface point facing each
//! sample direction and run to the tube wall; a ray that meets another sphere is blocked.
//! The key light's visibility is the share of unblocked rays in a cone round the key
//! direction (an area lamp), the ambient light's over the hemisphere facing the camera
//! (light scattered in the water box). One value per bead and frame, not per pixel: a bead
//! is dimmed as a whole, which is what a tracker's brightness cut sees.

use super::Sphere;

/// Sampling of the lamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowParams {
    /// Half-angle (rad) of the key lamp's cone round the key direction (default 0.35: a
    /// lamp ≈ 0.2 m wide at ≈ 0.3 m).
    pub key_cone_rad: f64,
    /// Rays toward the key lamp per bead (default 12).
    pub key_rays: usize,
    /// Rays over the camera-side hemisphere per bead (default 12).
    pub ambient_rays: usize,
}

impl Default for ShadowParams {
    fn default() -> Self {
        ShadowParams {
            key_cone_rad: 0.35,
            key_rays: 12,
            ambient_rays: 12,
        }
    }
}

/// Light reaching one bead, 0 (fully shadowed) to 1 (open to the lamps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeadLight {
    pub key: f64,
    pub ambient: f64,
}

impl BeadLight {
    /// Nothing in the way.
    pub const OPEN: BeadLight = BeadLight {
        key: 1.0,
        ambient: 1.0,
    };
}

/// Sample directions, fixed per renderer.
#[derive(Debug, Clone)]
pub struct LampSamples {
    key: Vec<[f64; 3]>,
    ambient: Vec<[f64; 3]>,
}

/// Orthonormal vectors perpendicular to the unit vector `a`.
fn basis(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let t = if a[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = cross(a, t);
    let n = norm(u);
    let u = [u[0] / n, u[1] / n, u[2] / n];
    (u, cross(a, u))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// `n` directions spread evenly (golden-angle spiral) over the cap of half-angle `cap_rad`
/// round the unit vector `axis`, equal solid angle each; `cosine` weights them toward the
/// axis as Lambert's law does (for the ambient hemisphere).
fn cap_directions(axis: [f64; 3], cap_rad: f64, n: usize, cosine: bool) -> Vec<[f64; 3]> {
    let (u, v) = basis(axis);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let f = (i as f64 + 0.5) / n as f64;
            // Uniform in cos θ over the cap, or in sin² θ (cosine-weighted).
            let (sin_t, cos_t) = if cosine {
                let s = (f * cap_rad.sin().powi(2)).sqrt();
                (s, (1.0 - s * s).sqrt())
            } else {
                let c = 1.0 - f * (1.0 - cap_rad.cos());
                ((1.0 - c * c).max(0.0).sqrt(), c)
            };
            let phi = golden * i as f64;
            let (sp, cp) = phi.sin_cos();
            [0, 1, 2].map(|k| cos_t * axis[k] + sin_t * (cp * u[k] + sp * v[k]))
        })
        .collect()
}

impl LampSamples {
    /// Samples for the unit key direction `key` (the camera looks along +y).
    pub fn new(key: [f64; 3], p: &ShadowParams) -> Self {
        LampSamples {
            key: cap_directions(key, p.key_cone_rad, p.key_rays.max(1), false),
            ambient: cap_directions(
                [0.0, -1.0, 0.0],
                std::f64::consts::FRAC_PI_2,
                p.ambient_rays.max(1),
                true,
            ),
        }
    }

    /// The light reaching each of `spheres` in a tube of inner radius `tube_radius_m`
    /// (axis x = y = 0), in input order, into `out`.
    pub fn light(&self, spheres: &[Sphere], tube_radius_m: f64, out: &mut Vec<BeadLight>) {
        out.clear();
        let mut by_z: Vec<(f64, u32)> = spheres
            .iter()
            .enumerate()
            .filter(|(_, s)| s.center.iter().all(|x| x.is_finite()) && s.radius > 0.0)
            .map(|(i, s)| (s.center[2], i as u32))
            .collect();
        by_z.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let r_max = spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
        for (i, s) in spheres.iter().enumerate() {
            if !(s.center.iter().all(|x| x.is_finite()) && s.radius > 0.0) {
                out.push(BeadLight::OPEN);
                continue;
            }
            let open = |dirs: &[[f64; 3]]| {
                let free = dirs
                    .iter()
                    .filter(|d| !blocked(spheres, &by_z, r_max, i, s, **d, tube_radius_m))
                    .count();
                free as f64 / dirs.len() as f64
            };
            out.push(BeadLight {
                key: open(&self.key),
                ambient: open(&self.ambient),
            });
        }
    }
}

/// Whether the ray from the surface of sphere `i` along unit `d` meets another sphere before
/// it leaves the tube.
fn blocked(
    spheres: &[Sphere],
    by_z: &[(f64, u32)],
    r_max: f64,
    i: usize,
    s: &Sphere,
    d: [f64; 3],
    tube_radius_m: f64,
) -> bool {
    let o = [0, 1, 2].map(|k| s.center[k] + s.radius * d[k]);
    // Path length to the wall: |o_xy + t d_xy| = R.
    let a = d[0] * d[0] + d[1] * d[1];
    let b = o[0] * d[0] + o[1] * d[1];
    let c = o[0] * o[0] + o[1] * o[1] - tube_radius_m * tube_radius_m;
    let t_max = if a > 1e-12 {
        (-b + (b * b - a * c).max(0.0).sqrt()) / a
    } else {
        // Along the axis: as far as a lamp could reach past a tube diameter.
        4.0 * tube_radius_m
    }
    .clamp(0.0, 4.0 * tube_radius_m);
    let z_end = o[2] + t_max * d[2];
    let (z_lo, z_hi) = (o[2].min(z_end) - r_max, o[2].max(z_end) + r_max);
    let first = by_z.partition_point(|e| e.0 < z_lo);
    by_z[first..]
        .iter()
        .take_while(|e| e.0 <= z_hi)
        .filter(|e| e.1 as usize != i)
        .any(|e| {
            let q = &spheres[e.1 as usize];
            let w = [0, 1, 2].map(|k| q.center[k] - o[k]);
            let t = (w[0] * d[0] + w[1] * d[1] + w[2] * d[2]).clamp(0.0, t_max);
            let p = [0, 1, 2].map(|k| w[k] - t * d[k]);
            p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < q.radius * q.radius
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(id: u64, c: [f64; 3]) -> Sphere {
        Sphere {
            id,
            center: c,
            radius: 0.0024,
            velocity: [0.0; 3],
        }
    }

    #[test]
    fn a_lone_bead_is_open_and_a_bead_behind_a_wall_of_beads_is_dark() {
        let p = ShadowParams::default();
        let lamps = LampSamples::new([0.0, -1.0, 0.0], &p);
        let mut out = Vec::new();
        lamps.light(&[sphere(0, [0.0, 0.0, 0.05])], 0.0127, &mut out);
        assert_eq!(out, vec![BeadLight::OPEN]);
        // A bead at the axis behind a close-packed sheet of beads on the camera's side
        // (y = −7.2 mm, a hexagonal sheet of 4.8 mm spheres): no key ray gets through the
        // sheet's gaps in the narrow cone, little ambient light does.
        let mut beads = vec![sphere(0, [0.0, 0.0, 0.05])];
        let mut id = 1;
        for row in -3i32..=3 {
            for col in -3i32..=3 {
                let x = f64::from(col) * 0.0048 + if row % 2 == 0 { 0.0 } else { 0.0024 };
                let z = 0.05 + f64::from(row) * 0.0048 * 0.866;
                beads.push(sphere(id, [x, -0.0072, z]));
                id += 1;
            }
        }
        lamps.light(&beads, 0.0127, &mut out);
        assert_eq!(out[0].key, 0.0, "{:?}", out[0]);
        assert!(out[0].ambient < 0.35, "{:?}", out[0]);
        // The sheet itself faces the camera in the open.
        assert_eq!(out[1 + 24].key, 1.0, "{:?}", out[25]);
    }

    #[test]
    fn directions_are_unit_and_inside_their_cap() {
        let axis = [0.35f64, -1.0, 0.25];
        let n = norm(axis);
        let axis = axis.map(|a| a / n);
        for d in cap_directions(axis, 0.35, 12, false) {
            assert!((norm(d) - 1.0).abs() < 1e-12);
            let c = d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2];
            assert!(c >= 0.35f64.cos() - 1e-12, "{c}");
        }
        for d in cap_directions([0.0, -1.0, 0.0], std::f64::consts::FRAC_PI_2, 12, true) {
            assert!(d[1] <= 0.0);
        }
    }
}
