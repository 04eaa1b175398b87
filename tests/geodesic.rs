//! Geodesic calculus (issue 4): discrete geodesics, Exp2 / EXP shooting and
//! LOG on closed bent tubes (the demo family, coarse) and on real data.

mod common;

use shell_energy::{ShellEnergy, ShellParams, Topology};
use shell_pca::align::{RigidMotion, align_to, aligned_rms_distance, rms_distance};
use shell_pca::geodesic::{
    Exp2Options, Exp2Restart, Exp2Solver, Exp2Start, FinerLevelStart, Geodesic, GeodesicError,
    GeodesicObjective, GeodesicOptions, PinnedVertices, discrete_exp, discrete_geodesic,
    discrete_geodesic_from, discrete_log, shoot,
};
use shell_pca::newton::{HessianUsed, LinearSolver, Objective, RelaxationPoint};
use shell_pca::synthetic::bent_tube;

use common::norm;

/// A coarse closed tube (194 vertices) bent by `angle` towards `azimuth`.
fn tube(angle: f64, azimuth: f64) -> (Vec<f64>, Vec<[usize; 3]>) {
    bent_tube(12, 16, 4.0, 0.4, 0.6, angle, azimuth)
}

fn energy_for(x: &[f64], faces: &[[usize; 3]]) -> ShellEnergy {
    let t = Topology::new(x.len() / 3, faces).unwrap();
    ShellEnergy::new(t, ShellParams::for_shape(x))
}

fn diag(x: &[f64]) -> f64 {
    shell_energy::geometry::bounding_box_diagonal(x)
}

/// Asserts that `g` is the geodesic `reference` again: the same path
/// energy to a relative 1e-9, and each shape within `tolerance · size`
/// (`size` a length, e.g. the start's bounding-box diagonal) of its
/// counterpart up to a rigid motion. `what` names the case in failures.
fn assert_same_geodesic(g: &Geodesic, reference: &Geodesic, tolerance: f64, size: f64, what: &str) {
    assert!(
        (g.energy - reference.energy).abs() <= 1e-9 * reference.energy,
        "{what}: E = {} vs {}",
        g.energy,
        reference.energy
    );
    for (k, (p, q)) in g.path.iter().zip(&reference.path).enumerate() {
        let gap = aligned_rms_distance(p, q);
        assert!(gap < tolerance * size, "{what}: shape {k} {gap:e} apart");
    }
}

fn options(segments: usize) -> GeodesicOptions {
    GeodesicOptions {
        segments,
        ..Default::default()
    }
}

/// `|∂₂W[a, b] + ∂₁W[b, z]|`, computed independently of the solver.
fn exp2_residual(energy: &ShellEnergy, a: &[f64], b: &[f64], z: &[f64]) -> (f64, f64) {
    let (mut f, mut g) = (vec![0.0; a.len()], vec![0.0; a.len()]);
    energy.gradient_deformed(a, b, &mut f).unwrap();
    energy.gradient_reference(b, z, &mut g).unwrap();
    let r: Vec<f64> = f.iter().zip(&g).map(|(x, y)| x + y).collect();
    (norm(&r), norm(&f))
}

#[test]
fn zero_velocity_shoots_to_the_start() {
    let (y, faces) = tube(0.5, 0.3);
    let energy = energy_for(&y, &faces);
    let path = discrete_exp(
        &energy,
        &y,
        &vec![0.0; y.len()],
        4,
        &Exp2Options::default(),
        |_, _| {},
    )
    .unwrap();
    assert_eq!(path.frames.len(), 5);
    for f in &path.frames {
        assert!(rms_distance(f, &y) < 1e-9 * diag(&y));
    }
}

#[test]
fn a_small_velocity_agrees_with_the_linear_step_to_first_order() {
    let (y, faces) = tube(0.2, 0.0);
    let (z, _) = tube(0.6, 0.0);
    let energy = energy_for(&y, &faces);
    let dir: Vec<f64> = z.iter().zip(&y).map(|(a, b)| a - b).collect();
    let mut errors = Vec::new();
    for eps in [1e-2, 5e-3] {
        let v: Vec<f64> = dir.iter().map(|d| eps * d).collect();
        let path = discrete_exp(&energy, &y, &v, 4, &Exp2Options::default(), |_, _| {}).unwrap();
        let linear: Vec<f64> = y.iter().zip(&v).map(|(a, b)| a + b).collect();
        let err = aligned_rms_distance(path.end(), &linear);
        errors.push(err / rms_distance(&linear, &y));
    }
    // Relative error O(|v|): halving the velocity halves it (first order
    // agreement, the second-order term is the curvature of the geodesic).
    assert!(errors[0] < 0.05, "{errors:?}");
    assert!(errors[1] < 0.6 * errors[0], "{errors:?}");
}

#[test]
fn geodesic_beats_the_linear_blend_and_satisfies_euler_lagrange() {
    let (a, faces) = tube(0.1, 0.0);
    let (b, _) = tube(1.0, 0.8);
    let energy = energy_for(&a, &faces);
    let g = discrete_geodesic(&energy, &a, &b, &options(4), |_, _| {}).unwrap();
    assert_eq!(g.path.len(), 5);
    assert!(
        g.energy < 0.9 * g.linear_energy,
        "{} vs {}",
        g.energy,
        g.linear_energy
    );
    assert_eq!(g.levels.len(), 1, "coarse-to-fine solves K = 2 first");
    // Euler–Lagrange: the full gradient of E at the returned interior shapes.
    let end = align_to(&b, &a);
    let objective = GeodesicObjective::new(&energy, &a, &end, 4);
    let x: Vec<f64> = g.path[1..4].concat();
    let mut grad = vec![0.0; x.len()];
    objective.gradient(&x, &mut grad).unwrap();
    assert!(
        norm(&grad) <= g.report.tolerance * 1.0001,
        "{}",
        norm(&grad)
    );
    assert!(g.report.tolerance <= 1e-8 * g.report.initial_gradient_norm.max(1e-2));
    // The energy is the sum of the segments, K times.
    let s: f64 = g.segment_energies.iter().sum();
    assert!((4.0 * s - g.energy).abs() <= 1e-12 * g.energy);
}

#[test]
fn exp_of_log_returns_the_target_and_shooting_is_reversible() {
    let (y, faces) = tube(0.3, 0.2);
    let (z, _) = tube(0.9, 1.0);
    let energy = energy_for(&y, &faces);
    let (v, g) = discrete_log(&energy, &y, &z, &options(4), |_, _| {}).unwrap();
    let path = discrete_exp(&energy, &y, &v, 4, &Exp2Options::default(), |_, _| {}).unwrap();
    let d = diag(&y);
    let err = aligned_rms_distance(path.end(), &z);
    assert!(err < 1e-5 * d, "EXP(LOG(z)) off by {err:e} (diag {d})");
    // The shot frames are the geodesic's shapes.
    for (f, s) in path.frames.iter().zip(&g.path) {
        assert!(aligned_rms_distance(f, s) < 1e-5 * d);
    }
    // Backwards: from (y_3, y_2) one step returns y_1 — up to the asymmetry
    // of W (W[a, b] − W[b, a] is third order in b − a), so the error is
    // small against the step |y_2 − y_1|, not zero.
    let mut solver = Exp2Solver::new(&energy, Exp2Options::default()).unwrap();
    let (back, report) = solver.step(&path.frames[3], &path.frames[2]).unwrap();
    assert!(report.converged());
    let step = aligned_rms_distance(&path.frames[2], &path.frames[1]);
    let back_err = aligned_rms_distance(&back, &path.frames[1]);
    eprintln!("reversibility: error {back_err:e}, step {step:e}");
    assert!(back_err < 0.05 * step, "{back_err:e} vs step {step:e}");
    // The returned shape satisfies the equation (checked independently).
    let (r, force) = exp2_residual(&energy, &path.frames[3], &path.frames[2], &back);
    assert!(r <= 1e-6 * force, "{r:e} vs force {force:e}");
}

