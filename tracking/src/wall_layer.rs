//! The wall layer of a simulated bed as θ samples, for the direct-from-simulation analysis:
//! spheres touching the tube wall on the camera's side (world y < 0; the camera looks along
//! +y, see `camera.rs`), with axial = z, transverse = x, u = v_z, v = v_x — the quantities a
//! camera would measure, without the camera.

use crate::spheres::Snapshot;
use crate::theta::Sample;

/// Which wall spheres count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WallSide {
    /// The half of the wall facing the camera (y < 0), what the movie shows.
    Front,
    /// The whole circumference.
    All,
}

/// Samples of the spheres of `snap` whose surface is within `gap_m` of the wall of radius
/// `pipe_radius_m`.
pub fn wall_layer_samples(
    snap: &Snapshot,
    pipe_radius_m: f64,
    gap_m: f64,
    side: WallSide,
    out: &mut Vec<Sample>,
) {
    for s in &snap.spheres {
        let [x, y, z] = s.position;
        let rho = x.hypot(y);
        let touching = rho + s.radius >= pipe_radius_m - gap_m;
        let facing = side == WallSide::All || y < 0.0;
        if touching && facing {
            out.push(Sample {
                frame: snap.frame,
                time_s: snap.time_s,
                axial_mm: z * 1e3,
                transverse_mm: x * 1e3,
                u_m_s: s.velocity[2],
                v_m_s: s.velocity[0],
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spheres::SphereRecord;

    #[test]
    fn keeps_front_wall_spheres_only() {
        let rec = |x: f64, y: f64| SphereRecord {
            element: 0,
            sphere: 0,
            position: [x, y, 0.05],
            radius: 0.0024,
            velocity: [0.1, 0.0, 0.2],
        };
        let snap = Snapshot {
            frame: 3,
            time_s: 0.1,
            spheres: vec![
                rec(0.0, -0.0103),
                rec(0.0, 0.0103),
                rec(0.0, 0.0),
                rec(0.0103, -0.0001),
            ],
        };
        let mut out = vec![];
        wall_layer_samples(&snap, 0.0127, 0.0005, WallSide::Front, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(
            (out[0].u_m_s, out[0].v_m_s, out[0].axial_mm),
            (0.2, 0.1, 50.0)
        );
        out.clear();
        wall_layer_samples(&snap, 0.0127, 0.0005, WallSide::All, &mut out);
        assert_eq!(out.len(), 3);
    }
}
