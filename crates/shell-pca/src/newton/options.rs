//! Settings of a Newton solve.

use super::linear::SolvePrecision;
use super::pcg::BlockElimination;

/// Tolerances and constants of [`super::minimize`].
///
/// The solve stops when the full gradient norm is at most
/// `max(relative_tolerance · |∇f(x₀)|, absolute_tolerance)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Stop when `|∇f| ≤ relative_tolerance · |∇f(x₀)|` …
    pub relative_tolerance: f64,
    /// … or when `|∇f| ≤ absolute_tolerance` (units of the gradient).
    pub absolute_tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Armijo constant `c₁` in `f(x + αd) ≤ f(x) + c₁ α ∇fᵀd`.
    pub armijo: f64,
    /// Backtracking factor for the step size (`0 < ρ < 1`).
    pub backtracking: f64,
    /// Smallest step size tried before the line search gives up.
    pub min_step: f64,
    /// Relative resolution of the objective's value (dimensionless): where
    /// a step's predicted decrease `−∇fᵀd` is at most
    /// `value_resolution · |f|`, the value's round-off can no longer tell a
    /// good step from a bad one, and the first step sizes `1, ρ, ρ², ρ³`
    /// are judged by whether they lower `|∇f|` instead of by the Armijo
    /// test (which round-off may pass or fail either way); a local
    /// relaxation that lowers `f` by no more than that is kept only if it
    /// does not raise `|∇f|`. An energy summed over 10⁵ elements,
    /// each a small difference of `O(1)` terms (a near-isometric membrane
    /// term), is resolved only to about `1e-13 · |f|`, well above
    /// `f64::EPSILON · |f|`. Measured on FAUST `tr_reg_003 → tr_reg_025`
    /// (`K = 8`, repaired; one face left at 5 % of its area, its stiffness
    /// ≈ 1e9 times the rest), an exact step left `|∇E| = 3.4e-3` whose
    /// next steps predicted decreases of `3.9e-14 · |E|`: with `64 ε` as
    /// the limit every later line search backtracked to `α ≈ 1e-9` on the
    /// value's noise and the solve failed; with `1e-12` the next full step
    /// brought `|∇E|` to `4.8e-6`.
    pub value_resolution: f64,
    /// First (relative) shift `τ` of `H + τD` tried when the Hessian is not
    /// positive definite (`D` = absolute diagonal of `H`).
    pub initial_shift: f64,
    /// Factor by which a failing shift grows (and a succeeding one shrinks
    /// at the next iteration).
    pub shift_factor: f64,
    /// Longest run of iterations that go straight to the objective's
    /// [`super::Objective::convex_hessian`] without first trying to factorise
    /// the exact Hessian. After the `k`-th failed exact factorisation in a
    /// row, the next `min(2^(k−1) − 1, max_exact_skip)` iterations skip the
    /// attempt (0 = try the exact Hessian every iteration). Far from a
    /// minimum the exact Hessian stays indefinite for many iterations, and
    /// each failed attempt costs an assembly and a partial factorisation.
    pub max_exact_skip: usize,
    /// What the first iteration tries first.
    pub first_step: FirstStep,
    /// What the iteration after an exact-Hessian step that the line search
    /// damped (`α < 1`) tries first.
    pub after_damped_step: AfterDampedStep,
    /// How each Newton system is solved.
    pub linear_solver: LinearSolver,
    /// What CG on an indefinite exact Hessian does (CG solvers only:
    /// Cholesky reports any indefinite matrix).
    pub negative_curvature: NegativeCurvature,
    /// When a step may reuse the last factorised matrix instead of
    /// assembling and factorising a new one.
    pub hessian_reuse: HessianReuse,
    /// What the iteration does whose last step's rate of convergence says
    /// one fresh Newton step reaches the tolerance.
    pub finishing_step: FinishingStep,
    /// Whether an accepted step is followed by a local solve over the few
    /// vertices that carry most of the gradient
    /// ([`super::Objective::relax`]).
    pub local_relaxation: LocalRelaxation,
}