#[test]
fn geodesics_are_invariant_under_rigid_motions_of_the_ends() {
    let (a, faces) = tube(0.2, 0.0);
    let (b, _) = tube(0.8, 0.5);
    let energy = energy_for(&a, &faces);
    let g = discrete_geodesic(&energy, &a, &b, &options(4), |_, _| {}).unwrap();
    let motion = RigidMotion {
        rotation: nalgebra::Rotation3::from_euler_angles(0.4, -1.1, 2.0),
        translation: nalgebra::Vector3::new(3.0, -1.0, 0.5),
    };
    let moved = discrete_geodesic(&energy, &motion.apply(&a), &b, &options(4), |_, _| {}).unwrap();
    let d = diag(&a);
    assert!((g.energy - moved.energy).abs() < 1e-8 * g.energy);
    for (p, q) in g.path.iter().zip(&moved.path) {
        assert!(aligned_rms_distance(q, p) < 1e-6 * d);
    }
}

#[test]
fn a_failed_shooting_step_is_an_error_never_a_wrong_shape() {
    // A violent step: the tube flips its bend by 2.8 rad in one step.
    let (a, faces) = tube(1.4, 0.0);
    let (b, _) = tube(-1.4, 0.0);
    let energy = energy_for(&a, &faces);
    let strict = Exp2Options {
        max_iterations: 5,
        ..Default::default()
    };
    match shoot(&energy, &a, &b, 2, &strict, |_, _| {}) {
        Ok(path) => {
            for (k, w) in path.frames.windows(3).enumerate() {
                let (r, force) = exp2_residual(&energy, &w[0], &w[1], &w[2]);
                assert!(
                    r <= path.steps[k].tolerance * 1.001
                        && path.steps[k].tolerance <= 1e-8 * force.max(1e-2)
                );
            }
        }
        Err(GeodesicError::Exp2NotConverged {
            step,
            report,
            frames,
        }) => {
            assert!(report.residual > report.tolerance);
            assert_eq!(frames.len(), step + 1);
            let msg = GeodesicError::Exp2NotConverged {
                step,
                report,
                frames,
            }
            .to_string();
            assert!(msg.contains("residual"), "{msg}");
        }
        Err(e) => panic!("unexpected error {e}"),
    }
}

#[test]
fn backward_shooting_error_shrinks_faster_than_the_step() {
    // Shooting back is exact only for a symmetric energy; for W the defect
    // is of higher order in the step, so halving the step (K = 4 → 8) must
    // cut it by more than half.
    let (y, faces) = tube(0.3, 0.2);
    let (z, _) = tube(0.9, 1.0);
    let energy = energy_for(&y, &faces);
    let mut errors = Vec::new();
    for k in [4, 8] {
        let g = discrete_geodesic(&energy, &y, &z, &options(k), |_, _| {}).unwrap();
        let mut solver = Exp2Solver::new(&energy, Exp2Options::default()).unwrap();
        let (back, _) = solver.step(&g.path[2], &g.path[1]).unwrap();
        errors.push(aligned_rms_distance(&back, &g.path[0]));
    }
    eprintln!("backward errors K=4, K=8: {errors:?}");
    assert!(errors[1] < 0.35 * errors[0], "{errors:?}");
}

#[test]
fn issue4_geodesic_stops_at_the_gradient_round_off_floor() {
    // Demo tubes 0 → 1 with K = 4: the gradient's round-off floor
    // (1.27e-8) lies just above the relative tolerance (8.8e-9); the solve
    // used to take 95 round-off steps and report MaxIterations.
    // The bending weight of the default rule when it was found,
    // (1e-3/3)·diag² (the default is thinner since session 5).
    let (shapes, faces, _) = shell_pca::synthetic::demo_tubes(4);
    let t = Topology::new(shapes[0].len() / 3, &faces).unwrap();
    let d = diag(&shapes[0]);
    let energy = ShellEnergy::new(t, ShellParams::with_bending_weight(1e-3 / 3.0 * d * d));
    let g = discrete_geodesic(&energy, &shapes[0], &shapes[1], &options(4), |_, _| {}).unwrap();
    assert!(
        g.report.converged_to_round_off(),
        "{:?}",
        g.report.termination
    );
    assert!(
        g.report.iterations < 20,
        "{} iterations",
        g.report.iterations
    );
    assert!(g.report.final_gradient_norm <= 1e3 * g.report.tolerance);
}

/// `EXP^K_y(LOG^K_y(z)) ≈ z` on a real pair, tolerance relative to the
/// shape's bounding-box diagonal; prints the solve's statistics.
/// What [`exp_log_on_real_pair`] does to the pair before the geodesic.
enum Defects {
    /// The shapes as loaded.
    AsLoaded,
    /// Repaired as `--defects repair` does.
    Repaired,
}

fn exp_log_on_real_pair(dir: &str, a: &str, b: &str, segments: usize, defects: Defects) {
    let Some(mut set) = mesh_pair(&format!("exp_log_on_real_pair({dir})"), dir, a, b) else {
        return;
    };
    if let Defects::Repaired = defects {
        let options = shell_pca::defects::DefectOptions {
            rings: shell_pca::defects::RepairRings::WidenWhenStuck,
            ..Default::default()
        };
        shell_pca::defects::repair_defects(
            &set.topology,
            &mut set.shapes,
            &options,
            shell_pca::defects::DEFAULT_REPAIR_ROUNDS,
        );
    }
    let (y, z) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(y));
    let t = std::time::Instant::now();
    let (v, g) = discrete_log(&energy, y, z, &options(segments), |_, _| {}).unwrap();
    let path = discrete_exp(&energy, y, &v, segments, &Exp2Options::default(), |_, _| {}).unwrap();
    let err = aligned_rms_distance(path.end(), z) / diag(z);
    eprintln!(
        "{dir} {a} -> {b}, K = {segments}: geodesic {} iterations (levels {:?}), E = {:.6} (linear {:.6}), EXP(LOG) rms error / diag = {err:.2e}, Exp2 iterations {:?}, {:.1} s",
        g.report.iterations,
        g.levels
            .iter()
            .map(|(k, r)| (*k, r.iterations))
            .collect::<Vec<_>>(),
        g.energy,
        g.linear_energy,
        path.steps.iter().map(|r| r.iterations).collect::<Vec<_>>(),
        t.elapsed().as_secs_f64()
    );
    assert!(g.energy < g.linear_energy);
    assert!(err < 1e-5, "EXP(LOG(z)) off by {err:e} of the diagonal");
}

#[test]
fn exp_of_log_on_the_finger_pair() {
    exp_log_on_real_pair(
        "goast-finger",
        "finger0.ply",
        "finger1.ply",
        4,
        Defects::AsLoaded,
    );
}

#[test]
fn exp_of_log_on_a_cactus_pair() {
    exp_log_on_real_pair(
        "goast-cactus",
        "cactus0.ply",
        "cactus1.ply",
        4,
        Defects::AsLoaded,
    );
}

/// Issue 4's third real pair: two poses of one FAUST subject, repaired.
/// Shooting the geodesic's first segment takes Exp2 steps of a quarter of
/// the way between two poses (the first with the load continuation).
#[test]
fn exp_of_log_on_a_faust_pair() {
    exp_log_on_real_pair(
        "faust-registrations-subset",
        "tr_reg_000.ply",
        "tr_reg_003.ply",
        4,
        Defects::Repaired,
    );
}

#[test]
fn gmres_and_sparse_lu_give_the_same_exp2_step() {
    let (a, faces) = tube(0.3, 0.2);
    let (b, _) = tube(0.45, 0.3);
    let energy = energy_for(&a, &faces);
    let lu_only = Exp2Options {
        gmres_iterations: 0,
        ..Default::default()
    };
    let mut with_gmres = Exp2Solver::new(&energy, Exp2Options::default()).unwrap();
    let mut with_lu = Exp2Solver::new(&energy, lu_only).unwrap();
    let (z1, r1) = with_gmres.step(&a, &b).unwrap();
    let (z2, r2) = with_lu.step(&a, &b).unwrap();
    assert!(r1.converged() && r2.converged());
    assert!(aligned_rms_distance(&z1, &z2) < 1e-8 * diag(&a));
    assert!(r2.chord_steps > 0 || r2.iterations <= 3, "{r2:?}");
}

