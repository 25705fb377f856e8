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
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PipeWalls {
    /// Inner radius (m).
    pub radius_m: f64,
    /// Height of the top plane (m).
    pub top_m: f64,
    /// Whether the top plane exists.
    pub top: bool,
}

impl PipeWalls {
    /// Whether a sphere (centre `p`, radius `r`) that moves less than `margin_m` could touch
    /// a wall: the force loop checks only these, listed at each neighbour rebuild.
    pub fn within_reach(&self, p: &Vector3<f64>, r: f64, margin_m: f64) -> bool {
        let inner = self.radius_m - r - margin_m;
        let rho2 = p.x * p.x + p.y * p.y;
        inner <= 0.0
            || rho2 > inner * inner
            || p.z < r + margin_m
            || (self.top && p.z + r + margin_m > self.top_m)
    }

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
        if let Some(reach) = self.cylinder_reach(p, r) {
            let rho = (p.x * p.x + p.y * p.y).sqrt();
            out[k] = (
                Wall::Cylinder,
                Vector3::new(p.x / rho, p.y / rho, 0.0),
                rho - reach,
            );
            k += 1;
        }
        k + self.plane_contacts(p, r, &mut out[k..])
    }

    /// R − r when the sphere (centre `p`, radius `r`) touches the cylinder: its distance
    /// from the axis ρ then gives the normal (x/ρ, y/ρ, 0) and the overlap ρ − (R − r).
    #[inline]
    pub fn cylinder_reach(&self, p: &Vector3<f64>, r: f64) -> Option<f64> {
        let rho2 = p.x * p.x + p.y * p.y;
        let reach = self.radius_m - r;
        (rho2 > reach * reach).then_some(reach)
    }

    /// Contacts of a sphere with the distributor and the top plane, as [`Self::contacts`].
    #[inline]
    pub fn plane_contacts(
        &self,
        p: &Vector3<f64>,
        r: f64,
        out: &mut [(Wall, Vector3<f64>, f64)],
    ) -> usize {
        let mut k = 0;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sphere that touches a wall after moving less than the margin is within reach;
    /// one in the middle of the pipe, the margin away from every wall, is not.
    #[test]
    fn spheres_that_can_touch_a_wall_are_within_reach() {
        let walls = PipeWalls {
            radius_m: 0.0127,
            top_m: 0.5,
            top: true,
        };
        let (r, margin) = (2.4e-3, 0.6e-3);
        let mut out = [(Wall::Cylinder, Vector3::zeros(), 0.0); WALLS];
        let mut checked = 0;
        for ix in -30..=30 {
            for iz in 0..=200 {
                let p = Vector3::new(ix as f64 * 4e-4, 1e-4, iz as f64 * 2.5e-3);
                // Moved by almost the margin toward each wall in turn.
                let moves = [
                    Vector3::new(0.99 * margin * p.x.signum(), 0.0, 0.0),
                    Vector3::new(0.0, 0.0, -0.99 * margin),
                    Vector3::new(0.0, 0.0, 0.99 * margin),
                ];
                let touches = moves
                    .iter()
                    .any(|m| walls.contacts(&(p + m), r, &mut out) > 0);
                if touches {
                    assert!(walls.within_reach(&p, r, margin), "{p:?}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 1000, "{checked} positions near a wall");
        assert!(!walls.within_reach(&Vector3::new(0.0, 0.0, 0.25), r, margin));
        assert!(!walls.within_reach(
            &Vector3::new(0.0127 - r - 1.01 * margin, 0.0, 0.25),
            r,
            margin
        ));
    }
}
