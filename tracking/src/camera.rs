//! Camera model: how image pixels map onto the tube (ARCHITECTURE.md §4, `camera.toml`).
//!
//! World frame (simulation): metres, z up the tube axis from the distributor, tube axis at
//! x = y = 0. The camera looks along world +y (it stands at negative y), so the picture's
//! transverse direction is world x and depth is world y (smaller y = nearer the camera).
//! Image frame: pixels, x = column, y = row, origin at the centre of the top-left pixel.
//! The transverse image direction (toward the top of a horizontal picture, toward the right of
//! a vertical one) is world +x, so `transverse_mm = 1000·x` and `axial_mm = 1000·z`.
//!
//! Projection ([`Camera::project`], [`Camera::pixel_ray`]):
//! - `orthographic` (default): parallel rays along +y; `px_per_mm` holds at every depth.
//! - `perspective`: a pinhole at `camera_distance_mm` from the tube axis (at world
//!   y = −distance), facing the picture's centre; `px_per_mm` holds on the tube's mid-plane
//!   y = 0, a point at depth y is magnified by `D / (D + y)`.
//! - `refraction` (optional, off by default): rays are traced through the curved tube wall
//!   (two concentric cylinders of radii `tube_diameter_mm / 2` and that plus
//!   `wall_thickness_mm`) with Snell's law at both surfaces, from a medium of index
//!   `outside_index` (1.0: tube in air; 1.333: the paper's water box) through the wall
//!   (`wall_index`, PMMA 1.49) into the liquid (`fluid_index`, water 1.333). The flat window
//!   of a water box is not modelled (orthographic rays cross it at normal incidence). With
//!   refraction on, pixels whose ray cannot enter the liquid (grazing the wall, total internal
//!   reflection) see no bead.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Image side where the flow enters the picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Inlet {
    Left,
    Right,
    Top,
    Bottom,
}

/// Bead appearance: bright beads on a dark background or dark (backlit) beads on a light one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Polarity {
    Bright,
    Dark,
}

/// Projection of the 3-D scene onto the sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// Parallel rays (telecentric lens); the default.
    #[default]
    Orthographic,
    /// Pinhole at `camera_distance_mm` from the tube axis.
    Perspective,
}

/// Optional refraction through the curved tube wall (see the module documentation).
/// Defaults: the paper's PMMA tube inside a water box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Refraction {
    /// Refractive index of the tube wall. PMMA: 1.49.
    pub wall_index: f64,
    /// Refractive index of the liquid inside the tube. Water: 1.333.
    pub fluid_index: f64,
    /// Refractive index around the tube: 1.0 in air, 1.333 in a water box (the paper).
    pub outside_index: f64,
}

impl Default for Refraction {
    fn default() -> Self {
        Refraction {
            wall_index: 1.49,
            fluid_index: 1.333,
            outside_index: 1.333,
        }
    }
}

/// Jacobian of the projection, `[[∂x_px/∂x_m, ∂x_px/∂z_m], [∂y_px/∂x_m, ∂y_px/∂z_m]]`
/// (px per metre).
pub type Jacobian = [[f64; 2]; 2];

/// A ray in world coordinates (metres): `origin + t · direction`, `direction` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub origin: [f64; 3],
    pub direction: [f64; 3],
}

impl Ray {
    /// The point at parameter `t` (metres along the ray).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let (o, d) = (self.origin, self.direction);
        [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]]
    }
}

/// The contents of `camera.toml`. Defaults are the paper's high-speed camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Scale at the tube's mid-plane (px/mm). Paper: ≈ 7 (high-speed), ≈ 5 (conventional).
    pub px_per_mm: f64,
    /// Frame rate (Hz). Paper: 200 (high-speed), 60 (conventional).
    pub fps: f64,
    /// Picture width (px).
    pub width_px: u32,
    /// Picture height (px).
    pub height_px: u32,
    /// Image side where the flow enters.
    pub inlet: Inlet,
    /// Axial position (mm, from the distributor) of the inlet edge of the picture.
    pub axial_origin_mm: f64,
    /// Inner tube diameter (mm). Paper: 25.4.
    pub tube_diameter_mm: f64,
    /// Image coordinate (px) of the tube axis across the picture (a row for left/right inlets).
    pub tube_axis_px: f64,
    /// Bead appearance.
    pub polarity: Polarity,
    /// Bead (sphere) diameter (mm). Paper: 4.8.
    pub bead_diameter_mm: f64,
    /// Exposure time (s) used for motion blur.
    pub exposure_s: f64,
    /// Projection model.
    pub projection: Projection,
    /// Distance (mm) from the pinhole to the tube axis, for `Perspective`.
    pub camera_distance_mm: f64,
    /// Thickness (mm) of the tube wall, drawn by the renderer and used by `refraction`. The
    /// paper does not state it; 3.175 mm (1/8 in) is usual for a 1 in ID PMMA tube.
    pub wall_thickness_mm: f64,
    /// Refraction through the curved tube wall; absent (the default): straight rays.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refraction: Option<Refraction>,
}

