//! One discrete geodesic shooting step, `Exp2`: given `y_{k−1}, y_k`, the
//! shape `y_{k+1}` such that `y_k` is the geodesic midpoint of `y_{k−1}` and
//! `y_{k+1}`,
//!
//! ```text
//! F(z) = ∂₂W[y_{k−1}, y_k] + ∂₁W[y_k, z] = 0      (3n equations in z).
//! ```
//!
//! Newton on `F` with Jacobian `J = ∂_z ∂₁W[y_k, z] = ∂₁∂₂W[y_k, z]` (rows the
//! DOFs of `y_k`, columns those of `z`; not symmetric, so a sparse LU).
//!
//! **Rigid motions.** `F(Q z) = F(z)` for a rigid motion `Q` of `z` alone, so
//! `J` has the six rigid velocity fields of `z` as right null space; and `F`
//! is always orthogonal to the rigid velocity fields of `y_k` (`W` is
//! invariant under a rigid motion of its first argument), so six equations
//! follow from the others. Both are removed exactly: `y_k` is moved into its
//! 3-2-1 frame ([`crate::mean::frame`]), the six frame coordinates of `z` are
//! pinned and the six equations at the same indices dropped (both replaced by
//! identity rows/columns, [`crate::newton::PinnedLu`]). The rigid fields of
//! `y_k` restricted to those indices are independent, so once the kept
//! equations hold, the dropped ones hold too: convergence is tested on the
//! *full* residual `|F|`.
//!
//! **Damping.** Each Newton step `d = −J⁻¹F` is a descent direction of
//! `½|F|²`; backtracking halves `α` until `|F(z + αd)| ≤ (1 − c α)|F(z)|`,
//! rejecting trial shapes with a degenerate face. The start is the linear
//! extrapolation `2 y_k − y_{k−1}` (with `y_{k−1}` rigidly aligned to `y_k`).
//!
//! **Linear solves.** By default each Newton step solves `J d = −F` by
//! GMRES preconditioned with the Cholesky factor of `∂₂²W[y_k, y_k]`
//! (pinned the same way; exact at `z = y_k`, where `J = −∂₂²W[y_k, y_k]`),
//! falling back to the sparse LU when GMRES does not converge; a Cholesky
//! costs a fifth of the LU here. GMRES solves only as accurately as the
//! Newton iteration needs (inexact Newton, [`Exp2Options::gmres_max_forcing`]).
//! Measured per step (a tenth of a real pair, thin default γ, criterion):
//! cactus (5261 vertices) 183 ms with GMRES, 422 ms with the LU; finger
//! (2046 vertices) 56 ms vs 63 ms (with a fixed GMRES tolerance of 1e-8:
//! 284 and 88 ms). `gmres_iterations = 0` selects the LU alone.
//!
//! **Accelerated preconditioner iteration.** Before the first Newton step
//! of each solve, the fixed-point iteration `z ← z + H⁻¹F(z)` (`H` the same
//! Cholesky factor of `∂₂²W[y_k, y_k]`, pinned) is tried, accelerated by
//! Anderson mixing ([`crate::newton::Anderson`],
//! [`Exp2Options::anderson_depth`]): it costs one residual and one
//! Cholesky solve per iteration and never assembles the mixed Jacobian.
//! On small steps `J(z) ≈ −H` and it contracts `|F|` by ≈ 0.1 per
//! iteration; each iterate is kept only if it cuts `|F|` by
//! [`Exp2Options::anderson_contraction`], and the first that does not
//! hands the solve to Newton (from the last kept iterate). Measured on a
//! tenth of `finger0 → finger1`: 8 accelerated iterations and no Newton
//! step, 38 ms against 53 ms for 3 Newton steps; a third of the way, one
//! accelerated iterate and then 4 Newton steps.
//!
//! **Large steps.** Far from the solution (a large rotation of a limb, say)
//! the Newton direction is dominated by soft bending modes and no step along
//! it reduces `|F|`. Then the solve falls back to a continuation in the
//! load: `F_s(z) = s ∂₂W[y_{k−1}, y_k] + ∂₁W[y_k, z]` is solved by
//! `z = y_k` at `s = 0`, and `s` is raised to 1 in adaptive increments,
//! each predicted along the tangent and corrected by Newton; it follows
//! the solution from `y_k` on. Where it fails too, Newton restarts from
//! the shape that repeats each face's motion from `y_{k−1}` to `y_k`
//! ([`super::predict::repeated_face_motions`], [`Exp2Restart`]): the linear
//! extrapolation carries a turning limb on along the chord of its turn and
//! stretches it. Measured on `goast-finger` finger0 → finger1 (the finger
//! bent at its middle by 38°, the step bending it by another 33°): from
//! the extrapolation (`|F|` = 4.6 there) 12 Newton iterations and the
//! continuation's 42 did not converge (`|F|` = 2.3 at the end); from the
//! repeated motions (`|F|` = 2.3 there) Newton converges in 11.
//! A solve that does not reach the tolerance is an error carrying the
//! report (residual history), never a silently wrong shape.

