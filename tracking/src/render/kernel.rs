//! Row kernels: one blur sample of one bead over a run of columns of one row, branch-free
//! `f32` loops the compiler vectorises; and the compositing of a row behind what the pixels
//! already hold.

use super::shading::Lighting;
use super::shadow::BeadLight;

/// Columns per SIMD lane group of the row kernels (row buffers come in whole groups).
pub(crate) const LANES: usize = 8;

/// Highest highlight sharpness (exponent 2^8 = 256) the renderer distinguishes.
pub(crate) const MAX_SHARPNESS: u32 = 8;

/// Calls `$f::<SHARP>($args)` (or the method `$recv.$f::<SHARP>($args)`) with the highlight
/// sharpness `$s` (0–8) as a constant.
macro_rules! with_sharpness {
    ($s:expr, $recv:ident . $f:ident($($args:expr),* $(,)?)) => {
        match $s {
            0 => $recv.$f::<0>($($args),*),
            1 => $recv.$f::<1>($($args),*),
            2 => $recv.$f::<2>($($args),*),
            3 => $recv.$f::<3>($($args),*),
            4 => $recv.$f::<4>($($args),*),
            5 => $recv.$f::<5>($($args),*),
            6 => $recv.$f::<6>($($args),*),
            7 => $recv.$f::<7>($($args),*),
            _ => $recv.$f::<{ $crate::render::kernel::MAX_SHARPNESS }>($($args),*),
        }
    };
    ($s:expr, $f:ident($($args:expr),* $(,)?)) => {
        match $s {
            0 => $f::<0>($($args),*),
            1 => $f::<1>($($args),*),
            2 => $f::<2>($($args),*),
            3 => $f::<3>($($args),*),
            4 => $f::<4>($($args),*),
            5 => $f::<5>($($args),*),
            6 => $f::<6>($($args),*),
            7 => $f::<7>($($args),*),
            _ => $f::<{ $crate::render::kernel::MAX_SHARPNESS }>($($args),*),
        }
    };
}
pub(crate) use with_sharpness;

/// A bead's shading constants (grey levels, reflectivity included).
///
/// Shade of a surface point: `ambient + diffuse · n·L + specular · (n·H)^(2^SHARP) +
/// rim · max(0, 1 − 2 (n·v)²)^4`, with `n·L` and `n·H` clamped at 0 (see [`Lighting`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct BeadLook {
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub rim: f32,
}

impl BeadLook {
    /// The look of a bead of reflectivity `albedo` that receives the shares `light` of the
    /// ambient and key light (the back light's rim is not shadowed).
    pub fn new(l: &Lighting, albedo: f64, light: BeadLight) -> Self {
        BeadLook {
            ambient: (albedo * light.ambient * l.ambient) as f32,
            diffuse: (albedo * light.key * l.diffuse) as f32,
            specular: (albedo * light.key * l.specular) as f32,
            rim: l.rim as f32,
        }
    }

    #[inline(always)]
    pub fn shade<const SHARP: u32>(&self, ndl: f32, ndh: f32, ndv: f32) -> f32 {
        let spec = ndh.max(0.0).powi(1 << SHARP);
        let g = (1.0 - 2.0 * ndv * ndv).max(0.0);
        let g2 = g * g;
        self.ambient + self.diffuse * ndl.max(0.0) + self.specular * spec + self.rim * g2 * g2
    }
}

/// A bead in pixel space (orthographic path): radius (px) and the key and half vectors in
/// the picture's axes, `[·ĉ, ·r̂, ·ŷ]` (column, row and depth directions).
pub(crate) struct FlatBead {
    pub r2: f32,
    pub inv_r: f32,
    pub inv_2r: f32,
    pub key: [f32; 3],
    pub half: [f32; 3],
    pub look: BeadLook,
}

