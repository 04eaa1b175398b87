//! Statistical shape models: Euclidean PCA and Shell PCA behind one API
//! (DESIGN §3, paper §4).
//!
//! Building a model from shapes `X_1 … X_m` in correspondence:
//!
//! 1. the mean `X̂`: the Procrustes mean (Euclidean) or the elastic mean
//!    `argmin Σ W[X_i, X]` ([`crate::mean`], Shell);
//! 2. every input rigidly aligned to `X̂` (Kabsch), tangent vectors
//!    `U_i = X_i − X̂` (displacements, no re-centring; the paper's choice)
//!    or `U_i = LOG^K_X̂(X_i)` (discrete logarithms, Shell only; see
//!    [`Tangents`]);
//! 3. the metric `g(U, V) = UᵀV` (Euclidean) or `½ Uᵀ ∂₂²W[X̂, X̂] V`
//!    (Shell; [`Metric`]);
//! 4. Gram matrix `C_ij = g(U_i, U_j)`, `C = O Λ Oᵀ` (symmetric
//!    eigendecomposition, eigenvalues descending); eigenvalues at or below
//!    `drop_tolerance · λ_max` are dropped and counted;
//! 5. modes `W_k = λ_k^{-1/2} Σ_i O_ik U_i` (so `g(W_k, W_l) = δ_kl`),
//!    variances `σ_k² = λ_k / m`, training coefficients
//!    `c_ik = g(W_k, U_i) = λ_k^{1/2} O_ik`.
//!
//! Shapes are synthesised from coefficients linearly (`X̂ + Σ c_k W_k`) or
//! by shooting (`EXP^K_X̂(Σ c_k W_k)`, [`crate::geodesic`]); see [`synth`].
//! Models are saved as `.npz` ([`mod@file`]).

pub mod eval;
pub mod export;
pub mod file;
pub mod metric;
pub mod synth;

use faer::sparse::SparseColMat;
use nalgebra::{DMatrix, SymmetricEigen};
use shell_energy::{EnergyError, ShellEnergy, ShellParams, Topology};
use thiserror::Error;

use crate::align::align_to;
use crate::geodesic::{Geodesic, GeodesicError, GeodesicInit, GeodesicOptions, discrete_log};
use crate::mean::{MeanError, MeanOptions, elastic_mean};
use crate::multires::MultiresOptions;
use crate::newton::{Iteration, NewtonOptions, NewtonReport};

pub use metric::Metric;

/// Which statistics a model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// Linear PCA: Procrustes mean, Euclidean metric.
    Euclidean,
    /// Shell PCA: elastic mean, Hessian metric `½ ∂₂²W[X̂, X̂]`.
    Shell,
}

impl ModelKind {
    /// `"euclidean"` or `"shell"` (the name in model files and the CLI).
    pub fn name(self) -> &'static str {
        match self {
            Self::Euclidean => "euclidean",
            Self::Shell => "shell",
        }
    }

    /// The kind named `name` (see [`Self::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "euclidean" => Some(Self::Euclidean),
            "shell" => Some(Self::Shell),
            _ => None,
        }
    }
}

/// What a model's tangent vectors `U_i` at the mean are (recorded in the
/// model and its file, so a new shape is projected the same way).
///
/// **Why logarithms.** A displacement `X_i − X̂` of a limb rotated by an
/// angle `φ` is the chord `(R − I) x`, which shrinks the limb's triangles
/// to first order (by `2 (1 − cos φ)` of their area for a rotation about
/// their normal). The principal modes inherit that, and a mode shot from
/// the mean keeps shrinking them: near its own rest state the membrane
/// metric of a triangle scaled by `s` is `∝ (ds)²`, flat in `√|T|`, so
/// the shot path is straight in `√|T|` and the triangle collapses at a
/// finite multiple of σ. Measured (mode 1, first-order rate
/// `d|T|/|T|` per σ at the mean; the multiple of σ where a shot step
/// first failed, 16 steps to ±2σ): horse frames 1–10, displacements: 60
/// faces faster than −1 per σ, shot to +1.5σ / −0.875σ; logarithms
/// (`K = 4`): none, shot to +2σ / −1.25σ. FAUST 5 (full resolution):
/// 3883 of 13 776 faces against 30 (in an armpit, whose faces have
/// 0.4–4.4× the mean's area across the five bodies), shot to
/// +0.625σ / −0.875σ and +0.375σ / −0.75σ (the armpit collapses first).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Tangents {
    /// `U_i = X_i − X̂` (paper §4).
    #[default]
    Displacements,
    /// `U_i = LOG^K_X̂(X_i) = K (y_1 − X̂)`, `y_1` the first inner shape of
    /// the discrete geodesic of `K` segments from the mean to the input
    /// ([`discrete_log`]), solved with the recorded settings: the initial
    /// velocity of the path that reaches the input, so
    /// `EXP^K_X̂(U_i) = X_i`. Shell models only.
    Logarithms(LogarithmSettings),
}

