//! Discrete geodesics: `min E[y_0, …, y_K] = K Σ_k W[y_{k−1}, y_k]` over the
//! interior shapes with fixed end points (DESIGN §4), and the discrete
//! logarithm `LOG^K_y(z) = K (y_1 − y)`.
//!
//! Unknowns: the interior shapes `y_1 … y_{K−1}` stacked (`x[(k−1)·3n + 3i + j]`
//! = coordinate `j` of vertex `i` of `y_k`). Gradient of interior shape `k`:
//! `K (∂₂W[y_{k−1}, y_k] + ∂₁W[y_k, y_{k+1}])`. Hessian: block-tridiagonal
//! ([`super::blocks`]), diagonal block `K (∂₂²W[y_{k−1}, y_k] + ∂₁²W[y_k, y_{k+1}])`,
//! block `(k, k+1)` = `K ∂₁∂₂W[y_k, y_{k+1}]` (rows `y_k`, columns `y_{k+1}`)
//! and block `(k+1, k)` its transpose.
//!
//! `W` is invariant under a rigid motion of either argument alone, so `E` is
//! invariant under an independent rigid motion of every interior shape: each
//! one is pinned in its own 3-2-1 frame ([`crate::mean::frame`]), six DOFs per
//! free shape. The solve stops on the *full* gradient norm, so every interior
//! shape satisfies its Euler–Lagrange equation to the tolerance.

use std::cmp::Ordering;
use std::sync::{Mutex, PoisonError};

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use shell_energy::{EnergyError, HessianKind, JointHessianValues, ShellEnergy};

use super::GeodesicError;
use super::blocks::{BlockTerm, BlockTridiagonal};
use crate::align::{align_to, rigid_alignment};
use crate::mean::frame::{PinnedFrame, least_moving_vertices};
use crate::mean::{MeanInit, MeanOptions, single_level_mean};
use crate::multires::{Hierarchy, MultiresOptions, Prolongation};
use crate::newton::{
    AfterDampedStep, FinishingStep, FirstStep, HessianReuse, HessianUsed, Iteration, LinearSolver,
    LocalRelaxation, NewtonError, NewtonOptions, NewtonReport, NewtonWorkspace, Objective,
    RelaxationPoint, Relaxed, minimize_in,
};
use crate::parallel::{join, try_map};
use crate::patch::VertexPatch;

/// How the interior shapes of a geodesic are initialised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GeodesicInit {
    /// Coarse to fine in `K` (while `K` is even, solve with `K/2` segments
    /// first), every new interior shape an *elastic average* of its two
    /// neighbours: `argmin_y (1 − t) W[y_a, y] + t W[y_b, y]`
    /// ([`crate::mean::elastic_mean`] with weights, started from the
    /// neighbour of lower weighted energy, to the relative tolerance
    /// [`GeodesicOptions::average_tolerance`]); the coarsest level's shapes
    /// are averages of the two ends at `t = k/K`, inserted shapes averages
    /// of consecutive shapes at `t = ½` (the averages of one level are
    /// independent and solved in parallel). Unlike a linear blend, an
    /// average of two articulated poses keeps its limbs and hands intact:
    /// measured on FAUST
    /// `tr_reg_000 → tr_reg_003` (repaired), the `K = 2` level converges in
    /// 14 iterations from the average and not at all from the blend (its
    /// hands crumple into folded triangles). The
    /// start matters: the average of that pair started from `tr_reg_000`
    /// is another local minimum (energy sum 0.0552 against 0.0457 from
    /// `tr_reg_003`, the medoid) where the geodesic's line search fails.
    #[default]
    ElasticAverages,
    /// As [`GeodesicInit::ElasticAverages`], but every average of two
    /// consecutive shapes (the levels after the coarsest) is started from
    /// their aligned midpoint ([`MeanInit::EuclideanAverage`]), which is
    /// second-order close to it where the neighbour is only first-order
    /// close; the coarsest level's averages of the two ends still start
    /// from the end of lower weighted energy. Measured on FAUST
    /// `tr_reg_000 → tr_reg_003`, `K = 8`, repaired with
    /// `RepairCreases::Smoothed`: the six inserted averages 91 → 45 Newton
    /// iterations in all and the geodesic 25.4 → 21.1 s, the same path
    /// energy; `tr_reg_000 → tr_reg_012` (two subjects): the averages 53 →
    /// 46 iterations, the same energy, no faster (41.8 / 43.3 s: the `K = 8`
    /// solve dominates). Not the default: with the repair's creases left in
    /// (`RepairCreases::Ignored`) the same pair goes to another, lower
    /// minimum (0.1689 against 0.1942) but only after 155 `K = 8`
    /// iterations (195 s instead of 37 s). Measured again in session 24,
    /// `K = 8`, against the default start: `tr_reg_000 → tr_reg_003`
    /// (repaired) the lower minimum after 76 iterations, 95 s against
    /// 17.7 s; `→ tr_reg_012` the same energy, 25.4 s against 29.1 s;
    /// `tr_reg_003 → tr_reg_025` a lower minimum (0.35689 against
    /// 0.36551), 37.6 s against 58.7 s; finger0 → finger1 and the cactus
    /// pairs the same energies, 1.5 / 4.9 / 4.9 s against 2.2 / 7.3 /
    /// 6.2 s. With `RepairCreases::Smoothed` the three FAUST pairs take
    /// 12.4–12.8 s, 17.6 s and 16.6–17.9 s (E = 0.12914, 0.32178,
    /// 0.34032; their repaired ends differ from the default repair's).
    ElasticAveragesFromMidpoints,
    /// Coarse to fine in `K` as above, each inserted shape the midpoint of
    /// its neighbours (the second rigidly aligned to the first), the
    /// coarsest level from the linear blend: cheaper where consecutive
    /// shapes differ little.
    LinearMidpoints,
    /// The aligned linear blend `(1 − k/K) y_0 + (k/K) y_K` directly.
    LinearBlend,
}

