//! # shell-energy
//!
//! The discrete thin-shell deformation energy of Heeren et al. as used by
//! Shell PCA (Zhang et al., ICCV 2015):
//!
//! ```text
//! W[X̄, X] = W_mem[X̄, X] + γ W_bend[X̄, X]
//! ```
//!
//! with `X̄` the reference (undeformed) and `X` the deformed shape, both
//! vertex-interleaved position slices (`x[3i + j]` = coordinate `j` of vertex
//! `i`) on one shared [`Topology`].
//!
//! - [`topology`]: connectivity from faces only (edges, hinges, boundary).
//! - [`geometry`]: per-element quantities (`face_areas`, `hinge_dihedral_angles`, …).
//! - [`kernels`]: fixed-size per-element kernels (membrane per face, bending per
//!   hinge) with value, `∂₁`, `∂₂`, `∂₁²`, `∂₂²` and `∂₁∂₂`, hand-derived; each
//!   module states its formula, derivation and local DOF order.
//! - [`pattern`]: the Hessian sparsity pattern (built once per topology) and the
//!   one scatter used by every energy.
//! - [`energy`]: [`ShellEnergy`], the assembled energy, its derivatives and
//!   multi-reference sums.
//!
//! All evaluations run in parallel over elements (rayon) and combine
//! results in element order, so they return the same bits for any number of
//! threads.
//!
//! ```
//! use shell_energy::{ShellEnergy, ShellParams, Topology};
//!
//! // A unit square made of two triangles, folded along its diagonal.
//! let faces = [[0, 1, 2], [0, 2, 3]];
//! let flat = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
//! let mut folded = flat;
//! folded[11] = 0.3; // lift vertex 3
//!
//! let topology = Topology::new(4, &faces)?;
//! let energy = ShellEnergy::new(topology, ShellParams::with_bending_weight(1e-2));
//!
//! let w = energy.energy(&flat, &folded)?;
//! assert!(w.membrane > 0.0 && w.bending > 0.0);
//! assert_eq!(energy.energy(&flat, &flat)?.total, 0.0);
//!
//! let mut grad = vec![0.0; 12];
//! energy.gradient_deformed(&flat, &folded, &mut grad)?;
//! let mut hess = energy.pattern().zeros();
//! energy.hessian_deformed(&flat, &folded, &mut hess)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod energy;
pub mod error;
pub mod geometry;
pub mod kernels;
mod par;
pub mod params;
pub mod pattern;
pub mod topology;

pub use energy::{
    EnergyParts, JointHessianBlocks, JointHessianValues, ShellEnergy, hessian::HessianKind,
};
pub use error::{EnergyError, TopologyError};
pub use params::{
    DEFAULT_BENDING_FACTOR, DEFAULT_BENDING_RULE, ShellParams, default_bending_weight,
};
pub use pattern::HessianPattern;
pub use topology::{BoundaryEdge, Hinge, Topology};