/// The settings a model's logarithms were solved with, recorded in the
/// model and its file so that a shape projected later gets its logarithm
/// from the same problem: the geodesic's `K`, its start, and where its
/// solves stop. Not recorded (their defaults are used when the settings
/// are turned back into [`GeodesicOptions`]): the Newton solver's iteration
/// limits, line search and linear solver, the pinned vertices (none of
/// these change the problem), and a multiresolution solve's collapse
/// thresholds and prolongation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogarithmSettings {
    /// Segments `K` of each logarithm's geodesic.
    pub segments: usize,
    /// How the geodesic's interior shapes start.
    pub init: GeodesicInit,
    /// [`GeodesicOptions::average_tolerance`].
    pub average_tolerance: f64,
    /// [`GeodesicOptions::coarse_level_tolerance`].
    pub coarse_level_tolerance: f64,
    /// The geodesic's relative gradient tolerance
    /// ([`crate::newton::NewtonOptions::relative_tolerance`]).
    pub relative_tolerance: f64,
    /// The geodesic's absolute gradient tolerance
    /// ([`crate::newton::NewtonOptions::absolute_tolerance`]).
    pub absolute_tolerance: f64,
    /// Mesh levels of a multiresolution solve (1: the input mesh only).
    pub levels: usize,
    /// Vertex fraction of the coarsest level (with `levels > 1`).
    pub coarsest_fraction: f64,
}

impl LogarithmSettings {
    /// The recorded part of `options`.
    pub fn of(options: &GeodesicOptions) -> Self {
        let multires = options.multires.filter(|m| m.levels > 1);
        Self {
            segments: options.segments,
            init: options.init,
            average_tolerance: options.average_tolerance,
            coarse_level_tolerance: options.coarse_level_tolerance,
            relative_tolerance: options.newton.relative_tolerance,
            absolute_tolerance: options.newton.absolute_tolerance,
            levels: multires.map_or(1, |m| m.levels),
            coarsest_fraction: multires
                .unwrap_or_else(|| MultiresOptions::with_levels(1))
                .coarsest_fraction,
        }
    }

    /// The settings of `K`-segment logarithms with every other setting at
    /// its [`GeodesicOptions`] default.
    pub fn with_segments(segments: usize) -> Self {
        Self::of(&GeodesicOptions {
            segments,
            ..GeodesicOptions::default()
        })
    }

    /// The geodesic options these settings stand for (the unrecorded ones
    /// at their defaults).
    pub fn geodesic_options(&self) -> GeodesicOptions {
        let defaults = GeodesicOptions::default();
        GeodesicOptions {
            segments: self.segments,
            newton: NewtonOptions {
                relative_tolerance: self.relative_tolerance,
                absolute_tolerance: self.absolute_tolerance,
                ..defaults.newton
            },
            init: self.init,
            multires: (self.levels > 1).then(|| MultiresOptions {
                coarsest_fraction: self.coarsest_fraction,
                ..MultiresOptions::with_levels(self.levels)
            }),
            average_tolerance: self.average_tolerance,
            coarse_level_tolerance: self.coarse_level_tolerance,
            finer_level_start: defaults.finer_level_start,
            pinned_vertices: defaults.pinned_vertices,
        }
    }
}

impl Tangents {
    /// `"displacements"` or `"logarithms"` (the name in model files and
    /// the CLI).
    pub fn name(self) -> &'static str {
        match self {
            Self::Displacements => "displacements",
            Self::Logarithms { .. } => "logarithms",
        }
    }
}

