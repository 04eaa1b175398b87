//! A sparse Newton solver for `min_x f(x)` with a Hessian of fixed sparsity.
//!
//! - [`Objective`]: what to minimise (value, gradient, Hessian into a fixed
//!   pattern, optionally a convex stand-in for indefinite regions).
//! - [`NewtonOptions`]: tolerances, iteration limit, line-search and shift
//!   constants.
//! - [`minimize`]: the loop — symbolic Cholesky analysis once per pattern
//!   (AMD ordering), a numeric factorisation each iteration; an indefinite
//!   Hessian is replaced by the objective's projected (PSD) Hessian when it
//!   has one, and otherwise shifted `H + τD` (`D` its absolute diagonal; τ grown until the factorisation succeeds,
//!   shrunk again on later iterations); Armijo backtracking that rejects a
//!   NaN or `+∞` trial value; DOFs listed as fixed stay where they are.
//! - [`NewtonReport`]: iterations, final value and gradient norm, shifts, and
//!   why it stopped. The solver never prints: progress goes to a callback.
//! - [`LinearSolver`]: each Newton system by sparse Cholesky (default), or
//!   by [`BlockJacobiCg`] — conjugate gradients preconditioned by the
//!   Cholesky factors of the objective's diagonal blocks
//!   ([`Objective::diagonal_blocks`]; one per interior shape of a path),
//!   by default on the odd blocks with the even ones eliminated exactly
//!   ([`BlockElimination`]), stopped at a relative residual that tightens
//!   with the gradient
//!   (inexact Newton); where the exact Hessian is indefinite, truncated
//!   CG in a trust region ([`NegativeCurvature::TrustRegion`], the
//!   default) or the convex stand-in.
//! - Linear algebra shared with the shooting solver: [`ShiftedCholesky`]
//!   (fixed DOFs as identity rows, Jacobi-scaled shift), [`PinnedLu`]
//!   (non-symmetric, pinned rows and columns), [`gmres`] (restarted,
//!   right-preconditioned) and [`Anderson`] (acceleration of a
//!   preconditioned fixed-point iteration, which needs no Jacobian).
//! - [`LocalRelaxation`]: after an accepted step, a dense Newton solve over
//!   the few vertices that carry most of the gradient
//!   ([`Objective::relax`], [`stiff_vertices`], [`relax_dofs`]), for
//!   meshes whose slivers make a few vertices far stiffer than the rest.

mod anderson;
mod gmres;
mod linear;
mod lu;
mod objective;
mod options;
mod pcg;
mod relax;
mod report;
mod solve;
mod trust;

pub use anderson::Anderson;
pub use gmres::{GmresReport, gmres};
pub use linear::{FactorizationError, ShiftedCholesky, SolvePrecision, sparse_mul_into};
pub(crate) use linear::{diagonal_positions, pin_to_identity};
pub use lu::PinnedLu;
pub use objective::{Objective, Relaxed};
pub use options::{
    AfterDampedStep, FinishingStep, FirstStep, HessianReuse, LinearSolver, LocalRelaxation,
    NegativeCurvature, NewtonOptions, RelaxationPoint,
};
pub use pcg::{BlockElimination, BlockJacobiCg, BlockShifts, CgEnd, CgReport};
pub use relax::{relax_dofs, stiff_vertices};
pub use report::{HessianUsed, Iteration, NewtonReport, Termination, Truncation};
pub use solve::{NewtonError, NewtonWorkspace, minimize, minimize_in};

#[cfg(test)]
mod tests;
