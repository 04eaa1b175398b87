//! `shellpca`: the command line of the shellpca workspace.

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
    /// Bending weight γ (length²). Default: 1e-3 · (bounding-box diagonal of
    /// the reference shape)².
    #[arg(long)]
    bending_weight: Option<f64>,
}

impl MaterialArgs {
    fn params(&self, reference: &[f64]) -> ShellParams {
        ShellParams {
            mu: self.mu,
            lambda: self.lambda,
            bending_weight: self
                .bending_weight
                .unwrap_or_else(|| default_bending_weight(reference)),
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
            if args.material.bending_weight.is_none() {
                " (default: 1e-3 x bbox diagonal^2)"
            } else {
                ""
            }
        );
        println!("membrane            {:.12e}", parts.membrane);
        println!("bending (unweighted) {:.12e}", parts.bending);
        println!("total               {:.12e}", parts.total);
        println!("|dW/d deformed|     {grad_deformed:.9e}");
        println!("|dW/d reference|    {grad_reference:.9e}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Energy(a) => energy(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