impl GeodesicInit {
    /// The name in model files and the CLI (`"elastic-averages"`,
    /// `"elastic-averages-from-midpoints"`, `"linear-midpoints"`,
    /// `"linear-blend"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::ElasticAverages => "elastic-averages",
            Self::ElasticAveragesFromMidpoints => "elastic-averages-from-midpoints",
            Self::LinearMidpoints => "linear-midpoints",
            Self::LinearBlend => "linear-blend",
        }
    }

    /// The start named `name` (see [`Self::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Self::ElasticAverages,
            Self::ElasticAveragesFromMidpoints,
            Self::LinearMidpoints,
            Self::LinearBlend,
        ]
        .into_iter()
        .find(|i| i.name() == name)
    }
}

/// What the first Newton iteration of each finer level in `K` (after the
/// coarsest, see [`GeodesicInit::ElasticAverages`]) tries first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FinerLevelStart {
    /// As [`GeodesicOptions::newton`] says ([`NewtonOptions::first_step`]).
    AsOptions,
    /// The convex stand-in ([`FirstStep::ConvexStandIn`]) when the coarsest
    /// level's first iteration took it (its exact Hessian was indefinite at
    /// its start), else as [`GeodesicOptions::newton`] says. Every level
    /// starts from elastic averages of the level before, alike in how far
    /// they are from the geodesic: on FAUST `tr_reg_000 → tr_reg_003` and
    /// `→ tr_reg_012` (repaired) the first exact Hessian of every level
    /// `K = 2, 4, 8` was indefinite, each failed attempt an assembly and a
    /// partial factorisation of the whole path Hessian; on finger0 →
    /// finger1 and the cactus pairs the `K = 2` level's was not, and
    /// nothing changes there.
    #[default]
    LikeCoarsestLevel,
}

/// Which three vertices of each interior shape pin its rigid motion while
/// a path is solved (a 3-2-1 frame, [`PinnedFrame`]). The pins change
/// neither the problem nor its minimisers (every `W` is invariant under
/// rigid motions of either shape), only how far each Newton step must
/// carry rigid motions: the step is linear, so a rotation it carries
/// stretches the shape by the square of the angle, which the quadratic
/// model does not see.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PinnedVertices {
    /// Spread over the whole shape ([`PinnedFrame::choose`]): on a body,
    /// a fingertip, a toe and a hand, the parts that move most between
    /// poses, so that each step moves the rest of the body rigidly about
    /// them.
    Spread,
    /// Spread over the `fraction` (in `(0, 1]`, else
    /// [`GeodesicError::PinnedFraction`]) of the vertices that move least
    /// between the path's two ends ([`least_moving_vertices`], the end rigidly
    /// aligned to the start; [`PinnedFrame::choose_among`]). The default,
    /// with a quarter: on FAUST `K = 8` `tr_reg_024 → tr_reg_063` the
    /// spread pins (vertices 3425, 414 and one of the hand's 2445–2563 or
    /// 5907–6135) had the path's exact Newton steps largest around the
    /// hand pin; the interior shapes' way from the `K = 8` start to the
    /// solution (pinned coordinates) 7.2 → 4.1, the `K = 4` level's 17.4 →
    /// 11.4, iterations `K = 2 / 4 / 8` 24 / 27 / 40 → 16 / 19 / 19, the
    /// same path energy. A tenth reached a higher minimum there; a half,
    /// one on `tr_reg_003 → tr_reg_025`.
    LeastMoving {
        /// The fraction of vertices the pins are chosen from, in `(0, 1]`.
        fraction: f64,
    },
}

impl Default for PinnedVertices {
    fn default() -> Self {
        Self::LeastMoving { fraction: 0.25 }
    }
}

impl PinnedVertices {
    /// The frames of the interior shapes `path[1 .. K]` of a path from
    /// `path[0]` to `path[K]` (`K ≥ 2`).
    fn frames(self, path: &[Vec<f64>]) -> Result<Vec<PinnedFrame>, GeodesicError> {
        let k = path.len() - 1;
        let candidates = match self {
            Self::Spread => None,
            Self::LeastMoving { fraction } => {
                Some(least_moving_vertices(&path[0], &path[k], fraction))
            }
        };
        path[1..k]
            .iter()
            .map(|y| {
                match &candidates {
                    Some(c) => PinnedFrame::choose_among(y, c),
                    None => PinnedFrame::choose(y),
                }
                .ok_or(GeodesicError::DegenerateShape)
            })
            .collect()
    }
}

