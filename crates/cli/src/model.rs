//! `shellpca build | modes | synth | project | sample | eval`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use shell_pca::align::align_to;
use shell_pca::geodesic::{Exp2Options, GeodesicOptions};
use shell_pca::io::{LoadOptions, load_mesh_set, write_atomically, write_mesh};
use shell_pca::model::eval::{
    ErrorCurve, FoldErrors, generalisation, mean_vertex_distance, specificity,
};
use shell_pca::model::file::{load_model, save_model};
use shell_pca::model::synth::{ModePathOptions, Synthesis, Units};
use shell_pca::model::{
    BuildOptions, BuildProgress, ModelKind, ShapeModel, TangentOptions, build_model,
};

use crate::MaterialArgs;
use crate::geodesic::{FrameFormat, write_frames};

/// Which model.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum KindArg {
    /// Shell PCA (elastic mean, Hessian metric).
    Shell,
    /// Euclidean PCA (Procrustes mean, Euclidean metric).
    Euclidean,
}

impl From<KindArg> for ModelKind {
    fn from(k: KindArg) -> Self {
        match k {
            KindArg::Shell => ModelKind::Shell,
            KindArg::Euclidean => ModelKind::Euclidean,
        }
    }
}

/// The tangent vectors a model is built from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TangentsArg {
    /// Displacements `X_i − mean` (the paper's).
    Displacements,
    /// Discrete logarithms `LOG^K_mean(X_i)`, one `K`-segment geodesic
    /// per input (Shell only).
    Logarithms,
}

/// Which mode paths to store.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PathsArg {
    /// Shot for Shell models, linear only for Euclidean ones.
    Auto,
    /// Linear only.
    Linear,
    /// Linear and shot.
    Both,
    /// None.
    None,
}

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// A folder of meshes (natural order) or a list of mesh files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Model kind.
    #[arg(long, value_enum, default_value = "shell")]
    kind: KindArg,
    /// Output model file (.npz), written atomically.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    material: MaterialArgs,
    /// Mode paths to store.
    #[arg(long, value_enum, default_value = "auto")]
    paths: PathsArg,
    /// Number of leading modes with stored paths.
    #[arg(long, default_value_t = 3)]
    path_modes: usize,
    /// Paths run from -S to +S standard deviations.
    #[arg(long, default_value_t = 3.0)]
    max_sigma: f64,
    /// Frames on each side of the mean.
    #[arg(long, default_value_t = 6)]
    frames_per_side: usize,
    /// Exp2 steps per frame when shooting (each side takes frames × steps):
    /// smaller steps reach further on articulated data.
    #[arg(long, default_value_t = 2)]
    steps_per_frame: usize,
    #[command(flatten)]
    defects: crate::defects::DefectArgs,
    /// Coarse-to-fine elastic mean (Shell).
    #[command(flatten)]
    levels: crate::LevelArgs,
    /// Tangent vectors at the mean the modes are built from (Shell):
    /// displacements, or discrete logarithms, slower (one geodesic per
    /// input) but a rotated limb's chord no longer shrinks its faces, so
    /// shot modes of articulated data reach further.
    #[arg(long, value_enum, default_value = "displacements")]
    tangents: TangentsArg,
    /// Segments K of each logarithm's geodesic (`--tangents logarithms`).
    #[arg(long, default_value_t = 4)]
    log_segments: usize,
    /// Local relaxation of at most this many stiff vertices after each
    /// Newton step of the logarithms' geodesics (`--tangents logarithms`;
    /// 0: never), as `geodesic --relax-vertices`.
    #[arg(long, default_value_t = shell_pca::newton::LocalRelaxation::STIFF_VERTICES.max_vertices)]
    relax_vertices: usize,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// Prints the elastic mean's and the logarithms' Newton iterations, and
