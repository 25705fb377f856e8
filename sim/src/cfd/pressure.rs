//! The pressure equation ∇·(D ∇p) = s on the fluid cells (D > 0 per face: ε r_AU or ε² r_AU in
//! the volume-averaged PISO, 1 for a plain Poisson problem), with zero flux through the wall
//! and the inlet and a fixed pressure at the outlet. Solved matrix-free by conjugate gradients
//! with a two-level preconditioner (Jacobi plus an exact solve of the layer-averaged problem),
//! warm-started from the previous solution.
//!
//! The pipe is long and thin (about 200 cells along, 9–13 across), so plain Jacobi-CG spends
//! hundreds of iterations on the smooth axial modes. The coarse space of one unknown per axial
//! layer captures exactly those modes; its Galerkin operator R A Rᵀ is tridiagonal and solved
//! by the Thomas algorithm, and the additive combination D⁻¹ + Rᵀ A_c⁻¹ R stays symmetric
//! positive definite, as CG needs.

use super::grid::PipeGrid;

const NONE: u32 = u32::MAX;

/// The discrete operator A p = Σ_faces D_f (p_c − p_nb) / dx² (+ the outlet term), which is
/// symmetric positive definite: −∇·(D∇p) with Dirichlet at the outlet.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PressureOperator {
    /// +x, +y, +z neighbour of each cell (NONE at the wall / outlet).
    up: Vec<[u32; 3]>,
    /// D_f / dx² of the +x, +y, +z faces.
    coef: Vec<[f64; 3]>,
    /// 2 D / dx² of the outlet face for top-layer cells, 0 elsewhere.
    outlet: Vec<f64>,
    diag: Vec<f64>,
    coarse: LayerCoarse,
}

/// Galerkin coarse operator on axial layers: A_c = R A Rᵀ with R summing a layer.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct LayerCoarse {
    per_layer: usize,
    /// A_c[k][k].
    diag: Vec<f64>,
    /// A_c[k][k+1] = A_c[k+1][k].
    upper: Vec<f64>,
}

impl LayerCoarse {
    /// x = A_c⁻¹ b by the Thomas algorithm (A_c is tridiagonal, SPD with the outlet term).
    fn solve(&self, b: &mut [f64], scratch: &mut [f64]) {
        let nz = self.diag.len();
        if nz == 0 {
            return;
        }
        // Forward sweep: scratch holds the modified super-diagonal.
        let mut denom = self.diag[0];
        scratch[0] = if nz > 1 { self.upper[0] / denom } else { 0.0 };
        b[0] /= denom;
        for k in 1..nz {
            let lower = self.upper[k - 1];
            denom = self.diag[k] - lower * scratch[k - 1];
            if k + 1 < nz {
                scratch[k] = self.upper[k] / denom;
            }
            b[k] = (b[k] - lower * b[k - 1]) / denom;
        }
        for k in (0..nz - 1).rev() {
            b[k] -= scratch[k] * b[k + 1];
        }
    }
}

/// Outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveStats {
    pub iterations: usize,
    /// ‖b − A p‖ / ‖b‖ at the end.
    pub relative_residual: f64,
}

impl PressureOperator {
    /// Operator with face coefficients from `d_face(c, axis)` for the face between cell `c`
    /// and its + neighbour along `axis` (0 = x, 1 = y, 2 = z; the outlet face for top cells).
    pub fn new(grid: &PipeGrid, d_face: impl Fn(usize, usize) -> f64) -> Self {
        let n = grid.len();
        let inv_dx2 = 1.0 / (grid.dx_m * grid.dx_m);
        let mut up = vec![[NONE; 3]; n];
        let mut coef = vec![[0.0; 3]; n];
        let mut outlet = vec![0.0; n];
        let mut diag = vec![0.0; n];
        let mut coarse = LayerCoarse {
            per_layer: grid.per_layer,
            diag: vec![0.0; grid.nz],
            upper: vec![0.0; grid.nz.saturating_sub(1)],
        };
        for c in 0..n {
            let [i, j, k] = grid.cells[c].map(i64::from);
            let nbs = [(i + 1, j, k), (i, j + 1, k), (i, j, k + 1)];
            for (axis, (a, b, cc)) in nbs.into_iter().enumerate() {
                if let Some(nb) = grid.fluid_index(a, b, cc) {
                    let d = d_face(c, axis) * inv_dx2;
                    up[c][axis] = nb as u32;
                    coef[c][axis] = d;
                    diag[c] += d;
                    diag[nb] += d;
                    if axis == 2 {
                        // Faces inside a layer cancel in R A Rᵀ; axial ones couple k, k+1.
                        let k = k as usize;
                        coarse.diag[k] += d;
                        coarse.diag[k + 1] += d;
                        coarse.upper[k] -= d;
                    }
                }
            }
            if k as usize == grid.nz - 1 {
                // Outlet: p fixed on the top face, half a cell above the centre.
                outlet[c] = 2.0 * d_face(c, 2) * inv_dx2;
                diag[c] += outlet[c];
                coarse.diag[k as usize] += outlet[c];
            }
        }
        PressureOperator {
            up,
            coef,
            outlet,
            diag,
            coarse,
        }
    }

