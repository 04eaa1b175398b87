//! Multiresolution solves (paper §5): the shapes of a set are simplified
//! *together* ([`simplify`]: one collapse sequence, so every level shares
//! one connectivity), the elastic mean is solved on the coarsest level, and
//! each solution is prolongated ([`prolong`]) to the next finer level as
//! its start.
//!
//! Levels: `L` levels keep `n · f^{(L−1−k)/(L−1)}` vertices on level `k`
//! (`k = 0` coarsest, `L − 1` the input mesh), `f` the coarsest fraction
//! (default 0.1, as the reference implementation's 5–10 %). The energy of a
//! coarse level is the same `W` with the same `μ, λ, γ` on the coarse mesh.
//! Coarse levels are solved to a relative gradient tolerance of
//! `max(1e-6, tol)` (they only provide a start); the finest to the
//! caller's tolerance, so the result is a minimiser of the fine problem,
//! checked by the same full-gradient test as a single-level solve. A mean
//! from the medoid solves its coarsest level from several inputs and goes
//! on from the lowest coarse minimum ([`MultiresOptions::coarse_starts`]).

pub mod prolong;
pub mod simplify;

use shell_energy::{ShellEnergy, Topology, TopologyError};
use thiserror::Error;

use crate::mean::{
    ElasticMean, MeanError, MeanInit, MeanOptions, StartUsed, euclidean_average, single_level_mean,
};
use crate::newton::{Iteration, NewtonOptions, NewtonReport};
pub use prolong::Prolongation;
pub use simplify::{Simplified, SimplifyOptions, simplify_groupwise};

/// How a coarse solution becomes the next level's start (see [`prolong`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProlongationKind {
    /// The reference's detail carried by a blend of per-vertex rigid
    /// motions fitted to the coarse one-rings
    /// ([`Prolongation::apply_rigid_blend`]). Measured on the first five
    /// FAUST registrations (repaired, 10 % coarsest): the restricted
    /// single-level mean prolongates to a start of energy sum 0.885 (the
    /// displacement rule: 2.46) from which the fine solve returns to that
    /// same mean in 7 iterations (the displacement rule: another minimum,
    /// 0.667, after 176).
    #[default]
    RigidBlend,
    /// The reference's detail moved by the barycentric interpolation of
    /// the coarse displacements (smooth, but a rotated limb shears its
    /// detail by the rotation angle times its offset from the coarse
    /// triangle).
    Displacement,
    /// Every removed vertex rebuilt in the frame of one coarse triangle
    /// (exact for similarity transforms, but creased along coarse edges).
    LocalFrames,
}

/// Settings of a multiresolution solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultiresOptions {
    /// Number of levels `L ≥ 1` (1: the input mesh only).
    pub levels: usize,
    /// Vertex fraction of the coarsest level.
    pub coarsest_fraction: f64,
    /// Collapse thresholds (the target count is set per level).
    pub simplify: SimplifyOptions,
    /// How each solution is carried to the next level.
    pub prolongation: ProlongationKind,
    /// Starts of a mean's coarsest solve ([`multires_mean`] from the
    /// medoid): the inputs of lowest energy sum on that level, the medoid
    /// first, each solved to its own coarse minimum; the lowest one goes
    /// on to the finer levels (with the medoid's detail). 1: the medoid
    /// only. Ignored by geodesics and by a mean with another start.
    pub coarse_starts: usize,
}

impl MultiresOptions {
    /// `levels` levels, coarsest 10 % of the vertices, up to 10 coarse
    /// starts of a mean.
    pub fn with_levels(levels: usize) -> Self {
        Self {
            levels,
            coarsest_fraction: 0.1,
            simplify: SimplifyOptions::to_vertices(0),
            prolongation: ProlongationKind::default(),
            coarse_starts: 10,
        }
    }
}

/// Why a multiresolution solve failed.
#[derive(Debug, Error)]
pub enum MultiresError {
    /// No shapes.
    #[error("a multiresolution solve needs at least one shape")]
    NoShapes,
    /// A coarse level is not a valid mesh (a bug in the simplification).
    #[error("coarse level {level} is not a valid mesh: {source}")]
    CoarseTopology {
        /// The level (0 coarsest).
        level: usize,
        /// Why.
        source: TopologyError,
    },
    /// A level's mean failed.
    #[error("level {level} ({vertices} vertices): {source}")]
    Mean {
        /// The level (0 coarsest).
        level: usize,
        /// Its vertex count.
        vertices: usize,
        /// Why.
        source: MeanError,
    },
}

