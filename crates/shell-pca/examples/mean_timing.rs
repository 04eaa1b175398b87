//! Times the elastic mean on real sets (issue 3 targets): the 19 cactus
//! poses (γ = 1e-3/3, μ = λ = 1, as the GOAST reference run), the first 5
//! and all 10 FAUST registrations, and the first 10 horse-gallop frames
//! (default γ rule), from the medoid (and with `--all-starts` also from the
//! Euclidean average); at most 400 Newton iterations. With `--repair` the
//! inputs are first repaired as `shellpca mean --defects repair` does; with
//! `--runs N` every mean is timed N times (min and median printed). Only
//! `elastic_mean` is timed (not loading or repairing).
//!
//! `cargo run --release -p shell-pca --example mean_timing [--all-starts] [--repair] [--runs 3]`

use std::path::PathBuf;
use std::time::Instant;

use shell_energy::{ShellEnergy, ShellParams};
use shell_pca::io::{LoadOptions, load_mesh_set, resolve_inputs};
use shell_pca::mean::{MeanInit, MeanOptions, elastic_mean};

fn main() {
    let root = shell_pca::data::shared_data_dir("../shared/data")
        .expect("the data sets: ../shared/data or SHELLPCA_DATA");
    let args: Vec<String> = std::env::args().collect();
    let all_starts = args.iter().any(|a| a == "--all-starts");
    let repair = args.iter().any(|a| a == "--repair");
    let runs: usize = args
        .iter()
        .position(|a| a == "--runs")
        .and_then(|i| args.get(i + 1))
        .map_or(1, |n| n.parse().expect("--runs N"));
    let sets: [(&str, &str, usize, Option<f64>); 4] = [
        ("cactus (19)", "goast-cactus", 19, Some(1e-3 / 3.0)),
        ("faust (5)", "faust-registrations-subset", 5, None),
        ("faust (10)", "faust-registrations-subset", 10, None),
        ("horse (10)", "sumner-horse-gallop", 10, None),
    ];
    for (name, dir, count, gamma) in sets {
        let files = resolve_inputs(&[root.join(dir)]).expect("data");
        let files: Vec<PathBuf> = files.into_iter().take(count).collect();
        let mut set = load_mesh_set(&files, &LoadOptions::default()).expect("set");
        if repair {
            shell_pca::defects::repair_defects(
                &set.topology,
                &mut set.shapes,
                &shell_pca::defects::DefectOptions::default(),
                shell_pca::defects::DEFAULT_REPAIR_ROUNDS,
            );
        }
        let shapes = set.shape_slices();
        let params = match gamma {
            Some(g) => ShellParams::with_bending_weight(g),
            None => ShellParams::for_shape(shapes[0]),
        };
        let energy = ShellEnergy::new(set.topology.clone(), params);
        let starts = if all_starts {
            vec![MeanInit::Medoid, MeanInit::EuclideanAverage]
        } else {
            vec![MeanInit::Medoid]
        };
        for init in starts {
            let label = format!("{init:?}");
            let opts = MeanOptions {
                init,
                newton: shell_pca::newton::NewtonOptions {
                    max_iterations: 400,
                    ..Default::default()
                },
                ..Default::default()
            };
            let mut times = Vec::with_capacity(runs);
            let mut result = None;
            for _ in 0..runs.max(1) {
                let t = Instant::now();
                result = Some(elastic_mean(&energy, &shapes, &opts, |_| {}));
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let (min, median) = (times[0], times[times.len() / 2]);
            match result.expect("at least one run") {
                Ok(m) => println!(
                    "{name:12} {label:16} γ={:.3e}: min {min:6.2} s, median {median:6.2} s, {:3} iterations ({} projected), energy sum {:.7}, |∇F| {:.2e} -> {:.2e}, {:?}",
                    params.bending_weight,
                    m.report.iterations,
                    m.report.projected_iterations,
                    m.energy_sum,
                    m.report.initial_gradient_norm,
                    m.report.final_gradient_norm,
                    m.report.termination
                ),
                Err(e) => println!("{name:12} {label:16}: error {e}"),
            }
        }
    }
}