/// each finished logarithm.
fn build_progress(p: BuildProgress<'_>, t: &Instant) {
    match p {
        BuildProgress::Mean(it) => mean_progress(it),
        BuildProgress::Logarithm {
            shape,
            of,
            segments,
            iteration: it,
        } => eprintln!(
            "log {}/{of}  K = {segments}  iter {:3}  E = {:.10e}  |grad E| = {:.3e}  step = {:.3e}{}",
            shape + 1,
            it.iteration,
            it.value,
            it.gradient_norm,
            it.step_size,
            crate::hessian_note(it)
        ),
        BuildProgress::LogarithmDone {
            shape,
            of,
            geodesic,
        } => eprintln!(
            "log {}/{of} done: path energy {:.6e} ({} iterations at K = {}), {:.1} s",
            shape + 1,
            geodesic.energy,
            geodesic.report.iterations,
            geodesic.segment_energies.len(),
            t.elapsed().as_secs_f64()
        ),
    }
}

pub fn load_set(inputs: &[PathBuf]) -> Result<shell_pca::io::MeshSet> {
    let set = load_mesh_set(inputs, &LoadOptions::default())?;
    for w in &set.warnings {
        eprintln!("warning: {w}");
    }
    Ok(set)
}

/// Writes `bytes` to `path` atomically (temporary file, then rename).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, |w| {
        use std::io::Write;
        w.write_all(bytes)
    })?;
    Ok(())
}

fn mean_progress(it: &shell_pca::newton::Iteration) {
    eprintln!(
        "mean iter {:4}  F = {:.10e}  |grad F| = {:.3e}  step = {:.3e}{}",
        it.iteration,
        it.value,
        it.gradient_norm,
        it.step_size,
        crate::hessian_note(it)
    );
}

