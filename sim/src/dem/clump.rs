//! Rigid clump templates: the spheres of a duo, trio or bent trio in the body frame (principal
//! axes, origin at the centre of mass), with mass and principal moments of inertia.

use super::rotation::Symmetry;
use crate::case::Shape;
use nalgebra::{Matrix3, Vector3};

/// A rigid element's geometry and mass properties, in its principal body frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClumpTemplate {
    pub shape: Shape,
    /// Sphere centres relative to the centre of mass, body frame (m).
    pub offsets: Vec<Vector3<f64>>,
    /// Sphere radius (m).
    pub radius_m: f64,
    /// Total mass (kg).
    pub mass_kg: f64,
    /// Principal moments of inertia about the centre of mass (kg·m²), body axes x, y, z.
    pub inertia: Vector3<f64>,
    /// Radius of the smallest sphere about the centre of mass holding the element (m).
    pub bounding_radius_m: f64,
    /// Reciprocals of `inertia` (1/(kg·m²)).
    pub inv_inertia: Vector3<f64>,
    /// 1 / mass (1/kg).
    pub inv_mass: f64,
    /// Relation of the principal moments (chooses the rotation integrator).
    pub symmetry: Symmetry,
}

impl ClumpTemplate {
    /// Spheres of diameter `d_m` and density `rho`, touching (centre distance d) without
    /// overlap; the bond glue is not modelled (2–3 % of the mass in the paper).
    pub fn new(shape: Shape, d_m: f64, rho: f64, bent_angle_deg: f64) -> Self {
        let r = 0.5 * d_m;
        let raw: Vec<Vector3<f64>> = match shape {
            Shape::Sphere => vec![Vector3::zeros()],
            Shape::Duo => vec![Vector3::new(0.0, 0.0, -r), Vector3::new(0.0, 0.0, r)],
            Shape::Trio => vec![
                Vector3::new(0.0, 0.0, -d_m),
                Vector3::zeros(),
                Vector3::new(0.0, 0.0, d_m),
            ],
            Shape::TrioBent => {
                let half = 0.5 * bent_angle_deg.to_radians();
                vec![
                    Vector3::new(-d_m * half.sin(), 0.0, -d_m * half.cos()),
                    Vector3::zeros(),
                    Vector3::new(d_m * half.sin(), 0.0, -d_m * half.cos()),
                ]
            }
        };
        let m_sphere = rho * std::f64::consts::PI * d_m * d_m * d_m / 6.0;
        let n = raw.len() as f64;
        let com = raw.iter().sum::<Vector3<f64>>() / n;
        let centred: Vec<Vector3<f64>> = raw.iter().map(|p| p - com).collect();
        // Inertia tensor: Σ [ (2/5) m r² 1 + m (|p|² 1 − p pᵀ) ].
        let mut tensor = Matrix3::zeros();
        for p in &centred {
            tensor += Matrix3::identity() * (0.4 * m_sphere * r * r + m_sphere * p.norm_squared())
                - p * p.transpose() * m_sphere;
        }
        let eig = tensor.symmetric_eigen();
        // Body frame = principal axes, sorted so the symmetry axis of duos/trios is z.
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let axes = Matrix3::from_columns(&[
            eig.eigenvectors.column(order[0]).into_owned(),
            eig.eigenvectors.column(order[1]).into_owned(),
            eig.eigenvectors.column(order[2]).into_owned(),
        ]);
        let offsets: Vec<Vector3<f64>> = centred.iter().map(|p| axes.transpose() * p).collect();
        let inertia = Vector3::new(
            eig.eigenvalues[order[0]],
            eig.eigenvalues[order[1]],
            eig.eigenvalues[order[2]],
        );
        let bounding_radius_m = offsets.iter().map(|p| p.norm()).fold(0.0, f64::max) + r;
        ClumpTemplate {
            shape,
            offsets,
            radius_m: r,
            mass_kg: m_sphere * n,
            inertia,
            bounding_radius_m,
            symmetry: Symmetry::of(&inertia),
            inv_inertia: inertia.map(|i| 1.0 / i),
            inv_mass: 1.0 / (m_sphere * n),
        }
    }

    /// Volume of the element's spheres (m³).
    pub fn volume_m3(&self) -> f64 {
        self.offsets.len() as f64 * 4.0 / 3.0 * std::f64::consts::PI * self.radius_m.powi(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn inertia_tensors_equal_the_analytic_values() {
        let (d, rho) = (4.8e-3_f64, 2760.0_f64);
        let r = 0.5 * d;
        let m = rho * std::f64::consts::PI * d.powi(3) / 6.0;
        // Duo: axial 2·(2/5) m r²; transverse 2·((2/5) m r² + m r²).
        let duo = ClumpTemplate::new(Shape::Duo, d, rho, 0.0);
        assert!(rel(duo.inertia.z, 0.8 * m * r * r) < 1e-12);
        assert!(rel(duo.inertia.x, 2.8 * m * r * r) < 1e-12);
        assert!(rel(duo.inertia.y, 2.8 * m * r * r) < 1e-12);
        // Trio: axial 3·(2/5) m r²; transverse 3·(2/5) m r² + 2 m (2r)².
        let trio = ClumpTemplate::new(Shape::Trio, d, rho, 0.0);
        assert!(rel(trio.inertia.z, 1.2 * m * r * r) < 1e-12);
        assert!(rel(trio.inertia.x, 9.2 * m * r * r) < 1e-12);
        assert!(rel(trio.mass_kg, 3.0 * m) < 1e-12);
        // Paper: trio mass 0.46 g with 2 % glue, so spheres alone ≈ 0.45–0.48 g.
        assert!(trio.mass_kg > 0.45e-3 && trio.mass_kg < 0.49e-3);
        // Sphere: (2/5) m r² on every axis.
        let s = ClumpTemplate::new(Shape::Sphere, d, rho, 0.0);
        assert!(rel(s.inertia.y, 0.4 * m * r * r) < 1e-12);
    }

    #[test]
    fn bent_trio_centre_of_mass_is_the_origin() {
        let t = ClumpTemplate::new(Shape::TrioBent, 4.8e-3, 2760.0, 120.0);
        let com: Vector3<f64> = t.offsets.iter().sum();
        assert!(com.norm() < 1e-15);
        // Neighbouring spheres stay touching (distance d).
        assert!(((t.offsets[0] - t.offsets[1]).norm() - 4.8e-3).abs() < 1e-15);
    }
}
