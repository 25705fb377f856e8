//! Camera model: how image pixels map onto the tube (ARCHITECTURE.md §4, `camera.toml`).
//!
//! World frame (simulation): metres, z up the tube axis from the distributor, tube axis at
//! x = y = 0. The camera looks along world +y (it stands at negative y), so the picture's
//! transverse direction is world x and depth is world y (smaller y = nearer the camera).
//! Image frame: pixels, x = column, y = row, origin at the centre of the top-left pixel.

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
        let cam: Camera =
            toml::from_str(&text).map_err(|e| format!("{}: {}", path.display(), e.message()))?;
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

    #[test]
    fn camera_toml_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("camera.toml");
        Camera::conventional().write(&path).unwrap();
        assert_eq!(Camera::from_file(&path).unwrap(), Camera::conventional());
    }
}