    pub fn len(&self) -> usize {
        self.diag.len()
    }

    pub fn is_empty(&self) -> bool {
        self.diag.is_empty()
    }

    /// y = A p.
    pub fn apply(&self, p: &[f64], y: &mut [f64]) {
        for (c, yc) in y.iter_mut().enumerate() {
            *yc = self.diag[c] * p[c];
        }
        for c in 0..p.len() {
            for axis in 0..3 {
                let nb = self.up[c][axis];
                if nb != NONE {
                    let a = self.coef[c][axis];
                    let nb = nb as usize;
                    y[c] -= a * p[nb];
                    y[nb] -= a * p[c];
                }
            }
        }
    }

    /// Right-hand side of A p = b for ∇·(D∇p) = s with outlet pressure `p_out`:
    /// b = −s + (outlet coefficient) p_out.
    pub fn rhs(&self, source: &[f64], p_out: f64) -> Vec<f64> {
        source
            .iter()
            .zip(&self.outlet)
            .map(|(s, o)| -s + o * p_out)
            .collect()
    }

    /// z = (D⁻¹ + Rᵀ A_c⁻¹ R) r.
    fn precondition(&self, r: &[f64], z: &mut [f64], layer: &mut [f64], scratch: &mut [f64]) {
        let m = self.coarse.per_layer;
        for (k, lk) in layer.iter_mut().enumerate() {
            *lk = r[k * m..(k + 1) * m].iter().sum();
        }
        self.coarse.solve(layer, scratch);
        for (k, lk) in layer.iter().enumerate() {
            let range = k * m..(k + 1) * m;
            for ((zi, ri), di) in z[range.clone()]
                .iter_mut()
                .zip(&r[range.clone()])
                .zip(&self.diag[range])
            {
                *zi = ri / di + lk;
            }
        }
    }

