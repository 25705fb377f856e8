//! The pressure equation ∇·(D ∇p) = s on the fluid cells (D > 0 per face: ε r_AU or ε² r_AU in
//! the volume-averaged PISO, 1 for a plain Poisson problem), with zero flux through the wall
//! and the inlet and a fixed pressure at the outlet. Solved matrix-free by conjugate gradients
//! preconditioned with one aggregation-multigrid V-cycle, warm-started from the previous
//! solution.
//!
//! The hierarchy is geometric, unsmoothed aggregation (Braess 1995; Notay 2010): the cells of
//! a level are merged 2 × 2 × 2 by their (i/2, j/2, k/2), the circular mask included, and the
//! coarse operator is the Galerkin product R A Rᵀ with R summing an aggregate. On a Cartesian
//! mask that product is again a 7-point operator, so every level uses the same [`Stencil`].
//! The cross-section shrinks to one cell long before the axis does; coarsening goes on along
//! the axis until a level is small enough for its banded Cholesky factor. The smoother is
//! Gauss–Seidel, forward before the coarse correction and backward after it, so the V-cycle is
//! a symmetric positive definite operator, as CG needs. Piecewise-constant prolongation
//! under-corrects smooth errors; the coarse correction is scaled by [`OVER_CORRECTION`] to
//! make up for it (Blaheta 1988; Braess 1995). The last sweep also yields A z, so CG needs no
//! matrix-vector product of its own (Eisenstat 1981).
//!
//! In a duo150 run at 13 across this takes ≈ 10 CG iterations per step to 1e-6, where the
//! layer-coarse two-level preconditioner it replaces (Jacobi plus an exact solve of the
//! layer-averaged problem) took ≈ 72.

use super::grid::PipeGrid;

const NONE: u32 = u32::MAX;

/// Scale of the coarse-grid correction of each V-cycle level.
const OVER_CORRECTION: f64 = 1.8;

/// Coarsening stops at a level of at most this many unknowns, solved directly.
const MAX_DIRECT: usize = 400;

/// The discrete operator A p = Σ_faces D_f (p_c − p_nb) / dx² (+ the outlet term), which is
/// symmetric positive definite: −∇·(D∇p) with Dirichlet at the outlet.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PressureOperator {
    fine: Stencil,
    /// 2 D / dx² of the outlet face for top-layer cells, 0 elsewhere.
    outlet: Vec<f64>,
    multigrid: Multigrid,
    #[serde(skip)]
    scratch: Scratch,
}

/// Slots of a cell's faces in [`Stencil`]: −x, −y, −z, then +x, +y, +z.
const DOWN: std::ops::Range<usize> = 0..3;
const UP: std::ops::Range<usize> = 3..6;
const MINUS_X: usize = 0;
const PLUS_X: usize = 3;

/// A 7-point symmetric operator on the cells of a masked Cartesian grid, numbered
/// lexicographically (x fastest, then y, then z): (A x)_c = diag_c x_c − Σ_f a_f x_nb(f).
/// So the + neighbours of a cell come after it, and its ±x neighbours are c ± 1.
///
/// Each face's coefficient is stored once, in the cell below it (`up`); a − face's is its
/// neighbour's + one. A missing + neighbour is the cell itself, a missing − neighbour the
/// last cell, which has no + neighbour: either way the coefficient read is 0, which keeps
/// the sweeps free of branches. The sweeps stream half the coefficients they did with both
/// sides stored (the pressure solve waits on memory). Checkpoints keep the two-sided form
/// ([`StoredStencil`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(from = "StoredStencil", into = "StoredStencil")]
struct Stencil {
    /// Neighbour across each face slot (see above for missing ones).
    nb: Vec<[u32; 6]>,
    /// a_f ≥ 0 of the +x, +y, +z faces of each cell (0 where there is none).
    up: Vec<[f64; 3]>,
    diag: Vec<f64>,
    inv_diag: Vec<f64>,
}

/// [`Stencil`] as checkpoints hold it (format 5): every cell's six face slots, a missing
/// neighbour being the cell itself with coefficient 0.
#[derive(serde::Serialize, serde::Deserialize)]
struct StoredStencil {
    nb: Vec<[u32; 6]>,
    coef: Vec<[f64; 6]>,
    diag: Vec<f64>,
    inv_diag: Vec<f64>,
}

