//! Cartesian grid of the pipe: cubic cells of edge D / `cells_across`, a cell being fluid
//! when its centre lies inside the circular wall. Fluid cells are numbered compactly, axial
//! layer by axial layer, so a layer is a contiguous range.

/// The grid and its fluid cells.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PipeGrid {
    /// Cells across the diameter (x and y).
    pub n_across: usize,
    /// Cells along the axis.
    pub nz: usize,
    /// Cell edge (m).
    pub dx_m: f64,
    /// Pipe radius (m).
    pub radius_m: f64,
    /// Compact fluid index of cell (i, j, k), or −1 for a solid cell.
    index: Vec<i32>,
    /// (i, j, k) of each fluid cell.
    pub cells: Vec<[u32; 3]>,
    /// Fluid cells per axial layer (the same in every layer).
    pub per_layer: usize,
}

impl PipeGrid {
    /// Grid of a pipe of `diameter_m` × `length_m` with `n_across` cells across.
    pub fn new(diameter_m: f64, length_m: f64, n_across: usize) -> Self {
        let dx_m = diameter_m / n_across as f64;
        let nz = ((length_m / dx_m).round() as usize).max(1);
        let radius_m = 0.5 * diameter_m;
        let mut index = vec![-1i32; n_across * n_across * nz];
        let mut cells = Vec::new();
        let mut per_layer = 0;
        for k in 0..nz {
            for j in 0..n_across {
                for i in 0..n_across {
                    let (x, y) = Self::centre_xy(i, j, dx_m, radius_m);
                    if x * x + y * y < radius_m * radius_m {
                        index[(k * n_across + j) * n_across + i] = cells.len() as i32;
                        cells.push([i as u32, j as u32, k as u32]);
                        if k == 0 {
                            per_layer += 1;
                        }
                    }
                }
            }
        }
        PipeGrid {
            n_across,
            nz,
            dx_m,
            radius_m,
            index,
            cells,
            per_layer,
        }
    }

    fn centre_xy(i: usize, j: usize, dx: f64, r: f64) -> (f64, f64) {
        (-r + (i as f64 + 0.5) * dx, -r + (j as f64 + 0.5) * dx)
    }

    /// Number of fluid cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Fluid index of (i, j, k), if it is a fluid cell inside the grid.
    #[inline]
    pub fn fluid_index(&self, i: i64, j: i64, k: i64) -> Option<usize> {
        let n = self.n_across as i64;
        if i < 0 || j < 0 || k < 0 || i >= n || j >= n || k >= self.nz as i64 {
            return None;
        }
        let v = self.index[((k * n + j) * n + i) as usize];
        (v >= 0).then_some(v as usize)
    }

    /// Centre of fluid cell `c` (m).
    pub fn centre(&self, c: usize) -> [f64; 3] {
        let [i, j, k] = self.cells[c];
        let (x, y) = Self::centre_xy(i as usize, j as usize, self.dx_m, self.radius_m);
        [x, y, (k as f64 + 0.5) * self.dx_m]
    }

    /// Cell volume (m³).
    pub fn cell_volume(&self) -> f64 {
        self.dx_m * self.dx_m * self.dx_m
    }

    /// Cross-section of one axial layer of fluid cells, the staircase (m²): a few per cent
    /// off the circle's (−3.9 % at 7 across, +3.2 % at 13, −0.9 % at 17).
    pub fn layer_area_m2(&self) -> f64 {
        self.per_layer as f64 * self.dx_m * self.dx_m
    }

    /// Cross-section of the pipe, πR² (m²).
    pub fn circle_area_m2(&self) -> f64 {
        std::f64::consts::PI * self.radius_m * self.radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_pipe_has_about_36_000_cells() {
        // Paper: 36 250 cells for the 0.55 m pipe; 13 across gives 38 497 (+6 %, tolerance
        // 7 %) — 12 across would give 29 000.
        let g = PipeGrid::new(0.0254, 0.55, 13);
        assert!(
            (g.len() as f64 / 36_250.0 - 1.0).abs() < 0.07,
            "{}",
            g.len()
        );
        // Maximum cell volume in the paper: 1.15e-8 m³; ours are 7.4e-9 m³.
        assert!(g.cell_volume() < 1.15e-8);
        assert_eq!(g.len(), g.per_layer * g.nz);
        // The staircase area of a layer is 3.2 % above the circle's (tolerance 4 %): the
        // momentum solver must weight its wall cells to keep U exact.
        assert!(
            (g.layer_area_m2() / (std::f64::consts::PI * 0.0127f64.powi(2)) - 1.0).abs() < 0.04
        );
    }
}
