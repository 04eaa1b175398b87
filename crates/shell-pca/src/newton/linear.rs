//! Sparse Cholesky with a diagonal shift and fixed DOFs, reusing one
//! symbolic analysis for every numeric factorisation.

use std::mem::MaybeUninit;
use std::sync::Arc;

use dyn_stack::MemStack;
use faer::linalg::cholesky::llt::factor::LltError as DenseLltError;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use thiserror::Error;

/// A factorisation that could not be carried out.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FactorizationError {
    /// The (shifted) matrix is not positive definite: pivot `index` failed.
    #[error("matrix is not positive definite (pivot {index})")]
    NotPositiveDefinite {
        /// The failing pivot (in the permuted order).
        index: usize,
    },
    /// The matrix is structurally singular (LU): no pivot at `index`.
    #[error("matrix is singular (no pivot at {index})")]
    Singular {
        /// The failing pivot.
        index: usize,
    },
    /// Conjugate gradients met a direction of non-positive curvature at
    /// `iteration`: the matrix is not positive definite.
    #[error(
        "matrix is not positive definite (CG iteration {iteration} met non-positive curvature)"
    )]
    NegativeCurvature {
        /// The CG iteration (1-based).
        iteration: usize,
    },
    /// Out of memory or an internal error of the sparse solver.
    #[error("sparse Cholesky failed: {message}")]
    Solver {
        /// What faer reported.
        message: String,
    },
}

/// The arithmetic of [`ShiftedCholesky::solve_in_place`]'s triangular
/// solves. The factorisation itself is always carried out in `f64`: in
/// `f32` it meets non-positive pivots on the shell Hessians of FAUST
/// shapes (10 of 10 tries), whose diagonal spans many orders of magnitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolvePrecision {
    /// Solve with the `f64` factor: the exact solve of a direct method.
    #[default]
    Double,
    /// Solve with a copy of the factor rounded to `f32` (relative error
    /// ≈ 6e-8 · cond(L) per solve). Half the memory traffic of the
    /// triangular solves, which are memory-bound: for a preconditioner,
    /// where only the rate of convergence depends on the solve's accuracy.
    /// A factor with entries outside the normal `f32` range is kept in
    /// `f64` (see [`ShiftedCholesky::solves_in_single`]).
    Single,
}

/// `(H + τ D) d = r` with fixed DOFs removed, for matrices `H` of one
/// pattern.
///
/// A fixed DOF `p` is removed by replacing its row and column by those of the
/// identity (so `d_p = r_p`, and callers set `r_p = 0`); the pattern is not
/// changed, so the symbolic analysis (AMD ordering, elimination tree,
/// supernodes) is computed once in [`ShiftedCholesky::new`]. The factor's
/// values and the factorisation's workspace are allocated there too and
/// reused by every [`ShiftedCholesky::factorize`] (faer's `Llt` allocates and
/// zeroes both on each call: for a 20 670-DOF FAUST Hessian that was a
/// fresh ≈ 40 MB per factorisation). Solvers of matrices of one pattern
/// can share that analysis ([`ShiftedCholesky::with_same_pattern`]).
///
/// Each factorisation writes the lower triangle of the pinned, shifted
/// matrix straight into the AMD order ([`Analysis`]), which faer then
/// factorises as it is; the solves permute the right-hand side.
pub struct ShiftedCholesky {
    /// The ordering and symbolic analysis, shared by the solvers made from
    /// this one by [`ShiftedCholesky::with_same_pattern`].
    analysis: Arc<Analysis>,
    /// For every entry of the permuted lower triangle: its index in the
    /// values the factorisation reads (those of the analysed pattern, or
    /// of a larger matrix after [`Self::gather_from`]).
    source: Vec<usize>,
    /// What every entry of the permuted lower triangle is after pinning.
    roles: Vec<Role>,
    /// Values of the permuted, pinned and shifted lower triangle.
    work: Vec<f64>,
    fixed: Vec<bool>,
    /// Values of `L` (valid when `factored`).
    values: Vec<f64>,
    /// Workspace of the numeric factorisation.
    scratch: Vec<MaybeUninit<u8>>,
    /// Whether `values` holds the last successful factorisation.
    factored: bool,
    precision: SolvePrecision,
    /// `values` rounded to `f32` when the last factorisation is solved in
    /// single precision and `rounding` is [`Rounding::Done`], else empty.
    single: Vec<f32>,
    /// Whether `single` was made from the last factorisation yet.
    rounding: Rounding,
    /// The permuted right-hand side of a solve.
    rhs_double: Vec<f64>,
    rhs_single: Vec<f32>,
    /// What [`Self::solve_forward_in_place`] left for the backward half.
    pending: Pending,
}