/// Settings of [`discrete_geodesic`].
#[derive(Debug, Clone, PartialEq)]
pub struct GeodesicOptions {
    /// Number of segments `K ≥ 1` (the path has `K + 1` shapes).
    pub segments: usize,
    /// Newton tolerances and constants (stop on the full gradient of `E`).
    /// The default solves each Newton system by block CG
    /// ([`LinearSolver::BLOCK_JACOBI_CG`], one block per interior shape,
    /// the shapes `y_1, y_3, …` of the even blocks `0, 2, …` eliminated
    /// exactly and CG on `y_2, y_4, …`,
    /// [`crate::newton::BlockElimination::AlternateBlocks`]):
    /// the Cholesky factorisation of the whole block-tridiagonal Hessian
    /// fills in across the shapes (FAUST `K = 8`, 145 k DOFs: 5.7 s per
    /// factorisation against 0.3 s for the seven shapes' own factors and
    /// ≈ 45 ms per CG iteration), and the elastic averages' single-shape
    /// solves use Cholesky either way. An exact Hessian is reused for one
    /// step after a fast step ([`HessianReuse::AFTER_FAST_STEPS`]), and
    /// the iteration after a damped exact step goes straight to the convex
    /// stand-in ([`AfterDampedStep::ConvexStandIn`]; the averages inherit
    /// both). Where quadratic convergence predicts that one fresh step ends
    /// the solve, the last level in `K` takes a fresh Hessian solved to the
    /// stopping test ([`FinishingStep::FreshExact`]); the averages and the
    /// coarser levels, which are only starts, go on as usual
    /// ([`FinishingStep::AsUsual`]): with the finishing step there too,
    /// their ends moved and three of thirteen FAUST pairs went to other
    /// `K = 8` minima (`tr_reg_063 → tr_reg_095` to a higher one, 0.39393
    /// against 0.39073), 221 → 226 `K = 8` iterations in all.
    pub newton: NewtonOptions,
    /// The initialisation (on the coarsest mesh when `multires` is set).
    pub init: GeodesicInit,
    /// Spatial coarse to fine (paper §5): the two ends are simplified
    /// together ([`crate::multires::Hierarchy`]), the geodesic is solved on
    /// the coarsest mesh, and each level's interior shapes are prolongated
    /// to the next finer mesh as its start (the detail of both ends carried
    /// by rigid motions of the coarse one-rings,
    /// [`Prolongation::apply_rigid_blend`], and blended by the shape's
    /// place on the path). Coarse levels are solved to a
    /// relative tolerance of `max(1e-6, tol)`, the input mesh to `tol`.
    /// `None` or one level: the input mesh only.
    pub multires: Option<MultiresOptions>,
    /// Relative gradient tolerance `|∇F| ≤ tol · |∇F(start)|` of the
    /// elastic averages that start interior shapes
    /// ([`GeodesicInit::ElasticAverages`],
    /// [`GeodesicInit::ElasticAveragesFromMidpoints`]; never tighter than
    /// the geodesic's own `newton.relative_tolerance`). They are only
    /// starts, and the next level's Newton solve moves every shape anyway,
    /// so the default `1e-3` stops them where their quadratic convergence
    /// sets in. Measured against `1e-6` (`K = 8`, `--defects repair`, the
    /// same path energies to 11 digits): FAUST `tr_reg_000 → tr_reg_003`
    /// the averages 107 → 80 Newton iterations, the whole geodesic median
    /// 37.1 → 32.1 s (3 / 4 runs alternated); `→ tr_reg_012` 59 → 35
    /// iterations, 53.6 → 52.8 s; finger0 → finger1 67 → 51 iterations,
    /// 2.9 → 2.5 s; cactus0 → cactus1 / cactus10 33 → 17 / 70 → 54.
    pub average_tolerance: f64,
    /// Relative gradient tolerance of the coarser levels in `K`
    /// ([`GeodesicInit::ElasticAverages`] and the other coarse-to-fine
    /// starts solve `K/2, K/4, …` segments first; never tighter than
    /// `newton.relative_tolerance`, which the last level, `K`, is solved
    /// to). Those levels are starts as the averages are: the next level
    /// inserts a shape between every two and moves them all, so the
    /// default `1e-3` drops their last, quadratically converging
    /// iterations. Measured against the full tolerance (`K = 8`, the
    /// unrepaired ends): FAUST `tr_reg_000 → tr_reg_003` the `K = 2` and
    /// `K = 4` levels 15 + 9 → 11 + 7 iterations, 6.9 → 6.5 s, the same
    /// path energy; `→ tr_reg_012` 9.6 → 8.9 s, `000 → 095` 9.5 → 8.9 s,
    /// the same energies; `tr_reg_003 → tr_reg_025` another, lower
    /// minimum (0.41365 against 0.42067) in 13.2 s against 11.9 s;
    /// finger0 → finger1 and cactus0 → cactus1 the same energies, 0.84 →
    /// 0.81 s and 2.3 → 2.0 s.
    pub coarse_level_tolerance: f64,
    /// What the first iteration of each finer level in `K` tries first.
    pub finer_level_start: FinerLevelStart,
    /// Which vertices of each interior shape pin its rigid motion.
    pub pinned_vertices: PinnedVertices,
}

impl Default for GeodesicOptions {
    fn default() -> Self {
        Self {
            segments: 8,
            newton: NewtonOptions {
                linear_solver: LinearSolver::BLOCK_JACOBI_CG,
                hessian_reuse: HessianReuse::AFTER_FAST_STEPS,
                finishing_step: FinishingStep::FreshExact,
                after_damped_step: AfterDampedStep::ConvexStandIn,
                local_relaxation: LocalRelaxation {
                    at: RelaxationPoint::EveryTrialPoint,
                    ..LocalRelaxation::STIFF_VERTICES
                },
                ..NewtonOptions::default()
            },
            init: GeodesicInit::default(),
            multires: None,
            average_tolerance: 1e-3,
            coarse_level_tolerance: 1e-3,
            finer_level_start: FinerLevelStart::default(),
            pinned_vertices: PinnedVertices::default(),
        }
    }
}

/// A discrete geodesic and the report of its solve.
#[derive(Debug, Clone)]
pub struct Geodesic {
    /// `y_0 … y_K`: the start, the interior shapes (each rigidly aligned to
    /// its linear-blend start so the path plays back without jumps), and the
    /// end rigidly aligned to the start.
    pub path: Vec<Vec<f64>>,
    /// `E = K Σ_k W[y_{k−1}, y_k]` of the returned path.
    pub energy: f64,
    /// `E` of the aligned linear blend the solve started from.
    pub linear_energy: f64,
    /// `W[y_{k−1}, y_k]` per segment.
    pub segment_energies: Vec<f64>,
    /// The Newton report of the finest level (empty for `K = 1`: nothing
    /// to solve).
    pub report: NewtonReport,
    /// `(K, report)` of every coarser level in `K` solved first (coarsest
    /// first; empty for [`GeodesicInit::LinearBlend`]); on the coarsest mesh
    /// when `multires` is set.
    pub levels: Vec<(usize, NewtonReport)>,
    /// Every coarse mesh level of a multiresolution solve (coarsest first;
    /// the input mesh's solve is `report`); empty for one level.
    pub mesh_levels: Vec<GeodesicMeshLevel>,
    /// The Newton reports of the elastic averages that started interior
    /// shapes ([`GeodesicInit::ElasticAverages`],
    /// [`GeodesicInit::ElasticAveragesFromMidpoints`]; in the order computed).
    pub averages: Vec<NewtonReport>,
}

/// One coarse mesh level of a multiresolution geodesic.
#[derive(Debug, Clone)]
pub struct GeodesicMeshLevel {
    /// Vertices of the level.
    pub vertices: usize,
    /// Faces of the level.
    pub faces: usize,
    /// Path energy `E` on that level.
    pub energy: f64,
    /// Its Newton report (at `K` segments).
    pub report: NewtonReport,
}

/// `E = K Σ_k W[y_{k−1}, y_k]` of a path of `K + 1` shapes, with the
/// per-segment energies.
pub fn path_energy(energy: &ShellEnergy, path: &[&[f64]]) -> Result<(f64, Vec<f64>), EnergyError> {
    let k = path.len().saturating_sub(1) as f64;
    let segments = path
        .windows(2)
        .map(|w| energy.energy(w[0], w[1]).map(|e| e.total))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((k * segments.iter().sum::<f64>(), segments))
}

