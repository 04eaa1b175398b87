//! The Newton solver on small problems with known minimisers.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::*;
use crate::test_util::max_abs_diff;

/// Tridiagonal full-storage pattern of size `n`.
fn tridiagonal(n: usize) -> SymbolicSparseColMat<usize> {
    let mut col_ptr = vec![0];
    let mut rows = Vec::new();
    for c in 0..n {
        for r in c.saturating_sub(1)..(c + 2).min(n) {
            rows.push(r);
        }
        col_ptr.push(rows.len());
    }
    SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows)
}

fn set(h: &mut SparseColMat<usize, f64>, r: usize, c: usize, v: f64) {
    let (col_ptr, rows) = (
        h.symbolic().col_ptr().to_vec(),
        h.symbolic().row_idx().to_vec(),
    );
    let k = col_ptr[c] + rows[col_ptr[c]..col_ptr[c + 1]].binary_search(&r).unwrap();
    h.val_mut()[k] += v;
}

/// The error of objectives that never fail (also used by `relax`'s tests).
#[derive(Debug)]
pub(super) struct NoError;
impl std::fmt::Display for NoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("never")
    }
}
impl std::error::Error for NoError {}

/// The chained Rosenbrock function `Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)²`:
/// minimiser all ones for n ≤ 3.
struct Rosenbrock(SymbolicSparseColMat<usize>);

impl Objective for Rosenbrock {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.0.ncols()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.0
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        Ok((0..x.len() - 1)
            .map(|i| 100.0 * (x[i + 1] - x[i] * x[i]).powi(2) + (1.0 - x[i]).powi(2))
            .sum())
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        g.fill(0.0);
        for i in 0..x.len() - 1 {
            let r = x[i + 1] - x[i] * x[i];
            g[i] += -400.0 * r * x[i] - 2.0 * (1.0 - x[i]);
            g[i + 1] += 200.0 * r;
        }
        Ok(())
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        h.val_mut().fill(0.0);
        for i in 0..x.len() - 1 {
            set(h, i, i, 1200.0 * x[i] * x[i] - 400.0 * x[i + 1] + 2.0);
            set(h, i, i + 1, -400.0 * x[i]);
            set(h, i + 1, i, -400.0 * x[i]);
            set(h, i + 1, i + 1, 200.0);
        }
        Ok(())
    }
}

/// [`Rosenbrock`] with its Gauss–Newton Hessian as the convex stand-in.
struct GaussNewtonRosenbrock(Rosenbrock);

impl Objective for GaussNewtonRosenbrock {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        self.0.hessian_pattern()
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        self.0.value(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        self.0.gradient(x, g)
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        self.0.hessian(x, h)
    }
    fn convex_hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<bool, NoError> {
        // 2 ∇r∇rᵀ for r = 10 (x_{i+1} − x_i²) and r = 1 − x_i.
        h.val_mut().fill(0.0);
        for i in 0..x.len() - 1 {
            set(h, i, i, 800.0 * x[i] * x[i] + 2.0);
            set(h, i, i + 1, -400.0 * x[i]);
            set(h, i + 1, i, -400.0 * x[i]);
            set(h, i + 1, i + 1, 200.0);
        }
        Ok(true)
    }
}

/// `Σ x_i − log x_i` (minimiser all ones), `+∞` for any `x_i ≤ 0`.
struct Barrier(SymbolicSparseColMat<usize>);

impl Objective for Barrier {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.0.ncols()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.0
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        if x.iter().any(|&v| v <= 0.0) {
            return Ok(f64::INFINITY);
        }
        Ok(x.iter().map(|v| v - v.ln()).sum())
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        for (g, v) in g.iter_mut().zip(x) {
            *g = 1.0 - 1.0 / v;
        }
        Ok(())
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        h.val_mut().fill(0.0);
        for (i, v) in x.iter().enumerate() {
            set(h, i, i, 1.0 / (v * v));
        }
        Ok(())
    }
}

#[test]
fn rosenbrock_from_an_indefinite_start() {
    // n = 3: the only minimiser is all ones (from n = 4 on a second local
    // minimum near x₀ = −1 exists). H₀₀ = 1200·0.25 − 400 + 2 < 0 at the start.
    let f = Rosenbrock(tridiagonal(3));
    let mut x = vec![-0.5, 1.0, 1.0];
    let mut calls = 0;
    let opts = NewtonOptions {
        relative_tolerance: 1e-14,
        absolute_tolerance: 1e-12,
        ..Default::default()
    };
    let r = minimize(&f, &mut x, &[], &opts, |_| calls += 1).unwrap();
    assert!(r.converged(), "{r:?}");
    assert!(
        r.shifted_iterations > 0,
        "the start is indefinite: a shift must be used"
    );
    assert_eq!(calls, r.iterations);
    for v in &x {
        assert!((v - 1.0).abs() < 1e-8, "{x:?}");
    }
    assert!(r.final_gradient_norm <= r.tolerance);
    // Shifts shrink again: the last iterations are plain Newton steps.
    assert_eq!(r.history.last().unwrap().shift, 0.0);
}

#[test]
fn repeated_indefinite_hessians_skip_the_exact_attempt_up_to_max_exact_skip() {
    let f = GaussNewtonRosenbrock(Rosenbrock(tridiagonal(3)));
    let solve = |max_exact_skip| {
        let mut x = vec![-0.3, 1.5, 4.0];
        let opts = NewtonOptions {
            relative_tolerance: 1e-14,
            absolute_tolerance: 1e-12,
            max_exact_skip,
            ..Default::default()
        };
        let r = minimize(&f, &mut x, &[], &opts, |_| {}).unwrap();
        assert!(r.converged(), "{r:?}");
        for v in &x {
            assert!((v - 1.0).abs() < 1e-8, "{x:?}");
        }
        // Exact Newton again at the end: a skip never lasts.
        assert_eq!(r.history.last().unwrap().hessian, HessianUsed::Exact);
        r
    };
    let every = solve(0);
    assert_eq!(every.skipped_exact, 0);
    assert!(
        every.projected_iterations >= 3,
        "the start must stay indefinite for a while: {every:?}"
    );
    // Each projected iteration there also paid a failed exact attempt.
    assert_eq!(
        every.factorizations,
        every.iterations + every.projected_iterations
    );
    let skipping = solve(2);
    assert!(skipping.skipped_exact > 0, "{skipping:?}");
    assert!(skipping.skipped_exact <= skipping.projected_iterations);
    assert_eq!(
        skipping.factorizations,
        skipping.iterations + skipping.projected_iterations - skipping.skipped_exact
    );
}

#[test]
fn after_a_damped_exact_step_the_stand_in_goes_first_when_asked() {
    let f = GaussNewtonRosenbrock(Rosenbrock(tridiagonal(3)));
    let solve = |after_damped_step, start: &[f64]| {
        let mut x = start.to_vec();
        let opts = NewtonOptions {
            relative_tolerance: 1e-14,
            absolute_tolerance: 1e-12,
            max_exact_skip: 0,
            after_damped_step,
            ..Default::default()
        };
        let r = minimize(&f, &mut x, &[], &opts, |_| {}).unwrap();
        assert!(r.converged(), "{r:?}");
        for v in &x {
            assert!((v - 1.0).abs() < 1e-8, "{x:?}");
        }
        r
    };
    let damped_exact = |i: &Iteration| i.hessian == HessianUsed::Exact && i.step_size < 1.0;
    let mut starts_with_damped_steps = 0;
    // Three starts whose plain solves take damped exact steps, one whose
    // solve takes none.
    for start in [
        [-1.2, 1.0, 1.5],
        [0.0, 0.0, 0.0],
        [0.5, -0.5, 2.0],
        [2.0, -1.0, 0.5],
    ] {
        let plain = solve(AfterDampedStep::TryExact, &start);
        // Every stand-in step of the plain solve paid a failed exact attempt.
        assert_eq!(plain.skipped_exact, 0);
        assert_eq!(
            plain.factorizations,
            plain.iterations + plain.projected_iterations
        );
        let damped = plain.history[..plain.history.len() - 1]
            .iter()
            .filter(|i| damped_exact(i))
            .count();
        let skipping = solve(AfterDampedStep::ConvexStandIn, &start);
        // Each iteration after a damped exact step used the stand-in without
        // an exact attempt; every other iteration tried the exact Hessian.
        let mut skips = 0;
        for w in skipping.history.windows(2) {
            if damped_exact(&w[0]) {
                assert_eq!(w[1].hessian, HessianUsed::Projected, "{skipping:?}");
                skips += 1;
            }
        }
        assert_eq!(skipping.skipped_exact, skips, "{skipping:?}");
        assert_eq!(
            skipping.factorizations,
            skipping.iterations + skipping.projected_iterations - skipping.skipped_exact
        );
        if damped > 0 {
            starts_with_damped_steps += 1;
            assert!(skips > 0, "{skipping:?}");
        }
    }
    assert!(
        starts_with_damped_steps >= 3,
        "the starts must give damped exact steps"
    );
    // An objective without a stand-in tries the exact Hessian (shifted) as
    // before: the option changes nothing there.
    let g = Rosenbrock(tridiagonal(3));
    let run = |after_damped_step| {
        let mut x = vec![-1.2, 1.0, 1.5];
        let opts = NewtonOptions {
            relative_tolerance: 1e-14,
            absolute_tolerance: 1e-12,
            after_damped_step,
            ..Default::default()
        };
        let r = minimize(&g, &mut x, &[], &opts, |_| {}).unwrap();
        let damped = r.history.iter().filter(|i| damped_exact(i)).count();
        (r.iterations, r.factorizations, r.skipped_exact, damped, x)
    };
    let plain = run(AfterDampedStep::TryExact);
    assert!(plain.3 > 0, "the start must give damped exact steps");
    assert_eq!(plain, run(AfterDampedStep::ConvexStandIn));
}