impl Default for Camera {
    fn default() -> Self {
        Self::high_speed()
    }
}

impl Camera {
    /// The paper's high-speed camera: 2496 × 216 px at 200 Hz, field 362 × 31 mm (≈ 7 px/mm).
    pub fn high_speed() -> Self {
        Camera {
            px_per_mm: 2496.0 / 362.0,
            fps: 200.0,
            width_px: 2496,
            height_px: 216,
            inlet: Inlet::Left,
            axial_origin_mm: 0.0,
            tube_diameter_mm: 25.4,
            tube_axis_px: 107.5,
            polarity: Polarity::Bright,
            bead_diameter_mm: 4.8,
            exposure_s: 1.0e-3,
            projection: Projection::Orthographic,
            camera_distance_mm: 500.0,
            wall_thickness_mm: 3.175,
            refraction: None,
        }
    }

    /// The paper's conventional camera: 1910 × 116 px at 60 Hz, field 418 × 25 mm (≈ 5 px/mm).
    pub fn conventional() -> Self {
        Camera {
            px_per_mm: 1910.0 / 418.0,
            fps: 60.0,
            width_px: 1910,
            height_px: 116,
            tube_axis_px: 57.5,
            exposure_s: 2.0e-3,
            ..Self::high_speed()
        }
    }