/// The `f32` copy of the last factorisation, made on its first solve in
/// single precision rather than by the factorisation: a block factor that
/// only ever serves exact (`f64`) solves, as the eliminated blocks of the
/// odd–even reduction do ([`super::BlockJacobiCg`]), is never rounded
/// (rounding was ≈ 2.5 % of a whole FAUST `K = 8` geodesic, four sevenths
/// of it for those blocks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rounding {
    /// Not asked for yet (or solves are in `f64`).
    Pending,
    /// `single` holds the factor in `f32`.
    Done,
    /// An entry of the factor is outside the normal `f32` range: solved
    /// in `f64`.
    OutOfRange,
}

/// The state of a solve split into its halves.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pending {
    /// No forward half done.
    Nothing,
    /// `rhs_double` holds `L⁻¹ P r`.
    Double,
    /// `rhs_single` holds `L⁻¹ P r / scale` in `f32`.
    Single { scale: f64 },
    /// The whole solve is left to the backward half (a simplicial factor).
    Whole,
}

/// The analysis of one pattern `A` (full storage, rows sorted, with its
/// diagonal): its AMD ordering `P` and the symbolic Cholesky factorisation
/// of the lower triangle of `P A Pᵀ` in that order. faer's numeric
/// factorisation reads a matrix given in its analysis's own order and
/// triangle as it is; given one in another order it first writes a
/// permuted copy of it (`permute_self_adjoint_to_unsorted`, ≈ 2.6 % of
/// a whole FAUST `K = 8` geodesic, on top of the copy that pinned and
/// shifted the whole matrix before).
struct Analysis {
    symbolic: SymbolicCholesky<usize>,
    /// The lower triangle of `P A Pᵀ` (rows sorted).
    lower: SymbolicSparseColMat<usize>,
    /// For every entry of `lower`: its index in the values of `A`.
    source: Vec<usize>,
    /// The DOF of `A` at every position of `P A Pᵀ`: entry `(i, j)` of
    /// `P A Pᵀ` is `A[perm[i], perm[j]]`.
    perm: Vec<usize>,
    /// The value index of every diagonal entry of `A`.
    diagonal: Vec<usize>,
    /// The number of values of `A`.
    len: usize,
}

/// An entry of the permuted lower triangle after pinning the fixed DOFs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Off the diagonal, its row and column free: the entry of `H`.
    Free,
    /// On the diagonal of a free DOF: shifted.
    FreeDiagonal,
    /// Off the diagonal, in the row or column of a fixed DOF: zero.
    Pinned,
    /// On the diagonal of a fixed DOF: one.
    PinnedDiagonal,
}

impl Analysis {
    fn new(pattern: SymbolicSparseColMatRef<'_, usize>) -> Result<Self, FactorizationError> {
        let solver_error = |e: &dyn std::fmt::Debug| FactorizationError::Solver {
            message: format!("{e:?}"),
        };
        let n = pattern.ncols();
        let diagonal = diagonal_positions(pattern)?;
        let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
        let nnz = pattern.row_idx().len();
        let mut stack = dyn_stack::MemBuffer::try_new(amd::order_scratch::<usize>(n, nnz))
            .map_err(|e| solver_error(&e))?;
        amd::order(
            &mut perm,
            &mut perm_inv,
            pattern,
            amd::Control::default(),
            MemStack::new(&mut stack),
        )
        .map_err(|e| solver_error(&e))?;
        // The entries of A's lower triangle (the triangle the numeric
        // factorisation reads), each placed in the lower triangle of P A Pᵀ
        // as (column, row, index in A's values).
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        let mut placed = Vec::with_capacity(nnz / 2 + n);
        for c in 0..n {
            for k in cp[c]..cp[c + 1] {
                let r = ri[k];
                if r >= c {
                    let (i, j) = (perm_inv[r], perm_inv[c]);
                    placed.push((i.min(j), i.max(j), k));
                }
            }
        }
        let (lower, source) = compressed_columns(n, &placed);
        // faer's symbolic analysis without an ordering reads the upper
        // triangle of the matrix as it is given.
        let transposed: Vec<_> = placed.iter().map(|&(j, i, _)| (i, j, 0)).collect();
        let (upper, _) = compressed_columns(n, &transposed);
        let symbolic = factorize_symbolic_cholesky(
            upper.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            Default::default(),
        )
        .map_err(|e| solver_error(&e))?;
        Ok(Self {
            symbolic,
            lower,
            source,
            perm,
            diagonal,
            len: nnz,
        })
    }