#[test]
fn a_first_step_on_the_stand_in_is_the_solve_after_a_failed_first_exact_attempt() {
    let f = GaussNewtonRosenbrock(Rosenbrock(tridiagonal(3)));
    let solve =
        |f: &dyn Fn(&mut [f64], &NewtonOptions) -> NewtonReport, first_step, start: &[f64]| {
            let mut x = start.to_vec();
            let opts = NewtonOptions {
                relative_tolerance: 1e-14,
                absolute_tolerance: 1e-12,
                first_step,
                ..Default::default()
            };
            let r = f(&mut x, &opts);
            (r, x)
        };
    let with_stand_in = |x: &mut [f64], o: &NewtonOptions| minimize(&f, x, &[], o, |_| {}).unwrap();
    let mut indefinite_starts = 0;
    for start in [
        [-1.2, 1.0, 1.5],
        [0.0, 0.0, 0.0],
        [0.5, -0.5, 2.0],
        [2.0, -1.0, 0.5],
    ] {
        let (plain, x_plain) = solve(&with_stand_in, FirstStep::TryExact, &start);
        let (first, x_first) = solve(&with_stand_in, FirstStep::ConvexStandIn, &start);
        assert!(
            plain.converged() && first.converged(),
            "{plain:?} {first:?}"
        );
        for v in x_plain.iter().chain(&x_first) {
            assert!((v - 1.0).abs() < 1e-8, "{x_plain:?} {x_first:?}");
        }
        // The first iteration took the stand-in without an exact attempt.
        assert_eq!(first.history[0].hessian, HessianUsed::Projected);
        assert_eq!(first.skipped_exact, plain.skipped_exact + 1, "{first:?}");
        if plain.history[0].hessian == HessianUsed::Projected {
            // Where that attempt fails, the same solve, one factorisation
            // fewer.
            indefinite_starts += 1;
            assert_eq!(first.history, plain.history);
            assert_eq!(first.factorizations + 1, plain.factorizations);
            assert_eq!(x_first, x_plain);
        }
    }
    assert!(
        (1..4).contains(&indefinite_starts),
        "the starts must include both kinds: {indefinite_starts}"
    );
    // An objective without a stand-in tries the exact Hessian as before.
    let g = Rosenbrock(tridiagonal(3));
    let exact_only = |x: &mut [f64], o: &NewtonOptions| minimize(&g, x, &[], o, |_| {}).unwrap();
    let (plain, x_plain) = solve(&exact_only, FirstStep::TryExact, &[-1.2, 1.0, 1.5]);
    let (first, x_first) = solve(&exact_only, FirstStep::ConvexStandIn, &[-1.2, 1.0, 1.5]);
    assert_eq!((first.history, first.skipped_exact), (plain.history, 0));
    assert_eq!(x_first, x_plain);
}

#[test]
fn infinite_trial_values_are_rejected() {
    let f = Barrier(tridiagonal(3));
    // Newton's first full step from x = 3 goes to x = 3 − 6 < 0 (value +∞).
    let mut x = vec![3.0, 0.2, 5.0];
    let r = minimize(&f, &mut x, &[], &NewtonOptions::default(), |_| {}).unwrap();
    assert!(r.converged());
    assert!(r.history[0].line_search_steps > 0);
    for v in &x {
        assert!((v - 1.0).abs() < 1e-8);
    }
}

/// `1 + ½ Σ λᵢ xᵢ²` (minimiser 0) with round-off `q = 1e-13` in its value
/// everywhere but at `low`: as at a point that a line search accepted on
/// the value's round-off, the other points' values come out `q` higher
/// (the gradient and Hessian exact). A sum of 10⁵ element energies is
/// resolved only to about `1e-13 · |f|`.
struct NoisyQuadratic {
    pattern: SymbolicSparseColMat<usize>,
    stiffness: Vec<f64>,
    low: Vec<f64>,
}

impl Objective for NoisyQuadratic {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.pattern.ncols()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        let exact = 1.0
            + 0.5
                * x.iter()
                    .zip(&self.stiffness)
                    .map(|(v, l)| l * v * v)
                    .sum::<f64>();
        Ok(if x == self.low.as_slice() {
            exact
        } else {
            exact + 1e-13
        })
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        for ((g, v), l) in g.iter_mut().zip(x).zip(&self.stiffness) {
            *g = l * v;
        }
        Ok(())
    }
    fn hessian(&self, _: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        h.val_mut().fill(0.0);
        for (i, &l) in self.stiffness.iter().enumerate() {
            set(h, i, i, l);
        }
        Ok(())
    }
}

/// Issue 4 (FAUST `tr_reg_003 → tr_reg_025`): a stiff direction whose
/// gradient is far above the tolerance while the step's decrease is below
/// the value's round-off. The full Newton step must be judged by the
/// gradient norm; judged by Armijo alone every trial fails.
#[test]
fn issue_4_steps_below_the_value_resolution_are_judged_by_the_gradient() {
    // |∇f| = 9e-3; the Newton step's decrease ½ λ x² = 4.05e-14 is below
    // the round-off, and its prediction −∇fᵀd = 8.1e-14 above 64 ε |f|.
    let start = vec![0.0, 0.0, 9e-12];
    let f = NoisyQuadratic {
        pattern: tridiagonal(3),
        stiffness: vec![1.0, 1e3, 1e9],
        low: start.clone(),
    };
    let opts = NewtonOptions {
        absolute_tolerance: 1e-12,
        ..Default::default()
    };
    let mut x = start.clone();
    let r = minimize(&f, &mut x, &[], &opts, |_| {}).unwrap();
    assert_eq!(r.termination, Termination::Converged, "{r:?}");
    assert_eq!(r.iterations, 1);
    assert_eq!(r.history[0].step_size, 1.0);
    assert!(x.iter().all(|v| v.abs() < 1e-20), "{x:?}");

    // Taken as resolved to 64 ε (the rule before): no trial step passes.
    let strict = NewtonOptions {
        value_resolution: 64.0 * f64::EPSILON,
        ..opts
    };
    let mut x = start.clone();
    let r = minimize(&f, &mut x, &[], &strict, |_| {}).unwrap();
    assert_eq!(r.termination, Termination::LineSearchFailed, "{r:?}");
    assert_eq!(x, start);
}

/// `1 + ½ |x|²` whose value comes out `1e-13` low (round-off) wherever
/// `x₀ > 0`, exact elsewhere; its Hessian is reported as
/// `hessian_scale · I` (below 1: too soft, the Newton step overshoots),
/// and its relaxation, if any, moves `x₀` by `relax_by`.
struct RoundOffQuadratic {
    pattern: SymbolicSparseColMat<usize>,
    start: Vec<f64>,
    hessian_scale: f64,
    relax_by: Option<f64>,
}

impl RoundOffQuadratic {
    fn new(start: Vec<f64>, hessian_scale: f64, relax_by: Option<f64>) -> Self {
        Self {
            pattern: tridiagonal(start.len()),
            start,
            hessian_scale,
            relax_by,
        }
    }

    fn options(&self) -> NewtonOptions {
        NewtonOptions {
            absolute_tolerance: 1e-9,
            local_relaxation: if self.relax_by.is_some() {
                LocalRelaxation::STIFF_VERTICES
            } else {
                LocalRelaxation::NEVER
            },
            ..Default::default()
        }
    }
}

impl Objective for RoundOffQuadratic {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.start.len()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        let exact = 1.0 + 0.5 * x.iter().map(|v| v * v).sum::<f64>();
        Ok(if x[0] > 0.0 { exact - 1e-13 } else { exact })
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        g.copy_from_slice(x);
        Ok(())
    }
    fn hessian(&self, _: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        h.val_mut().fill(0.0);
        for i in 0..self.start.len() {
            set(h, i, i, self.hessian_scale);
        }
        Ok(())
    }
    fn relax(
        &self,
        x: &mut [f64],
        _gradient: &mut [f64],
        _fixed: &[usize],
        _options: &LocalRelaxation,
    ) -> Result<Relaxed, NoError> {
        match self.relax_by {
            Some(d) => {
                x[0] += d;
                Ok(Relaxed::Moved)
            }
            None => Ok(Relaxed::Unchanged),
        }
    }
}

/// Issue 4 (FAUST `tr_reg_000 → tr_reg_095`, `K = 8`): at `|∇E| = 1e-6`,
/// within 1000× the tolerance, a full step passed Armijo on the value's
/// round-off and raised `|∇E|` to `8.8e-6`, and five more iterations
/// crawled back. Below the value's resolution the gradient norm alone must
/// judge the step sizes.
#[test]
fn issue_4_a_step_that_passes_armijo_on_round_off_but_raises_the_gradient_is_rejected() {
    // The Hessian a quarter of the true one: the full step goes from x to
    // −3x (|∇f| tripled), half of it to −x (the same), a quarter to 0.
    let start = vec![-1e-7, 0.0, 0.0];
    let f = RoundOffQuadratic::new(start.clone(), 0.25, None);
    let opts = f.options();
    // The full step passes Armijo: its predicted decrease 4e-14 is below
    // the resolution, and its value came out lower by round-off.
    let full = [3e-7, 0.0, 0.0];
    let (f0, f1) = (f.value(&start).unwrap(), f.value(&full).unwrap());
    let slope = -4.0 * 1e-14;
    assert!(-slope <= opts.value_resolution * f0);
    assert!(f1 <= f0 + opts.armijo * slope, "{f1} vs {f0}");
    let mut x = start.clone();
    let r = minimize(&f, &mut x, &[], &opts, |_| {}).unwrap();
    assert_eq!(r.termination, Termination::Converged, "{r:?}");
    assert_eq!(r.iterations, 1);
    assert_eq!(r.history[0].step_size, 0.25);
    assert_eq!(x, vec![0.0; 3]);
}

/// Issue 4 (the same run): the local relaxation after a step lowered `E`
/// by round-off only and raised `|∇E|` up to 17-fold. A relaxation whose
/// decrease is within the value's resolution is kept only if it does not
/// raise the gradient norm.
#[test]
fn issue_4_a_relaxation_that_lowers_f_by_round_off_but_raises_the_gradient_is_undone() {
    // The exact Newton step lands on 0; relaxing x₀ by 1e-7 then lowers
    // the value by round-off (1e-13 against ½·1e-14) and raises |∇f| from
    // 0 to 1e-7, above the tolerance 1e-9.
    let start = vec![-1e-7, 0.0, 0.0];
    let f = RoundOffQuadratic::new(start.clone(), 1.0, Some(1e-7));
    let (at_zero, relaxed) = (
        f.value(&[0.0; 3]).unwrap(),
        f.value(&[1e-7, 0.0, 0.0]).unwrap(),
    );
    assert!(relaxed < at_zero);
    let mut x = start.clone();
    let r = minimize(&f, &mut x, &[], &f.options(), |_| {}).unwrap();
    assert_eq!(r.termination, Termination::Converged, "{r:?}");
    assert_eq!((r.iterations, r.relaxations), (1, 0), "{r:?}");
    assert_eq!(x, vec![0.0; 3]);
    // A relaxation that lowers f by more than the round-off is still kept
    // (a Hessian twice the true one: each step halves x₀, and relaxing it
    // by +1e-3 helps while x₀ < −1e-3).
    let f = RoundOffQuadratic::new(vec![-1e-2, 0.0, 0.0], 2.0, Some(1e-3));
    let mut x = f.start.clone();
    let r = minimize(&f, &mut x, &[], &f.options(), |_| {}).unwrap();
    assert!(r.converged_to_round_off(), "{r:?}");
    assert!(r.history[0].relaxed && r.history[1].relaxed, "{r:?}");
}