/// The Anderson-accelerated preconditioner iteration must reach the same
/// `Exp2` solution as Newton alone, on a step it can take (a tenth of
/// `finger0 → finger1`, where it needs no Newton step at all) and on one it
/// cannot take alone (a tube bent further: it hands over to Newton).
#[test]
fn issue_4_accelerated_exp2_step_matches_the_newton_step() {
    let newton_only = Exp2Options {
        anderson_depth: 0,
        ..Default::default()
    };
    let check = |energy: &ShellEnergy, a: &[f64], b: &[f64], expect_newton: bool| {
        let (z1, r1) = Exp2Solver::new(energy, Exp2Options::default())
            .unwrap()
            .step(a, b)
            .unwrap();
        let (z2, r2) = Exp2Solver::new(energy, newton_only)
            .unwrap()
            .step(a, b)
            .unwrap();
        assert_eq!(r2.accelerated_steps, 0);
        assert!(r1.accelerated_steps > 0, "{r1:?}");
        assert_eq!(r1.newton_iterations() > 0, expect_newton, "{r1:?}");
        // Both solve F = 0 to the tolerance, checked independently …
        for z in [&z1, &z2] {
            let (res, force) = exp2_residual(energy, a, b, z);
            assert!(res <= 1e-8 * force * 1.01, "{res:e} vs force {force:e}");
        }
        // … and are the same shape (F's Jacobian is well conditioned here).
        let d = aligned_rms_distance(&z1, &z2) / diag(a);
        assert!(
            d < 1e-7,
            "accelerated and Newton Exp2 differ by {d:e} of the diagonal"
        );
    };
    let (a, faces) = tube(0.3, 0.2);
    let (b, _) = tube(1.2, 0.5);
    check(&energy_for(&a, &faces), &a, &b, true);

    let Some(set) = finger_pair("issue_4_accelerated_exp2_step_matches_the_newton_step") else {
        return;
    };
    let y0 = &set.shapes[0];
    let y1 = align_to(&set.shapes[1], y0);
    let near: Vec<f64> = y0.iter().zip(&y1).map(|(p, q)| p + 0.1 * (q - p)).collect();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(y0));
    check(&energy, y0, &near, false);
}

/// Issue 4 (`Exp2` robust on large steps; the reference implementation's
/// second step of finger0 → finger1 stalls): the first step, bending the
/// finger on by about as much again, did not converge from the linear
/// extrapolation nor by the load continuation; restarted from the repeated
/// face motions it does, and the frame it returns solves `F = 0`
/// (checked independently) and keeps the finger's area to 5 %.
#[test]
fn issue_4_finger_shooting_step_converges_from_the_repeated_face_motions() {
    let Some(set) =
        finger_pair("issue_4_finger_shooting_step_converges_from_the_repeated_face_motions")
    else {
        return;
    };
    let (y0, y1) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(y0));
    let (z, report) = Exp2Solver::new(&energy, Exp2Options::default())
        .unwrap()
        .step(y0, y1)
        .unwrap();
    assert_eq!(report.start, Exp2Start::RepeatedFaceMotions, "{report:?}");
    let (res, force) = exp2_residual(&energy, &align_to(y0, y1), y1, &z);
    assert!(res <= 1e-8 * force * 1.01, "{res:e} vs force {force:e}");
    // A bend, not a stretch: the surface area stays within 5 % of y1's.
    let area = |x: &[f64]| {
        shell_energy::geometry::face_areas(energy.topology(), x)
            .iter()
            .sum::<f64>()
    };
    let ratio = area(&z) / area(y1);
    assert!((ratio - 1.0).abs() < 0.05, "area ratio {ratio}");
    // Three faces on the inside of the bend are crushed (to 0.08–4 % of
    // their area in the two given shapes): `shoot` warns about such frames.
    let crushed = shell_pca::defects::defects_relative_to(
        energy.topology(),
        &[y0.as_slice(), y1.as_slice()],
        &z,
        &Default::default(),
    );
    assert!((1..=5).contains(&crushed.len()), "{crushed:?}");

    // Without the restart the step fails, and says so with its residual.
    let continuation_only = Exp2Options {
        restart: Exp2Restart::Never,
        ..Default::default()
    };
    match Exp2Solver::new(&energy, continuation_only)
        .unwrap()
        .step(y0, y1)
    {
        Err(GeodesicError::Exp2NotConverged { report, .. }) => {
            assert_eq!(report.start, Exp2Start::Continuation);
            assert!(report.residual > report.tolerance, "{report:?}");
        }
        other => panic!("the continuation alone converged: {:?}", other.map(|r| r.1)),
    }
}

/// Single-level and multiresolution geodesics between `a` and `b`; asserts
/// the same path energy (relative `tol`) and the fine Euler–Lagrange
/// equation, returns (single, multires).
fn compare_multires_geodesic(
    energy: &ShellEnergy,
    a: &[f64],
    b: &[f64],
    segments: usize,
    multires: shell_pca::multires::MultiresOptions,
    tol: f64,
) -> (shell_pca::geodesic::Geodesic, shell_pca::geodesic::Geodesic) {
    let single = discrete_geodesic(energy, a, b, &options(segments), |_, _| {}).unwrap();
    let opts = GeodesicOptions {
        multires: Some(multires),
        ..options(segments)
    };
    let multi = discrete_geodesic(energy, a, b, &opts, |_, _| {}).unwrap();
    assert_eq!(multi.mesh_levels.len(), multires.levels - 1);
    assert!(multi.mesh_levels[0].vertices < a.len() / 3 / 2);
    assert_eq!(multi.path.len(), segments + 1);
    assert!(
        (multi.energy - single.energy).abs() <= tol * single.energy,
        "multires E = {} vs single-level {}",
        multi.energy,
        single.energy
    );
    // The fine interior shapes solve the fine Euler–Lagrange equation.
    let end = align_to(b, a);
    let objective = GeodesicObjective::new(energy, a, &end, segments);
    let x: Vec<f64> = multi.path[1..segments].concat();
    let mut grad = vec![0.0; x.len()];
    objective.gradient(&x, &mut grad).unwrap();
    assert!(
        norm(&grad) <= multi.report.tolerance * 1.0001,
        "{}",
        norm(&grad)
    );
    // Paths agree shape by shape, not only in energy.
    for (s, m) in single.path.iter().zip(&multi.path) {
        let d = aligned_rms_distance(s, m) / diag(s);
        assert!(d < 1e-4, "frames differ by {d:e} of the diagonal");
    }
    (single, multi)
}

#[test]
fn issue8_multiresolution_geodesic_reaches_the_single_level_path() {
    let (a, faces) = bent_tube(24, 16, 4.0, 0.4, 0.6, 0.1, 0.0);
    let (b, _) = bent_tube(24, 16, 4.0, 0.4, 0.6, 1.2, 0.8);
    let energy = energy_for(&a, &faces);
    let multires = shell_pca::multires::MultiresOptions {
        coarsest_fraction: 0.25,
        ..shell_pca::multires::MultiresOptions::with_levels(2)
    };
    let (_, multi) = compare_multires_geodesic(&energy, &a, &b, 4, multires, 1e-9);
    // The prolongated start is no worse than the fine level's midpoints
    // (the single level started that cheap way): no higher in path energy
    // or gradient norm (0.3112 / 0.630 against 0.3398 / 0.776). Until the
    // odd–even reduced CG this compared fine Newton iterations (4 each
    // since the joint stand-in); with it the prolongated start takes 6 to
    // the midpoints' 4, its exact steps' systems met at the forcing
    // tolerance by one CG iteration each and converging linearly, a
    // property of the solve, not of the start.
    let midpoints = GeodesicOptions {
        init: shell_pca::geodesic::GeodesicInit::LinearMidpoints,
        ..options(4)
    };
    let single = discrete_geodesic(&energy, &a, &b, &midpoints, |_, _| {}).unwrap();
    assert!(
        multi.report.initial_value <= single.report.initial_value
            && multi.report.initial_gradient_norm <= single.report.initial_gradient_norm,
        "fine starts: E {} / |grad E| {} vs {} / {}",
        multi.report.initial_value,
        multi.report.initial_gradient_norm,
        single.report.initial_value,
        single.report.initial_gradient_norm
    );
    assert!(
        multi.report.iterations <= single.report.iterations + 2,
        "fine iterations {} vs {}",
        multi.report.iterations,
        single.report.iterations
    );
}

