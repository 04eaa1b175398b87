//! `shellpca geodesic` and `shellpca shoot`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use shell_energy::ShellEnergy;
use shell_pca::geodesic::{
    Exp2Options, Exp2Start, FinerLevelStart, GeodesicError, GeodesicInit, GeodesicOptions,
    PinnedVertices, discrete_geodesic, discrete_geodesic_from, path_energy, shoot,
};
use shell_pca::io::{LoadOptions, list_mesh_files, load_mesh_set, write_mesh};
use shell_pca::newton::{
    AfterDampedStep, BlockElimination, FinishingStep, LinearSolver, LocalRelaxation,
    NegativeCurvature, NewtonOptions, SolvePrecision,
};

use crate::{MaterialArgs, NOT_CONVERGED, rule_note};

/// How the interior shapes start (`--init`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum InitArg {
    /// Coarse to fine in K, each new shape the elastic average of its
    /// neighbours (robust for articulated poses far apart).
    ElasticAverages,
    /// As elastic-averages, each average of two consecutive shapes started
    /// from their midpoint (faster where the shapes' creases are smoothed:
    /// `--repair-creases smoothed`)
    ElasticAveragesFromMidpoints,
    /// Coarse to fine in K, each new shape the midpoint of its neighbours
    /// (cheaper for nearby shapes).
    LinearMidpoints,
    /// The aligned linear blend directly.
    LinearBlend,
}

impl From<InitArg> for GeodesicInit {
    fn from(a: InitArg) -> Self {
        match a {
            InitArg::ElasticAverages => Self::ElasticAverages,
            InitArg::ElasticAveragesFromMidpoints => Self::ElasticAveragesFromMidpoints,
            InitArg::LinearMidpoints => Self::LinearMidpoints,
            InitArg::LinearBlend => Self::LinearBlend,
        }
    }
}

/// How each Newton system of the path is solved (`--linear-solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LinearSolverArg {
    /// Sparse Cholesky of the whole block-tridiagonal path Hessian.
    Cholesky,
    /// Conjugate gradients on the interior shapes y_2, y_4, …, with
    /// y_1, y_3, … eliminated exactly by their own Cholesky factors,
    /// preconditioned by the factors of y_2, y_4, … (inexact Newton), the
    /// preconditioner's solves in single precision.
    BlockCg,
    /// `block-cg` with the preconditioner's solves in double precision
    /// (slower, the same minimiser; for comparison).
    BlockCgDouble,
    /// `block-cg` without the elimination: CG on the whole path system,
    /// preconditioned by every shape's own factor (block Jacobi; more CG
    /// iterations, for comparison).
    BlockCgJacobi,
}

impl From<LinearSolverArg> for LinearSolver {
    fn from(a: LinearSolverArg) -> Self {
        match a {
            LinearSolverArg::Cholesky => Self::Cholesky,
            LinearSolverArg::BlockCg => Self::BLOCK_JACOBI_CG,
            LinearSolverArg::BlockCgDouble => {
                Self::BLOCK_JACOBI_CG.with_preconditioner(SolvePrecision::Double)
            }
            LinearSolverArg::BlockCgJacobi => {
                Self::BLOCK_JACOBI_CG.with_elimination(BlockElimination::Nothing)
            }
        }
    }
}

/// What the Newton iteration after a damped exact step tries first
/// (`--after-damped-step`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AfterDampedStepArg {
    /// The exact Hessian, as after any other step.
    TryExact,
    /// The convex stand-in for one iteration, without the exact attempt.
    StandIn,
}

impl From<AfterDampedStepArg> for AfterDampedStep {
    fn from(a: AfterDampedStepArg) -> Self {
        match a {
            AfterDampedStepArg::TryExact => Self::TryExact,
            AfterDampedStepArg::StandIn => Self::ConvexStandIn,
        }
    }
}