/// The coarse levels of a mesh set, coarsest first: `levels[k]` maps the
/// vertices of level `k` into level `k + 1` (the last into the input mesh).
#[derive(Debug, Clone, PartialEq)]
pub struct Hierarchy {
    /// One simplification per coarse level.
    pub levels: Vec<Simplified>,
}

impl Hierarchy {
    /// Simplifies `shapes` (sharing `faces`) into `options.levels − 1`
    /// coarse levels.
    pub fn build(
        faces: &[[usize; 3]],
        shapes: &[&[f64]],
        options: &MultiresOptions,
    ) -> Result<Self, MultiresError> {
        let Some(first) = shapes.first() else {
            return Err(MultiresError::NoShapes);
        };
        let n = first.len() / 3;
        let l = options.levels.max(1);
        let mut levels = Vec::new();
        let mut faces = faces.to_vec();
        let mut current: Vec<Vec<f64>> = shapes.iter().map(|s| s.to_vec()).collect();
        // From the finest coarse level down to the coarsest.
        for k in (0..l - 1).rev() {
            let fraction = options
                .coarsest_fraction
                .powf((l - 1 - k) as f64 / (l - 1) as f64);
            let target = ((n as f64) * fraction).round().max(4.0) as usize;
            let refs: Vec<&[f64]> = current.iter().map(Vec::as_slice).collect();
            let level = simplify_groupwise(
                &faces,
                &refs,
                &SimplifyOptions {
                    target_vertices: target,
                    ..options.simplify
                },
            )?;
            Topology::new(level.kept.len(), &level.faces)
                .map_err(|source| MultiresError::CoarseTopology { level: k, source })?;
            current = current.iter().map(|s| level.restrict(s)).collect();
            faces = level.faces.clone();
            levels.push(level);
        }
        levels.reverse();
        Ok(Self { levels })
    }

    /// [`Self::build`] for the faces of `energy`'s mesh.
    pub fn for_energy(
        energy: &ShellEnergy,
        shapes: &[&[f64]],
        options: &MultiresOptions,
    ) -> Result<Self, MultiresError> {
        let faces: Vec<[usize; 3]> = energy
            .topology()
            .faces()
            .iter()
            .map(|t| t.map(|v| v as usize))
            .collect();
        Self::build(&faces, shapes, options)
    }

    /// The energy of level `k` (same `μ, λ, γ` as `fine`), `None` for the
    /// input mesh itself (`k` = the number of coarse levels).
    pub fn level_energy(
        &self,
        k: usize,
        fine: &ShellEnergy,
    ) -> Result<Option<ShellEnergy>, MultiresError> {
        let Some(level) = self.levels.get(k) else {
            return Ok(None);
        };
        let topology = Topology::new(level.kept.len(), &level.faces)
            .map_err(|source| MultiresError::CoarseTopology { level: k, source })?;
        Ok(Some(ShellEnergy::new(topology, *fine.params())))
    }

    /// The Newton settings of a coarse level: `fine`'s, with the relative
    /// tolerance loosened to `max(1e-6, tol)` (a coarse solution is only a
    /// start for the next level).
    pub fn coarse_newton(fine: &NewtonOptions) -> NewtonOptions {
        NewtonOptions {
            relative_tolerance: fine.relative_tolerance.max(1e-6),
            ..*fine
        }
    }

    /// A fine shape restricted to every level, coarsest first, the input
    /// itself last.
    pub fn restrict_all(&self, fine: &[f64]) -> Vec<Vec<f64>> {
        let mut out = vec![fine.to_vec()];
        for level in self.levels.iter().rev() {
            let next = level.restrict(out.last().map_or(&[][..], Vec::as_slice));
            out.push(next);
        }
        out.reverse();
        out
    }
}

/// One level of a multiresolution mean.
#[derive(Debug, Clone)]
pub struct LevelSolve {
    /// Vertices of the level.
    pub vertices: usize,
    /// Faces of the level.
    pub faces: usize,
    /// `Σ_i w_i W[X_i, X̂]` on that level.
    pub energy_sum: f64,
    /// Its Newton report.
    pub report: NewtonReport,
}

/// A multiresolution elastic mean: the fine mean and one report per level
/// (coarsest first; the last is the input mesh).
#[derive(Debug, Clone)]
pub struct MultiresMean {
    /// The mean on the input mesh (its `start` is the coarsest level's).
    pub mean: ElasticMean,
    /// Every level's solve.
    pub levels: Vec<LevelSolve>,
    /// The coarsest level's solves from each start tried
    /// ([`MultiresOptions::coarse_starts`]; the medoid first), with the
    /// one that went on marked; empty when only one start was tried.
    pub coarse_starts: Vec<CoarseStart>,
}