/// Adds one blur sample of a flat bead to a row: at column offset `x0 + j` and row offset
/// `dy` (px) from the sample's centre, coverage α to `a_acc[j]` and α·shade to `l_acc[j]`.
/// The unit normal is (Δc·ĉ + Δr·r̂ − h·ŷ)/R with h the surface height toward the camera.
#[inline(always)]
pub(crate) fn flat_row<const SHARP: u32>(
    p: &FlatBead,
    x0: f32,
    dy: f32,
    a_acc: &mut [f32],
    l_acc: &mut [f32],
) {
    let y_key = dy * p.key[1];
    let y_half = dy * p.half[1];
    let dy2 = dy * dy;
    let n = a_acc.len().min(l_acc.len());
    let (a_acc, l_acc) = (&mut a_acc[..n], &mut l_acc[..n]);
    for j in 0..n {
        let x = x0 + j as f32;
        let left = p.r2 - (x * x + dy2);
        let a = (0.5 + left * p.inv_2r).clamp(0.0, 1.0);
        let hgt = left.max(0.0).sqrt();
        let ndl = (x * p.key[0] + y_key - hgt * p.key[2]) * p.inv_r;
        let ndh = (x * p.half[0] + y_half - hgt * p.half[2]) * p.inv_r;
        let shade = p.look.shade::<SHARP>(ndl, ndh, hgt * p.inv_r);
        a_acc[j] += a;
        l_acc[j] += a * shade;
    }
}

/// The rays of a run of pixels, origins relative to a reference point (m), directions unit.
#[derive(Debug, Clone, Default)]
pub(crate) struct RayRow {
    pub o: [Vec<f32>; 3],
    pub d: [Vec<f32>; 3],
}

impl RayRow {
    /// Makes room for `n` rays.
    pub fn resize(&mut self, n: usize) {
        for v in self.o.iter_mut().chain(self.d.iter_mut()) {
            v.resize(n, 0.0);
        }
    }
}

/// A bead for the ray path: centre relative to the rays' reference point (m), radius (m),
/// coverage ramp α = ½ + (r² − ρ²)·ramp, key and half vectors in the world frame.
pub(crate) struct RayBead {
    pub r2: f32,
    pub inv_r: f32,
    pub ramp: f32,
    pub key: [f32; 3],
    pub half: [f32; 3],
    pub look: BeadLook,
}

/// Adds one blur sample of a bead centred at `c` (relative to the rays' reference point) to a
/// row of rays, as [`flat_row`] does: coverage from the ray's distance ρ to the centre, shade
/// at the ray's first hit.
#[inline(always)]
pub(crate) fn ray_row<const SHARP: u32>(
    p: &RayBead,
    c: [f32; 3],
    rays: &RayRow,
    a_acc: &mut [f32],
    l_acc: &mut [f32],
) {
    let n = a_acc.len().min(l_acc.len());
    let (a_acc, l_acc) = (&mut a_acc[..n], &mut l_acc[..n]);
    let (ox, oy, oz) = (&rays.o[0][..n], &rays.o[1][..n], &rays.o[2][..n]);
    let (dx, dy, dz) = (&rays.d[0][..n], &rays.d[1][..n], &rays.d[2][..n]);
    for j in 0..n {
        let oc = [c[0] - ox[j], c[1] - oy[j], c[2] - oz[j]];
        let d = [dx[j], dy[j], dz[j]];
        let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
        let perp = [oc[0] - b * d[0], oc[1] - b * d[1], oc[2] - b * d[2]];
        let left = p.r2 - (perp[0] * perp[0] + perp[1] * perp[1] + perp[2] * perp[2]);
        let a = (0.5 + left * p.ramp).clamp(0.0, 1.0);
        let hgt = left.max(0.0).sqrt();
        // Normal at the hit: −(perp + h·d)/r.
        let nrm = [
            -(perp[0] + hgt * d[0]) * p.inv_r,
            -(perp[1] + hgt * d[1]) * p.inv_r,
            -(perp[2] + hgt * d[2]) * p.inv_r,
        ];
        let ndl = nrm[0] * p.key[0] + nrm[1] * p.key[1] + nrm[2] * p.key[2];
        let ndh = nrm[0] * p.half[0] + nrm[1] * p.half[1] + nrm[2] * p.half[2];
        let shade = p.look.shade::<SHARP>(ndl, ndh, hgt * p.inv_r);
        a_acc[j] += a;
        l_acc[j] += a * shade;
    }
}