use faer::sparse::SparseColMat;
use shell_energy::{EnergyError, ShellEnergy};

use super::GeodesicError;
use super::predict::repeated_face_motions;
use crate::align::{align_to, rigid_alignment};
use crate::mean::frame::PinnedFrame;
use crate::newton::{Anderson, PinnedLu, ShiftedCholesky};

/// Settings of an `Exp2` solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exp2Options {
    /// Stop when `|F| ≤ relative_tolerance · |∂₂W[y_{k−1}, y_k]|` …
    pub relative_tolerance: f64,
    /// … or `|F| ≤ absolute_tolerance` (units of a force, energy / length).
    pub absolute_tolerance: f64,
    /// Newton iteration limit of the solve from the linear extrapolation
    /// and the load continuation (accelerated preconditioner iterations,
    /// each cutting `|F|` by `anderson_contraction`, are not counted; a
    /// restart, [`Exp2Options::restart`], has as many again, at most
    /// `direct_iterations`).
    pub max_iterations: usize,
    /// Sufficient decrease constant `c` of the residual line search.
    pub armijo: f64,
    /// Backtracking factor.
    pub backtracking: f64,
    /// Smallest step size tried.
    pub min_step: f64,
    /// Iterations of plain Newton from the linear extrapolation (and of each
    /// continuation step) before it is given up.
    pub direct_iterations: usize,
    /// Relative residual to which intermediate loads of the continuation
    /// are solved.
    pub continuation_tolerance: f64,
    /// Smallest load increment of the continuation before it gives up.
    pub min_load_step: f64,
    /// GMRES products per Newton step before falling back to the sparse
    /// LU (0: always the LU). GMRES is preconditioned by the Cholesky
    /// factor of `∂₂²W[y_k, y_k]`, since `J(y_k, y_k) = −∂₂²W[y_k, y_k]`.
    pub gmres_iterations: usize,
    /// GMRES restart length.
    pub gmres_restart: usize,
    /// Smallest relative residual of a GMRES solve.
    pub gmres_tolerance: f64,
    /// Largest relative residual `η` of a GMRES solve (inexact Newton):
    /// each Newton step solves `J d = −F` to `η_k = 0.9 (|F_k|/|F_{k−1}|)²`
    /// (Eisenstat–Walker's second choice; `η_max` on the first step),
    /// clamped to `[gmres_tolerance, gmres_max_forcing]` and never tighter
    /// than `½ tol / |F_k|`, which already meets the stopping test. A
    /// linear model solved to `η < 1` keeps `d` a descent direction of
    /// `½|F|²`; `η_k → 0` keeps the convergence superlinear. Set it to
    /// `gmres_tolerance` for a fixed tolerance.
    pub gmres_max_forcing: f64,
    /// History length of the Anderson-accelerated preconditioner
    /// iteration tried before each Newton step (0: Newton steps only).
    ///
    /// `z ← z + H⁻¹F(z)` with `H` the Cholesky factor of `∂₂²W[y_k, y_k]`
    /// already computed for GMRES (`J ≈ −H` near `z = y_k`) costs one
    /// residual and one Cholesky solve, no Jacobian; Anderson
    /// acceleration ([`crate::newton::Anderson`]) turns its linear rate
    /// into a secant method. An accelerated iterate is kept only if it
    /// cuts `|F|` by [`Exp2Options::anderson_contraction`]; the first one
    /// that does not hands the rest of the solve to Newton.
    pub anderson_depth: usize,
    /// Largest ratio `|F(z_new)| / |F(z)|` an accelerated iterate may
    /// have to be kept.
    pub anderson_contraction: f64,
    /// What follows a load continuation that did not converge either.
    pub restart: Exp2Restart,
}