    /// The role of every entry of `lower` with the DOFs in `fixed` pinned.
    fn roles(&self, fixed: &[bool]) -> Vec<Role> {
        let (cp, ri) = (self.lower.col_ptr(), self.lower.row_idx());
        let mut roles = Vec::with_capacity(ri.len());
        for j in 0..self.lower.ncols() {
            for &i in &ri[cp[j]..cp[j + 1]] {
                let pinned = fixed[self.perm[i]] || fixed[self.perm[j]];
                roles.push(match (i == j, pinned) {
                    (false, false) => Role::Free,
                    (true, false) => Role::FreeDiagonal,
                    (false, true) => Role::Pinned,
                    (true, true) => Role::PinnedDiagonal,
                });
            }
        }
        roles
    }
}

/// The `n × n` pattern with an entry at every `(column, row, _)` of
/// `entries` (no duplicates), rows sorted, and the third member of every
/// entry in the pattern's order.
fn compressed_columns(
    n: usize,
    entries: &[(usize, usize, usize)],
) -> (SymbolicSparseColMat<usize>, Vec<usize>) {
    let mut col_ptr = vec![0usize; n + 1];
    for &(c, _, _) in entries {
        col_ptr[c + 1] += 1;
    }
    for c in 0..n {
        col_ptr[c + 1] += col_ptr[c];
    }
    let mut next = col_ptr.clone();
    let mut sorted = vec![(0usize, 0usize); entries.len()];
    for &(c, r, k) in entries {
        sorted[next[c]] = (r, k);
        next[c] += 1;
    }
    for c in 0..n {
        sorted[col_ptr[c]..col_ptr[c + 1]].sort_unstable();
    }
    let (row_idx, payload): (Vec<usize>, Vec<usize>) = sorted.into_iter().unzip();
    (
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx),
        payload,
    )
}

impl ShiftedCholesky {
    /// Symbolic analysis of `pattern` (full storage, rows sorted, containing
    /// its diagonal).
    pub fn new(
        pattern: &SymbolicSparseColMat<usize>,
        fixed: &[usize],
    ) -> Result<Self, FactorizationError> {
        Self::with_analysis(Arc::new(Analysis::new(pattern.as_ref())?), fixed)
    }

    /// A solver for other matrices of this one's pattern, with the DOFs in
    /// `fixed` fixed, sharing its symbolic analysis (no AMD ordering,
    /// elimination tree or supernodes computed again: ≈ 0.07–0.08 s for a
    /// 20 670-DOF FAUST Hessian on a slow machine). Its factorisations and
    /// solves are independent of `self`'s, and it reads the values of the
    /// analysed pattern (whatever [`Self::gather_from`] did to `self`).
    pub fn with_same_pattern(&self, fixed: &[usize]) -> Result<Self, FactorizationError> {
        Self::with_analysis(Arc::clone(&self.analysis), fixed)
    }

