//! `shellpca`: the command line of the shellpca workspace.

mod defects;
mod geodesic;
mod model;
mod plot;
mod prolong;
mod simplify;
mod trajectories;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use shell_energy::{ShellEnergy, ShellParams, default_bending_weight};
use shell_pca::io::{AreaCheck, LoadOptions, load_mesh_set};

/// Statistical shape modelling in shell space.
#[derive(Debug, Parser)]
#[command(name = "shellpca", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Shell energy W[A, B] of deforming A (reference) into B, with gradient norms.
    Energy(EnergyArgs),
    /// Lists faces that collapse and hinges that fold back in some shapes
    /// of a set (exit status 1 when it finds any).
    Check(defects::CheckArgs),
    /// Elastic (Fréchet) mean of a set of shapes in correspondence.
    Mean(MeanArgs),
    /// Discrete geodesic between two shapes: writes its K + 1 frames.
    Geodesic(geodesic::GeodesicArgs),
    /// Extrapolates the motion from A to B by K geodesic shooting steps.
    Shoot(geodesic::ShootArgs),
    /// Builds a Shell or Euclidean PCA model (.npz) with its mode paths.
    Build(model::BuildArgs),
    /// Writes a model's stored mode paths as mesh sequences.
    Modes(model::ModesArgs),
    /// Synthesises a shape from mode coefficients.
    Synth(model::SynthArgs),
    /// Projects a shape onto the leading modes and reconstructs it.
    Project(model::ProjectArgs),
    /// Draws random shapes from a model.
    Sample(model::SampleArgs),
    /// Compactness, generalisation and specificity of both models of a set.
    Eval(model::EvalArgs),
    /// Simplifies a set of shapes together (one collapse sequence, so the
    /// coarse meshes stay in correspondence) and writes the coarse set.
    Simplify(simplify::SimplifyArgs),
    /// Brings shapes computed on a simplified set back to the input
    /// resolution (each coarse one-ring's rotation carries a fine
    /// reference's detail).
    Prolong(prolong::ProlongArgs),
    /// Draws where vertices travel along a mode of one or two models
    /// (shot paths curve, linear ones are straight), as PNG and SVG.
    Trajectories(trajectories::TrajectoriesArgs),
    /// Runs on the embedded demo data set (bent tubes): writes the shapes,
    /// their elastic mean and Euclidean average, and an energy table.
    Demo(DemoArgs),
}

/// Start of the mean's Newton solve.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum InitArg {
    /// The input with the smallest energy sum.
    Medoid,
    /// The Procrustes (Euclidean) mean of the aligned inputs.
    Euclidean,
}