/// The path energy as a function of the interior shapes.
pub struct GeodesicObjective<'a> {
    energy: &'a ShellEnergy,
    start: &'a [f64],
    end: &'a [f64],
    segments: usize,
    pattern: BlockTridiagonal,
    blocks: BlockValues,
}

/// Value arrays of the one-shape Hessian pattern for the blocks of the
/// path Hessian and its stand-in, kept between assemblies (at most as many
/// as one assembly holds at once: `3K` for the stand-in). Fresh arrays
/// each time cost their allocation and first touch: on FAUST one joint
/// stand-in of a segment took 70 ms with fresh matrices against 40 ms
/// with reused ones.
#[derive(Debug)]
struct BlockValues {
    len: usize,
    spare: Mutex<Vec<Vec<f64>>>,
}

impl BlockValues {
    fn new(len: usize) -> Self {
        Self {
            len,
            spare: Mutex::new(Vec::new()),
        }
    }

    /// A kept array (stale values), or a new one.
    fn take(&self) -> Vec<f64> {
        self.spare
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .pop()
            .unwrap_or_else(|| vec![0.0; self.len])
    }

    /// Keeps `arrays` for the next assembly.
    fn keep(&self, arrays: impl IntoIterator<Item = Vec<f64>>) {
        self.spare
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .extend(arrays);
    }
}

/// The values of one segment's joint stand-in blocks
/// ([`ShellEnergy::hessian_joint_projected_values`]).
struct JointBlocks {
    reference: Vec<f64>,
    deformed: Vec<f64>,
    mixed: Vec<f64>,
}

impl<'a> GeodesicObjective<'a> {
    /// The objective between `start` and `end` with `segments ≥ 2`.
    pub fn new(energy: &'a ShellEnergy, start: &'a [f64], end: &'a [f64], segments: usize) -> Self {
        let pattern = BlockTridiagonal::new(energy.pattern().symbolic(), segments - 1);
        Self::with_pattern(energy, start, end, pattern)
    }

    /// [`Self::new`] with the path's Hessian pattern made beforehand
    /// (`segments − 1` blocks of `energy`'s pattern).
    fn with_pattern(
        energy: &'a ShellEnergy,
        start: &'a [f64],
        end: &'a [f64],
        pattern: BlockTridiagonal,
    ) -> Self {
        Self {
            energy,
            start,
            end,
            segments: pattern.blocks() + 1,
            pattern,
            blocks: BlockValues::new(energy.pattern().nnz()),
        }
    }

    /// Shape `k` (0 = start, `K` = end) of the path with interior `x`.
    fn shape<'b>(&'b self, x: &'b [f64], k: usize) -> &'b [f64] {
        let d = self.start.len();
        if k == 0 {
            self.start
        } else if k == self.segments {
            self.end
        } else {
            &x[(k - 1) * d..k * d]
        }
    }
}