    /// Whether `self` and `other` share one symbolic analysis.
    pub fn shares_analysis_with(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.analysis, &other.analysis)
    }

    /// The solver of the pattern that `analysis` analysed.
    fn with_analysis(analysis: Arc<Analysis>, fixed: &[usize]) -> Result<Self, FactorizationError> {
        let n = analysis.perm.len();
        let solver_error = |e: &dyn std::fmt::Debug| FactorizationError::Solver {
            message: format!("{e:?}"),
        };
        let mut mask = vec![false; n];
        for &p in fixed {
            mask[p] = true;
        }
        let symbolic = &analysis.symbolic;
        let scratch_bytes = symbolic
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
            .or(symbolic.solve_in_place_scratch::<f32>(1, Par::Seq))
            .unaligned_bytes_required();
        let values = filled(symbolic.len_val(), 0.0).map_err(|e| solver_error(&e))?;
        let scratch = filled(scratch_bytes, MaybeUninit::uninit()).map_err(|e| solver_error(&e))?;
        let work = filled(analysis.source.len(), 0.0).map_err(|e| solver_error(&e))?;
        Ok(Self {
            source: analysis.source.clone(),
            roles: analysis.roles(&mask),
            analysis,
            work,
            fixed: mask,
            values,
            scratch,
            factored: false,
            precision: SolvePrecision::Double,
            single: Vec::new(),
            rounding: Rounding::Pending,
            rhs_double: vec![0.0; n],
            rhs_single: Vec::new(),
            pending: Pending::Nothing,
        })
    }

    /// Makes [`Self::factorize_values`] read the entry that was at index
    /// `k` of the analysed pattern's values at index `outer[k]` instead:
    /// the diagonal block of a larger matrix read from that matrix's values
    /// (`outer[k]` the index there of the block's entry `k`), with no copy
    /// of the block.
    ///
    /// # Panics
    /// If `outer` is shorter than the analysed pattern's values.
    pub(crate) fn gather_from(&mut self, outer: &[usize]) {
        for (s, &k) in self.source.iter_mut().zip(&self.analysis.source) {
            *s = outer[k];
        }
    }

    /// Sets the precision of the solves after the next factorisation.
    pub fn set_solve_precision(&mut self, precision: SolvePrecision) {
        self.precision = precision;
        self.factored = false;
    }

    /// Whether the last successful factorisation is solved in `f32`: asked
    /// for by [`SolvePrecision::Single`], and every nonzero entry of the
    /// factor within the normal `f32` range (else it is solved in `f64`).
    /// Makes the `f32` copy of the factor if no solve has made it yet.
    pub fn solves_in_single(&mut self) -> bool {
        self.single_factor()
    }

    /// Replaces the fixed DOFs (the pattern and its analysis are kept).
    pub fn set_fixed(&mut self, fixed: &[usize]) {
        self.fixed.fill(false);
        for &p in fixed {
            self.fixed[p] = true;
        }
        self.roles = self.analysis.roles(&self.fixed);
        self.factored = false;
    }

    /// Mean absolute diagonal entry of the free DOFs of `h`.
    pub fn diagonal_scale(&self, h: &SparseColMat<usize, f64>) -> f64 {
        diagonal_scale(h, &self.fixed, &self.analysis.diagonal)
    }

    /// Factorises `H + τ D` on the free DOFs (fixed ones replaced by the
    /// identity), `D = diag(|H_cc| + ε)` with `ε = 1e-8 · mean|H_cc|`.
    ///
    /// The shift is relative to each DOF's own stiffness (a shift `τ I` of
    /// the Jacobi-scaled matrix `D^{-1/2} H D^{-1/2}`): meshes with a few very
    /// small triangles have diagonal entries spread over many orders of
    /// magnitude, and a uniform `τ I` large enough to fix the stiff ones
    /// would freeze all the others.
    ///
    /// # Panics
    /// If `h` does not have the analysed pattern.
    pub fn factorize(
        &mut self,
        h: &SparseColMat<usize, f64>,
        shift: f64,
    ) -> Result<(), FactorizationError> {
        assert_eq!(h.val().len(), self.analysis.len, "h has another pattern");
        let floor = diagonal_floor(h, &self.fixed, &self.analysis.diagonal);
        self.factorize_values(h.val(), shift, floor)
    }

    /// [`Self::factorize`] of the matrix whose entries `values` holds where
    /// [`Self::gather_from`] says (the analysed pattern's values by
    /// default), with `ε` given: the diagonal block of a larger matrix is
    /// shifted by that matrix's `ε` ([`super::BlockJacobiCg::factorize`]).
    ///
    /// # Panics
    /// If `values` is too short for the gathered entries.
    pub(crate) fn factorize_values(
        &mut self,
        values: &[f64],
        shift: f64,
        floor: f64,
    ) -> Result<(), FactorizationError> {
        self.factored = false;
        self.pending = Pending::Nothing;
        self.single.clear();
        self.rounding = Rounding::Pending;
        for ((w, &k), &role) in self.work.iter_mut().zip(&self.source).zip(&self.roles) {
            *w = match role {
                Role::Free => values[k],
                Role::FreeDiagonal => {
                    let v = values[k];
                    v + shift * (v.abs() + floor)
                }
                Role::Pinned => 0.0,
                Role::PinnedDiagonal => 1.0,
            };
        }
        let analysis = &*self.analysis;
        match analysis.symbolic.factorize_numeric_llt::<f64>(
            &mut self.values,
            SparseColMatRef::new(analysis.lower.as_ref(), &self.work),
            Side::Lower,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut self.scratch),
            Default::default(),
        ) {
            Ok(_) => {
                self.factored = true;
                Ok(())
            }
            Err(DenseLltError::NonPositivePivot { index }) => {
                Err(FactorizationError::NotPositiveDefinite { index })
            }
        }
    }

    /// Solves in place with the last successful factorisation, in the
    /// precision set by [`Self::set_solve_precision`] (`f64` by default; an
    /// `f32` solve whose result is not finite is redone in `f64`).
    ///
    /// # Panics
    /// If no factorisation succeeded yet.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(
            self.factored,
            "solve_in_place needs a successful factorize first"
        );
        if self.single_factor() && self.solve_single(rhs) {
            return;
        }
        self.solve_double(rhs);
    }

    /// [`Self::solve_in_place`] with the `f64` factor whatever the solve
    /// precision (for a solve that is part of an operator, not of a
    /// preconditioner).
    ///
    /// # Panics
    /// If no factorisation succeeded yet.
    pub(crate) fn solve_in_place_double(&mut self, rhs: &mut [f64]) {
        assert!(
            self.factored,
            "solve_in_place_double needs a successful factorize first"
        );
        self.solve_double(rhs);
    }

    /// The solve with the `f64` factor.
    fn solve_double(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let perm = &self.analysis.perm;
        for (b, &p) in self.rhs_double.iter_mut().zip(perm) {
            *b = rhs[p];
        }
        LltRef::new(&self.analysis.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs_double, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
        for (&b, &p) in self.rhs_double.iter().zip(perm) {
            rhs[p] = b;
        }
    }

    /// The first half of [`Self::solve_in_place`]: the solve with `L`,
    /// kept inside `self` (`rhs` is not changed) for
    /// [`Self::solve_backward_in_place`] with the same `rhs`, which ends
    /// the solve with the same result bit for bit. The halves let a
    /// caller balance the solves of several factors over its threads.
    /// (A simplicial factor leaves its whole solve to the second half.)
    ///
    /// # Panics
    /// If no factorisation succeeded yet.
    pub(crate) fn solve_forward_in_place(&mut self, rhs: &[f64]) {
        assert!(
            self.factored,
            "solve_forward_in_place needs a successful factorize first"
        );
        // A handle of its own, so that the `f32` factor can be made below.
        let analysis = Arc::clone(&self.analysis);
        let SymbolicCholeskyRaw::Supernodal(symbolic) = analysis.symbolic.raw() else {
            self.pending = Pending::Whole;
            return;
        };
        let n = rhs.len();
        let perm = &analysis.perm;
        let scale = rhs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        self.pending = if scale != 0.0 && scale.is_finite() && self.single_factor() {
            self.rhs_single.clear();
            self.rhs_single
                .extend(perm.iter().map(|&p| (rhs[p] / scale) as f32));
            SupernodalLltRef::new(symbolic, &self.single).l_solve_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut self.rhs_single, n, 1),
                Par::Seq,
                MemStack::new(&mut self.scratch),
            );
            Pending::Single { scale }
        } else {
            for (b, &p) in self.rhs_double.iter_mut().zip(perm) {
                *b = rhs[p];
            }
            SupernodalLltRef::new(symbolic, &self.values).l_solve_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut self.rhs_double, n, 1),
                Par::Seq,
                MemStack::new(&mut self.scratch),
            );
            Pending::Double
        };
    }

    /// The second half of the solve begun by
    /// [`Self::solve_forward_in_place`] (with the same, unchanged `rhs`):
    /// the solve with `Lᵀ` and the permutation back into `rhs`. An `f32`
    /// solve whose result is not finite is redone in `f64`, as
    /// [`Self::solve_in_place`] does.
    ///
    /// # Panics
    /// If no forward half is pending.
    pub(crate) fn solve_backward_in_place(&mut self, rhs: &mut [f64]) {
        let pending = std::mem::replace(&mut self.pending, Pending::Nothing);
        let symbolic = match (pending, self.analysis.symbolic.raw()) {
            (Pending::Nothing, _) => {
                panic!("solve_backward_in_place needs solve_forward_in_place first")
            }
            (Pending::Whole, _) | (_, SymbolicCholeskyRaw::Simplicial(_)) => {
                self.solve_in_place(rhs);
                return;
            }
            (_, SymbolicCholeskyRaw::Supernodal(symbolic)) => symbolic,
        };
        let n = rhs.len();
        let perm = &self.analysis.perm;
        if let Pending::Single { scale } = pending {
            SupernodalLltRef::new(symbolic, &self.single).l_transpose_solve_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut self.rhs_single, n, 1),
                Par::Seq,
                MemStack::new(&mut self.scratch),
            );
            if self.rhs_single.iter().all(|v| v.is_finite()) {
                for (&v, &p) in self.rhs_single.iter().zip(perm) {
                    rhs[p] = f64::from(v) * scale;
                }
            } else {
                self.solve_double(rhs);
            }
            return;
        }
        SupernodalLltRef::new(symbolic, &self.values).l_transpose_solve_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs_double, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
        for (&b, &p) in self.rhs_double.iter().zip(perm) {
            rhs[p] = b;
        }
    }

    /// The solve with the `f32` factor, of `rhs / s` with `s = max|rhs|` (so
    /// that no entry of the right-hand side underflows), scaled back by `s`.
    /// Returns `false`, leaving `rhs` as it was, when the solution is not
    /// finite in `f32`.
    fn solve_single(&mut self, rhs: &mut [f64]) -> bool {
        let scale = rhs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if scale == 0.0 || !scale.is_finite() {
            return false;
        }
        let n = rhs.len();
        let perm = &self.analysis.perm;
        self.rhs_single.clear();
        self.rhs_single
            .extend(perm.iter().map(|&p| (rhs[p] / scale) as f32));
        LltRef::new(&self.analysis.symbolic, &self.single).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs_single, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
        if !self.rhs_single.iter().all(|v| v.is_finite()) {
            return false;
        }
        for (&v, &p) in self.rhs_single.iter().zip(perm) {
            rhs[p] = f64::from(v) * scale;
        }
        true
    }

    /// Whether the last successful factorisation is solved in `f32`:
    /// rounds it into `single` on the first call after the factorisation
    /// when the solves are to be in single precision and every nonzero
    /// entry is a normal `f32` (no overflow to infinity, no loss to
    /// subnormals or zero); leaves `single` empty otherwise.
    fn single_factor(&mut self) -> bool {
        if !self.factored || self.precision != SolvePrecision::Single {
            return false;
        }
        if self.rounding == Rounding::Pending {
            let representable = |v: f64| {
                v == 0.0 || (f64::from(f32::MIN_POSITIVE)..=f64::from(f32::MAX)).contains(&v.abs())
            };
            self.rounding = if self.values.iter().all(|&v| representable(v)) {
                self.single.extend(self.values.iter().map(|&v| v as f32));
                Rounding::Done
            } else {
                Rounding::OutOfRange
            };
        }
        self.rounding == Rounding::Done
    }

    /// The dimension of the analysed pattern.
    pub fn dim(&self) -> usize {
        self.fixed.len()
    }

    /// Whether DOF `p` is fixed.
    pub fn is_fixed(&self, p: usize) -> bool {
        self.fixed[p]
    }

    /// Whether faer chose a supernodal factor (whose solves split into
    /// halves, see [`Self::solve_forward_in_place`]).
    #[cfg(test)]
    pub(crate) fn is_supernodal(&self) -> bool {
        matches!(
            self.analysis.symbolic.raw(),
            SymbolicCholeskyRaw::Supernodal(_)
        )
    }
}

