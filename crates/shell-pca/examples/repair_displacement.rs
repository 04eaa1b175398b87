//! How far `--defects repair` moves the inputs, with the repair's own
//! creases ignored and smoothed ([`RepairCreases`]), on every shared set
//! (`../shared/data` or `SHELLPCA_DATA`; or the folders given as
//! arguments). Per set and setting: vertices moved, their displacement
//! (mean and largest, in mean edge lengths of their shape), the hinges the
//! repair left turned beyond a right angle where the input had them within
//! one, and the defects left.

use std::path::PathBuf;

use shell_energy::geometry::{edge_lengths, hinge_dihedral_angles};
use shell_pca::defects::{
    DEFAULT_REPAIR_ROUNDS, DefectOptions, RepairCreases, find_defects, repair_defects,
};
use shell_pca::io::{LoadOptions, load_mesh_set};

fn main() {
    let mut dirs: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if dirs.is_empty() {
        let root = shell_pca::data::shared_data_dir("../shared/data")
            .expect("the data sets: ../shared/data or SHELLPCA_DATA");
        dirs = std::fs::read_dir(&root)
            .expect("data folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        dirs.sort();
    }
    println!(
        "| set | creases | vertices moved | mean / max displacement (edge lengths) | creases made and left | defects left |"
    );
    println!("| --- | --- | --- | --- | --- | --- |");
    for d in dirs {
        let name = d.file_name().unwrap().to_string_lossy().into_owned();
        let set = match load_mesh_set(std::slice::from_ref(&d), &LoadOptions::default()) {
            Ok(s) => s,
            Err(e) => {
                println!("| {name} | load error: {e} | | | | |");
                continue;
            }
        };
        let t = &set.topology;
        let refs: Vec<&[f64]> = set.shapes.iter().map(Vec::as_slice).collect();
        if find_defects(t, &refs, &DefectOptions::default()).is_empty() {
            println!("| {name} | – | 0 (no defects) | | | |");
            continue;
        }
        for creases in [RepairCreases::Ignored, RepairCreases::Smoothed] {
            let options = DefectOptions {
                creases,
                ..DefectOptions::default()
            };
            let mut shapes = set.shapes.clone();
            let report = repair_defects(t, &mut shapes, &options, DEFAULT_REPAIR_ROUNDS);
            let (mut moved, mut sum, mut max) = (0usize, 0.0f64, 0.0f64);
            let mut creased = 0usize;
            for (s, (before, after)) in set.shapes.iter().zip(&shapes).enumerate() {
                let edge = mean_edge_length(t, before);
                for &v in &report.moved[s] {
                    let dist = (0..3)
                        .map(|c| (after[3 * v + c] - before[3 * v + c]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                        / edge;
                    moved += 1;
                    sum += dist;
                    max = max.max(dist);
                }
                let half_pi = std::f64::consts::FRAC_PI_2;
                creased += hinge_dihedral_angles(t, after)
                    .iter()
                    .zip(hinge_dihedral_angles(t, before))
                    .filter(|(a, b)| a.abs() > half_pi && b.abs() <= half_pi)
                    .count();
            }
            println!(
                "| {name} | {} | {moved} | {:.2} / {:.2} | {creased} | {} |",
                match creases {
                    RepairCreases::Ignored => "ignored",
                    RepairCreases::Smoothed => "smoothed",
                },
                sum / moved.max(1) as f64,
                max,
                report.remaining.len()
            );
        }
    }
}

/// Mean length of `t`'s edges in `x`.
fn mean_edge_length(t: &shell_energy::Topology, x: &[f64]) -> f64 {
    let lengths = edge_lengths(t, x);
    lengths.iter().sum::<f64>() / lengths.len() as f64
}