impl Objective for GeodesicObjective<'_> {
    type Error = EnergyError;

    fn dim(&self) -> usize {
        (self.segments - 1) * self.start.len()
    }

    fn hessian_pattern(&self) -> &SymbolicSparseColMat<usize> {
        self.pattern.symbolic()
    }

    /// One block per interior shape.
    fn diagonal_blocks(&self) -> usize {
        self.segments - 1
    }

    /// `E`, or `+∞` where a free shape has a degenerate face (it is the
    /// deformed argument of the segment before it, where `W = +∞`).
    fn value(&self, x: &[f64]) -> Result<f64, EnergyError> {
        let mut sum = 0.0;
        for k in 1..=self.segments {
            match self.energy.energy(self.shape(x, k - 1), self.shape(x, k)) {
                Ok(e) => sum += e.total,
                Err(EnergyError::DegenerateReferenceFace { .. }) => return Ok(f64::INFINITY),
                Err(e) => return Err(e),
            }
        }
        Ok(self.segments as f64 * sum)
    }

    /// Each interior shape's part `K (∂₂W[y_{k−1}, y_k] + ∂₁W[y_k, y_{k+1}])`
    /// in one element pass ([`ShellEnergy::gradient_middle`]), the shapes
    /// in parallel on native targets (FAUST `K = 8`: 26.4 → 11.4 ms on two
    /// cores, where the two terms of each shape had been two passes, one
    /// after the other).
    fn gradient(&self, x: &[f64], out: &mut [f64]) -> Result<(), EnergyError> {
        let d = self.start.len();
        let scale = self.segments as f64;
        let parts = try_map((1..self.segments).collect(), |k| {
            let mut g = vec![0.0; d];
            self.energy.gradient_middle(
                self.shape(x, k - 1),
                self.shape(x, k),
                self.shape(x, k + 1),
                &mut g,
            )?;
            Ok(g)
        })?;
        for (o, g) in out.chunks_exact_mut(d).zip(&parts) {
            for (o, g) in o.iter_mut().zip(g) {
                *o = scale * g;
            }
        }
        Ok(())
    }

    /// Every block of the path (`∂₂²W + ∂₁²W` of the two segments at each
    /// interior shape, the mixed `∂₁∂₂W` of each segment between two
    /// interior shapes) is computed on its own, in parallel on native
    /// targets, then written into `out` block column by block column
    /// (FAUST `K = 8`: 0.24 → 0.16–0.18 s on two cores, where the blocks
    /// one after the other each had one core scattering while the other
    /// computed). The `2K − 3` blocks' values are held at once (kept for
    /// the next assembly): a third of the path matrix's own size.
    fn hessian(&self, x: &[f64], out: &mut SparseColMat<usize, f64>) -> Result<(), EnergyError> {
        let interior = self.segments - 1;
        // Blocks 0 … B−1: the diagonal block of interior shape k = b + 1;
        // blocks B … 2B−2: the mixed block of segment s = b − B + 2.
        let blocks = try_map((0..(2 * interior).saturating_sub(1)).collect(), |b| {
            let mut block = self.blocks.take();
            if b < interior {
                let k = b + 1;
                let (a, y, c) = (self.shape(x, k - 1), self.shape(x, k), self.shape(x, k + 1));
                self.energy.hessian_middle_values(a, y, c, &mut block)?;
            } else {
                let s = b - interior + 2;
                self.energy.hessian_values(
                    HessianKind::Mixed,
                    self.shape(x, s - 1),
                    self.shape(x, s),
                    &mut block,
                )?;
            }
            Ok(block)
        })?;
        let (diagonal, mixed) = blocks.split_at(interior);
        // Block (i, i + 1) is the mixed block of segment i + 2 (reference
        // y_{i+1}, deformed y_{i+2}); block (i + 1, i) its transpose.
        self.pattern
            .assemble(out.val_mut(), self.segments as f64, |i, j| {
                match j.cmp(&i) {
                    Ordering::Equal => vec![BlockTerm::of(&diagonal[i])],
                    Ordering::Greater => vec![BlockTerm::of(&mixed[i])],
                    Ordering::Less => vec![BlockTerm::transpose_of(&mixed[j])],
                }
            });
        self.blocks.keep(blocks);
        Ok(())
    }

    /// Relaxes the stiff vertices ([`VertexPatch::of_stiff_vertices`],
    /// their gradient summed over the interior shapes) in every interior
    /// shape at once: the same path energy on their [`VertexPatch`], over
    /// their positions in all `K − 1` interior shapes (they are coupled
    /// along the path), by [`VertexPatch::relax`].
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
        let (start, end) = (patch.restrict(self.start), patch.restrict(self.end));
        let interior = self.segments - 1;
        let mut local: Vec<f64> = (1..self.segments)
            .flat_map(|k| patch.restrict(self.shape(x, k)))
            .collect();
        let objective = GeodesicObjective::new(patch.energy(), &start, &end, self.segments);
        patch.relax(
            &objective, &mut local, interior, fixed, options, x, gradient,
        )
    }

    /// A positive semi-definite stand-in for the Hessian: every segment's
    /// joint Hessian in `(y_{k−1}, y_k)` replaced by the PSD stand-in of
    /// [`ShellEnergy::hessian_joint_projected`] and assembled like the
    /// exact one (reference block on `y_{k−1}`, deformed block on `y_k`,
    /// mixed blocks between them). A sum of PSD segment forms, so PSD; exact
    /// where consecutive shapes coincide up to rigid motions, and where
    /// they do not it still models each segment in both of its shapes.
    ///
    /// (Measured on FAUST `tr_reg_000 → tr_reg_003`: the earlier quadratic
    /// path model `Σ ½ (y_k − y_{k−1})ᵀ H_k (y_k − y_{k−1})` with the
    /// deformed Hessian `H_k` stood in for `∂₁²W` by `∂₂²W` evaluated at the
    /// other shape, and crawled far from coincidence.)
    fn convex_hessian(
        &self,
        x: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<bool, EnergyError> {
        // Joint blocks of segment s = j + 1 (shapes y_{s−1}, y_s), in
        // parallel as in `hessian` (the values of 3K blocks held at once,
        // about two thirds of the path matrix's size with its pattern, and
        // kept for the next assembly).
        let joints = try_map((0..self.segments).collect(), |j| {
            let [mut reference, mut deformed, mut mixed] =
                [self.blocks.take(), self.blocks.take(), self.blocks.take()];
            let (a, b) = (self.shape(x, j), self.shape(x, j + 1));
            self.energy.hessian_joint_projected_values(
                a,
                b,
                JointHessianValues {
                    reference: &mut reference,
                    deformed: &mut deformed,
                    mixed: &mut mixed,
                },
            )?;
            Ok(JointBlocks {
                reference,
                deformed,
                mixed,
            })
        })?;
        // Interior shape i + 1 is the deformed shape of segment i + 1 and
        // the reference shape of segment i + 2, which couples it to i + 2.
        self.pattern
            .assemble(out.val_mut(), self.segments as f64, |i, j| {
                match j.cmp(&i) {
                    Ordering::Equal => vec![
                        BlockTerm::of(&joints[i].deformed),
                        BlockTerm::of(&joints[i + 1].reference),
                    ],
                    Ordering::Greater => vec![BlockTerm::of(&joints[i + 1].mixed)],
                    Ordering::Less => vec![BlockTerm::transpose_of(&joints[j + 1].mixed)],
                }
            });
        self.blocks.keep(
            joints
                .into_iter()
                .flat_map(|j| [j.reference, j.deformed, j.mixed]),
        );
        Ok(true)
    }
}

/// `(1 − t) a + t b`.
pub(crate) fn blend(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(x, y)| (1.0 - t) * x + t * y)
        .collect()
}

/// The discrete geodesic from `start` to `end` with `options.segments`
/// segments (initialised as `options.init` says, from `end` rigidly aligned
/// to `start`); `progress` receives every Newton iteration with the number
/// of segments of its level.
///
/// Errors: shapes of different sizes, a degenerate shape, or a Newton solve
/// that did not converge ([`GeodesicError::NotConverged`], with the report).
pub fn discrete_geodesic(
    energy: &ShellEnergy,
    start: &[f64],
    end: &[f64],
    options: &GeodesicOptions,
    mut progress: impl FnMut(usize, &Iteration),
) -> Result<Geodesic, GeodesicError> {
    geodesic_with(energy, start, end, None, options, &mut progress)
}