/// Mean absolute diagonal entry of the free DOFs of `h`.
fn diagonal_scale(h: &SparseColMat<usize, f64>, fixed: &[bool], diagonal: &[usize]) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (c, &k) in diagonal.iter().enumerate() {
        if !fixed[c] {
            s += h.val()[k].abs();
            n += 1;
        }
    }
    if n == 0 {
        1.0
    } else {
        (s / n as f64).max(f64::MIN_POSITIVE)
    }
}

/// `ε = 1e-8 · mean|H_cc|` over the free DOFs: the floor of the shift's
/// `D = diag(|H_cc| + ε)`.
pub(crate) fn diagonal_floor(
    h: &SparseColMat<usize, f64>,
    fixed: &[bool],
    diagonal: &[usize],
) -> f64 {
    1e-8 * diagonal_scale(h, fixed, diagonal)
}

/// `vec![value; len]`, or the allocation error instead of an abort.
fn filled<T: Clone>(len: usize, value: T) -> Result<Vec<T>, std::collections::TryReserveError> {
    let mut v = Vec::new();
    v.try_reserve_exact(len)?;
    v.resize(len, value);
    Ok(v)
}

/// The value index of every diagonal entry of `pattern` (rows sorted).
pub(crate) fn diagonal_positions(
    pattern: SymbolicSparseColMatRef<'_, usize>,
) -> Result<Vec<usize>, FactorizationError> {
    (0..pattern.ncols())
        .map(|c| {
            let start = pattern.col_ptr()[c];
            let rows = &pattern.row_idx()[start..pattern.col_ptr()[c + 1]];
            rows.binary_search(&c)
                .map(|k| start + k)
                .map_err(|_| FactorizationError::Solver {
                    message: format!("pattern has no diagonal entry in column {c}"),
                })
        })
        .collect()
}