impl From<Stencil> for StoredStencil {
    fn from(s: Stencil) -> Self {
        let mut nb = s.nb.clone();
        let mut coef = Vec::with_capacity(nb.len());
        for (c, slots) in nb.iter_mut().enumerate() {
            coef.push(s.coefs(c));
            for f in DOWN {
                if !s.has_down(c, f) {
                    slots[f] = c as u32;
                }
            }
        }
        StoredStencil {
            nb,
            coef,
            diag: s.diag,
            inv_diag: s.inv_diag,
        }
    }
}

impl From<StoredStencil> for Stencil {
    fn from(s: StoredStencil) -> Self {
        let last = s.nb.len().saturating_sub(1) as u32;
        let nb =
            s.nb.iter()
                .enumerate()
                .map(|(c, slots)| {
                    let mut slots = *slots;
                    for f in DOWN {
                        if slots[f] as usize == c {
                            slots[f] = last;
                        }
                    }
                    slots
                })
                .collect();
        Stencil {
            nb,
            up: s.coef.iter().map(|a| [a[3], a[4], a[5]]).collect(),
            diag: s.diag,
            inv_diag: s.inv_diag,
        }
    }
}

impl Stencil {
    /// The neighbour lists of `n` cells whose +x, +y, +z neighbours are `up(c)` (NONE where
    /// none), with every coefficient 0: [`Stencil::refill`] gives the values.
    fn topology(n: usize, up: impl Fn(usize) -> [u32; 3]) -> Self {
        let last = n.saturating_sub(1) as u32;
        let mut nb: Vec<[u32; 6]> = (0..n as u32).map(|c| [last, last, last, c, c, c]).collect();
        for c in 0..n {
            for (axis, u) in up(c).into_iter().enumerate() {
                if u == NONE {
                    continue;
                }
                // The sweeps rely on this order.
                assert!(
                    u as usize > c && (axis != 0 || u as usize == c + 1),
                    "cells must be numbered lexicographically"
                );
                nb[c][UP.start + axis] = u;
                nb[u as usize][DOWN.start + axis] = c as u32;
            }
        }
        Stencil {
            nb,
            up: vec![[0.0; 3]; n],
            diag: vec![0.0; n],
            inv_diag: vec![0.0; n],
        }
    }

    /// Whether cell c has a − neighbour along axis `f` (0, 1, 2).
    fn has_down(&self, c: usize, f: usize) -> bool {
        self.nb[self.nb[c][f] as usize][UP.start + f] as usize == c
    }

    /// The coefficients of c's six face slots (0 where there is no face).
    #[inline(always)]
    fn coefs(&self, c: usize) -> [f64; 6] {
        let nb = &self.nb[c];
        let up = &self.up[c];
        [
            self.up[nb[0] as usize][0],
            self.up[nb[1] as usize][1],
            self.up[nb[2] as usize][2],
            up[0],
            up[1],
            up[2],
        ]
    }

    /// Sets the coefficients on this topology: the + face coefficients `up(c)` (used only
    /// where the face exists) and diag_c = `dirichlet`_c + Σ of c's face coefficients.
    fn refill(&mut self, dirichlet: &[f64], up: impl Fn(usize) -> [f64; 3]) {
        self.diag.copy_from_slice(dirichlet);
        for c in 0..self.diag.len() {
            let faces = up(c);
            for (axis, a) in faces.into_iter().enumerate() {
                let u = self.nb[c][UP.start + axis] as usize;
                if u == c {
                    continue;
                }
                self.up[c][axis] = a;
                self.diag[c] += a;
                self.diag[u] += a;
            }
        }
        for (inv, d) in self.inv_diag.iter_mut().zip(&self.diag) {
            *inv = 1.0 / d;
        }
    }

    fn len(&self) -> usize {
        self.diag.len()
    }