/// What an `Exp2` solve tries when neither Newton from the linear
/// extrapolation `2 y_k − y_{k−1}` nor the load continuation converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Exp2Restart {
    /// Newton again, for at most `min(direct_iterations, max_iterations)`
    /// more, from [`super::predict::repeated_face_motions`]:
    /// every face moved once more as it moved from `y_{k−1}` to `y_k`.
    #[default]
    RepeatedFaceMotions,
    /// Nothing: the step fails.
    Never,
}

/// Which start the returned shape of an `Exp2` solve was reached from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exp2Start {
    /// The linear extrapolation `2 y_k − y_{k−1}`.
    LinearExtrapolation,
    /// `y_k` at load 0, by the load continuation.
    Continuation,
    /// The repeated face motions ([`Exp2Restart::RepeatedFaceMotions`]).
    RepeatedFaceMotions,
}

impl Default for Exp2Options {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-8,
            absolute_tolerance: 1e-10,
            max_iterations: 60,
            armijo: 1e-4,
            backtracking: 0.5,
            min_step: 1e-3,
            direct_iterations: 12,
            continuation_tolerance: 1e-4,
            min_load_step: 1.0 / 64.0,
            gmres_iterations: 60,
            gmres_restart: 60,
            gmres_tolerance: 1e-8,
            gmres_max_forcing: 0.1,
            anderson_depth: 5,
            anderson_contraction: 0.5,
            restart: Exp2Restart::default(),
        }
    }
}

/// Why an `Exp2` solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exp2Termination {
    /// `|F|` reached the tolerance.
    Converged,
    /// The iteration limit came first.
    MaxIterations,
    /// No step along the Newton direction reduced `|F|`.
    LineSearchFailed,
}

/// One Newton iteration of `Exp2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exp2Iteration {
    /// 1-based.
    pub iteration: usize,
    /// `|F|` after the step.
    pub residual: f64,
    /// The load `s` of `F_s` (1 unless in the continuation).
    pub load: f64,
    /// Accepted step size.
    pub step_size: f64,
}

/// What an `Exp2` solve did.
#[derive(Debug, Clone, PartialEq)]
pub struct Exp2Report {
    /// Why it stopped.
    pub termination: Exp2Termination,
    /// Newton iterations.
    pub iterations: usize,
    /// `|∂₂W[y_{k−1}, y_k]|`, the scale of the equation.
    pub force: f64,
    /// `|F|` at the linear extrapolation.
    pub initial_residual: f64,
    /// `|F|` at the returned (or last) shape.
    pub residual: f64,
    /// The tolerance `|F|` was compared with.
    pub tolerance: f64,
    /// The start of the Newton iterations that reached the returned shape
    /// (of the last ones tried when none did).
    pub start: Exp2Start,
    /// Accepted load steps of the continuation (0 when plain Newton from
    /// the linear extrapolation converged).
    pub continuation_steps: usize,
    /// Iterations that reused the previous factorisation (chord steps).
    pub chord_steps: usize,
    /// Iterations by the Anderson-accelerated preconditioner iteration (no
    /// Jacobian assembled; [`Exp2Options::anderson_depth`]).
    pub accelerated_steps: usize,
    /// Per-iteration residuals.
    pub history: Vec<Exp2Iteration>,
}

impl Exp2Report {
    /// Records an accepted iteration at load `s` with residual `r` and step
    /// size `alpha` (the final residual tracks the full load only).
    fn record(&mut self, s: f64, r: f64, alpha: f64) {
        self.iterations += 1;
        if s == 1.0 {
            self.residual = r;
        }
        self.history.push(Exp2Iteration {
            iteration: self.iterations,
            load: s,
            residual: r,
            step_size: alpha,
        });
    }

    /// Newton iterations, chord steps included: all iterations but the
    /// accelerated ones.
    pub fn newton_iterations(&self) -> usize {
        self.iterations - self.accelerated_steps
    }

    /// True when the residual reached the tolerance.
    pub fn converged(&self) -> bool {
        self.termination == Exp2Termination::Converged
    }
}