#[test]
fn issue8_multiresolution_geodesic_on_a_cactus_pair() {
    let Some(set) = mesh_pair(
        "issue8_multiresolution_geodesic_on_a_cactus_pair",
        "goast-cactus",
        "cactus0.ply",
        "cactus1.ply",
    ) else {
        return;
    };
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(&set.shapes[0]));
    let t = std::time::Instant::now();
    let (single, multi) = compare_multires_geodesic(
        &energy,
        &set.shapes[0],
        &set.shapes[1],
        4,
        shell_pca::multires::MultiresOptions::with_levels(2),
        1e-8,
    );
    eprintln!(
        "cactus0 -> cactus1, K = 4: single level E = {:.10} ({} fine iterations), two levels E = {:.10} ({} coarse on {} vertices, {} fine), {:.1} s for both",
        single.energy,
        single.report.iterations,
        multi.energy,
        multi.mesh_levels[0].report.iterations,
        multi.mesh_levels[0].vertices,
        multi.report.iterations,
        t.elapsed().as_secs_f64()
    );
}

/// Issue 4: a geodesic between two poses of one FAUST subject
/// (`tr_reg_000 → tr_reg_003`, repaired as `--defects repair` does, the
/// default thin-shell γ). From the linear blend the `K = 2` level never
/// converged: the blend crumples the hands into folded triangles, and the
/// earlier convex stand-in (the deformed Hessian standing in for `∂₁²W`)
/// crawled (|∇E| 0.5 after 200 iterations). Started from the elastic
/// average, with the joint stand-in, it converges to the full-gradient
/// tolerance, far below the blend's energy.
#[test]
fn issue_4_faust_geodesic_from_the_elastic_average_converges() {
    let Some(root) = common::data_dir("issue_4_faust_geodesic_from_the_elastic_average_converges")
    else {
        return;
    };
    let dir = root.join("faust-registrations-subset");
    let set = common::load_repaired(&[dir.join("tr_reg_000.ply"), dir.join("tr_reg_003.ply")]);
    let (a, b) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let t = std::time::Instant::now();
    let g = discrete_geodesic(&energy, a, b, &options(2), |_, _| {}).unwrap();
    eprintln!(
        "faust 000 -> 003, K = 2: start average {} iterations, geodesic {} iterations ({} projected), E = {:.6} (linear blend {:.4}), {:.1} s",
        g.averages.iter().map(|r| r.iterations).sum::<usize>(),
        g.report.iterations,
        g.report.projected_iterations,
        g.energy,
        g.linear_energy,
        t.elapsed().as_secs_f64()
    );
    assert_eq!(g.averages.len(), 1);
    assert!(g.energy < 0.05 * g.linear_energy);
    let end = align_to(b, a);
    let objective = GeodesicObjective::new(&energy, a, &end, 2);
    let mut grad = vec![0.0; a.len()];
    objective.gradient(&g.path[1], &mut grad).unwrap();
    assert!(
        norm(&grad) <= g.report.tolerance * 1.0001,
        "{}",
        norm(&grad)
    );
}

/// The meshes `a` and `b` of the shared data set `dir`, loaded as they
/// come, or `None` (with `test` named as skipped) without the shared data.
fn mesh_pair(test: &str, dir: &str, a: &str, b: &str) -> Option<shell_pca::io::MeshSet> {
    let dir = common::data_dir(test)?.join(dir);
    let files = [dir.join(a), dir.join(b)];
    Some(shell_pca::io::load_mesh_set(&files, &Default::default()).unwrap())
}

/// `goast-finger`'s finger0 and finger1 (see [`mesh_pair`]).
fn finger_pair(test: &str) -> Option<shell_pca::io::MeshSet> {
    mesh_pair(test, "goast-finger", "finger0.ply", "finger1.ply")
}

/// Issue 4 (speed): the elastic averages that start the interior shapes
/// are only starts, so solving them to `average_tolerance` = 1e-3 instead
/// of 1e-6 saves their last Newton iterations and leaves the geodesic the
/// same (finger0 → finger1, `K = 8`: 51 against 67 iterations of averages
/// when measured, the same path energy to 11 digits).
#[test]
fn issue_4_loosely_solved_averages_start_the_same_geodesic() {
    let Some(set) = finger_pair("issue_4_loosely_solved_averages_start_the_same_geodesic") else {
        return;
    };
    let (a, b) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let solve = |average_tolerance: f64| {
        let opts = GeodesicOptions {
            average_tolerance,
            ..options(8)
        };
        discrete_geodesic(&energy, a, b, &opts, |_, _| {}).unwrap()
    };
    let (loose, tight) = (solve(1e-3), solve(1e-6));
    assert_eq!(GeodesicOptions::default().average_tolerance, 1e-3);
    let iterations = |g: &Geodesic| g.averages.iter().map(|r| r.iterations).sum::<usize>();
    eprintln!(
        "finger K = 8: averages {} / {} iterations, E = {:.12e} / {:.12e}",
        iterations(&loose),
        iterations(&tight),
        loose.energy,
        tight.energy
    );
    assert_eq!(loose.averages.len(), 7);
    for r in &loose.averages {
        assert!(r.converged(), "{:?}", r.termination);
        assert!(r.tolerance >= 0.9999e-3 * r.initial_gradient_norm);
    }
    assert!(iterations(&loose) < iterations(&tight));
    assert_same_geodesic(&loose, &tight, 1e-6, diag(a), "loose averages");
}

/// Issue 4 (speed): the coarser levels in `K` (here `K = 2` and `4`) are
/// starts of the next level, so solving them to `coarse_level_tolerance`
/// = 1e-3 instead of the geodesic's own tolerance saves their last Newton
/// iterations and leaves the geodesic the same (finger0 → finger1,
/// `K = 8`: 5 + 4 → 3 + 3 coarse iterations when measured, the same path
/// energy to 11 digits).
#[test]
fn issue_4_loosely_solved_coarse_levels_start_the_same_geodesic() {
    let Some(set) = finger_pair("issue_4_loosely_solved_coarse_levels_start_the_same_geodesic")
    else {
        return;
    };
    let (a, b) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let base = options(8);
    let solve = |coarse_level_tolerance: f64| {
        let opts = GeodesicOptions {
            coarse_level_tolerance,
            ..base.clone()
        };
        discrete_geodesic(&energy, a, b, &opts, |_, _| {}).unwrap()
    };
    let tight_tolerance = base.newton.relative_tolerance;
    let (loose, tight) = (solve(1e-3), solve(tight_tolerance));
    assert_eq!(GeodesicOptions::default().coarse_level_tolerance, 1e-3);
    let iterations = |g: &Geodesic| {
        g.levels
            .iter()
            .map(|(_, r)| r.iterations)
            .collect::<Vec<_>>()
    };
    eprintln!(
        "finger K = 8: coarse levels {:?} / {:?} iterations, K = 8 {} / {}, E = {:.12e} / {:.12e}",
        iterations(&loose),
        iterations(&tight),
        loose.report.iterations,
        tight.report.iterations,
        loose.energy,
        tight.energy
    );
    assert_eq!(loose.levels.len(), 2);
    for ((k, r), (_, t)) in loose.levels.iter().zip(&tight.levels) {
        assert!(r.converged(), "K = {k}: {:?}", r.termination);
        assert!(
            r.tolerance >= 0.9999e-3 * r.initial_gradient_norm,
            "K = {k}"
        );
        assert!(t.tolerance < 1e-4 * t.initial_gradient_norm, "K = {k}");
    }
    let sum = |g: &Geodesic| iterations(g).iter().sum::<usize>();
    assert!(sum(&loose) < sum(&tight));
    // The last level is solved to the geodesic's own tolerance either way.
    assert!(loose.report.converged());
    let own =
        (tight_tolerance * loose.report.initial_gradient_norm).max(base.newton.absolute_tolerance);
    assert!(loose.report.tolerance <= 1.0001 * own);
    assert_same_geodesic(&loose, &tight, 1e-6, diag(a), "loose coarse levels");
}