    /// y = A x.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        for (c, (yc, nb)) in y.iter_mut().zip(&self.nb).enumerate() {
            let a = self.coefs(c);
            let mut s = self.diag[c] * x[c];
            for f in 0..6 {
                s -= a[f] * x[nb[f] as usize];
            }
            *yc = s;
        }
    }

    /// One forward Gauss–Seidel sweep for A x = b from x = 0, and the restriction R (b − A x)
    /// of the residual it leaves, added into `coarse_b` through `aggregate`. After the sweep
    /// the residual of a cell is Σ a_f x over its + faces, so each cell, once swept, hands its
    /// share to the aggregates of its − neighbours.
    fn forward_sweep_and_restrict(
        &self,
        b: &[f64],
        x: &mut [f64],
        aggregate: &[u32],
        coarse_b: &mut [f64],
    ) {
        // The −x neighbour is the previous cell: kept in a register, off the memory path.
        let mut prev = 0.0;
        for c in 0..x.len() {
            let (nb, a) = (&self.nb[c], &self.coefs(c));
            let s = b[c] + a[1] * x[nb[1] as usize] + a[2] * x[nb[2] as usize];
            let xc = (s + a[MINUS_X] * prev) * self.inv_diag[c];
            x[c] = xc;
            prev = xc;
            for f in DOWN {
                coarse_b[aggregate[nb[f] as usize] as usize] += a[f] * xc;
            }
        }
    }

    /// One backward Gauss–Seidel sweep for A x = b from the current x.
    fn backward_sweep(&self, b: &[f64], x: &mut [f64]) {
        let mut next = 0.0; // the +x neighbour, swept just before
        for c in (0..x.len()).rev() {
            let (nb, a) = (&self.nb[c], &self.coefs(c));
            let s = b[c] + self.gather_but_plus_x(nb, a, x);
            let xc = (s + a[PLUS_X] * next) * self.inv_diag[c];
            x[c] = xc;
            next = xc;
        }
    }

    /// The same sweep, also giving A x of the result in `ax` and returning b·x. After the
    /// sweep (A x)_c = b_c − Σ a_f (change of x) over the − faces of c: each cell, once swept,
    /// subtracts its change from its + neighbours, which were swept before it (Eisenstat's
    /// trick for SSOR-PCG, 1981, here for the last sweep of a V-cycle).
    fn backward_sweep_with_product(&self, b: &[f64], x: &mut [f64], ax: &mut [f64]) -> f64 {
        let mut next = 0.0;
        let mut bx = 0.0;
        for c in (0..x.len()).rev() {
            let (nb, a) = (&self.nb[c], &self.coefs(c));
            let s = b[c] + self.gather_but_plus_x(nb, a, x);
            let xc = (s + a[PLUS_X] * next) * self.inv_diag[c];
            let change = xc - x[c];
            x[c] = xc;
            next = xc;
            ax[c] = b[c];
            for f in UP {
                ax[nb[f] as usize] -= a[f] * change;
            }
            bx += b[c] * xc;
        }
        bx
    }

    /// Σ a_f x over the faces of a cell but its +x one.
    #[inline(always)]
    fn gather_but_plus_x(&self, nb: &[u32; 6], a: &[f64; 6], x: &[f64]) -> f64 {
        a[0] * x[nb[0] as usize]
            + a[1] * x[nb[1] as usize]
            + a[2] * x[nb[2] as usize]
            + (a[4] * x[nb[4] as usize] + a[5] * x[nb[5] as usize])
    }

    /// Topology of the Galerkin operator R A Rᵀ over `n_coarse` aggregates: two aggregates
    /// are neighbours where a face of this operator joins them ([`Stencil::refill_galerkin`]
    /// gives the coefficients).
    fn galerkin_topology(&self, aggregate: &[u32], n_coarse: usize) -> Stencil {
        let mut up = vec![[NONE; 3]; n_coarse];
        for c in 0..self.len() {
            let ac = aggregate[c];
            for (axis, &nb) in self.nb[c][UP].iter().enumerate() {
                let an = aggregate[nb as usize];
                if an != ac {
                    // i + 1 lies in aggregate i/2 or i/2 + 1: the + neighbour along `axis`.
                    up[ac as usize][axis] = an;
                }
            }
        }
        Stencil::topology(n_coarse, |c| up[c])
    }

    /// Fills `coarse` (from [`Stencil::galerkin_topology`]) with the Galerkin operator
    /// R A Rᵀ of this operator's coefficients and Dirichlet part `dirichlet` over
    /// `aggregate`: a face between two aggregates adds its coefficient to their coupling (and
    /// so to both diagonals); a face inside one cancels; the Dirichlet parts of the cells add
    /// up. Returns the coarse Dirichlet part.
    fn refill_galerkin(
        &self,
        aggregate: &[u32],
        coarse: &mut Stencil,
        dirichlet: &[f64],
    ) -> Vec<f64> {
        let n_coarse = coarse.len();
        let mut coef = vec![[0.0; 3]; n_coarse];
        let mut coarse_dirichlet = vec![0.0; n_coarse];
        for c in 0..self.len() {
            let ac = aggregate[c] as usize;
            coarse_dirichlet[ac] += dirichlet[c];
            let faces = self.nb[c][UP].iter().zip(&self.up[c]);
            for (sum, (&nb, &a)) in coef[ac].iter_mut().zip(faces) {
                if aggregate[nb as usize] as usize != ac {
                    *sum += a;
                }
            }
        }
        coarse.refill(&coarse_dirichlet, |c| coef[c]);
        coarse_dirichlet
    }
}