/// How [`build_model`] computes the tangent vectors ([`Tangents`]).
// One value per model build, passed by reference: its size does not matter,
// and a box would only make the settings harder to write.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Default)]
pub enum TangentOptions {
    /// [`Tangents::Displacements`].
    #[default]
    Displacements,
    /// [`Tangents::Logarithms`], every geodesic solved with these settings
    /// (`segments` is the `K` of the logarithm).
    Logarithms(GeodesicOptions),
}

impl TangentOptions {
    /// What the model records.
    pub fn tangents(&self) -> Tangents {
        match self {
            Self::Displacements => Tangents::Displacements,
            Self::Logarithms(g) => Tangents::Logarithms(LogarithmSettings::of(g)),
        }
    }
}

/// What [`build_model`] reports while it works.
#[derive(Debug, Clone, Copy)]
pub enum BuildProgress<'a> {
    /// An iteration of the elastic mean (Shell).
    Mean(&'a Iteration),
    /// A Newton iteration of the geodesic of training shape `shape`'s
    /// logarithm (0-based, of `of`), on its level of `segments` segments.
    Logarithm {
        /// The training shape.
        shape: usize,
        /// How many there are.
        of: usize,
        /// Segments of the level being solved.
        segments: usize,
        /// The iteration.
        iteration: &'a Iteration,
    },
    /// Training shape `shape`'s logarithm is done; `geodesic` is its path.
    LogarithmDone {
        /// The training shape.
        shape: usize,
        /// How many there are.
        of: usize,
        /// The geodesic from the mean to the shape.
        geodesic: &'a Geodesic,
    },
}

/// Settings of [`build_model`].
#[derive(Debug, Clone, PartialEq)]
pub struct BuildOptions {
    /// Euclidean or Shell.
    pub kind: ModelKind,
    /// Material parameters (Shell metric and mean; also stored with a
    /// Euclidean model so its shapes can be compared in energy).
    pub params: ShellParams,
    /// The elastic mean's settings (Shell only).
    pub mean: MeanOptions,
    /// Eigenvalues `≤ drop_tolerance · λ_max` are dropped.
    pub drop_tolerance: f64,
    /// Procrustes iterations of the Euclidean mean (stops earlier when the
    /// mean moves by less than `1e-12 ·` its size).
    pub procrustes_iterations: usize,
    /// Displacements or logarithms at the mean.
    pub tangents: TangentOptions,
}

impl BuildOptions {
    /// Defaults for `kind` with `params`.
    pub fn new(kind: ModelKind, params: ShellParams) -> Self {
        Self {
            kind,
            params,
            mean: MeanOptions::default(),
            drop_tolerance: 1e-10,
            procrustes_iterations: 50,
            tangents: TangentOptions::Displacements,
        }
    }
}

/// The levels of a model's multiresolution mean (see
/// [`crate::multires::MultiresMean`]).
#[derive(Debug, Clone)]
pub struct MeanLevels {
    /// Every level's solve, coarsest first.
    pub levels: Vec<crate::multires::LevelSolve>,
    /// The coarsest level's starts (empty when only one was tried).
    pub coarse_starts: Vec<crate::multires::CoarseStart>,
}

/// A built shape model.
#[derive(Debug, Clone)]
pub struct ShapeModel {
    /// Euclidean or Shell.
    pub kind: ModelKind,
    /// Shared connectivity.
    pub faces: Vec<[usize; 3]>,
    /// The mean `X̂` (vertex-interleaved, `3n`).
    pub mean: Vec<f64>,
    /// Modes `W_k` (each `3n`), ordered by decreasing eigenvalue.
    pub modes: Vec<Vec<f64>>,
    /// Gram eigenvalues `λ_k` of the kept modes.
    pub eigenvalues: Vec<f64>,
    /// Number of training shapes `m`.
    pub training_count: usize,
    /// What the tangent vectors `U_i` are.
    pub tangents: Tangents,
    /// Training coefficients `c_ik = g(W_k, U_i)` (`m` rows of `k`).
    pub coefficients: Vec<Vec<f64>>,
    /// Eigenvalues dropped as numerically zero.
    pub dropped: usize,
    /// Material parameters.
    pub params: ShellParams,
    /// The report of the elastic mean's solve (Shell only).
    pub mean_report: Option<NewtonReport>,
    /// Every mesh level of a multiresolution mean, coarsest first (the
    /// input mesh's solve last, as `mean_report`), and the coarsest
    /// level's starts; `None` for one level (and in loaded models).
    pub mean_levels: Option<MeanLevels>,
    /// The stored mode paths (see [`synth::ModePaths`]); empty until
    /// computed.
    pub mode_paths: Option<synth::ModePaths>,
    /// Free-form provenance (inputs, tool version), stored in model files.
    pub provenance: String,
}