/// Copies the values of `m` into `dst` (same pattern) with the rows and
/// columns flagged in `pinned` replaced by those of the identity.
pub(crate) fn pin_to_identity(
    m: &SparseColMat<usize, f64>,
    dst: &mut [f64],
    pinned: &[bool],
    diagonal: &[usize],
) {
    let (sym, src) = m.parts();
    let col_ptr = sym.col_ptr();
    let row_idx = sym.row_idx();
    dst.copy_from_slice(src);
    for c in 0..col_ptr.len() - 1 {
        let range = col_ptr[c]..col_ptr[c + 1];
        if pinned[c] {
            dst[range].fill(0.0);
        } else {
            for k in range {
                if pinned[row_idx[k]] {
                    dst[k] = 0.0;
                }
            }
        }
    }
    for (c, &k) in diagonal.iter().enumerate() {
        if pinned[c] {
            dst[k] = 1.0;
        }
    }
}

/// `y = A x` for a CSC matrix `A` (`y` overwritten).
pub fn sparse_mul_into(a: &SparseColMat<usize, f64>, x: &[f64], y: &mut [f64]) {
    let (sym, val) = a.parts();
    y.fill(0.0);
    for (c, &xc) in x.iter().enumerate().take(a.ncols()) {
        for k in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
            y[sym.row_idx()[k]] += val[k] * xc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    /// A symmetric positive definite 2D grid matrix (`side × side`
    /// points, each coupled to its four neighbours with seeded weights):
    /// AMD reorders it, unlike a band.
    fn grid(side: usize) -> SparseColMat<usize, f64> {
        let n = side * side;
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut triplets = Vec::new();
        let mut diagonal = vec![0.1; n];
        for y in 0..side {
            for x in 0..side {
                let p = y * side + x;
                for q in [
                    (x + 1 < side).then(|| p + 1),
                    (y + 1 < side).then(|| p + side),
                ]
                .into_iter()
                .flatten()
                {
                    let w = 0.5 + next();
                    triplets.push(Triplet::new(p, q, -w));
                    triplets.push(Triplet::new(q, p, -w));
                    diagonal[p] += w;
                    diagonal[q] += w;
                }
            }
        }
        triplets.extend(
            diagonal
                .iter()
                .enumerate()
                .map(|(p, &d)| Triplet::new(p, p, d)),
        );
        SparseColMat::try_new_from_triplets(n, n, &triplets).unwrap()
    }

    #[test]
    fn issue_4_the_amd_ordered_factorisation_solves_the_pinned_shifted_system() {
        let h = grid(9);
        let n = h.ncols();
        let fixed = [0, 17, 40];
        let pattern = h.symbolic().to_owned().unwrap();
        let mut chol = ShiftedCholesky::new(&pattern, &fixed).unwrap();
        let perm = &chol.analysis.perm;
        assert!(
            perm.iter().enumerate().any(|(i, &p)| i != p),
            "the ordering should move DOFs"
        );
        // The dense matrix, to check the residual of every solve.
        let mut dense = vec![vec![0.0; n]; n];
        let (sym, val) = h.parts();
        for c in 0..n {
            for k in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
                dense[sym.row_idx()[k]][c] = val[k];
            }
        }
        let floor = 1e-8
            * (0..n)
                .filter(|p| !fixed.contains(p))
                .map(|p| dense[p][p].abs())
                .sum::<f64>()
            / (n - fixed.len()) as f64;
        for precision in [SolvePrecision::Double, SolvePrecision::Single] {
            chol.set_solve_precision(precision);
            for shift in [0.0, 0.3] {
                chol.factorize(&h, shift).unwrap();
                let rhs: Vec<f64> = (0..n)
                    .map(|p| {
                        if fixed.contains(&p) {
                            0.0
                        } else {
                            (0.7 * p as f64).cos()
                        }
                    })
                    .collect();
                let mut x = rhs.clone();
                chol.solve_in_place(&mut x);
                let tolerance = match precision {
                    SolvePrecision::Double => 1e-12,
                    SolvePrecision::Single => 1e-5,
                };
                for p in 0..n {
                    if fixed.contains(&p) {
                        assert!(x[p].abs() <= tolerance, "fixed DOF {p} moved: {}", x[p]);
                        continue;
                    }
                    let hx: f64 = (0..n)
                        .filter(|q| !fixed.contains(q))
                        .map(|q| dense[p][q] * x[q])
                        .sum::<f64>()
                        + shift * (dense[p][p].abs() + floor) * x[p];
                    assert!(
                        (hx - rhs[p]).abs() <= tolerance * 4.0,
                        "{precision:?}, shift {shift}, DOF {p}: {hx} vs {}",
                        rhs[p]
                    );
                }
            }
        }
        // An indefinite matrix is reported, not factorised.
        let mut bad = h.clone();
        let diagonal = diagonal_positions(pattern.as_ref()).unwrap();
        bad.val_mut()[diagonal[30]] = -1.0;
        assert!(matches!(
            chol.factorize(&bad, 0.0),
            Err(FactorizationError::NotPositiveDefinite { .. })
        ));
    }

    #[test]
    fn issue_4_a_factor_solved_only_in_f64_is_never_rounded_to_f32() {
        let h = grid(6);
        let n = h.ncols();
        let pattern = h.symbolic().to_owned().unwrap();
        let mut chol = ShiftedCholesky::new(&pattern, &[]).unwrap();
        chol.set_solve_precision(SolvePrecision::Single);
        let rhs: Vec<f64> = (0..n).map(|p| (0.3 * p as f64).sin()).collect();
        for _ in 0..2 {
            chol.factorize(&h, 0.0).unwrap();
            // Exact solves (an eliminated block of the odd–even
            // reduction) leave the f32 copy unmade …
            let mut exact = rhs.clone();
            chol.solve_in_place_double(&mut exact);
            assert!(chol.single.is_empty());
            assert_eq!(chol.rounding, Rounding::Pending);
            // … a preconditioner's solve makes it, from this factor.
            let mut both = rhs.clone();
            chol.solve_forward_in_place(&rhs);
            chol.solve_backward_in_place(&mut both);
            assert_eq!(chol.single.len(), chol.values.len());
            assert!(chol.solves_in_single());
            let mut single = rhs.clone();
            chol.solve_in_place(&mut single);
            assert_eq!(single, both);
            let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (s, e) in single.iter().zip(&exact) {
                assert!((s - e).abs() <= 1e-5 * scale, "{s} vs {e}");
            }
        }
    }
}