/// [`discrete_geodesic`] started from a given path (a warm start: a
/// geodesic of fewer segments, or one solved with other settings): `path`
/// holds `K' + 1 ≥ 2` shapes, its first and last the ends, and
/// `options.segments` must be `K = K' · 2^m` (`m ≥ 0`). The given interior
/// shapes (each rigidly aligned to its place on the linear blend) start
/// level `K'`, which is solved like a coarser level in `K` (to
/// [`GeodesicOptions::coarse_level_tolerance`] unless `K' = K`); the levels
/// `2K', 4K', …, K` after it are started as `options.init` says (elastic
/// averages of consecutive shapes, or midpoints for the linear starts).
/// Level `K'`'s relative tolerance is relative to the gradient at the
/// given path, so a start already near a minimum is solved closer to it,
/// down to `newton.absolute_tolerance` (FAUST `K = 8`, started from its own
/// minimum: 6 iterations, 3.9 s, the same path energy).
///
/// Measured (session 39, FAUST `K = 8`, the unrepaired ends): started from
/// the `K = 8` minimum's shapes `0, 2, 4, 6, 8` as a `K' = 4` path,
/// thirteen pairs take 178 `K = 8` iterations instead of 213, twelve to
/// the same minimum: `tr_reg_063 → tr_reg_095` 22 instead of 29,
/// `tr_reg_003 → tr_reg_025` 14 instead of 32 (to a lower minimum, 0.41201
/// against 0.41253). The default coarse levels turn a few folded hinges
/// the other way round than the `K = 8` minimum does, and that costs at
/// most a sixth of its iterations.
///
/// Errors: as [`discrete_geodesic`]; [`GeodesicError::StartPath`] for a
/// path of fewer than two shapes, a `K` that is not `K' · 2^m`, or
/// `options.multires` with more than one level (a given path is on the
/// input mesh).
pub fn discrete_geodesic_from(
    energy: &ShellEnergy,
    path: &[&[f64]],
    options: &GeodesicOptions,
    mut progress: impl FnMut(usize, &Iteration),
) -> Result<Geodesic, GeodesicError> {
    let (k, given) = (options.segments, path.len().saturating_sub(1));
    let reason = if given == 0 {
        Some("it has fewer than two shapes".to_string())
    } else if k == 0 {
        return Err(GeodesicError::NoSegments);
    } else if !k.is_multiple_of(given) || !(k / given).is_power_of_two() {
        Some(format!(
            "{k} segments are not its {given} segments times a power of two"
        ))
    } else if options.multires.is_some_and(|m| m.levels > 1) {
        Some("a multiresolution geodesic cannot start from it".to_string())
    } else {
        None
    };
    if let Some(reason) = reason {
        return Err(GeodesicError::StartPath { reason });
    }
    geodesic_with(
        energy,
        path[0],
        path[given],
        Some(&path[1..given]),
        options,
        &mut progress,
    )
}

/// [`discrete_geodesic`] with a trait-object callback (it recurses into the
/// coarse mesh level), and the interior shapes of a coarsest level given
/// ([`discrete_geodesic_from`]).
fn geodesic_with(
    energy: &ShellEnergy,
    start: &[f64],
    end: &[f64],
    given: Option<&[&[f64]]>,
    options: &GeodesicOptions,
    progress: &mut dyn FnMut(usize, &Iteration),
) -> Result<Geodesic, GeodesicError> {
    let k = options.segments;
    if k == 0 {
        return Err(GeodesicError::NoSegments);
    }
    match options.pinned_vertices {
        PinnedVertices::LeastMoving { fraction } if !(fraction > 0.0 && fraction <= 1.0) => {
            return Err(GeodesicError::PinnedFraction(fraction));
        }
        PinnedVertices::LeastMoving { .. } | PinnedVertices::Spread => {}
    }
    let d = energy.topology().dof_count();
    let given_shapes = given.unwrap_or_default().iter().copied();
    let named = [("start", start), ("end", end)].into_iter();
    for (which, s) in named.chain(given_shapes.map(|s| ("a shape of the start path", s))) {
        if s.len() != d {
            return Err(GeodesicError::Energy(EnergyError::WrongLength {
                which,
                len: s.len(),
                vertices: d / 3,
            }));
        }
    }
    let end = align_to(end, start);
    let linear: Vec<Vec<f64>> = (0..=k)
        .map(|i| blend(start, &end, i as f64 / k as f64))
        .collect();
    let linear_refs: Vec<&[f64]> = linear.iter().map(Vec::as_slice).collect();
    let (linear_energy, _) = path_energy(energy, &linear_refs)?;
    if let Some(mr) = options.multires.filter(|m| m.levels > 1) {
        return multires_geodesic(energy, start, &end, options, &mr, linear_energy, progress);
    }

    // Levels K_0 < K_1 < … < K (halving while even), coarsest first.
    let mut counts = vec![k];
    match given {
        Some(interior) => {
            while counts[0] > interior.len() + 1 {
                counts.insert(0, counts[0] / 2);
            }
        }
        None if options.init != GeodesicInit::LinearBlend => {
            while counts[0] % 2 == 0 && counts[0] > 2 {
                counts.insert(0, counts[0] / 2);
            }
        }
        None => {}
    }
    let mut averages = Vec::new();
    let average_newton = NewtonOptions {
        relative_tolerance: options
            .average_tolerance
            .max(options.newton.relative_tolerance),
        finishing_step: FinishingStep::AsUsual,
        ..options.newton
    };
    let k0 = counts[0];
    let mut path: Vec<Vec<f64>> = (0..=k0)
        .map(|i| blend(start, &end, i as f64 / k0 as f64))
        .collect();
    // The start of the averages of consecutive shapes (levels after the
    // coarsest), `None` without averages.
    let refine_start = match options.init {
        GeodesicInit::ElasticAverages => Some(AverageStart::Neighbour),
        GeodesicInit::ElasticAveragesFromMidpoints => Some(AverageStart::Midpoint),
        GeodesicInit::LinearMidpoints | GeodesicInit::LinearBlend => None,
    };
    // Each level's workspace is made while the averages that start it run
    // (the solver is the same at every level).
    let linear_solver = options.newton.linear_solver;
    let prepare = |segments| LevelWorkspace::of_level(energy, segments, linear_solver);
    let mut workspace = None;
    if let Some(interior) = given {
        for (i, y) in interior.iter().enumerate() {
            path[i + 1] = align_to(y, &path[i + 1]);
        }
    } else if refine_start.is_some() {
        // The averages are independent Newton solves whose factorisations
        // are sequential, so two at once keep both cores busy.
        let (interior, prepared) = join(
            || {
                try_map((0..k0 - 1).collect(), |i| {
                    elastic_average(
                        energy,
                        start,
                        &end,
                        (i + 1) as f64 / k0 as f64,
                        &average_newton,
                        AverageStart::Neighbour,
                    )
                })
            },
            || prepare(k0),
        );
        for (i, (y, r)) in interior?.into_iter().enumerate() {
            path[i + 1] = align_to(&y, &path[i + 1]);
            averages.push(r);
        }
        workspace = prepared?;
    }
    let mut levels = Vec::new();
    let mut report = NewtonReport::nothing_to_solve(linear_energy);
    let mut level_newton = options.newton;
    for (level, &segments) in counts.iter().enumerate() {
        if level > 0 {
            let (refined, prepared) = join(
                || match refine_start {
                    Some(from) => {
                        refine_by_averages(energy, &path, &average_newton, from, &mut averages)
                    }
                    None => Ok(refine(&path)),
                },
                || prepare(segments),
            );
            path = refined?;
            workspace = prepared?;
        }
        let mut newton = level_newton;
        if level + 1 < counts.len() {
            newton.relative_tolerance = newton
                .relative_tolerance
                .max(options.coarse_level_tolerance);
            newton.finishing_step = FinishingStep::AsUsual;
        }
        report = solve_level(
            energy,
            &mut path,
            &newton,
            options.pinned_vertices,
            workspace.take(),
            |it| progress(segments, it),
        )?;
        if level == 0
            && options.finer_level_start == FinerLevelStart::LikeCoarsestLevel
            && first_iteration_projected(&report)
        {
            level_newton.first_step = FirstStep::ConvexStandIn;
        }
        if level + 1 < counts.len() {
            levels.push((segments, report.clone()));
        }
    }
    let mut g = finish(energy, path, linear_energy, report, levels, Vec::new())?;
    g.averages = averages;
    Ok(g)
}

