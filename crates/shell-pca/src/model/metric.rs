//! The metric of a model's tangent space at its mean.

use faer::sparse::SparseColMat;
use shell_energy::ShellEnergy;

use super::{ModelError, ModelKind, dot, sparse_apply};

/// `g(U, V) = UᵀV` (Euclidean) or `g(U, V) = ½ Uᵀ ∂₂²W[X̂, X̂] V` (Shell;
/// units: energy per length², the Hessian of `W` at the identity, which is
/// symmetric positive semi-definite with the six rigid motions as kernel).
#[derive(Debug, Clone)]
pub enum Metric {
    /// The Euclidean inner product.
    Euclidean,
    /// `½ ∂₂²W[X̂, X̂]` as a sparse matrix.
    Shell(SparseColMat<usize, f64>),
}

impl Metric {
    /// The metric of `kind` at `mean`.
    pub fn new(kind: ModelKind, energy: &ShellEnergy, mean: &[f64]) -> Result<Self, ModelError> {
        Ok(match kind {
            ModelKind::Euclidean => Self::Euclidean,
            ModelKind::Shell => {
                let mut h = energy.pattern().zeros();
                energy.hessian_deformed(mean, mean, &mut h)?;
                h.val_mut().iter_mut().for_each(|v| *v *= 0.5);
                Self::Shell(h)
            }
        })
    }

    /// `G u` (the metric applied to `u`), so that `g(u, v) = uᵀ G v`.
    pub fn apply(&self, u: &[f64]) -> Vec<f64> {
        match self {
            Self::Euclidean => u.to_vec(),
            Self::Shell(h) => sparse_apply(h, u),
        }
    }

    /// `g(u, v)`.
    pub fn inner(&self, u: &[f64], v: &[f64]) -> f64 {
        match self {
            Self::Euclidean => dot(u, v),
            Self::Shell(_) => dot(u, &self.apply(v)),
        }
    }
}