#[test]
fn fixed_dofs_stay_put() {
    let f = Barrier(tridiagonal(4));
    let mut x = vec![2.0, 0.5, 3.0, 0.7];
    let opts = NewtonOptions {
        absolute_tolerance: 1e-9,
        ..Default::default()
    };
    let r = minimize(&f, &mut x, &[2], &opts, |_| {}).unwrap();
    // The full gradient cannot vanish (DOF 2 is held away from 1): the solve
    // ends when no decrease is possible, with the free DOFs at 1.
    assert_ne!(r.termination, Termination::Converged);
    assert_eq!(x[2], 3.0);
    for i in [0, 1, 3] {
        assert!((x[i] - 1.0).abs() < 1e-8, "{x:?}");
    }
}

#[test]
fn infeasible_start_and_bad_dimensions_are_errors() {
    let f = Barrier(tridiagonal(2));
    let mut x = vec![-1.0, 1.0];
    assert!(matches!(
        minimize(&f, &mut x, &[], &NewtonOptions::default(), |_| {}),
        Err(NewtonError::InfeasibleStart(_))
    ));
    let mut x = vec![1.0; 3];
    assert!(matches!(
        minimize(&f, &mut x, &[], &NewtonOptions::default(), |_| {}),
        Err(NewtonError::Dimension(_))
    ));
}

/// `A = tridiag(off, diag, off)` on `tridiagonal(n)`.
fn tridiagonal_matrix(n: usize, diag: f64, off: f64) -> SparseColMat<usize, f64> {
    let p = tridiagonal(n);
    let mut a = SparseColMat::new(p.clone(), vec![0.0; p.row_idx().len()]);
    for c in 0..n {
        set(&mut a, c, c, diag + c as f64 * 0.1);
        if c + 1 < n {
            set(&mut a, c + 1, c, off);
            set(&mut a, c, c + 1, off);
        }
    }
    a
}

#[test]
fn shifted_cholesky_reuses_its_storage_across_factorizations() {
    let n = 40;
    let mut chol = ShiftedCholesky::new(&tridiagonal(n), &[3]).unwrap();
    let rhs: Vec<f64> = (0..n)
        .map(|i| if i == 3 { 0.0 } else { (i as f64).sin() })
        .collect();
    // Two positive definite matrices, an indefinite one between them: each
    // solve must use its own matrix, not what the storage held before.
    let mut indefinite = 0;
    for (diag, off) in [(4.0, 1.0), (1.0, 3.0), (2.5, -1.2)] {
        let a = tridiagonal_matrix(n, diag, off);
        match chol.factorize(&a, 0.0) {
            Err(FactorizationError::NotPositiveDefinite { .. }) => {
                assert_eq!(diag, 1.0, "only tridiag(3, 1, 3) is indefinite");
                indefinite += 1;
                continue;
            }
            r => r.unwrap(),
        }
        let mut x = rhs.clone();
        chol.solve_in_place(&mut x);
        assert_eq!(x[3], 0.0);
        // Residual on the free rows of A with row/column 3 removed.
        let mut ax = vec![0.0; n];
        let mut pinned = x.clone();
        pinned[3] = 0.0;
        sparse_mul_into(&a, &pinned, &mut ax);
        for i in (0..n).filter(|&i| i != 3) {
            assert!(
                (ax[i] - rhs[i]).abs() < 1e-12,
                "row {i}: {} vs {}",
                ax[i],
                rhs[i]
            );
        }
    }
    assert_eq!(indefinite, 1);
}

/// Solves `a x = rhs` on the free DOFs by block-Jacobi CG (preconditioner
/// solved in `precision`, the blocks eliminated as `elimination` says) and
/// by Cholesky.
fn cg_and_cholesky(
    a: &SparseColMat<usize, f64>,
    fixed: &[usize],
    blocks: usize,
    shift: f64,
    tolerance: f64,
    precision: SolvePrecision,
    elimination: BlockElimination,
) -> (Vec<f64>, Vec<f64>, CgReport) {
    let n = a.ncols();
    let rhs: Vec<f64> = (0..n)
        .map(|i| {
            if fixed.contains(&i) {
                0.0
            } else {
                (1.3 * i as f64).sin()
            }
        })
        .collect();
    let pattern = a.symbolic().to_owned().unwrap();
    let mut cg = BlockJacobiCg::new(&pattern, fixed, blocks, precision, elimination).unwrap();
    cg.factorize(a, shift).unwrap();
    let mut x = rhs.clone();
    let report = cg.solve_in_place(a, &mut x, tolerance, 1000).unwrap();
    // Entries of the right-hand side at the fixed DOFs are taken as zero.
    let mut nonzero_at_fixed = rhs.clone();
    for &p in fixed {
        nonzero_at_fixed[p] = 7.0;
    }
    cg.solve_in_place(a, &mut nonzero_at_fixed, tolerance, 1000)
        .unwrap();
    assert_eq!(nonzero_at_fixed, x);
    let mut chol = ShiftedCholesky::new(&pattern, fixed).unwrap();
    chol.factorize(a, shift).unwrap();
    let mut y = rhs;
    chol.solve_in_place(&mut y);
    (x, y, report)
}

#[test]
fn block_jacobi_cg_agrees_with_cholesky_on_the_shifted_pinned_system() {
    let a = tridiagonal_matrix(40, 2.2, -1.0);
    let fixed = [3, 25];
    for (precision, elimination) in [
        (SolvePrecision::Double, BlockElimination::Nothing),
        (SolvePrecision::Single, BlockElimination::Nothing),
        (SolvePrecision::Double, BlockElimination::AlternateBlocks),
        (SolvePrecision::Single, BlockElimination::AlternateBlocks),
    ] {
        for shift in [0.0, 0.5] {
            let (x, y, report) =
                cg_and_cholesky(&a, &fixed, 4, shift, 1e-12, precision, elimination);
            assert!(report.relative_residual <= 1e-12, "{report:?}");
            assert!(
                report.iterations > 1 && report.iterations <= 40,
                "{report:?}"
            );
            let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..40 {
                assert!(
                    (x[i] - y[i]).abs() <= 1e-9 * scale,
                    "{precision:?}, {elimination:?}, shift {shift}, DOF {i}: {} vs {}",
                    x[i],
                    y[i]
                );
            }
            assert_eq!((x[3], x[25]), (0.0, 0.0));
        }
        // A loose tolerance stops early, at the residual asked for.
        let (_, _, loose) = cg_and_cholesky(&a, &fixed, 4, 0.0, 1e-2, precision, elimination);
        let (_, _, tight) = cg_and_cholesky(&a, &fixed, 4, 0.0, 1e-12, precision, elimination);
        assert!(loose.relative_residual <= 1e-2 && loose.iterations < tight.iterations);
    }
    // One exact block is the inverse: one iteration.
    let (_, _, one) = cg_and_cholesky(
        &a,
        &fixed,
        1,
        0.0,
        1e-12,
        SolvePrecision::Double,
        BlockElimination::AlternateBlocks,
    );
    assert_eq!(one.iterations, 1, "{one:?}");
}

#[test]
fn diagonal_blocks_of_one_pattern_share_one_symbolic_analysis() {
    // tridiag(40) in 4 blocks: every 10 × 10 block is tridiagonal.
    let cg = BlockJacobiCg::new(
        &tridiagonal(40),
        &[3],
        4,
        SolvePrecision::Double,
        BlockElimination::AlternateBlocks,
    )
    .unwrap();
    assert_eq!(cg.distinct_analyses(), 1);
    // The same pattern with the couplings inside DOFs 10..20 removed: that
    // block is diagonal, the other three tridiagonal, so two analyses.
    let n: usize = 40;
    let inside = |r: usize, c: usize| (10..20).contains(&r) && (10..20).contains(&c);
    let mut col_ptr = vec![0];
    let mut rows = Vec::new();
    for c in 0..n {
        rows.extend((c.saturating_sub(1)..(c + 2).min(n)).filter(|&r| r == c || !inside(r, c)));
        col_ptr.push(rows.len());
    }
    let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
    let cg = BlockJacobiCg::new(
        &pattern,
        &[3],
        4,
        SolvePrecision::Double,
        BlockElimination::AlternateBlocks,
    )
    .unwrap();
    assert_eq!(cg.distinct_analyses(), 2);
    // Each block is still factorised from its own values: CG agrees with
    // the Cholesky solve of the whole matrix.
    let mut a = SparseColMat::new(pattern.clone(), vec![0.0; pattern.row_idx().len()]);
    for c in 0..n {
        set(&mut a, c, c, 2.2 + 0.1 * c as f64);
        if c + 1 < n && !inside(c, c + 1) {
            set(&mut a, c + 1, c, -1.0);
            set(&mut a, c, c + 1, -1.0);
        }
    }
    for blocks in [4, 2] {
        let (x, y, report) = cg_and_cholesky(
            &a,
            &[3],
            blocks,
            0.0,
            1e-12,
            SolvePrecision::Double,
            BlockElimination::AlternateBlocks,
        );
        assert!(report.relative_residual <= 1e-12, "{report:?}");
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, (xi, yi)) in x.iter().zip(&y).enumerate() {
            assert!(
                (xi - yi).abs() <= 1e-9 * scale,
                "{blocks} blocks, DOF {i}: {xi} vs {yi}"
            );
        }
    }
    // Two solvers sharing an analysis factorise and solve independently.
    let first = ShiftedCholesky::new(&tridiagonal(n), &[]).unwrap();
    let mut solvers = [
        first.with_same_pattern(&[]).unwrap(),
        first.with_same_pattern(&[5]).unwrap(),
    ];
    assert!(solvers[0].shares_analysis_with(&first) && solvers[1].shares_analysis_with(&first));
    let matrices = [
        tridiagonal_matrix(n, 4.0, 1.0),
        tridiagonal_matrix(n, 2.5, -1.2),
    ];
    for (s, m) in solvers.iter_mut().zip(&matrices) {
        s.factorize(m, 0.0).unwrap();
    }
    for (fixed, (s, m)) in [None, Some(5)]
        .into_iter()
        .zip(solvers.iter_mut().zip(&matrices))
    {
        let rhs: Vec<f64> = (0..n)
            .map(|i| {
                if Some(i) == fixed {
                    0.0
                } else {
                    (0.9 * i as f64).cos()
                }
            })
            .collect();
        let mut x = rhs.clone();
        s.solve_in_place(&mut x);
        if let Some(p) = fixed {
            x[p] = 0.0;
        }
        let mut ax = vec![0.0; n];
        sparse_mul_into(m, &x, &mut ax);
        for i in (0..n).filter(|&i| Some(i) != fixed) {
            assert!(
                (ax[i] - rhs[i]).abs() < 1e-12,
                "row {i}: {} vs {}",
                ax[i],
                rhs[i]
            );
        }
    }
}

