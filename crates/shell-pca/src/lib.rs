//! # shell-pca
//!
//! Statistical shape modelling in shell space (Zhang, Heeren, Rumpf, Smith,
//! ICCV 2015) on top of [`shell_energy`].
//!
//! - [`io`]: reading and writing meshes and mesh sets in correspondence.
//! - [`align`]: Kabsch alignment; [`newton`]: the sparse Newton solver
//!   (Cholesky, pinned LU, GMRES); [`mean`]: the elastic mean;
//!   [`data`]: where the real data sets are; [`defects`]: collapsed faces
//!   and folded hinges that ruin a Shell model.
//! - [`geodesic`]: discrete geodesics, Exp2 shooting, EXP and LOG.
//! - [`multires`]: groupwise simplification, prolongation, coarse-to-fine
//!   means; [`patch`]: the elements around a few vertices as a mesh of
//!   their own (local relaxation of stiff vertices).
//! - [`model`]: Euclidean and Shell PCA models (Shell modes from
//!   displacements or from discrete logarithms, [`model::Tangents`]),
//!   synthesis, projection, sampling, mode paths, evaluation, the `.npz`
//!   model file, GLB export.
//! - [`synthetic`]: meshes made by code (spheres, grids, cylinders).
//!
//! ```
//! use shell_pca::io::{parse_obj, PolygonMesh};
//!
//! let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
//! let mesh = parse_obj(obj, "square.obj".as_ref())?.triangulate();
//! assert_eq!(mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
//! assert_eq!(mesh.triangulated_polygons, 1);
//! # Ok::<(), shell_pca::io::MeshError>(())
//! ```

pub mod align;
pub mod data;
pub mod defects;
pub mod geodesic;
pub mod io;
pub mod mean;
pub mod model;
pub mod multires;
pub mod newton;
mod parallel;
pub mod patch;
pub mod synthetic;
#[cfg(test)]
mod test_util;

pub use shell_energy;

/// The README's code blocks, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