    /// A preset by name (`high-speed` or `conventional`).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "high-speed" | "high_speed" | "highspeed" => Some(Self::high_speed()),
            "conventional" => Some(Self::conventional()),
            _ => None,
        }
    }

    /// Reads `camera.toml`; errors name the file and the offending field.
    pub fn from_file(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read camera file: {e}", path.display()))?;
        let cam: Camera = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|r| {
                    let before = &text.as_bytes()[..r.start.min(text.len())];
                    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
                    format!(" line {line}:")
                })
                .unwrap_or_default();
            format!("{}:{line} {}", path.display(), e.message())
        })?;
        cam.validate()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(cam)
    }

    /// Checks that every field is physically meaningful.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("px_per_mm", self.px_per_mm),
            ("fps", self.fps),
            ("tube_diameter_mm", self.tube_diameter_mm),
            ("bead_diameter_mm", self.bead_diameter_mm),
            ("camera_distance_mm", self.camera_distance_mm),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("field `{name}` must be a positive number, got {v}"));
            }
        }
        if self.width_px == 0 || self.height_px == 0 {
            return Err("fields `width_px` and `height_px` must be at least 1".into());
        }
        if !(self.wall_thickness_mm.is_finite() && self.wall_thickness_mm >= 0.0) {
            return Err(format!(
                "field `wall_thickness_mm` must be ≥ 0 mm, got {}",
                self.wall_thickness_mm
            ));
        }
        if let Some(r) = &self.refraction {
            for (name, v) in [
                ("refraction.wall_index", r.wall_index),
                ("refraction.fluid_index", r.fluid_index),
                ("refraction.outside_index", r.outside_index),
            ] {
                if !(v.is_finite() && v >= 1.0) {
                    return Err(format!(
                        "field `{name}` must be a refractive index ≥ 1, got {v}"
                    ));
                }
            }
        }
        if !(self.exposure_s.is_finite() && self.exposure_s >= 0.0) {
            return Err(format!(
                "field `exposure_s` must be ≥ 0 s, got {}",
                self.exposure_s
            ));
        }
        Ok(())
    }

    /// Writes `camera.toml` atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let text = toml::to_string_pretty(self).map_err(std::io::Error::other)?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
        crate::truth::world_readable(tmp.as_file())?;
        std::io::Write::write_all(&mut tmp, text.as_bytes())?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    }

    /// True when the tube runs along the image's columns (flow enters left or right).
    pub fn horizontal(&self) -> bool {
        matches!(self.inlet, Inlet::Left | Inlet::Right)
    }

    /// Axial extent of the picture (mm).
    pub fn field_axial_mm(&self) -> f64 {
        let along = if self.horizontal() {
            self.width_px
        } else {
            self.height_px
        };
        f64::from(along) / self.px_per_mm
    }

    /// Image point (px) → (axial_mm from the distributor, transverse_mm from the axis), at the
    /// tube's mid-plane. Transverse is positive toward the top (horizontal tube) or toward the
    /// right (vertical tube) of the picture.
    pub fn image_to_tube(&self, x_px: f64, y_px: f64) -> (f64, f64) {
        let w = f64::from(self.width_px);
        let h = f64::from(self.height_px);
        let s = self.px_per_mm;
        let along_px = match self.inlet {
            Inlet::Left => x_px + 0.5,
            Inlet::Right => w - 0.5 - x_px,
            Inlet::Top => y_px + 0.5,
            Inlet::Bottom => h - 0.5 - y_px,
        };
        let across_px = if self.horizontal() {
            self.tube_axis_px - y_px
        } else {
            x_px - self.tube_axis_px
        };
        (self.axial_origin_mm + along_px / s, across_px / s)
    }

    /// (axial_mm, transverse_mm) at the mid-plane → image point (px); inverse of
    /// [`Camera::image_to_tube`].
    pub fn tube_to_image(&self, axial_mm: f64, transverse_mm: f64) -> (f64, f64) {
        let w = f64::from(self.width_px);
        let h = f64::from(self.height_px);
        let s = self.px_per_mm;
        let along_px = (axial_mm - self.axial_origin_mm) * s;
        let across_px = transverse_mm * s;
        match self.inlet {
            Inlet::Left => (along_px - 0.5, self.tube_axis_px - across_px),
            Inlet::Right => (w - 0.5 - along_px, self.tube_axis_px - across_px),
            Inlet::Top => (self.tube_axis_px + across_px, along_px - 0.5),
            Inlet::Bottom => (self.tube_axis_px + across_px, h - 0.5 - along_px),
        }
    }

    /// Image velocity (px/frame) → (axial, transverse) velocity in m/s.
    pub fn velocity_to_tube(&self, dx_px: f64, dy_px: f64) -> (f64, f64) {
        let (a0, t0) = self.image_to_tube(0.0, 0.0);
        let (a1, t1) = self.image_to_tube(dx_px, dy_px);
        let per_s = self.fps * 1e-3;
        ((a1 - a0) * per_s, (t1 - t0) * per_s)
    }
}

impl Camera {
    /// Inner tube radius (m).
    pub fn inner_radius_m(&self) -> f64 {
        0.5e-3 * self.tube_diameter_mm
    }

    /// Outer tube radius (m): inner radius plus the wall.
    pub fn outer_radius_m(&self) -> f64 {
        1e-3 * (0.5 * self.tube_diameter_mm + self.wall_thickness_mm)
    }

    /// World point (m) on the tube's mid-plane y = 0 that an orthographic camera sees at the
    /// image point (px).
    pub fn midplane_point(&self, x_px: f64, y_px: f64) -> [f64; 3] {
        let (axial_mm, transverse_mm) = self.image_to_tube(x_px, y_px);
        [1e-3 * transverse_mm, 0.0, 1e-3 * axial_mm]
    }

    /// Pinhole position (m) of the perspective camera: `camera_distance_mm` in front of the
    /// tube axis (world −y), opposite the picture's centre.
    pub fn pinhole_m(&self) -> [f64; 3] {
        let c = self.midplane_point(
            0.5 * (f64::from(self.width_px) - 1.0),
            0.5 * (f64::from(self.height_px) - 1.0),
        );
        [c[0], -1e-3 * self.camera_distance_mm, c[2]]
    }