#[derive(Debug, Args)]
struct MeanArgs {
    /// A folder of meshes (natural order) or a list of mesh files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output mesh (.ply, .obj or .glb), written atomically.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    material: MaterialArgs,
    /// Relative gradient tolerance: stop when |∇F| <= tol · |∇F(start)|.
    #[arg(long, default_value_t = 1e-8)]
    tolerance: f64,
    /// Absolute gradient tolerance (length units).
    #[arg(long, default_value_t = 1e-10)]
    absolute_tolerance: f64,
    /// Newton iteration limit.
    #[arg(long, default_value_t = shell_pca::mean::DEFAULT_MEAN_ITERATIONS)]
    max_iterations: usize,
    /// Start of the solve.
    #[arg(long, value_enum, default_value = "medoid")]
    init: InitArg,
    /// After each Newton step, relax the vertices that carry most of the
    /// gradient (at most this many) by a local solve; 0: never.
    #[arg(long, default_value_t = 0)]
    relax_vertices: usize,
    #[command(flatten)]
    defects: defects::DefectArgs,
    #[command(flatten)]
    levels: LevelArgs,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// Multiresolution settings shared by `mean`, `build` and `geodesic`.
#[derive(Debug, Args)]
pub struct LevelArgs {
    /// Levels of the coarse-to-fine solve (1: the input mesh only); the
    /// shapes are simplified together, the problem (mean or geodesic)
    /// solved on the coarsest level and prolongated level by level.
    #[arg(long, default_value_t = 1)]
    pub levels: usize,
    /// Vertex fraction of the coarsest level.
    #[arg(long, default_value_t = shell_pca::multires::MultiresOptions::with_levels(1).coarsest_fraction)]
    pub coarsest_fraction: f64,
    /// A mean's coarsest level is solved from this many inputs (the
    /// medoid and those of next lowest energy sum there), and the lowest
    /// coarse minimum goes on (`mean`, `build`; 1 or 0: the medoid only).
    #[arg(long, default_value_t = shell_pca::multires::MultiresOptions::with_levels(1).coarse_starts)]
    pub coarse_starts: usize,
}

impl LevelArgs {
    /// The multiresolution options, `None` for one level.
    pub fn options(&self) -> Option<shell_pca::multires::MultiresOptions> {
        (self.levels > 1).then(|| shell_pca::multires::MultiresOptions {
            coarsest_fraction: self.coarsest_fraction,
            coarse_starts: self.coarse_starts,
            ..shell_pca::multires::MultiresOptions::with_levels(self.levels)
        })
    }
}

impl Default for LevelArgs {
    /// One level (the command line's default).
    fn default() -> Self {
        let defaults = shell_pca::multires::MultiresOptions::with_levels(1);
        Self {
            levels: 1,
            coarsest_fraction: defaults.coarsest_fraction,
            coarse_starts: defaults.coarse_starts,
        }
    }
}

#[derive(Debug, Args)]
struct DemoArgs {
    /// Output folder (created; existing files with the same names are replaced).
    #[arg(short, long, default_value = "shellpca-demo")]
    output: PathBuf,
    /// Number of tubes.
    #[arg(long, default_value_t = 8)]
    shapes: usize,
}

/// How reports name the bending weight's origin: the default rule, or
/// nothing when the user gave it.
fn rule_note(material: &MaterialArgs) -> String {
    match (material.bending_weight, material.bending_factor) {
        (None, None) => format!(" (default: {})", shell_energy::DEFAULT_BENDING_RULE),
        (None, Some(k)) => format!(" (gamma = {k:e} x bbox diagonal^2)"),
        (Some(_), _) => String::new(),
    }
}

/// The suffix of a progress line for the matrix of a Newton step.
fn hessian_note(it: &shell_pca::newton::Iteration) -> &'static str {
    use shell_pca::newton::{HessianUsed, Truncation};
    // Only exact Hessians are reused (`HessianReuse`) or truncated to a
    // trust region.
    match (it.hessian, it.reused, it.truncated) {
        (HessianUsed::Projected, ..) => "  (projected Hessian)",
        (HessianUsed::Exact, true, None) => "  (Hessian reused)",
        (HessianUsed::Exact, true, Some(Truncation::Boundary)) => {
            "  (Hessian reused, trust region)"
        }
        (HessianUsed::Exact, true, Some(Truncation::NegativeCurvature)) => {
            "  (Hessian reused, negative curvature)"
        }
        (HessianUsed::Exact, false, None) => "",
        (HessianUsed::Exact, false, Some(Truncation::Boundary)) => "  (trust region)",
        (HessianUsed::Exact, false, Some(Truncation::NegativeCurvature)) => {
            "  (negative curvature)"
        }
    }
}

/// The suffix of a progress line for an iteration followed by a local
/// relaxation of stiff vertices.
fn relaxed_note(it: &shell_pca::newton::Iteration) -> &'static str {
    if it.relaxed { "  relaxed" } else { "" }
}

/// `--relax-vertices N`: local relaxation of at most `N` stiff vertices
/// at the points `at` of each Newton iteration (the library's other
/// constants), 0 for none.
fn relaxation(
    max_vertices: usize,
    at: shell_pca::newton::RelaxationPoint,
) -> shell_pca::newton::LocalRelaxation {
    use shell_pca::newton::LocalRelaxation;
    if max_vertices == 0 {
        LocalRelaxation::NEVER
    } else {
        LocalRelaxation {
            max_vertices,
            at,
            ..LocalRelaxation::STIFF_VERTICES
        }
    }
}

