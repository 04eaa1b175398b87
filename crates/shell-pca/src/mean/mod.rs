//! The elastic (Fréchet) mean `X̂ = argmin_X Σ_i w_i W[X_i, X]` (DESIGN §3).
//!
//! The inputs are the *reference* arguments of the energy. The minimisation
//! is [`crate::newton::minimize`] on `F(X) = Σ_i w_i W[X_i, X]` with gradient
//! and Hessian from [`shell_energy::ShellEnergy::gradient_deformed_sum`] and
//! [`shell_energy::ShellEnergy::hessian_deformed_sum`], rigid motions removed
//! by 3-2-1 pinning ([`frame`]).
//!
//! Start: by default the *medoid*, the input with the smallest energy sum
//! `Σ_i w_i W[X_i, X_j]` — an actual shape, so no degenerate average on
//! articulated data; [`MeanInit::EuclideanAverage`] (the Procrustes mean)
//! and explicit starts are available.

pub mod frame;

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use shell_energy::{EnergyError, ShellEnergy};
use thiserror::Error;

use crate::align::align_to;
use crate::newton::{
    Iteration, LocalRelaxation, NewtonError, NewtonOptions, NewtonReport, Objective, Relaxed,
    minimize,
};
use crate::patch::VertexPatch;
use frame::PinnedFrame;

/// Where the mean's Newton solve starts.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum MeanInit {
    /// The input with the smallest weighted energy sum.
    #[default]
    Medoid,
    /// The Procrustes (Euclidean) mean of the inputs aligned by Kabsch.
    EuclideanAverage,
    /// Input number `k`.
    Shape(usize),
    /// Given positions (e.g. a warm start from a previous mean).
    Given(Vec<f64>),
}

/// Settings of [`elastic_mean`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeanOptions {
    /// Newton tolerances and constants.
    pub newton: NewtonOptions,
    /// The start.
    pub init: MeanInit,
    /// Weights `w_i` (default all 1).
    pub weights: Option<Vec<f64>>,
    /// Solve coarse to fine ([`crate::multires`]); `None` or one level:
    /// on the input mesh only. Ignored for a [`MeanInit::Given`] start
    /// (a warm start is already close).
    pub multires: Option<crate::multires::MultiresOptions>,
}

/// Iteration limit of the mean's default Newton options: articulated sets
/// need many projected steps (78 for ten horse-gallop frames).
pub const DEFAULT_MEAN_ITERATIONS: usize = 300;

impl Default for MeanOptions {
    fn default() -> Self {
        Self {
            newton: NewtonOptions {
                max_iterations: DEFAULT_MEAN_ITERATIONS,
                ..NewtonOptions::default()
            },
            init: MeanInit::default(),
            weights: None,
            multires: None,
        }
    }
}

/// The start that was actually used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StartUsed {
    /// The medoid, input `index`, with its energy sum.
    Medoid {
        /// Which input.
        index: usize,
        /// `Σ_i w_i W[X_i, X_index]`.
        energy_sum: f64,
    },
    /// The Procrustes mean.
    EuclideanAverage,
    /// An input chosen by the caller.
    Shape(usize),
    /// Positions given by the caller.
    Given,
}

/// An elastic mean with the report of its solve.
#[derive(Debug, Clone)]
pub struct ElasticMean {
    /// The mean shape (vertex-interleaved), in the frame of its start (the
    /// solve runs in the pinned frame and maps the result back).
    pub positions: Vec<f64>,
    /// `Σ_i w_i W[X_i, X̂]`.
    pub energy_sum: f64,
    /// The Newton report (its gradient norms are of the full gradient).
    pub report: NewtonReport,
    /// The start.
    pub start: StartUsed,
    /// The pinned frame of the solve (3-2-1 vertices of the start).
    pub frame: PinnedFrame,
}