/// What an exact Hessian's CG solve ([`LinearSolver::BlockJacobiCg`])
/// does where the Hessian is indefinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NegativeCurvature {
    /// Non-positive curvature ends the attempt: the iteration takes the
    /// objective's [`super::Objective::convex_hessian`] (or a shift),
    /// as a failed factorisation does.
    ConvexStandIn,
    /// Truncated CG (Steihaug–Toint) in a trust region `|d| ≤ Δ`: a
    /// direction of non-positive curvature is followed to the boundary,
    /// an iterate that would leave the region stops on it, and `Δ` (at
    /// first unbounded) follows how well the quadratic model predicted
    /// each step's decrease (see `newton::trust`). Where a diagonal block
    /// is not positive definite, CG on the exact Hessian is preconditioned
    /// by the blocks of `H + τD` (`τ` from [`NewtonOptions::initial_shift`],
    /// growing by [`NewtonOptions::shift_factor`], up to 1;
    /// [`super::BlockJacobiCg::factorize_shifted_blocks`]), and only
    /// beyond that the stand-in takes the iteration. Measured on the FAUST
    /// `K = 8` geodesic `tr_reg_024 → tr_reg_063`, whose path Hessian
    /// stays indefinite for dozens of iterations with positive definite
    /// blocks: 52 → 34 iterations, 36 → 18 s (see the README's
    /// Performance notes).
    TrustRegion,
}

/// The Hessian the first iteration tries first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FirstStep {
    /// The exact Hessian, as every later iteration unless told otherwise.
    TryExact,
    /// The objective's [`super::Objective::convex_hessian`], without the
    /// exact attempt (counted in [`super::NewtonReport::skipped_exact`]; an
    /// objective without a stand-in tries the exact Hessian), and counted
    /// as a failed exact attempt for [`NewtonOptions::max_exact_skip`], so
    /// that where the exact Hessian is indeed indefinite the solve is the
    /// one with the attempt, less its assembly and factorisation. For a
    /// start known to be where the exact Hessian is indefinite, such as a
    /// finer level of a solve whose coarsest level's first exact Hessian
    /// was (see [`crate::geodesic::FinerLevelStart`]).
    ConvexStandIn,
}

/// The Hessian tried first after a step with a freshly factorised exact
/// Hessian that the line search had to damp (`α < 1`: its quadratic model
/// overshot, so the iterate is still far from the minimum).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AfterDampedStep {
    /// The exact Hessian, as after any other step.
    TryExact,
    /// The objective's [`super::Objective::convex_hessian`] for one
    /// iteration, without the exact attempt (counted in
    /// [`super::NewtonReport::skipped_exact`]; an objective without a
    /// stand-in tries the exact Hessian). A failed exact attempt costs an
    /// assembly and a partial factorisation (block-Jacobi CG: the blocks up
    /// to the first non-positive pivot, or CG up to negative curvature)
    /// before the stand-in's own. On the FAUST `K = 8` geodesic
    /// (`tr_reg_000 → tr_reg_003`, repaired) three of the five damped exact
    /// steps were followed by an indefinite exact Hessian, and such a
    /// failed-then-projected iteration took 1.4–1.8 times as long as an
    /// exact one.
    ConvexStandIn,
}

/// Which points of a Newton iteration [`LocalRelaxation`] relaxes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RelaxationPoint {
    /// The point the line search accepted, after it was accepted: Armijo
    /// and the trust region judge the step as the global model made it.
    AcceptedStep,
    /// Every trial point of the line search, before it is judged: Armijo
    /// and the trust region's agreement `ρ` see the step with its stiff
    /// vertices minimised out (a nonlinear elimination of the few DOFs
    /// where the quadratic model fails), at the cost of a gradient per
    /// trial point (the accepted one's is needed anyway).
    ///
    /// Why: on the FAUST `K = 8` geodesic `tr_reg_024 → tr_reg_063`, after
    /// a trust-region step, 66–100 % (median 97 %) of the error
    /// `|∇f(x + d) − ∇f(x) − H d|²` of the model's gradient sat on the 10
    /// vertices that carried it most (of 48 230), which carried at most
    /// 0.1 % of `|d|²`; those few vertices decided the step's `ρ`, and the
    /// trust region's radius stayed near 1 (a root mean square of 5 mm a
    /// vertex). Relaxing the trial points took the eight FAUST pairs of
    /// the README's Performance table from 70.1 to 67.3 s in all
    /// (alternated with the accepted-step relaxation), every path energy
    /// the same.
    EveryTrialPoint,
}

