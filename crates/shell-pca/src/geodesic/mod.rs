//! Geodesic calculus in shell space (DESIGN §4, Heeren et al. 2014).
//!
//! - [`discrete_geodesic`]: the `K`-segment path of least energy
//!   `E = K Σ_k W[y_{k−1}, y_k]` between two shapes (sparse Newton on the
//!   block-tridiagonal Hessian, [`blocks`]), [`discrete_geodesic_from`] the
//!   same started from a given path, and [`discrete_log`]
//!   `LOG^K_y(z) = K (y_1 − y)`.
//! - [`Exp2Solver`]: one shooting step `y_{k+1}` from `y_{k−1}, y_k` (Newton
//!   on the mixed Jacobian: Cholesky-preconditioned GMRES, sparse LU as
//!   fallback; where it and a load continuation fail, restarted from
//!   [`repeated_face_motions`]); [`shoot()`] repeats it and
//!   [`discrete_exp`] is `EXP^K_y(v)`.
//!
//! Every free shape has its rigid motions removed exactly by 3-2-1 pinning;
//! paths are returned in one gauge (each shape rigidly aligned to its
//! linear prediction) so they play back smoothly.

pub mod blocks;
pub mod exp2;
pub mod path;
pub mod predict;
pub mod shoot;

use shell_energy::EnergyError;
use thiserror::Error;

use crate::newton::{FactorizationError, NewtonError, NewtonReport};

pub use exp2::{
    Exp2Iteration, Exp2Options, Exp2Report, Exp2Restart, Exp2Solver, Exp2Start, Exp2Termination,
};
pub use path::{
    FinerLevelStart, Geodesic, GeodesicInit, GeodesicMeshLevel, GeodesicObjective, GeodesicOptions,
    PinnedVertices, discrete_geodesic, discrete_geodesic_from, discrete_log, path_energy,
};
pub use predict::repeated_face_motions;
pub use shoot::{ShootPath, discrete_exp, shoot};

/// Why a geodesic, shooting step or logarithm could not be computed.
#[derive(Debug, Error)]
pub enum GeodesicError {
    /// A path needs at least one segment.
    #[error("a discrete path needs at least one segment")]
    NoSegments,
    /// A path given to start a geodesic that cannot start it
    /// ([`discrete_geodesic_from`]).
    #[error("the start path cannot start this geodesic: {reason}")]
    StartPath {
        /// What is wrong with it.
        reason: String,
    },
    /// `PinnedVertices::LeastMoving` with a fraction outside `(0, 1]`.
    #[error("the pinned vertices' fraction must be in (0, 1], got {0}")]
    PinnedFraction(f64),
    /// A shape whose vertices are all collinear (no 3-2-1 frame) or whose
    /// linear extrapolation has a degenerate face.
    #[error("a shape is degenerate (collinear vertices or a zero-area face)")]
    DegenerateShape,
    /// An energy evaluation failed.
    #[error(transparent)]
    Energy(#[from] EnergyError),
    /// The Newton solve of a geodesic failed to run.
    #[error("Newton solve: {0}")]
    Newton(#[from] NewtonError<EnergyError>),
    /// The geodesic's Newton solve stopped before the tolerance.
    #[error(
        "the geodesic did not converge: {:?} after {} iterations, |grad E| = {:.3e} > {:.3e}",
        .0.termination, .0.iterations, .0.final_gradient_norm, .0.tolerance
    )]
    NotConverged(Box<NewtonReport>),
    /// A sparse factorisation failed.
    #[error("factorisation: {0}")]
    Factorization(#[from] FactorizationError),
    /// An elastic average that starts an interior shape could not be
    /// computed.
    #[error("start of an interior shape (elastic average): {0}")]
    Average(Box<crate::mean::MeanError>),
    /// The coarse levels of a multiresolution geodesic could not be built.
    #[error("multiresolution: {0}")]
    Multires(Box<crate::multires::MultiresError>),
    /// Shooting step `step` (1-based) did not reach its residual tolerance.
    #[error(
        "shooting step {step} did not converge: {:?} after {} iterations, residual {:.3e} > {:.3e} (force {:.3e})",
        .report.termination, .report.iterations, .report.residual, .report.tolerance, .report.force
    )]
    Exp2NotConverged {
        /// The failing step.
        step: usize,
        /// Its report (residual history).
        report: Box<Exp2Report>,
        /// The frames computed before it.
        frames: Vec<Vec<f64>>,
    },
}