/// Why a mean could not be computed.
#[derive(Debug, Error)]
pub enum MeanError {
    /// No input shapes.
    #[error("the mean needs at least one shape")]
    NoShapes,
    /// A start index past the inputs, or a start of the wrong length.
    #[error("invalid start: {0}")]
    InvalidStart(String),
    /// All vertices of the start are collinear: no 3-2-1 frame exists.
    #[error("the start shape is degenerate (collinear vertices)")]
    DegenerateStart,
    /// An energy evaluation failed (e.g. a degenerate reference face).
    #[error(transparent)]
    Energy(#[from] EnergyError),
    /// The Newton solve failed.
    #[error("Newton solve: {0}")]
    Newton(#[from] NewtonError<EnergyError>),
    /// A level of a multiresolution solve failed.
    #[error("multiresolution: {0}")]
    Multires(Box<crate::multires::MultiresError>),
}

/// `F(X) = Σ_i w_i W[X_i, X]` as a Newton objective.
pub struct MeanObjective<'a> {
    energy: &'a ShellEnergy,
    references: Vec<&'a [f64]>,
    weights: Vec<f64>,
}

impl<'a> MeanObjective<'a> {
    /// The objective for `references` with `weights` (all 1 if `None`).
    pub fn new(energy: &'a ShellEnergy, references: &[&'a [f64]], weights: Option<&[f64]>) -> Self {
        Self {
            energy,
            references: references.to_vec(),
            weights: weights.map_or_else(|| vec![1.0; references.len()], <[f64]>::to_vec),
        }
    }
}

impl Objective for MeanObjective<'_> {
    type Error = EnergyError;

    fn dim(&self) -> usize {
        self.energy.topology().dof_count()
    }

    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        self.energy.pattern().symbolic()
    }

    fn value(&self, x: &[f64]) -> Result<f64, EnergyError> {
        Ok(self
            .energy
            .energy_sum(&self.references, Some(&self.weights), x)?
            .total)
    }

    fn gradient(&self, x: &[f64], out: &mut [f64]) -> Result<(), EnergyError> {
        self.energy
            .gradient_deformed_sum(&self.references, Some(&self.weights), x, out)
    }

    fn hessian(&self, x: &[f64], out: &mut SparseColMat<usize, f64>) -> Result<(), EnergyError> {
        self.energy
            .hessian_deformed_sum(&self.references, Some(&self.weights), x, out)
    }

    /// Relaxes the stiff vertices ([`VertexPatch::of_stiff_vertices`]): the
    /// same energy sum on their [`VertexPatch`], over their positions
    /// alone, by [`VertexPatch::relax`].
    fn relax(
        &self,
        x: &mut [f64],
        gradient: &mut [f64],
        fixed: &[usize],
        options: &LocalRelaxation,
    ) -> Result<Relaxed, EnergyError> {
        let Some(patch) = VertexPatch::of_stiff_vertices(self.energy, gradient, options) else {
            return Ok(Relaxed::Unchanged);
        };
        let references: Vec<Vec<f64>> = self.references.iter().map(|r| patch.restrict(r)).collect();
        let references: Vec<&[f64]> = references.iter().map(Vec::as_slice).collect();
        let objective = MeanObjective::new(patch.energy(), &references, Some(&self.weights));
        let mut local = patch.restrict(x);
        patch.relax(&objective, &mut local, 1, fixed, options, x, gradient)
    }

    fn convex_hessian(
        &self,
        x: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<bool, EnergyError> {
        self.energy.hessian_deformed_sum_projected(
            &self.references,
            Some(&self.weights),
            x,
            out,
        )?;
        Ok(true)
    }
}

/// The Procrustes mean: every shape aligned to the running average (three
/// rounds, starting from the first shape), then averaged.
pub fn euclidean_average(shapes: &[&[f64]]) -> Vec<f64> {
    let mut mean = shapes[0].to_vec();
    for _ in 0..3 {
        let mut acc = vec![0.0; mean.len()];
        for s in shapes {
            for (a, v) in acc.iter_mut().zip(align_to(s, &mean)) {
                *a += v;
            }
        }
        mean = acc.into_iter().map(|v| v / shapes.len() as f64).collect();
    }
    mean
}