/// Whether the first iteration of a solve took the convex stand-in.
fn first_iteration_projected(report: &NewtonReport) -> bool {
    report
        .history
        .first()
        .is_some_and(|i| i.hessian == HessianUsed::Projected)
}

/// [`discrete_geodesic`] coarse to fine in space (`end` already aligned to
/// `start`; see [`GeodesicOptions::multires`]).
fn multires_geodesic(
    energy: &ShellEnergy,
    start: &[f64],
    end: &[f64],
    options: &GeodesicOptions,
    multires: &MultiresOptions,
    linear_energy: f64,
    progress: &mut dyn FnMut(usize, &Iteration),
) -> Result<Geodesic, GeodesicError> {
    let k = options.segments;
    let multires_error = |e| GeodesicError::Multires(Box::new(e));
    let hierarchy =
        Hierarchy::for_energy(energy, &[start, end], multires).map_err(multires_error)?;
    let starts = hierarchy.restrict_all(start);
    let ends = hierarchy.restrict_all(end);
    let l = hierarchy.levels.len() + 1;
    let coarse_newton = Hierarchy::coarse_newton(&options.newton);
    let mut mesh_levels = Vec::with_capacity(l - 1);
    let mut averages = Vec::new();
    let mut path: Vec<Vec<f64>> = Vec::new();
    let mut levels = Vec::new();
    let mut report = NewtonReport::nothing_to_solve(linear_energy);
    for level in 0..l {
        let level_energy = hierarchy
            .level_energy(level, energy)
            .map_err(multires_error)?;
        let e = level_energy.as_ref().unwrap_or(energy);
        let newton = if level + 1 < l {
            coarse_newton
        } else {
            options.newton
        };
        if level == 0 {
            let coarse = GeodesicOptions {
                newton,
                multires: None,
                ..options.clone()
            };
            let g = geodesic_with(e, &starts[0], &ends[0], None, &coarse, progress)?;
            path = g.path;
            levels = g.levels;
            report = g.report;
            averages = g.averages;
        } else {
            // Each interior shape: the coarse shape with the detail of
            // both ends carried to it by rigid motions of the coarse
            // one-rings, blended as the shape's place on the path.
            let coarser = &hierarchy.levels[level - 1];
            let from_start = Prolongation::new(coarser, &starts[level]);
            let from_end = Prolongation::new(coarser, &ends[level]);
            let mut next = Vec::with_capacity(k + 1);
            next.push(starts[level].clone());
            for (i, coarse) in path.iter().enumerate().take(k).skip(1) {
                next.push(blend(
                    &from_start.apply_rigid_blend(coarse),
                    &from_end.apply_rigid_blend(coarse),
                    i as f64 / k as f64,
                ));
            }
            next.push(ends[level].clone());
            path = next;
            report = solve_level(e, &mut path, &newton, options.pinned_vertices, None, |it| {
                progress(k, it)
            })?;
        }
        if level + 1 < l {
            mesh_levels.push(GeodesicMeshLevel {
                vertices: e.topology().vertex_count(),
                faces: e.topology().faces().len(),
                energy: report.final_value,
                report: report.clone(),
            });
        }
    }
    let mut g = finish(energy, path, linear_energy, report, levels, mesh_levels)?;
    g.averages = averages;
    Ok(g)
}

/// The [`Geodesic`] of a solved `path` (its energy and segment energies).
fn finish(
    energy: &ShellEnergy,
    path: Vec<Vec<f64>>,
    linear_energy: f64,
    report: NewtonReport,
    levels: Vec<(usize, NewtonReport)>,
    mesh_levels: Vec<GeodesicMeshLevel>,
) -> Result<Geodesic, GeodesicError> {
    let refs: Vec<&[f64]> = path.iter().map(Vec::as_slice).collect();
    let (e, segment_energies) = path_energy(energy, &refs)?;
    Ok(Geodesic {
        path,
        energy: e,
        linear_energy,
        segment_energies,
        report,
        levels,
        mesh_levels,
        averages: Vec::new(),
    })
}

/// Inserts the midpoint of every pair of consecutive shapes (the second
/// rigidly aligned to the first before averaging, then the midpoint aligned
/// to the plain average so the path keeps its gauge).
fn refine(path: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(2 * path.len() - 1);
    for w in path.windows(2) {
        out.push(w[0].clone());
        let mid = blend(&w[0], &align_to(&w[1], &w[0]), 0.5);
        out.push(align_to(&mid, &blend(&w[0], &w[1], 0.5)));
    }
    out.extend(path.last().cloned());
    out
}

/// Where an elastic average of two shapes starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AverageStart {
    /// The one of the two with the lower weighted energy
    /// ([`MeanInit::Medoid`]).
    Neighbour,
    /// Their aligned midpoint ([`MeanInit::EuclideanAverage`]).
    Midpoint,
}