/// Which points of each Newton iteration the local relaxation relaxes
/// (`--relax-at`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RelaxAtArg {
    /// The point the line search accepted, after it was accepted.
    AcceptedStep,
    /// Every trial point of the line search, before it is judged (the
    /// step judged with its stiff vertices minimised out).
    EveryTrialPoint,
}

impl From<RelaxAtArg> for shell_pca::newton::RelaxationPoint {
    fn from(a: RelaxAtArg) -> Self {
        match a {
            RelaxAtArg::AcceptedStep => Self::AcceptedStep,
            RelaxAtArg::EveryTrialPoint => Self::EveryTrialPoint,
        }
    }
}

/// Material parameters shared by the commands.
#[derive(Debug, Args)]
struct MaterialArgs {
    /// Membrane shear weight μ.
    #[arg(long, default_value_t = 1.0)]
    mu: f64,
    /// Membrane area weight λ.
    #[arg(long, default_value_t = 1.0)]
    lambda: f64,
    /// Bending weight γ (length²). Default: (1e-5/3) · (bounding-box
    /// diagonal of the (first) reference shape)².
    #[arg(long, conflicts_with = "bending_factor")]
    bending_weight: Option<f64>,
    /// The factor κ of the rule γ = κ · diag² instead of the default 1e-5/3
    /// (dimensionless, so it carries over between data sets of any size).
    #[arg(long)]
    bending_factor: Option<f64>,
}

impl MaterialArgs {
    fn params(&self, reference: &[f64]) -> ShellParams {
        ShellParams {
            mu: self.mu,
            lambda: self.lambda,
            bending_weight: match (self.bending_weight, self.bending_factor) {
                (Some(g), _) => g,
                (None, Some(k)) => {
                    let d = shell_energy::geometry::bounding_box_diagonal(reference);
                    k * d * d
                }
                (None, None) => default_bending_weight(reference),
            },
        }
    }
}