pub fn build(args: &BuildArgs) -> Result<()> {
    let t = Instant::now();
    let kind: ModelKind = args.kind.into();
    let tangents = match args.tangents {
        TangentsArg::Displacements => TangentOptions::Displacements,
        TangentsArg::Logarithms => {
            if kind != ModelKind::Shell {
                anyhow::bail!(
                    "--tangents logarithms needs --kind shell (a Euclidean model has no geodesics)"
                );
            }
            if args.log_segments == 0 {
                anyhow::bail!("--log-segments must be at least 1");
            }
            let defaults = GeodesicOptions::default();
            TangentOptions::Logarithms(GeodesicOptions {
                segments: args.log_segments,
                newton: shell_pca::newton::NewtonOptions {
                    local_relaxation: crate::relaxation(
                        args.relax_vertices,
                        defaults.newton.local_relaxation.at,
                    ),
                    ..defaults.newton
                },
                ..defaults
            })
        }
    };
    let usage = match kind {
        ModelKind::Shell => crate::defects::SetUse::Shell,
        ModelKind::Euclidean => crate::defects::SetUse::Euclidean,
    };
    let set = crate::defects::apply_policy(load_set(&args.inputs)?, &args.defects, usage, 2)?;
    let shapes = set.shape_slices();
    let params = args.material.params(shapes[0]);
    eprintln!(
        "{} model of {} shapes, {} vertices; mu = {}, lambda = {}, gamma = {:.4e}{}",
        kind.name(),
        shapes.len(),
        set.vertex_count(),
        params.mu,
        params.lambda,
        params.bending_weight,
        crate::rule_note(&args.material)
    );
    let mut options = BuildOptions::new(kind, params);
    options.mean.multires = args.levels.options();
    options.tangents = tangents;
    let mut model = build_model(&shapes, &set.faces, &options, |p| build_progress(p, &t))?;
    if let Some(m) = &model.mean_levels {
        crate::print_mean_levels(&set.paths, &m.levels, &m.coarse_starts);
    }
    let mean_defects = (kind == ModelKind::Shell)
        .then(|| crate::defects::warn_mean_defects(&set, &model.mean, &args.defects));
    model.provenance = format!(
        "shellpca {} build --kind {} --defects {} --tangents {}; inputs: {}",
        env!("CARGO_PKG_VERSION"),
        kind.name(),
        args.defects.policy(usage).name(),
        model.tangents.name(),
        set.paths
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    eprintln!(
        "{} modes kept ({} dropped), eigenvalues {}",
        model.mode_count(),
        model.dropped,
        model
            .eigenvalues
            .iter()
            .take(6)
            .map(|l| format!("{l:.4e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let shot = match args.paths {
        PathsArg::Auto => kind == ModelKind::Shell,
        PathsArg::Both => true,
        PathsArg::Linear | PathsArg::None => false,
    };
    // Where each shot path stopped, per side (empty without shot paths).
    let mut shot_stops = Vec::new();
    if args.paths != PathsArg::None {
        let energy = model.energy()?;
        let options = ModePathOptions {
            modes: args.path_modes,
            max_sigma: args.max_sigma,
            frames_per_side: args.frames_per_side,
            steps_per_frame: args.steps_per_frame,
            shot,
            exp2: Exp2Options::default(),
        };
        let paths = model.compute_mode_paths(&energy, &options, |k, what| {
            if what == "linear" || what == "shot" {
                eprintln!("mode {} path ({what}) done", k + 1);
            } else {
                eprintln!("mode {}: {what}", k + 1);
            }
        })?;
        if let Some(ok) = &paths.shot_converged {
            shot_stops = paths.shot_stops(energy.topology(), &model.mean);
            for ((k, frames), sides) in ok.iter().enumerate().zip(&shot_stops) {
                let missing = frames.iter().filter(|b| !**b).count();
                if missing > 0 {
                    eprintln!(
                        "warning: mode {}: {missing} shot frames not reached (shooting did not converge); they repeat the last frame reached",
                        k + 1
                    );
                    for (side, stop) in ["negative", "positive"].iter().zip(sides) {
                        let Some(stop) = stop else { continue };
                        match stop.smallest_face {
                            Some((face, ratio)) => {
                                let f = model.faces[face];
                                eprintln!(
                                    "  {side} side: stopped after {:+.2}σ, where face {face} (vertices {} {} {}) had {:.1} % of its area in the mean",
                                    stop.reached_sigma,
                                    f[0],
                                    f[1],
                                    f[2],
                                    100.0 * ratio
                                );
                            }
                            None => {
                                eprintln!("  {side} side: not even the first frame was reached")
                            }
                        }
                    }
                }
            }
        }
        model.mode_paths = Some(paths);
    }
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    save_model(&model, &args.output)?;
    let seconds = t.elapsed().as_secs_f64();
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "kind": kind.name(),
            "tangents": model.tangents.name(),
            "log_segments": match model.tangents {
                shell_pca::model::Tangents::Logarithms(log) => Some(log.segments),
                shell_pca::model::Tangents::Displacements => None,
            },
            "shapes": model.training_count,
            "modes": model.mode_count(),
            "dropped": model.dropped,
            "eigenvalues": model.eigenvalues,
            "compactness": model.compactness(),
            "mean_iterations": model.mean_report.as_ref().map(|r| r.iterations),
            "mean_levels": model.mean_levels.as_ref().map(|m| crate::mean_levels_json(&m.levels)),
            "mean_coarse_starts": model.mean_levels.as_ref().map(|m| crate::coarse_starts_json(&set.paths, &m.coarse_starts)),
            "mean_termination": model.mean_report.as_ref().map(|r| format!("{:?}", r.termination)),
            "mean_defects": mean_defects,
            "bending_weight": model.params.bending_weight,
            "shot_frames_reached": model.mode_paths.as_ref().and_then(|p| p.shot_converged.as_ref()).map(|ok| {
                ok.iter().map(|f| f.iter().filter(|b| **b).count()).collect::<Vec<_>>()
            }),
            "shot_stops": shot_stops.iter().map(|sides| sides.map(|s| s.map(|s| serde_json::json!({
                "reached_sigma": s.reached_sigma,
                "face": s.smallest_face.map(|(f, _)| f),
                "area_ratio": s.smallest_face.map(|(_, r)| r),
            })))).collect::<Vec<_>>(),
            "seconds": seconds,
        });
        println!("{v}");
    } else {
        let c = model.compactness();
        println!(
            "{} model: {} modes ({} dropped); compactness {}",
            kind.name(),
            model.mode_count(),
            model.dropped,
            c.iter()
                .take(5)
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!("wrote {} in {seconds:.2} s", args.output.display());
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct ModesArgs {
    /// Model file.
    model: PathBuf,
    /// Output folder: mode_K_linear/ and mode_K_shot/ frame sequences.
    #[arg(short, long)]
    output: PathBuf,
    /// Frame format.
    #[arg(long, value_enum, default_value = "ply")]
    format: FrameFormat,
    /// Also write modes.glb: the mean with every frame as a morph target
    /// and one animation per path (plays in Blender, three.js, …).
    #[arg(long)]
    glb: bool,
}

pub fn modes(args: &ModesArgs) -> Result<()> {
    let model = load_model(&args.model)?;
    let paths = model.mode_paths.as_ref().with_context(|| {
        format!(
            "{} has no stored mode paths (build it with --paths auto|linear|both)",
            args.model.display()
        )
    })?;
    for (k, frames) in paths.linear.iter().enumerate() {
        write_frames(
            &args.output.join(format!("mode_{}_linear", k + 1)),
            frames,
            &model.faces,
            args.format,
        )?;
    }
    if let Some(shot) = &paths.shot {
        for (k, frames) in shot.iter().enumerate() {
            write_frames(
                &args.output.join(format!("mode_{}_shot", k + 1)),
                frames,
                &model.faces,
                args.format,
            )?;
        }
    }
    if args.glb {
        let glb = args.output.join("modes.glb");
        shell_pca::model::export::write_mode_paths_glb(&model, &glb)?;
        println!(
            "wrote {} (morph targets and one animation per mode path)",
            glb.display()
        );
    }
    println!(
        "wrote {} modes x {} frames (sigma {} .. {}) to {}",
        paths.linear.len(),
        paths.sigma_values.len(),
        paths.sigma_values.first().unwrap_or(&0.0),
        paths.sigma_values.last().unwrap_or(&0.0),
        args.output.display()
    );
    Ok(())
}

/// Shared synthesis flags.
#[derive(Debug, Args)]
pub struct SynthesisArgs {
    /// Shoot (EXP) instead of the linear X + V.
    #[arg(long)]
    shot: bool,
    /// Shooting steps K of EXP^K.
    #[arg(long, default_value_t = 8)]
    steps: usize,
}

impl SynthesisArgs {
    fn synthesis(&self) -> Synthesis {
        if self.shot {
            Synthesis::Shot {
                steps: self.steps.max(1),
                exp2: Exp2Options::default(),
            }
        } else {
            Synthesis::Linear
        }
    }
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Model file.
    model: PathBuf,
    /// Coefficients of the leading modes, comma separated (σ units unless --raw).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true
    )]
    coeffs: Vec<f64>,
    /// Coefficients are raw (metric units), not multiples of σ.
    #[arg(long)]
    raw: bool,
    #[command(flatten)]
    synthesis: SynthesisArgs,
    /// Output mesh.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn synth(args: &SynthArgs) -> Result<()> {
    let model = load_model(&args.model)?;
    let energy = model.energy()?;
    let units = if args.raw { Units::Raw } else { Units::Sigma };
    let x = model.synthesize(&energy, &args.coeffs, units, &args.synthesis.synthesis())?;
    write_mesh(&args.output, &x, &model.faces)?;
    let w = energy.energy(&model.mean, &x)?;
    println!(
        "wrote {} (W[mean, shape] = {:.6e})",
        args.output.display(),
        w.total
    );
    Ok(())
}

#[derive(Debug, Args)]
pub struct ProjectArgs {
    /// Model file.
    model: PathBuf,
    /// Shape to project (same connectivity).
    shape: PathBuf,
    /// Number of modes K.
    #[arg(short, long)]
    k: Option<usize>,
    #[command(flatten)]
    synthesis: SynthesisArgs,
    /// Output reconstruction.
    #[arg(short, long)]
    output: PathBuf,
    /// Where the written reconstruction lies.
    #[arg(long, value_enum, default_value = "shape")]
    frame: FrameArg,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    defects: crate::defects::DefectArgs,
}

/// The rigid placement of a written reconstruction (`project --frame`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameArg {
    /// Rigidly aligned onto the projected shape as given, so the two overlay.
    Shape,
    /// Where the model puts it: in the frame of the model's mean.
    Model,
}