/// Local relaxation of stiff vertices: after a step (or at every trial
/// point of its line search, [`LocalRelaxation::at`]), where at
/// most `max_vertices` vertices carry at least `share` of `|∇f|²`, the
/// objective minimises itself over those vertices alone (all their copies,
/// e.g. in every interior shape of a path), the rest held fixed, by a dense
/// Newton iteration on the elements around them
/// ([`super::relax_dofs`]).
///
/// Why: a near-degenerate triangle (a sliver of a tenth to a hundredth of
/// its neighbours' area) makes the energy of its few vertices far stiffer and
/// more nonlinear than the rest, and a global Newton step that is good
/// everywhere else overshoots there. Measured on FAUST `tr_reg_000 →
/// tr_reg_003` (repaired, whose umbrella smoothing leaves face 1558 a
/// sliver): after such a step, vertices 1403 and 1404 carried over 90 % of
/// `|∇E|²`, and the path's Newton solves alternated exact steps that
/// raised `|∇E|` up to 60-fold with projected steps that brought it back.
/// The local solve costs a few milliseconds; the global convergence test
/// is unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalRelaxation {
    /// Most vertices relaxed together (0: never relax).
    pub max_vertices: usize,
    /// Relax only when that many vertices (fewer if they suffice) carry
    /// at least this fraction of `|∇f|²` (`0 < share ≤ 1`).
    pub share: f64,
    /// The local Newton iteration stops when the gradient on the relaxed
    /// DOFs has dropped by this factor …
    pub relative_tolerance: f64,
    /// … or after this many iterations.
    pub max_iterations: usize,
    /// Which points are relaxed.
    pub at: RelaxationPoint,
}

impl LocalRelaxation {
    /// No local relaxation.
    pub const NEVER: Self = Self {
        max_vertices: 0,
        share: 1.0,
        relative_tolerance: 1e-3,
        max_iterations: 0,
        at: RelaxationPoint::AcceptedStep,
    };

    /// At most 16 vertices holding at least 80 % of `|∇f|²`, solved to a
    /// relative 1e-3 in at most 10 iterations.
    pub const STIFF_VERTICES: Self = Self {
        max_vertices: 16,
        share: 0.8,
        relative_tolerance: 1e-3,
        max_iterations: 10,
        at: RelaxationPoint::AcceptedStep,
    };

    /// Whether relaxation is on.
    pub fn enabled(&self) -> bool {
        self.max_vertices > 0 && self.max_iterations > 0
    }
}

/// What an iteration does where quadratic convergence predicts that one
/// fresh Newton step ends the solve: where the last step was a full exact
/// step (`α = 1`) that took `|∇f|` from `g₋` to `g` with `g³ ≤ tol · g₋²`
/// (quadratic convergence, `|∇f|` multiplied by `g / g₋²` times itself at
/// each step, would take the next step to `g³ / g₋²`, at most the
/// tolerance).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FinishingStep {
    /// Like any other iteration: the last matrix again if the last step
    /// earned a reuse ([`HessianReuse`]), CG to the usual forcing term.
    #[default]
    AsUsual,
    /// A fresh exact Hessian, never a reused one (a reused matrix converges
    /// only linearly, and most often left the gradient above the tolerance
    /// for one more iteration), and CG (if used) solved to half the
    /// gradient reduction that ends the solve (`tol / (2 |∇f|)`, where the
    /// usual forcing term `√(|∇f| / |∇f₀|)` can be looser than that).
    /// Measured on the FAUST `K = 8` geodesics of thirteen pairs (the last
    /// level in `K`): the same path energies, 221 → 213 `K = 8` iterations
    /// and 1072 → 1007 CG iterations (`tr_reg_000 → tr_reg_095` 11 → 8,
    /// `tr_reg_063 → tr_reg_095` 30 → 29 with 202 → 181 CG iterations), and
    /// no pair took more of either.
    FreshExact,
}

