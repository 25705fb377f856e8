//! Per-pixel rays for the renderer's general path: computed on the fly for the pinhole,
//! tabulated once per camera when rays are refracted through the tube wall. (Orthographic
//! frames need no rays: beads are discs in pixel space.)

use super::kernel::RayRow;
use crate::camera::{Camera, Projection};

/// A source of one ray per pixel, in metres, origins relative to [`PixelRays::reference`].
pub(crate) trait PixelRays: Sync {
    /// The point ray origins are measured from (m).
    fn reference(&self) -> [f64; 3];
    /// A bead's image area is known analytically (straight rays).
    fn analytic_area(&self) -> bool;
    /// Fills `out` with the rays of `n` pixels of `row` from column `c_lo` on (columns past
    /// the picture get harmless rays). Returns true if some pixel has no ray (it sees no
    /// bead: refraction where the ray cannot enter the liquid); those get a ray that misses
    /// every bead.
    fn fill_row(&self, row: usize, c_lo: usize, n: usize, out: &mut RayRow) -> bool;
}

/// Origin of a ray that misses every bead (1 m to the side of the tube).
const NOWHERE: [f32; 3] = [1.0, 0.0, 0.0];

/// Affine map pixel → world point on a plane: `p0 + col · dc + row · dr`.
#[derive(Debug, Clone, Copy)]
struct Affine {
    p0: [f64; 3],
    dc: [f64; 3],
    dr: [f64; 3],
}

impl Affine {
    fn new(cam: &Camera) -> Self {
        let p0 = cam.midplane_point(0.0, 0.0);
        let pc = cam.midplane_point(1.0, 0.0);
        let pr = cam.midplane_point(0.0, 1.0);
        let d = |a: [f64; 3]| [a[0] - p0[0], a[1] - p0[1], a[2] - p0[2]];
        Affine {
            p0,
            dc: d(pc),
            dr: d(pr),
        }
    }

    #[inline(always)]
    fn at(&self, col: usize, row: usize) -> [f64; 3] {
        let (c, r) = (col as f64, row as f64);
        [
            self.p0[0] + c * self.dc[0] + r * self.dr[0],
            self.p0[1] + c * self.dc[1] + r * self.dr[1],
            self.p0[2] + c * self.dc[2] + r * self.dr[2],
        ]
    }
}

/// Rays from a pinhole through the pixels' mid-plane points.
#[derive(Debug, Clone)]
pub(crate) struct Pinhole {
    plane: Affine,
    eye: [f64; 3],
}

impl PixelRays for Pinhole {
    fn reference(&self) -> [f64; 3] {
        self.eye
    }

    fn analytic_area(&self) -> bool {
        true
    }

    #[inline(always)]
    fn fill_row(&self, row: usize, c_lo: usize, n: usize, out: &mut RayRow) -> bool {
        // Direction to the mid-plane point of column c_lo + j: v0 + j·dc (relative to the
        // eye, so origins are 0), normalised.
        let q = self.plane.at(c_lo, row);
        let v0 = [0, 1, 2].map(|k| (q[k] - self.eye[k]) as f32);
        let dc = self.plane.dc.map(|x| x as f32);
        for o in &mut out.o {
            o[..n].fill(0.0);
        }
        let [dx, dy, dz] = &mut out.d;
        let (dx, dy, dz) = (&mut dx[..n], &mut dy[..n], &mut dz[..n]);
        for j in 0..n {
            let t = j as f32;
            let v = [v0[0] + t * dc[0], v0[1] + t * dc[1], v0[2] + t * dc[2]];
            let inv = 1.0 / (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            dx[j] = v[0] * inv;
            dy[j] = v[1] * inv;
            dz[j] = v[2] * inv;
        }
        false
    }
}

/// Tabulated rays (refraction): origin and direction per pixel in `f32`, origin NaN where
/// there is no ray.
#[derive(Debug, Clone)]
pub(crate) struct Table {
    width: usize,
    rays: Vec<[f32; 6]>,
}

impl PixelRays for Table {
    fn reference(&self) -> [f64; 3] {
        [0.0; 3]
    }

    fn analytic_area(&self) -> bool {
        false
    }

    #[inline(always)]
    fn fill_row(&self, row: usize, c_lo: usize, n: usize, out: &mut RayRow) -> bool {
        let mut missing = false;
        let start = row * self.width;
        for j in 0..n {
            let col = c_lo + j;
            let r = if col < self.width {
                self.rays[start + col]
            } else {
                [f32::NAN; 6]
            };
            let (o, d) = if r[0].is_nan() {
                missing |= col < self.width;
                (NOWHERE, [0.0, 1.0, 0.0])
            } else {
                ([r[0], r[1], r[2]], [r[3], r[4], r[5]])
            };
            for k in 0..3 {
                out.o[k][j] = o[k];
                out.d[k][j] = d[k];
            }
        }
        missing
    }
}

/// The ray source for a camera.
#[derive(Debug, Clone)]
pub(crate) enum Optics {
    /// Parallel rays along +y: the renderer works in pixel space, no rays needed.
    Orthographic,
    Pinhole(Pinhole),
    Table(Table),
}

impl Optics {
    /// A bead's image area is known analytically (no refraction).
    pub fn analytic_area(&self) -> bool {
        match self {
            Optics::Orthographic => true,
            Optics::Pinhole(p) => p.analytic_area(),
            Optics::Table(t) => t.analytic_area(),
        }
    }

    pub fn new(cam: &Camera) -> Self {
        if cam.refraction.is_some() {
            let (w, h) = (cam.width_px as usize, cam.height_px as usize);
            let mut rays = Vec::with_capacity(w * h);
            for row in 0..h {
                for col in 0..w {
                    rays.push(match cam.pixel_ray(col as f64, row as f64) {
                        Some(r) => {
                            let (o, d) = (r.origin, r.direction);
                            [
                                o[0] as f32,
                                o[1] as f32,
                                o[2] as f32,
                                d[0] as f32,
                                d[1] as f32,
                                d[2] as f32,
                            ]
                        }
                        None => [f32::NAN; 6],
                    });
                }
            }
            return Optics::Table(Table { width: w, rays });
        }
        let plane = Affine::new(cam);
        match cam.projection {
            Projection::Orthographic => Optics::Orthographic,
            Projection::Perspective => Optics::Pinhole(Pinhole {
                plane,
                eye: cam.pinhole_m(),
            }),
        }
    }
}