    /// The camera's ray through an image point (px) before any refraction. Orthographic rays
    /// start on the plane y = −`camera_distance_mm`, perspective rays at the pinhole.
    pub fn camera_ray(&self, x_px: f64, y_px: f64) -> Ray {
        let q = self.midplane_point(x_px, y_px);
        match self.projection {
            Projection::Orthographic => Ray {
                origin: [q[0], -1e-3 * self.camera_distance_mm, q[2]],
                direction: [0.0, 1.0, 0.0],
            },
            Projection::Perspective => {
                let p = self.pinhole_m();
                Ray {
                    origin: p,
                    direction: normalize([q[0] - p[0], q[1] - p[1], q[2] - p[2]]),
                }
            }
        }
    }

    /// The ray through an image point (px) as it runs where the beads are. Without refraction
    /// it is [`Camera::camera_ray`]; with refraction it is traced through the tube wall and
    /// starts where it enters the liquid, and it is `None` where no ray enters the liquid.
    pub fn pixel_ray(&self, x_px: f64, y_px: f64) -> Option<Ray> {
        let ray = self.camera_ray(x_px, y_px);
        match &self.refraction {
            None => Some(ray),
            Some(idx) => trace_wall(ray, self.outer_radius_m(), self.inner_radius_m(), idx),
        }
    }

    /// Image point (px) of a world point (m), ignoring refraction: the orthographic or
    /// pinhole projection. `None` for a point at or behind the pinhole.
    pub fn project_straight(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        let q = match self.projection {
            Projection::Orthographic => p,
            Projection::Perspective => {
                let c = self.pinhole_m();
                let depth = p[1] - c[1];
                if depth <= 1e-9 {
                    return None;
                }
                let f = -c[1] / depth;
                [c[0] + (p[0] - c[0]) * f, 0.0, c[2] + (p[2] - c[2]) * f]
            }
        };
        Some(self.tube_to_image(1e3 * q[2], 1e3 * q[0]))
    }

    /// Image point (px) where a world point (m) is seen: the pixel whose [`Camera::pixel_ray`]
    /// passes through it (found by Newton iteration when refraction is on). `None` where the
    /// point cannot be seen (behind the pinhole, or no refracted ray reaches it).
    pub fn project(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        let guess = self.project_straight(p)?;
        if self.refraction.is_none() {
            return Some(guess);
        }
        self.project_near(p, guess)
    }

    /// [`Camera::project`] with its [`Jacobian`] (central differences over ±10 µm).
    pub fn project_with_jacobian(&self, p: [f64; 3]) -> Option<((f64, f64), Jacobian)> {
        let uv = self.project(p)?;
        let h = 1e-5;
        let at = |dx: f64, dz: f64| -> Option<(f64, f64)> {
            let q = [p[0] + dx, p[1], p[2] + dz];
            if self.refraction.is_none() {
                self.project_straight(q)
            } else {
                self.project_near(q, uv)
            }
        };
        let (xp, xm) = (at(h, 0.0)?, at(-h, 0.0)?);
        let (zp, zm) = (at(0.0, h)?, at(0.0, -h)?);
        let k = 0.5 / h;
        Some((
            uv,
            [
                [(xp.0 - xm.0) * k, (zp.0 - zm.0) * k],
                [(xp.1 - xm.1) * k, (zp.1 - zm.1) * k],
            ],
        ))
    }