/// Composites a row of bead samples (sums over `1 / inv_samples` blur samples) behind what
/// the pixels hold; returns the sums of coverage α and of visible coverage T·α (the
/// accumulators are overwritten with them).
#[inline(always)]
pub(crate) fn composite_row(
    a_acc: &mut [f32],
    l_acc: &mut [f32],
    inv_samples: f32,
    light: &mut [f32],
    through: &mut [f32],
) -> (f32, f32) {
    for (((a, l), li), ti) in a_acc
        .iter_mut()
        .zip(l_acc.iter_mut())
        .zip(light.iter_mut())
        .zip(through.iter_mut())
    {
        let t = *ti;
        let alpha = *a * inv_samples;
        let seen = t * alpha;
        *li += t * *l * inv_samples;
        *ti = t - seen;
        *a = alpha;
        *l = seen;
    }
    (lane_sum(a_acc), lane_sum(l_acc))
}

/// Sum of a slice with four interleaved accumulators.
#[inline(always)]
fn lane_sum(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; 4];
    let mut chunks = x.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            acc[k] += c[k];
        }
    }
    acc.iter().sum::<f32>() + chunks.remainder().iter().sum::<f32>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn highlight_and_rim() {
        // Exact to f32 rounding (1e-3 DN).
        let l = Lighting::front_lit();
        let look = BeadLook::new(&l, 1.0, BeadLight::OPEN);
        // Facing the half-vector: full highlight; at the rim: the rim light only.
        let peak = look.shade::<5>(1.0, 1.0, 1.0);
        assert!((f64::from(peak) - (l.ambient + l.diffuse + l.specular)).abs() < 1e-3);
        let edge = look.shade::<5>(0.0, 0.0, 0.0);
        assert!((f64::from(edge) - (l.ambient + l.rim)).abs() < 1e-3);
        // Lit from behind the surface: no negative light.
        assert!(look.shade::<5>(-1.0, -1.0, 1.0) >= look.ambient);
    }

    #[test]
    fn flat_and_ray_kernels_agree() {
        // A bead seen along +y: the pixel-space and the ray kernels give the same coverage
        // and shade (tolerance 1e-3 in α, 0.05 DN in α·shade), 1 px = 1 mm here.
        let l = Lighting::front_lit();
        let k = [0.35f32, -1.0, 0.25];
        let kn = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
        let key = [k[0] / kn, k[1] / kn, k[2] / kn];
        let h = [key[0], key[1] - 1.0, key[2]];
        let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
        let half = [h[0] / hn, h[1] / hn, h[2] / hn];
        let look = BeadLook::new(&l, 1.0, BeadLight::OPEN);
        let r = 5.0f32;
        // Pixel columns along world x, rows along world z: [·ĉ, ·r̂, ·ŷ] = [x, z, y].
        let flat = FlatBead {
            r2: r * r,
            inv_r: 1.0 / r,
            inv_2r: 0.5 / r,
            key: [key[0], key[2], key[1]],
            half: [half[0], half[2], half[1]],
            look,
        };
        let rb = RayBead {
            r2: (r * 1e-3).powi(2),
            inv_r: 1.0 / (r * 1e-3),
            ramp: 1e3 / (2.0 * r * 1e-3),
            key,
            half,
            look,
        };
        let n = 16;
        let (x0, dy) = (-7.3f32, 2.2f32);
        let mut rays = RayRow::default();
        rays.resize(n);
        for j in 0..n {
            rays.o[0][j] = (x0 + j as f32) * 1e-3;
            rays.o[1][j] = -0.02;
            rays.o[2][j] = dy * 1e-3;
            rays.d[1][j] = 1.0;
        }
        let (mut a1, mut l1) = (vec![0.0; n], vec![0.0; n]);
        let (mut a2, mut l2) = (vec![0.0; n], vec![0.0; n]);
        flat_row::<5>(&flat, x0, dy, &mut a1, &mut l1);
        ray_row::<5>(&rb, [0.0; 3], &rays, &mut a2, &mut l2);
        for j in 0..n {
            assert!((a1[j] - a2[j]).abs() < 1e-3, "{j}: {} {}", a1[j], a2[j]);
            assert!((l1[j] - l2[j]).abs() < 0.05, "{j}: {} {}", l1[j], l2[j]);
        }
    }
}
