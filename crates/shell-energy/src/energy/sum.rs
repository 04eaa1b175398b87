//! Weighted sums over several reference shapes, `F(X) = Σ_i w_i W[X_i, X]`,
//! and the deformed derivatives of `F` — the objective of the elastic mean.
//!
//! The Hessian sum does not assemble one matrix per shape: per element it
//! sums the reference-dependent coefficients (membrane: `∂W/∂g` and
//! `∂²W/∂g²` in the three metric entries; bending: `Σ w̄_i` and
//! `Σ (θ̄_i − θ) w̄_i`) and applies the chain rule through the deformed
//! geometry once.

use faer::sparse::SparseColMat;
use nalgebra::{Matrix3, Vector3};

use super::{EnergyParts, ShellEnergy};
use crate::energy::gradient::scatter_gradient;
use crate::error::EnergyError;
use crate::geometry::gather;
use crate::kernels::FaceMetric;
use crate::kernels::bending::{BendingKernel, Xy, angle_difference};
use crate::kernels::membrane::metric_hessian_is_psd;
use crate::kernels::psd::project_psd_9_translation_free;
use crate::par;

/// The reference-dependent sums of one hinge at the deformed angle `xy`:
/// `Σ w_i w̄_i`, `Σ w_i (θ̄_i − θ) w̄_i` and `Σ w_i (θ̄_i − θ)² w̄_i`.
#[derive(Debug, Clone, Copy, Default)]
struct HingeSums {
    weight: f64,
    delta_weight: f64,
    delta2_weight: f64,
}

impl HingeSums {
    /// The sums over `references` (weights `w`) of hinge `v`.
    fn new(bend: &BendingKernel, references: &[&[f64]], w: &[f64], v: &[u32; 4], xy: Xy) -> Self {
        let mut sums = Self::default();
        for (r, wi) in references.iter().zip(w) {
            let (xy_ref, wbar) = bend.reference_xy_and_weight(&gather(r, v));
            let delta = angle_difference(xy_ref, xy);
            sums.weight += wi * wbar;
            sums.delta_weight += wi * delta * wbar;
            sums.delta2_weight += wi * delta * delta * wbar;
        }
        sums
    }
}

/// Whether element Hessians are used as they are or projected to PSD.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Projection {
    Exact,
    PerElementPsd,
}

impl ShellEnergy {
    fn check_sum(
        &self,
        references: &[&[f64]],
        weights: Option<&[f64]>,
        deformed: &[f64],
    ) -> Result<Vec<f64>, EnergyError> {
        for r in references {
            self.check_reference(r)?;
        }
        self.check_positions("deformed", deformed)?;
        match weights {
            Some(w) if w.len() != references.len() => Err(EnergyError::WeightCount {
                weights: w.len(),
                shapes: references.len(),
            }),
            Some(w) => Ok(w.to_vec()),
            None => Ok(vec![1.0; references.len()]),
        }
    }

    /// `Σ_i w_i W[X_i, X]` (weights default to 1), termwise.
    pub fn energy_sum(
        &self,
        references: &[&[f64]],
        weights: Option<&[f64]>,
        deformed: &[f64],
    ) -> Result<EnergyParts, EnergyError> {
        let w = self.check_sum(references, weights, deformed)?;
        // Per element, the deformed metric (or angle) once for all
        // references.
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        let membrane = par::sum(t.faces().len(), |k| {
            let f = &t.faces()[k];
            let g = FaceMetric::new(&gather(deformed, f)).g;
            references
                .iter()
                .zip(&w)
                .map(|(r, wi)| wi * mem.energy_from_metrics(&FaceMetric::new(&gather(r, f)).g, &g))
                .sum()
        });
        let bending = par::sum(t.hinges().len(), |k| {
            let v = &t.hinges()[k].vertices;
            bend.energy_from_coefficients(&gather(deformed, v), |xy| {
                HingeSums::new(&bend, references, &w, v, xy).delta2_weight
            })
        });
        Ok(EnergyParts {
            membrane,
            bending,
            total: membrane + self.params.bending_weight * bending,
        })
    }

