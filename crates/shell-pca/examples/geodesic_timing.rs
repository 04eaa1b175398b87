//! Times geodesic calculus on real data (issue 4 targets): `Exp2` steps
//! shooting `goast-finger/finger0 → finger1` (2046 vertices) and two FAUST
//! registrations (6890 vertices), and a `K = 8` discrete geodesic between
//! two FAUST registrations, default parameters (μ = λ = 1, γ by the default
//! rule).
//!
//! `cargo run --release -p shell-pca --example geodesic_timing`

use std::path::Path;
use std::time::Instant;

use shell_energy::{ShellEnergy, ShellParams};
use shell_pca::geodesic::{Exp2Options, GeodesicOptions, discrete_geodesic, shoot};
use shell_pca::io::{LoadOptions, load_mesh_set};

fn pair(root: &Path, a: &str, b: &str) -> (ShellEnergy, Vec<f64>, Vec<f64>) {
    let set = load_mesh_set(&[root.join(a), root.join(b)], &LoadOptions::default()).expect("set");
    let shapes = set.shape_slices();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
    (energy, shapes[0].to_vec(), shapes[1].to_vec())
}

fn shooting(name: &str, energy: &ShellEnergy, a: &[f64], b: &[f64], steps: usize) {
    let t = Instant::now();
    let mut last = Instant::now();
    let result = shoot(energy, a, b, steps, &Exp2Options::default(), |k, r| {
        println!(
            "  {name} step {k}: {} iterations ({} continuation steps), residual {:.2e} -> {:.2e} (force {:.2e}), {:.1} ms",
            r.iterations,
            r.continuation_steps,
            r.initial_residual,
            r.residual,
            r.force,
            1e3 * last.elapsed().as_secs_f64()
        );
        last = Instant::now();
    });
    match result {
        Ok(p) => println!(
            "{name}: {steps} Exp2 steps in {:.3} s ({:.1} ms per step)",
            t.elapsed().as_secs_f64(),
            1e3 * t.elapsed().as_secs_f64() / p.steps.len() as f64
        ),
        Err(e) => {
            if let shell_pca::geodesic::GeodesicError::Exp2NotConverged { report, .. } = &e {
                for h in &report.history {
                    println!(
                        "    it {} load {:.3} residual {:.3e} step {:.2e}",
                        h.iteration, h.load, h.residual, h.step_size
                    );
                }
            }
            println!("{name}: {e}")
        }
    }
}

fn geodesic_and_back(name: &str, energy: &ShellEnergy, a: &[f64], b: &[f64], segments: usize) {
    let t = Instant::now();
    let options = GeodesicOptions {
        segments,
        ..Default::default()
    };
    let g = match discrete_geodesic(energy, a, b, &options, |k, it| {
        println!(
            "  {name} K={k} geodesic iter {:3}: E = {:.6e}, |grad| = {:.2e}, step {:.3}, shift {:.1e} {:?}",
            it.iteration, it.value, it.gradient_norm, it.step_size, it.shift, it.hessian
        );
    }) {
        Ok(g) => g,
        Err(e) => {
            println!("{name} geodesic: {e} ({:.2} s)", t.elapsed().as_secs_f64());
            return;
        }
    };
    println!(
        "{name} geodesic K = {segments}: {:.2} s, {} iterations ({} projected), E = {:.6} (linear blend {:.6})",
        t.elapsed().as_secs_f64(),
        g.report.iterations,
        g.report.projected_iterations,
        g.energy,
        g.linear_energy
    );
    let t = Instant::now();
    match shoot(
        energy,
        &g.path[0],
        &g.path[1],
        segments - 1,
        &Exp2Options::default(),
        |_, _| {},
    ) {
        Ok(p) => {
            let diag = shell_energy::geometry::bounding_box_diagonal(b);
            println!(
                "{name} EXP(LOG): {:.2} s ({:.1} ms per Exp2), |EXP(LOG(z)) - z| rms / diag = {:.2e}, iterations per step {:?}",
                t.elapsed().as_secs_f64(),
                1e3 * t.elapsed().as_secs_f64() / (segments - 1) as f64,
                shell_pca::align::aligned_rms_distance(p.end(), b) / diag,
                p.steps.iter().map(|r| r.iterations).collect::<Vec<_>>()
            );
        }
        Err(e) => println!("{name} EXP(LOG): {e}"),
    }
}

fn main() {
    let root = shell_pca::data::shared_data_dir("../shared/data")
        .expect("the data sets: ../shared/data or SHELLPCA_DATA");
    let (energy, f0, f1) = pair(&root.join("goast-finger"), "finger0.ply", "finger1.ply");
    if std::env::args().any(|a| a == "--finger-geodesic") {
        geodesic_and_back("finger", &energy, &f0, &f1, 8);
    }
    shooting("finger", &energy, &f0, &f1, 4);
    let (energy_c, c0, c1) = pair(&root.join("goast-cactus"), "cactus0.ply", "cactus1.ply");
    let c1a = shell_pca::align::align_to(&c1, &c0);
    for frac in [0.1, 0.5] {
        let near: Vec<f64> = c0
            .iter()
            .zip(&c1a)
            .map(|(x, y)| x + frac * (y - x))
            .collect();
        shooting(&format!("cactus ({frac} step)"), &energy_c, &c0, &near, 3);
    }
    if std::env::args().any(|a| a == "--finger") {
        return;
    }
    let faust = root.join("faust-registrations-subset");
    let (energy, a, b) = pair(&faust, "tr_reg_000.ply", "tr_reg_003.ply");
    let (_, c, _) = pair(&faust, "tr_reg_012.off", "tr_reg_003.ply");
    // A small step along the FAUST pair: a tenth of the way from a to b.
    let b_aligned = shell_pca::align::align_to(&b, &a);
    let near: Vec<f64> = a
        .iter()
        .zip(&b_aligned)
        .map(|(x, y)| x + 0.1 * (y - x))
        .collect();
    shooting("faust (0.1 step)", &energy, &a, &near, 3);
    geodesic_and_back("faust 000-012", &energy, &a, &c, 8);
}