/// `D^{1/2} tridiag(2.2, −1) D^{1/2}` with `D` log-spaced over eight
/// decades: condition number ≈ 10⁹, like the shell Hessians of meshes
/// with small triangles.
fn graded_tridiagonal_matrix(n: usize) -> SparseColMat<usize, f64> {
    let d: Vec<f64> = (0..n)
        .map(|i| 10f64.powf(8.0 * i as f64 / (n - 1) as f64))
        .collect();
    let mut a = tridiagonal_matrix(n, 2.2, -1.0);
    let p = a.symbolic().to_owned().unwrap();
    for c in 0..n {
        for k in p.col_ptr()[c]..p.col_ptr()[c + 1] {
            let r = p.row_idx()[k];
            a.val_mut()[k] *= (d[r] * d[c]).sqrt();
        }
    }
    a
}

#[test]
fn block_jacobi_cg_with_a_single_precision_preconditioner_converges_on_an_ill_conditioned_matrix() {
    let a = graded_tridiagonal_matrix(60);
    for elimination in [BlockElimination::Nothing, BlockElimination::AlternateBlocks] {
        let (x_double, y, double) =
            cg_and_cholesky(&a, &[7], 6, 0.0, 1e-12, SolvePrecision::Double, elimination);
        let (x_single, _, single) =
            cg_and_cholesky(&a, &[7], 6, 0.0, 1e-12, SolvePrecision::Single, elimination);
        assert!(double.relative_residual <= 1e-12, "{double:?}");
        assert!(single.relative_residual <= 1e-12, "{single:?}");
        // Rounding the preconditioner costs at most a few iterations.
        assert!(
            single.iterations <= double.iterations + 3,
            "{single:?} vs {double:?}"
        );
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (i, ((xd, xs), yc)) in x_double.iter().zip(&x_single).zip(&y).enumerate() {
            // cond ≈ 1e9: a residual of 1e-12 bounds the error by ≈ 1e-3.
            assert!(
                (xd - yc).abs() <= 1e-3 * scale && (xs - yc).abs() <= 1e-3 * scale,
                "{elimination:?}, DOF {i}: {xd} / {xs} vs {yc}"
            );
        }
    }
}

#[test]
fn single_precision_solves_round_to_f32_and_fall_back_to_f64_outside_its_range() {
    let n = 30;
    let rhs: Vec<f64> = (0..n).map(|i| (0.7 * i as f64).cos()).collect();
    let solve = |a: &SparseColMat<usize, f64>, precision, rhs: &[f64]| {
        let mut c = ShiftedCholesky::new(&a.symbolic().to_owned().unwrap(), &[]).unwrap();
        c.set_solve_precision(precision);
        c.factorize(a, 0.0).unwrap();
        let mut x = rhs.to_vec();
        c.solve_in_place(&mut x);
        (x, c.solves_in_single())
    };
    let max_difference = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    };
    let a = tridiagonal_matrix(n, 2.2, -1.0);
    let (double, in_single) = solve(&a, SolvePrecision::Double, &rhs);
    assert!(!in_single);
    let (single, in_single) = solve(&a, SolvePrecision::Single, &rhs);
    assert!(in_single);
    let scale = double.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let error = max_difference(&single, &double);
    // cond ≈ 20: f32 rounding (6e-8) shows, far below 1e-5.
    assert!(error > 0.0 && error <= 1e-5 * scale, "{error:e} vs {scale}");
    // A right-hand side below the f32 range is scaled, not flushed to 0.
    let tiny: Vec<f64> = rhs.iter().map(|v| v * 1e-50).collect();
    let (tiny_single, _) = solve(&a, SolvePrecision::Single, &tiny);
    let error = max_difference(
        &tiny_single,
        &double.iter().map(|v| v * 1e-50).collect::<Vec<_>>(),
    );
    assert!(error <= 1e-5 * scale * 1e-50, "{error:e}");
    // A factor beyond the f32 range (entries ≈ 1e40) is solved in f64.
    let mut huge = a.clone();
    huge.val_mut().iter_mut().for_each(|v| *v *= 1e80);
    let (huge_double, _) = solve(&huge, SolvePrecision::Double, &rhs);
    let (huge_single, in_single) = solve(&huge, SolvePrecision::Single, &rhs);
    assert!(!in_single);
    assert_eq!(huge_single, huge_double);
}

#[test]
fn with_preconditioner_sets_only_the_preconditioner_precision() {
    assert_eq!(
        LinearSolver::BLOCK_JACOBI_CG.with_preconditioner(SolvePrecision::Double),
        LinearSolver::BlockJacobiCg {
            max_forcing: 0.1,
            max_iterations: 50,
            preconditioner: SolvePrecision::Double,
            elimination: BlockElimination::AlternateBlocks,
        }
    );
    assert_eq!(
        LinearSolver::Cholesky.with_preconditioner(SolvePrecision::Single),
        LinearSolver::Cholesky
    );
}

/// `tridiag(0.9, 1, 0.9)` of size `n`: definite diagonal blocks of any
/// size up to 2, an indefinite matrix (`λ_min ≈ 1 − 1.8 cos(π/(n+1))`).
fn definite_blocks_indefinite_matrix(n: usize) -> SparseColMat<usize, f64> {
    let p = tridiagonal(n);
    let mut a = SparseColMat::new(p.clone(), vec![0.0; p.row_idx().len()]);
    for c in 0..n {
        set(&mut a, c, c, 1.0);
        if c + 1 < n {
            set(&mut a, c + 1, c, 0.9);
            set(&mut a, c, c + 1, 0.9);
        }
    }
    a
}

/// `(1, −1, 1, −1, …)`: close to the eigenvector of the smallest
/// eigenvalue of [`definite_blocks_indefinite_matrix`].
fn alternating(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect()
}

#[test]
fn block_jacobi_cg_reports_indefinite_matrices_with_definite_blocks() {
    // tridiag(0.9, 1, 0.9): every 2 × 2 diagonal block is positive
    // definite, the matrix is not (λ_min ≈ 1 − 1.8 cos(π/41) < 0), and the
    // alternating right-hand side shows it at the first CG iteration.
    let n = 40;
    let (p, a) = (tridiagonal(n), definite_blocks_indefinite_matrix(n));
    let mut cg = BlockJacobiCg::new(
        &p,
        &[],
        20,
        SolvePrecision::Double,
        BlockElimination::Nothing,
    )
    .unwrap();
    cg.factorize(&a, 0.0).unwrap();
    let mut x = alternating(n);
    assert!(matches!(
        cg.solve_in_place(&a, &mut x, 1e-10, 100),
        Err(FactorizationError::NegativeCurvature { iteration: 1 })
    ));
    // The reduced system of an indefinite matrix with definite even blocks
    // is indefinite too (inertia of the Schur complement).
    let mut reduced = BlockJacobiCg::new(
        &p,
        &[],
        20,
        SolvePrecision::Double,
        BlockElimination::AlternateBlocks,
    )
    .unwrap();
    reduced.factorize(&a, 0.0).unwrap();
    let mut x = alternating(n);
    let outcome = reduced.solve_in_place(&a, &mut x, 1e-10, 100);
    assert!(
        matches!(outcome, Err(FactorizationError::NegativeCurvature { .. })),
        "{outcome:?}"
    );
    // 4 × 4 blocks of tridiag(3, 1, 3) are indefinite themselves.
    let b = tridiagonal_matrix(n, 1.0, 3.0);
    let mut cg = BlockJacobiCg::new(
        &p,
        &[],
        10,
        SolvePrecision::Single,
        BlockElimination::AlternateBlocks,
    )
    .unwrap();
    assert!(matches!(
        cg.factorize(&b, 0.0),
        Err(FactorizationError::NotPositiveDefinite { .. })
    ));
    assert!(
        BlockJacobiCg::new(
            &p,
            &[],
            3,
            SolvePrecision::Double,
            BlockElimination::AlternateBlocks
        )
        .is_err(),
        "3 does not divide 40"
    );
}

/// An objective seen as `blocks` diagonal blocks.
struct Blocked<O>(O, usize);

impl<O: Objective> Objective for Blocked<O> {
    type Error = O::Error;
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        self.0.hessian_pattern()
    }
    fn value(&self, x: &[f64]) -> Result<f64, Self::Error> {
        self.0.value(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), Self::Error> {
        self.0.gradient(x, g)
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), Self::Error> {
        self.0.hessian(x, h)
    }
    fn convex_hessian(
        &self,
        x: &[f64],
        h: &mut SparseColMat<usize, f64>,
    ) -> Result<bool, Self::Error> {
        self.0.convex_hessian(x, h)
    }
    fn diagonal_blocks(&self) -> usize {
        self.1
    }
}