/// `Exp2` for one topology: the symbolic LU of the mixed-Hessian pattern is
/// computed once and reused for every step and iteration.
pub struct Exp2Solver<'a> {
    energy: &'a ShellEnergy,
    options: Exp2Options,
    lu: PinnedLu,
    jacobian: SparseColMat<usize, f64>,
    /// Cholesky of `∂₂²W[y_k, y_k]` (pinned), the GMRES preconditioner:
    /// `J(y_k, y_k) = −∂₂²W[y_k, y_k]` exactly.
    preconditioner: ShiftedCholesky,
    preconditioner_ready: bool,
    /// `J` with the pinned rows and columns replaced by the identity.
    pinned_jacobian: SparseColMat<usize, f64>,
    pinned: Vec<bool>,
    diagonal: Vec<usize>,
    /// Whether the LU holds the Jacobian of the current iterate (chord
    /// steps reuse it).
    lu_current: bool,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The GMRES tolerance of a Newton step at residual `r` after `previous`
/// (see [`Exp2Options::gmres_max_forcing`]).
fn forcing(o: &Exp2Options, r: f64, previous: Option<f64>, tolerance: f64) -> f64 {
    let max = o.gmres_max_forcing.max(o.gmres_tolerance);
    let eta = previous.map_or(max, |p| 0.9 * (r / p) * (r / p));
    eta.max(0.5 * tolerance / r).clamp(o.gmres_tolerance, max)
}

impl<'a> Exp2Solver<'a> {
    /// A solver for shapes of `energy`'s topology.
    pub fn new(energy: &'a ShellEnergy, options: Exp2Options) -> Result<Self, GeodesicError> {
        let pattern = energy.pattern().symbolic();
        Ok(Self {
            energy,
            options,
            lu: PinnedLu::new(pattern)?,
            jacobian: energy.pattern().zeros(),
            preconditioner: ShiftedCholesky::new(pattern, &[])?,
            preconditioner_ready: false,
            pinned_jacobian: energy.pattern().zeros(),
            pinned: vec![false; pattern.ncols()],
            diagonal: crate::newton::diagonal_positions(pattern.as_ref())?,
            lu_current: false,
        })
    }

    /// `F_s(z) = s · force + ∂₁W[current, z]`, or `None` where `z` has a
    /// degenerate face (outside the domain).
    fn residual(
        &self,
        force: &[f64],
        s: f64,
        current: &[f64],
        z: &[f64],
        out: &mut [f64],
    ) -> Result<Option<f64>, GeodesicError> {
        match self.energy.gradient_reference(current, z, out) {
            Ok(()) => {}
            Err(EnergyError::DegenerateDeformedFace { .. }) => return Ok(None),
            Err(e) => return Err(e.into()),
        }
        for (o, f) in out.iter_mut().zip(force) {
            *o += s * f;
        }
        let r = norm(out);
        Ok(r.is_finite().then_some(r))
    }

    /// Factorises the Jacobian already in `self.jacobian`.
    fn factor_jacobian(&mut self) -> Result<(), GeodesicError> {
        self.lu.factorize(&self.jacobian)?;
        self.lu_current = true;
        Ok(())
    }

    /// `J d = −rhs` by GMRES preconditioned with `−∂₂²W[y_k, y_k]⁻¹`, for
    /// the Jacobian already in `self.jacobian`, to the relative residual
    /// `tolerance`; `false` if it did not reach it (the caller then uses
    /// the LU).
    fn gmres_direction(&mut self, rhs: &[f64], out: &mut [f64], tolerance: f64) -> bool {
        crate::newton::pin_to_identity(
            &self.jacobian,
            self.pinned_jacobian.val_mut(),
            &self.pinned,
            &self.diagonal,
        );
        let b: Vec<f64> = rhs
            .iter()
            .zip(&self.pinned)
            .map(|(r, &p)| if p { 0.0 } else { -r })
            .collect();
        let j = &self.pinned_jacobian;
        let chol = &mut self.preconditioner;
        let report = crate::newton::gmres(
            |v, y| crate::newton::sparse_mul_into(j, v, y),
            |v| {
                chol.solve_in_place(v);
                v.iter_mut().for_each(|x| *x = -*x);
            },
            &b,
            out,
            self.options.gmres_restart,
            self.options.gmres_iterations,
            tolerance,
        );
        self.lu_current = false;
        report.converged
    }

    /// Solves `J d = −rhs` on the free DOFs with the last factorisation.
    fn solve(&self, rhs: &[f64], out: &mut [f64]) {
        for (p, o) in out.iter_mut().enumerate() {
            *o = if self.lu.is_pinned(p) { 0.0 } else { -rhs[p] };
        }
        self.lu.solve_in_place(out);
    }