/// The elastic average `argmin_y (1 − t) W[a, y] + t W[b, y]` (`b`
/// aligned to `a`), started as `from` says and solved with `newton` (the
/// geodesic's options at [`GeodesicOptions::average_tolerance`]), in that
/// start's frame (callers align it to their gauge). Whatever the solve
/// reached is a start; only a failed evaluation is an error.
fn elastic_average(
    energy: &ShellEnergy,
    a: &[f64],
    b: &[f64],
    t: f64,
    newton: &NewtonOptions,
    from: AverageStart,
) -> Result<(Vec<f64>, NewtonReport), GeodesicError> {
    let options = MeanOptions {
        newton: *newton,
        init: match from {
            AverageStart::Neighbour => MeanInit::Medoid,
            AverageStart::Midpoint => MeanInit::EuclideanAverage,
        },
        weights: Some(vec![1.0 - t, t]),
        multires: None,
    };
    let mean = single_level_mean(energy, &[a, b], &options, |_| {})
        .map_err(|e| GeodesicError::Average(Box::new(e)))?;
    Ok((mean.positions, mean.report))
}

/// [`refine`] with every inserted shape the elastic average of its two
/// neighbours at `t = ½`, started as `from` says (their reports appended
/// to `reports`).
fn refine_by_averages(
    energy: &ShellEnergy,
    path: &[Vec<f64>],
    newton: &NewtonOptions,
    from: AverageStart,
    reports: &mut Vec<NewtonReport>,
) -> Result<Vec<Vec<f64>>, GeodesicError> {
    let mids = try_map((0..path.len() - 1).collect(), |i| {
        elastic_average(
            energy,
            &path[i],
            &align_to(&path[i + 1], &path[i]),
            0.5,
            newton,
            from,
        )
    })?;
    let mut out = Vec::with_capacity(2 * path.len() - 1);
    for (w, (mid, report)) in path.windows(2).zip(mids) {
        out.push(w[0].clone());
        out.push(align_to(&mid, &blend(&w[0], &w[1], 0.5)));
        reports.push(report);
    }
    out.extend(path.last().cloned());
    Ok(out)
}

/// What the solve of one level of `K` segments sets up from the topology
/// alone: the path's block-tridiagonal Hessian pattern and the Newton
/// workspace of that pattern (FAUST `K = 8`: ≈ 0.08 + 0.25 s, much of it
/// allocating and first touching a few hundred MB; made while the elastic
/// averages that start the level run, whose sequential factorisations and
/// solves leave a core idle).
struct LevelWorkspace {
    pattern: BlockTridiagonal,
    newton_workspace: NewtonWorkspace,
}

impl LevelWorkspace {
    /// The workspace of a level of `segments ≥ 2`.
    fn new(
        energy: &ShellEnergy,
        segments: usize,
        linear_solver: LinearSolver,
    ) -> Result<Self, GeodesicError> {
        let pattern = BlockTridiagonal::new(energy.pattern().symbolic(), segments - 1);
        let newton_workspace =
            NewtonWorkspace::new(pattern.symbolic(), segments - 1, linear_solver)
                .map_err(|e| GeodesicError::Newton(NewtonError::Factorization(e)))?;
        Ok(Self {
            pattern,
            newton_workspace,
        })
    }

    /// [`Self::new`] where a level of `segments` has interior shapes to
    /// solve for, else nothing.
    fn of_level(
        energy: &ShellEnergy,
        segments: usize,
        linear_solver: LinearSolver,
    ) -> Result<Option<Self>, GeodesicError> {
        (segments >= 2)
            .then(|| Self::new(energy, segments, linear_solver))
            .transpose()
    }
}

/// Solves for the interior shapes of `path` (its ends fixed, each interior
/// shape pinned as `pinned` says) in place; each interior shape is
/// returned rigidly aligned to where it started.
fn solve_level(
    energy: &ShellEnergy,
    path: &mut [Vec<f64>],
    newton: &NewtonOptions,
    pinned: PinnedVertices,
    workspace: Option<LevelWorkspace>,
    progress: impl FnMut(&Iteration),
) -> Result<NewtonReport, GeodesicError> {
    let k = path.len() - 1;
    if k == 1 {
        let refs: Vec<&[f64]> = path.iter().map(Vec::as_slice).collect();
        return Ok(NewtonReport::nothing_to_solve(
            path_energy(energy, &refs)?.0,
        ));
    }
    let LevelWorkspace {
        pattern,
        mut newton_workspace,
    } = match workspace {
        Some(w) => w,
        None => LevelWorkspace::new(energy, k, newton.linear_solver)?,
    };
    let d = path[0].len();
    // Every interior shape moved into its own 3-2-1 frame and pinned there.
    let mut x = Vec::with_capacity((k - 1) * d);
    let mut fixed = Vec::with_capacity(6 * (k - 1));
    for (i, (y, frame)) in path[1..k].iter().zip(pinned.frames(path)?).enumerate() {
        x.extend(frame.motion_into(y).apply(y));
        fixed.extend(frame.fixed_dofs().iter().map(|p| i * d + p));
    }
    let objective = GeodesicObjective::with_pattern(energy, &path[0], &path[k], pattern);
    let report = minimize_in(
        &objective,
        &mut x,
        &fixed,
        newton,
        &mut newton_workspace,
        progress,
    )?;
    if !report.converged_to_round_off() {
        return Err(GeodesicError::NotConverged(Box::new(report)));
    }
    for (i, y) in x.chunks_exact(d).enumerate() {
        let aligned = rigid_alignment(y, &path[i + 1]).apply(y);
        path[i + 1] = aligned;
    }
    Ok(report)
}

/// The discrete logarithm `LOG^K_y(z) = K (y_1 − y)` (with `y_1` of the
/// discrete geodesic from `y` to `z`, rigidly aligned to `y`), and the
/// geodesic it came from.
pub fn discrete_log(
    energy: &ShellEnergy,
    y: &[f64],
    z: &[f64],
    options: &GeodesicOptions,
    progress: impl FnMut(usize, &Iteration),
) -> Result<(Vec<f64>, Geodesic), GeodesicError> {
    let geodesic = discrete_geodesic(energy, y, z, options, progress)?;
    let y1 = align_to(&geodesic.path[1], y);
    let k = options.segments as f64;
    let v = y1.iter().zip(y).map(|(a, b)| k * (a - b)).collect();
    Ok((v, geodesic))
}