/// What the last level's iteration does where quadratic convergence
/// predicts that one fresh Newton step ends the solve (`--finishing-step`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FinishingStepArg {
    /// A fresh exact Hessian, CG solved to the stopping test.
    FreshExact,
    /// Like any other iteration (a reused Hessian where the last step
    /// earned one).
    AsUsual,
}

impl From<FinishingStepArg> for FinishingStep {
    fn from(a: FinishingStepArg) -> Self {
        match a {
            FinishingStepArg::FreshExact => Self::FreshExact,
            FinishingStepArg::AsUsual => Self::AsUsual,
        }
    }
}

/// What CG does where the path's exact Hessian is indefinite
/// (`--negative-curvature`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NegativeCurvatureArg {
    /// Truncated CG in a trust region that adapts to how well each step
    /// was predicted: negative curvature is followed to its boundary.
    TrustRegion,
    /// The convex stand-in takes the iteration over.
    StandIn,
}

impl From<NegativeCurvatureArg> for NegativeCurvature {
    fn from(a: NegativeCurvatureArg) -> Self {
        match a {
            NegativeCurvatureArg::TrustRegion => Self::TrustRegion,
            NegativeCurvatureArg::StandIn => Self::ConvexStandIn,
        }
    }
}

/// What the first Newton iteration of each finer level in K tries first
/// (`--finer-level-start`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FinerLevelStartArg {
    /// The exact Hessian.
    TryExact,
    /// The convex stand-in when the coarsest level's first iteration took
    /// it (its exact Hessian was indefinite), else the exact Hessian.
    LikeCoarsest,
}

impl From<FinerLevelStartArg> for FinerLevelStart {
    fn from(a: FinerLevelStartArg) -> Self {
        match a {
            FinerLevelStartArg::TryExact => Self::AsOptions,
            FinerLevelStartArg::LikeCoarsest => Self::LikeCoarsestLevel,
        }
    }
}

/// Which vertices of each interior shape pin its rigid motion
/// (`--pinned-vertices`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PinnedVerticesArg {
    /// Spread over the whole shape.
    Spread,
    /// Spread over the `--pinned-fraction` of the vertices that move least
    /// between the two ends.
    LeastMoving,
}

impl PinnedVerticesArg {
    /// The library's setting, with `fraction` for `least-moving`.
    fn with_fraction(self, fraction: f64) -> PinnedVertices {
        match self {
            Self::Spread => PinnedVertices::Spread,
            Self::LeastMoving => PinnedVertices::LeastMoving { fraction },
        }
    }
}

/// The fraction of the library's default `PinnedVertices::LeastMoving`.
fn default_pinned_fraction() -> f64 {
    match PinnedVertices::default() {
        PinnedVertices::LeastMoving { fraction } => fraction,
        PinnedVertices::Spread => 1.0,
    }
}

/// Mesh format of written frames.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum FrameFormat {
    /// Binary little-endian PLY.
    Ply,
    /// Wavefront OBJ.
    Obj,
    /// Binary glTF.
    Glb,
}

impl FrameFormat {
    pub(crate) fn extension(self) -> &'static str {
        match self {
            Self::Ply => "ply",
            Self::Obj => "obj",
            Self::Glb => "glb",
        }
    }
}