fn check_faces(model: &ShapeModel, mesh: &shell_pca::io::Mesh, path: &Path) -> Result<()> {
    anyhow::ensure!(
        mesh.positions.len() == model.mean.len() && mesh.faces == model.faces,
        "{}: {} vertices and {} faces do not match the model's {} vertices and {} faces (or the faces differ)",
        path.display(),
        mesh.positions.len() / 3,
        mesh.faces.len(),
        model.mean.len() / 3,
        model.faces.len()
    );
    Ok(())
}

pub fn project(args: &ProjectArgs) -> Result<()> {
    let model = load_model(&args.model)?;
    let mesh = shell_pca::io::read_mesh(&args.shape, &LoadOptions::default())?;
    check_faces(&model, &mesh, &args.shape)?;
    let energy = model.energy()?;
    let usage = match model.kind {
        ModelKind::Shell => crate::defects::SetUse::Shell,
        ModelKind::Euclidean => crate::defects::SetUse::Euclidean,
    };
    let shape = crate::defects::apply_policy_to_shape(
        mesh.positions,
        &args.shape,
        energy.topology(),
        &model.mean,
        &args.defects,
        usage,
    )?;
    let metric = model.metric(&energy)?;
    let k = args.k.unwrap_or(model.mode_count());
    let p = model.project(&energy, &metric, &shape, k)?;
    let rec = model.shape_of(&energy, &p.tangent, &args.synthesis.synthesis())?;
    match args.frame {
        FrameArg::Model => write_mesh(&args.output, &rec, &model.faces)?,
        FrameArg::Shape => write_mesh(&args.output, &align_to(&rec, &shape), &model.faces)?,
    }
    let dist = mean_vertex_distance(&rec, &p.aligned);
    let w = energy.energy(&p.aligned, &rec)?.total;
    let sigmas = model.sigmas();
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "modes": p.coefficients.len(),
            "coefficients": p.coefficients,
            "coefficients_sigma": p.coefficients.iter().zip(&sigmas).map(|(c, s)| c / s).collect::<Vec<_>>(),
            "mean_vertex_distance": dist,
            "energy": w,
        });
        println!("{v}");
    } else {
        println!(
            "coefficients (sigma units): {}",
            p.coefficients
                .iter()
                .zip(&sigmas)
                .map(|(c, s)| format!("{:.3}", c / s))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!(
            "reconstruction with {} modes: mean vertex distance {dist:.6e}, W[shape, reconstruction] {w:.6e}",
            p.coefficients.len()
        );
        println!("wrote {}", args.output.display());
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Model file.
    model: PathBuf,
    /// Number of samples.
    #[arg(short, long, default_value_t = 10)]
    n: usize,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Use only the first K modes.
    #[arg(short, long)]
    k: Option<usize>,
    #[command(flatten)]
    synthesis: SynthesisArgs,
    /// Output folder.
    #[arg(short, long)]
    output: PathBuf,
    /// Frame format.
    #[arg(long, value_enum, default_value = "ply")]
    format: FrameFormat,
}

pub fn sample(args: &SampleArgs) -> Result<()> {
    let model = load_model(&args.model)?;
    let energy = model.energy()?;
    let k = args.k.unwrap_or(model.mode_count()).min(model.mode_count());
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let ext = args.format.extension();
    let mut csv = String::from("sample");
    for j in 0..k {
        csv.push_str(&format!(",c{}", j + 1));
    }
    csv.push('\n');
    for (i, c) in model
        .sample_coefficients(args.n, args.seed)
        .iter()
        .enumerate()
    {
        let x = model.synthesize(&energy, &c[..k], Units::Raw, &args.synthesis.synthesis())?;
        write_mesh(
            &args.output.join(format!("sample_{i:04}.{ext}")),
            &x,
            &model.faces,
        )?;
        csv.push_str(&format!("sample_{i:04}"));
        for v in &c[..k] {
            csv.push_str(&format!(",{v}"));
        }
        csv.push('\n');
    }
    write_file(&args.output.join("coefficients.csv"), csv.as_bytes())?;
    println!(
        "wrote {} samples ({k} modes, seed {}) and coefficients.csv to {}",
        args.n,
        args.seed,
        args.output.display()
    );
    Ok(())
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A folder of meshes (natural order) or a list of mesh files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Output folder: CSV tables and summary.md.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    material: MaterialArgs,
    /// Specificity samples per number of modes (10 000 as in the paper;
    /// the runs in docs/results.md use 1000).
    #[arg(long, default_value_t = 10_000)]
    samples: usize,
    /// Largest number of modes evaluated (default m - 1).
    #[arg(long)]
    max_modes: Option<usize>,
    /// Reconstruct and sample the Shell model by shooting (slow) instead of linearly.
    #[arg(long)]
    shot: bool,
    /// Random seed of the specificity samples.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    defects: crate::defects::DefectArgs,
}

/// One fold's errors as two CSV lines (vertex distances, energies).
fn write_fold(path: &Path, fold: &FoldErrors) -> Result<()> {
    let line = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let text = format!("{}\n{}\n", line(&fold.vertex_distance), line(&fold.energy));
    write_file(path, text.as_bytes())
}

/// A fold written by [`write_fold`], if the file exists and parses.
fn read_fold(path: &Path) -> Option<FoldErrors> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let parse = |l: Option<&str>| -> Option<Vec<f64>> {
        l?.split(',').map(|x| x.trim().parse().ok()).collect()
    };
    Some(FoldErrors {
        vertex_distance: parse(lines.next())?,
        energy: parse(lines.next())?,
    })
}

