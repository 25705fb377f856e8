//! Per-pixel rays for the renderer's general path: computed on the fly for the pinhole,
//! tabulated once per camera when rays are refracted through the tube wall. (Orthographic
//! frames need no rays: beads are discs in pixel space.)

use crate::camera::{Camera, Projection};

/// A source of one ray per pixel: `(origin, unit direction)` in metres, `None` where the
/// pixel sees no bead (refraction: the ray cannot enter the liquid).
pub(crate) trait PixelRays: Sync {
    fn ray(&self, col: usize, row: usize) -> Option<([f64; 3], [f64; 3])>;
}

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
    #[inline(always)]
    fn ray(&self, col: usize, row: usize) -> Option<([f64; 3], [f64; 3])> {
        let q = self.plane.at(col, row);
        let d = [q[0] - self.eye[0], q[1] - self.eye[1], q[2] - self.eye[2]];
        let inv = 1.0 / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        Some((self.eye, [d[0] * inv, d[1] * inv, d[2] * inv]))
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
    #[inline(always)]
    fn ray(&self, col: usize, row: usize) -> Option<([f64; 3], [f64; 3])> {
        let r = &self.rays[row * self.width + col];
        if r[0].is_nan() {
            return None;
        }
        Some((
            [f64::from(r[0]), f64::from(r[1]), f64::from(r[2])],
            [f64::from(r[3]), f64::from(r[4]), f64::from(r[5])],
        ))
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