/// The 2 × 2 × 2 aggregation of a level's cells, at (i, j, k) in a box of `dims`: aggregate
/// (i/2, j/2, k/2), numbered lexicographically like the cells. Returns the aggregate of each
/// cell, the aggregates' coordinates and their box.
fn aggregate_cubes(cells: &[[u32; 3]], dims: [usize; 3]) -> (Vec<u32>, Vec<[u32; 3]>, [usize; 3]) {
    let cdims = dims.map(|d| d.div_ceil(2));
    let slot = |[i, j, k]: [u32; 3]| {
        ((k as usize / 2) * cdims[1] + j as usize / 2) * cdims[0] + i as usize / 2
    };
    let mut index = vec![NONE; cdims[0] * cdims[1] * cdims[2]];
    for &cell in cells {
        index[slot(cell)] = 0;
    }
    let mut coarse_cells = Vec::with_capacity(cells.len() / 4);
    let mut slots = index.iter_mut();
    for k in 0..cdims[2] as u32 {
        for j in 0..cdims[1] as u32 {
            for i in 0..cdims[0] as u32 {
                if let Some(id) = slots.next().filter(|id| **id != NONE) {
                    *id = coarse_cells.len() as u32;
                    coarse_cells.push([i, j, k]);
                }
            }
        }
    }
    let aggregate = cells.iter().map(|&cell| index[slot(cell)]).collect();
    (aggregate, coarse_cells, cdims)
}

/// One coarse level: its operator and the aggregate (index on this level) of each cell of
/// the level above.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct CoarseLevel {
    aggregate: Vec<u32>,
    op: Stencil,
}

/// The levels below the fine operator and the factor of the coarsest one.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Multigrid {
    levels: Vec<CoarseLevel>,
    coarsest: BandCholesky,
}

/// Right-hand side and solution of one coarse level during a V-cycle.
#[derive(Debug, Default)]
struct LevelWork {
    b: Vec<f64>,
    x: Vec<f64>,
}

/// Work vectors of [`PressureOperator::solve`], kept from one solve to the next so that a
/// time step does not allocate and fault in fresh pages for them. Each solve starts by
/// zeroing what it reads before writing, so they carry nothing from one solve to the next
/// (not serialized; a clone starts empty).
#[derive(Debug, Default)]
struct Scratch(std::sync::Mutex<SolveWork>);

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch::default()
    }
}

/// The vectors of one solve: CG's, then those of the coarse levels.
#[derive(Debug, Default)]
struct SolveWork {
    r: Vec<f64>,
    z: Vec<f64>,
    /// A z.
    az: Vec<f64>,
    dir: Vec<f64>,
    /// A dir.
    q: Vec<f64>,
    levels: Vec<LevelWork>,
}

impl SolveWork {
    /// Sizes the vectors for `n` cells and the levels of `multigrid`, and zeroes the V-cycle
    /// solutions: a forward sweep reads a cell's old value (times the zero coefficient of a
    /// missing neighbour) before it writes it.
    fn prepare(&mut self, n: usize, multigrid: &Multigrid) {
        for v in [&mut self.r, &mut self.az, &mut self.dir, &mut self.q] {
            v.resize(n, 0.0);
        }
        self.z.clear();
        self.z.resize(n, 0.0);
        self.levels
            .resize_with(multigrid.levels.len(), LevelWork::default);
        for (work, level) in self.levels.iter_mut().zip(&multigrid.levels) {
            work.b.resize(level.op.len(), 0.0);
            work.x.clear();
            work.x.resize(level.op.len(), 0.0);
        }
    }
}

impl Multigrid {
    /// The levels' topology below `fine`, whose cells sit at `cells` in a box of `dims`; the
    /// coefficients and the coarsest factor come with [`Multigrid::refill`].
    fn new(fine: &Stencil, cells: &[[u32; 3]], dims: [usize; 3]) -> Self {
        let mut levels: Vec<CoarseLevel> = Vec::new();
        // Cell coordinates and box of the coarsest level so far (of the fine level while
        // `levels` is empty).
        let mut coarse_cells = Vec::new();
        let mut dims = dims;
        loop {
            let (op, cells) = match levels.last() {
                None => (fine, cells),
                Some(l) => (&l.op, &coarse_cells[..]),
            };
            if op.len() <= MAX_DIRECT {
                break;
            }
            let (aggregate, next_cells, next_dims) = aggregate_cubes(cells, dims);
            if next_cells.len() == cells.len() {
                break; // one cell per aggregate: coarsening has stalled
            }
            let op = op.galerkin_topology(&aggregate, next_cells.len());
            levels.push(CoarseLevel { aggregate, op });
            coarse_cells = next_cells;
            dims = next_dims;
        }
        Multigrid {
            levels,
            coarsest: BandCholesky::default(),
        }
    }

