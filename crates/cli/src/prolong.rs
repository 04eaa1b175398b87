//! `shellpca prolong`: coarse shapes (from a set written by `shellpca
//! simplify`, or anything computed on it: a mean, mode frames, samples)
//! brought back to the input resolution.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, ensure};
use clap::Args;
use shell_pca::io::{LoadOptions, list_mesh_files, read_mesh, resolve_inputs, write_mesh};
use shell_pca::multires::{Prolongation, Simplified};

use crate::geodesic::FrameFormat;
use crate::model::load_set;
use crate::simplify::{KEPT_FILE, REPRESENTATIVES_FILE, read_indices};

#[derive(Debug, Args)]
pub struct ProlongArgs {
    /// Coarse shapes (a folder or files) in the connectivity of the
    /// simplified set.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The folder `shellpca simplify` wrote (its `kept-vertices.txt` and
    /// `representatives.txt` are read, and the coarse shapes must have the
    /// faces of its meshes).
    #[arg(long)]
    simplification: PathBuf,
    /// A shape of the input resolution whose detail the fine shapes get
    /// (one of the shapes that were simplified, e.g. the one nearest the
    /// coarse shapes); its faces are the fine faces.
    #[arg(long)]
    reference: PathBuf,
    /// Output folder (created): one fine mesh per input, named after it.
    #[arg(short, long)]
    output: PathBuf,
    /// Format of the written meshes.
    #[arg(long, value_enum, default_value = "obj")]
    format: FrameFormat,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// The simplification recorded in `dir`, checked against the fine vertex
/// count `fine_vertices` and the coarse faces.
fn read_simplification(
    dir: &Path,
    fine_vertices: usize,
    faces: Vec<[usize; 3]>,
) -> Result<Simplified> {
    let kept_path = dir.join(KEPT_FILE);
    let kept = read_indices(&kept_path)?;
    let rep_path = dir.join(REPRESENTATIVES_FILE);
    let representative = read_indices(&rep_path)?;
    ensure!(
        representative.len() == fine_vertices,
        "{} lists {} vertices, the reference has {fine_vertices}",
        rep_path.display(),
        representative.len()
    );
    if let Some((c, &v)) = kept
        .iter()
        .enumerate()
        .find(|&(c, &v)| v >= fine_vertices || representative[v] != c)
    {
        anyhow::bail!(
            "{}: coarse vertex {c} is input vertex {v}, which {}",
            kept_path.display(),
            if v >= fine_vertices {
                format!("the reference (with {fine_vertices} vertices) does not have")
            } else {
                format!(
                    "{} maps to coarse vertex {}",
                    rep_path.display(),
                    representative[v]
                )
            }
        );
    }
    ensure!(
        kept.windows(2).all(|w| w[0] < w[1]),
        "{}: the input vertex indices are not ascending",
        kept_path.display()
    );
    if let Some((v, &r)) = representative
        .iter()
        .enumerate()
        .find(|&(_, &r)| r >= kept.len())
    {
        anyhow::bail!(
            "{}: input vertex {v} maps to coarse vertex {r}, but there are {} coarse vertices",
            rep_path.display(),
            kept.len()
        );
    }
    Ok(Simplified {
        faces,
        kept,
        representative,
        fine_vertices,
    })
}

pub fn prolong(args: &ProlongArgs) -> Result<()> {
    let t = Instant::now();
    let files = resolve_inputs(&args.inputs)?;
    let outputs = crate::simplify::output_paths(&files, &args.output, args.format)?;
    let coarse = load_set(&files)?;
    let reference = read_mesh(&args.reference, &LoadOptions::default())?;
    let level = read_simplification(
        &args.simplification,
        reference.vertex_count(),
        coarse.faces.clone(),
    )?;
    ensure!(
        coarse.vertex_count() == level.kept.len(),
        "{}: {} vertices, but {} records {} coarse vertices",
        files[0].display(),
        coarse.vertex_count(),
        args.simplification.join(KEPT_FILE).display(),
        level.kept.len()
    );
    // The record files do not hold the coarse faces: the coarse shapes must
    // share the connectivity of the meshes `simplify` wrote beside them.
    let recorded = list_mesh_files(&args.simplification)?;
    let first = recorded.first().with_context(|| {
        format!(
            "{} holds no coarse mesh to check the coarse shapes' faces against",
            args.simplification.display()
        )
    })?;
    let written = read_mesh(first, &LoadOptions::default())?;
    ensure!(
        written.faces == coarse.faces,
        "{}: its faces differ from those of {}, which the simplification in {} wrote",
        files[0].display(),
        first.display(),
        args.simplification.display()
    );
    let prolongation = Prolongation::new(&level, &reference.positions);
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    for (x, path) in coarse.shapes.iter().zip(&outputs) {
        write_mesh(path, &prolongation.apply_rigid_blend(x), &reference.faces)?;
    }
    let seconds = t.elapsed().as_secs_f64();
    if args.json {
        let v = serde_json::json!({
            "output": args.output,
            "reference": args.reference,
            "vertices": [level.kept.len(), reference.vertex_count()],
            "files": outputs,
            "seconds": seconds,
        });
        println!("{v}");
    } else {
        println!(
            "{} → {} vertices (detail of {}); wrote {} meshes to {} in {seconds:.2} s",
            level.kept.len(),
            reference.vertex_count(),
            args.reference.display(),
            outputs.len(),
            args.output.display(),
        );
    }
    Ok(())
}