/// Lazy Newton (Shamanskii): after a step that went well, the next step
/// solves with the exact Hessian already factorised (`d = −H_old⁻¹ ∇f`,
/// still a descent direction since `H_old` was positive definite; the line
/// search and the stopping test are unchanged, so only the speed depends on
/// it). Such a step costs a gradient and the triangular solves (or CG
/// products) instead of an assembly and a factorisation. The convex
/// stand-in is never reused (that would postpone the next attempt at the
/// exact Hessian), and a reused step the line search rejects is retried
/// with a fresh matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HessianReuse {
    /// Most consecutive steps with a reused matrix (0: never reuse).
    pub max_consecutive: usize,
    /// A step earns the next one a reuse when it was a full step (`α = 1`)
    /// with the exact Hessian and cut the gradient norm by this factor at
    /// least (`0 < c < 1`), or (in a trust region,
    /// [`NegativeCurvature::TrustRegion`]) ended on the region's boundary
    /// with the quadratic model predicting its decrease well (`ρ > 3/4`):
    /// such steps seldom cut the gradient, and the matrix that predicted
    /// them is good for the next. (FAUST `K = 8`, `tr_reg_003 →
    /// tr_reg_025`: 12.0 s to the lower minimum 0.41253 with the reuse,
    /// 10.6 s to 0.42067 without; `tr_reg_024 → tr_reg_063` 17.5 against
    /// 18.4 s.)
    pub contraction: f64,
}

impl HessianReuse {
    /// A fresh matrix every iteration.
    pub const NEVER: Self = Self {
        max_consecutive: 0,
        contraction: 0.0,
    };

    /// At most one reused step after each full exact step that halved the
    /// gradient norm: a fresh Hessian every other iteration of the final,
    /// fast phase. Measured on `K = 8` geodesics (block-Jacobi CG, where an
    /// assembly and the block factorisations are ≈ 0.57 s of a ≈ 1 s
    /// iteration): FAUST `tr_reg_000 → tr_reg_003` 32.5 → 31.9 s (with the
    /// repair's creases smoothed and midpoint-started averages 20.0 →
    /// 17.1 s), `→ tr_reg_012` 48.3 s either way, finger0 → finger1 2.59 →
    /// 2.08 s, the same path energies. (Reusing the convex stand-in too:
    /// 25.6 s on `tr_reg_003` but 60.9 s on `tr_reg_012`; a contraction of
    /// 0.9 reached another, higher minimum of `tr_reg_003`.)
    pub const AFTER_FAST_STEPS: Self = Self {
        max_consecutive: 1,
        contraction: 0.5,
    };
}

/// The linear solver of the Newton systems `(H + τD) d = −∇f`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinearSolver {
    /// Sparse Cholesky of the whole matrix (one symbolic analysis, a
    /// numeric factorisation per iteration).
    Cholesky,
    /// Inexact Newton: conjugate gradients preconditioned by the Cholesky
    /// factors of the objective's diagonal blocks
    /// ([`super::Objective::diagonal_blocks`]; [`super::BlockJacobiCg`]),
    /// on the whole system or, by default, on the odd blocks with the even
    /// ones eliminated ([`BlockElimination`]), stopped at the relative
    /// residual
    /// `η = min(max_forcing, max(√(|∇f| / |∇f(x₀)|), tolerance / (2 |∇f|)))`
    /// (superlinear convergence as `|∇f| → 0`, but no system solved far
    /// beyond what the stopping test needs; a finishing step,
    /// [`FinishingStep::FreshExact`], to `min(max_forcing, tolerance /
    /// (2 |∇f|))`) or after `max_iterations` products (doubled, up to 16
    /// times, after two solves in a row stopped there). An objective of
    /// one block is solved by [`LinearSolver::Cholesky`].
    BlockJacobiCg {
        /// The largest relative residual `η` accepted (`0 < η < 1`).
        max_forcing: f64,
        /// CG iterations per Newton step at most (until two solves in a
        /// row stop there).
        max_iterations: usize,
        /// The precision of the preconditioner's triangular solves.
        preconditioner: SolvePrecision,
        /// Whether every other block is eliminated exactly before CG.
        elimination: BlockElimination,
    },
}