#[test]
fn inexact_newton_with_block_jacobi_cg_minimises_rosenbrock() {
    // Two blocks of one unknown: CG couples them, Jacobi preconditions.
    let objective = Blocked(GaussNewtonRosenbrock(Rosenbrock(tridiagonal(2))), 2);
    let opts = NewtonOptions {
        relative_tolerance: 1e-14,
        absolute_tolerance: 1e-12,
        linear_solver: LinearSolver::BLOCK_JACOBI_CG,
        ..Default::default()
    };
    let mut x = vec![-1.2, 1.0];
    let report = minimize(&objective, &mut x, &[], &opts, |_| {}).unwrap();
    assert!(report.converged(), "{report:?}");
    assert!(
        (x[0] - 1.0).abs() < 1e-8 && (x[1] - 1.0).abs() < 1e-8,
        "{x:?}"
    );
    assert!(report.linear_iterations >= report.iterations, "{report:?}");
    assert_eq!(
        report.linear_iterations,
        report
            .history
            .iter()
            .map(|i| i.linear_iterations)
            .sum::<usize>()
    );
}

/// Rosenbrock in three unknowns from `(−0.5, 1, 1)`, solved with `options`
/// to a relative 1e-14 (absolute 1e-12); it converges to `(1, 1, 1)`.
fn rosenbrock_3_to_its_minimum(options: NewtonOptions) -> NewtonReport {
    let options = NewtonOptions {
        relative_tolerance: 1e-14,
        absolute_tolerance: 1e-12,
        ..options
    };
    let mut x = vec![-0.5, 1.0, 1.0];
    let f = Rosenbrock(tridiagonal(3));
    let r = minimize(&f, &mut x, &[], &options, |_| {}).unwrap();
    assert!(r.converged(), "{r:?}");
    for v in &x {
        assert!((v - 1.0).abs() < 1e-8, "{x:?}");
    }
    r
}

/// Lazy Newton: with [`HessianReuse::AFTER_FAST_STEPS`] some steps reuse the
/// last factorised exact Hessian (each right after a full exact step that
/// halved the gradient), fewer factorisations are needed, and the solve
/// reaches the same minimiser; reusing without limit (every step a chord
/// step) still converges, the line search's rejections retried with a
/// fresh matrix.
#[test]
fn reused_hessians_save_factorisations_and_reach_the_same_minimiser() {
    let solve = |reuse: HessianReuse| {
        rosenbrock_3_to_its_minimum(NewtonOptions {
            hessian_reuse: reuse,
            ..Default::default()
        })
    };
    let fresh = solve(HessianReuse::NEVER);
    assert_eq!(fresh.reused_hessians, 0);
    assert!(fresh.history.iter().all(|i| !i.reused));
    let lazy = solve(HessianReuse::AFTER_FAST_STEPS);
    assert!(lazy.reused_hessians > 0, "{lazy:?}");
    assert_eq!(
        lazy.reused_hessians,
        lazy.history.iter().filter(|i| i.reused).count()
    );
    // Rosenbrock from this start: 37 factorisations fresh, 36 lazy (9
    // steps reused, 4 more iterations).
    assert!(
        lazy.factorizations < fresh.factorizations,
        "{} vs {}",
        lazy.factorizations,
        fresh.factorizations
    );
    for w in lazy.history.windows(2) {
        if w[1].reused {
            assert!(!w[0].reused, "at most one reuse in a row");
            assert_eq!(w[0].hessian, HessianUsed::Exact);
            assert_eq!(w[0].step_size, 1.0);
        }
    }
    let chords = solve(HessianReuse {
        max_consecutive: usize::MAX,
        contraction: 0.999,
    });
    assert!(chords.reused_hessians > lazy.reused_hessians, "{chords:?}");
}

/// Issue 4: where the last full exact step's rate of convergence says one
/// fresh Newton step ends the solve (`g³ ≤ tol · g₋²`),
/// [`FinishingStep::FreshExact`] takes a fresh Hessian instead of the reuse
/// that step earned ([`FinishingStep::AsUsual`] reuses it), and ends the
/// solve in no more iterations.
#[test]
fn issue_4_a_finishing_step_takes_a_fresh_hessian_where_a_reuse_was_earned() {
    let solve = |finishing_step| {
        rosenbrock_3_to_its_minimum(NewtonOptions {
            hessian_reuse: HessianReuse::AFTER_FAST_STEPS,
            finishing_step,
            ..Default::default()
        })
    };
    // Whether iteration `i` (0-based) reused a matrix after a step whose
    // rate predicted the end.
    let reused_after_a_finishing_rate = |r: &NewtonReport, i: usize| {
        let step = &r.history[i - 1];
        let before = match i {
            1 => r.initial_gradient_norm,
            _ => r.history[i - 2].gradient_norm,
        };
        r.history[i].reused
            && step.hessian == HessianUsed::Exact
            && step.shift == 0.0
            && step.step_size == 1.0
            && step.gradient_norm.powi(3) <= r.tolerance * before * before
    };
    let usual = solve(FinishingStep::AsUsual);
    let finishing = solve(FinishingStep::FreshExact);
    let count = |r: &NewtonReport| {
        (1..r.history.len())
            .filter(|&i| reused_after_a_finishing_rate(r, i))
            .count()
    };
    assert!(
        count(&usual) > 0,
        "the start never meets the rule: {usual:?}"
    );
    assert_eq!(count(&finishing), 0, "{finishing:?}");
    assert!(
        finishing.iterations < usual.iterations,
        "{} vs {}",
        finishing.iterations,
        usual.iterations
    );
}

/// Rosenbrock whose relaxation moves `x[which]` by `delta`, or relaxes
/// `x[which]` exactly (`delta = None`: the minimiser of the one-dimensional
/// quadratic model), and records the fixed DOFs it was given.
struct Relaxing {
    f: Rosenbrock,
    which: usize,
    delta: Option<f64>,
    fixed_seen: std::cell::RefCell<Vec<usize>>,
    /// Whether a move reports the value change and updates the gradient
    /// itself ([`Relaxed::Updated`]) instead of [`Relaxed::Moved`].
    updates: bool,
}

impl Objective for Relaxing {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.f.dim()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        self.f.hessian_pattern()
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        self.f.value(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        self.f.gradient(x, g)
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        self.f.hessian(x, h)
    }
    fn relax(
        &self,
        x: &mut [f64],
        gradient: &mut [f64],
        fixed: &[usize],
        _options: &LocalRelaxation,
    ) -> Result<Relaxed, NoError> {
        *self.fixed_seen.borrow_mut() = fixed.to_vec();
        let before = self.f.value(x)?;
        match self.delta {
            Some(d) => x[self.which] += d,
            None => {
                if relax_dofs(&self.f, x, &[self.which], &LocalRelaxation::STIFF_VERTICES)? == 0 {
                    return Ok(Relaxed::Unchanged);
                }
            }
        }
        if !self.updates {
            return Ok(Relaxed::Moved);
        }
        self.f.gradient(x, gradient)?;
        Ok(Relaxed::Updated {
            value_change: self.f.value(x)? - before,
        })
    }
}

#[test]
fn a_relaxation_that_raises_f_is_undone_and_one_that_lowers_it_is_kept() {
    let start = vec![-0.5, 1.0, 1.0];
    let opts = NewtonOptions {
        relative_tolerance: 1e-12,
        ..Default::default()
    };
    let mut plain = start.clone();
    let r0 = minimize(&Rosenbrock(tridiagonal(3)), &mut plain, &[], &opts, |_| {}).unwrap();
    let on = NewtonOptions {
        local_relaxation: LocalRelaxation::STIFF_VERTICES,
        ..opts
    };
    // Pushing x₂ away by 10 raises f at every iterate: always undone, so
    // the solve is the plain one.
    let raising = Relaxing {
        f: Rosenbrock(tridiagonal(3)),
        which: 2,
        delta: Some(10.0),
        fixed_seen: Default::default(),
        updates: false,
    };
    let mut x = start.clone();
    let r = minimize(&raising, &mut x, &[0], &on, |_| {}).unwrap();
    assert_eq!(r.relaxations, 0);
    assert!(r.history.iter().all(|it| !it.relaxed));
    assert_eq!(*raising.fixed_seen.borrow(), vec![0]);
    let mut y = start.clone();
    let r1 = minimize(&Rosenbrock(tridiagonal(3)), &mut y, &[0], &opts, |_| {}).unwrap();
    assert_eq!((x, r.iterations), (y, r1.iterations));
    // Relaxing x₂ exactly after each step is kept, and the solve still
    // converges to the minimiser.
    let exact = Relaxing {
        delta: None,
        ..raising
    };
    let mut z = start.clone();
    let r = minimize(&exact, &mut z, &[], &on, |_| {}).unwrap();
    assert!(r.converged(), "{r:?}");
    assert!(r.relaxations > 0);
    assert_eq!(
        r.relaxations,
        r.history.iter().filter(|it| it.relaxed).count()
    );
    for (a, b) in z.iter().zip(&plain) {
        assert!((a - b).abs() < 1e-8, "{z:?} vs {plain:?}");
    }
    assert!(r0.converged());
}

/// `f(a, b) = ½ a² + k (b − a²)²`: a smooth problem in `a` with a stiff
/// DOF `b` bent along the valley `b = a²`, which the relaxation follows
/// exactly (`b ← a²`, the minimum over `b`).
struct Valley {
    k: f64,
    pattern: SymbolicSparseColMat<usize>,
}

impl Objective for Valley {
    type Error = NoError;
    fn dim(&self) -> usize {
        2
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        let bend = x[1] - x[0] * x[0];
        Ok(0.5 * x[0] * x[0] + self.k * bend * bend)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        let bend = x[1] - x[0] * x[0];
        g[0] = x[0] - 4.0 * self.k * x[0] * bend;
        g[1] = 2.0 * self.k * bend;
        Ok(())
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        let bend = x[1] - x[0] * x[0];
        h.val_mut().fill(0.0);
        set(
            h,
            0,
            0,
            1.0 - 4.0 * self.k * bend + 8.0 * self.k * x[0] * x[0],
        );
        set(h, 0, 1, -4.0 * self.k * x[0]);
        set(h, 1, 0, -4.0 * self.k * x[0]);
        set(h, 1, 1, 2.0 * self.k);
        Ok(())
    }
    fn relax(
        &self,
        x: &mut [f64],
        gradient: &mut [f64],
        _fixed: &[usize],
        _options: &LocalRelaxation,
    ) -> Result<Relaxed, NoError> {
        let before = self.value(x)?;
        if x[1] == x[0] * x[0] {
            return Ok(Relaxed::Unchanged);
        }
        x[1] = x[0] * x[0];
        self.gradient(x, gradient)?;
        Ok(Relaxed::Updated {
            value_change: self.value(x)? - before,
        })
    }
}