/// Why a model could not be built or used.
#[derive(Debug, Error)]
pub enum ModelError {
    /// Fewer than two shapes.
    #[error("a model needs at least 2 shapes, got {0}")]
    TooFewShapes(usize),
    /// The shapes do not fit the faces.
    #[error(transparent)]
    Energy(#[from] EnergyError),
    /// A topology error in the faces.
    #[error(transparent)]
    Topology(#[from] shell_energy::TopologyError),
    /// The elastic mean failed.
    #[error("elastic mean: {0}")]
    Mean(#[from] MeanError),
    /// The elastic mean stopped before its tolerance.
    #[error("the elastic mean did not converge: {:?} after {} iterations (|grad F| {:.3e} > {:.3e})",
        .0.termination, .0.iterations, .0.final_gradient_norm, .0.tolerance)]
    MeanNotConverged(Box<NewtonReport>),
    /// Every eigenvalue was numerically zero (all shapes equal up to rigid
    /// motions).
    #[error("all {0} eigenvalues are numerically zero: the shapes do not vary")]
    NoVariation(usize),
    /// Shooting failed.
    #[error(transparent)]
    Geodesic(#[from] GeodesicError),
    /// The logarithm of a training shape failed.
    #[error("the logarithm of training shape {shape} (0-based) at the mean: {source}")]
    Logarithm {
        /// The shape (0-based, in input order).
        shape: usize,
        /// Why its geodesic failed.
        #[source]
        source: Box<GeodesicError>,
    },
    /// The logarithm of a shape to project failed.
    #[error("the logarithm at the mean of the shape to project: {0}")]
    ProjectedLogarithm(#[source] Box<GeodesicError>),
    /// Logarithms need the shell energy's geodesics.
    #[error(
        "logarithm tangents need a Shell model (a Euclidean model's tangents are displacements)"
    )]
    LogarithmsNeedShell,
    /// Wrong number of coefficients or wrong shape size.
    #[error("{0}")]
    Dimension(String),
}

impl ShapeModel {
    /// Number of kept modes.
    pub fn mode_count(&self) -> usize {
        self.modes.len()
    }

    /// Standard deviations `σ_k = sqrt(λ_k / m)`.
    pub fn sigmas(&self) -> Vec<f64> {
        self.eigenvalues
            .iter()
            .map(|l| (l / self.training_count as f64).sqrt())
            .collect()
    }

    /// Variances `λ_k / m`.
    pub fn variances(&self) -> Vec<f64> {
        self.eigenvalues
            .iter()
            .map(|l| l / self.training_count as f64)
            .collect()
    }

    /// Compactness `Σ_{i≤K} λ_i / Σ λ_i` for `K = 1 … k`.
    pub fn compactness(&self) -> Vec<f64> {
        let total: f64 = self.eigenvalues.iter().sum();
        let mut acc = 0.0;
        self.eigenvalues
            .iter()
            .map(|l| {
                acc += l;
                acc / total
            })
            .collect()
    }

    /// The topology of the faces.
    pub fn topology(&self) -> Result<Topology, ModelError> {
        Ok(Topology::new(self.mean.len() / 3, &self.faces)?)
    }

    /// The shell energy of this model's material on its topology.
    pub fn energy(&self) -> Result<ShellEnergy, ModelError> {
        Ok(ShellEnergy::new(self.topology()?, self.params))
    }

