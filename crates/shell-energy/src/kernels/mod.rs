//! Per-element kernels with fixed sizes: the membrane energy of one face and
//! the bending energy of one hinge, with all first and second derivatives in
//! both arguments. Each kernel's module documents its formula, derivation and
//! local DOF order.

pub mod bending;
pub(crate) mod local;
pub mod membrane;
pub mod psd;

pub use bending::{BendingKernel, hinge_dihedral_angle};
pub use membrane::{ElementDerivatives, FaceMetric, JointHessian, MembraneKernel};