/// The Newton step from `(1, 1)` on [`Valley`] with `k = 100` is `(−1,
/// −2)`: exact in `a`, but it leaves the valley, to `f(0, −1) = 100`
/// against `f(1, 1) = ½`. Judged at its relaxed trial point `(0, 0)`
/// (up to round-off)
/// (`RelaxationPoint::EveryTrialPoint`) the full step lands on the
/// minimum; judged as the model made it, the line search backtracks.
#[test]
fn issue_4_a_relaxed_trial_point_is_judged_relaxed() {
    let valley = Valley {
        k: 100.0,
        pattern: tridiagonal(2),
    };
    let solve = |at| {
        let options = NewtonOptions {
            relative_tolerance: 1e-12,
            local_relaxation: LocalRelaxation {
                at,
                ..LocalRelaxation::STIFF_VERTICES
            },
            ..Default::default()
        };
        let mut x = vec![1.0, 1.0];
        let report = minimize(&valley, &mut x, &[], &options, |_| {}).unwrap();
        (x, report)
    };
    let (x, trials) = solve(RelaxationPoint::EveryTrialPoint);
    assert_eq!(trials.termination, Termination::Converged);
    assert_eq!(trials.iterations, 1);
    let first = trials.history[0];
    assert_eq!((first.step_size, first.line_search_steps), (1.0, 0));
    assert!(first.relaxed);
    assert_eq!(trials.relaxations, 1);
    // The minimum (0, 0), to the round-off of the Cholesky solve.
    assert!(x.iter().all(|v| v.abs() < 1e-12), "{x:?}");
    assert!(trials.final_value < 1e-24);

    let (x, after) = solve(RelaxationPoint::AcceptedStep);
    assert_eq!(after.termination, Termination::Converged);
    assert!(after.history[0].step_size < 1.0, "{:?}", after.history[0]);
    assert!(after.iterations > 1);
    assert!(x[0].abs() < 1e-6, "{x:?}");
}

/// A relaxation that reports its value change and updates the gradient
/// itself ([`Relaxed::Updated`], what the path and the average do since
/// issue 4's session 30) goes as one whose point the solver evaluates
/// ([`Relaxed::Moved`]); one that raised `f` is undone with its gradient,
/// bit for bit.
#[test]
fn issue_4_a_relaxation_that_updates_the_gradient_goes_as_one_the_solver_evaluates() {
    let start = vec![-0.5, 1.0, 1.0];
    let on = NewtonOptions {
        relative_tolerance: 1e-12,
        local_relaxation: LocalRelaxation::STIFF_VERTICES,
        ..Default::default()
    };
    for delta in [Some(10.0), None] {
        let run = |updates: bool| {
            let o = Relaxing {
                f: Rosenbrock(tridiagonal(3)),
                which: 2,
                delta,
                fixed_seen: Default::default(),
                updates,
            };
            // (The raising one with x₀ fixed, as in the test above.)
            let fixed: &[usize] = if delta.is_some() { &[0] } else { &[] };
            let mut x = start.clone();
            let r = minimize(&o, &mut x, fixed, &on, |_| {}).unwrap();
            (x, r)
        };
        let ((x, r), (y, s)) = (run(false), run(true));
        assert_eq!(r.termination, s.termination, "{delta:?}");
        assert_eq!(
            (r.iterations, r.relaxations),
            (s.iterations, s.relaxations),
            "{delta:?}"
        );
        if delta.is_some() {
            // Every relaxation raised f and was undone.
            assert_eq!(s.relaxations, 0);
            assert_eq!(x, y);
            assert_eq!(r.final_gradient_norm, s.final_gradient_norm);
        } else {
            assert!(s.converged() && s.relaxations > 0, "{:?}", s.termination);
            for (a, b) in x.iter().zip(&y) {
                assert!((a - b).abs() < 1e-10, "{x:?} vs {y:?}");
            }
            let values = (r.final_value, s.final_value);
            assert!((values.0 - values.1).abs() <= 1e-14, "{values:?}");
        }
    }
}

/// `bᵀd − ½ dᵀAd` on the free DOFs of `a` (`b` and `d` zero at the fixed
/// ones), computed directly.
fn model_decrease(a: &SparseColMat<usize, f64>, b: &[f64], d: &[f64]) -> f64 {
    let mut ad = vec![0.0; d.len()];
    sparse_mul_into(a, d, &mut ad);
    let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(x, y)| x * y).sum::<f64>();
    dot(b, d) - 0.5 * dot(d, &ad)
}

fn euclidean(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The right-hand side `sin(1.3 i)`, zero at `fixed`.
fn sine_rhs(n: usize, fixed: &[usize]) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if fixed.contains(&i) {
                0.0
            } else {
                (1.3 * i as f64).sin()
            }
        })
        .collect()
}

const BOTH_ELIMINATIONS: [BlockElimination; 2] =
    [BlockElimination::Nothing, BlockElimination::AlternateBlocks];

#[test]
fn issue_4_truncated_cg_is_plain_cg_inside_the_region_and_stops_on_its_boundary() {
    let a = tridiagonal_matrix(40, 2.2, -1.0);
    let p = a.symbolic().to_owned().unwrap();
    let fixed = [3, 25];
    let b = sine_rhs(40, &fixed);
    for elimination in BOTH_ELIMINATIONS {
        for precision in [SolvePrecision::Double, SolvePrecision::Single] {
            let mut cg = BlockJacobiCg::new(&p, &fixed, 4, precision, elimination).unwrap();
            cg.factorize(&a, 0.0).unwrap();
            let mut plain = b.clone();
            let report = cg.solve_in_place(&a, &mut plain, 1e-12, 1000).unwrap();
            assert_eq!(report.end, CgEnd::Converged);
            let full = model_decrease(&a, &b, &plain);
            assert!(
                (report.model_decrease - full).abs() <= 1e-10 * full,
                "{elimination:?}: {} vs {full}",
                report.model_decrease
            );
            // An unbounded region, or one larger than the solution, is not
            // felt: the same iterates bit for bit.
            for radius in [f64::INFINITY, 2.0 * euclidean(&plain)] {
                let mut x = b.clone();
                let r = cg
                    .solve_in_trust_region(&a, &mut x, 1e-12, 1000, radius)
                    .unwrap();
                assert_eq!(x, plain, "{elimination:?}, radius {radius}");
                assert_eq!(r, report);
            }
            // A region of half the solution's length stops CG on its
            // boundary, with a smaller but positive decrease of the model.
            let radius = 0.5 * euclidean(&plain);
            let mut x = b.clone();
            let r = cg
                .solve_in_trust_region(&a, &mut x, 1e-12, 1000, radius)
                .unwrap();
            assert_eq!(r.end, CgEnd::Boundary, "{elimination:?}");
            assert!((euclidean(&x) - radius).abs() <= 1e-12 * radius);
            assert_eq!((x[3], x[25]), (0.0, 0.0));
            let decrease = model_decrease(&a, &b, &x);
            assert!((r.model_decrease - decrease).abs() <= 1e-10 * full);
            assert!(0.0 < decrease && decrease < full, "{decrease} vs {full}");
        }
    }
}

#[test]
fn issue_4_truncated_cg_follows_negative_curvature_to_the_boundary() {
    // tridiag(0.9, 1, 0.9): definite 2 × 2 (and 1 × 1) blocks, an
    // indefinite matrix, whose negative curvature the alternating
    // right-hand side meets at once (see
    // `block_jacobi_cg_reports_indefinite_matrices_with_definite_blocks`).
    let n = 40;
    let (p, a) = (tridiagonal(n), definite_blocks_indefinite_matrix(n));
    let b = alternating(n);
    for elimination in BOTH_ELIMINATIONS {
        let mut cg = BlockJacobiCg::new(&p, &[], 20, SolvePrecision::Double, elimination).unwrap();
        cg.factorize(&a, 0.0).unwrap();
        for radius in [0.5, 3.0, 30.0] {
            let mut x = b.clone();
            let r = cg
                .solve_in_trust_region(&a, &mut x, 1e-10, 100, radius)
                .unwrap();
            assert_eq!(r.end, CgEnd::NegativeCurvature, "{elimination:?}, {radius}");
            assert!(
                (euclidean(&x) - radius).abs() <= 1e-12 * radius,
                "{elimination:?}: |d| = {} in a region of {radius}",
                euclidean(&x)
            );
            let decrease = model_decrease(&a, &b, &x);
            assert!(decrease > 0.0, "{elimination:?}: the model must fall");
            assert!((r.model_decrease - decrease).abs() <= 1e-10 * decrease);
        }
        // Without a radius the negative curvature is an error, as without
        // a region; the reduced CG's start (the even blocks' solve) is
        // already a decrease and is returned.
        let mut x = b.clone();
        let unbounded = cg.solve_in_trust_region(&a, &mut x, 1e-10, 100, f64::INFINITY);
        match elimination {
            BlockElimination::Nothing => assert!(
                matches!(
                    unbounded,
                    Err(FactorizationError::NegativeCurvature { iteration: 1 })
                ),
                "{unbounded:?}"
            ),
            BlockElimination::AlternateBlocks => {
                let r = unbounded.unwrap();
                assert_eq!(r.end, CgEnd::NegativeCurvature);
                assert!(model_decrease(&a, &b, &x) > 0.0);
            }
        }
    }
}

