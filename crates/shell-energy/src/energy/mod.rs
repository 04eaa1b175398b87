//! The discrete shell energy `W[X̄, X] = W_mem + γ W_bend` of a whole mesh,
//! and its derivatives assembled from the per-element kernels.
//!
//! `X̄` (the *reference*, first argument) and `X` (the *deformed*, second
//! argument) are vertex-interleaved position slices of length `3n`.
//! Operations, one file each:
//! - value and per-element densities: [`ShellEnergy::energy`],
//!   [`ShellEnergy::face_membrane_energies`], [`ShellEnergy::edge_bending_energies`];
//! - gradients `∂₂W`, `∂₁W`: [`ShellEnergy::gradient_deformed`],
//!   [`ShellEnergy::gradient_reference`], and the middle shape's
//!   `∂₂W[X₋, X] + ∂₁W[X, X₊]` of a path in one pass,
//!   [`ShellEnergy::gradient_middle`];
//! - Hessians `∂₂²W`, `∂₁²W`, `∂₁∂₂W` into a matrix with the topology's fixed
//!   [`HessianPattern`]: [`ShellEnergy::hessian_deformed`],
//!   [`ShellEnergy::hessian_reference`], [`ShellEnergy::hessian_mixed`], and
//!   the middle shape's `∂₂²W[X₋, X] + ∂₁²W[X, X₊]` of a path in one pass,
//!   [`ShellEnergy::hessian_middle`];
//! - sums over many reference shapes `Σ_i w_i W[X_i, X]` and their deformed
//!   derivatives (what the elastic mean minimises):
//!   [`ShellEnergy::energy_sum`], [`ShellEnergy::gradient_deformed_sum`],
//!   [`ShellEnergy::hessian_deformed_sum`];
//! - a positive semi-definite stand-in for the joint Hessian in both
//!   arguments (projected Newton steps of discrete geodesics):
//!   [`ShellEnergy::hessian_joint_projected`].

mod densities;
mod gradient;
pub mod hessian;
mod joint;
mod sum;
mod value;

pub use joint::{JointHessianBlocks, JointHessianValues};
pub use value::EnergyParts;

use crate::error::EnergyError;
use crate::geometry::{first_degenerate_face, gather};
use crate::kernels::{BendingKernel, FaceMetric, MembraneKernel};
use crate::params::ShellParams;
use crate::pattern::HessianPattern;
use crate::topology::Topology;

/// A topology with its material parameters and Hessian pattern; evaluates
/// the shell energy and its derivatives for any pair of shapes on it.
#[derive(Debug, Clone)]
pub struct ShellEnergy {
    topology: Topology,
    params: ShellParams,
    pattern: HessianPattern,
}

impl ShellEnergy {
    /// Prepares the energy of `topology` (builds the Hessian pattern once).
    pub fn new(topology: Topology, params: ShellParams) -> Self {
        let pattern = HessianPattern::new(&topology);
        Self {
            topology,
            params,
            pattern,
        }
    }

    /// The connectivity.
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// The material parameters.
    pub fn params(&self) -> &ShellParams {
        &self.params
    }

    /// Changes the material parameters (the pattern stays).
    pub fn set_params(&mut self, params: ShellParams) {
        self.params = params;
    }

    /// The Hessian sparsity pattern shared by all Hessian kinds.
    pub fn pattern(&self) -> &HessianPattern {
        &self.pattern
    }

    fn membrane(&self) -> MembraneKernel {
        MembraneKernel {
            mu: self.params.mu,
            lambda: self.params.lambda,
        }
    }

    fn bending(&self) -> BendingKernel {
        BendingKernel
    }

    /// Length and finiteness of one position slice.
    fn check_positions(&self, which: &'static str, x: &[f64]) -> Result<(), EnergyError> {
        let n = self.topology.vertex_count();
        if x.len() != 3 * n {
            return Err(EnergyError::WrongLength {
                which,
                len: x.len(),
                vertices: n,
            });
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(EnergyError::NonFinite {
                which,
                vertex: k / 3,
            });
        }
        Ok(())
    }

    /// A reference shape must have a non-degenerate metric on every face.
    fn check_reference(&self, reference: &[f64]) -> Result<(), EnergyError> {
        self.check_positions("reference", reference)?;
        match first_degenerate_face(&self.topology, reference) {
            Some((face, area)) => Err(EnergyError::DegenerateReferenceFace { face, area }),
            None => Ok(()),
        }
    }

    /// Derivatives need a positive area on every deformed face.
    fn check_deformed(&self, deformed: &[f64]) -> Result<(), EnergyError> {
        self.check_positions("deformed", deformed)?;
        for (face, f) in self.topology.faces().iter().enumerate() {
            if FaceMetric::new(&gather(deformed, f)).det() <= 0.0 {
                return Err(EnergyError::DegenerateDeformedFace { face });
            }
        }
        Ok(())
    }

    fn check_pair(&self, reference: &[f64], deformed: &[f64]) -> Result<(), EnergyError> {
        self.check_reference(reference)?;
        self.check_deformed(deformed)
    }
}
