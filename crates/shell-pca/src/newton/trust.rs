//! The trust region of the exact Hessian's truncated CG (Steihaug–Toint).
//!
//! Where the exact Hessian `H` of a Newton iteration is indefinite, CG on
//! `H d = −g` meets a search direction `p` with `pᵀHp ≤ 0`, along which the
//! quadratic model `m(d) = gᵀd + ½ dᵀHd` falls without bound; and where `H`
//! is nearly singular, CG's iterates grow far beyond where the model can be
//! trusted. Truncated CG ([`super::BlockJacobiCg::solve_in_trust_region`])
//! stops both at the boundary `|d| = Δ` of a trust region, and the Newton
//! loop adapts `Δ` from how well the model predicted the step's decrease
//! ([`TrustRegion::update`]).
//!
//! Why: on the FAUST `K = 8` geodesic `tr_reg_024 → tr_reg_063` the path
//! Hessian's diagonal blocks (one shape each) stay positive definite while
//! the coupled matrix is indefinite for 33 of the 52 iterations; each of
//! them fell back to the convex stand-in
//! ([`super::Objective::convex_hessian`]), which leaves out the negative
//! curvature that moves the shapes together, and crept down the energy.

/// The step `τ ≥ 0` along `p` from `x` to the sphere `|x + τp| = Δ`, from
/// `xx = |x|²`, `xp = xᵀp`, `pp = |p|²` (`|x| ≤ Δ`, `p ≠ 0`): the positive
/// root of `pp τ² + 2 xp τ + xx − Δ² = 0`, in the form that does not
/// cancel.
pub(crate) fn step_to_boundary(xx: f64, xp: f64, pp: f64, radius: f64) -> f64 {
    let gap = (radius * radius - xx).max(0.0);
    let root = (xp * xp + pp * gap).sqrt();
    if xp > 0.0 {
        gap / (xp + root)
    } else {
        (root - xp) / pp
    }
}

/// The trust region's radius `Δ` (units of the DOFs; Euclidean norm of
/// the whole step) over one Newton solve: unbounded until a step shows
/// where the model fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrustRegion {
    radius: f64,
}

/// What [`TrustRegion::update`] learns from one accepted step `α d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepOutcome {
    /// `|d|`.
    pub length: f64,
    /// The accepted step size `α` of the line search.
    pub step_size: f64,
    /// Whether truncated CG stopped `d` on the boundary.
    pub on_boundary: bool,
    /// `f(x) − f(x + d)` over the model's `−m(d)` (for `α = 1`).
    pub ratio: f64,
}

/// Agreement `ρ` below which the radius shrinks …
const POOR: f64 = 0.25;
/// … above which a step on the boundary doubles it …
const GOOD: f64 = 0.75;
/// … and above which it grows fourfold.
const EXCELLENT: f64 = 0.9;

impl TrustRegion {
    /// An unbounded region: CG stops only at negative curvature.
    pub(crate) fn unbounded() -> Self {
        Self {
            radius: f64::INFINITY,
        }
    }

    /// `Δ`.
    pub(crate) fn radius(self) -> f64 {
        self.radius
    }

    /// The classical update, with the line search's backtracking as the
    /// rejection: a damped step (`α < 1`) sets `Δ = max(α, 1/4) |d|` (where
    /// the model held, but no less than the classical shrinking by four:
    /// a direction of negative curvature backtracked to `α = 2⁻⁷` says
    /// little about the next, better-curved step); a full step with
    /// `ρ < 1/4` sets `Δ = |d| / 4`; a full step on the boundary doubles
    /// `Δ` where `ρ > 3/4` and quadruples it where `ρ > 0.9` (FAUST
    /// `K = 8`, `tr_reg_024 → tr_reg_063`: runs of steps on the boundary
    /// with `ρ ≈ 1` after each shrinking). Otherwise `Δ` is kept (an
    /// interior step that the model predicted well says nothing about the
    /// boundary).
    ///
    /// Returns whether the step was a full one on the boundary with
    /// `ρ > 3/4`: the model held where it was tested hardest.
    pub(crate) fn update(&mut self, step: StepOutcome) -> bool {
        let full = step.step_size >= 1.0;
        if !full {
            self.radius = step.step_size.max(0.25) * step.length;
        } else if step.ratio.is_nan() || step.ratio < POOR {
            self.radius = 0.25 * step.length;
        } else if step.ratio > EXCELLENT && step.on_boundary {
            self.radius *= 4.0;
        } else if step.ratio > GOOD && step.on_boundary {
            self.radius *= 2.0;
        }
        full && step.on_boundary && step.ratio > GOOD
    }
}

#[cfg(test)]
mod tests {
    use super::{StepOutcome, TrustRegion, step_to_boundary};

    #[test]
    fn the_boundary_step_lands_on_the_sphere_from_inside_and_either_direction() {
        // x = (0.3, 0.4), |x| = 0.5, Δ = 2: p towards and away from x.
        for (p, scale) in [([1.0, 0.0], 1.0), ([-3.0, 4.0], 1.0), ([-0.6, -0.8], 1e-6)] {
            let p = [p[0] * scale, p[1] * scale];
            let x = [0.3, 0.4];
            let xp = x[0] * p[0] + x[1] * p[1];
            let pp = p[0] * p[0] + p[1] * p[1];
            let tau = step_to_boundary(0.25, xp, pp, 2.0);
            assert!(tau > 0.0);
            let end = [x[0] + tau * p[0], x[1] + tau * p[1]];
            let r = (end[0] * end[0] + end[1] * end[1]).sqrt();
            assert!((r - 2.0).abs() < 1e-12, "|x + τp| = {r}");
        }
        // From the boundary itself the step is zero or leaves the sphere
        // through its far side.
        assert_eq!(step_to_boundary(4.0, 1.0, 1.0, 2.0), 0.0);
    }

    #[test]
    fn the_radius_follows_the_model_agreement() {
        let step = |step_size, on_boundary, ratio| StepOutcome {
            length: 2.0,
            step_size,
            on_boundary,
            ratio,
        };
        let mut region = TrustRegion::unbounded();
        // A good interior step leaves an unbounded region unbounded.
        assert!(!region.update(step(1.0, false, 0.95)));
        assert_eq!(region.radius(), f64::INFINITY);
        // Backtracking to α = 1/2 bounds it by the step taken, to α = 2⁻⁷
        // by a quarter of the step.
        assert!(!region.update(step(0.5, true, 0.95)));
        assert_eq!(region.radius(), 1.0);
        assert!(!region.update(step(1.0 / 128.0, true, 0.95)));
        assert_eq!(region.radius(), 0.5);
        // A good step on the boundary doubles it, a very good one
        // quadruples it, a fair one keeps it; only the first two say the
        // model held.
        assert!(region.update(step(1.0, true, 0.8)));
        assert_eq!(region.radius(), 1.0);
        assert!(region.update(step(1.0, true, 0.95)));
        assert_eq!(region.radius(), 4.0);
        assert!(!region.update(step(1.0, true, 0.5)));
        assert_eq!(region.radius(), 4.0);
        // A poor full step (or a ratio that is not a number) shrinks it to
        // a quarter of the step.
        assert!(!region.update(step(1.0, false, 0.1)));
        assert_eq!(region.radius(), 0.5);
        assert!(!region.update(step(1.0, true, f64::NAN)));
        assert_eq!(region.radius(), 0.5);
    }
}
