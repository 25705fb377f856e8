//! How beads, tube and background look: lighting of the aluminium beads, the static scene
//! (tube interior, walls, surroundings, lamp glare, illumination fall-off) and sensor noise.
//! Intensities are in grey levels (DN) of the 8-bit output.

use crate::camera::{Camera, Polarity};

/// Lighting of the beads (Blinn–Phong with a reflected back-light rim).
///
/// Per visible surface point of unit normal `n`, viewed from unit direction `v`:
/// `albedo · (ambient + diffuse · max(0, n·L) + specular · max(0, n·H)^(2^sharpness)) +
/// rim · max(0, 1 − 2 (n·v)²)^4`, where `L` is the unit direction toward the key light,
/// `H = (L + v)/|L + v|`, and the rim term is the back light mirrored by the bead at grazing
/// angles (bright edges of backlit metal beads).
#[derive(Debug, Clone, PartialEq)]
pub struct Lighting {
    /// Direction toward the key light (world frame; normalised internally). The camera is at
    /// −y, so a light beside the camera has a negative y component.
    pub key_direction: [f64; 3],
    /// Uniform light (DN).
    pub ambient: f64,
    /// Lambertian gain of the key light (DN).
    pub diffuse: f64,
    /// Peak of the specular highlight (DN).
    pub specular: f64,
    /// Highlight exponent as a power of two: exponent = 2^sharpness.
    pub sharpness: u32,
    /// Back-light reflection at the bead's rim (DN).
    pub rim: f64,
    /// Relative bead-to-bead spread of reflectivity (uniform ±, fixed per bead id).
    pub albedo_spread: f64,
}

impl Lighting {
    /// Bright aluminium beads under LED lamps beside the camera (the paper's look).
    pub fn front_lit() -> Self {
        Lighting {
            key_direction: [0.35, -1.0, 0.25],
            ambient: 18.0,
            diffuse: 125.0,
            specular: 120.0,
            sharpness: 5,
            rim: 8.0,
            albedo_spread: 0.06,
        }
    }

    /// Backlit beads: dark discs with a bright reflected rim.
    pub fn backlit() -> Self {
        Lighting {
            key_direction: [0.35, -1.0, 0.25],
            ambient: 22.0,
            diffuse: 14.0,
            specular: 30.0,
            sharpness: 5,
            rim: 110.0,
            albedo_spread: 0.06,
        }
    }

    /// The lighting that goes with a bead polarity.
    pub fn for_polarity(p: Polarity) -> Self {
        match p {
            Polarity::Bright => Self::front_lit(),
            Polarity::Dark => Self::backlit(),
        }
    }

    /// Light from the camera's direction only, no rim and no spread: a radially symmetric
    /// bead, whose intensity centroid is its projected centre (for accuracy tests).
    pub fn coaxial() -> Self {
        Lighting {
            key_direction: [0.0, -1.0, 0.0],
            rim: 0.0,
            albedo_spread: 0.0,
            ..Self::front_lit()
        }
    }

    /// Unit vector toward the key light.
    pub(crate) fn key_unit(&self) -> [f64; 3] {
        let k = self.key_direction;
        let n = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
        if n > 0.0 && n.is_finite() {
            [k[0] / n, k[1] / n, k[2] / n]
        } else {
            [0.0, -1.0, 0.0]
        }
    }

    /// The per-bead reflectivity factor for a stable id.
    pub(crate) fn albedo(&self, id: u64) -> f64 {
        let u = (splitmix64(id ^ 0xA1B2_C3D4_E5F6_0718) >> 11) as f64 / (1u64 << 53) as f64;
        1.0 + self.albedo_spread * (2.0 * u - 1.0)
    }
}

/// The static scene around the beads.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneStyle {
    /// Behind the beads inside the tube: the far wall and what is behind it (DN).
    pub interior: f64,
    /// The tube wall seen edge-on (DN).
    pub wall: f64,
    /// Outside the tube (DN).
    pub outside: f64,
    /// Line drawn at each wall surface (DN, signed: dark or bright edges).
    pub wall_edge: f64,
    /// Width (px, Gaussian 1/e half-width) of the wall-surface lines.
    pub wall_edge_px: f64,
    /// Transmission of the near wall, applied to the beads and the interior (0–1).
    pub front_transmission: f64,
    /// Reflection of the lamps on the near wall: a streak along the tube (DN).
    pub glare: f64,
    /// Transverse position of the glare streak, as a fraction of the inner radius (signed).
    pub glare_position: f64,
    /// Width (px, Gaussian 1/e half-width) of the glare streak.
    pub glare_px: f64,
    /// Relative drop of the illumination from the picture's centre to its ends along the tube.
    pub vignetting: f64,
}