/// A model kind with its compactness, generalisation and specificity.
type KindCurves = (ModelKind, Vec<f64>, ErrorCurve, ErrorCurve);

fn curve_csv(kind: &str, what: &str, c: &ErrorCurve, out: &mut String) {
    for (i, k) in c.modes.iter().enumerate() {
        out.push_str(&format!(
            "{kind},{what},{k},{},{}\n",
            c.vertex_distance[i], c.energy[i]
        ));
    }
}

pub fn eval(args: &EvalArgs) -> Result<()> {
    let t = Instant::now();
    let set = crate::defects::apply_policy(
        load_set(&args.inputs)?,
        &args.defects,
        crate::defects::SetUse::Shell,
        3,
    )?;
    let shapes = set.shape_slices();
    let m = shapes.len();
    anyhow::ensure!(m >= 3, "eval needs at least 3 shapes, got {m}");
    let params = args.material.params(shapes[0]);
    let max_modes = args.max_modes.unwrap_or(m - 1);
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let mut compactness = String::from("kind,modes,compactness\n");
    let mut errors = String::from("kind,measure,modes,mean_vertex_distance,energy\n");
    let mut summary = format!(
        "# shellpca eval\n\n{m} shapes, {} vertices; mu = {}, lambda = {}, gamma = {:.4e}; specificity samples {}; seed {}; reconstruction {}.\n\n",
        set.vertex_count(),
        params.mu,
        params.lambda,
        params.bending_weight,
        args.samples,
        args.seed,
        if args.shot {
            "shot (Shell), linear (Euclidean)"
        } else {
            "linear"
        }
    );
    let mut curves = Vec::new();
    // Folds of an earlier run are reused only for the same setup.
    let policy = args.defects.policy(crate::defects::SetUse::Shell).name();
    let setup = format!(
        "inputs: {}\nmu {} lambda {} gamma {:e}\nmax modes {max_modes}\nshot {}\ndefects {} (collapse ratio {}, fold {} degrees)\n",
        set.paths
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" "),
        params.mu,
        params.lambda,
        params.bending_weight,
        args.shot,
        policy,
        args.defects.thresholds.collapse_ratio,
        args.defects.thresholds.fold_degrees,
    );
    let folds = args.output.join("folds");
    let setup_file = folds.join("setup.txt");
    if std::fs::read_to_string(&setup_file).ok().as_deref() != Some(setup.as_str()) {
        if folds.exists() {
            std::fs::remove_dir_all(&folds)
                .with_context(|| format!("cannot clear {}", folds.display()))?;
        }
        std::fs::create_dir_all(&folds)
            .with_context(|| format!("cannot create {}", folds.display()))?;
        write_file(&setup_file, setup.as_bytes())?;
    }
    summary.push_str(&format!("Defects (`shellpca check`): {policy}.\n\n"));
    summary.push_str("| kind | modes | compactness K=1 | generalisation K=1 (vertex) | generalisation K=max (vertex) | specificity K=1 (vertex) | time (s) |\n|---|---|---|---|---|---|---|\n");
    for kind in [ModelKind::Euclidean, ModelKind::Shell] {
        let tk = Instant::now();
        let options = BuildOptions::new(kind, params);
        eprintln!("{}: building the model of all {m} shapes", kind.name());
        let model = build_model(&shapes, &set.faces, &options, |_| {})?;
        if kind == ModelKind::Shell {
            crate::defects::warn_mean_defects(&set, &model.mean, &args.defects);
        }
        for (k, c) in model.compactness().iter().enumerate() {
            compactness.push_str(&format!("{},{},{c}\n", kind.name(), k + 1));
        }
        let synthesis = if args.shot && kind == ModelKind::Shell {
            Synthesis::Shot {
                steps: 4,
                exp2: Exp2Options::default(),
            }
        } else {
            Synthesis::Linear
        };
        let warm = (kind == ModelKind::Shell).then_some(model.mean.as_slice());
        // Finished folds are kept in report/folds/ so an interrupted run
        // resumes where it stopped.
        let fold_file = |i: usize| folds.join(format!("{}_{i:03}.csv", kind.name()));
        let reused = (0..m)
            .filter(|&i| read_fold(&fold_file(i)).is_some())
            .count();
        if reused > 0 {
            eprintln!(
                "{}: resuming, {reused} of {m} folds already done",
                kind.name()
            );
        }
        let mut write_error = None;
        let g = generalisation(
            &shapes,
            &set.faces,
            &options,
            warm,
            &synthesis,
            max_modes,
            |i| read_fold(&fold_file(i)),
            |i, fold| {
                eprintln!("{}: generalisation fold {}/{m}", kind.name(), i + 1);
                if let Err(e) = write_fold(&fold_file(i), fold) {
                    write_error.get_or_insert(e);
                }
            },
        )?;
        if let Some(e) = write_error {
            return Err(e);
        }
        curve_csv(kind.name(), "generalisation", &g, &mut errors);
        let energy = model.energy()?;
        let s = specificity(
            &model,
            &energy,
            &shapes,
            args.samples,
            args.seed,
            &synthesis,
            max_modes,
            |k| eprintln!("{}: specificity K = {k}", kind.name()),
        )?;
        curve_csv(kind.name(), "specificity", &s, &mut errors);
        curves.push((kind, model.compactness(), g.clone(), s.clone()));
        summary.push_str(&format!(
            "| {} | {} | {:.3} | {:.4e} | {:.4e} | {:.4e} | {:.1} |\n",
            kind.name(),
            model.mode_count(),
            model.compactness()[0],
            g.vertex_distance[0],
            g.vertex_distance.last().unwrap_or(&0.0),
            s.vertex_distance[0],
            tk.elapsed().as_secs_f64()
        ));
    }
    let write = |name: &str, bytes: &[u8]| write_file(&args.output.join(name), bytes);
    summary.push_str(&format!(
        "\nTables: `compactness.csv`, `errors.csv` (generalisation and specificity per K, in mean vertex distance after rigid alignment and in W[truth, result]); figures (each as `.png` and `.svg`): `compactness`, `generalisation_vertex`, `generalisation_energy`, `specificity_vertex`, `specificity_energy`. Total time {:.1} s.\n",
        t.elapsed().as_secs_f64()
    ));
    // The figures: both models on one axis per measure, as SVG and PNG.
    let colour = |k: ModelKind| match k {
        ModelKind::Euclidean => (31, 119, 180),
        ModelKind::Shell => (214, 39, 40),
    };
    let label = |k: ModelKind| match k {
        ModelKind::Euclidean => "Euclidean PCA",
        ModelKind::Shell => "Shell PCA",
    };
    let points = |c: &ErrorCurve, energy: bool| -> Vec<(f64, f64)> {
        c.modes
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let y = if energy {
                    c.energy[i]
                } else {
                    c.vertex_distance[i]
                };
                (*k as f64, y)
            })
            .collect()
    };
    type Pick<'a> = &'a dyn Fn(&KindCurves) -> Vec<(f64, f64)>;
    let figures: [(&str, &str, &str, Pick); 5] = [
        ("compactness", "Compactness", "explained variance", &|c| {
            c.1.iter()
                .enumerate()
                .map(|(i, v)| ((i + 1) as f64, *v))
                .collect()
        }),
        (
            "generalisation_vertex",
            "Generalisation (leave one out)",
            "mean vertex distance",
            &|c| points(&c.2, false),
        ),
        (
            "generalisation_energy",
            "Generalisation (leave one out)",
            "W[truth, reconstruction]",
            &|c| points(&c.2, true),
        ),
        (
            "specificity_vertex",
            "Specificity",
            "mean vertex distance to nearest",
            &|c| points(&c.3, false),
        ),
        (
            "specificity_energy",
            "Specificity",
            "W[nearest, sample]",
            &|c| points(&c.3, true),
        ),
    ];
    for (name, title, y_label, pick) in figures {
        let chart = crate::plot::Chart {
            title,
            x_label: "number of modes K",
            y_label,
            series: curves
                .iter()
                .map(|c| crate::plot::Series {
                    name: label(c.0),
                    colour: colour(c.0),
                    points: pick(c),
                })
                .collect(),
        };
        write(
            &format!("{name}.svg"),
            crate::plot::chart_svg(&chart)?.as_bytes(),
        )?;
        write(&format!("{name}.png"), &crate::plot::chart_png(&chart)?)?;
    }
    write("compactness.csv", compactness.as_bytes())?;
    write("errors.csv", errors.as_bytes())?;
    write("summary.md", summary.as_bytes())?;
    println!("{summary}");
    println!("wrote {}", args.output.display());
    Ok(())
}