    /// Factorises `J(z)` and solves `J d = −rhs` on the free DOFs (by
    /// GMRES to the relative residual `gmres_tolerance` when it can).
    fn direction(
        &mut self,
        current: &[f64],
        z: &[f64],
        rhs: &[f64],
        out: &mut [f64],
        gmres_tolerance: f64,
    ) -> Result<(), GeodesicError> {
        self.energy.hessian_mixed(current, z, &mut self.jacobian)?;
        if self.options.gmres_iterations > 0
            && self.preconditioner_ready
            && self.gmres_direction(rhs, out, gmres_tolerance)
        {
            return Ok(());
        }
        self.factor_jacobian()?;
        self.solve(rhs, out);
        Ok(())
    }

    /// Damped Newton on `F_s(z) = 0` from `z` (updated in place) for at most
    /// `max_iterations` Newton (and chord) iterations, after the accelerated
    /// preconditioner iterations that cut `|F|` fast enough (see the module
    /// documentation); records iterations in `report`.
    ///
    /// After a full step that cut the residual at least in half, the next
    /// step reuses the factorisation (a chord step, one solve instead of a
    /// Jacobian and an LU); a chord step that does not cut the residual in
    /// half is retried with a fresh factorisation.
    #[allow(clippy::too_many_arguments)]
    fn newton(
        &mut self,
        force: &[f64],
        s: f64,
        current: &[f64],
        z: &mut Vec<f64>,
        tolerance: f64,
        max_iterations: usize,
        report: &mut Exp2Report,
    ) -> Result<Exp2Termination, GeodesicError> {
        let d = z.len();
        let o = self.options;
        let mut f = vec![0.0; d];
        let Some(mut r) = self.residual(force, s, current, z, &mut f)? else {
            return Ok(Exp2Termination::LineSearchFailed);
        };
        if s == 1.0 {
            report.residual = r;
        }
        let mut dir = vec![0.0; d];
        let mut trial = vec![0.0; d];
        let mut f_trial = vec![0.0; d];
        let mut reuse = false;
        let mut previous_r = None;
        let mut accelerate = (self.preconditioner_ready && o.anderson_depth > 0)
            .then(|| Anderson::new(o.anderson_depth));
        // Accelerated iterates do not count against `max_iterations`: each
        // cuts |F| by `anderson_contraction`, so there are finitely many.
        let mut newton_steps = 0;
        while newton_steps < max_iterations {
            if r <= tolerance {
                return Ok(Exp2Termination::Converged);
            }
            if let Some(anderson) = accelerate.as_mut() {
                // The preconditioned residual H⁻¹F (J ≈ −H), on the free DOFs.
                for (p, x) in dir.iter_mut().enumerate() {
                    *x = if self.pinned[p] { 0.0 } else { f[p] };
                }
                self.preconditioner.solve_in_place(&mut dir);
                anderson.next(z, &dir, &mut trial);
                let rt = self.residual(force, s, current, &trial, &mut f_trial)?;
                if let Some(rt) = rt.filter(|&rt| rt <= o.anderson_contraction * r) {
                    std::mem::swap(z, &mut trial);
                    std::mem::swap(&mut f, &mut f_trial);
                    r = rt;
                    report.accelerated_steps += 1;
                    report.record(s, r, 1.0);
                    continue;
                }
                accelerate = None;
            }
            newton_steps += 1;
            if reuse {
                self.solve(&f, &mut dir);
                for p in 0..d {
                    trial[p] = z[p] + dir[p];
                }
                let rt = self.residual(force, s, current, &trial, &mut f_trial)?;
                if let Some(rt) = rt.filter(|&rt| rt <= 0.5 * r) {
                    std::mem::swap(z, &mut trial);
                    std::mem::swap(&mut f, &mut f_trial);
                    r = rt;
                    report.chord_steps += 1;
                    report.record(s, r, 1.0);
                    continue;
                }
            }
            let eta = forcing(&o, r, previous_r, tolerance);
            self.direction(current, z, &f, &mut dir, eta)?;
            previous_r = Some(r);
            let mut alpha = 1.0;
            let accepted = loop {
                for p in 0..d {
                    trial[p] = z[p] + alpha * dir[p];
                }
                let rt = self.residual(force, s, current, &trial, &mut f_trial)?;
                if let Some(rt) = rt.filter(|&rt| rt <= (1.0 - o.armijo * alpha) * r) {
                    break Some(rt);
                }
                alpha *= o.backtracking;
                if alpha < o.min_step {
                    break None;
                }
            };
            let Some(rt) = accepted else {
                return Ok(Exp2Termination::LineSearchFailed);
            };
            reuse = self.lu_current && alpha == 1.0 && rt <= 0.5 * r;
            std::mem::swap(z, &mut trial);
            std::mem::swap(&mut f, &mut f_trial);
            r = rt;
            report.record(s, r, alpha);
        }
        Ok(if r <= tolerance {
            Exp2Termination::Converged
        } else {
            Exp2Termination::MaxIterations
        })
    }

