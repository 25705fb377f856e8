//! Void fraction by CFDEM's `bigParticle` model (cfd-dem-anchors.md §1.3): each sphere's
//! volume is shared equally among the fluid cells whose centres lie within r · porosity^(1/3)
//! of its centre (its own cell always included), then ε is floored at `alpha_min`. The same
//! cells and equal weights 1/N spread the sphere's force back onto the fluid.

use super::grid::PipeGrid;
use nalgebra::Vector3;

/// Parameters of the big-particle model. `Default` is CFDEM's documented example.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BigParticle {
    /// Search radius factor: r_s = r · porosity^(1/3). CFDEM example: 5.
    pub porosity: f64,
    /// Floor of the void fraction. CFDEM default: 0.1.
    pub alpha_min: f64,
}

impl Default for BigParticle {
    fn default() -> Self {
        BigParticle {
            porosity: 5.0,
            alpha_min: 0.1,
        }
    }
}

/// The void-fraction field and, per sphere, the cells it was spread over.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct VoidFraction {
    /// ε per fluid cell.
    pub eps: Vec<f64>,
    /// `start[s]..start[s+1]` indexes `cells` for sphere s (weights 1/N each).
    pub start: Vec<usize>,
    pub cells: Vec<u32>,
    /// Per sphere, the fluid cell holding its centre (the nearest cell of its layer when the
    /// centre lies in a wall cell of the staircase).
    pub centre: Vec<u32>,
}

impl VoidFraction {
    /// Computes ε for spheres at `pos` with radii `radius`.
    pub fn compute(
        &mut self,
        grid: &PipeGrid,
        model: &BigParticle,
        pos: &[Vector3<f64>],
        radius: &[f64],
    ) {
        let n = grid.len();
        let vcell = grid.cell_volume();
        self.eps.clear();
        self.eps.resize(n, 1.0);
        self.start.clear();
        self.cells.clear();
        self.centre.clear();
        let dx = grid.dx_m;
        let cbrt = model.porosity.cbrt();
        for (p, &r) in pos.iter().zip(radius) {
            self.start.push(self.cells.len());
            let rs = r * cbrt;
            let first = self.cells.len();
            let ci = ((p.x + grid.radius_m) / dx).floor() as i64;
            let cj = ((p.y + grid.radius_m) / dx).floor() as i64;
            let ck = (p.z / dx).floor() as i64;
            let own = grid
                .fluid_index(ci, cj, ck)
                .or_else(|| nearest_fluid_cell(grid, p));
            self.centre.push(own.map_or(0, |c| c as u32));
            // The cells whose centres ((i + ½) dx along each axis) may lie within rs, rounded
            // outward (the distance test below decides), and the sphere's own cell.
            let span = |centre: f64| {
                let lo = ((centre - rs) / dx - 0.5).floor() as i64;
                let hi = ((centre + rs) / dx - 0.5).ceil() as i64;
                (lo, hi)
            };
            let ((i_lo, i_hi), (j_lo, j_hi), (k_lo, k_hi)) = (
                span(p.x + grid.radius_m),
                span(p.y + grid.radius_m),
                span(p.z),
            );
            for k in k_lo.min(ck)..=k_hi.max(ck) {
                for j in j_lo.min(cj)..=j_hi.max(cj) {
                    for i in i_lo.min(ci)..=i_hi.max(ci) {
                        let Some(c) = grid.fluid_index(i, j, k) else {
                            continue;
                        };
                        let [x, y, z] = grid.centre(c);
                        let d2 = (x - p.x).powi(2) + (y - p.y).powi(2) + (z - p.z).powi(2);
                        if d2 < rs * rs || (i, j, k) == (ci, cj, ck) {
                            self.cells.push(c as u32);
                        }
                    }
                }
            }
            if self.cells.len() == first {
                // Centre outside every fluid cell (against the wall): its nearest layer cell,
                // found above as its centre cell.
                if let Some(c) = own {
                    self.cells.push(c as u32);
                }
            }
            let cnt = (self.cells.len() - first).max(1);
            let share = 4.0 / 3.0 * std::f64::consts::PI * r * r * r / cnt as f64 / vcell;
            for &c in &self.cells[first..] {
                self.eps[c as usize] -= share;
            }
        }
        self.start.push(self.cells.len());
        for e in &mut self.eps {
            *e = e.max(model.alpha_min);
        }
    }

    /// Number of spheres spread.
    pub fn len(&self) -> usize {
        self.centre.len()
    }