/// The model part of `shellpca demo`: both models of the shapes in
/// `shapes_dir` with their mode paths (`models/`), the paths as GLB and mesh
/// sequences (`modes_shell/`, `modes_euclidean/`) and the evaluation with
/// its figures (`report/`).
pub fn demo_models(shapes_dir: &Path, out: &Path) -> Result<()> {
    let material = MaterialArgs {
        mu: 1.0,
        lambda: 1.0,
        bending_weight: None,
        bending_factor: None,
    };
    for (kind, name) in [(KindArg::Shell, "shell"), (KindArg::Euclidean, "euclidean")] {
        let model_path = out.join("models").join(format!("{name}.npz"));
        build(&BuildArgs {
            inputs: vec![shapes_dir.to_path_buf()],
            kind,
            output: model_path.clone(),
            material: MaterialArgs { ..material },
            paths: PathsArg::Both,
            path_modes: 3,
            max_sigma: 2.0,
            frames_per_side: 4,
            steps_per_frame: 2,
            defects: crate::defects::DefectArgs::default(),
            levels: crate::LevelArgs::default(),
            tangents: TangentsArg::Displacements,
            log_segments: 4,
            relax_vertices: shell_pca::newton::LocalRelaxation::STIFF_VERTICES.max_vertices,
            json: false,
        })?;
        modes(&ModesArgs {
            model: model_path,
            output: out.join(format!("modes_{name}")),
            format: FrameFormat::Ply,
            glb: true,
        })?;
    }
    eval(&EvalArgs {
        inputs: vec![shapes_dir.to_path_buf()],
        output: out.join("report"),
        material,
        samples: 200,
        max_modes: None,
        shot: false,
        seed: 1,
        defects: crate::defects::DefectArgs::default(),
    })
}