/// Issue 4 (speed): the Newton systems of a path solved by block-Jacobi
/// CG (inexact Newton, each interior shape's own Cholesky factor as the
/// preconditioner) give the path of the exact Cholesky solves.
#[test]
fn issue_4_block_jacobi_cg_geodesic_matches_the_cholesky_path() {
    let (a, faces) = tube(0.1, 0.0);
    let (b, _) = tube(1.2, 0.8);
    let energy = energy_for(&a, &faces);
    let solve = |linear_solver| {
        let mut o = options(8);
        o.newton.linear_solver = linear_solver;
        discrete_geodesic(&energy, &a, &b, &o, |_, _| {}).unwrap()
    };
    let cg = solve(LinearSolver::BLOCK_JACOBI_CG);
    let direct = solve(LinearSolver::Cholesky);
    eprintln!(
        "tubes K = 8: CG {} Newton / {} CG iterations, E = {:.12}; Cholesky {} iterations, E = {:.12}",
        cg.report.iterations,
        cg.report.linear_iterations,
        cg.energy,
        direct.report.iterations,
        direct.energy
    );
    assert_eq!(
        GeodesicOptions::default().newton.linear_solver,
        LinearSolver::BLOCK_JACOBI_CG
    );
    assert!(cg.report.linear_iterations > cg.report.iterations);
    assert_eq!(direct.report.linear_iterations, 0);
    assert!(
        (cg.energy - direct.energy).abs() <= 1e-9 * direct.energy,
        "{} vs {}",
        cg.energy,
        direct.energy
    );
    for (k, (x, y)) in cg.path.iter().zip(&direct.path).enumerate() {
        let d = aligned_rms_distance(x, y) / diag(y);
        assert!(d < 1e-6, "shape {k}: {d:e} of the diagonal apart");
    }
}

/// Umbrella smoothing next to FAUST's slivers creases flat hinges: repairing
/// the fold on edge 15573 of `tr_reg_000` turned the hinges on edges 12819
/// and 16517 from 2.7° and −7.5° to 115° and 124°, of the opposite sign to
/// `tr_reg_003`'s, and the geodesic between the two had to turn them through
/// the flat fold. With `RepairCreases::Smoothed` the repair smooths its own
/// creases too, every crease it leaves is reported, and the geodesic's path
/// energy drops (measured at `K = 2`: 0.1305 against 0.1552; at `K = 8`
/// 0.1291 against 0.1942, with even segment energies).
#[test]
fn issue_4_repair_that_smooths_its_own_creases_gives_a_lower_faust_geodesic() {
    use shell_energy::geometry::hinge_dihedral_angles;
    use shell_pca::defects::{DEFAULT_REPAIR_ROUNDS, DefectOptions, RepairCreases, repair_defects};
    let Some(set) = mesh_pair(
        "issue_4_repair_that_smooths_its_own_creases",
        "faust-registrations-subset",
        "tr_reg_000.ply",
        "tr_reg_003.ply",
    ) else {
        return;
    };
    let t = &set.topology;
    let hinge_of = |edge: u32| t.hinges().iter().position(|h| h.edge == edge).unwrap();
    let (h12819, h16517) = (hinge_of(12819), hinge_of(16517));
    let half_pi = std::f64::consts::FRAC_PI_2;
    let mut energies = Vec::new();
    for creases in [RepairCreases::Ignored, RepairCreases::Smoothed] {
        let mut shapes = set.shapes.clone();
        let defects = DefectOptions {
            creases,
            ..Default::default()
        };
        let report = repair_defects(t, &mut shapes, &defects, DEFAULT_REPAIR_ROUNDS);
        let angles = hinge_dihedral_angles(t, &shapes[0]);
        let creased = angles[h12819].abs() > half_pi && angles[h16517].abs() > half_pi;
        assert_eq!(creased, creases == RepairCreases::Ignored, "{creases:?}");
        if creases == RepairCreases::Smoothed {
            // Every hinge the repair left beyond a right angle, that the input
            // had within one, is among the reported defects.
            for (s, shape) in shapes.iter().enumerate() {
                let input = hinge_dihedral_angles(t, &set.shapes[s]);
                for (k, a) in hinge_dihedral_angles(t, shape).into_iter().enumerate() {
                    if a.abs() > half_pi && input[k].abs() <= half_pi {
                        assert!(
                            report.remaining.iter().any(|d| d.shape() == s
                                && matches!(
                                    d,
                                    shell_pca::defects::Defect::CreasedByRepair { hinge, .. }
                                        | shell_pca::defects::Defect::FoldedHinge { hinge, .. }
                                        if *hinge == k
                                )),
                            "shape {s}, hinge {k} creased to {a} and not reported"
                        );
                    }
                }
            }
        }
        let energy = ShellEnergy::new(t.clone(), ShellParams::for_shape(&shapes[0]));
        let g = discrete_geodesic(&energy, &shapes[0], &shapes[1], &options(2), |_, _| {}).unwrap();
        energies.push(g.energy);
    }
    eprintln!(
        "K = 2 path energies: creases ignored {:.6}, smoothed {:.6}",
        energies[0], energies[1]
    );
    assert!(energies[1] < 0.9 * energies[0], "{energies:?}");
}

/// `y = A x` for a CSC matrix.
fn csc_matvec(a: &faer::sparse::SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let (sym, val) = a.parts();
    let mut y = vec![0.0; a.nrows()];
    for c in 0..a.ncols() {
        for k in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
            y[sym.row_idx()[k]] += val[k] * x[c];
        }
    }
    y
}

/// The interior shapes of a `segments`-segment path from `a` to `b`: the
/// linear blend, every coordinate wobbled by a seeded random `±1 %` of
/// `size`.
fn wobbled_interior(
    a: &[f64],
    b: &[f64],
    segments: usize,
    size: f64,
    rng: &mut impl rand::Rng,
) -> Vec<f64> {
    (1..segments)
        .flat_map(|k| {
            let t = k as f64 / segments as f64;
            a.iter()
                .zip(b)
                .map(|(p, q)| p + t * (q - p))
                .collect::<Vec<_>>()
        })
        .map(|v| v + 0.01 * size * rng.random_range(-1.0..1.0))
        .collect()
}