/// One start of a mean's coarsest solve.
#[derive(Debug, Clone)]
pub struct CoarseStart {
    /// The input it started from.
    pub shape: usize,
    /// `Σ_i w_i W[X_i, X]` at that input (the ranking that chose it).
    pub start_energy_sum: f64,
    /// At the coarse minimum it reached.
    pub energy_sum: f64,
    /// Its Newton report.
    pub report: NewtonReport,
    /// Whether this minimum went on to the finer levels (the lowest
    /// converged one).
    pub chosen: bool,
}

/// The elastic mean of `shapes` solved coarse to fine (see the module
/// docs) with `options` (its `init` applies on the coarsest level; on each
/// finer level the prolongation's reference is that same start shape, e.g.
/// the medoid, on that level). `progress(level, iteration)` receives every
/// Newton iteration (of the coarsest level: those of the medoid's start).
///
/// From the medoid (the default start), the coarsest level is solved from
/// up to [`MultiresOptions::coarse_starts`] inputs, those of lowest energy
/// sum on that level, and the lowest coarse minimum is prolongated, still
/// with the medoid's detail. The mean's problem has many minima on
/// articulated sets, and which one a Newton solve reaches depends on its
/// start; the coarse level is cheap enough to look at several. Measured
/// on all ten FAUST registrations (repaired, 10 % coarsest, 689 vertices):
/// the ten coarse starts reach coarse minima 1.1883–1.2142 in 0.2–0.4 s
/// each, and prolongated the lowest (from `tr_reg_019`, ranked 9th) leads
/// to the fine minimum 1.57088, the medoid's alone to 1.59000, and the
/// single-level solve from the medoid to 1.58669; on the first five the
/// lowest coarse minimum leads to the same fine one as the medoid's
/// (0.5961071, single level 0.5961271), and on `goast-cactus` every start
/// reaches the same coarse minimum.
pub fn multires_mean(
    energy: &ShellEnergy,
    shapes: &[&[f64]],
    options: &MeanOptions,
    multires: &MultiresOptions,
    mut progress: impl FnMut(usize, &Iteration),
) -> Result<MultiresMean, MultiresError> {
    if shapes.is_empty() {
        return Err(MultiresError::NoShapes);
    }
    let hierarchy = Hierarchy::for_energy(energy, shapes, multires)?;
    let per_shape: Vec<Vec<Vec<f64>>> = shapes.iter().map(|s| hierarchy.restrict_all(s)).collect();
    let l = hierarchy.levels.len() + 1;
    // A given start on every level.
    let given = match &options.init {
        MeanInit::Given(x) => Some(hierarchy.restrict_all(x)),
        _ => None,
    };
    let mut levels = Vec::with_capacity(l);
    let mut coarse_starts = Vec::new();
    let mut start: Option<Vec<f64>> = None;
    let mut first_start = None;
    let mut result = None;
    for k in 0..l {
        let level_shapes: Vec<&[f64]> = per_shape.iter().map(|s| s[k].as_slice()).collect();
        let level_energy = hierarchy.level_energy(k, energy)?;
        let e = level_energy.as_ref().unwrap_or(energy);
        let mut level_options = options.clone();
        if k + 1 < l {
            level_options.newton = Hierarchy::coarse_newton(&options.newton);
        }
        level_options.init = match (&start, &given) {
            (Some(x), _) => MeanInit::Given(x.clone()),
            (None, Some(g)) => MeanInit::Given(g[0].clone()),
            (None, None) => options.init.clone(),
        };
        let vertices = level_shapes[0].len() / 3;
        let level_error = |source| MultiresError::Mean {
            level: k,
            vertices,
            source,
        };
        let mut m = single_level_mean(e, &level_shapes, &level_options, |it| progress(k, it))
            .map_err(level_error)?;
        if k == 0 && options.init == MeanInit::Medoid && multires.coarse_starts > 1 {
            let (best, starts) =
                other_coarse_starts(e, &level_shapes, &level_options, &m, multires.coarse_starts)
                    .map_err(level_error)?;
            if let Some(best) = best {
                // The medoid stays the prolongation's reference.
                let medoid = m.start;
                m = best;
                first_start = Some(medoid);
            }
            coarse_starts = starts;
        }
        levels.push(LevelSolve {
            vertices,
            faces: e.topology().faces().len(),
            energy_sum: m.energy_sum,
            report: m.report.clone(),
        });
        if first_start.is_none() {
            first_start = Some(m.start);
        }
        if k + 1 < l {
            // The shape the coarsest solve started from, on the next level.
            let reference: Vec<f64> = match (first_start, &given) {
                (Some(StartUsed::Medoid { index, .. }) | Some(StartUsed::Shape(index)), _) => {
                    per_shape[index][k + 1].clone()
                }
                (_, Some(g)) => g[k + 1].clone(),
                _ => {
                    let next: Vec<&[f64]> = per_shape.iter().map(|s| s[k + 1].as_slice()).collect();
                    euclidean_average(&next)
                }
            };
            let prolongation = Prolongation::new(&hierarchy.levels[k], &reference);
            start = Some(match multires.prolongation {
                ProlongationKind::RigidBlend => prolongation.apply_rigid_blend(&m.positions),
                ProlongationKind::Displacement => prolongation.apply_displacement(&m.positions),
                ProlongationKind::LocalFrames => prolongation.apply(&m.positions),
            });
        }
        result = Some(m);
    }
    let mut mean = result.ok_or(MultiresError::NoShapes)?;
    if let Some(chosen) = coarse_starts.iter().find(|c| c.chosen) {
        mean.start = match first_start {
            Some(StartUsed::Medoid { index, energy_sum }) if index == chosen.shape => {
                StartUsed::Medoid { index, energy_sum }
            }
            _ => StartUsed::Shape(chosen.shape),
        };
    } else if let Some(s) = first_start {
        mean.start = s;
    }
    Ok(MultiresMean {
        mean,
        levels,
        coarse_starts,
    })
}