    /// Fills the levels below `fine` (whose Dirichlet part is `dirichlet`) with the Galerkin
    /// operators of its current coefficients, and factors the coarsest.
    fn refill(&mut self, fine: &Stencil, dirichlet: &[f64]) {
        let mut above = fine;
        let mut above_dirichlet = dirichlet.to_vec();
        for level in &mut self.levels {
            above_dirichlet =
                above.refill_galerkin(&level.aggregate, &mut level.op, &above_dirichlet);
            above = &level.op;
        }
        self.coarsest = BandCholesky::new(above);
    }

    /// x = B b, one V-cycle from x = 0 on the fine operator `fine`; returns b·x and leaves
    /// A x in `ax`.
    fn precondition(
        &self,
        fine: &Stencil,
        b: &[f64],
        x: &mut [f64],
        ax: &mut [f64],
        work: &mut [LevelWork],
    ) -> f64 {
        if self.levels.is_empty() {
            // The fine level is the coarsest: solved exactly.
            x.copy_from_slice(b);
            self.coarsest.solve(x);
            fine.apply(x, ax);
            return dot(b, x);
        }
        self.coarse_correction(fine, 0, b, x, work);
        fine.backward_sweep_with_product(b, x, ax)
    }

    /// x = B b, one V-cycle from x = 0 on `op`, the operator of level `level` (0: fine), with
    /// `work` holding the levels below it.
    fn v_cycle(
        &self,
        op: &Stencil,
        level: usize,
        b: &[f64],
        x: &mut [f64],
        work: &mut [LevelWork],
    ) {
        if level == self.levels.len() {
            x.copy_from_slice(b);
            self.coarsest.solve(x);
            return;
        }
        self.coarse_correction(op, level, b, x, work);
        op.backward_sweep(b, x);
    }

    /// The V-cycle of `op` (level `level`) before its last sweep: forward sweep from x = 0,
    /// restriction of the residual, the V-cycle of the next level in `work[0]`, and its
    /// correction, scaled, added to x.
    fn coarse_correction(
        &self,
        op: &Stencil,
        level: usize,
        b: &[f64],
        x: &mut [f64],
        work: &mut [LevelWork],
    ) {
        let (Some(next), Some((coarse, below))) = (self.levels.get(level), work.split_first_mut())
        else {
            return;
        };
        coarse.b.iter_mut().for_each(|v| *v = 0.0);
        op.forward_sweep_and_restrict(b, x, &next.aggregate, &mut coarse.b);
        self.v_cycle(&next.op, level + 1, &coarse.b, &mut coarse.x, below);
        for (xc, &a) in x.iter_mut().zip(&next.aggregate) {
            *xc += OVER_CORRECTION * coarse.x[a as usize];
        }
    }
}

/// Cholesky factor L Lᵀ of a [`Stencil`] as a band matrix: in lexicographic order a cell's
/// couplings lie within `width` (about one layer of the level) of the diagonal, and so does
/// L (Golub and Van Loan, Matrix Computations, §4.3).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
struct BandCholesky {
    width: usize,
    /// Row i of L, L[i][i − width] … L[i][i], at `i * (width + 1)` onwards (entries left of
    /// column 0 unused).
    l: Vec<f64>,
}

impl BandCholesky {
    fn new(op: &Stencil) -> Self {
        let n = op.len();
        let width = (0..n)
            .flat_map(|c| op.nb[c][UP].iter().map(move |&u| u as usize - c))
            .max()
            .unwrap_or(0);
        let at = |i: usize, j: usize| i * (width + 1) + width + j - i;
        // The lower band of A, then factored in place row by row.
        let mut l = vec![0.0; n * (width + 1)];
        for c in 0..n {
            l[at(c, c)] = op.diag[c];
            for f in UP {
                let u = op.nb[c][f] as usize;
                if u != c {
                    l[at(u, c)] = -op.up[c][f - UP.start];
                }
            }
        }
        for i in 0..n {
            let first = i.saturating_sub(width);
            for j in first..=i {
                let mut s = l[at(i, j)];
                for k in first..j {
                    s -= l[at(i, k)] * l[at(j, k)];
                }
                l[at(i, j)] = if i == j { s.sqrt() } else { s / l[at(j, j)] };
            }
        }
        BandCholesky { width, l }
    }