impl LinearSolver {
    /// [`LinearSolver::BlockJacobiCg`] with `max_forcing = 0.1`, at most
    /// 50 CG iterations per step, the preconditioner solved in `f32`
    /// ([`SolvePrecision::Single`]) and the even blocks eliminated
    /// ([`BlockElimination::AlternateBlocks`]).
    ///
    /// Why 50 (issue 4; 500 before session 34): CG stopped at its
    /// iteration limit still gives a descent direction, and a system that
    /// needs more than a few dozen iterations to reach `η` is nearly
    /// singular along directions where the quadratic model is least to be
    /// trusted. On FAUST `K = 8`, `tr_reg_063 → tr_reg_095`, one
    /// trust-region step took 163 CG iterations (about 3 s) and was then
    /// backtracked to `α = 1/4`; with 50 at most the geodesic took 29
    /// instead of 38 `K = 8` iterations to the same path, 20.8 → 18.5 s
    /// (40 and 60: 18.6 and 18.3 s). No step of twelve other FAUST pairs
    /// took more than 40, so their solves are unchanged bit for bit.
    pub const BLOCK_JACOBI_CG: Self = Self::BlockJacobiCg {
        max_forcing: 0.1,
        max_iterations: 50,
        preconditioner: SolvePrecision::Single,
        elimination: BlockElimination::AlternateBlocks,
    };

    /// This solver with its preconditioner applied in `precision`, its
    /// other settings kept ([`LinearSolver::Cholesky`], which has no
    /// preconditioner, is returned as it is).
    pub const fn with_preconditioner(self, precision: SolvePrecision) -> Self {
        match self {
            Self::BlockJacobiCg {
                max_forcing,
                max_iterations,
                elimination,
                ..
            } => Self::BlockJacobiCg {
                max_forcing,
                max_iterations,
                preconditioner: precision,
                elimination,
            },
            Self::Cholesky => Self::Cholesky,
        }
    }

    /// This solver with its blocks eliminated as `elimination` says, its
    /// other settings kept ([`LinearSolver::Cholesky`] is returned as it
    /// is).
    pub const fn with_elimination(self, elimination: BlockElimination) -> Self {
        match self {
            Self::BlockJacobiCg {
                max_forcing,
                max_iterations,
                preconditioner,
                ..
            } => Self::BlockJacobiCg {
                max_forcing,
                max_iterations,
                preconditioner,
                elimination,
            },
            Self::Cholesky => Self::Cholesky,
        }
    }
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-8,
            absolute_tolerance: 1e-10,
            max_iterations: 100,
            armijo: 1e-4,
            backtracking: 0.5,
            min_step: 1e-10,
            value_resolution: 1e-12,
            initial_shift: 1e-4,
            shift_factor: 10.0,
            max_exact_skip: 2,
            first_step: FirstStep::TryExact,
            after_damped_step: AfterDampedStep::TryExact,
            linear_solver: LinearSolver::Cholesky,
            negative_curvature: NegativeCurvature::TrustRegion,
            hessian_reuse: HessianReuse::NEVER,
            finishing_step: FinishingStep::AsUsual,
            local_relaxation: LocalRelaxation::NEVER,
        }
    }
}