/// The path's convex stand-in, assembled block column by block column in
/// parallel, against the sum of its segments' joint stand-ins applied one
/// by one (`K Σ_s` of the segment's `[R M; Mᵀ D]` on `(v_{s−1}, v_s)`, the
/// ends' parts dropped), for K = 2, 3, 4, 5 on a closed tube, starting from
/// stale values.
#[test]
fn path_stand_in_is_the_sum_of_its_segments_joint_stand_ins() {
    use rand::{Rng, SeedableRng};
    let (a, faces) = tube(0.2, 0.0);
    let (b, _) = tube(1.4, 0.6);
    let energy = energy_for(&a, &faces);
    let d = a.len();
    let size = diag(&a);
    let mut rng = rand::rngs::StdRng::seed_from_u64(22);
    // `Mᵀ x` for a CSC matrix `M`.
    let transposed_matvec = |m: &faer::sparse::SparseColMat<usize, f64>, x: &[f64]| {
        let (sym, val) = m.parts();
        (0..m.ncols())
            .map(|c| {
                (sym.col_ptr()[c]..sym.col_ptr()[c + 1])
                    .map(|k| val[k] * x[sym.row_idx()[k]])
                    .sum::<f64>()
            })
            .collect::<Vec<f64>>()
    };
    for segments in 2..=5 {
        let objective = GeodesicObjective::new(&energy, &a, &b, segments);
        let x = wobbled_interior(&a, &b, segments, size, &mut rng);
        let v: Vec<f64> = (0..x.len()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let pattern = objective.hessian_pattern();
        let mut h = faer::sparse::SparseColMat::new(
            pattern.clone(),
            vec![f64::NAN; pattern.row_idx().len()],
        );
        // Both assemblies at another point first: the objective keeps the
        // blocks' value arrays between assemblies, and stale values must
        // not leak into the next one.
        let elsewhere = wobbled_interior(&a, &b, segments, size, &mut rng);
        objective.hessian(&elsewhere, &mut h).unwrap();
        assert!(objective.convex_hessian(&elsewhere, &mut h).unwrap());
        assert!(objective.convex_hessian(&x, &mut h).unwrap());
        let hv = csc_matvec(&h, &v);
        let shape = |k: usize| -> &[f64] {
            match k {
                0 => &a,
                k if k == segments => &b,
                k => &x[(k - 1) * d..k * d],
            }
        };
        let mut expected = vec![0.0; x.len()];
        let mut joint = energy.joint_hessian_zeros();
        for s in 1..=segments {
            energy
                .hessian_joint_projected(shape(s - 1), shape(s), &mut joint)
                .unwrap();
            let zero = vec![0.0; d];
            let vr = if s >= 2 {
                &v[(s - 2) * d..(s - 1) * d]
            } else {
                &zero[..]
            };
            let vd = if s < segments {
                &v[(s - 1) * d..s * d]
            } else {
                &zero[..]
            };
            let k = segments as f64;
            if s >= 2 {
                let rows = csc_matvec(&joint.reference, vr)
                    .into_iter()
                    .zip(csc_matvec(&joint.mixed, vd));
                for (e, (r, m)) in expected[(s - 2) * d..(s - 1) * d].iter_mut().zip(rows) {
                    *e += k * (r + m);
                }
            }
            if s < segments {
                let rows = transposed_matvec(&joint.mixed, vr)
                    .into_iter()
                    .zip(csc_matvec(&joint.deformed, vd));
                for (e, (m, r)) in expected[(s - 1) * d..s * d].iter_mut().zip(rows) {
                    *e += k * (m + r);
                }
            }
        }
        let diff: Vec<f64> = hv.iter().zip(&expected).map(|(p, q)| p - q).collect();
        let err = norm(&diff) / norm(&expected);
        assert!(err < 1e-12, "K = {segments}: relative error {err:e}");
    }
}

/// The assembled block-tridiagonal path Hessian (reference, deformed and
/// mixed blocks of every segment) against central differences of the
/// path gradient along seeded random directions, for K = 2, 3, 4 (K = 2
/// has no interior segment) on a closed tube and an open, curved sheet,
/// every interior shape a different deformation.
#[test]
fn path_hessian_matches_finite_differences_of_the_path_gradient() {
    use rand::{Rng, SeedableRng};
    let (tube_a, tube_faces) = tube(0.2, 0.0);
    let (tube_b, _) = tube(0.9, 0.6);
    let (sheet, sheet_faces) = shell_pca::synthetic::grid(6, 5, 1.0, 0.8);
    let curl = |x: &[f64], s: f64| -> Vec<f64> {
        x.chunks(3)
            .flat_map(|p| [p[0], p[1], s * (p[0] * p[0] - 0.5 * p[1] * p[1])])
            .collect()
    };
    let cases = [
        ("closed tube", tube_a, tube_b, tube_faces),
        (
            "open sheet",
            curl(&sheet, 0.1),
            curl(&sheet, 0.9),
            sheet_faces,
        ),
    ];
    for (name, a, b, faces) in &cases {
        let energy = energy_for(a, faces);
        let size = diag(a);
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for segments in 2..=4 {
            let objective = GeodesicObjective::new(&energy, a, b, segments);
            let x = wobbled_interior(a, b, segments, size, &mut rng);
            let v: Vec<f64> = (0..x.len()).map(|_| rng.random_range(-1.0..1.0)).collect();
            let pattern = objective.hessian_pattern();
            // Stale values: the assembly overwrites every entry (and the
            // blocks' value arrays, kept from an assembly elsewhere).
            let mut h = faer::sparse::SparseColMat::new(
                pattern.clone(),
                vec![f64::NAN; pattern.row_idx().len()],
            );
            let elsewhere = wobbled_interior(a, b, segments, size, &mut rng);
            objective.convex_hessian(&elsewhere, &mut h).unwrap();
            objective.hessian(&x, &mut h).unwrap();
            let hv = csc_matvec(&h, &v);
            let gradient_at = |t: f64| {
                let y: Vec<f64> = x.iter().zip(&v).map(|(p, d)| p + t * d).collect();
                let mut g = vec![0.0; y.len()];
                objective.gradient(&y, &mut g).unwrap();
                g
            };
            let err = [1e-3, 3e-4, 1e-4, 3e-5]
                .iter()
                .map(|&s| {
                    let step = s * size;
                    let (p, m) = (gradient_at(step), gradient_at(-step));
                    let diff: Vec<f64> = p
                        .iter()
                        .zip(&m)
                        .zip(&hv)
                        .map(|((p, m), e)| (p - m) / (2.0 * step) - e)
                        .collect();
                    norm(&diff) / norm(&hv)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(err < 1e-5, "{name}, K = {segments}: relative error {err:e}");
        }
    }
}

/// Averages of consecutive shapes started from their midpoint: the same
/// geodesic as from the neighbour, with fewer Newton iterations in the
/// inserted averages (the coarsest level's averages, of the two ends, start
/// the same way in both).
#[test]
fn issue_4_averages_started_from_midpoints_reach_the_same_geodesic_sooner() {
    let (a, faces) = tube(0.1, 0.0);
    let (b, _) = tube(1.4, 0.9);
    let energy = energy_for(&a, &faces);
    let solve = |init| {
        let opts = GeodesicOptions { init, ..options(8) };
        discrete_geodesic(&energy, &a, &b, &opts, |_, _| {}).unwrap()
    };
    let neighbour = solve(shell_pca::geodesic::GeodesicInit::ElasticAverages);
    let midpoint = solve(shell_pca::geodesic::GeodesicInit::ElasticAveragesFromMidpoints);
    assert_same_geodesic(&midpoint, &neighbour, 1e-5, diag(&a), "midpoint starts");
    // K = 2 (1 average of the ends), then 2 and 4 inserted ones.
    assert_eq!(neighbour.averages.len(), 7);
    assert_eq!(midpoint.averages.len(), 7);
    assert_eq!(
        neighbour.averages[0].iterations,
        midpoint.averages[0].iterations
    );
    let inserted = |g: &Geodesic| g.averages[1..].iter().map(|r| r.iterations).sum::<usize>();
    eprintln!(
        "inserted averages: {} Newton iterations from the neighbour, {} from the midpoint",
        inserted(&neighbour),
        inserted(&midpoint)
    );
    assert!(inserted(&midpoint) < inserted(&neighbour));
}

/// Issue 4: the repaired FAUST pair `tr_reg_000 → tr_reg_003` has a sliver
/// (face 1558, a tenth of its neighbours' area or less) whose two short-edge
/// vertices carry most of `|∇E|²` after nearly every Newton step. Relaxing
/// them by a local solve, at every trial point of the line search (the
/// default) or after each accepted step (`LocalRelaxation::STIFF_VERTICES`),
/// reaches the same `K = 2` geodesic in fewer Newton iterations, its start
/// average included (measured: path 16 → 11 iterations either way).
#[test]
fn issue_4_relaxing_stiff_vertices_reaches_the_same_faust_geodesic_in_fewer_iterations() {
    use shell_pca::newton::LocalRelaxation;
    let Some(root) = common::data_dir("issue_4_relaxing_stiff_vertices") else {
        return;
    };
    let dir = root.join("faust-registrations-subset");
    let set = common::load_repaired(&[dir.join("tr_reg_000.ply"), dir.join("tr_reg_003.ply")]);
    let (a, b) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let relaxed = options(2);
    assert_eq!(
        relaxed.newton.local_relaxation,
        LocalRelaxation {
            at: RelaxationPoint::EveryTrialPoint,
            ..LocalRelaxation::STIFF_VERTICES
        }
    );
    let mut plain = options(2);
    plain.newton.local_relaxation = LocalRelaxation::NEVER;
    let mut after_steps = options(2);
    after_steps.newton.local_relaxation = LocalRelaxation::STIFF_VERTICES;
    let solve = |o: &GeodesicOptions| discrete_geodesic(&energy, a, b, o, |_, _| {}).unwrap();
    let (g, g0, g1) = (solve(&relaxed), solve(&plain), solve(&after_steps));
    let total =
        |g: &Geodesic| g.report.iterations + g.averages.iter().map(|r| r.iterations).sum::<usize>();
    eprintln!(
        "faust 000 -> 003, K = 2: trial points relaxed {} path + {} average iterations ({} relaxations), E = {:.12}; plain {} + {}, E = {:.12}; accepted steps relaxed {} + {} ({} relaxations), E = {:.12}",
        g.report.iterations,
        total(&g) - g.report.iterations,
        g.report.relaxations,
        g.energy,
        g0.report.iterations,
        total(&g0) - g0.report.iterations,
        g0.energy,
        g1.report.iterations,
        total(&g1) - g1.report.iterations,
        g1.report.relaxations,
        g1.energy
    );
    assert!(g.report.converged() && g0.report.converged() && g1.report.converged());
    assert_eq!(g0.report.relaxations, 0);
    for relaxed in [&g, &g1] {
        assert!(relaxed.report.relaxations > 0);
        assert!((relaxed.energy - g0.energy).abs() <= 1e-9 * g0.energy);
        assert!(relaxed.report.iterations < g0.report.iterations);
        assert!(total(relaxed) < total(&g0));
    }
    // Both satisfy the Euler–Lagrange equation to the tolerance.
    let end = align_to(b, a);
    let objective = GeodesicObjective::new(&energy, a, &end, 2);
    let mut grad = vec![0.0; a.len()];
    objective.gradient(&g.path[1], &mut grad).unwrap();
    assert!(norm(&grad) <= g.report.tolerance * 1.0001);
}

#[test]
fn a_pinned_fraction_outside_the_unit_interval_is_an_error() {
    let (a, faces) = tube(0.0, 0.0);
    let (b, _) = tube(0.6, 0.0);
    let energy = energy_for(&a, &faces);
    for fraction in [0.0, -0.5, 1.5, f64::NAN] {
        let o = GeodesicOptions {
            pinned_vertices: PinnedVertices::LeastMoving { fraction },
            ..options(2)
        };
        let e = discrete_geodesic(&energy, &a, &b, &o, |_, _| {}).unwrap_err();
        assert!(matches!(e, GeodesicError::PinnedFraction(_)), "{e}");
    }
    // The whole shape (a fraction of one) is a valid pool.
    let o = GeodesicOptions {
        pinned_vertices: PinnedVertices::LeastMoving { fraction: 1.0 },
        ..options(2)
    };
    assert!(discrete_geodesic(&energy, &a, &b, &o, |_, _| {}).is_ok());
}

/// Issue 4 (speed): the pins of each interior shape spread over the
/// vertices that move least between the ends (`PinnedVertices::LeastMoving`,
/// the default) instead of over the whole body (a fingertip, a toe and a
/// hand, which move most between two poses): the same `K = 2` geodesic
/// between two FAUST subjects, inputs as they come, in fewer Newton
/// iterations (measured: 76 → 62).
#[test]
fn issue_4_pins_on_the_least_moving_vertices_reach_the_same_faust_geodesic_in_fewer_iterations() {
    let Some(set) = mesh_pair(
        "issue_4_pins_on_the_least_moving_vertices",
        "faust-registrations-subset",
        "tr_reg_024.off",
        "tr_reg_063.off",
    ) else {
        return;
    };
    let (a, b) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let least_moving = options(2);
    assert_eq!(
        least_moving.pinned_vertices,
        PinnedVertices::LeastMoving { fraction: 0.25 }
    );
    let spread = GeodesicOptions {
        pinned_vertices: PinnedVertices::Spread,
        ..options(2)
    };
    let solve = |o: &GeodesicOptions| discrete_geodesic(&energy, a, b, o, |_, _| {}).unwrap();
    let (g, g0) = (solve(&least_moving), solve(&spread));
    eprintln!(
        "faust 024 -> 063, K = 2: least-moving pins {} iterations, E = {:.12}; spread pins {}, E = {:.12}",
        g.report.iterations, g.energy, g0.report.iterations, g0.energy
    );
    assert!(g.report.converged() && g0.report.converged());
    assert!((g.energy - g0.energy).abs() <= 1e-9 * g0.energy);
    assert!(g.report.iterations < g0.report.iterations);
    // The pins change the gauge only: the midpoints agree up to a rigid
    // motion, to the solves' tolerance.
    let gap = aligned_rms_distance(&g.path[1], &g0.path[1]);
    assert!(gap <= 1e-5 * diag(a), "{gap:e}");
}

/// Issue 4 (speed): where the coarsest level's first exact Hessian is
/// indefinite, the finer levels' first iterations go straight to the
/// convex stand-in ([`FinerLevelStart::LikeCoarsestLevel`], the default);
/// the path is the one reached with the exact attempt first, and a pair
/// whose coarsest level starts with an exact step is solved as before.
#[test]
fn issue_4_finer_levels_start_on_the_stand_in_like_the_coarsest_level() {
    // The K = 8 geodesic from tube(a_angle, 0) to tube(b_angle, b_azimuth),
    // with `FinerLevelStart::AsOptions` and with `LikeCoarsestLevel`.
    let both = |a_angle, (b_angle, b_azimuth)| {
        let (a, faces) = tube(a_angle, 0.0);
        let (b, _) = tube(b_angle, b_azimuth);
        let energy = energy_for(&a, &faces);
        // Non-positive curvature ends an exact attempt here, as a failed
        // block factorisation does: with the trust region (the default) an
        // exact attempt fails only where even shifted blocks are not
        // positive definite, and the solves with and without the attempt
        // part after their first iteration.
        let solve = |finer_level_start| {
            let mut o = GeodesicOptions {
                finer_level_start,
                ..options(8)
            };
            o.newton.negative_curvature = shell_pca::newton::NegativeCurvature::ConvexStandIn;
            discrete_geodesic(&energy, &a, &b, &o, |_, _| {}).unwrap()
        };
        (
            solve(FinerLevelStart::AsOptions),
            solve(FinerLevelStart::LikeCoarsestLevel),
        )
    };
    let first = |r: &shell_pca::newton::NewtonReport| r.history[0].hessian;
    // Bent far (2.5 rad): the K = 2 level's first exact Hessian is indefinite.
    let (plain, like) = both(0.0, (2.5, 1.0));
    assert_eq!(first(&plain.levels[0].1), HessianUsed::Projected);
    assert_eq!(like.levels[0].1.history, plain.levels[0].1.history);
    let finer = |g: &Geodesic| {
        let mut r: Vec<_> = g.levels[1..].iter().map(|(_, r)| r.clone()).collect();
        r.push(g.report.clone());
        r
    };
    let mut failed_first = 0;
    for (l, p) in finer(&like).iter().zip(&finer(&plain)) {
        assert_eq!(first(l), HessianUsed::Projected);
        assert_eq!(l.skipped_exact, p.skipped_exact + 1, "{l:?}");
        if first(p) == HessianUsed::Projected {
            // The exact attempt would have failed: the same solve without it.
            failed_first += 1;
            assert_eq!(l.history, p.history);
            assert_eq!(l.factorizations + 1, p.factorizations);
        }
    }
    assert!(failed_first > 0, "a finer level's exact attempt must fail");
    let scale = plain.energy.max(1e-12);
    assert!(
        (like.energy - plain.energy).abs() <= 1e-9 * scale,
        "{} vs {}",
        like.energy,
        plain.energy
    );
    // Bent less: every level starts with an exact step either way.
    let (plain, like) = both(0.1, (1.0, 0.8));
    assert_eq!(first(&plain.levels[0].1), HessianUsed::Exact);
    assert_eq!(like.report.history, plain.report.history);
    assert_eq!(like.path, plain.path);
}

/// Issue 4 (speed): FAUST `tr_reg_024 → tr_reg_063` at `K = 8` (unrepaired
/// ends, as the CLI's default) is the pair whose path Hessian stays
/// indefinite with positive definite blocks for dozens of iterations. CG
/// truncated to a trust region follows its negative curvature where the
/// convex stand-in crept down the energy: measured, `K = 8` 34 against 52
/// iterations (17.2 against 34.8 s for the whole CLI run), the same path
/// energy 0.60121018433. Since session 35 (blocks shifted by up to `τ = 1`
/// in the trust region's preconditioner, not 1e-2) the trust region takes
/// this pair to a neighbouring minimum, 0.60171715972 (0.08 % higher), in
/// 19 iterations against the stand-in's 39: the two are held to 0.1 % of
/// each other's energy, not to one path.
#[test]
fn issue_4_trust_region_reaches_the_faust_geodesic_in_fewer_iterations_than_the_stand_in() {
    use shell_pca::newton::NegativeCurvature;
    let Some(set) = mesh_pair(
        "issue_4_trust_region_reaches_the_faust_geodesic_in_fewer_iterations_than_the_stand_in",
        "faust-registrations-subset",
        "tr_reg_024.off",
        "tr_reg_063.off",
    ) else {
        return;
    };
    let (a, b) = (&set.shapes[0], &set.shapes[1]);
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(a));
    let solve = |negative_curvature| {
        let mut o = options(8);
        o.newton.negative_curvature = negative_curvature;
        let t = std::time::Instant::now();
        let g = discrete_geodesic(&energy, a, b, &o, |_, _| {}).unwrap();
        (g, t.elapsed().as_secs_f64())
    };
    assert_eq!(
        GeodesicOptions::default().newton.negative_curvature,
        NegativeCurvature::TrustRegion
    );
    let (trust, t_trust) = solve(NegativeCurvature::TrustRegion);
    let (stand_in, t_stand_in) = solve(NegativeCurvature::ConvexStandIn);
    eprintln!(
        "faust 024 -> 063, K = 8: trust region {} iterations ({} truncated, {} projected), E = {:.11}, {t_trust:.1} s; stand-in {} iterations ({} projected), E = {:.11}, {t_stand_in:.1} s",
        trust.report.iterations,
        trust.report.truncated_steps,
        trust.report.projected_iterations,
        trust.energy,
        stand_in.report.iterations,
        stand_in.report.projected_iterations,
        stand_in.energy
    );
    assert!(trust.report.converged() && stand_in.report.converged());
    assert!(trust.report.truncated_steps > 0);
    assert_eq!(stand_in.report.truncated_steps, 0);
    assert!(
        trust.report.iterations < stand_in.report.iterations,
        "{} vs {}",
        trust.report.iterations,
        stand_in.report.iterations
    );
    assert!(
        (trust.energy - stand_in.energy).abs() <= 1e-3 * stand_in.energy,
        "{} vs {}",
        trust.energy,
        stand_in.energy
    );
}

/// Issue 4 (speed, repaired ends): FAUST `tr_reg_003 → tr_reg_025`
/// repaired against each other as `geodesic --defects repair` does. With
/// the repair's fixed rings, four defects of `tr_reg_025` are left after
/// the command line's 10 rounds, face 2269 collapsed among them (its
/// umbrella patch is at its harmonic fixed point from round 6 on), and the
/// `K = 8` geodesic's CG then needs ≈ 70 iterations a Newton step (82 s);
/// widening the rings of a shape whose defects stopped falling leaves none
/// (the geodesic 15 s), moving no vertex by more than a few centimetres.
#[test]
fn issue_4_widening_the_repair_rings_clears_the_faust_003_025_pair() {
    use shell_pca::defects::{
        DEFAULT_REPAIR_ROUNDS, Defect, DefectOptions, RepairRings, repair_defects,
    };
    let test = "issue_4_widening_the_repair_rings_clears_the_faust_003_025_pair";
    let Some(set) = mesh_pair(
        test,
        "faust-registrations-subset",
        "tr_reg_003.ply",
        "tr_reg_025.ply",
    ) else {
        return;
    };
    let repaired = |rings| {
        let mut shapes = set.shapes.clone();
        let options = DefectOptions {
            rings,
            ..DefectOptions::default()
        };
        let report = repair_defects(&set.topology, &mut shapes, &options, DEFAULT_REPAIR_ROUNDS);
        (shapes, report)
    };
    let (_, fixed) = repaired(RepairRings::Fixed);
    assert!(
        fixed.remaining.iter().any(|d| matches!(
            d,
            Defect::CollapsedFace {
                shape: 1,
                face: 2269,
                ..
            }
        )),
        "the fixed rings left {:?}",
        fixed.remaining
    );
    let (shapes, widened) = repaired(RepairRings::WidenWhenStuck);
    assert!(
        widened.remaining.is_empty(),
        "widened rings left {:?}",
        widened.remaining
    );
    // Only the defects' neighbourhoods moved, and not far: below 5 % of the
    // body's bounding-box diagonal (≈ 1.9 m; measured 4.3 cm).
    let diagonal = diag(&set.shapes[0]);
    for (s, (before, after)) in set.shapes.iter().zip(&shapes).enumerate() {
        let moved = widened.moved[s].len();
        assert!(
            moved > 0 && moved < before.len() / 3 / 10,
            "shape {s}: {moved} moved"
        );
        let largest = before
            .chunks(3)
            .zip(after.chunks(3))
            .map(|(p, q)| norm(&[p[0] - q[0], p[1] - q[1], p[2] - q[2]]))
            .fold(0.0, f64::max);
        assert!(
            largest < 0.05 * diagonal,
            "shape {s}: moved {largest} of {diagonal}"
        );
    }
}

/// Issue 4 (session 39): a geodesic started from a given path
/// (`discrete_geodesic_from`). Started from its own minimum it stays there;
/// started from that minimum's even shapes as a path of half as many
/// segments, it reaches the same minimum again, its finest level in no
/// more iterations than the default coarse-to-fine start needs there.
#[test]
fn issue_4_a_geodesic_started_from_a_given_path_reaches_the_same_minimum() {
    let (a, faces) = tube(0.1, 0.0);
    let (b, _) = tube(1.4, 0.9);
    let energy = energy_for(&a, &faces);
    let cold = discrete_geodesic(&energy, &a, &b, &options(4), |_, _| {}).unwrap();
    let refs: Vec<&[f64]> = cold.path.iter().map(Vec::as_slice).collect();
    let warm = discrete_geodesic_from(&energy, &refs, &options(4), |_, _| {}).unwrap();
    assert_same_geodesic(&warm, &cold, 1e-5, diag(&a), "from the minimum");
    assert!(warm.levels.is_empty() && warm.averages.is_empty());

    let halves: Vec<&[f64]> = refs.iter().step_by(2).copied().collect();
    let mut levels_seen = Vec::new();
    let refined = discrete_geodesic_from(&energy, &halves, &options(4), |k, _| {
        if levels_seen.last() != Some(&k) {
            levels_seen.push(k);
        }
    })
    .unwrap();
    assert_same_geodesic(&refined, &cold, 1e-5, diag(&a), "from the even shapes");
    assert_eq!(levels_seen, [2, 4]);
    assert_eq!(refined.levels.len(), 1);
    assert_eq!(
        refined.averages.len(),
        2,
        "one average inserted per segment"
    );
    assert!(
        refined.report.iterations <= cold.report.iterations,
        "level K = 4: {} iterations from the minimum's even shapes, {} by default",
        refined.report.iterations,
        cold.report.iterations
    );
}

/// Issue 4 (session 39): a start path that cannot start the geodesic is a
/// typed error saying why, never a silently different start.
#[test]
fn issue_4_a_start_path_that_does_not_fit_is_an_error() {
    let (a, faces) = tube(0.1, 0.0);
    let (b, _) = tube(1.0, 0.9);
    let energy = energy_for(&a, &faces);
    let mid = align_to(&b, &a)
        .iter()
        .zip(&a)
        .map(|(x, y)| 0.5 * (x + y))
        .collect::<Vec<_>>();
    let three: [&[f64]; 3] = [&a, &mid, &b];
    for (segments, why) in [(3, "not its 2 segments"), (6, "not its 2 segments")] {
        match discrete_geodesic_from(&energy, &three, &options(segments), |_, _| {}) {
            Err(GeodesicError::StartPath { reason }) => {
                assert!(reason.contains(why), "K = {segments}: {reason}");
            }
            other => panic!("K = {segments}: {other:?}"),
        }
    }
    match discrete_geodesic_from(&energy, &[&a], &options(2), |_, _| {}) {
        Err(GeodesicError::StartPath { reason }) => assert!(reason.contains("two shapes")),
        other => panic!("{other:?}"),
    }
    let short = &mid[..mid.len() - 3];
    let bad: [&[f64]; 3] = [&a, short, &b];
    assert!(matches!(
        discrete_geodesic_from(&energy, &bad, &options(2), |_, _| {}),
        Err(GeodesicError::Energy(_))
    ));
    let multires = GeodesicOptions {
        multires: Some(shell_pca::multires::MultiresOptions::with_levels(2)),
        ..options(2)
    };
    assert!(matches!(
        discrete_geodesic_from(&energy, &three, &multires, |_, _| {}),
        Err(GeodesicError::StartPath { .. })
    ));
}