#[test]
fn issue_4_shifted_blocks_precondition_truncated_cg_on_indefinite_blocks() {
    // The 4 × 4 blocks of tridiag(3, 1, 3) are indefinite (λ_min ≈ −3.8):
    // their factors fail, those of the blocks of H + 5D do not, and CG on
    // H itself, truncated to the region, still lowers H's model.
    let a = tridiagonal_matrix(40, 1.0, 3.0);
    let p = a.symbolic().to_owned().unwrap();
    let b = sine_rhs(40, &[7]);
    for elimination in BOTH_ELIMINATIONS {
        let mut cg = BlockJacobiCg::new(&p, &[7], 10, SolvePrecision::Single, elimination).unwrap();
        assert!(matches!(
            cg.factorize(&a, 0.0),
            Err(FactorizationError::NotPositiveDefinite { .. })
        ));
        assert!(cg.factorize_shifted_blocks(&a, 0.1).is_err());
        cg.factorize_shifted_blocks(&a, 5.0).unwrap();
        let mut x = b.clone();
        let r = cg
            .solve_in_trust_region(&a, &mut x, 1e-10, 100, 2.0)
            .unwrap();
        assert!(
            matches!(r.end, CgEnd::NegativeCurvature | CgEnd::Boundary),
            "{r:?}"
        );
        assert!((euclidean(&x) - 2.0).abs() <= 1e-12);
        assert_eq!(x[7], 0.0);
        let decrease = model_decrease(&a, &b, &x);
        assert!(decrease > 0.0);
        assert!((r.model_decrease - decrease).abs() <= 1e-10 * decrease);
        // A later plain factorisation leaves no trace of the shift: the
        // solve is a fresh solver's, bit for bit (a lingering block shift
        // would keep block Jacobi where the reduction was asked for).
        let pd = tridiagonal_matrix(40, 6.0, 1.0);
        let mut fresh =
            BlockJacobiCg::new(&p, &[7], 10, SolvePrecision::Single, elimination).unwrap();
        let (mut x, mut y) = (b.clone(), b.clone());
        for (solver, v) in [(&mut cg, &mut x), (&mut fresh, &mut y)] {
            solver.factorize(&pd, 0.0).unwrap();
            solver.solve_in_place(&pd, v, 1e-12, 1000).unwrap();
        }
        assert_eq!(x, y, "{elimination:?}");
    }
}

#[test]
fn issue_4_only_the_blocks_that_do_not_factorise_are_shifted() {
    // Ten uncoupled 4 × 4 blocks tridiag(3, d, 3): d = 6 for the first five
    // (positive definite), d = 1 for the last five (λ_min ≈ −3.9).
    let n = 40;
    let p = tridiagonal(n);
    let mut a = SparseColMat::new(p.clone(), vec![0.0; p.row_idx().len()]);
    for c in 0..n {
        set(&mut a, c, c, if c < 20 { 6.0 } else { 1.0 });
        if c + 1 < n && (c + 1) % 4 != 0 {
            set(&mut a, c + 1, c, 3.0);
            set(&mut a, c, c + 1, 3.0);
        }
    }
    // A right-hand side on the definite blocks alone: with their exact
    // factors CG solves it in one iteration.
    let b: Vec<f64> = (0..n)
        .map(|i| if i < 20 { (1.3 * i as f64).sin() } else { 0.0 })
        .collect();
    let mut cg = BlockJacobiCg::new(
        &p,
        &[],
        10,
        SolvePrecision::Double,
        BlockElimination::Nothing,
    )
    .unwrap();
    // Too small a shift for the indefinite blocks: an error at one of them.
    match cg.factorize_shifting_failed_blocks(&a, &[0.1]) {
        Err(FactorizationError::NotPositiveDefinite { index }) => assert!(index >= 20, "{index}"),
        other => panic!("{other:?}"),
    }
    let used = cg
        .factorize_shifting_failed_blocks(&a, &[0.1, 5.0])
        .unwrap();
    assert_eq!(
        used,
        BlockShifts {
            largest: 5.0,
            tried: 2
        }
    );
    let mut x = b.clone();
    let r = cg
        .solve_in_trust_region(&a, &mut x, 1e-12, 100, 1e3)
        .unwrap();
    assert_eq!((r.iterations, r.end), (1, CgEnd::Converged), "{r:?}");
    let mut ax = vec![0.0; n];
    sparse_mul_into(&a, &x, &mut ax);
    for (i, (u, v)) in ax.iter().zip(&b).enumerate() {
        assert!((u - v).abs() <= 1e-12, "row {i}: {u} vs {v}");
    }
    // Every block shifted alike needs more iterations on the same system.
    cg.factorize_shifted_blocks(&a, 5.0).unwrap();
    let mut y = b.clone();
    let shifted = cg
        .solve_in_trust_region(&a, &mut y, 1e-12, 100, 1e3)
        .unwrap();
    assert!(shifted.iterations > 1, "{shifted:?}");
    // Definite blocks throughout: no shift, and the plain factorisation's
    // solve bit for bit, the even blocks eliminated as asked.
    let pd = tridiagonal_matrix(n, 6.0, 1.0);
    let rhs = sine_rhs(n, &[]);
    for elimination in BOTH_ELIMINATIONS {
        let mut solvers = [(); 2]
            .map(|_| BlockJacobiCg::new(&p, &[], 10, SolvePrecision::Single, elimination).unwrap());
        assert_eq!(
            solvers[0]
                .factorize_shifting_failed_blocks(&pd, &[0.1, 5.0])
                .unwrap(),
            BlockShifts::default()
        );
        solvers[1].factorize(&pd, 0.0).unwrap();
        let [u, v] = [0, 1].map(|i| {
            let mut z = rhs.clone();
            let r = solvers[i]
                .solve_in_trust_region(&pd, &mut z, 1e-10, 100, 1e3)
                .unwrap();
            (z, r)
        });
        assert_eq!(u, v, "{elimination:?}");
    }
}

/// A chain of unknowns linked by their differences:
/// `f(x) = Σ k x_i² / 2 + Σ φ(x_{i+1} − x_i) − pull · x₀`,
/// `φ(t) = t⁴/4 + link · t²/2`. With `link = −1` a double well: at
/// `x ≈ 0` (`k = 3`) every 1 × 1 diagonal block of `∇²f` is positive
/// (`k − 2`) and the coupled matrix `tridiag(1, 1, 1)` is not: the
/// chain's saddle pulls the differences apart together, as a path's
/// shapes move together. With `link = 1` and a small `k` a convex chain,
/// soft along its whole length (condition ≈ `4/k`). The convex stand-in
/// clamps `φ''` at zero.
struct WellChain {
    pattern: SymbolicSparseColMat<usize>,
    k: f64,
    link: f64,
    pull: f64,
}

impl WellChain {
    fn add_hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>, clamp: bool) {
        h.val_mut().fill(0.0);
        for i in 0..x.len() {
            set(h, i, i, self.k);
        }
        for i in 0..x.len() - 1 {
            let t = x[i + 1] - x[i];
            let mut c = 3.0 * t * t + self.link;
            if clamp {
                c = c.max(0.0);
            }
            set(h, i, i, c);
            set(h, i + 1, i + 1, c);
            set(h, i, i + 1, -c);
            set(h, i + 1, i, -c);
        }
    }
}

impl Objective for WellChain {
    type Error = NoError;
    fn dim(&self) -> usize {
        self.pattern.ncols()
    }
    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        &self.pattern
    }
    fn value(&self, x: &[f64]) -> Result<f64, NoError> {
        let wells: f64 = x
            .windows(2)
            .map(|w| {
                let t = w[1] - w[0];
                0.25 * t.powi(4) + 0.5 * self.link * t * t
            })
            .sum();
        Ok(0.5 * self.k * x.iter().map(|v| v * v).sum::<f64>() + wells - self.pull * x[0])
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
        for (g, v) in g.iter_mut().zip(x) {
            *g = self.k * v;
        }
        g[0] -= self.pull;
        for i in 0..x.len() - 1 {
            let t = x[i + 1] - x[i];
            let d = t * t * t + self.link * t;
            g[i + 1] += d;
            g[i] -= d;
        }
        Ok(())
    }
    fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
        self.add_hessian(x, h, false);
        Ok(())
    }
    fn convex_hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<bool, NoError> {
        self.add_hessian(x, h, true);
        Ok(true)
    }
    fn diagonal_blocks(&self) -> usize {
        self.dim()
    }
}

#[test]
fn issue_4_trust_region_leaves_a_saddle_with_definite_blocks_for_a_minimum() {
    let n = 16;
    let chain = WellChain {
        pattern: tridiagonal(n),
        k: 3.0,
        link: -1.0,
        pull: 0.0,
    };
    let start: Vec<f64> = (0..n).map(|i| 1e-2 * (7.0 * i as f64).sin()).collect();
    let mut h = SparseColMat::new(
        chain.pattern.clone(),
        vec![0.0; chain.pattern.row_idx().len()],
    );
    chain.hessian(&start, &mut h).unwrap();
    let mut chol = ShiftedCholesky::new(&chain.pattern, &[]).unwrap();
    assert!(
        chol.factorize(&h, 0.0).is_err(),
        "the start must be indefinite"
    );
    for elimination in BOTH_ELIMINATIONS {
        let solve = |negative_curvature| {
            let options = NewtonOptions {
                linear_solver: LinearSolver::BLOCK_JACOBI_CG.with_elimination(elimination),
                negative_curvature,
                ..NewtonOptions::default()
            };
            let mut x = start.clone();
            let report = minimize(&chain, &mut x, &[], &options, |_| {}).unwrap();
            (x, report)
        };
        let (x, trust) = solve(NegativeCurvature::TrustRegion);
        let (_, stand_in) = solve(NegativeCurvature::ConvexStandIn);
        eprintln!(
            "{elimination:?}: trust region {} iterations ({} truncated, {} projected), f = {:.12}; stand-in {} iterations, f = {:.12}",
            trust.iterations,
            trust.truncated_steps,
            trust.projected_iterations,
            trust.final_value,
            stand_in.iterations,
            stand_in.final_value
        );
        assert!(trust.converged(), "{:?}", trust.termination);
        assert!(stand_in.converged(), "{:?}", stand_in.termination);
        assert!(trust.truncated_steps > 0);
        assert_eq!(stand_in.truncated_steps, 0);
        // Measured: 26 and 30 iterations against 44 and 44, to the same
        // minima.
        assert!(trust.iterations < stand_in.iterations);
        assert!((trust.final_value - stand_in.final_value).abs() <= 1e-12);
        // A minimum: the exact Hessian is positive definite there.
        chain.hessian(&x, &mut h).unwrap();
        chol.factorize(&h, 0.0).unwrap();
        assert!(trust.final_value < chain.value(&start).unwrap());
    }
}

