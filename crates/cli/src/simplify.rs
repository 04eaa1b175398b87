//! `shellpca simplify`: groupwise simplification of a mesh set, written out
//! as a coarser set in the same correspondence (the paper simplifies its
//! FAUST bodies to 6000 vertices and its faces to 3000 before everything
//! else).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};
use clap::Args;
use shell_energy::Topology;
use shell_pca::io::{resolve_inputs, write_mesh};
use shell_pca::multires::{SimplifyOptions, simplify_groupwise};

use crate::geodesic::FrameFormat;
use crate::model::{load_set, write_file};

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("target").required(true).args(["vertices", "fraction"])))]
pub struct SimplifyArgs {
    /// A folder of meshes (natural order) or a list of mesh files: every
    /// one of them shapes the collapse sequence.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Further shapes (files or folders) in the same correspondence, for
    /// example held-out test shapes, that are simplified with the same
    /// collapses but do not choose them.
    #[arg(long, num_args = 1..)]
    also: Vec<PathBuf>,
    /// Target number of vertices.
    #[arg(long)]
    vertices: Option<usize>,
    /// Target fraction of the vertices (0 < F <= 1).
    #[arg(long)]
    fraction: Option<f64>,
    /// Output folder (created): one mesh per input, named after it,
    /// `kept-vertices.txt` (the input vertex index of each coarse vertex)
    /// and `representatives.txt` (the coarse vertex each input vertex was
    /// collapsed into), which `shellpca prolong` reads.
    #[arg(short, long)]
    output: PathBuf,
    /// Format of the written meshes.
    #[arg(long, value_enum, default_value = "obj")]
    format: FrameFormat,
    /// Largest turn of a reconnected face's normal in any shape (degrees).
    #[arg(long, default_value_t = 60.0)]
    max_normal_turn: f64,
    /// Reconnected faces keep at least this quality 4√3|T|/Σ|e|² (1 for an
    /// equilateral triangle), or their quality before if that was lower.
    #[arg(long, default_value_t = SimplifyOptions::to_vertices(0).min_quality)]
    min_quality: f64,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// The input vertex index of each coarse vertex, one per line.
pub const KEPT_FILE: &str = "kept-vertices.txt";
const KEPT_HEADER: &str = "# input vertex index (0-based) of each coarse vertex";
/// The coarse vertex each input vertex was collapsed into, one per line.
pub const REPRESENTATIVES_FILE: &str = "representatives.txt";
const REPRESENTATIVES_HEADER: &str =
    "# coarse vertex (0-based) that each input vertex was collapsed into (a kept vertex: itself)";

fn write_indices(path: &Path, header: &str, indices: &[usize]) -> Result<()> {
    let mut text = format!("{header}\n");
    for v in indices {
        text.push_str(&format!("{v}\n"));
    }
    write_file(path, text.as_bytes())
}

/// Reads a file of [`write_indices`]: one 0-based index per line, `#`
/// comments and blank lines skipped.
pub fn read_indices(path: &Path) -> Result<Vec<usize>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(k, l)| {
            l.trim().parse().with_context(|| {
                format!(
                    "{} line {}: {:?} is not a vertex index",
                    path.display(),
                    k + 1,
                    l.trim()
                )
            })
        })
        .collect()
}

/// The output file of each input: its file stem with the new extension.
/// Two inputs with the same stem would overwrite each other: refused.
pub(crate) fn output_paths(
    inputs: &[PathBuf],
    dir: &Path,
    format: FrameFormat,
) -> Result<Vec<PathBuf>> {
    let mut seen: HashMap<PathBuf, &Path> = HashMap::new();
    inputs
        .iter()
        .map(|p| {
            let stem = p
                .file_stem()
                .with_context(|| format!("{} has no file name", p.display()))?;
            let out = dir.join(Path::new(stem).with_extension(format.extension()));
            if let Some(other) = seen.insert(out.clone(), p) {
                bail!(
                    "{} and {} would both be written to {}",
                    other.display(),
                    p.display(),
                    out.display()
                );
            }
            Ok(out)
        })
        .collect()
}

pub fn simplify(args: &SimplifyArgs) -> Result<()> {
    let t = Instant::now();
    let mut files = resolve_inputs(&args.inputs)?;
    let chosen_by = files.len();
    if !args.also.is_empty() {
        files.extend(resolve_inputs(&args.also)?);
    }
    let outputs = output_paths(&files, &args.output, args.format)?;
    if let Some(f) = args.fraction {
        ensure!(
            f > 0.0 && f <= 1.0,
            "--fraction must lie in (0, 1], not {f}"
        );
    }
    ensure!(
        args.max_normal_turn > 0.0 && args.max_normal_turn <= 180.0,
        "--max-normal-turn must lie in (0, 180] degrees, not {}",
        args.max_normal_turn
    );
    ensure!(
        (0.0..=1.0).contains(&args.min_quality),
        "--min-quality must lie in [0, 1], not {}",
        args.min_quality
    );
    let set = load_set(&files)?;
    let n = set.vertex_count();
    let target = match (args.vertices, args.fraction) {
        (Some(v), _) => {
            ensure!(
                v >= 4,
                "--vertices {v}: the coarse mesh needs at least 4 vertices"
            );
            v
        }
        (None, Some(f)) => {
            let v = (f * n as f64).round() as usize;
            ensure!(
                v >= 4,
                "--fraction {f} of {n} vertices leaves {v}: the coarse mesh needs at least 4 vertices"
            );
            v
        }
        (None, None) => unreachable!("clap requires --vertices or --fraction"),
    };
    eprintln!(
        "simplifying {} shapes of {n} vertices and {} faces to {target} vertices{}",
        chosen_by,
        set.faces.len(),
        if set.len() > chosen_by {
            format!(
                " ({} more shapes follow the same collapses)",
                set.len() - chosen_by
            )
        } else {
            String::new()
        }
    );
    let options = SimplifyOptions {
        target_vertices: target,
        max_normal_turn: args.max_normal_turn.to_radians(),
        min_quality: args.min_quality,
    };
    let shapes = set.shape_slices();
    let coarse = simplify_groupwise(&set.faces, &shapes[..chosen_by], &options)?;
    let kept = coarse.kept.len();
    Topology::new(kept, &coarse.faces).context("the simplified connectivity is invalid")?;
    if kept > target {
        eprintln!(
            "warning: stopped at {kept} vertices: no collapse left that keeps every shape's faces unflipped and no worse than quality {}",
            args.min_quality
        );
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    for (x, path) in set.shapes.iter().zip(&outputs) {
        write_mesh(path, &coarse.restrict(x), &coarse.faces)?;
    }
    let kept_path = args.output.join(KEPT_FILE);
    write_indices(&kept_path, KEPT_HEADER, &coarse.kept)?;
    write_indices(
        &args.output.join(REPRESENTATIVES_FILE),
        REPRESENTATIVES_HEADER,
        &coarse.representative,
    )?;
    let seconds = t.elapsed().as_secs_f64();
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "shapes": set.len(),
            "chosen_by": chosen_by,
            "vertices": [n, kept],
            "faces": [set.faces.len(), coarse.faces.len()],
            "files": outputs,
            "kept_vertices": kept_path,
            "seconds": seconds,
        });
        println!("{v}");
    } else {
        println!(
            "{n} → {kept} vertices, {} → {} faces; wrote {} meshes and {} to {} in {seconds:.2} s",
            set.faces.len(),
            coarse.faces.len(),
            outputs.len(),
            kept_path.display(),
            args.output.display()
        );
    }
    Ok(())
}