    /// `Σ_i w_i ∂₂W[X_i, X]` into `out` (length `3n`, overwritten).
    pub fn gradient_deformed_sum(
        &self,
        references: &[&[f64]],
        weights: Option<&[f64]>,
        deformed: &[f64],
        out: &mut [f64],
    ) -> Result<(), EnergyError> {
        let w = self.check_sum(references, weights, deformed)?;
        self.check_deformed(deformed)?;
        out.fill(0.0);
        // Per element, the deformed geometry once and the reference-dependent
        // coefficients summed (as the Hessian sum does).
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        let faces = par::map(t.faces().len(), |k| {
            let f = &t.faces()[k];
            let m = FaceMetric::new(&gather(deformed, f));
            let mut g = Vector3::zeros();
            for (r, wi) in references.iter().zip(&w) {
                let gbar = FaceMetric::new(&gather(r, f)).g;
                g += mem.deformed_metric_gradient_only(&gbar, &m.g) * *wi;
            }
            mem.gradient_deformed_from_metric_gradient(&m, &g)
        });
        for (f, g) in t.faces().iter().zip(&faces) {
            scatter_gradient(out, f, g, 1.0);
        }
        let hinges = par::map(t.hinges().len(), |k| {
            let v = &t.hinges()[k].vertices;
            bend.gradient_deformed_from_coefficient(&gather(deformed, v), |xy| {
                HingeSums::new(&bend, references, &w, v, xy).delta_weight
            })
        });
        for (h, g) in t.hinges().iter().zip(&hinges) {
            scatter_gradient(out, &h.vertices, g, self.params.bending_weight);
        }
        Ok(())
    }

    /// `Σ_i w_i ∂₂²W[X_i, X]` into `out` (this energy's pattern).
    pub fn hessian_deformed_sum(
        &self,
        references: &[&[f64]],
        weights: Option<&[f64]>,
        deformed: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.hessian_sum(references, weights, deformed, Projection::Exact, out)
    }

    /// A positive semi-definite stand-in for [`Self::hessian_deformed_sum`],
    /// for projected-Newton steps where the exact Hessian is indefinite:
    /// each face's summed membrane block is projected onto the PSD cone
    /// (eigenvalues clamped at 0), and each hinge's bending block keeps only
    /// its Gauss–Newton part `2 Σ_i w_i w̄_i ∇θ∇θᵀ` (the curvature term
    /// `−2 Σ_i w_i (θ̄_i − θ) w̄_i ∇²θ` is what turns indefinite, and its
    /// projection is very stiff on small triangles, which stalls the
    /// iteration: measured on `goast-cactus`).
    pub fn hessian_deformed_sum_projected(
        &self,
        references: &[&[f64]],
        weights: Option<&[f64]>,
        deformed: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.hessian_sum(
            references,
            weights,
            deformed,
            Projection::PerElementPsd,
            out,
        )
    }

    fn hessian_sum(
        &self,
        references: &[&[f64]],
        weights: Option<&[f64]>,
        deformed: &[f64],
        projection: Projection,
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        let w = self.check_sum(references, weights, deformed)?;
        self.check_deformed(deformed)?;
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        let face = |k: usize| {
            let f = &t.faces()[k];
            let m = FaceMetric::new(&gather(deformed, f));
            let mut g = Vector3::zeros();
            let mut h = Matrix3::zeros();
            for (r, wi) in references.iter().zip(&w) {
                let gbar = FaceMetric::new(&gather(r, f)).g;
                let (gi, hi) = mem.deformed_metric_derivatives(&gbar, &m.g);
                g += gi * *wi;
                h += hi * *wi;
            }
            let local = mem.hessian_deformed_from_metric_derivatives(&m, &g, &h);
            match projection {
                Projection::Exact => local,
                // Already PSD by the cheap test: the projection would return
                // it unchanged, so its eigendecomposition is skipped.
                Projection::PerElementPsd if metric_hessian_is_psd(&g, &h) => local,
                Projection::PerElementPsd => project_psd_9_translation_free(&local),
            }
        };
        let hinge = |k: usize| {
            let v = &t.hinges()[k].vertices;
            match projection {
                Projection::Exact => {
                    bend.hessian_deformed_from_coefficients(&gather(deformed, v), |xy| {
                        let sums = HingeSums::new(&bend, references, &w, v, xy);
                        (sums.weight, sums.delta_weight)
                    })
                }
                // Gauss–Newton: keep 2 Σw̄ ∇θ∇θᵀ (PSD), drop the curvature
                // term −2 Σ(θ̄ − θ)w̄ ∇²θ, which is what turns indefinite.
                Projection::PerElementPsd => {
                    let sum_w: f64 = references
                        .iter()
                        .zip(&w)
                        .map(|(r, wi)| wi * bend.reference_weight(&gather(r, v)))
                        .sum();
                    bend.hessian_deformed_gauss_newton(&gather(deformed, v), sum_w)
                }
            }
        };
        self.pattern.check(out)?;
        self.assemble_hessian(out.val_mut(), face, hinge)
    }
}
