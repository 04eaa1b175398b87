//! Sparse Cholesky with a diagonal shift and fixed DOFs, reusing one
//! symbolic analysis for every numeric factorisation.

use std::mem::MaybeUninit;
use std::sync::Arc;

use dyn_stack::MemStack;
use faer::linalg::cholesky::llt::factor::LltError as DenseLltError;
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholesky, factorize_symbolic_cholesky};
use faer::sparse::{SparseColMat, SymbolicSparseColMat, SymbolicSparseColMatRef};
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
pub struct ShiftedCholesky {
    /// The symbolic analysis, shared by the solvers made from this one by
    /// [`ShiftedCholesky::with_same_pattern`].
    symbolic: Arc<SymbolicCholesky<usize>>,
    work: SparseColMat<usize, f64>,
    diagonal: Vec<usize>,
    fixed: Vec<bool>,
    /// Values of `L` (valid when `factored`).
    values: Vec<f64>,
    /// Workspace of the numeric factorisation.
    scratch: Vec<MaybeUninit<u8>>,
    /// Whether `values` holds the last successful factorisation.
    factored: bool,
    precision: SolvePrecision,
    /// `values` rounded to `f32` when the last factorisation is solved in
    /// single precision, else empty.
    single: Vec<f32>,
    /// The right-hand side of a single-precision solve.
    rhs_single: Vec<f32>,
}