    /// Solves A p = b by two-level preconditioned CG from the initial guess in `p` (warm start)
    /// to ‖r‖ ≤ `tol` ‖b‖.
    pub fn solve(&self, b: &[f64], p: &mut [f64], tol: f64, max_iter: usize) -> SolveStats {
        let n = b.len();
        let b_norm = dot(b, b).sqrt();
        if b_norm == 0.0 {
            p.iter_mut().for_each(|x| *x = 0.0);
            return SolveStats {
                iterations: 0,
                relative_residual: 0.0,
            };
        }
        let mut r = vec![0.0; n];
        self.apply(p, &mut r);
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        let nz = self.coarse.diag.len();
        let mut layer = vec![0.0; nz];
        let mut scratch = vec![0.0; nz];
        let mut z = vec![0.0; n];
        self.precondition(&r, &mut z, &mut layer, &mut scratch);
        let mut dir = z.clone();
        let mut q = vec![0.0; n];
        let mut rz = dot(&r, &z);
        let mut res = dot(&r, &r).sqrt() / b_norm;
        let mut it = 0;
        while res > tol && it < max_iter {
            self.apply(&dir, &mut q);
            let alpha = rz / dot(&dir, &q);
            for i in 0..n {
                p[i] += alpha * dir[i];
                r[i] -= alpha * q[i];
            }
            self.precondition(&r, &mut z, &mut layer, &mut scratch);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for i in 0..n {
                dir[i] = z[i] + beta * dir[i];
            }
            res = dot(&r, &r).sqrt() / b_norm;
            it += 1;
        }
        SolveStats {
            iterations: it,
            relative_residual: res,
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // dense reference solve written with indices
mod tests {
    use super::*;

    #[test]
    fn uniform_inflow_gives_the_linear_pressure_profile() {
        // ∇²p = 0 with a flux g through the inlet (put in as a source in the bottom layer),
        // zero flux at the wall and p = 0 at the outlet: p = g (L − z) exactly, to 1e-8.
        let grid = PipeGrid::new(0.0254, 0.1, 8);
        let op = PressureOperator::new(&grid, |_, _| 1.0);
        let g = 3.0; // Pa/m
        let source: Vec<f64> = (0..grid.len())
            .map(|c| {
                if grid.cells[c][2] == 0 {
                    -g / grid.dx_m
                } else {
                    0.0
                }
            })
            .collect();
        let b = op.rhs(&source, 0.0);
        let mut p = vec![0.0; grid.len()];
        let st = op.solve(&b, &mut p, 1e-12, 10_000);
        assert!(st.relative_residual < 1e-12);
        let length = grid.nz as f64 * grid.dx_m;
        for (c, pc) in p.iter().enumerate() {
            let z = grid.centre(c)[2];
            assert!(
                (pc - g * (length - z)).abs() < 1e-8 * g * length,
                "{pc} vs {}",
                g * (length - z)
            );
        }
        // Warm start from the answer: converged at once.
        let again = op.solve(&b, &mut p, 1e-10, 10_000);
        assert!(again.iterations <= 1, "{again:?}");
    }

    #[test]
    fn cg_agrees_with_a_direct_solve_for_variable_coefficients() {
        let grid = PipeGrid::new(0.0254, 0.02, 6);
        let dcoef = |c: usize, axis: usize| 0.5 + 0.1 * ((c * 7 + axis * 3) % 5) as f64;
        let op = PressureOperator::new(&grid, dcoef);
        let n = grid.len();
        // Dense matrix from the operator.
        let mut a = vec![vec![0.0; n]; n];
        let mut e = vec![0.0; n];
        let mut col = vec![0.0; n];
        for j in 0..n {
            e[j] = 1.0;
            op.apply(&e, &mut col);
            for i in 0..n {
                a[i][j] = col[i];
            }
            e[j] = 0.0;
        }
        let b: Vec<f64> = (0..n).map(|i| ((i * 13) % 7) as f64 - 3.0).collect();
        // Gaussian elimination with partial pivoting.
        let mut m: Vec<Vec<f64>> = a
            .iter()
            .zip(&b)
            .map(|(row, bi)| row.iter().cloned().chain([*bi]).collect())
            .collect();
        for k in 0..n {
            let piv = (k..n)
                .max_by(|&x, &y| m[x][k].abs().total_cmp(&m[y][k].abs()))
                .unwrap();
            m.swap(k, piv);
            for i in k + 1..n {
                let f = m[i][k] / m[k][k];
                for j in k..=n {
                    m[i][j] -= f * m[k][j];
                }
            }
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|j| m[i][j] * x[j]).sum();
            x[i] = (m[i][n] - s) / m[i][i];
        }
        let mut p = vec![0.0; n];
        op.solve(&b, &mut p, 1e-13, 10_000);
        let scale = x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (pi, xi) in p.iter().zip(&x) {
            assert!((pi - xi).abs() < 1e-9 * scale);
        }
        // Symmetric: A = Aᵀ.
        for i in 0..n {
            for j in 0..n {
                assert!((a[i][j] - a[j][i]).abs() < 1e-9 * a[i][i].abs());
            }
        }
    }

    #[test]
    fn the_layer_coarse_space_keeps_iterations_low_on_the_paper_pipe() {
        // The paper's 0.55 m pipe at 9 cells across (196 layers) with a random right-hand side:
        // Jacobi-CG alone took about 370 iterations per solve in a duo150 run at this grid; the two-level
        // preconditioner must need under 120, and the answer must satisfy A p = b.
        let grid = PipeGrid::new(0.0254, 0.55, 9);
        let dcoef = |c: usize, axis: usize| 0.3 + 0.7 * (((c * 31 + axis * 17) % 11) as f64 / 10.0);
        let op = PressureOperator::new(&grid, dcoef);
        let n = grid.len();
        let b: Vec<f64> = (0..n)
            .map(|i| (((i * 7919) % 101) as f64) / 50.0 - 1.0)
            .collect();
        let mut p = vec![0.0; n];
        let st = op.solve(&b, &mut p, 1e-6, 5000);
        assert!(st.relative_residual <= 1e-6, "{st:?}");
        assert!(st.iterations < 120, "{st:?}");
        let mut ap = vec![0.0; n];
        op.apply(&p, &mut ap);
        let res: f64 = ap
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt();
        let bn: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(res <= 1.01e-6 * bn, "true residual {}", res / bn);
    }
}