    /// x ← A⁻¹ x by the two triangular solves.
    fn solve(&self, x: &mut [f64]) {
        let n = x.len();
        let w = self.width;
        let row = |i: usize| &self.l[i * (w + 1)..(i + 1) * (w + 1)];
        for i in 0..n {
            let first = i.saturating_sub(w);
            let band = &row(i)[w - (i - first)..];
            let s: f64 = band[..i - first]
                .iter()
                .zip(&x[first..i])
                .map(|(a, b)| a * b)
                .sum();
            x[i] = (x[i] - s) / band[i - first];
        }
        for i in (0..n).rev() {
            let last = (i + w).min(n - 1);
            let mut s = x[i];
            for (j, xj) in (i + 1..=last).zip(&x[i + 1..=last]) {
                s -= row(j)[w - (j - i)] * xj;
            }
            x[i] = s / row(i)[w];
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
        let fine = Stencil::topology(grid.len(), |c| {
            let [i, j, k] = grid.cells[c].map(i64::from);
            [(i + 1, j, k), (i, j + 1, k), (i, j, k + 1)]
                .map(|(a, b, cc)| grid.fluid_index(a, b, cc).map_or(NONE, |nb| nb as u32))
        });
        let dims = [grid.n_across, grid.n_across, grid.nz];
        let multigrid = Multigrid::new(&fine, &grid.cells, dims);
        let mut op = PressureOperator {
            outlet: vec![0.0; fine.len()],
            fine,
            multigrid,
            scratch: Scratch::default(),
        };
        op.set_coefficients(grid, d_face);
        op
    }

    /// Sets the face coefficients `d_face(c, axis)` (also called for faces the grid lacks,
    /// whose value is dropped) and the outlet's, with the multigrid levels below: the
    /// particles change them every fluid step, never the neighbour lists and aggregates.
    pub fn set_coefficients(&mut self, grid: &PipeGrid, d_face: impl Fn(usize, usize) -> f64) {
        let inv_dx2 = 1.0 / (grid.dx_m * grid.dx_m);
        for (c, o) in self.outlet.iter_mut().enumerate() {
            if grid.cells[c][2] as usize == grid.nz - 1 {
                *o = 2.0 * d_face(c, 2) * inv_dx2;
            }
        }
        self.fine.refill(&self.outlet, |c| {
            [0, 1, 2].map(|axis| d_face(c, axis) * inv_dx2)
        });
        self.multigrid.refill(&self.fine, &self.outlet);
    }

    pub fn len(&self) -> usize {
        self.fine.len()
    }

    pub fn is_empty(&self) -> bool {
        self.fine.len() == 0
    }

    /// y = A p.
    pub fn apply(&self, p: &[f64], y: &mut [f64]) {
        self.fine.apply(p, y);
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

    /// Solves A p = b by CG preconditioned with one V-cycle, from the initial guess in `p`
    /// (warm start) to ‖r‖ ≤ `tol` ‖b‖. The V-cycle also yields A z, so the search direction's
    /// product A d = A z + β A d_old needs no separate matrix-vector product.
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
        let mut guard = self
            .scratch
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        guard.prepare(n, &self.multigrid);
        let SolveWork {
            r,
            z,
            az,
            dir,
            q,
            levels: work,
        } = &mut *guard;
        self.apply(p, r);
        for (ri, bi) in r.iter_mut().zip(b) {
            *ri = bi - *ri;
        }
        let mut res = dot(r, r).sqrt() / b_norm;
        let mut it = 0;
        if res <= tol {
            return SolveStats {
                iterations: it,
                relative_residual: res,
            };
        }
        let mut rz = self.multigrid.precondition(&self.fine, r, z, az, work);
        dir.copy_from_slice(z);
        q.copy_from_slice(az);
        let mut dq = dot(dir, q);
        while it < max_iter {
            let alpha = rz / dq;
            let mut rr = 0.0;
            for (((pi, ri), di), qi) in p.iter_mut().zip(r.iter_mut()).zip(&*dir).zip(&*q) {
                *pi += alpha * di;
                *ri -= alpha * qi;
                rr += *ri * *ri;
            }
            res = rr.sqrt() / b_norm;
            it += 1;
            if res <= tol {
                break;
            }
            let rz_new = self.multigrid.precondition(&self.fine, r, z, az, work);
            let beta = rz_new / rz;
            rz = rz_new;
            dq = 0.0;
            for (((di, qi), zi), azi) in dir.iter_mut().zip(q.iter_mut()).zip(&*z).zip(&*az) {
                *di = zi + beta * *di;
                *qi = azi + beta * *qi;
                dq += *di * *qi;
            }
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
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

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
    fn iterations_stay_low_on_the_paper_pipe_at_9_across() {
        // The paper's 0.55 m pipe at 9 cells across (196 layers) with a random right-hand side:
        // Jacobi-CG alone took about 370 iterations per solve in a duo150 run at this grid, the
        // layer-coarse two-level preconditioner 57 here; the V-cycle takes 9 and must need
        // under 15, and the answer must satisfy A p = b.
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
        assert!(st.iterations < 15, "{st:?}");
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

    /// Pseudo-random numbers in [lo, hi) from a fixed seed.
    fn uniform(n: usize, lo: f64, hi: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| lo + (hi - lo) * rng.random::<f64>())
            .collect()
    }

    /// The pressure operator of a pipe of `length_m` at `across` cells across with face
    /// coefficients D uniform in [0.3, 1] (as ε a in a bed), drawn from `seed`.
    fn random_operator(length_m: f64, across: usize, seed: u64) -> (PipeGrid, PressureOperator) {
        let grid = PipeGrid::new(0.0254, length_m, across);
        let d = uniform(3 * grid.len(), 0.3, 1.0, seed);
        let op = PressureOperator::new(&grid, |c, axis| d[3 * c + axis]);
        (grid, op)
    }

    fn relative_residual(op: &PressureOperator, p: &[f64], b: &[f64]) -> f64 {
        let mut ap = vec![0.0; b.len()];
        op.apply(p, &mut ap);
        let r: f64 = ap.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
        (r / dot(b, b)).sqrt()
    }

    #[test]
    fn v_cycle_pcg_reaches_1e_8_in_few_iterations_on_the_paper_pipe() {
        // Poisson problem (D = 1) on the paper's 0.55 m pipe at 13 across (38 497 cells, 281
        // layers, three coarse levels), random right-hand side, from p = 0. Measured: 13
        // iterations (the layer-coarse two-level preconditioner before it: 105).
        let grid = PipeGrid::new(0.0254, 0.55, 13);
        let op = PressureOperator::new(&grid, |_, _| 1.0);
        assert_eq!(op.multigrid.levels.len(), 3);
        let b = uniform(grid.len(), -1.0, 1.0, 7);
        let mut p = vec![0.0; grid.len()];
        let st = op.solve(&b, &mut p, 1e-8, 1000);
        assert!(st.iterations < 16, "{st:?}");
        // The recursive residual that stopped CG is the true one.
        let res = relative_residual(&op, &p, &b);
        assert!(res <= 1.01e-8, "true residual {res:e}, {st:?}");
    }

    #[test]
    fn random_coefficients_agree_with_a_banded_direct_solve() {
        // D uniform in [0.3, 1] per face (as ε a in a bed), 13 across, 0.15 m (77 layers,
        // 10 549 cells, two coarse levels); reference: the banded Cholesky factor of the
        // whole operator. Measured: 18 iterations to 1e-11 (layer-coarse two-level: 143).
        let (grid, op) = random_operator(0.15, 13, 11);
        let n = grid.len();
        assert_eq!(op.multigrid.levels.len(), 2);
        let b = uniform(n, -1.0, 1.0, 13);
        let mut exact = b.clone();
        BandCholesky::new(&op.fine).solve(&mut exact);
        assert!(relative_residual(&op, &exact, &b) < 1e-12);
        let mut p = vec![0.0; n];
        let st = op.solve(&b, &mut p, 1e-11, 1000);
        assert!(st.iterations < 22, "{st:?}");
        let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = p
            .iter()
            .zip(&exact)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(err < 1e-8 * scale, "max error {err:e} of {scale:e}");
    }

    /// Checkpoints hold every level in the two-sided form: a missing neighbour is the cell
    /// itself with coefficient 0, every face's coefficient in both its cells. Writing and
    /// reading an operator back changes nothing: the same bytes again, the same solve bit for
    /// bit.
    #[test]
    fn checkpoint_form_is_two_sided_and_round_trips() {
        let (_, op) = random_operator(0.04, 9, 11);
        let stencils = std::iter::once(&op.fine).chain(op.multigrid.levels.iter().map(|l| &l.op));
        for st in stencils {
            let stored = StoredStencil::from(st.clone());
            for c in 0..st.len() {
                for f in 0..6 {
                    let nb = stored.nb[c][f] as usize;
                    if nb == c {
                        assert_eq!(stored.coef[c][f], 0.0, "cell {c} slot {f}");
                    } else {
                        // The same face seen from the other cell.
                        let back = (f + 3) % 6;
                        assert_eq!(stored.nb[nb][back] as usize, c);
                        assert_eq!(stored.coef[nb][back], stored.coef[c][f]);
                        assert!(stored.coef[c][f] > 0.0);
                    }
                }
            }
        }
        let bytes = bincode::serialize(&op).unwrap();
        let back: PressureOperator = bincode::deserialize(&bytes).unwrap();
        assert_eq!(bincode::serialize(&back).unwrap(), bytes);
        let b = uniform(op.len(), -1.0, 1.0, 12);
        let (mut p1, mut p2) = (vec![0.0; op.len()], vec![0.0; op.len()]);
        let s1 = op.solve(&b, &mut p1, 1e-9, 500);
        let s2 = back.solve(&b, &mut p2, 1e-9, 500);
        assert_eq!(s1, s2);
        assert!(p1.iter().zip(&p2).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn coarse_operator_is_the_galerkin_product() {
        // 6 across, 0.1 m: 768 cells, one coarse level. R A Rᵀ formed densely from the fine
        // operator and the aggregates equals the coarse stencil, entry by entry.
        let (grid, op) = random_operator(0.1, 6, 17);
        let n = grid.len();
        let [level] = &op.multigrid.levels[..] else {
            panic!("{} levels", op.multigrid.levels.len());
        };
        let nc = level.op.len();
        // (R A Rᵀ) e_J = R A (1 on aggregate J).
        let mut e = vec![0.0; n];
        let mut ae = vec![0.0; n];
        let mut unit = vec![0.0; nc];
        let mut col = vec![0.0; nc];
        for jc in 0..nc {
            for (ei, &a) in e.iter_mut().zip(&level.aggregate) {
                *ei = if a as usize == jc { 1.0 } else { 0.0 };
            }
            op.apply(&e, &mut ae);
            let mut galerkin = vec![0.0; nc];
            for (aei, &a) in ae.iter().zip(&level.aggregate) {
                galerkin[a as usize] += aei;
            }
            unit[jc] = 1.0;
            level.op.apply(&unit, &mut col);
            unit[jc] = 0.0;
            for ic in 0..nc {
                assert!(
                    (galerkin[ic] - col[ic]).abs() < 1e-12 * level.op.diag[jc],
                    "({ic}, {jc}): {} vs {}",
                    galerkin[ic],
                    col[ic]
                );
            }
        }
    }

    #[test]
    fn the_v_cycle_is_symmetric_positive_definite_and_returns_its_product() {
        // CG needs u·Bv = v·Bu and u·Bu > 0; the solve also uses the A z the last sweep
        // returns instead of a product of its own.
        let (grid, op) = random_operator(0.15, 13, 19);
        let n = grid.len();
        let mut solve_work = SolveWork::default();
        solve_work.prepare(n, &op.multigrid);
        let work = &mut solve_work.levels;
        let u = uniform(n, -1.0, 1.0, 23);
        let v = uniform(n, -1.0, 1.0, 29);
        let (mut bu, mut bv) = (vec![0.0; n], vec![0.0; n]);
        let mut product = vec![0.0; n];
        let u_bu = op
            .multigrid
            .precondition(&op.fine, &u, &mut bu, &mut product, work);
        let mut abu = vec![0.0; n];
        op.apply(&bu, &mut abu);
        let err = abu
            .iter()
            .zip(&product)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        let scale = abu.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(err < 1e-12 * scale, "A z {err:e} of {scale:e}");
        op.multigrid
            .precondition(&op.fine, &v, &mut bv, &mut product, work);
        let (u_bv, v_bu) = (dot(&u, &bv), dot(&v, &bu));
        assert!((u_bv - v_bu).abs() < 1e-12 * u_bu, "{u_bv} vs {v_bu}");
        assert!(u_bu > 0.0 && (u_bu - dot(&u, &bu)).abs() < 1e-12 * u_bu);
    }
}
