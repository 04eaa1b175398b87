//! The Newton loop.

use thiserror::Error;

use super::linear::{FactorizationError, ShiftedCholesky};
use super::objective::{Objective, Relaxed};
use super::options::{
    AfterDampedStep, FinishingStep, FirstStep, LinearSolver, NegativeCurvature, NewtonOptions,
    RelaxationPoint,
};
use super::pcg::{BlockJacobiCg, BlockShifts, CgEnd};
use super::report::{HessianUsed, Iteration, NewtonReport, Termination, Truncation};
use super::trust::{StepOutcome, TrustRegion};

/// Why a Newton solve could not run to a [`Termination`].
#[derive(Debug, Error)]
pub enum NewtonError<E: std::error::Error + 'static> {
    /// The objective failed to evaluate.
    #[error("objective: {0}")]
    Objective(#[source] E),
    /// The start point has a non-finite value.
    #[error("the start point has objective value {0} (must be finite)")]
    InfeasibleStart(f64),
    /// `x` or a fixed DOF index does not fit the objective.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// The sparse factorisation failed for a reason other than
    /// indefiniteness, or no shift made the matrix positive definite.
    #[error("factorisation: {0}")]
    Factorization(#[source] FactorizationError),
}

/// Step sizes `1, ρ, ρ², …` judged by the gradient norm alone where a
/// step's predicted decrease is below the value's round-off
/// ([`NewtonOptions::value_resolution`]); after them Armijo judges again,
/// or, at the gradient's round-off floor (`|∇f| ≤ 1000 · tolerance`), the
/// line search gives up (`Termination::Stagnated`).
const UNRESOLVED_TRIALS: usize = 4;

/// The largest relative shift `τ` of the diagonal blocks that precondition
/// truncated CG on an exact Hessian with indefinite blocks; beyond it the
/// iteration takes the convex stand-in.
///
/// Why 1 (issue 4; 1e-2 before session 35): the shift changes only the
/// preconditioner, CG still works on the exact Hessian in the trust
/// region, so a poorer preconditioner costs CG iterations where the
/// stand-in costs the curvature that moves the shapes together (and an
/// assembly of its own). On FAUST `K = 8` blocks needing `τ = 0.1` or `1`
/// came up in three of thirteen pairs; with them preconditioned instead
/// of stood in for, `tr_reg_025 → tr_reg_095` took 27 → 20 `K = 8`
/// iterations (CG 112 → 83) and `tr_reg_063 → tr_reg_095` 264 → 202 CG
/// iterations, the same path energies; `tr_reg_024 → tr_reg_063` went to
/// another minimum, 0.08 % higher, in as many iterations. No block needed
/// more than 1.
const MAX_BLOCK_SHIFT: f64 = 1.0;

/// Iterations in a row whose CG stopped at its iteration limit after which
/// the limit doubles (for the rest of the solve) …
const LIMIT_RUN: usize = 2;
/// … up to this many times the configured limit.
///
/// Why (issue 4): a system that needs more CG iterations than the limit
/// once is an outlier (FAUST `tr_reg_063 → tr_reg_095`: one step of 163,
/// see `LinearSolver::BLOCK_JACOBI_CG`), but one that needs more at every
/// iteration makes every Newton step a truncated, poor one. On FAUST
/// `tr_reg_003 → tr_reg_025` with `--defects repair` (a face of
/// `tr_reg_025` the repair left collapsed, 4.8e-2 of its usual area, whose
/// two vertices carry most of the gradient) the `K = 8` level took 93
/// iterations (2969 CG iterations, 123 s), and with the finishing step
/// ([`FinishingStep::FreshExact`]) 115, CG stopping at 50 in 76 of them,
/// until the solve stagnated at 114× the tolerance (157 s). With the
/// limit widening: 34 iterations (2357 CG iterations, 87–88 s), the same
/// path energy. None of the thirteen unrepaired pairs measured has two
/// solves in a row at the limit: they keep every iteration count.
const MAX_LIMIT_WIDENING: usize = 16;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The Newton system's solver, as [`NewtonOptions::linear_solver`] chose it.
enum System {
    Cholesky(Box<ShiftedCholesky>),
    Cg {
        solver: Box<BlockJacobiCg>,
        max_forcing: f64,
        max_iterations: usize,
        /// The limit of this solve's CG runs: `max_iterations`, doubled
        /// after runs in a row that stopped at it ([`LIMIT_RUN`]).
        limit: usize,
    },
}

impl System {
    fn new(
        pattern: &faer::sparse::SymbolicSparseColMat<usize>,
        fixed: &[usize],
        blocks: usize,
        kind: LinearSolver,
    ) -> Result<Self, FactorizationError> {
        Ok(match kind {
            LinearSolver::BlockJacobiCg {
                max_forcing,
                max_iterations,
                preconditioner,
                elimination,
            } if blocks > 1 => Self::Cg {
                solver: Box::new(BlockJacobiCg::new(
                    pattern,
                    fixed,
                    blocks,
                    preconditioner,
                    elimination,
                )?),
                max_forcing,
                max_iterations,
                limit: max_iterations,
            },
            _ => Self::Cholesky(Box::new(ShiftedCholesky::new(pattern, fixed)?)),
        })
    }

    fn is_fixed(&self, p: usize) -> bool {
        match self {
            Self::Cholesky(c) => c.is_fixed(p),
            Self::Cg { solver, .. } => solver.is_fixed(p),
        }
    }

    /// Replaces the fixed DOFs (patterns and analyses kept).
    fn set_fixed(&mut self, fixed: &[usize]) {
        match self {
            Self::Cholesky(c) => c.set_fixed(fixed),
            Self::Cg { solver, .. } => solver.set_fixed(fixed),
        }
    }

    /// Sets the CG limit back to the configured one (a new solve).
    fn reset_limit(&mut self) {
        if let Self::Cg {
            max_iterations,
            limit,
            ..
        } = self
        {
            *limit = *max_iterations;
        }
    }

    /// Doubles the CG limit, up to [`MAX_LIMIT_WIDENING`] times the
    /// configured one.
    fn widen_limit(&mut self) {
        if let Self::Cg {
            max_iterations,
            limit,
            ..
        } = self
        {
            *limit = (2 * *limit).min(MAX_LIMIT_WIDENING * *max_iterations);
        }
    }

    /// Whether CG solves the systems (only CG can be truncated to a
    /// trust region).
    fn is_cg(&self) -> bool {
        matches!(self, Self::Cg { .. })
    }

    /// `dir = −(H + τD)⁻¹ grad` on the free DOFs (0 on the fixed ones);
    /// CG (if used) to the relative residual [`Forcing::eta`], without a
    /// trust region (see [`Self::solve_shifting_failed_blocks`]).
    fn solve(
        &mut self,
        h: &faer::sparse::SparseColMat<usize, f64>,
        shift: f64,
        grad: &[f64],
        forcing: Forcing,
        dir: &mut [f64],
    ) -> Result<Solved, FactorizationError> {
        match self {
            Self::Cholesky(c) => c.factorize(h, shift)?,
            Self::Cg { solver, .. } => solver.factorize(h, shift)?,
        }
        self.resolve(h, grad, forcing, None, dir)
    }

    /// [`Self::solve`] with `H` itself in a trust region, CG preconditioned
    /// by its diagonal blocks, each block that is not positive definite
    /// shifted by the first of `block_shifts` that makes it so (see
    /// [`BlockJacobiCg::factorize_shifting_failed_blocks`]); the shifts
    /// needed come back with the solve's outcome, also where it failed.
    ///
    /// # Panics
    /// For Cholesky, which has no trust region (the Newton loop keeps one
    /// only for CG).
    fn solve_shifting_failed_blocks(
        &mut self,
        h: &faer::sparse::SparseColMat<usize, f64>,
        block_shifts: &[f64],
        grad: &[f64],
        forcing: Forcing,
        radius: f64,
        dir: &mut [f64],
    ) -> (BlockShifts, Result<Solved, FactorizationError>) {
        let shifts = match self {
            Self::Cholesky(_) => unreachable!("a trust region is kept only for CG"),
            Self::Cg { solver, .. } => solver.factorize_shifting_failed_blocks(h, block_shifts),
        };
        match shifts {
            Ok(used) => (used, self.resolve(h, grad, forcing, Some(radius), dir)),
            // Every shift was tried on the block that failed.
            Err(e) => (
                BlockShifts {
                    largest: block_shifts.last().copied().unwrap_or(0.0),
                    tried: block_shifts.len(),
                },
                Err(e),
            ),
        }
    }

    /// [`Self::solve`] with the matrix of the last successful
    /// factorisation (nothing assembled or factorised; `h` that matrix,
    /// unchanged since, for CG's products).
    fn resolve(
        &mut self,
        h: &faer::sparse::SparseColMat<usize, f64>,
        grad: &[f64],
        forcing: Forcing,
        radius: Option<f64>,
        dir: &mut [f64],
    ) -> Result<Solved, FactorizationError> {
        for (p, (d, g)) in dir.iter_mut().zip(grad).enumerate() {
            *d = if self.is_fixed(p) { 0.0 } else { -g };
        }
        match self {
            Self::Cholesky(c) => {
                c.solve_in_place(dir);
                Ok(Solved::default())
            }
            Self::Cg {
                solver,
                max_forcing,
                limit,
                ..
            } => {
                let (eta, most) = (forcing.eta(*max_forcing), *limit);
                let cg = match radius {
                    Some(r) => solver.solve_in_trust_region(h, dir, eta, most, r)?,
                    None => solver.solve_in_place(h, dir, eta, most)?,
                };
                Ok(Solved {
                    linear_iterations: cg.iterations,
                    truncated: match cg.end {
                        CgEnd::Boundary => Some(Truncation::Boundary),
                        CgEnd::NegativeCurvature => Some(Truncation::NegativeCurvature),
                        CgEnd::Converged | CgEnd::IterationLimit => None,
                    },
                    model_decrease: Some(cg.model_decrease),
                    at_limit: cg.end == CgEnd::IterationLimit,
                })
            }
        }
    }
}

/// What one Newton system's solve gave besides the direction (the
/// default: a direct solve's, or none yet).
#[derive(Debug, Clone, Copy, Default)]
struct Solved {
    /// CG iterations (0 for Cholesky).
    linear_iterations: usize,
    /// Where a trust region stopped CG, if it did.
    truncated: Option<Truncation>,
    /// The quadratic model's predicted decrease of `f` (CG only).
    model_decrease: Option<f64>,
    /// Whether CG stopped at its iteration limit.
    at_limit: bool,
}

/// Where the solve stands, for the relative residual an inexact Newton
/// step is solved to.
#[derive(Debug, Clone, Copy)]
struct Forcing {
    /// `|∇f| / |∇f(x₀)|`.
    progress: f64,
    /// `tolerance / |∇f|`: the gradient reduction that would end the solve.
    needed: f64,
}

impl Forcing {
    fn new(gnorm: f64, g0: f64, tolerance: f64) -> Self {
        Self {
            progress: gnorm / g0,
            needed: tolerance / gnorm,
        }
    }

    /// For a step meant to end the solve ([`FinishingStep::FreshExact`]):
    /// `η = min(max_forcing, needed / 2)`, never looser than [`Self::eta`].
    fn finishing(self) -> Self {
        Self {
            progress: 0.0,
            ..self
        }
    }

    /// `η = min(max_forcing, max(√progress, needed / 2))`: `√progress`
    /// tightens as the solve converges (superlinear convergence), and
    /// `needed / 2` keeps the last steps from solving their systems far
    /// beyond what the stopping test asks (after a step solved to `η`, the
    /// gradient is `≈ η |∇f|` plus the model's second-order error, so
    /// `η = tolerance / (2 |∇f|)` can already end the solve; measured on
    /// the FAUST `K = 8` geodesic `tr_reg_000 → tr_reg_003`, the last step
    /// took 30–31 CG iterations to `√progress` where 8–11 do).
    fn eta(self, max_forcing: f64) -> f64 {
        max_forcing.min(self.progress.sqrt().max(0.5 * self.needed))
    }
}

/// Whether a failed solve says the matrix is not positive definite.
fn indefinite(e: &FactorizationError) -> bool {
    matches!(
        e,
        FactorizationError::NotPositiveDefinite { .. }
            | FactorizationError::NegativeCurvature { .. }
    )
}

/// Minimises `objective` from `x` (updated in place), keeping the DOFs in
/// `fixed` at their current values.
///
/// Each iteration: gradient `g` and Hessian `H` at `x`; the Newton direction
/// `d = −H⁻¹ g` on the free DOFs when the Cholesky factorisation of `H`
/// succeeds. Where `H` is indefinite, `H` is replaced by the objective's
/// [`Objective::convex_hessian`] if it has one (projected Newton), and
/// otherwise shifted to `H + τD` (`D` the absolute diagonal, see
/// [`ShiftedCholesky::factorize`]) with the smallest tried `τ` (from
/// `initial_shift` or a tenth of the previous iteration's shift, growing by
/// `shift_factor`) for which the factorisation succeeds. After repeated
/// failures of the exact factorisation, up to
/// [`NewtonOptions::max_exact_skip`] iterations go straight to the convex
/// stand-in, and so do the first iteration if [`NewtonOptions::first_step`]
/// and the iteration after a damped exact step if
/// [`NewtonOptions::after_damped_step`] say so. Then Armijo backtracking
/// from `α = 1`, where a trial point with a NaN or `+∞` value counts as no
/// decrease, and where a step's predicted decrease is below the value's
/// round-off ([`NewtonOptions::value_resolution`]) the first step sizes
/// are judged by the gradient norm instead (taken if they lower it,
/// rejected if not, whatever Armijo says). Convergence is
/// tested on the *full* gradient norm (fixed DOFs included), so an
/// objective invariant under motions that the fixed DOFs gauge away
/// converges to a true critical point.
///
/// Each system is solved as [`NewtonOptions::linear_solver`] says: by the
/// sparse Cholesky factorisation, or (for an objective of several
/// [`Objective::diagonal_blocks`]) by block-Jacobi CG to a relative
/// residual that tightens with `|∇f| / |∇f(x₀)|` (no tighter than the
/// stopping test needs), where non-positive
/// curvature counts as an indefinite `H` just as a failed factorisation.
///
/// With [`NewtonOptions::local_relaxation`] on, every accepted step is
/// followed by the objective's [`Objective::relax`] (kept only if it did
/// not raise `f` and, where it lowered `f` by no more than the value's
/// round-off, did not raise `|∇f|`), before the convergence test; or,
/// with [`RelaxationPoint::EveryTrialPoint`], every trial point of the
/// line search is relaxed so (its gradient evaluated first) before Armijo,
/// the gradient test and the trust region judge it. The
/// relaxed point's `f` and `∇f` are the objective's own update where it
/// gives one ([`Relaxed::Updated`]), evaluated afresh otherwise.
///
/// `progress` is called after every accepted step.
pub fn minimize<O: Objective>(
    objective: &O,
    x: &mut [f64],
    fixed: &[usize],
    options: &NewtonOptions,
    progress: impl FnMut(&Iteration),
) -> Result<NewtonReport, NewtonError<O::Error>> {
    let mut workspace = NewtonWorkspace::new(
        objective.hessian_pattern(),
        objective.diagonal_blocks(),
        options.linear_solver,
    )
    .map_err(NewtonError::Factorization)?;
    minimize_unchecked(objective, x, fixed, options, &mut workspace, progress)
}

/// What a Newton solve sets up before its first iteration and that depends
/// on the Hessian's pattern alone: the linear solver (symbolic analyses,
/// factor storage) and the Hessian's values. Made ahead, so that a caller
/// can build it while other work runs ([`crate::geodesic`]: a `K = 8`
/// FAUST level's ≈ 0.25 s of set-up alongside the elastic averages that
/// start it), and used by [`minimize_in`] for as many solves as it likes.
pub struct NewtonWorkspace {
    system: System,
    hess: faer::sparse::SparseColMat<usize, f64>,
    blocks: usize,
    linear_solver: LinearSolver,
}

impl NewtonWorkspace {
    /// The workspace of Hessians with `pattern` (full storage, rows
    /// sorted) and `blocks` diagonal blocks, solved by `linear_solver`.
    pub fn new(
        pattern: &faer::sparse::SymbolicSparseColMat<usize>,
        blocks: usize,
        linear_solver: LinearSolver,
    ) -> Result<Self, FactorizationError> {
        Ok(Self {
            system: System::new(pattern, &[], blocks, linear_solver)?,
            hess: faer::sparse::SparseColMat::new(
                pattern.clone(),
                vec![0.0; pattern.row_idx().len()],
            ),
            blocks,
            linear_solver,
        })
    }

    /// Why this workspace cannot serve `objective` solved with `options`,
    /// if it cannot.
    fn mismatch<O: Objective>(&self, objective: &O, options: &NewtonOptions) -> Option<String> {
        let pattern = objective.hessian_pattern();
        let ours = self.hess.symbolic();
        if ours.ncols() != pattern.ncols()
            || ours.col_ptr() != pattern.col_ptr()
            || ours.row_idx() != pattern.row_idx()
        {
            Some("the workspace was made for another Hessian pattern".into())
        } else if self.blocks != objective.diagonal_blocks() {
            Some(format!(
                "the workspace has {} diagonal blocks, the objective {}",
                self.blocks,
                objective.diagonal_blocks()
            ))
        } else if self.linear_solver != options.linear_solver {
            Some("the workspace was made for another linear solver".into())
        } else {
            None
        }
    }
}

/// [`minimize`] in a workspace made beforehand ([`NewtonWorkspace::new`]
/// of the objective's Hessian pattern and diagonal blocks, and of
/// `options.linear_solver`): the same iterations, bit for bit.
///
/// Errors: as [`minimize`], and [`NewtonError::Dimension`] where the
/// workspace was made for another pattern, block count or linear solver.
pub fn minimize_in<O: Objective>(
    objective: &O,
    x: &mut [f64],
    fixed: &[usize],
    options: &NewtonOptions,
    workspace: &mut NewtonWorkspace,
    progress: impl FnMut(&Iteration),
) -> Result<NewtonReport, NewtonError<O::Error>> {
    if let Some(reason) = workspace.mismatch(objective, options) {
        return Err(NewtonError::Dimension(reason));
    }
    minimize_unchecked(objective, x, fixed, options, workspace, progress)
}

/// [`minimize_in`] in a workspace known to fit (made by [`minimize`] from
/// the objective itself: comparing a `K = 8` path pattern's 15 M row
/// indices with themselves would be wasted).
fn minimize_unchecked<O: Objective>(
    objective: &O,
    x: &mut [f64],
    fixed: &[usize],
    options: &NewtonOptions,
    workspace: &mut NewtonWorkspace,
    mut progress: impl FnMut(&Iteration),
) -> Result<NewtonReport, NewtonError<O::Error>> {
    let n = objective.dim();
    if x.len() != n {
        return Err(NewtonError::Dimension(format!(
            "x has {} entries, the objective {n}",
            x.len()
        )));
    }
    if let Some(&p) = fixed.iter().find(|&&p| p >= n) {
        return Err(NewtonError::Dimension(format!("fixed DOF {p} >= {n}")));
    }
    let NewtonWorkspace { system, hess, .. } = workspace;
    system.set_fixed(fixed);
    system.reset_limit();
    let mut grad = vec![0.0; n];
    let mut dir = vec![0.0; n];
    let mut trial = vec![0.0; n];
    let mut trial_grad = vec![0.0; n];
    let undo_len = if options.local_relaxation.enabled() {
        n
    } else {
        0
    };
    let mut undo = Undo {
        x: vec![0.0; undo_len],
        grad: vec![0.0; undo_len],
    };
    let relax_trials = options.local_relaxation.enabled()
        && options.local_relaxation.at == RelaxationPoint::EveryTrialPoint;

    let mut value = objective.value(x).map_err(NewtonError::Objective)?;
    if !value.is_finite() {
        return Err(NewtonError::InfeasibleStart(value));
    }
    objective
        .gradient(x, &mut grad)
        .map_err(NewtonError::Objective)?;
    let g0 = norm(&grad);
    let tolerance = (options.relative_tolerance * g0).max(options.absolute_tolerance);
    let mut report = NewtonReport {
        termination: Termination::MaxIterations,
        iterations: 0,
        initial_value: value,
        final_value: value,
        initial_gradient_norm: g0,
        final_gradient_norm: g0,
        tolerance,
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
    };
    if g0 <= tolerance {
        report.termination = Termination::Converged;
        return Ok(report);
    }

    let mut flat_steps = 0;
    let mut gnorm = g0;
    // Consecutive failed exact factorisations, and how many iterations are
    // still to go straight to the convex stand-in (see `max_exact_skip`).
    // A first iteration told to take the stand-in counts as one failed
    // exact attempt, so that the iterations after it go as they would
    // have after that failure.
    let (mut exact_failures, mut skip_exact) = match options.first_step {
        FirstStep::TryExact => (0u32, 0usize),
        FirstStep::ConvexStandIn => (1, 1),
    };
    // The kind and shift of the last factorised matrix, whether the next
    // iteration reuses it, and how many iterations in a row have.
    let mut last_matrix = (HessianUsed::Exact, 0.0);
    let (mut reuse_next, mut reuse_run) = (false, 0usize);
    // Whether the last step's rate says one fresh Newton step ends the
    // solve (see `FinishingStep`).
    let mut finishing = false;
    // Solves in a row whose CG stopped at its limit (see `LIMIT_RUN`).
    let mut limit_run = 0usize;
    // The trust region of the exact Hessian's truncated CG, if it has one.
    let mut region = (options.negative_curvature == NegativeCurvature::TrustRegion
        && system.is_cg())
    .then(TrustRegion::unbounded);
    // The shifts a diagonal block that is not positive definite may take
    // in the trust region's preconditioner.
    let block_shifts: Vec<f64> = std::iter::successors(Some(options.initial_shift), |s| {
        Some(s * options.shift_factor)
    })
    .take_while(|&s| s <= MAX_BLOCK_SHIFT)
    .collect();
    for it in 1..=options.max_iterations {
        // Plain Newton when H is positive definite. Otherwise the objective's
        // convex stand-in if it has one, else H itself, shifted by the
        // smallest working τ in H + τD (from a tenth of the last shift, or
        // `initial_shift`, growing by `shift_factor`).
        let mut hessian = HessianUsed::Exact;
        let mut shift = 0.0;
        // Whether `hess` holds a matrix still to be factorised (with shifts
        // if need be): the convex stand-in, or an indefinite exact Hessian.
        let mut unfactored = false;
        // CG iterations of the successful solve, whether a trust region
        // truncated it, and its predicted decrease.
        let mut solved = Solved::default();
        let radius = region.map(TrustRegion::radius);
        let mut forcing = Forcing::new(gnorm, g0, tolerance);
        if finishing && options.finishing_step == FinishingStep::FreshExact {
            forcing = forcing.finishing();
            reuse_next = false;
        }
        // The last factorised matrix again, if the last step earned it.
        let mut reused = false;
        if reuse_next {
            // Only an exact Hessian is reused, so the trust region applies;
            // but negative curvature that the matrix's own step did not
            // meet, in a region not bounded yet, leaves the step's length
            // to a stale matrix: a fresh one is assembled (issue 8's
            // multiresolution tubes: such a step raised |∇E| from 0.016 to
            // 0.034).
            match system.resolve(hess, &grad, forcing, radius, &mut dir) {
                Ok(s)
                    if s.truncated == Some(Truncation::NegativeCurvature)
                        && radius == Some(f64::INFINITY) => {}
                Ok(s) => {
                    reused = true;
                    solved = s;
                    (hessian, shift) = last_matrix;
                    report.reused_hessians += 1;
                }
                Err(e) if indefinite(&e) => {}
                Err(e) => return Err(NewtonError::Factorization(e)),
            }
        }
        if !reused && skip_exact > 0 {
            skip_exact -= 1;
            if objective
                .convex_hessian(x, hess)
                .map_err(NewtonError::Objective)?
            {
                hessian = HessianUsed::Projected;
                report.projected_iterations += 1;
                report.skipped_exact += 1;
                unfactored = true;
            }
        }
        if !reused && hessian == HessianUsed::Exact {
            objective.hessian(x, hess).map_err(NewtonError::Objective)?;
            report.factorizations += 1;
            let outcome = match radius {
                // In a trust region, diagonal blocks that are not positive
                // definite need only a shift of the preconditioner's
                // blocks, and only theirs (each shift tried counts as a
                // factorisation attempt).
                Some(radius) => {
                    let (shifts, outcome) = system.solve_shifting_failed_blocks(
                        hess,
                        &block_shifts,
                        &grad,
                        forcing,
                        radius,
                        &mut dir,
                    );
                    report.factorizations += shifts.tried;
                    outcome
                }
                None => system.solve(hess, 0.0, &grad, forcing, &mut dir),
            };
            match outcome {
                Ok(s) => {
                    exact_failures = 0;
                    solved = s;
                }
                Err(e) if indefinite(&e) => {
                    exact_failures += 1;
                    skip_exact =
                        ((1usize << (exact_failures - 1).min(16)) - 1).min(options.max_exact_skip);
                    unfactored = true;
                    if objective
                        .convex_hessian(x, hess)
                        .map_err(NewtonError::Objective)?
                    {
                        hessian = HessianUsed::Projected;
                        report.projected_iterations += 1;
                    } else {
                        // The last exact Hessian's shift (0 after a stand-in).
                        let last_shift = match last_matrix {
                            (HessianUsed::Exact, s) => s,
                            (HessianUsed::Projected, _) => 0.0,
                        };
                        shift = (last_shift / options.shift_factor).max(options.initial_shift);
                    }
                }
                Err(e) => return Err(NewtonError::Factorization(e)),
            }
        }
        if unfactored {
            let mut attempts = 0;
            loop {
                report.factorizations += 1;
                attempts += 1;
                match system.solve(hess, shift, &grad, forcing, &mut dir) {
                    Ok(s) => {
                        solved = s;
                        break;
                    }
                    Err(e) if indefinite(&e) && attempts < 80 => {
                        shift = if shift == 0.0 {
                            options.initial_shift
                        } else {
                            shift * options.shift_factor
                        };
                    }
                    Err(e) => return Err(NewtonError::Factorization(e)),
                }
            }
        }
        if shift > 0.0 {
            report.shifted_iterations += 1;
            report.max_shift = report.max_shift.max(shift);
        }
        if !reused {
            last_matrix = (hessian, shift);
        }

        report.linear_iterations += solved.linear_iterations;
        limit_run = if solved.at_limit { limit_run + 1 } else { 0 };
        if limit_run >= LIMIT_RUN {
            system.widen_limit();
            limit_run = 0;
        }
        let slope: f64 = grad.iter().zip(&dir).map(|(g, d)| g * d).sum();

        // Armijo backtracking; NaN/+∞ never accepted. Near the minimum the
        // predicted decrease `−slope` drops to the round-off of the value
        // (`value_resolution · |f|`) and Armijo can no longer tell a good
        // step from a bad one: the first step sizes are then judged by the
        // gradient norm ([`UNRESOLVED_TRIALS`]). Relaxed trial points
        // (`RelaxationPoint::EveryTrialPoint`) are judged relaxed.
        let unresolved = -slope <= options.value_resolution * value.abs();
        let at_floor = gnorm <= 1e3 * tolerance;
        let mut alpha = 1.0;
        let mut steps = 0;
        // The accepted trial's value, whether `trial_grad` holds its
        // gradient, and whether it was relaxed.
        let accepted = loop {
            for p in 0..n {
                trial[p] = x[p] + alpha * dir[p];
            }
            let mut v = objective.value(&trial).map_err(NewtonError::Objective)?;
            let mut grad_ready = false;
            let mut trial_relaxed = false;
            if relax_trials && v.is_finite() {
                objective
                    .gradient(&trial, &mut trial_grad)
                    .map_err(NewtonError::Objective)?;
                grad_ready = true;
                if let Some(r) = relax_kept(
                    objective,
                    &mut trial,
                    v,
                    &mut trial_grad,
                    fixed,
                    options,
                    &mut undo,
                )? {
                    v = r;
                    trial_relaxed = true;
                }
            }
            if unresolved && steps < UNRESOLVED_TRIALS && v.is_finite() {
                // Armijo's verdict is round-off here: the gradient norm
                // alone judges the first few step sizes (issue 4: FAUST
                // `000 → 095` took an Armijo-passing step at |∇E| 1.0e-6
                // that raised it to 8.8e-6 and spent five more iterations).
                if !grad_ready {
                    objective
                        .gradient(&trial, &mut trial_grad)
                        .map_err(NewtonError::Objective)?;
                    grad_ready = true;
                }
                if norm(&trial_grad) < gnorm {
                    break Some((v, grad_ready, trial_relaxed));
                }
                if at_floor && steps + 1 == UNRESOLVED_TRIALS {
                    // At the gradient's round-off floor nothing smaller
                    // will be judged better.
                    break None;
                }
            } else if v.is_finite() && v <= value + options.armijo * alpha * slope {
                break Some((v, grad_ready, trial_relaxed));
            }
            alpha *= options.backtracking;
            steps += 1;
            if alpha < options.min_step || slope >= 0.0 {
                break None;
            }
        };
        let Some((new_value, trial_grad_ready, mut relaxed)) = accepted else {
            if reused {
                // A stale matrix is no reason to stop: the next iteration
                // factorises afresh.
                (reuse_next, reuse_run) = (false, 0);
                continue;
            }
            report.termination = if gnorm <= 1e3 * tolerance {
                Termination::Stagnated
            } else {
                Termination::LineSearchFailed
            };
            break;
        };
        // The trust region learns from the exact Hessian's steps (the
        // stand-in's and shifted ones are not its model's); a full step to
        // its boundary that the model predicted well earns a reuse.
        let mut model_held = false;
        let exact_step = hessian == HessianUsed::Exact && shift == 0.0;
        if let (true, Some(region), Some(predicted)) =
            (exact_step, region.as_mut(), solved.model_decrease)
        {
            model_held = region.update(StepOutcome {
                length: norm(&dir),
                step_size: alpha,
                on_boundary: solved.truncated.is_some(),
                ratio: (value - new_value) / predicted,
            });
        }
        if solved.truncated.is_some() {
            report.truncated_steps += 1;
        }
        x.copy_from_slice(&trial);
        // Decreases at round-off level while the gradient is within 1000×
        // the tolerance: the gradient has hit its round-off floor.
        let flat =
            (value - new_value).abs() <= 16.0 * f64::EPSILON * value.abs().max(f64::MIN_POSITIVE);
        value = new_value;
        if trial_grad_ready {
            std::mem::swap(&mut grad, &mut trial_grad);
        } else {
            objective
                .gradient(x, &mut grad)
                .map_err(NewtonError::Objective)?;
        }
        // Local relaxation of the few vertices the step left stiff (unless
        // the line search relaxed its trial points already).
        let after_step = if options.local_relaxation.enabled() && !relax_trials {
            relax_kept(objective, x, value, &mut grad, fixed, options, &mut undo)?
        } else {
            None
        };
        if let Some(v) = after_step {
            value = v;
            relaxed = true;
        }
        if relaxed {
            report.relaxations += 1;
        }
        if options.after_damped_step == AfterDampedStep::ConvexStandIn
            && !reused
            && hessian == HessianUsed::Exact
            && alpha < 1.0
        {
            skip_exact = skip_exact.max(1);
        }
        let previous_gnorm = gnorm;
        gnorm = norm(&grad);
        // Quadratic convergence at the rate `gnorm / previous²` would take
        // the next fresh step to `gnorm³ / previous²`.
        finishing = exact_step
            && alpha == 1.0
            && gnorm.powi(3) <= tolerance * previous_gnorm * previous_gnorm;
        reuse_run = if reused { reuse_run + 1 } else { 0 };
        // Only an exact Hessian is reused: reusing the convex stand-in would
        // postpone the next attempt at the exact one (`max_exact_skip`).
        reuse_next = reuse_run < options.hessian_reuse.max_consecutive
            && last_matrix.0 == HessianUsed::Exact
            && alpha == 1.0
            && (gnorm <= options.hessian_reuse.contraction * previous_gnorm || model_held);
        let info = Iteration {
            iteration: it,
            value,
            gradient_norm: gnorm,
            step_size: alpha,
            shift,
            hessian,
            line_search_steps: steps,
            linear_iterations: solved.linear_iterations,
            reused,
            truncated: solved.truncated,
            relaxed,
        };
        report.history.push(info);
        report.iterations = it;
        progress(&info);
        if gnorm <= tolerance {
            report.termination = Termination::Converged;
            break;
        }
        flat_steps = if flat && gnorm <= 1e3 * tolerance {
            flat_steps + 1
        } else {
            0
        };
        if flat_steps >= 3 {
            report.termination = Termination::Stagnated;
            break;
        }
    }
    report.final_value = value;
    report.final_gradient_norm = gnorm;
    Ok(report)
}

/// Where a relaxation that did not pay is undone from (empty without
/// relaxation).
struct Undo {
    x: Vec<f64>,
    grad: Vec<f64>,
}

/// The objective's local relaxation ([`Objective::relax`]) of `x`, whose
/// value is `value` and gradient `grad`, kept only if it did not raise `f`
/// and, where it lowered `f` by no more than the value's round-off, did
/// not raise `|∇f|`: the relaxed value, with `x` and `grad` moved to the
/// relaxed point; `None` where nothing moved or the relaxation was undone
/// (`x` and `grad` as they were).
fn relax_kept<O: Objective>(
    objective: &O,
    x: &mut [f64],
    value: f64,
    grad: &mut Vec<f64>,
    fixed: &[usize],
    options: &NewtonOptions,
    undo: &mut Undo,
) -> Result<Option<f64>, NewtonError<O::Error>> {
    undo.x.copy_from_slice(x);
    undo.grad.copy_from_slice(grad);
    let outcome = objective
        .relax(x, grad, fixed, &options.local_relaxation)
        .map_err(NewtonError::Objective)?;
    // The relaxed value, and whether `grad` holds its gradient.
    let (v, mut grad_ready) = match outcome {
        Relaxed::Unchanged => return Ok(None),
        Relaxed::Moved => (objective.value(x).map_err(NewtonError::Objective)?, false),
        Relaxed::Updated { value_change } => (value + value_change, true),
    };
    let keep = v.is_finite() && v <= value && {
        if !grad_ready {
            objective
                .gradient(x, grad)
                .map_err(NewtonError::Objective)?;
            grad_ready = true;
        }
        // A lower value within round-off proves nothing: then the
        // relaxation must not raise the gradient norm.
        value - v > options.value_resolution * value.abs() || norm(grad) <= norm(&undo.grad)
    };
    if keep {
        return Ok(Some(v));
    }
    x.copy_from_slice(&undo.x);
    if grad_ready {
        std::mem::swap(grad, &mut undo.grad);
    }
    Ok(None)
}

#[cfg(test)]
mod forcing_tests {
    use super::Forcing;

    #[test]
    fn the_forcing_term_tightens_with_progress_but_not_beyond_the_stopping_test() {
        let (g0, tolerance) = (1.0, 1e-8);
        // Far from the tolerance: √(|∇f| / |∇f₀|), capped at max_forcing.
        let eta = |g: f64| Forcing::new(g, g0, tolerance).eta(0.1);
        assert_eq!(eta(0.5), 0.1);
        assert!((eta(1e-4) - 1e-2).abs() < 1e-15);
        // Near it: half the reduction that ends the solve (looser than √).
        let g = 2e-8;
        let near = Forcing::new(g, g0, tolerance).eta(0.9);
        assert!((near - 0.25).abs() < 1e-15, "{near}");
        assert_eq!(eta(g), 0.1);
        // In between: the larger of the two.
        assert!((eta(1e-5) - 1e-5f64.sqrt()).abs() < 1e-15);
        assert!((eta(1e-6) - 5e-3).abs() < 1e-15);
        // A finishing step: half the reduction that ends the solve, however
        // far the solve still is from it, and never looser than usual.
        let finishing = |g: f64| Forcing::new(g, g0, tolerance).finishing().eta(0.1);
        assert!((finishing(1e-5) - 5e-4).abs() < 1e-15);
        assert!(finishing(1e-5) < eta(1e-5));
        assert_eq!(finishing(1e-6), eta(1e-6));
        assert!((finishing(1e-3) - 5e-6).abs() < 1e-18);
        assert_eq!(finishing(g), 0.1);
    }
}