    /// Continuation in the load `s` of `F_s(z) = s · ∂₂W[y_{k−1}, y_k] +
    /// ∂₁W[y_k, z]` from `s = 0` (solved by `z = y_k`) to `s = 1`: each step
    /// predicts along the tangent `J dz/ds = −∂₂W[y_{k−1}, y_k]` and corrects
    /// by Newton; a failing step is halved, a succeeding one grown by 1.5.
    fn continuation(
        &mut self,
        force: &[f64],
        current: &[f64],
        z: &mut [f64],
        tolerance: f64,
        report: &mut Exp2Report,
    ) -> Result<Exp2Termination, GeodesicError> {
        let o = self.options;
        let d = z.len();
        let mut s = 0.0;
        let mut base = current.to_vec();
        let mut ds = 0.25;
        let mut tangent = vec![0.0; d];
        let mut candidate = vec![0.0; d];
        let mut total = report.iterations;
        while s < 1.0 {
            if total >= o.max_iterations || ds < o.min_load_step {
                return Ok(if total >= o.max_iterations {
                    Exp2Termination::MaxIterations
                } else {
                    Exp2Termination::LineSearchFailed
                });
            }
            let target = (s + ds).min(1.0);
            self.direction(current, &base, force, &mut tangent, o.gmres_tolerance)?;
            for p in 0..d {
                candidate[p] = base[p] + (target - s) * tangent[p];
            }
            // Intermediate loads need only be followed loosely.
            let tol = if target == 1.0 {
                tolerance
            } else {
                tolerance.max(o.continuation_tolerance * target * report.force)
            };
            let before = report.newton_iterations();
            let status = self.newton(
                force,
                target,
                current,
                &mut candidate,
                tol,
                o.direct_iterations.min(o.max_iterations - total),
                report,
            )?;
            total += 1 + report.newton_iterations() - before;
            if status == Exp2Termination::Converged {
                s = target;
                base.copy_from_slice(&candidate);
                report.continuation_steps += 1;
                ds *= 1.5;
            } else {
                ds *= 0.5;
            }
        }
        z.copy_from_slice(&base);
        Ok(Exp2Termination::Converged)
    }