    pub fn is_empty(&self) -> bool {
        self.centre.is_empty()
    }

    /// Cells of sphere `s`.
    pub fn cells_of(&self, s: usize) -> &[u32] {
        &self.cells[self.start[s]..self.start[s + 1]]
    }

    /// The fluid cell holding sphere `s`'s centre.
    pub fn centre_of(&self, s: usize) -> u32 {
        self.centre[s]
    }
}

fn nearest_fluid_cell(grid: &PipeGrid, p: &Vector3<f64>) -> Option<usize> {
    let k = ((p.z / grid.dx_m).floor().max(0.0) as usize).min(grid.nz - 1);
    let layer = k * grid.per_layer..(k + 1) * grid.per_layer;
    layer.min_by(|&a, &b| {
        let da = dist2(grid.centre(a), p);
        let db = dist2(grid.centre(b), p);
        da.total_cmp(&db)
    })
}

fn dist2(c: [f64; 3], p: &Vector3<f64>) -> f64 {
    (c[0] - p.x).powi(2) + (c[1] - p.y).powi(2) + (c[2] - p.z).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solid_volume_is_conserved_and_spread() {
        // 40 spheres anywhere in the pipe, some against the wall: Σ (1 − ε) V_cell equals
        // their volume to 1e-12 (no cell reaches the floor here).
        let grid = PipeGrid::new(0.0254, 0.1, 13);
        let mut pos = vec![];
        for s in 0..40 {
            let a = s as f64 * 2.399;
            let rho = 0.0103 * ((s % 7) as f64 / 6.0);
            pos.push(Vector3::new(
                rho * a.cos(),
                rho * a.sin(),
                0.005 + 0.0022 * s as f64,
            ));
        }
        let radius = vec![0.0024; 40];
        let mut vf = VoidFraction::default();
        vf.compute(&grid, &BigParticle::default(), &pos, &radius);
        let solid: f64 = vf.eps.iter().map(|e| (1.0 - e) * grid.cell_volume()).sum();
        let exact = 40.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.0024f64.powi(3);
        assert!((solid / exact - 1.0).abs() < 1e-12, "{solid} vs {exact}");
        // A sphere covers tens of cells at porosity 5 (r_s = 4.1 mm, cells 1.95 mm).
        assert!(vf.cells_of(0).len() > 20);
        assert!(vf.eps.iter().all(|e| (0.1..=1.0).contains(e)));
        // The centre cell holds the centre (within half a cell per axis) and is spread on.
        for (s, p) in pos.iter().enumerate() {
            let c = vf.centre_of(s);
            let m = grid.centre(c as usize);
            let off = [m[0] - p.x, m[1] - p.y, m[2] - p.z].map(f64::abs);
            let inside = p.x.hypot(p.y) < grid.radius_m - grid.dx_m;
            assert!(
                !inside || off.iter().all(|&o| o <= 0.5 * grid.dx_m),
                "{s}: {off:?}"
            );
            assert!(!inside || vf.cells_of(s).contains(&c));
        }
    }

    /// Each sphere is spread on exactly the cells whose centres lie within r p^(1/3) of its
    /// centre (plus its own cell), in grid order: the narrowed search finds what a search of
    /// every cell of the grid finds.
    #[test]
    fn spread_cells_are_those_within_the_spreading_radius() {
        for (across, porosity) in [(13, 5.0), (17, 2.0), (17, 5.0), (9, 2.0)] {
            let grid = PipeGrid::new(0.0254, 0.03, across);
            let model = BigParticle {
                porosity,
                ..BigParticle::default()
            };
            let (pos, radius): (Vec<_>, Vec<_>) = (0..200)
                .map(|s| {
                    let a = s as f64 * 2.399;
                    let rho = 0.0103 * ((s % 11) as f64 / 10.0);
                    let z = 0.004 + 0.022 * ((s * 37 % 200) as f64 / 200.0);
                    (Vector3::new(rho * a.cos(), rho * a.sin(), z), 0.0024)
                })
                .unzip();
            let mut vf = VoidFraction::default();
            vf.compute(&grid, &model, &pos, &radius);
            let rs = 0.0024 * porosity.cbrt();
            for (s, p) in pos.iter().enumerate() {
                let own = vf.centre_of(s);
                let expected: Vec<u32> = (0..grid.len() as u32)
                    .filter(|&c| dist2(grid.centre(c as usize), p) < rs * rs || c == own)
                    .collect();
                assert_eq!(vf.cells_of(s), &expected[..], "{across} across, sphere {s}");
            }
        }
    }
}