impl SceneStyle {
    /// Dark tube interior, for bright beads.
    pub fn dark_background() -> Self {
        SceneStyle {
            interior: 12.0,
            wall: 24.0,
            outside: 8.0,
            wall_edge: 30.0,
            wall_edge_px: 1.2,
            front_transmission: 0.93,
            glare: 10.0,
            glare_position: 0.55,
            glare_px: 2.5,
            vignetting: 0.2,
        }
    }

    /// Bright back light, for dark beads.
    pub fn light_background() -> Self {
        SceneStyle {
            interior: 205.0,
            wall: 175.0,
            outside: 220.0,
            wall_edge: -90.0,
            wall_edge_px: 1.2,
            front_transmission: 0.93,
            glare: 8.0,
            glare_position: 0.55,
            glare_px: 2.5,
            vignetting: 0.12,
        }
    }

    /// The scene that goes with a bead polarity.
    pub fn for_polarity(p: Polarity) -> Self {
        match p {
            Polarity::Bright => Self::dark_background(),
            Polarity::Dark => Self::light_background(),
        }
    }
}

/// The static scene, separated into a profile along the tube and one across it (the scene
/// is invariant along the tube, the illumination varies along it only): final value =
/// `illum(along) · (gain(across) · beads + T · background(across) + glare(across))`, where
/// `beads` is the composited bead light and `T` the light left through them.
#[derive(Debug, Clone)]
pub(crate) struct SceneMaps {
    /// The tube runs along the picture's rows (flow enters left or right).
    pub horizontal: bool,
    /// Illumination per pixel along the tube (column index if horizontal, else row).
    pub illum: Vec<f32>,
    /// Near-wall transmission per pixel across the tube.
    pub gain: Vec<f32>,
    /// Background (DN) behind the beads, per pixel across the tube, transmission included.
    pub background: Vec<f32>,
    /// Lamp reflection on the near wall (DN), per pixel across the tube.
    pub glare: Vec<f32>,
}

impl SceneMaps {
    /// Builds the profiles for a camera. The wall surfaces are placed by the impact parameter
    /// of the camera ray (its distance from the tube axis across the tube, which depends on
    /// the transverse image coordinate only), the inner surface at its apparent radius when
    /// refraction is on.
    pub fn new(cam: &Camera, style: &SceneStyle) -> Self {
        let (w, h) = (cam.width_px as usize, cam.height_px as usize);
        let horizontal = cam.horizontal();
        let (n_along, n_across) = if horizontal { (w, h) } else { (h, w) };
        let r_in = cam.inner_radius_m();
        let r_out = cam.outer_radius_m();
        let r_in_seen = match &cam.refraction {
            None => r_in,
            Some(idx) => {
                (r_in * idx.wall_index.min(idx.fluid_index) / idx.outside_index).min(r_out)
            }
        };
        let px_per_m = 1e3 * cam.px_per_mm;
        let along_len = cam.field_axial_mm().max(1e-9);
        let edge = |d: f64, width: f64| (-(d * px_per_m / width).powi(2)).exp();
        // Smooth 1-px transition between regions: weight of "inside radius `rad`".
        let inside = |p: f64, rad: f64| ((rad - p) * px_per_m + 0.5).clamp(0.0, 1.0);
        // Image point at index `i` across the tube, at the picture's middle along it.
        let across_point = |i: usize| {
            let mid = 0.5 * (n_along as f64 - 1.0);
            if horizontal {
                (mid, i as f64)
            } else {
                (i as f64, mid)
            }
        };
        let mut maps = SceneMaps {
            horizontal,
            illum: Vec::with_capacity(n_along),
            gain: Vec::with_capacity(n_across),
            background: Vec::with_capacity(n_across),
            glare: Vec::with_capacity(n_across),
        };
        for i in 0..n_along {
            let (x, y) = if horizontal {
                (i as f64, 0.0)
            } else {
                (0.0, i as f64)
            };
            let (axial_mm, _) = cam.image_to_tube(x, y);
            let a = ((axial_mm - cam.axial_origin_mm) / along_len).clamp(0.0, 1.0);
            maps.illum
                .push((1.0 - style.vignetting * (2.0 * a - 1.0).powi(2)) as f32);
        }
        for i in 0..n_across {
            let (x, y) = across_point(i);
            let ray = cam.camera_ray(x, y);
            let (o, d) = (ray.origin, ray.direction);
            let dxy = d[0].hypot(d[1]).max(1e-12);
            let signed = (o[0] * d[1] - o[1] * d[0]) / dxy;
            let p = signed.abs();
            let in_tube = inside(p, r_in_seen);
            let in_wall = inside(p, r_out) - in_tube;
            let level = in_tube * style.interior
                + in_wall * style.wall
                + (1.0 - in_tube - in_wall) * style.outside
                + style.wall_edge
                    * (edge(p - r_in_seen, style.wall_edge_px)
                        + edge(p - r_out, style.wall_edge_px));
            let trans = 1.0 - (1.0 - style.front_transmission) * inside(p, r_out);
            let glare = style.glare
                * edge(signed - style.glare_position * r_in_seen, style.glare_px)
                * inside(p, r_out);
            maps.gain.push(trans as f32);
            maps.background.push((trans * level.max(0.0)) as f32);
            maps.glare.push(glare as f32);
        }
        maps
    }
}

