//! Issue 4 benchmarks: one `Exp2` step (a tenth of `cactus0 → cactus1`, and
//! of `finger0 → finger1`), and a `K = 4` discrete geodesic between two
//! demo tubes. Needs `../shared/data` (or `SHELLPCA_DATA`) for the real
//! meshes; the tube case always runs.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use shell_energy::{ShellEnergy, ShellParams, Topology};
use shell_pca::align::align_to;
use shell_pca::geodesic::{Exp2Options, Exp2Solver, GeodesicOptions, discrete_geodesic};
use shell_pca::io::{LoadOptions, load_mesh_set};

fn data_dir() -> Option<PathBuf> {
    shell_pca::data::shared_data_dir(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    )
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("geodesic");
    group.sample_size(10);
    if let Some(dir) = data_dir() {
        for (name, sub, a, b) in [
            ("cactus", "goast-cactus", "cactus0.ply", "cactus1.ply"),
            ("finger", "goast-finger", "finger0.ply", "finger1.ply"),
        ] {
            let set = load_mesh_set(
                &[dir.join(sub).join(a), dir.join(sub).join(b)],
                &LoadOptions::default(),
            )
            .expect("data");
            let (y0, y1) = (&set.shapes[0], align_to(&set.shapes[1], &set.shapes[0]));
            let near: Vec<f64> = y0.iter().zip(&y1).map(|(p, q)| p + 0.1 * (q - p)).collect();
            let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(y0));
            for (solver_name, options) in [
                ("GMRES", Exp2Options::default()),
                (
                    "LU",
                    Exp2Options {
                        gmres_iterations: 0,
                        ..Default::default()
                    },
                ),
            ] {
                let mut solver = Exp2Solver::new(&energy, options).expect("solver");
                group.bench_function(
                    format!("exp2 step ({solver_name}), {name} (a tenth of {a} -> {b})"),
                    |bch| bch.iter(|| solver.step(y0, &near).map(|(z, _)| z)),
                );
            }
        }
    } else {
        eprintln!("SKIPPED: the real-data Exp2 benchmarks need ../shared/data (or SHELLPCA_DATA)");
    }
    let (shapes, faces, _) = shell_pca::synthetic::demo_tubes(4);
    let topology = Topology::new(shapes[0].len() / 3, &faces).expect("topology");
    let energy = ShellEnergy::new(topology, ShellParams::for_shape(&shapes[0]));
    let options = GeodesicOptions {
        segments: 4,
        ..Default::default()
    };
    group.bench_function("geodesic K = 4, demo tubes (842 vertices)", |bch| {
        bch.iter(|| discrete_geodesic(&energy, &shapes[0], &shapes[1], &options, |_, _| {}))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