    /// The model's metric at its mean.
    pub fn metric(&self, energy: &ShellEnergy) -> Result<Metric, ModelError> {
        Metric::new(self.kind, energy, &self.mean)
    }
}

/// The Procrustes mean of `shapes`: repeatedly align every shape to the
/// current mean and average, from the first shape, until the mean moves by
/// less than `1e-12 ·` its bounding-box diagonal (at most `iterations`).
/// Returns the mean and the shapes aligned to it (whose average it is).
pub fn procrustes_mean(shapes: &[&[f64]], iterations: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let mut mean = shapes[0].to_vec();
    let size = shell_energy::geometry::bounding_box_diagonal(&mean).max(f64::MIN_POSITIVE);
    for _ in 0..iterations.max(1) {
        let aligned: Vec<Vec<f64>> = shapes.iter().map(|s| align_to(s, &mean)).collect();
        let next = average(&aligned);
        let moved = crate::align::rms_distance(&next, &mean);
        mean = next;
        if moved < 1e-12 * size {
            break;
        }
    }
    // Final alignment to the final mean; the mean is their exact average.
    let aligned: Vec<Vec<f64>> = shapes.iter().map(|s| align_to(s, &mean)).collect();
    let mean = average(&aligned);
    (mean, aligned)
}

fn average(shapes: &[Vec<f64>]) -> Vec<f64> {
    let mut acc = vec![0.0; shapes[0].len()];
    for s in shapes {
        for (a, v) in acc.iter_mut().zip(s) {
            *a += v;
        }
    }
    let m = shapes.len() as f64;
    acc.iter_mut().for_each(|a| *a /= m);
    acc
}

/// Builds a model of `shapes` (see the module docs); `progress` receives
/// the elastic mean's Newton iterations (Shell) and those of the
/// logarithms' geodesics ([`Tangents::Logarithms`]).
pub fn build_model(
    shapes: &[&[f64]],
    faces: &[[usize; 3]],
    options: &BuildOptions,
    mut progress: impl FnMut(BuildProgress<'_>),
) -> Result<ShapeModel, ModelError> {
    let m = shapes.len();
    if m < 2 {
        return Err(ModelError::TooFewShapes(m));
    }
    if options.kind == ModelKind::Euclidean && options.tangents != TangentOptions::Displacements {
        return Err(ModelError::LogarithmsNeedShell);
    }
    let topology = Topology::new(shapes[0].len() / 3, faces)?;
    let energy = ShellEnergy::new(topology, options.params);
    let (mean, aligned, mean_report, mean_levels) = match options.kind {
        ModelKind::Euclidean => {
            let (mean, aligned) = procrustes_mean(shapes, options.procrustes_iterations);
            (mean, aligned, None, None)
        }
        ModelKind::Shell => {
            let multires = options.mean.multires.filter(|mr| mr.levels > 1);
            let (result, levels) = match multires {
                Some(mr) if !matches!(options.mean.init, crate::mean::MeanInit::Given(_)) => {
                    let r = crate::multires::multires_mean(
                        &energy,
                        shapes,
                        &options.mean,
                        &mr,
                        |_, it| progress(BuildProgress::Mean(it)),
                    )
                    .map_err(|e| MeanError::Multires(Box::new(e)))?;
                    let levels = MeanLevels {
                        levels: r.levels,
                        coarse_starts: r.coarse_starts,
                    };
                    (r.mean, Some(levels))
                }
                _ => (
                    elastic_mean(&energy, shapes, &options.mean, |it| {
                        progress(BuildProgress::Mean(it))
                    })?,
                    None,
                ),
            };
            if !result.report.converged_to_round_off() {
                return Err(ModelError::MeanNotConverged(Box::new(result.report)));
            }
            let mean = result.positions;
            let aligned = shapes.iter().map(|s| align_to(s, &mean)).collect();
            (mean, aligned, Some(result.report), levels)
        }
    };
    let metric = Metric::new(options.kind, &energy, &mean)?;
    let tangents: Vec<Vec<f64>> = match &options.tangents {
        TangentOptions::Displacements => aligned.iter().map(|s| displacement(s, &mean)).collect(),
        TangentOptions::Logarithms(geodesic) => (0..m)
            .map(|shape| {
                let (v, path) = discrete_log(&energy, &mean, &aligned[shape], geodesic, |k, it| {
                    progress(BuildProgress::Logarithm {
                        shape,
                        of: m,
                        segments: k,
                        iteration: it,
                    })
                })
                .map_err(|e| ModelError::Logarithm {
                    shape,
                    source: Box::new(e),
                })?;
                progress(BuildProgress::LogarithmDone {
                    shape,
                    of: m,
                    geodesic: &path,
                });
                Ok(v)
            })
            .collect::<Result<_, ModelError>>()?,
    };
    let PrincipalModes {
        modes,
        eigenvalues,
        coefficients,
        dropped,
    } = principal_modes(&metric, &tangents, options.drop_tolerance)?;
    Ok(ShapeModel {
        kind: options.kind,
        faces: faces.to_vec(),
        mean,
        modes,
        eigenvalues,
        training_count: m,
        tangents: options.tangents.tangents(),
        coefficients,
        dropped,
        params: options.params,
        mean_report,
        mean_levels,
        mode_paths: None,
        provenance: String::new(),
    })
}

/// The principal modes of a set of displacements.
#[derive(Debug, Clone, PartialEq)]
pub struct PrincipalModes {
    /// `W_k`, by decreasing eigenvalue.
    pub modes: Vec<Vec<f64>>,
    /// `λ_k`.
    pub eigenvalues: Vec<f64>,
    /// `c_ik = g(W_k, U_i)`.
    pub coefficients: Vec<Vec<f64>>,
    /// Eigenvalues dropped as numerically zero.
    pub dropped: usize,
}

/// Modes, eigenvalues, training coefficients and the number of dropped
/// eigenvalues of tangent vectors `U_i` (tangents or logarithms,
/// [`Tangents`]) in `metric` (DESIGN §3).
pub fn principal_modes(
    metric: &Metric,
    tangents: &[Vec<f64>],
    drop_tolerance: f64,
) -> Result<PrincipalModes, ModelError> {
    let m = tangents.len();
    let applied: Vec<Vec<f64>> = tangents.iter().map(|u| metric.apply(u)).collect();
    let gram = DMatrix::from_fn(m, m, |i, j| dot(&tangents[i], &applied[j]));
    // Symmetrise against round-off in the sparse products.
    let gram = (&gram + gram.transpose()) * 0.5;
    let eig = SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let lmax = eig.eigenvalues[order[0]].max(0.0);
    let kept: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&k| eig.eigenvalues[k] > drop_tolerance * lmax && lmax > 0.0)
        .collect();
    if kept.is_empty() {
        return Err(ModelError::NoVariation(m));
    }
    // Sign convention (eigenvectors come with an arbitrary sign): the
    // training shape with the largest |c_ik| has c_ik > 0, so models built
    // twice, or on another machine, point their modes the same way.
    let signs: Vec<f64> = kept
        .iter()
        .map(|&k| {
            let col = eig.eigenvectors.column(k);
            let big = col
                .iter()
                .copied()
                .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
            if big < 0.0 { -1.0 } else { 1.0 }
        })
        .collect();
    let dim = tangents[0].len();
    let mut modes = Vec::with_capacity(kept.len());
    let mut eigenvalues = Vec::with_capacity(kept.len());
    for (&k, sign) in kept.iter().zip(&signs) {
        let l = eig.eigenvalues[k];
        let scale = sign * l.sqrt().recip();
        let mut w = vec![0.0; dim];
        for (i, u) in tangents.iter().enumerate() {
            let c = scale * eig.eigenvectors[(i, k)];
            for (a, b) in w.iter_mut().zip(u) {
                *a += c * b;
            }
        }
        modes.push(w);
        eigenvalues.push(l);
    }
    let coefficients = (0..m)
        .map(|i| {
            kept.iter()
                .zip(&signs)
                .map(|(&k, sign)| sign * eig.eigenvalues[k].sqrt() * eig.eigenvectors[(i, k)])
                .collect()
        })
        .collect();
    Ok(PrincipalModes {
        modes,
        eigenvalues,
        coefficients,
        dropped: m - kept.len(),
    })
}

/// `shape − mean`.
pub(crate) fn displacement(shape: &[f64], mean: &[f64]) -> Vec<f64> {
    shape.iter().zip(mean).map(|(a, b)| a - b).collect()
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `y = A x` for a CSC matrix.
pub(crate) fn sparse_apply(a: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.nrows()];
    crate::newton::sparse_mul_into(a, x, &mut y);
    y
}
