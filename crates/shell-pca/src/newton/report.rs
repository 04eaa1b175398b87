//! What a Newton solve tells its caller.

/// Why the solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The gradient norm reached the tolerance.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// No step along the Newton direction decreased `f` (the gradient was
    /// still above the tolerance).
    LineSearchFailed,
    /// `f` is flat to round-off at the current point (no decrease, or three
    /// accepted steps that changed it by round-off only), whose gradient is
    /// within 1000× the tolerance: the gradient's round-off floor.
    Stagnated,
}

/// Which matrix an iteration's step was computed with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HessianUsed {
    /// The exact Hessian (possibly shifted).
    Exact,
    /// The objective's positive semi-definite stand-in (projected Newton).
    Projected,
}

/// Where truncated CG stopped an exact Hessian's step short of the Newton
/// step (see `NewtonOptions::negative_curvature`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Truncation {
    /// CG's next iterate would have left the trust region.
    Boundary,
    /// A direction of non-positive curvature, followed to the boundary.
    NegativeCurvature,
}

/// One iteration, as passed to the progress callback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// 1-based iteration number.
    pub iteration: usize,
    /// `f` after the step.
    pub value: f64,
    /// Full gradient norm after the step.
    pub gradient_norm: f64,
    /// Accepted step size `α`.
    pub step_size: f64,
    /// Relative shift `τ` used in `H + τD` (0 if `H` was positive definite).
    pub shift: f64,
    /// The matrix of the step.
    pub hessian: HessianUsed,
    /// Backtracking steps of the line search.
    pub line_search_steps: usize,
    /// CG iterations of the step's linear solve (0 with Cholesky).
    pub linear_iterations: usize,
    /// Whether the step reused the matrix factorised in an earlier
    /// iteration (see `NewtonOptions::hessian_reuse`).
    pub reused: bool,
    /// Where the trust region stopped the step's CG, if it did.
    pub truncated: Option<Truncation>,
    /// Whether a local relaxation moved the accepted point (after the
    /// step, or at the accepted trial point before it was judged; see
    /// `NewtonOptions::local_relaxation`; `value` and `gradient_norm` are
    /// after it).
    pub relaxed: bool,
}

/// The result of [`super::minimize`].
#[derive(Debug, Clone, PartialEq)]
pub struct NewtonReport {
    /// Why it stopped.
    pub termination: Termination,
    /// Iterations performed.
    pub iterations: usize,
    /// `f` at the start.
    pub initial_value: f64,
    /// `f` at the returned point.
    pub final_value: f64,
    /// Full gradient norm at the start.
    pub initial_gradient_norm: f64,
    /// Full gradient norm (fixed DOFs included) at the returned point.
    pub final_gradient_norm: f64,
    /// The tolerance the gradient norm was compared with.
    pub tolerance: f64,
    /// Iterations that needed a shift.
    pub shifted_iterations: usize,
    /// Iterations that used the projected (convex) Hessian.
    pub projected_iterations: usize,
    /// Iterations whose exact-Hessian step truncated CG stopped on the
    /// trust region's boundary ([`Truncation`]).
    pub truncated_steps: usize,
    /// Of those, iterations that went straight to the projected Hessian
    /// without trying the exact one (see `NewtonOptions::max_exact_skip`).
    pub skipped_exact: usize,
    /// The largest shift used.
    pub max_shift: f64,
    /// Numeric factorisations performed (including failed attempts).
    pub factorizations: usize,
    /// CG iterations of the steps' solves (0 with Cholesky; attempts that
    /// met non-positive curvature are not counted).
    pub linear_iterations: usize,
    /// Iterations whose step reused an earlier iteration's factorised
    /// matrix (no assembly, no factorisation).
    pub reused_hessians: usize,
    /// Iterations whose accepted point a local relaxation moved.
    pub relaxations: usize,
    /// Per-iteration history.
    pub history: Vec<Iteration>,
}

impl NewtonReport {
    /// The report of a problem without unknowns (converged at once, value
    /// `value`).
    pub fn nothing_to_solve(value: f64) -> Self {
        Self {
            termination: Termination::Converged,
            iterations: 0,
            initial_value: value,
            final_value: value,
            initial_gradient_norm: 0.0,
            final_gradient_norm: 0.0,
            tolerance: 0.0,
            shifted_iterations: 0,
            projected_iterations: 0,
            truncated_steps: 0,
            skipped_exact: 0,
            max_shift: 0.0,
            factorizations: 0,
            linear_iterations: 0,
            reused_hessians: 0,
            relaxations: 0,
            history: Vec::new(),
        }
    }

    /// True when the solve reached the tolerance.
    pub fn converged(&self) -> bool {
        self.termination == Termination::Converged
    }

    /// True when it reached the tolerance or stopped at the round-off floor
    /// of the gradient within 1000× the tolerance ([`Termination::Stagnated`]).
    pub fn converged_to_round_off(&self) -> bool {
        matches!(
            self.termination,
            Termination::Converged | Termination::Stagnated
        )
    }
}
