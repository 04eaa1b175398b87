//! Issue 4 benchmarks: one `Exp2` step (a tenth of `cactus0 → cactus1`, and
//! of `finger0 → finger1`; the default solver, Newton with GMRES alone, and
//! Newton with the sparse LU alone), one Newton system of a `K = 8` FAUST path (the
//! whole-path Cholesky against block-Jacobi CG), a `K = 4` discrete
//! geodesic between two demo tubes, and (with
//! `SHELLPCA_BENCH_FAUST_GEODESIC=1`, ≈ 10 minutes) the `K = 8` FAUST
//! geodesic of the 10 s target. Needs `../shared/data` (or `SHELLPCA_DATA`) for the real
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
            for (solver_name, options) in exp2_solvers() {
                let mut solver = Exp2Solver::new(&energy, options).expect("solver");
                group.bench_function(
                    format!("exp2 step ({solver_name}), {name} (a tenth of {a} -> {b})"),
                    |bch| bch.iter(|| solver.step(y0, &near).map(|(z, _)| z)),
                );
            }
        }
        faust_path_system(&mut group, &dir);
        faust_exp2_along_the_geodesic(&mut group, &dir);
        if std::env::var_os("SHELLPCA_BENCH_FAUST_GEODESIC").is_some() {
            faust_geodesic(&mut group, &dir);
        } else {
            eprintln!(
                "SKIPPED: the K = 8 FAUST geodesics (≈ 10 min) run with SHELLPCA_BENCH_FAUST_GEODESIC=1"
            );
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

/// One Newton system `(H + τD) d = −∇E` of the `K = 8` path between
/// `tr_reg_000` and `tr_reg_003` (linear blend; `H` the convex stand-in,
/// positive definite once every interior shape is pinned), factorised
/// and solved by the whole-path Cholesky, and by block-Jacobi CG to a
/// relative residual of 0.1 (the loosest step the geodesic takes) and 1e-3.
fn faust_path_system(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    dir: &std::path::Path,
) {
    use shell_pca::geodesic::GeodesicObjective;
    use shell_pca::mean::frame::PinnedFrame;
    use shell_pca::newton::{
        BlockElimination, BlockJacobiCg, Objective, ShiftedCholesky, SolvePrecision,
    };

    let faust = dir.join("faust-registrations-subset");
    let set = load_mesh_set(
        &[faust.join("tr_reg_000.ply"), faust.join("tr_reg_003.ply")],
        &LoadOptions::default(),
    )
    .expect("data");
    let (a, b) = (&set.shapes[0], align_to(&set.shapes[1], &set.shapes[0]));
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let k = 8;
    let d = a.len();
    let (mut x, mut fixed) = (Vec::new(), Vec::new());
    for i in 1..k {
        let t = i as f64 / k as f64;
        let y: Vec<f64> = a.iter().zip(&b).map(|(p, q)| p + t * (q - p)).collect();
        let frame = PinnedFrame::choose(&y).expect("frame");
        x.extend(frame.motion_into(&y).apply(&y));
        fixed.extend(frame.fixed_dofs().iter().map(|p| (i - 1) * d + p));
    }
    let objective = GeodesicObjective::new(&energy, a, &b, k);
    let pattern = objective.hessian_pattern();
    let mut h =
        faer::sparse::SparseColMat::new(pattern.clone(), vec![0.0; pattern.row_idx().len()]);
    objective.convex_hessian(&x, &mut h).expect("stand-in");
    let mut g = vec![0.0; x.len()];
    objective.gradient(&x, &mut g).expect("gradient");
    let rhs: Vec<f64> = g
        .iter()
        .enumerate()
        .map(|(p, v)| if fixed.contains(&p) { 0.0 } else { -v })
        .collect();
    // The path's energy (each trial step of a line search) and gradient
    // (once per Newton iteration, and again in the line search below the
    // value's round-off), the gradient also against its two
    // single-purpose terms per interior shape one after the other (the
    // path gradient before session 30).
    group.bench_function("FAUST K = 8 path energy (8 segments)", |bch| {
        bch.iter(|| objective.value(&x).expect("energy"))
    });
    group.bench_function("FAUST K = 8 path gradient (7 interior shapes)", |bch| {
        bch.iter(|| objective.gradient(&x, &mut g).expect("gradient"))
    });
    group.bench_function(
        "FAUST K = 8 path gradient as two terms per shape, one after the other",
        |bch| {
            let mut term = vec![0.0; d];
            bch.iter(|| {
                g.fill(0.0);
                for i in 1..k {
                    let shape = |j: usize| match j {
                        0 => a.as_slice(),
                        j if j == k => b.as_slice(),
                        j => &x[(j - 1) * d..j * d],
                    };
                    let out = &mut g[(i - 1) * d..i * d];
                    energy
                        .gradient_deformed(shape(i - 1), shape(i), &mut term)
                        .expect("gradient");
                    out.iter_mut().zip(&term).for_each(|(o, t)| *o += t);
                    energy
                        .gradient_reference(shape(i), shape(i + 1), &mut term)
                        .expect("gradient");
                    out.iter_mut().zip(&term).for_each(|(o, t)| *o += t);
                }
            })
        },
    );
    let mut cholesky = ShiftedCholesky::new(pattern, &fixed).expect("analysis");
    group.bench_function(
        "FAUST K = 8 path system (145k DOFs): whole-path Cholesky, factorise + solve",
        |bch| {
            bch.iter(|| {
                cholesky.factorize(&h, 0.0).expect("positive definite");
                let mut v = rhs.clone();
                cholesky.solve_in_place(&mut v);
                v
            })
        },
    );
    for (precision, elimination) in [
        (SolvePrecision::Double, BlockElimination::Nothing),
        (SolvePrecision::Single, BlockElimination::Nothing),
        (SolvePrecision::Single, BlockElimination::AlternateBlocks),
    ] {
        let mut cg =
            BlockJacobiCg::new(pattern, &fixed, k - 1, precision, elimination).expect("analysis");
        cg.factorize(&h, 0.0).expect("positive definite blocks");
        // `Nothing`: block Jacobi (the names the benchmarks had before the
        // even blocks' elimination).
        let name = match elimination {
            BlockElimination::Nothing => "block-Jacobi CG",
            BlockElimination::AlternateBlocks => "odd-even reduced CG",
        };
        group.bench_function(
            format!(
                "FAUST K = 8 path system (145k DOFs): {name} ({precision:?} preconditioner) to 1e-3, solve only"
            ),
            |bch| {
                bch.iter(|| {
                    let mut v = rhs.clone();
                    cg.solve_in_place(&h, &mut v, 1e-3, 500)
                        .expect("positive definite");
                    v
                })
            },
        );
        for tolerance in [1e-1, 1e-3] {
            group.bench_function(
                format!(
                    "FAUST K = 8 path system (145k DOFs): {name} ({precision:?} preconditioner) to {tolerance:e}, factorise + solve"
                ),
                |bch| {
                    bch.iter(|| {
                        cg.factorize(&h, 0.0).expect("positive definite blocks");
                        let mut v = rhs.clone();
                        cg.solve_in_place(&h, &mut v, tolerance, 500)
                            .expect("positive definite");
                        v
                    })
                },
            );
        }
    }
}

/// One `Exp2` step on FAUST size (6890 vertices) where shooting is asked
/// to reproduce a geodesic: frames 2 and 3 of the `K = 8` geodesic
/// `tr_reg_000 → tr_reg_003` (repaired as `--defects repair` does) to
/// frame 4, an eighth of the way between two poses. The geodesic itself
/// (≈ 45 s) is computed once, before the measurement.
fn faust_exp2_along_the_geodesic(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    dir: &std::path::Path,
) {
    let (energy, a, b) = repaired_faust_pair(dir, &Default::default());
    let options = GeodesicOptions {
        segments: 8,
        ..Default::default()
    };
    let g = discrete_geodesic(&energy, &a, &b, &options, |_, _| {}).expect("geodesic");
    // The sparse LU alone takes seconds per step at this size.
    for (solver_name, options) in exp2_solvers().into_iter().take(2) {
        let mut solver = Exp2Solver::new(&energy, options).expect("solver");
        group.bench_function(
            format!("exp2 step ({solver_name}), FAUST (frames 2, 3 -> 4 of the K = 8 geodesic tr_reg_000 -> tr_reg_003)"),
            |bch| bch.iter(|| solver.step(&g.path[2], &g.path[3]).map(|(z, _)| z)),
        );
    }
}

/// The issue's `K = 8` target: the whole discrete geodesic between two
/// FAUST registrations (`tr_reg_000 → tr_reg_003`, 6890 vertices), the
/// inputs repaired as `--defects repair` does, with the default options, and
/// with the repair's creases smoothed and the inserted averages started
/// from midpoints (`--repair-creases smoothed --init
/// elastic-averages-from-midpoints`); and as repaired with the exact
/// Hessian tried after damped steps too (`--after-damped-step try-exact`,
/// the default before session 20) to compare with the default.
fn faust_geodesic(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    dir: &std::path::Path,
) {
    use shell_pca::defects::{DefectOptions, RepairCreases};
    use shell_pca::geodesic::GeodesicInit;
    use shell_pca::newton::{AfterDampedStep, NewtonOptions};
    let default_after_damped = GeodesicOptions::default().newton.after_damped_step;
    for (name, creases, init, after_damped_step) in [
        (
            "as repaired by default",
            RepairCreases::Ignored,
            GeodesicInit::ElasticAverages,
            default_after_damped,
        ),
        (
            "as repaired, exact Hessian tried after damped steps",
            RepairCreases::Ignored,
            GeodesicInit::ElasticAverages,
            AfterDampedStep::TryExact,
        ),
        (
            "creases smoothed, averages from midpoints",
            RepairCreases::Smoothed,
            GeodesicInit::ElasticAveragesFromMidpoints,
            default_after_damped,
        ),
    ] {
        let defects = DefectOptions {
            creases,
            ..Default::default()
        };
        let (energy, a, b) = repaired_faust_pair(dir, &defects);
        let defaults = GeodesicOptions::default();
        let options = GeodesicOptions {
            segments: 8,
            init,
            newton: NewtonOptions {
                after_damped_step,
                ..defaults.newton
            },
            ..defaults
        };
        group.bench_function(
            format!("geodesic K = 8, FAUST tr_reg_000 -> tr_reg_003 ({name})"),
            |bch| {
                bch.iter(|| {
                    discrete_geodesic(&energy, &a, &b, &options, |_, _| {})
                        .expect("geodesic")
                        .energy
                })
            },
        );
    }
}

/// FAUST `tr_reg_000` and `tr_reg_003` repaired as `--defects repair`
/// does with `defects`, and the default energy of the first.
fn repaired_faust_pair(
    dir: &std::path::Path,
    defects: &shell_pca::defects::DefectOptions,
) -> (ShellEnergy, Vec<f64>, Vec<f64>) {
    let faust = dir.join("faust-registrations-subset");
    let mut set = load_mesh_set(
        &[faust.join("tr_reg_000.ply"), faust.join("tr_reg_003.ply")],
        &LoadOptions::default(),
    )
    .expect("data");
    shell_pca::defects::repair_defects(
        &set.topology,
        &mut set.shapes,
        defects,
        shell_pca::defects::DEFAULT_REPAIR_ROUNDS,
    );
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(&set.shapes[0]));
    let mut shapes = set.shapes.into_iter();
    let (a, b) = (
        shapes.next().expect("two shapes"),
        shapes.next().expect("two shapes"),
    );
    (energy, a, b)
}

/// The `Exp2` solvers compared: the default (the accelerated preconditioner
/// iteration, then Newton with GMRES), Newton with GMRES alone, and Newton
/// with the sparse LU alone.
fn exp2_solvers() -> [(&'static str, Exp2Options); 3] {
    [
        (
            "default: accelerated, then Newton-GMRES",
            Exp2Options::default(),
        ),
        (
            "Newton-GMRES",
            Exp2Options {
                anderson_depth: 0,
                ..Default::default()
            },
        ),
        (
            "LU",
            Exp2Options {
                gmres_iterations: 0,
                ..Default::default()
            },
        ),
    ]
}

criterion_group!(benches, bench);
criterion_main!(benches);