#[derive(Debug, Args)]
struct EnergyArgs {
    /// Reference (undeformed) shape.
    reference: PathBuf,
    /// Deformed shape (same connectivity).
    deformed: PathBuf,
    #[command(flatten)]
    material: MaterialArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

fn energy(args: &EnergyArgs) -> Result<()> {
    let set = load_mesh_set(
        &[args.reference.clone(), args.deformed.clone()],
        &LoadOptions {
            area_check: AreaCheck::Allow,
            ..LoadOptions::default()
        },
    )?;
    for w in &set.warnings {
        eprintln!("warning: {w}");
    }
    let (reference, deformed) = (&set.shapes[0], &set.shapes[1]);
    let params = args.material.params(reference);
    let energy = ShellEnergy::new(set.topology.clone(), params);
    let parts = energy
        .energy(reference, deformed)
        .with_context(|| format!("{}", args.reference.display()))?;
    let mut grad = vec![0.0; reference.len()];
    let norm = |g: &[f64]| g.iter().map(|v| v * v).sum::<f64>().sqrt();
    energy
        .gradient_deformed(reference, deformed, &mut grad)
        .with_context(|| format!("gradient w.r.t. {}", args.deformed.display()))?;
    let grad_deformed = norm(&grad);
    energy
        .gradient_reference(reference, deformed, &mut grad)
        .with_context(|| format!("gradient w.r.t. {}", args.reference.display()))?;
    let grad_reference = norm(&grad);
    if args.json {
        let v = serde_json::json!({
            "membrane": parts.membrane,
            "bending": parts.bending,
            "total": parts.total,
            "grad_deformed_norm": grad_deformed,
            "grad_reference_norm": grad_reference,
            "mu": params.mu,
            "lambda": params.lambda,
            "bending_weight": params.bending_weight,
            "vertices": set.vertex_count(),
            "faces": set.faces.len(),
        });
        println!("{v}");
    } else {
        println!(
            "{} -> {}  ({} vertices, {} faces)",
            args.reference.display(),
            args.deformed.display(),
            set.vertex_count(),
            set.faces.len()
        );
        println!(
            "parameters: mu = {}, lambda = {}, bending weight gamma = {:.6e}{}",
            params.mu,
            params.lambda,
            params.bending_weight,
            rule_note(&args.material)
        );
        println!("membrane            {:.12e}", parts.membrane);
        println!("bending (unweighted) {:.12e}", parts.bending);
        println!("total               {:.12e}", parts.total);
        println!("|dW/d deformed|     {grad_deformed:.9e}");
        println!("|dW/d reference|    {grad_reference:.9e}");
    }
    Ok(())
}

/// Exit status when a solve ends without reaching its tolerance (its result
/// is still written).
const NOT_CONVERGED: u8 = 2;

fn mean(args: &MeanArgs) -> Result<ExitCode> {
    use shell_pca::mean::{MeanInit, MeanOptions, StartUsed, elastic_mean};
    use shell_pca::newton::NewtonOptions;
    use std::time::Instant;
    let start = Instant::now();
    let set = defects::apply_policy(
        crate::model::load_set(&args.inputs)?,
        &args.defects,
        defects::SetUse::Shell,
        1,
    )?;
    let shapes = set.shape_slices();
    let params = args.material.params(shapes[0]);
    eprintln!(
        "mean of {} shapes, {} vertices, {} faces; mu = {}, lambda = {}, gamma = {:.4e}{}",
        shapes.len(),
        set.vertex_count(),
        set.faces.len(),
        params.mu,
        params.lambda,
        params.bending_weight,
        rule_note(&args.material)
    );
    let energy = ShellEnergy::new(set.topology.clone(), params);
    let options = MeanOptions {
        newton: NewtonOptions {
            relative_tolerance: args.tolerance,
            absolute_tolerance: args.absolute_tolerance,
            max_iterations: args.max_iterations,
            local_relaxation: relaxation(
                args.relax_vertices,
                shell_pca::newton::RelaxationPoint::AcceptedStep,
            ),
            ..NewtonOptions::default()
        },
        init: match args.init {
            InitArg::Medoid => MeanInit::Medoid,
            InitArg::Euclidean => MeanInit::EuclideanAverage,
        },
        weights: None,
        multires: None,
    };
    let line = |level: Option<usize>, it: &shell_pca::newton::Iteration| {
        eprintln!(
            "{}iter {:4}  F = {:.10e}  |grad F| = {:.3e}  step = {:.3e}  shift = {:.1e}{}{}",
            level.map_or(String::new(), |l| format!("level {l}  ")),
            it.iteration,
            it.value,
            it.gradient_norm,
            it.step_size,
            it.shift,
            crate::hessian_note(it),
            relaxed_note(it)
        );
    };
    let (m, levels, coarse_starts) = match args.levels.options() {
        None => (
            elastic_mean(&energy, &shapes, &options, |it| line(None, it))?,
            Vec::new(),
            Vec::new(),
        ),
        Some(mr) => {
            if mr.coarse_starts > 1 && options.init == MeanInit::Medoid {
                eprintln!(
                    "level 0 is solved from up to {} starts (the medoid's iterations shown; the others' after it)",
                    mr.coarse_starts.min(shapes.len())
                );
            }
            let r =
                shell_pca::multires::multires_mean(&energy, &shapes, &options, &mr, |l, it| {
                    line(Some(l), it)
                })?;
            (r.mean, r.levels, r.coarse_starts)
        }
    };
    print_mean_levels(&set.paths, &levels, &coarse_starts);
    shell_pca::io::write_mesh(&args.output, &m.positions, &set.faces)?;
    let mean_defects = defects::warn_mean_defects(&set, &m.positions, &args.defects);
    let seconds = start.elapsed().as_secs_f64();
    let r = &m.report;
    let start_text = match m.start {
        StartUsed::Medoid { index, .. } => format!("medoid {}", set.paths[index].display()),
        StartUsed::EuclideanAverage => "Euclidean average".into(),
        StartUsed::Shape(k) => format!("shape {}", set.paths[k].display()),
        StartUsed::Given => "given".into(),
    };
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "shapes": shapes.len(),
            "vertices": set.vertex_count(),
            "iterations": r.iterations,
            "termination": format!("{:?}", r.termination),
            "converged": r.converged(),
            "converged_to_round_off": r.converged_to_round_off(),
            "seconds": seconds,
            "energy_sum": m.energy_sum,
            "initial_energy_sum": r.initial_value,
            "initial_gradient_norm": r.initial_gradient_norm,
            "final_gradient_norm": r.final_gradient_norm,
            "tolerance": r.tolerance,
            "projected_iterations": r.projected_iterations,
            "shifted_iterations": r.shifted_iterations,
            "start": start_text,
            "mean_defects": mean_defects,
            "coarse_starts": coarse_starts_json(&set.paths, &coarse_starts),
            "levels": mean_levels_json(&levels),
            "mu": params.mu,
            "lambda": params.lambda,
            "bending_weight": params.bending_weight,
        });
        println!("{v}");
    } else {
        println!(
            "{:?} after {} iterations ({} projected, {} shifted) in {:.2} s",
            r.termination, r.iterations, r.projected_iterations, r.shifted_iterations, seconds
        );
        println!(
            "energy sum {:.10e} (start {:.10e}, {start_text})",
            m.energy_sum, r.initial_value
        );
        println!(
            "|grad F| {:.3e} (start {:.3e}, tolerance {:.3e})",
            r.final_gradient_norm, r.initial_gradient_norm, r.tolerance
        );
        println!("wrote {}", args.output.display());
    }
    if r.converged() {
        Ok(ExitCode::SUCCESS)
    } else if r.converged_to_round_off() {
        // As `build` accepts it: the energy no longer changes and the
        // gradient is within 1000× the tolerance, at its round-off floor.
        eprintln!(
            "note: the mean stopped at the gradient's round-off floor (|grad F| {:.3e}, {:.0}x the tolerance), as far as double precision goes",
            r.final_gradient_norm,
            r.final_gradient_norm / r.tolerance
        );
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "warning: the mean did not reach the tolerance ({:?}); the last iterate was written",
            r.termination
        );
        Ok(ExitCode::from(NOT_CONVERGED))
    }
}

