//! Issue 8 benchmark: the elastic mean of a set on one level and coarse to
//! fine, with the groupwise simplification time, iterations per level,
//! energy sums and the peak resident memory of the process.
//!
//! `cargo run --release -p shell-pca --example multires_timing -- FOLDER
//! [LEVELS] [--repair] [--multires-only]` (defects repaired as `shellpca
//! --defects repair` when asked; default γ rule).

use std::time::Instant;

use shell_energy::{ShellEnergy, ShellParams};
use shell_pca::defects::{DefectOptions, repair_defects};
use shell_pca::io::{LoadOptions, load_mesh_set};
use shell_pca::mean::{MeanOptions, elastic_mean};
use shell_pca::multires::{Hierarchy, MultiresOptions, multires_mean};

fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let folder = std::path::PathBuf::from(&args[1]);
    let levels: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(2);
    let mut set = load_mesh_set(&[folder], &LoadOptions::default()).expect("set");
    if args.iter().any(|a| a == "--repair") {
        let r = repair_defects(
            &set.topology,
            &mut set.shapes,
            &DefectOptions::default(),
            10,
        );
        let moved: usize = r.moved.iter().map(Vec::len).sum();
        println!(
            "repaired: {moved} vertices moved, {} defects left",
            r.remaining.len()
        );
    }
    let shapes = set.shape_slices();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
    println!("{} shapes, {} vertices", shapes.len(), set.vertex_count());
    let faces = set.faces.clone();
    let mr = MultiresOptions::with_levels(levels);
    let t = Instant::now();
    let h = Hierarchy::build(&faces, &shapes, &mr).expect("hierarchy");
    println!(
        "simplification to {:?} vertices: {:.2} s",
        h.levels.iter().map(|l| l.kept.len()).collect::<Vec<_>>(),
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    match multires_mean(&energy, &shapes, &MeanOptions::default(), &mr, |_, _| {}) {
        Ok(m) => println!(
            "{levels} levels: {:.1} s, iterations {:?}, {:?}, energy sum {:.10e}",
            t.elapsed().as_secs_f64(),
            m.levels
                .iter()
                .map(|l| l.report.iterations)
                .collect::<Vec<_>>(),
            m.mean.report.termination,
            m.mean.energy_sum
        ),
        Err(e) => println!(
            "{levels} levels: {e} after {:.1} s",
            t.elapsed().as_secs_f64()
        ),
    }
    println!(
        "peak RSS so far {:.0} MB",
        peak_rss_mb().unwrap_or(f64::NAN)
    );
    if !args.iter().any(|a| a == "--multires-only") {
        let t = Instant::now();
        match elastic_mean(&energy, &shapes, &MeanOptions::default(), |_| {}) {
            Ok(m) => println!(
                "1 level: {:.1} s, {} iterations, {:?}, energy sum {:.10e}",
                t.elapsed().as_secs_f64(),
                m.report.iterations,
                m.report.termination,
                m.energy_sum
            ),
            Err(e) => println!("1 level: {e} after {:.1} s", t.elapsed().as_secs_f64()),
        }
        println!("peak RSS {:.0} MB", peak_rss_mb().unwrap_or(f64::NAN));
    }
}