    /// Newton iteration on the image point whose refracted ray passes through `p`.
    fn project_near(&self, p: [f64; 3], guess: (f64, f64)) -> Option<(f64, f64)> {
        // Offset (x, z components, m) of the point from the ray through image point `uv`.
        let miss = |uv: (f64, f64)| -> Option<[f64; 2]> {
            let ray = self.pixel_ray(uv.0, uv.1)?;
            let w = sub(p, ray.origin);
            let t = dot(w, ray.direction);
            let perp = sub(w, scale(ray.direction, t));
            Some([perp[0], perp[2]])
        };
        let h = 0.25;
        let mut uv = guess;
        for _ in 0..40 {
            let e = miss(uv)?;
            if e[0].hypot(e[1]) < 1e-12 {
                return Some(uv);
            }
            let eu = miss((uv.0 + h, uv.1))?;
            let ev = miss((uv.0, uv.1 + h))?;
            let j = [
                [(eu[0] - e[0]) / h, (ev[0] - e[0]) / h],
                [(eu[1] - e[1]) / h, (ev[1] - e[1]) / h],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det.abs() < 1e-30 {
                return None;
            }
            let du = (j[1][1] * e[0] - j[0][1] * e[1]) / det;
            let dv = (j[0][0] * e[1] - j[1][0] * e[0]) / det;
            let step = du.hypot(dv);
            let damp = if step > 20.0 { 20.0 / step } else { 1.0 };
            uv = (uv.0 - damp * du, uv.1 - damp * dv);
        }
        let e = miss(uv)?;
        (e[0].hypot(e[1]) < 1e-9).then_some(uv)
    }

    /// World point (m) → (axial_mm from the distributor, transverse_mm from the axis): the
    /// tube coordinates `truth.csv` reports (`axial = 1000·z`, `transverse = 1000·x`).
    pub fn world_to_tube(p: [f64; 3]) -> (f64, f64) {
        (1e3 * p[2], 1e3 * p[0])
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / dot(a, a).sqrt())
}

/// Where a ray from outside enters the cylinder x² + y² = r² (the tube's axis is z), with the
/// outward normal there; `None` if it misses or starts inside.
fn enter_cylinder(ray: &Ray, r: f64) -> Option<([f64; 3], [f64; 3])> {
    let (o, d) = (ray.origin, ray.direction);
    let a = d[0] * d[0] + d[1] * d[1];
    if a < 1e-18 {
        return None;
    }
    let b = o[0] * d[0] + o[1] * d[1];
    let c = o[0] * o[0] + o[1] * o[1] - r * r;
    let disc = b * b - a * c;
    if disc <= 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / a;
    if t < -1e-12 * r.max(1.0) {
        return None;
    }
    let p = ray.at(t);
    Some((p, [p[0] / r, p[1] / r, 0.0]))
}

/// Snell's law: direction `d` crossing a surface of outward normal `n` (pointing against `d`)
/// from index n₁ to n₂, `eta = n₁ / n₂`; `None` on total internal reflection.
fn refract(d: [f64; 3], n: [f64; 3], eta: f64) -> Option<[f64; 3]> {
    let cos_i = -dot(n, d);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 {
        return None;
    }
    let f = eta * cos_i - k.sqrt();
    Some(normalize([
        eta * d[0] + f * n[0],
        eta * d[1] + f * n[1],
        eta * d[2] + f * n[2],
    ]))
}

/// A camera ray traced through the tube wall into the liquid.
fn trace_wall(ray: Ray, r_out: f64, r_in: f64, idx: &Refraction) -> Option<Ray> {
    let (p1, n1) = enter_cylinder(&ray, r_out)?;
    let d1 = refract(ray.direction, n1, idx.outside_index / idx.wall_index)?;
    let inside_wall = Ray {
        origin: p1,
        direction: d1,
    };
    let (p2, n2) = enter_cylinder(&inside_wall, r_in)?;
    let d2 = refract(d1, n2, idx.wall_index / idx.fluid_index)?;
    Some(Ray {
        origin: p2,
        direction: d2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_tube_round_trip_every_inlet() {
        for inlet in [Inlet::Left, Inlet::Right, Inlet::Top, Inlet::Bottom] {
            let cam = Camera {
                inlet,
                axial_origin_mm: 12.0,
                ..Camera::high_speed()
            };
            let (a, t) = cam.image_to_tube(321.25, 80.5);
            let (x, y) = cam.tube_to_image(a, t);
            assert!(
                (x - 321.25).abs() < 1e-9 && (y - 80.5).abs() < 1e-9,
                "{inlet:?}"
            );
        }
    }

    #[test]
    fn presets_match_the_paper_fields_of_view() {
        let hs = Camera::high_speed();
        assert!((hs.field_axial_mm() - 362.0).abs() < 1e-9);
        assert!((hs.px_per_mm - 6.9).abs() < 0.1);
        let cv = Camera::conventional();
        assert!((cv.field_axial_mm() - 418.0).abs() < 1e-9);
        assert!((cv.px_per_mm - 4.57).abs() < 0.1);
    }

    fn every_projection() -> Vec<Camera> {
        let mut cams = Vec::new();
        for projection in [Projection::Orthographic, Projection::Perspective] {
            for refraction in [
                None,
                Some(Refraction::default()),
                Some(Refraction {
                    outside_index: 1.0,
                    ..Refraction::default()
                }),
            ] {
                cams.push(Camera {
                    projection,
                    refraction,
                    axial_origin_mm: 40.0,
                    ..Camera::high_speed()
                });
            }
        }
        cams
    }

    #[test]
    fn project_inverts_pixel_ray() {
        // Tolerance: 1e-6 px (Newton converges to 1e-12 m).
        for cam in every_projection() {
            for &(x, y) in &[(100.0, 107.5), (1800.3, 60.2), (1247.5, 150.0)] {
                let ray = cam.pixel_ray(x, y).expect("ray enters the tube");
                // A point 12 mm along the ray inside the liquid.
                let t = if cam.refraction.is_some() { 0.012 } else { 0.5 };
                let p = ray.at(t);
                let (u, v) = cam.project(p).expect("visible");
                assert!(
                    (u - x).abs() < 1e-6 && (v - y).abs() < 1e-6,
                    "{:?} {:?}: ({x},{y}) -> ({u},{v})",
                    cam.projection,
                    cam.refraction
                );
            }
        }
    }

    #[test]
    fn straight_projections_follow_the_scale() {
        // Orthographic: px_per_mm at any depth; perspective: D/(D+y) magnification.
        let cam = Camera::high_speed();
        let (x0, _) = cam.project([0.0, 0.0, 0.1]).unwrap();
        let (x1, _) = cam.project([0.0, 0.01, 0.101]).unwrap();
        assert!((x1 - x0 - cam.px_per_mm).abs() < 1e-9);
        let p = Camera {
            projection: Projection::Perspective,
            ..Camera::high_speed()
        };
        let c = p.pinhole_m();
        let (a, _) = p.project([0.0, -0.01, c[2]]).unwrap();
        let (b, _) = p.project([0.0, -0.01, c[2] + 0.001]).unwrap();
        let want = p.px_per_mm * p.camera_distance_mm / (p.camera_distance_mm - 10.0);
        assert!((b - a - want).abs() < 1e-9, "{} vs {want}", b - a);
    }

    #[test]
    fn refraction_conserves_the_impact_parameter_and_hides_grazing_rays() {
        // Concentric interfaces conserve n·(distance of the ray from the axis) (Bouguer):
        // a tube in air magnifies the interior by n_water, a water box leaves it at 1.
        for outside in [1.0, 1.333] {
            let cam = Camera {
                refraction: Some(Refraction {
                    outside_index: outside,
                    ..Refraction::default()
                }),
                ..Camera::high_speed()
            };
            let (_, y) = cam.tube_to_image(100.0, 4.0);
            let ray = cam.pixel_ray(500.0, y).unwrap();
            let (o, d) = (ray.origin, ray.direction);
            let impact = (o[0] * d[1] - o[1] * d[0]).abs() / d[0].hypot(d[1]);
            assert!(
                (impact * 1.333 - 0.004 * outside).abs() < 1e-9,
                "{outside}: {impact}"
            );
            // In a water box a ray just inside the outer wall edge cannot reach the liquid; in
            // air the liquid fills the picture out to n_water · R_in > R_out.
            let (_, y_edge) = cam.tube_to_image(100.0, 1e3 * cam.outer_radius_m() - 0.05);
            assert_eq!(cam.pixel_ray(500.0, y_edge).is_none(), outside > 1.0);
        }
    }

    #[test]
    fn camera_file_errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("camera.toml");
        std::fs::write(&path, "fps = 200.0\npx_per_mm = \"seven\"\n").unwrap();
        let e = Camera::from_file(&path).unwrap_err();
        assert!(e.contains("line 2") && e.contains("camera.toml"), "{e}");
        std::fs::write(&path, "fps = 200.0\n[refraction]\nwall_index = 0.5\n").unwrap();
        let e = Camera::from_file(&path).unwrap_err();
        assert!(e.contains("refraction.wall_index"), "{e}");
    }

    #[test]
    fn camera_toml_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("camera.toml");
        Camera::conventional().write(&path).unwrap();
        assert_eq!(Camera::from_file(&path).unwrap(), Camera::conventional());
        let refracting = Camera {
            refraction: Some(Refraction::default()),
            projection: Projection::Perspective,
            ..Camera::high_speed()
        };
        refracting.write(&path).unwrap();
        assert_eq!(Camera::from_file(&path).unwrap(), refracting);
    }
}