/// The index and energy sum of the medoid `argmin_j Σ_i w_i W[X_i, X_j]`.
pub fn medoid(
    energy: &ShellEnergy,
    shapes: &[&[f64]],
    weights: Option<&[f64]>,
) -> Result<(usize, f64), EnergyError> {
    let mut best = (0, f64::INFINITY);
    for (j, x) in shapes.iter().enumerate() {
        let s = energy.energy_sum(shapes, weights, x)?.total;
        if s < best.1 {
            best = (j, s);
        }
    }
    Ok(best)
}

/// Computes the elastic mean of `shapes` (see the module docs);
/// `progress` receives every Newton iteration.
pub fn elastic_mean(
    energy: &ShellEnergy,
    shapes: &[&[f64]],
    options: &MeanOptions,
    progress: impl FnMut(&Iteration),
) -> Result<ElasticMean, MeanError> {
    if shapes.is_empty() {
        return Err(MeanError::NoShapes);
    }
    // (No let chain: the library's MSRV is 1.87.)
    let multires = options
        .multires
        .filter(|mr| mr.levels > 1 && !matches!(options.init, MeanInit::Given(_)));
    if let Some(mr) = multires {
        let mut progress = progress;
        return crate::multires::multires_mean(energy, shapes, options, &mr, |_, it| progress(it))
            .map(|m| m.mean)
            .map_err(|e| MeanError::Multires(Box::new(e)));
    }
    single_level_mean(energy, shapes, options, progress)
}

/// [`elastic_mean`] on the input mesh only (`options.multires` ignored).
pub(crate) fn single_level_mean(
    energy: &ShellEnergy,
    shapes: &[&[f64]],
    options: &MeanOptions,
    progress: impl FnMut(&Iteration),
) -> Result<ElasticMean, MeanError> {
    if shapes.is_empty() {
        return Err(MeanError::NoShapes);
    }
    let weights = options.weights.as_deref();
    let (start_x, start) = match &options.init {
        MeanInit::Medoid => {
            let (index, energy_sum) = medoid(energy, shapes, weights)?;
            (
                shapes[index].to_vec(),
                StartUsed::Medoid { index, energy_sum },
            )
        }
        MeanInit::EuclideanAverage => (euclidean_average(shapes), StartUsed::EuclideanAverage),
        MeanInit::Shape(k) => {
            let s = shapes
                .get(*k)
                .ok_or_else(|| MeanError::InvalidStart(format!("shape {k} of {}", shapes.len())))?;
            (s.to_vec(), StartUsed::Shape(*k))
        }
        MeanInit::Given(x) => {
            if x.len() != shapes[0].len() {
                return Err(MeanError::InvalidStart(format!(
                    "{} coordinates, the shapes have {}",
                    x.len(),
                    shapes[0].len()
                )));
            }
            (x.clone(), StartUsed::Given)
        }
    };
    let frame = PinnedFrame::choose(&start_x).ok_or(MeanError::DegenerateStart)?;
    let mut x = frame.motion_into(&start_x).apply(&start_x);
    let objective = MeanObjective::new(energy, shapes, weights);
    let report = minimize(
        &objective,
        &mut x,
        &frame.fixed_dofs(),
        &options.newton,
        progress,
    )?;
    let energy_sum = report.final_value;
    // Back from the pinned frame (an exact rigid motion: energies and
    // gradient norms are unchanged) into the start's frame, so the mean
    // sits where the data does instead of lying along the pinned axes.
    let positions = frame.motion_into(&start_x).inverse().apply(&x);
    Ok(ElasticMean {
        positions,
        energy_sum,
        report,
        start,
        frame,
    })
}