    /// `y_{k+1}` from `previous = y_{k−1}` and `current = y_k`, rigidly
    /// aligned to the linear extrapolation `2 y_k − y_{k−1}` (so a shot path
    /// plays back without jumps), with the report.
    ///
    /// Errors: [`GeodesicError::Exp2NotConverged`] (with the report) when
    /// the residual did not reach the tolerance.
    pub fn step(
        &mut self,
        previous: &[f64],
        current: &[f64],
    ) -> Result<(Vec<f64>, Exp2Report), GeodesicError> {
        let d = self.energy.topology().dof_count();
        for (which, s) in [("previous", previous), ("current", current)] {
            if s.len() != d {
                return Err(GeodesicError::Energy(EnergyError::WrongLength {
                    which,
                    len: s.len(),
                    vertices: d / 3,
                }));
            }
        }
        let aligned_previous = align_to(previous, current);
        let predictor: Vec<f64> = current
            .iter()
            .zip(&aligned_previous)
            .map(|(c, p)| 2.0 * c - p)
            .collect();
        let frame = PinnedFrame::choose(current).ok_or(GeodesicError::DegenerateShape)?;
        let into = frame.motion_into(current);
        let b = into.apply(current);
        let a = into.apply(&aligned_previous);
        let pinned = frame.fixed_dofs();
        self.lu.set_pinned(&pinned);
        self.pinned.fill(false);
        for &p in &pinned {
            self.pinned[p] = true;
        }
        self.lu_current = false;
        self.preconditioner.set_fixed(&pinned);
        self.preconditioner_ready = self.options.gmres_iterations > 0 && {
            let mut h = self.energy.pattern().zeros();
            self.energy.hessian_deformed(&b, &b, &mut h)?;
            self.preconditioner.factorize(&h, 0.0).is_ok()
        };

        let mut force = vec![0.0; d];
        self.energy.gradient_deformed(&a, &b, &mut force)?;
        let force_norm = norm(&force);
        let o = self.options;
        let tolerance = (o.relative_tolerance * force_norm).max(o.absolute_tolerance);

        let mut z: Vec<f64> = b.iter().zip(&a).map(|(b, a)| 2.0 * b - a).collect();
        let mut f = vec![0.0; d];
        let initial_residual = self
            .residual(&force, 1.0, &b, &z, &mut f)?
            .ok_or(GeodesicError::DegenerateShape)?;
        let mut report = Exp2Report {
            termination: Exp2Termination::MaxIterations,
            iterations: 0,
            force: force_norm,
            initial_residual,
            residual: initial_residual,
            tolerance,
            start: Exp2Start::LinearExtrapolation,
            continuation_steps: 0,
            chord_steps: 0,
            accelerated_steps: 0,
            history: Vec::new(),
        };
        // Plain Newton from the linear extrapolation; on a large step (the
        // extrapolation far from the solution) it is given up early in
        // favour of the continuation below.
        let direct = self.newton(
            &force,
            1.0,
            &b,
            &mut z,
            tolerance,
            o.direct_iterations.min(o.max_iterations),
            &mut report,
        )?;
        report.termination = direct;
        if !report.converged() {
            report.start = Exp2Start::Continuation;
            report.termination = self.continuation(&force, &b, &mut z, tolerance, &mut report)?;
        }
        if !report.converged() && o.restart == Exp2Restart::RepeatedFaceMotions {
            let mut restart = repeated_face_motions(self.energy.topology(), &a, &b)?;
            if self.residual(&force, 1.0, &b, &restart, &mut f)?.is_some() {
                report.start = Exp2Start::RepeatedFaceMotions;
                report.termination = self.newton(
                    &force,
                    1.0,
                    &b,
                    &mut restart,
                    tolerance,
                    o.direct_iterations.min(o.max_iterations),
                    &mut report,
                )?;
                if report.converged() {
                    z = restart;
                }
            }
        }
        if !report.converged() {
            return Err(GeodesicError::Exp2NotConverged {
                step: 1,
                report: Box::new(report),
                frames: vec![previous.to_vec(), current.to_vec()],
            });
        }
        let z = into.inverse().apply(&z);
        let z = rigid_alignment(&z, &predictor).apply(&z);
        Ok((z, report))
    }
}

#[cfg(test)]
mod forcing_tests {
    use super::{Exp2Options, forcing};

    #[test]
    fn inexact_newton_forcing_follows_the_residual_and_stays_in_its_bounds() {
        let o = Exp2Options::default();
        let max = o.gmres_max_forcing;
        // First step: the loosest solve.
        assert_eq!(forcing(&o, 1.0, None, 1e-8), max);
        // Quadratic decrease of |F| tightens η quadratically …
        let eta = forcing(&o, 1e-2, Some(1.0), 1e-12);
        assert!((eta - 0.9e-4).abs() < 1e-12, "{eta}");
        // … down to the floor, …
        assert_eq!(forcing(&o, 1e-6, Some(1.0), 1e-20), o.gmres_tolerance);
        // … but never tighter than what meets the stopping test …
        let eta = forcing(&o, 1e-6, Some(1.0), 1e-9);
        assert!((eta - 5e-4).abs() < 1e-15, "{eta}");
        // … and never looser than the cap, even when |F| grew.
        assert_eq!(forcing(&o, 2.0, Some(1.0), 1e-8), max);
        // A cap at the floor restores a fixed tolerance.
        let fixed = Exp2Options {
            gmres_max_forcing: o.gmres_tolerance,
            ..o
        };
        for (r, p) in [(1.0, None), (1e-3, Some(1.0)), (2.0, Some(1.0))] {
            assert_eq!(forcing(&fixed, r, p, 1e-12), o.gmres_tolerance);
        }
    }
}
