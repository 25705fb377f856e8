//! Analytic walls, as LIGGGHTS `wall/gran … primitive`: the pipe cylinder (`zcylinder`), the
//! distributor (`zplane` at z = 0) and an optional top plane (z = L). R* = r and m* = body mass.

use nalgebra::Vector3;

/// Which wall a sphere touches (index into its wall-history slots).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wall {
    Cylinder = 0,
    Bottom = 1,
    Top = 2,
}

/// Number of wall-history slots per sphere.
pub const WALLS: usize = 3;

/// The pipe's walls.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct PipeWalls {
    /// Inner radius (m).
    pub radius_m: f64,
    /// Height of the top plane (m).
    pub top_m: f64,
    /// Whether the top plane exists.
    pub top: bool,
}

impl PipeWalls {
    /// Contacts of a sphere (centre `p`, radius `r`) with the walls: (wall, unit normal from
    /// the sphere toward the wall, overlap > 0).
    #[inline]
    pub fn contacts(
        &self,
        p: &Vector3<f64>,
        r: f64,
        out: &mut [(Wall, Vector3<f64>, f64); WALLS],
    ) -> usize {
        let mut k = 0;
        let rho2 = p.x * p.x + p.y * p.y;
        let reach = self.radius_m - r;
        if rho2 > reach * reach {
            let rho = rho2.sqrt();
            out[k] = (
                Wall::Cylinder,
                Vector3::new(p.x / rho, p.y / rho, 0.0),
                rho - reach,
            );
            k += 1;
        }
        if p.z < r {
            out[k] = (Wall::Bottom, Vector3::new(0.0, 0.0, -1.0), r - p.z);
            k += 1;
        }
        if self.top && p.z + r > self.top_m {
            out[k] = (Wall::Top, Vector3::new(0.0, 0.0, 1.0), p.z + r - self.top_m);
            k += 1;
        }
        k
    }
}