#[derive(Debug, Args)]
pub struct GeodesicArgs {
    /// Start shape.
    start: PathBuf,
    /// End shape (same connectivity).
    end: PathBuf,
    /// Number of segments K (K + 1 frames are written).
    #[arg(long, short = 'k', default_value_t = 8)]
    steps: usize,
    /// Output folder (created; frame files with the same names are replaced).
    #[arg(short, long)]
    output: PathBuf,
    /// Format of the frames.
    #[arg(long, value_enum, default_value = "ply")]
    format: FrameFormat,
    #[command(flatten)]
    material: MaterialArgs,
    /// Relative gradient tolerance of the Newton solve.
    #[arg(long, default_value_t = 1e-8)]
    tolerance: f64,
    /// Newton iteration limit per level.
    #[arg(long, default_value_t = 200)]
    max_iterations: usize,
    /// How the interior shapes start.
    #[arg(long, value_enum, default_value_t = InitArg::ElasticAverages)]
    init: InitArg,
    /// Start from the path in this folder instead (a warm start, e.g. an
    /// earlier `geodesic` output): its K' + 1 frames in natural order, the
    /// first and last standing for START and END, K' dividing --steps by
    /// a power of two; levels 2K', 4K', … start as --init says.
    #[arg(long, value_name = "DIR")]
    init_from: Option<PathBuf>,
    /// Relative gradient tolerance of the elastic averages that start the
    /// interior shapes (only starts: the path's own solve refines them).
    #[arg(long, default_value_t = GeodesicOptions::default().average_tolerance)]
    average_tolerance: f64,
    /// Relative gradient tolerance of the coarser levels in K (K/2, K/4,
    /// …: starts of the next level, which moves every shape), never
    /// tighter than --tolerance, which level K is solved to.
    #[arg(long, default_value_t = GeodesicOptions::default().coarse_level_tolerance)]
    coarse_level_tolerance: f64,
    /// How each Newton system of the path is solved.
    #[arg(long, value_enum, default_value_t = LinearSolverArg::BlockCg)]
    linear_solver: LinearSolverArg,
    /// What the Newton iteration after a step that the line search damped
    /// tries first (the path's solves and the averages).
    #[arg(long, value_enum, default_value_t = AfterDampedStepArg::StandIn)]
    after_damped_step: AfterDampedStepArg,
    /// What the last level's Newton iteration does where the last step's
    /// rate of convergence says one fresh step ends the solve (the coarser
    /// levels and the averages go on as usual).
    #[arg(long, value_enum, default_value_t = FinishingStepArg::FreshExact)]
    finishing_step: FinishingStepArg,
    /// What CG does where the path's exact Hessian turns out indefinite
    /// (block-cg solvers; Cholesky always takes the stand-in).
    #[arg(long, value_enum, default_value_t = NegativeCurvatureArg::TrustRegion)]
    negative_curvature: NegativeCurvatureArg,
    /// What the first Newton iteration of each level in K after the
    /// coarsest tries first.
    #[arg(long, value_enum, default_value_t = FinerLevelStartArg::LikeCoarsest)]
    finer_level_start: FinerLevelStartArg,
    /// In each Newton iteration (where `--relax-at` says), relax the
    /// vertices that carry most of the gradient (at most this many, in
    /// every interior shape at once) by a local solve; 0: never (see
    /// `LocalRelaxation` in the library docs).
    #[arg(long, default_value_t = LocalRelaxation::STIFF_VERTICES.max_vertices)]
    relax_vertices: usize,
    /// Which points of each Newton iteration the relaxation relaxes (the
    /// path's solves and the averages).
    #[arg(long, value_enum, default_value_t = crate::RelaxAtArg::EveryTrialPoint)]
    relax_at: crate::RelaxAtArg,
    /// Which three vertices of each interior shape pin its rigid motion
    /// in the path's solves (the path's minimisers are the same either
    /// way; only the way there changes).
    #[arg(long, value_enum, default_value_t = PinnedVerticesArg::LeastMoving)]
    pinned_vertices: PinnedVerticesArg,
    /// With `--pinned-vertices least-moving`: the fraction (0, 1] of the
    /// vertices the pins are chosen from.
    #[arg(long, default_value_t = default_pinned_fraction())]
    pinned_fraction: f64,
    #[command(flatten)]
    levels: crate::LevelArgs,
    #[command(flatten)]
    defects: crate::defects::DefectArgs,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct ShootArgs {
    /// First shape y_0.
    start: PathBuf,
    /// Second shape y_1: the motion y_0 → y_1 is extrapolated.
    next: PathBuf,
    /// Number of Exp2 steps (K + 2 frames are written).
    #[arg(long, short = 'k', default_value_t = 4)]
    steps: usize,
    /// Output folder (created; frame files with the same names are replaced).
    #[arg(short, long)]
    output: PathBuf,
    /// Format of the frames.
    #[arg(long, value_enum, default_value = "ply")]
    format: FrameFormat,
    #[command(flatten)]
    material: MaterialArgs,
    /// Relative residual tolerance of each Exp2 solve.
    #[arg(long, default_value_t = 1e-8)]
    tolerance: f64,
    /// Newton iteration limit per Exp2 step (continuation included; a
    /// restart from the repeated face motions, where the continuation
    /// fails, has as many again, at most 12); the library's default.
    #[arg(long, default_value_t = shell_pca::geodesic::Exp2Options::default().max_iterations)]
    max_iterations: usize,
    #[command(flatten)]
    defects: crate::defects::DefectArgs,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

fn load_pair(
    a: &Path,
    b: &Path,
    defects: &crate::defects::DefectArgs,
) -> Result<(shell_pca::io::MeshSet, Vec<f64>, Vec<f64>)> {
    let set = load_mesh_set(&[a.to_path_buf(), b.to_path_buf()], &LoadOptions::default())?;
    for w in &set.warnings {
        eprintln!("warning: {w}");
    }
    let set = crate::defects::apply_policy(set, defects, crate::defects::SetUse::Path, 2)?;
    let (x, y) = (set.shapes[0].clone(), set.shapes[1].clone());
    Ok((set, x, y))
}

/// The frames of the path in `dir` (`--init-from`), checked against the
/// ends' triangles `faces`.
fn load_start_path(dir: &Path, faces: &[[usize; 3]]) -> Result<Vec<Vec<f64>>> {
    let files = list_mesh_files(dir)?;
    anyhow::ensure!(
        files.len() >= 2,
        "--init-from {}: a path needs at least two frames, found {}",
        dir.display(),
        files.len()
    );
    let set = load_mesh_set(&files, &LoadOptions::default())?;
    anyhow::ensure!(
        set.faces == faces,
        "--init-from {}: its frames ({} vertices, {} triangles) do not have the connectivity of START and END",
        dir.display(),
        set.vertex_count(),
        set.faces.len()
    );
    Ok(set.shapes)
}

/// Writes `frames` as `frame_000.ext …` into `dir` (created), each
/// atomically.
pub(crate) fn write_frames(
    dir: &Path,
    frames: &[Vec<f64>],
    faces: &[[usize; 3]],
    format: FrameFormat,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    frames
        .iter()
        .enumerate()
        .map(|(k, x)| {
            let path = dir.join(format!("frame_{k:03}.{}", format.extension()));
            write_mesh(&path, x, faces)?;
            Ok(path)
        })
        .collect()
}

pub fn geodesic(args: &GeodesicArgs) -> Result<ExitCode> {
    let t = Instant::now();
    anyhow::ensure!(args.steps >= 1, "--steps must be at least 1");
    anyhow::ensure!(
        args.average_tolerance > 0.0 && args.average_tolerance < 1.0,
        "--average-tolerance must be in (0, 1), got {}",
        args.average_tolerance
    );
    anyhow::ensure!(
        args.coarse_level_tolerance > 0.0 && args.coarse_level_tolerance < 1.0,
        "--coarse-level-tolerance must be in (0, 1), got {}",
        args.coarse_level_tolerance
    );
    anyhow::ensure!(
        args.pinned_fraction > 0.0 && args.pinned_fraction <= 1.0,
        "--pinned-fraction must be in (0, 1], got {}",
        args.pinned_fraction
    );
    let (set, a, b) = load_pair(&args.start, &args.end, &args.defects)?;
    let params = args.material.params(&a);
    eprintln!(
        "geodesic with K = {} segments, {} vertices; mu = {}, lambda = {}, gamma = {:.4e}{}",
        args.steps,
        set.vertex_count(),
        params.mu,
        params.lambda,
        params.bending_weight,
        rule_note(&args.material)
    );
    let energy = ShellEnergy::new(set.topology.clone(), params);
    let options = GeodesicOptions {
        segments: args.steps,
        newton: NewtonOptions {
            relative_tolerance: args.tolerance,
            max_iterations: args.max_iterations,
            linear_solver: args.linear_solver.into(),
            after_damped_step: args.after_damped_step.into(),
            finishing_step: args.finishing_step.into(),
            negative_curvature: args.negative_curvature.into(),
            local_relaxation: crate::relaxation(args.relax_vertices, args.relax_at.into()),
            ..GeodesicOptions::default().newton
        },
        init: args.init.into(),
        multires: args.levels.options(),
        average_tolerance: args.average_tolerance,
        coarse_level_tolerance: args.coarse_level_tolerance,
        finer_level_start: args.finer_level_start.into(),
        pinned_vertices: args.pinned_vertices.with_fraction(args.pinned_fraction),
    };
    let given = args
        .init_from
        .as_deref()
        .map(|dir| load_start_path(dir, &set.faces))
        .transpose()?;
    if let (Some(dir), Some(frames)) = (&args.init_from, &given) {
        eprintln!(
            "start: the K' = {} path in {}",
            frames.len() - 1,
            dir.display()
        );
    }
    let progress = |k: usize, it: &shell_pca::newton::Iteration| {
        eprintln!(
            "K = {k:3}  iter {:4}  E = {:.10e}  |grad E| = {:.3e}  step = {:.3e}  shift = {:.1e}{}{}{}",
            it.iteration,
            it.value,
            it.gradient_norm,
            it.step_size,
            it.shift,
            crate::hessian_note(it),
            crate::relaxed_note(it),
            if it.linear_iterations > 0 {
                format!("  CG {}", it.linear_iterations)
            } else {
                String::new()
            }
        );
    };
    let result = match &given {
        Some(frames) => {
            let last = frames.len() - 1;
            let mut path: Vec<&[f64]> = vec![&a];
            path.extend(frames[1..last].iter().map(Vec::as_slice));
            path.push(&b);
            discrete_geodesic_from(&energy, &path, &options, progress)
        }
        None => discrete_geodesic(&energy, &a, &b, &options, progress),
    };
    let g = match result {
        Ok(g) => g,
        Err(GeodesicError::NotConverged(report)) => {
            eprintln!(
                "error: the geodesic did not converge ({:?} after {} iterations, |grad E| = {:.3e} > {:.3e}); nothing written",
                report.termination, report.iterations, report.final_gradient_norm, report.tolerance
            );
            return Ok(ExitCode::from(NOT_CONVERGED));
        }
        Err(e @ GeodesicError::StartPath { .. }) => {
            let dir = args.init_from.as_deref().unwrap_or(Path::new("?"));
            return Err(anyhow::Error::new(e).context(format!("--init-from {}", dir.display())));
        }
        Err(e) => return Err(e.into()),
    };
    let files = write_frames(&args.output, &g.path, &set.faces, args.format)?;
    let seconds = t.elapsed().as_secs_f64();
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "frames": files,
            "segments": args.steps,
            "init_from": args.init_from,
            "path_energy": g.energy,
            "linear_blend_energy": g.linear_energy,
            "segment_energies": g.segment_energies,
            "iterations": g.report.iterations,
            "linear_iterations": g.report.linear_iterations,
            "relaxations": g.report.relaxations,
            "projected_iterations": g.report.projected_iterations,
            "skipped_exact": g.report.skipped_exact,
            "truncated_steps": g.report.truncated_steps,
            "start_averages": g.averages.iter().map(|r| r.iterations).collect::<Vec<_>>(),
            "levels": g.levels.iter().map(|(k, r)| serde_json::json!({"segments": k, "iterations": r.iterations})).collect::<Vec<_>>(),
            "mesh_levels": g.mesh_levels.iter().map(|l| serde_json::json!({
                "vertices": l.vertices,
                "faces": l.faces,
                "path_energy": l.energy,
                "iterations": l.report.iterations,
                "final_gradient_norm": l.report.final_gradient_norm,
            })).collect::<Vec<_>>(),
            "final_gradient_norm": g.report.final_gradient_norm,
            "tolerance": g.report.tolerance,
            "seconds": seconds,
            "mu": params.mu,
            "lambda": params.lambda,
            "bending_weight": params.bending_weight,
        });
        println!("{v}");
    } else {
        if !g.averages.is_empty() {
            println!(
                "start: {} elastic averages, {} iterations in all",
                g.averages.len(),
                g.averages.iter().map(|r| r.iterations).sum::<usize>()
            );
        }
        for (k, r) in &g.levels {
            println!("level K = {k}: {} iterations", r.iterations);
        }
        for l in &g.mesh_levels {
            println!(
                "mesh level {} vertices: E = {:.10e} after {} iterations (|grad E| {:.3e})",
                l.vertices, l.energy, l.report.iterations, l.report.final_gradient_norm
            );
        }
        println!(
            "path energy E = K sum W = {:.10e} (aligned linear blend {:.10e}) after {} iterations in {:.2} s",
            g.energy, g.linear_energy, g.report.iterations, seconds
        );
        println!(
            "|grad E| {:.3e} (tolerance {:.3e})",
            g.report.final_gradient_norm, g.report.tolerance
        );
        println!("wrote {} frames to {}", files.len(), args.output.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub fn shoot_command(args: &ShootArgs) -> Result<ExitCode> {
    let t = Instant::now();
    let (set, a, b) = load_pair(&args.start, &args.next, &args.defects)?;
    let params = args.material.params(&a);
    eprintln!(
        "shooting {} steps from {} -> {}, {} vertices; mu = {}, lambda = {}, gamma = {:.4e}{}",
        args.steps,
        args.start.display(),
        args.next.display(),
        set.vertex_count(),
        params.mu,
        params.lambda,
        params.bending_weight,
        rule_note(&args.material)
    );
    let energy = ShellEnergy::new(set.topology.clone(), params);
    let options = Exp2Options {
        relative_tolerance: args.tolerance,
        max_iterations: args.max_iterations,
        ..Exp2Options::default()
    };
    let mut last = Instant::now();
    let mut steps = Vec::new();
    let result = shoot(&energy, &a, &b, args.steps, &options, |k, r| {
        steps.push(step_json(r, 1e3 * last.elapsed().as_secs_f64()));
        eprintln!(
            "step {k:3}: {} Newton + {} accelerated iterations ({}), residual {:.3e} -> {:.3e} (force {:.3e}), {:.0} ms",
            r.newton_iterations(),
            r.accelerated_steps,
            start_text(r),
            r.initial_residual,
            r.residual,
            r.force,
            1e3 * last.elapsed().as_secs_f64()
        );
        last = Instant::now();
    });
    let (frames, failure) = match result {
        Ok(p) => (p.frames, None),
        Err(GeodesicError::Exp2NotConverged {
            step,
            report,
            frames,
        }) => {
            steps.push(step_json(&report, 1e3 * last.elapsed().as_secs_f64()));
            let msg = format!(
                "shooting step {step} did not converge ({:?} after {} iterations, residual {:.3e} > tolerance {:.3e}, force {:.3e}); the {} frames before it were written",
                report.termination,
                report.iterations,
                report.residual,
                report.tolerance,
                report.force,
                frames.len()
            );
            (frames, Some(msg))
        }
        Err(e) => return Err(e.into()),
    };
    let files = write_frames(&args.output, &frames, &set.faces, args.format)?;
    let refs: Vec<&[f64]> = frames.iter().map(Vec::as_slice).collect();
    let (_, segments) = path_energy(&energy, &refs)?;
    let frame_defects = warn_shot_frame_defects(&set, &frames, &files, &args.defects);
    let seconds = t.elapsed().as_secs_f64();
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "frames": files,
            "frame_defects": frame_defects,
            "converged": failure.is_none(),
            "error": failure,
            "segment_energies": segments,
            "steps": steps,
            "seconds": seconds,
            "mu": params.mu,
            "lambda": params.lambda,
            "bending_weight": params.bending_weight,
        });
        println!("{v}");
    } else {
        println!(
            "segment energies W[y_k, y_k+1]: {}",
            segments
                .iter()
                .map(|w| format!("{w:.4e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!(
            "wrote {} frames to {} in {seconds:.2} s",
            files.len(),
            args.output.display()
        );
    }
    match failure {
        None => Ok(ExitCode::SUCCESS),
        Some(msg) => {
            eprintln!("error: {msg}");
            Ok(ExitCode::from(NOT_CONVERGED))
        }
    }
}

/// Warns about every shot frame (after the two given ones) with faces
/// collapsed or hinges folded relative to the two given shapes (`shoot`
/// extrapolates a motion until the equations have no solution left: a
/// solution can still be a shape whose faces the motion has crushed).
/// Returns each frame's number of such defects (0 for the given two).
fn warn_shot_frame_defects(
    set: &shell_pca::io::MeshSet,
    frames: &[Vec<f64>],
    files: &[PathBuf],
    defects: &crate::defects::DefectArgs,
) -> Vec<usize> {
    let given = set.shape_slices();
    frames
        .iter()
        .zip(files)
        .enumerate()
        .map(|(k, (frame, file))| {
            if k < 2 {
                return 0;
            }
            let found = shell_pca::defects::defects_relative_to(
                &set.topology,
                &given,
                frame,
                &defects.thresholds.options(),
            );
            if let Some(worst) = found.first() {
                eprintln!(
                    "warning: {}: {} defect{} relative to the two given shapes, worst: {worst}",
                    file.display(),
                    found.len(),
                    if found.len() == 1 { "" } else { "s" }
                );
            }
            found.len()
        })
        .collect()
}

/// Where an Exp2 step's shape came from, for the step's log line.
fn start_text(r: &shell_pca::geodesic::Exp2Report) -> String {
    match r.start {
        Exp2Start::LinearExtrapolation => "from the linear extrapolation".to_owned(),
        Exp2Start::RepeatedFaceMotions => "restarted from the repeated face motions".to_owned(),
        Exp2Start::Continuation => format!("{} continuation steps", r.continuation_steps),
    }
}

/// The JSON name of an Exp2 step's start.
fn start_name(start: Exp2Start) -> &'static str {
    match start {
        Exp2Start::LinearExtrapolation => "linear-extrapolation",
        Exp2Start::RepeatedFaceMotions => "repeated-face-motions",
        Exp2Start::Continuation => "continuation",
    }
}

/// One Exp2 step's report as JSON (`shoot --json`).
fn step_json(r: &shell_pca::geodesic::Exp2Report, milliseconds: f64) -> serde_json::Value {
    serde_json::json!({
        "converged": r.converged(),
        "termination": format!("{:?}", r.termination),
        "newton_iterations": r.newton_iterations(),
        "accelerated_iterations": r.accelerated_steps,
        "chord_steps": r.chord_steps,
        "start": start_name(r.start),
        "continuation_steps": r.continuation_steps,
        "initial_residual": r.initial_residual,
        "residual": r.residual,
        "tolerance": r.tolerance,
        "force": r.force,
        "milliseconds": milliseconds,
    })
}

#[cfg(test)]
mod tests {
    use clap::ValueEnum;

    use super::*;

    /// `--init` spells every start as model files do (`log_init`), and
    /// every name reads back.
    #[test]
    fn init_names_match_the_model_files() {
        for arg in InitArg::value_variants() {
            let init = GeodesicInit::from(*arg);
            let name = arg.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(init.name(), name);
            assert_eq!(GeodesicInit::from_name(&name), Some(init));
        }
    }
}
