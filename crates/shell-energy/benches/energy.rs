//! Issue 2 benchmarks on real data: energy, `∂₂W`, `∂₂²W` assembly, mixed
//! block, the projected joint Hessian (a path segment's convex stand-in)
//! and the 19-shape Hessian sum, on `cactus0 → cactus1` and
//! `faust tr_reg_000 → tr_reg_003`, with one thread and with all threads.
//!
//! Needs `../shared/data` (or `SHELLPCA_DATA`); says so and does nothing
//! without it.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use shell_energy::{ShellEnergy, ShellParams};
use shell_pca::io::{LoadOptions, load_mesh_set};

fn data_dir() -> Option<PathBuf> {
    shell_pca::data::shared_data_dir(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    )
}

fn bench(c: &mut Criterion) {
    let Some(dir) = data_dir() else {
        eprintln!("SKIPPED: the shell-energy benchmarks need ../shared/data (or SHELLPCA_DATA)");
        return;
    };
    let cases = [
        ("cactus", vec![dir.join("goast-cactus")], 0, 1),
        (
            "faust",
            vec![
                dir.join("faust-registrations-subset/tr_reg_000.ply"),
                dir.join("faust-registrations-subset/tr_reg_003.ply"),
            ],
            0,
            1,
        ),
    ];
    let all = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    for (name, inputs, a, b) in cases {
        let set = load_mesh_set(&inputs, &LoadOptions::default()).expect("data set");
        let energy = ShellEnergy::new(set.topology.clone(), ShellParams::with_bending_weight(1e-3));
        let (x0, x1) = (&set.shapes[a], &set.shapes[b]);
        let refs = set.shape_slices();
        let mut grad = vec![0.0; x0.len()];
        let mut hess = energy.pattern().zeros();
        let mut joint = energy.joint_hessian_zeros();
        for threads in [1, all] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut g = c.benchmark_group(format!("{name}/{threads}-thread"));
            g.sample_size(20);
            // Criterion's group is not Send: enter the pool per iteration
            // (a few microseconds, small against the timed work).
            let run = |f: &mut (dyn FnMut() + Send)| pool.install(f);
            g.bench_function("energy", |bn| {
                bn.iter(|| run(&mut || _ = std::hint::black_box(energy.energy(x0, x1).unwrap())))
            });
            g.bench_function("gradient_deformed", |bn| {
                bn.iter(|| run(&mut || energy.gradient_deformed(x0, x1, &mut grad).unwrap()))
            });
            g.bench_function("hessian_deformed", |bn| {
                bn.iter(|| run(&mut || energy.hessian_deformed(x0, x1, &mut hess).unwrap()))
            });
            g.bench_function("hessian_mixed", |bn| {
                bn.iter(|| run(&mut || energy.hessian_mixed(x0, x1, &mut hess).unwrap()))
            });
            // The convex stand-in of a path segment (every face's joint
            // membrane Hessian projected, the hinges' Gauss–Newton one).
            g.bench_function("hessian_joint_projected", |bn| {
                bn.iter(|| run(&mut || energy.hessian_joint_projected(x0, x1, &mut joint).unwrap()))
            });
            if refs.len() > 2 {
                g.bench_function(format!("hessian_deformed_sum_{}", refs.len()), |bn| {
                    bn.iter(|| {
                        run(&mut || {
                            energy
                                .hessian_deformed_sum(&refs, None, x1, &mut hess)
                                .unwrap()
                        })
                    })
                });
            }
            g.finish();
        }
    }
}

#[allow(missing_docs)]
mod harness {
    use super::*;
    criterion_group!(benches, bench);
}
criterion_main!(harness::benches);