fn demo(args: &DemoArgs) -> Result<()> {
    use shell_pca::io::write_mesh;
    use std::time::Instant;
    let start = Instant::now();
    anyhow::ensure!(args.shapes >= 2, "--shapes must be at least 2");
    let (shapes, faces, poses) = shell_pca::synthetic::demo_tubes(args.shapes);
    let meshes = args.output.join("shapes");
    std::fs::create_dir_all(&meshes)
        .with_context(|| format!("cannot create {}", meshes.display()))?;
    let topology = shell_energy::Topology::new(shapes[0].len() / 3, &faces)?;
    let params = ShellParams::for_shape(&shapes[0]);
    let energy = ShellEnergy::new(topology, params);
    println!(
        "demo: {} bent tubes, {} vertices, {} faces; mu = {}, lambda = {}, gamma = {:.4e} (default: {})",
        shapes.len(),
        shapes[0].len() / 3,
        faces.len(),
        params.mu,
        params.lambda,
        params.bending_weight,
        shell_energy::DEFAULT_BENDING_RULE
    );
    let mut rows = Vec::new();
    let mut csv = String::from("shape,bend_angle_rad,bend_azimuth_rad,membrane,bending,total\n");
    for (k, (x, pose)) in shapes.iter().zip(&poses).enumerate() {
        let path = meshes.join(format!("tube_{k:02}.ply"));
        write_mesh(&path, x, &faces)?;
        let w = energy.energy(&shapes[0], x)?;
        println!(
            "  tube_{k:02}  bend {:5.2} rad towards {:5.2} rad   W[tube_00, tube_{k:02}] = {:.5e} (membrane {:.3e}, bending {:.3e})",
            pose.angle, pose.azimuth, w.total, w.membrane, w.bending
        );
        csv.push_str(&format!(
            "tube_{k:02},{},{},{},{},{}\n",
            pose.angle, pose.azimuth, w.membrane, w.bending, w.total
        ));
        rows.push(w);
    }
    // The elastic mean against the linear (Procrustes) average.
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let mean = shell_pca::mean::elastic_mean(
        &energy,
        &refs,
        &shell_pca::mean::MeanOptions::default(),
        |it| {
            eprintln!(
                "  mean: iter {:3}  F = {:.8e}  |grad F| = {:.2e}  step {:.2e}",
                it.iteration, it.value, it.gradient_norm, it.step_size
            )
        },
    )?;
    let average = shell_pca::mean::euclidean_average(&refs);
    let average_sum = energy.energy_sum(&refs, None, &average)?.total;
    let mean_path = args.output.join("elastic_mean.ply");
    let average_path = args.output.join("euclidean_average.ply");
    write_mesh(&mean_path, &mean.positions, &faces)?;
    write_mesh(&average_path, &average, &faces)?;
    println!(
        "elastic mean: {:?} after {} Newton iterations, energy sum {:.5e} (|grad| {:.1e})",
        mean.report.termination,
        mean.report.iterations,
        mean.energy_sum,
        mean.report.final_gradient_norm
    );
    println!(
        "Euclidean average of the aligned tubes: energy sum {average_sum:.5e} ({:.2}x the elastic mean's)",
        average_sum / mean.energy_sum
    );
    let area = |x: &[f64]| -> f64 {
        shell_energy::geometry::face_areas(energy.topology(), x)
            .iter()
            .sum()
    };
    let input_area = refs.iter().map(|x| area(x)).sum::<f64>() / refs.len() as f64;
    println!(
        "surface area: inputs {:.4} on average, elastic mean {:.4}, Euclidean average {:.4}",
        input_area,
        area(&mean.positions),
        area(&average)
    );
    for (k, x) in shapes.iter().enumerate() {
        let w = energy.energy(x, &mean.positions)?;
        csv.push_str(&format!(
            "tube_{k:02}_to_elastic_mean,,,{},{},{}\n",
            w.membrane, w.bending, w.total
        ));
    }
    let csv_path = args.output.join("energies.csv");
    crate::model::write_file(&csv_path, csv.as_bytes())?;
    anyhow::ensure!(
        mean.report.converged(),
        "the demo mean did not converge ({:?})",
        mean.report.termination
    );
    println!(
        "wrote {} tubes to {}, {} , {} and the energy table {} in {:.2} s",
        shapes.len(),
        meshes.display(),
        mean_path.display(),
        average_path.display(),
        csv_path.display(),
        start.elapsed().as_secs_f64()
    );
    // The two shape models, their mode paths (GLB + meshes) and the
    // evaluation with its figures.
    model::demo_models(&meshes, &args.output)?;
    println!(
        "demo finished in {:.1} s. Where things are in {}:",
        start.elapsed().as_secs_f64(),
        args.output.display()
    );
    println!("  shapes/               the {} tubes (PLY)", shapes.len());
    println!("  elastic_mean.ply, euclidean_average.ply, energies.csv");
    println!("  models/shell.npz, models/euclidean.npz   the models (numpy.load reads them)");
    println!(
        "  modes_shell/modes.glb, modes_euclidean/modes.glb   modes from -2 to +2 sigma as glTF morph-target animations (open in Blender or any glTF viewer); mode_K_linear/ and mode_K_shot/ as PLY sequences"
    );
    println!(
        "  report/summary.md and report/*.png|svg   compactness, generalisation, specificity of both models"
    );
    let models = args.output.join("models");
    println!(
        "view both models side by side (sliders, shot vs linear paths, energy colours):\n  cargo run --release -p shellpca-viewer -- {} {}",
        models.join("shell.npz").display(),
        models.join("euclidean.npz").display()
    );
    println!(
        "try: shellpca energy {} {}",
        meshes.join("tube_00.ply").display(),
        mean_path.display()
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Energy(a) => energy(a).map(|()| ExitCode::SUCCESS),
        Command::Check(a) => defects::check(a),
        Command::Mean(a) => mean(a),
        Command::Geodesic(a) => geodesic::geodesic(a),
        Command::Shoot(a) => geodesic::shoot_command(a),
        Command::Build(a) => model::build(a).map(|()| ExitCode::SUCCESS),
        Command::Modes(a) => model::modes(a).map(|()| ExitCode::SUCCESS),
        Command::Synth(a) => model::synth(a).map(|()| ExitCode::SUCCESS),
        Command::Project(a) => model::project(a).map(|()| ExitCode::SUCCESS),
        Command::Sample(a) => model::sample(a).map(|()| ExitCode::SUCCESS),
        Command::Eval(a) => model::eval(a).map(|()| ExitCode::SUCCESS),
        Command::Simplify(a) => simplify::simplify(a).map(|()| ExitCode::SUCCESS),
        Command::Prolong(a) => prolong::prolong(a).map(|()| ExitCode::SUCCESS),
        Command::Trajectories(a) => trajectories::trajectories(a).map(|()| ExitCode::SUCCESS),
        Command::Demo(a) => demo(a).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", each cause left out where the
/// message so far already says it (library errors that name their source
/// in their own text would otherwise print it twice).
fn error_message(e: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if message.is_empty() {
            message = text;
        } else if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}

/// The levels of a multiresolution mean and its coarse starts on stderr
/// (nothing for one level).
pub(crate) fn print_mean_levels(
    paths: &[PathBuf],
    levels: &[shell_pca::multires::LevelSolve],
    starts: &[shell_pca::multires::CoarseStart],
) {
    for c in starts {
        eprintln!(
            "level 0 from {}: {} iterations ({:?}), energy sum {:.10e}{}",
            paths[c.shape].display(),
            c.report.iterations,
            c.report.termination,
            c.energy_sum,
            if c.chosen { "  <- lowest, goes on" } else { "" }
        );
    }
    for (l, level) in levels.iter().enumerate() {
        eprintln!(
            "level {l}: {} vertices, {} iterations ({:?}), energy sum {:.10e}",
            level.vertices, level.report.iterations, level.report.termination, level.energy_sum
        );
    }
}

/// The `"levels"` array of a mean's JSON summary.
pub(crate) fn mean_levels_json(levels: &[shell_pca::multires::LevelSolve]) -> serde_json::Value {
    levels
        .iter()
        .map(|l| {
            serde_json::json!({
                "vertices": l.vertices,
                "faces": l.faces,
                "iterations": l.report.iterations,
                "termination": format!("{:?}", l.report.termination),
                "energy_sum": l.energy_sum,
            })
        })
        .collect()
}

/// The `"coarse_starts"` array of a mean's JSON summary.
pub(crate) fn coarse_starts_json(
    paths: &[PathBuf],
    starts: &[shell_pca::multires::CoarseStart],
) -> serde_json::Value {
    starts
        .iter()
        .map(|c| {
            serde_json::json!({
                "shape": paths[c.shape],
                "start_energy_sum": c.start_energy_sum,
                "energy_sum": c.energy_sum,
                "iterations": c.report.iterations,
                "termination": format!("{:?}", c.report.termination),
                "chosen": c.chosen,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use std::fmt;

    use super::error_message;

    #[derive(Debug)]
    struct Inner;

    impl fmt::Display for Inner {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("inner failed at 3")
        }
    }

    impl std::error::Error for Inner {}

    /// An error with `Inner` as its source, whose own text does or does not
    /// repeat it.
    #[derive(Debug)]
    struct Outer {
        says_source: bool,
        source: Inner,
    }

    impl fmt::Display for Outer {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            if self.says_source {
                write!(f, "outer: {}", self.source)
            } else {
                f.write_str("outer")
            }
        }
    }

    impl std::error::Error for Outer {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.source)
        }
    }

    #[test]
    fn a_cause_is_printed_once_whether_or_not_its_parent_names_it() {
        let named = anyhow::Error::new(Outer {
            says_source: true,
            source: Inner,
        })
        .context("reading a.ply");
        assert_eq!(
            error_message(&named),
            "reading a.ply: outer: inner failed at 3"
        );
        let chained = anyhow::Error::new(Outer {
            says_source: false,
            source: Inner,
        });
        assert_eq!(error_message(&chained), "outer: inner failed at 3");
    }
}