/// Coarse minima whose energy sums differ by less than this relative
/// amount count as the same (cactus and horse: every start reaches one
/// minimum, equal to 7–8 digits).
const SAME_MINIMUM: f64 = 1e-7;

/// The coarsest level's other starts (see [`multires_mean`]): the inputs
/// ranked by their energy sum after the medoid, up to `count` starts with
/// the medoid's solve `medoid`, each solved as `options` says (in parallel
/// on native targets). Returns the lowest converged minimum if it is not
/// the medoid's, and every start's record (the medoid's first). A start
/// whose solve fails is left out; only an error in the ranking is an
/// error.
fn other_coarse_starts(
    energy: &ShellEnergy,
    shapes: &[&[f64]],
    options: &MeanOptions,
    medoid: &ElasticMean,
    count: usize,
) -> Result<(Option<ElasticMean>, Vec<CoarseStart>), MeanError> {
    let StartUsed::Medoid {
        index: medoid_index,
        energy_sum: medoid_sum,
    } = medoid.start
    else {
        return Ok((None, Vec::new()));
    };
    let weights = options.weights.as_deref();
    let mut ranked = Vec::with_capacity(shapes.len());
    for (j, x) in shapes.iter().enumerate() {
        if j != medoid_index {
            ranked.push((energy.energy_sum(shapes, weights, x)?.total, j));
        }
    }
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    ranked.truncate(count.saturating_sub(1));
    let solve = |&(_, j): &(f64, usize)| {
        let start = MeanOptions {
            init: MeanInit::Shape(j),
            ..options.clone()
        };
        single_level_mean(energy, shapes, &start, |_| {}).ok()
    };
    #[cfg(not(target_arch = "wasm32"))]
    let solved: Vec<Option<ElasticMean>> = {
        use rayon::prelude::*;
        ranked.par_iter().map(solve).collect()
    };
    #[cfg(target_arch = "wasm32")]
    let solved: Vec<Option<ElasticMean>> = ranked.iter().map(solve).collect();
    let mut records = vec![CoarseStart {
        shape: medoid_index,
        start_energy_sum: medoid_sum,
        energy_sum: medoid.energy_sum,
        report: medoid.report.clone(),
        chosen: false,
    }];
    let mut best: (usize, f64) = (0, f64::INFINITY);
    if medoid.report.converged() {
        best = (0, medoid.energy_sum);
    }
    let mut means = vec![None];
    for (&(start_energy_sum, shape), m) in ranked.iter().zip(solved) {
        let Some(m) = m else { continue };
        // Lower by more than the round-off of solves stopped at a relative
        // gradient of 1e-6: the same minimum reached from two starts
        // differs in the last digits, and the earlier start then stays.
        let lower = !best.1.is_finite() || m.energy_sum < best.1 - SAME_MINIMUM * best.1.abs();
        if m.report.converged() && lower {
            best = (records.len(), m.energy_sum);
        }
        records.push(CoarseStart {
            shape,
            start_energy_sum,
            energy_sum: m.energy_sum,
            report: m.report.clone(),
            chosen: false,
        });
        means.push(Some(m));
    }
    records[best.0].chosen = true;
    Ok((means.swap_remove(best.0), records))
}

#[cfg(test)]
mod tests;
