//! The function a Newton solve minimises.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::options::LocalRelaxation;

/// A twice differentiable function of `x ∈ R^dim` whose Hessian always has
/// the same sparsity pattern.
pub trait Objective {
    /// Error of an evaluation (e.g. an invalid configuration).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of unknowns.
    fn dim(&self) -> usize;

    /// The fixed Hessian pattern (full storage, both triangles).
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize>;

    /// `f(x)`; `+∞` (not an error) where `x` is outside the domain.
    fn value(&self, x: &[f64]) -> Result<f64, Self::Error>;

    /// `∇f(x)` into `out` (overwritten).
    fn gradient(&self, x: &[f64], out: &mut [f64]) -> Result<(), Self::Error>;

    /// `∇²f(x)` into `out`, which has [`Self::hessian_pattern`].
    fn hessian(&self, x: &[f64], out: &mut SparseColMat<usize, f64>) -> Result<(), Self::Error>;

    /// Number of equal diagonal blocks the unknowns split into (`x` is the
    /// blocks stacked, and a block-Jacobi preconditioner factorises the
    /// Hessian's diagonal blocks separately,
    /// [`super::LinearSolver::BlockJacobiCg`]); must divide
    /// [`Self::dim`]. The default is one block.
    fn diagonal_blocks(&self) -> usize {
        1
    }

    /// A positive semi-definite stand-in for `∇²f(x)` (e.g. the sum of
    /// per-element Hessians projected onto the PSD cone), used instead of
    /// ever larger shifts where `∇²f(x)` is indefinite. Returns `false`
    /// (the default) if the objective has none.
    fn convex_hessian(
        &self,
        _x: &[f64],
        _out: &mut SparseColMat<usize, f64>,
    ) -> Result<bool, Self::Error> {
        Ok(false)
    }

    /// Local relaxation after an accepted step at `x` with gradient
    /// `gradient` ([`LocalRelaxation`]): if a few vertices carry most of the
    /// gradient, minimise over their DOFs alone (never over those in
    /// `fixed`) and update `x`. [`Relaxed`] says whether `x` changed and
    /// whether `gradient` was brought up to date with it. It must never
    /// raise `f` (the solver checks, and undoes a relaxation that did,
    /// restoring `x` and `gradient`). The default does nothing.
    fn relax(
        &self,
        _x: &mut [f64],
        _gradient: &mut [f64],
        _fixed: &[usize],
        _options: &LocalRelaxation,
    ) -> Result<Relaxed, Self::Error> {
        Ok(Relaxed::Unchanged)
    }
}

/// What [`Objective::relax`] did to `x` and its gradient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Relaxed {
    /// Nothing moved; `gradient` is untouched.
    Unchanged,
    /// `x` moved; `gradient` is untouched, and the solver evaluates `f` and
    /// `∇f` at the new `x`.
    Moved,
    /// `x` moved, `f` changed by `value_change`, and `gradient` now holds
    /// `∇f` at the new `x`: what a relaxation of a few vertices computes
    /// from the few elements it moved, instead of the solver evaluating the
    /// whole objective again (FAUST `K = 8`: ≈ 25 of a relaxation's ≈ 30 ms).
    Updated {
        /// `f(new x) − f(old x)`.
        value_change: f64,
    },
}