/// Sensor noise: Gaussian read noise plus shot noise of variance `shot_noise · signal`,
/// drawn from a counter-based hash of (seed, frame, pixel), so that each frame's noise is
/// fixed by the seed whatever the order or thread count of rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Add noise at all.
    pub enabled: bool,
    /// Standard deviation of the read noise (DN).
    pub read_noise_dn: f64,
    /// Shot-noise variance per DN of signal (DN), i.e. 1 / (electrons per DN).
    pub shot_noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for Sensor {
    fn default() -> Self {
        Sensor {
            enabled: true,
            read_noise_dn: 1.5,
            shot_noise: 0.05,
            seed: 0,
        }
    }
}

impl Sensor {
    /// No noise (exact, deterministic pictures).
    pub fn noiseless() -> Self {
        Sensor {
            enabled: false,
            ..Self::default()
        }
    }

    /// Hash base for one frame.
    #[inline]
    pub(crate) fn frame_key(&self, frame: u64) -> u64 {
        splitmix64(self.seed ^ splitmix64(frame.wrapping_add(0x5EED)))
    }
}

/// SplitMix64 finaliser: a fast, well-mixed 64-bit hash.
#[inline(always)]
pub(crate) fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal deviate (approximately: sum of four uniform 16-bit lanes, Irwin–Hall,
/// rescaled to unit variance; tails cut at ±3.46 σ).
#[inline(always)]
pub(crate) fn gaussian(h: u64) -> f32 {
    let s = (h & 0xFFFF) + ((h >> 16) & 0xFFFF) + ((h >> 32) & 0xFFFF) + (h >> 48);
    (s as f32 * (1.0 / 65536.0) - 2.0) * 1.732_050_8
}

/// A 32-bit integer hash (Wellons' "lowbias32"), for per-pixel noise.
#[inline(always)]
pub(crate) fn hash32(x: u32) -> u32 {
    let mut x = x;
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846C_A68B);
    x ^ (x >> 16)
}

/// An approximately standard normal deviate from 32 hash bits: the sum of the four bytes
/// (Irwin–Hall of four discrete uniforms), centred and scaled to unit variance.
#[inline(always)]
pub(crate) fn gaussian32(h: u32) -> f32 {
    let s = (h & 0xFF) + ((h >> 8) & 0xFF) + ((h >> 16) & 0xFF) + (h >> 24);
    // Each byte: mean 127.5, variance (256² − 1)/12.
    (s as f32 - 510.0) * (1.0 / 147.800_54)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussians_have_unit_variance() {
        // Tolerance: 0.01 on the mean and 1 % on the variance over 200 000 draws.
        let n = 200_000u64;
        let draws: [Box<dyn Fn(u64) -> f32>; 2] = [
            Box::new(|i| gaussian(splitmix64(i))),
            Box::new(|i| gaussian32(hash32(i as u32))),
        ];
        for draw in draws {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for i in 0..n {
                let g = f64::from(draw(i));
                s += g;
                s2 += g * g;
            }
            let mean = s / n as f64;
            let var = s2 / n as f64 - mean * mean;
            assert!(
                mean.abs() < 0.01 && (var - 1.0).abs() < 0.01,
                "{mean} {var}"
            );
        }
    }
}