impl ShiftedCholesky {
    /// Symbolic analysis of `pattern` (which must contain its diagonal).
    pub fn new(
        pattern: &SymbolicSparseColMat<usize>,
        fixed: &[usize],
    ) -> Result<Self, FactorizationError> {
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|e| FactorizationError::Solver {
            message: format!("{e:?}"),
        })?;
        Self::with_analysis(Arc::new(symbolic), pattern.as_ref(), fixed)
    }

    /// A solver for other matrices of this one's pattern, with the DOFs in
    /// `fixed` fixed, sharing its symbolic analysis (no AMD ordering,
    /// elimination tree or supernodes computed again: ≈ 0.07–0.08 s for a
    /// 20 670-DOF FAUST Hessian on a slow machine). Its factorisations and
    /// solves are independent of `self`'s.
    pub fn with_same_pattern(&self, fixed: &[usize]) -> Result<Self, FactorizationError> {
        Self::with_analysis(Arc::clone(&self.symbolic), self.work.symbolic(), fixed)
    }

    /// Whether `self` and `other` share one symbolic analysis.
    pub fn shares_analysis_with(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.symbolic, &other.symbolic)
    }

    /// The solver of `pattern`, whose analysis `symbolic` is.
    fn with_analysis(
        symbolic: Arc<SymbolicCholesky<usize>>,
        pattern: SymbolicSparseColMatRef<'_, usize>,
        fixed: &[usize],
    ) -> Result<Self, FactorizationError> {
        let n = pattern.ncols();
        let solver_error = |e: &dyn std::fmt::Debug| FactorizationError::Solver {
            message: format!("{e:?}"),
        };
        let diagonal = diagonal_positions(pattern)?;
        let mut mask = vec![false; n];
        for &p in fixed {
            mask[p] = true;
        }
        let scratch_bytes = symbolic
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
            .or(symbolic.solve_in_place_scratch::<f32>(1, Par::Seq))
            .unaligned_bytes_required();
        let values = filled(symbolic.len_val(), 0.0).map_err(|e| solver_error(&e))?;
        let scratch = filled(scratch_bytes, MaybeUninit::uninit()).map_err(|e| solver_error(&e))?;
        Ok(Self {
            symbolic,
            work: SparseColMat::new(
                pattern.to_owned().map_err(|e| solver_error(&e))?,
                vec![0.0; pattern.row_idx().len()],
            ),
            diagonal,
            fixed: mask,
            values,
            scratch,
            factored: false,
            precision: SolvePrecision::Double,
            single: Vec::new(),
            rhs_single: Vec::new(),
        })
    }

    /// Sets the precision of the solves after the next factorisation.
    pub fn set_solve_precision(&mut self, precision: SolvePrecision) {
        self.precision = precision;
        self.factored = false;
    }

    /// Whether the last successful factorisation is solved in `f32`: asked
    /// for by [`SolvePrecision::Single`], and every nonzero entry of the
    /// factor within the normal `f32` range (else it is solved in `f64`).
    pub fn solves_in_single(&self) -> bool {
        self.factored && !self.single.is_empty()
    }

    /// Replaces the fixed DOFs (the pattern and its analysis are kept).
    pub fn set_fixed(&mut self, fixed: &[usize]) {
        self.fixed.fill(false);
        for &p in fixed {
            self.fixed[p] = true;
        }
        self.factored = false;
    }

    /// Mean absolute diagonal entry of the free DOFs of `h`.
    pub fn diagonal_scale(&self, h: &SparseColMat<usize, f64>) -> f64 {
        diagonal_scale(h, &self.fixed, &self.diagonal)
    }

    /// Factorises `H + τ D` on the free DOFs (fixed ones replaced by the
    /// identity), `D = diag(|H_cc| + ε)` with `ε = 1e-8 · mean|H_cc|`.
    ///
    /// The shift is relative to each DOF's own stiffness (a shift `τ I` of
    /// the Jacobi-scaled matrix `D^{-1/2} H D^{-1/2}`): meshes with a few very
    /// small triangles have diagonal entries spread over many orders of
    /// magnitude, and a uniform `τ I` large enough to fix the stiff ones
    /// would freeze all the others.
    pub fn factorize(
        &mut self,
        h: &SparseColMat<usize, f64>,
        shift: f64,
    ) -> Result<(), FactorizationError> {
        let floor = diagonal_floor(h, &self.fixed, &self.diagonal);
        self.factorize_with_floor(h, shift, floor)
    }

    /// [`Self::factorize`] with `ε` given: the diagonal block of a larger
    /// matrix is shifted by that matrix's `ε`
    /// ([`super::BlockJacobiCg::factorize`]).
    pub(crate) fn factorize_with_floor(
        &mut self,
        h: &SparseColMat<usize, f64>,
        shift: f64,
        floor: f64,
    ) -> Result<(), FactorizationError> {
        self.factored = false;
        self.single.clear();
        shift_and_pin(
            h,
            self.work.val_mut(),
            &self.fixed,
            &self.diagonal,
            shift,
            floor,
        );
        match self.symbolic.factorize_numeric_llt::<f64>(
            &mut self.values,
            self.work.as_ref(),
            Side::Lower,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut self.scratch),
            Default::default(),
        ) {
            Ok(_) => {
                self.factored = true;
                self.round_factor();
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
        if !self.single.is_empty() && self.solve_single(rhs) {
            return;
        }
        let n = rhs.len();
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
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
        self.rhs_single.clear();
        self.rhs_single
            .extend(rhs.iter().map(|&v| (v / scale) as f32));
        LltRef::new(&self.symbolic, &self.single).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs_single, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
        if !self.rhs_single.iter().all(|v| v.is_finite()) {
            return false;
        }
        for (r, &v) in rhs.iter_mut().zip(&self.rhs_single) {
            *r = f64::from(v) * scale;
        }
        true
    }

    /// Fills `single` with the factor rounded to `f32` when the solves are
    /// to be in single precision and every nonzero entry is a normal `f32`
    /// (no overflow to infinity, no loss to subnormals or zero); leaves it
    /// empty otherwise.
    fn round_factor(&mut self) {
        let representable = |v: f64| {
            v == 0.0 || (f64::from(f32::MIN_POSITIVE)..=f64::from(f32::MAX)).contains(&v.abs())
        };
        if self.precision == SolvePrecision::Single && self.values.iter().all(|&v| representable(v))
        {
            self.single.extend(self.values.iter().map(|&v| v as f32));
        }
    }

    /// Whether DOF `p` is fixed.
    pub fn is_fixed(&self, p: usize) -> bool {
        self.fixed[p]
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

/// Writes the values of `H + τD` into `dst` (the pattern of `h`), with the
/// rows and columns of the `fixed` DOFs replaced by those of the identity;
/// `D = diag(|H_cc| + floor)` ([`diagonal_floor`]).
fn shift_and_pin(
    h: &SparseColMat<usize, f64>,
    dst: &mut [f64],
    fixed: &[bool],
    diagonal: &[usize],
    shift: f64,
    floor: f64,
) {
    let src = h.val();
    pin_to_identity(h, dst, fixed, diagonal);
    for (c, &k) in diagonal.iter().enumerate() {
        if !fixed[c] {
            dst[k] += shift * (src[k].abs() + floor);
        }
    }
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