#[test]
fn issue_4_a_workspace_made_beforehand_solves_bit_for_bit_as_minimize() {
    let n = 8;
    let objective = Blocked(Rosenbrock(tridiagonal(n)), n);
    let start: Vec<f64> = (0..n).map(|i| 1.0 + 0.4 * (2.0 * i as f64).sin()).collect();
    let other: Vec<f64> = (0..n).map(|i| 0.3 * (3.0 * i as f64).cos()).collect();
    let mut pinned = start.clone();
    let fixed = [2, 5];
    for &p in &fixed {
        pinned[p] = 1.0;
    }
    for linear_solver in [
        LinearSolver::Cholesky,
        LinearSolver::BLOCK_JACOBI_CG.with_elimination(BlockElimination::Nothing),
        LinearSolver::BLOCK_JACOBI_CG.with_elimination(BlockElimination::AlternateBlocks),
    ] {
        let options = NewtonOptions {
            linear_solver,
            relative_tolerance: 1e-12,
            ..NewtonOptions::default()
        };
        let mut alone = pinned.clone();
        let expected = minimize(&objective, &mut alone, &fixed, &options, |_| {}).unwrap();
        assert!(expected.converged(), "{linear_solver:?}: {expected:?}");
        assert!(expected.iterations >= 5, "{}", expected.iterations);
        let mut workspace =
            NewtonWorkspace::new(objective.hessian_pattern(), n, linear_solver).unwrap();
        // A solve with other fixed DOFs from elsewhere first: what it
        // leaves in the workspace must not change the next solve.
        let mut elsewhere = other.clone();
        minimize_in(
            &objective,
            &mut elsewhere,
            &[0],
            &options,
            &mut workspace,
            |_| {},
        )
        .unwrap();
        let mut x = pinned.clone();
        let report =
            minimize_in(&objective, &mut x, &fixed, &options, &mut workspace, |_| {}).unwrap();
        assert_eq!(x, alone, "{linear_solver:?}");
        assert_eq!(report.iterations, expected.iterations);
        assert_eq!(report.linear_iterations, expected.linear_iterations);
        assert_eq!(report.final_value.to_bits(), expected.final_value.to_bits());
        for &p in &fixed {
            assert_eq!(x[p], 1.0, "{linear_solver:?}: fixed DOF {p} moved");
        }
        for v in &x {
            assert!((v - 1.0).abs() < 1e-6, "{linear_solver:?}: {x:?}");
        }
    }
    // A workspace of another solver, block count or pattern is refused.
    let options = NewtonOptions {
        linear_solver: LinearSolver::BLOCK_JACOBI_CG,
        ..NewtonOptions::default()
    };
    for mut workspace in [
        NewtonWorkspace::new(objective.hessian_pattern(), n, LinearSolver::Cholesky).unwrap(),
        NewtonWorkspace::new(objective.hessian_pattern(), 2, options.linear_solver).unwrap(),
        NewtonWorkspace::new(&tridiagonal(n + 2), n + 2, options.linear_solver).unwrap(),
    ] {
        let mut x = pinned.clone();
        assert!(matches!(
            minimize_in(&objective, &mut x, &[], &options, &mut workspace, |_| {}),
            Err(NewtonError::Dimension(_))
        ));
    }
}

/// The soft convex chain of the CG-limit tests (the double well's links
/// made convex, one block per unknown), minimised from 0 with the default
/// block CG stopped after `max_iterations`; it converges.
fn soft_chain_solve(max_iterations: usize) -> (Vec<f64>, NewtonReport) {
    let n = 400;
    let chain = WellChain {
        pattern: tridiagonal(n),
        k: 1e-3,
        link: 1.0,
        pull: 1.0,
    };
    let LinearSolver::BlockJacobiCg {
        max_forcing,
        preconditioner,
        elimination,
        ..
    } = LinearSolver::BLOCK_JACOBI_CG
    else {
        unreachable!("the default CG is CG")
    };
    let options = NewtonOptions {
        linear_solver: LinearSolver::BlockJacobiCg {
            max_forcing,
            max_iterations,
            preconditioner,
            elimination,
        },
        ..NewtonOptions::default()
    };
    let mut x = vec![0.0; n];
    let report = minimize(&chain, &mut x, &[], &options, |_| {}).unwrap();
    assert!(report.converged(), "{:?}", report.termination);
    (x, report)
}

/// Asserts that `x` is within 1e-6 × the largest |entry| of `reference` of it.
fn assert_same_minimiser(x: &[f64], reference: &[f64]) {
    let scale = reference.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let gap = max_abs_diff(x, reference);
    assert!(gap <= 1e-6 * scale, "{gap} against {scale}");
}

/// The CG iterations of each of `report`'s solves, checked against the
/// widening of a CG `limit`: none beyond 16 × `limit`, and the first
/// beyond `limit` (returned) right after two solves stopped at it.
fn cg_widened_after_two_at_the_limit(report: &NewtonReport, limit: usize) -> Option<usize> {
    let cg: Vec<usize> = report.history.iter().map(|i| i.linear_iterations).collect();
    assert!(cg.iter().all(|&c| c <= 16 * limit), "{cg:?}");
    let first = cg.iter().position(|&c| c > limit)?;
    assert!(
        first >= 2 && cg[first - 2] == limit && cg[first - 1] == limit,
        "{cg:?}"
    );
    Some(first)
}

/// Issue 4 (FAUST `tr_reg_063 → tr_reg_095`: one step of 163 CG
/// iterations, then backtracked to `α = 1/4`): CG stops at the default
/// limit of 50 iterations, its last iterate is the step (the limit doubles
/// only after two such solves in a row), and Newton still converges, to
/// the minimiser it reaches without the limit.
#[test]
fn issue_4_cg_stops_at_its_iteration_limit_and_newton_still_converges() {
    let LinearSolver::BlockJacobiCg { max_iterations, .. } = LinearSolver::BLOCK_JACOBI_CG else {
        unreachable!("the default CG is CG")
    };
    assert_eq!(max_iterations, 50);
    let most = |r: &NewtonReport| r.history.iter().map(|i| i.linear_iterations).max();
    let (x, capped) = soft_chain_solve(max_iterations);
    let (free_x, free) = soft_chain_solve(500);
    eprintln!(
        "limit 50: {} iterations, CG {} (most {:?}); limit 500: {} iterations, CG {} (most {:?})",
        capped.iterations,
        capped.linear_iterations,
        most(&capped),
        free.iterations,
        free.linear_iterations,
        most(&free)
    );
    // The chain needs more than the limit somewhere; a solve stops at it,
    // and the limit widens only after two in a row did.
    assert!(most(&free) > Some(50));
    let stopped = capped.history.iter().any(|i| i.linear_iterations == 50);
    assert!(stopped, "{capped:?}");
    cg_widened_after_two_at_the_limit(&capped, 50);
    assert_same_minimiser(&x, &free_x);
}

/// Issue 4 (FAUST `tr_reg_003 → tr_reg_025` with `--defects repair`: CG
/// at its limit of 50 in 76 of 115 `K = 8` iterations, until the solve
/// stagnated above its tolerance): after two solves in a row that stopped
/// at the limit the limit doubles, up to 16 times the configured one, and
/// Newton converges to the minimiser it reaches without a limit.
#[test]
fn issue_4_the_cg_limit_doubles_after_two_solves_in_a_row_stopped_at_it() {
    let limit = 5;
    let (x, widened) = soft_chain_solve(limit);
    let (free_x, _) = soft_chain_solve(5000);
    let first = cg_widened_after_two_at_the_limit(&widened, limit);
    assert!(first.is_some(), "the limit never widened: {widened:?}");
    assert_same_minimiser(&x, &free_x);
}

/// Issue 4 (FAUST `K = 8`, `tr_reg_025 → tr_reg_095`: path Hessians whose
/// indefinite diagonal blocks factorised only at `τ = 0.1` or `1`): such
/// a block is preconditioned by `H_b + τD_b` and the iteration keeps the
/// exact Hessian in the trust region, where with shifts up to 1e-2 it
/// fell back to the convex stand-in.
#[test]
fn issue_4_blocks_that_need_a_shift_of_one_still_precondition_the_exact_hessian() {
    // The double-well chain in blocks of two unknowns: at a start near 0
    // every link's curvature is ≈ −1, so an inner block is
    // [[0.8, 1], [1, 0.8]] (λ_min ≈ −0.2), definite once its diagonal is
    // scaled by more than 1.25.
    let n = 16;
    let chain = Blocked(
        WellChain {
            pattern: tridiagonal(n),
            k: 2.8,
            link: -1.0,
            pull: 0.0,
        },
        n / 2,
    );
    let start: Vec<f64> = (0..n).map(|i| 1e-2 * (7.0 * i as f64).sin()).collect();
    let mut h = SparseColMat::new(
        chain.hessian_pattern().clone(),
        vec![0.0; chain.hessian_pattern().row_idx().len()],
    );
    chain.hessian(&start, &mut h).unwrap();
    let mut blocks = BlockJacobiCg::new(
        chain.hessian_pattern(),
        &[],
        n / 2,
        SolvePrecision::Double,
        BlockElimination::Nothing,
    )
    .unwrap();
    assert!(
        blocks
            .factorize_shifting_failed_blocks(&h, &[1e-4, 1e-3, 1e-2, 1e-1])
            .is_err(),
        "the inner blocks must need more than 0.1"
    );
    let used = blocks
        .factorize_shifting_failed_blocks(&h, &[1e-4, 1e-3, 1e-2, 1e-1, 1.0])
        .unwrap();
    assert_eq!(used.largest, 1.0);
    for elimination in BOTH_ELIMINATIONS {
        let options = NewtonOptions {
            linear_solver: LinearSolver::BLOCK_JACOBI_CG.with_elimination(elimination),
            ..NewtonOptions::default()
        };
        let mut x = start.clone();
        let report = minimize(&chain, &mut x, &[], &options, |_| {}).unwrap();
        eprintln!(
            "{elimination:?}: {} iterations, {} projected, {} truncated, first {:?}",
            report.iterations,
            report.projected_iterations,
            report.truncated_steps,
            report.history.first()
        );
        // Measured: 20 and 16 iterations, none on the stand-in; with
        // shifts up to 1e-2, 35 without elimination, 30 of them on it.
        assert!(report.converged(), "{:?}", report.termination);
        assert_eq!(report.projected_iterations, 0, "{elimination:?}");
        assert!(report.truncated_steps > 0, "{elimination:?}");
        // A minimum: the exact Hessian is positive definite there.
        chain.hessian(&x, &mut h).unwrap();
        let mut chol = ShiftedCholesky::new(chain.hessian_pattern(), &[]).unwrap();
        chol.factorize(&h, 0.0).unwrap();
        assert!(report.final_value < chain.value(&start).unwrap());
    }
}
