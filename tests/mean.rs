//! Issue 3: the elastic mean — rigid copies, invariance under rigid motions
//! and permutations, the full gradient at the result, and convergence on
//! real data.

mod common;

use nalgebra::{Rotation3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use shell_energy::{ShellEnergy, ShellParams, Topology};
use shell_pca::align::RigidMotion;
use shell_pca::align::aligned_rms_distance;
use shell_pca::io::{LoadOptions, load_mesh_set};
use shell_pca::mean::{MeanInit, MeanOptions, StartUsed, elastic_mean};
use shell_pca::synthetic::demo_tubes;

fn random_motion(rng: &mut StdRng) -> RigidMotion {
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    RigidMotion {
        rotation: Rotation3::new(axis.normalize() * rng.random_range(0.3..3.0)),
        translation: Vector3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
        ),
    }
}

fn tubes(count: usize) -> (ShellEnergy, Vec<Vec<f64>>, f64) {
    let (shapes, faces, _) = demo_tubes(count);
    let topology = Topology::new(shapes[0].len() / 3, &faces).unwrap();
    let energy = ShellEnergy::new(topology, ShellParams::for_shape(&shapes[0]));
    let diag = shell_energy::geometry::bounding_box_diagonal(&shapes[0]);
    (energy, shapes, diag)
}

fn full_gradient_norm(energy: &ShellEnergy, shapes: &[&[f64]], x: &[f64]) -> f64 {
    let mut g = vec![0.0; x.len()];
    energy
        .gradient_deformed_sum(shapes, None, x, &mut g)
        .unwrap();
    common::norm(&g)
}

#[test]
fn mean_of_rigidly_moved_copies_is_the_shape() {
    let (energy, shapes, diag) = tubes(3);
    let shape = &shapes[1];
    let mut rng = StdRng::seed_from_u64(31);
    let copies: Vec<Vec<f64>> = (0..4)
        .map(|_| random_motion(&mut rng).apply(shape))
        .collect();
    let refs: Vec<&[f64]> = copies.iter().map(Vec::as_slice).collect();
    // Start away from every copy: the shape with noise of 0.2% of its size
    // (a tenth of an edge: large enough to need several Newton steps, small
    // enough not to fold triangles, which the membrane term cannot see).
    let start: Vec<f64> = shape
        .iter()
        .map(|v| v + 0.002 * diag * rng.random_range(-1.0..1.0))
        .collect();
    let opts = MeanOptions {
        init: MeanInit::Given(start),
        ..Default::default()
    };
    let m = elastic_mean(&energy, &refs, &opts, |_| {}).unwrap();
    assert!(m.report.converged(), "{:?}", m.report.termination);
    assert!(m.report.iterations > 1);
    let d = aligned_rms_distance(&m.positions, shape);
    assert!(
        d < 1e-6 * diag,
        "rms distance {d:e} (diag {diag}), energy sum {}",
        m.energy_sum
    );
    assert!(
        m.energy_sum.abs() < 1e-12 * diag * diag,
        "energy sum {}",
        m.energy_sum
    );
    // Returned where its start is, not in the solver's pinned frame (that
    // laid the FAUST mean along the x axis): without any alignment it is
    // within the start's noise of the shape.
    let raw = shell_pca::align::rms_distance(&m.positions, shape);
    assert!(
        raw < 0.01 * diag,
        "mean is {raw:e} from its start's frame (diag {diag})"
    );
}

#[test]
fn mean_moves_rigidly_with_an_input_and_ignores_order() {
    let (energy, shapes, diag) = tubes(5);
    let refs: Vec<&[f64]> = shapes.iter().map(Vec::as_slice).collect();
    let base = elastic_mean(&energy, &refs, &MeanOptions::default(), |_| {}).unwrap();
    assert!(base.report.converged(), "{:?}", base.report);
    let full = full_gradient_norm(&energy, &refs, &base.positions);
    assert!(
        full <= base.report.tolerance,
        "full |∇F| {full:e} > {:e}",
        base.report.tolerance
    );
    // The report's norm is at the solve's (pinned-frame) point; the
    // returned mean is that point rigidly moved back, so the two norms agree
    // up to the round-off of evaluating at rotated coordinates (here both
    // are ~1e-12, far below the tolerance).
    let reported = base.report.final_gradient_norm;
    assert!(
        (full - reported).abs() <= 1e-6 * full.max(reported) + 1e-2 * base.report.tolerance,
        "full {full:e} vs reported {reported:e}"
    );

    // Move input 2 rigidly and reverse the order.
    let mut rng = StdRng::seed_from_u64(5);
    let mut moved = shapes.clone();
    moved[2] = random_motion(&mut rng).apply(&shapes[2]);
    moved.reverse();
    let refs2: Vec<&[f64]> = moved.iter().map(Vec::as_slice).collect();
    let other = elastic_mean(&energy, &refs2, &MeanOptions::default(), |_| {}).unwrap();
    assert!(other.report.converged());
    let d = aligned_rms_distance(&other.positions, &base.positions);
    assert!(
        d < 1e-6 * diag,
        "means differ by more than a rigid motion: rms {d:e}"
    );
    assert!((other.energy_sum - base.energy_sum).abs() < 1e-9 * base.energy_sum);

    // From the Euclidean average: the same minimum.
    let opts = MeanOptions {
        init: MeanInit::EuclideanAverage,
        ..Default::default()
    };
    let from_average = elastic_mean(&energy, &refs, &opts, |_| {}).unwrap();
    assert!(from_average.report.converged());
    assert!(aligned_rms_distance(&from_average.positions, &base.positions) < 1e-6 * diag);
}

#[test]
fn issue_3_mean_of_the_19_cactus_poses() {
    let Some(dir) = common::data_dir("issue_3_mean_of_the_19_cactus_poses") else {
        return;
    };
    let set = load_mesh_set(&[dir.join("goast-cactus")], &LoadOptions::default()).unwrap();
    let shapes = set.shape_slices();
    // GOAST's run: γ = 1e-3 in its scaling (no factor 3) = 1e-3/3 here.
    let energy = ShellEnergy::new(
        set.topology.clone(),
        ShellParams::with_bending_weight(1e-3 / 3.0),
    );
    let m = elastic_mean(&energy, &shapes, &MeanOptions::default(), |_| {}).unwrap();
    eprintln!(
        "cactus (19): {:?} after {} iterations, energy sum {:.7}, |∇F| {:.2e}",
        m.report.termination, m.report.iterations, m.energy_sum, m.report.final_gradient_norm
    );
    assert!(m.report.converged());
    // GOAST reaches 0.2205755 with 311 vertices held fixed; unconstrained
    // must be at least as low.
    assert!(m.energy_sum <= 0.2205755, "energy sum {}", m.energy_sum);
    assert!(full_gradient_norm(&energy, &shapes, &m.positions) <= m.report.tolerance);
}

/// The single-level mean and the two-level one of `shapes` (both asserted
/// converged, the latter to its full gradient, and to have reported every
/// level), with their iterations and energy sums printed.
fn single_and_two_level_means(
    name: &str,
    energy: &ShellEnergy,
    shapes: &[&[f64]],
) -> (
    shell_pca::mean::ElasticMean,
    shell_pca::multires::MultiresMean,
) {
    let single = elastic_mean(energy, shapes, &MeanOptions::default(), |_| {}).unwrap();
    let mut levels_seen = Vec::new();
    let multi = shell_pca::multires::multires_mean(
        energy,
        shapes,
        &MeanOptions::default(),
        &shell_pca::multires::MultiresOptions::with_levels(2),
        |level, _| levels_seen.push(level),
    )
    .unwrap();
    eprintln!(
        "{name}: single level {} iterations, energy sum {:.10}; two levels {:?} iterations, energy sum {:.10}",
        single.report.iterations,
        single.energy_sum,
        multi
            .levels
            .iter()
            .map(|l| l.report.iterations)
            .collect::<Vec<_>>(),
        multi.mean.energy_sum
    );
    assert!(single.report.converged() && multi.mean.report.converged());
    assert_eq!(multi.levels.len(), 2);
    assert!(levels_seen.contains(&0) && levels_seen.contains(&1));
    assert!(
        full_gradient_norm(energy, shapes, &multi.mean.positions) <= multi.mean.report.tolerance
    );
    (single, multi)
}

#[test]
fn issue_8_multiresolution_mean_of_the_cactus_reaches_the_single_level_minimum() {
    let Some(dir) = common::data_dir("issue_8_multiresolution_mean_of_the_cactus") else {
        return;
    };
    let set = load_mesh_set(&[dir.join("goast-cactus")], &LoadOptions::default()).unwrap();
    let shapes = set.shape_slices();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
    let (single, multi) = single_and_two_level_means("cactus (19)", &energy, &shapes);
    assert_eq!(multi.levels[0].vertices, 526);
    let rel = (multi.mean.energy_sum - single.energy_sum).abs() / single.energy_sum;
    assert!(rel < 1e-7, "energy sums differ by {rel:e}");
}

/// Multiresolution means of articulated sets (issue 8). With the rigid-blend
/// prolongation the first ten horse frames reach the single-level minimum,
/// and on the first five FAUST registrations (repaired) the restricted
/// single-level mean prolongates back to that same mean (the old
/// displacement rule led to another minimum, 0.667 against 0.596, after
/// 176 iterations), while the coarse-to-fine mean finds a minimum no higher
/// than the single level's (measured 0.5961071 against 0.5961271: a 4 mm
/// buckle near vertex 5229 settles the other way).
#[test]
fn issue_8_multiresolution_means_of_horse_and_faust_reach_the_single_level_minimum() {
    let Some(dir) = common::data_dir("issue_8_multiresolution_means_of_horse_and_faust") else {
        return;
    };
    let horse: Vec<_> = (1..=10)
        .map(|k| dir.join(format!("sumner-horse-gallop/{k:04}.obj")))
        .collect();
    let faust: Vec<_> = ["000.ply", "003.ply", "012.off", "018.off", "019.off"]
        .iter()
        .map(|f| dir.join(format!("faust-registrations-subset/tr_reg_{f}")))
        .collect();
    for (name, files) in [("horse (10)", horse), ("faust (5)", faust)] {
        let set = common::load_repaired(&files);
        let shapes = set.shape_slices();
        let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
        let (single, multi) = single_and_two_level_means(name, &energy, &shapes);
        let rel = (multi.mean.energy_sum - single.energy_sum) / single.energy_sum;
        assert!(
            rel < 1e-9,
            "{name}: multiresolution minimum higher by {rel:e}"
        );
        // The prolongation itself: the single-level mean, restricted to the
        // coarse level and carried back, starts the fine solve in its basin.
        let levels = shell_pca::multires::MultiresOptions::with_levels(2);
        let hierarchy =
            shell_pca::multires::Hierarchy::for_energy(&energy, &shapes, &levels).unwrap();
        let level = &hierarchy.levels[0];
        let shell_pca::mean::StartUsed::Medoid { index, .. } = single.start else {
            panic!("the single-level mean starts from the medoid");
        };
        let back = shell_pca::multires::Prolongation::new(level, shapes[index])
            .apply_rigid_blend(&level.restrict(&single.positions));
        let options = MeanOptions {
            init: shell_pca::mean::MeanInit::Given(back),
            ..MeanOptions::default()
        };
        let again = elastic_mean(&energy, &shapes, &options, |_| {}).unwrap();
        let rel = (again.energy_sum - single.energy_sum).abs() / single.energy_sum;
        assert!(
            again.report.converged() && rel < 1e-9,
            "{name}: from the prolongated mean {:?}, energy sum {} vs {}",
            again.report.termination,
            again.energy_sum,
            single.energy_sum
        );
    }
}

/// Issue 8 on all ten FAUST registrations (repaired), the set where the
/// two-level mean from the medoid alone settled in a higher minimum than
/// the single level (1.5900 against 1.5867: an arm 2–5 cm apart). The mean
/// has many minima there and the start decides which one Newton reaches;
/// the coarse level is cheap enough to try several starts, and the lowest
/// coarse minimum (here not the medoid's) leads below the single level.
#[test]
fn issue_8_coarse_starts_take_the_ten_faust_registrations_below_the_single_level_minimum() {
    let Some(dir) = common::data_dir("issue_8_coarse_starts_take_the_ten_faust_registrations")
    else {
        return;
    };
    let files: Vec<_> = [
        "000.ply", "003.ply", "012.off", "018.off", "019.off", "020.off", "024.off", "025.ply",
        "063.off", "095.ply",
    ]
    .iter()
    .map(|f| dir.join(format!("faust-registrations-subset/tr_reg_{f}")))
    .collect();
    let set = common::load_repaired(&files);
    let shapes = set.shape_slices();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
    let (single, multi) = single_and_two_level_means("faust (10)", &energy, &shapes);
    let starts = &multi.coarse_starts;
    assert_eq!(starts.len(), 10, "every input is a coarse start");
    let StartUsed::Medoid { index, .. } = single.start else {
        panic!("the single-level mean starts from the medoid");
    };
    assert_eq!(starts[0].shape, index, "the medoid is tried first");
    let chosen: Vec<_> = starts.iter().filter(|c| c.chosen).collect();
    assert_eq!(chosen.len(), 1);
    let lowest = starts
        .iter()
        .filter(|c| c.report.converged())
        .map(|c| c.energy_sum)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(chosen[0].energy_sum, lowest);
    assert_eq!(multi.levels[0].energy_sum, lowest);
    assert_ne!(
        chosen[0].shape, index,
        "here the lowest is not the medoid's"
    );
    let rel = (multi.mean.energy_sum - single.energy_sum) / single.energy_sum;
    assert!(rel < -1e-3, "two levels {rel:e} from the single level");
    // The medoid's coarse minimum alone leads higher (the old behaviour).
    let medoid_only = shell_pca::multires::multires_mean(
        &energy,
        &shapes,
        &MeanOptions::default(),
        &shell_pca::multires::MultiresOptions {
            coarse_starts: 1,
            ..shell_pca::multires::MultiresOptions::with_levels(2)
        },
        |_, _| {},
    )
    .unwrap();
    assert!(medoid_only.coarse_starts.is_empty());
    assert!(
        medoid_only.mean.energy_sum > multi.mean.energy_sum,
        "{} vs {}",
        medoid_only.mean.energy_sum,
        multi.mean.energy_sum
    );
}

#[test]
fn issue_3_mean_of_the_first_10_horse_gallop_frames() {
    let Some(dir) = common::data_dir("issue_3_mean_of_the_first_10_horse_gallop_frames") else {
        return;
    };
    let files: Vec<_> = (1..=10)
        .map(|k| dir.join(format!("sumner-horse-gallop/{k:04}.obj")))
        .collect();
    let set = load_mesh_set(&files, &LoadOptions::default()).unwrap();
    let shapes = set.shape_slices();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
    let m = elastic_mean(&energy, &shapes, &MeanOptions::default(), |_| {}).unwrap();
    eprintln!(
        "horse (10): {:?} after {} iterations ({} projected), energy sum {:.6}, |∇F| {:.2e}",
        m.report.termination,
        m.report.iterations,
        m.report.projected_iterations,
        m.energy_sum,
        m.report.final_gradient_norm
    );
    assert!(m.report.converged());
    assert!(m.energy_sum < m.report.initial_value);
    assert!(full_gradient_norm(&energy, &shapes, &m.positions) <= m.report.tolerance);
}

/// All 10 FAUST registrations. As they come, several have collapsed faces
/// and folded hinges (`shellpca check`), which the command line refuses by
/// default; repaired as `--defects repair` does (one hinge stays folded),
/// the mean converges to the full-gradient tolerance with no defect of its
/// own. It may share the one fold the repair leaves: since the bending term
/// reduces `θ̄ − θ` to `(−π, π]` (session 7) nothing walls a hinge off from
/// the flat fold, and the mean folds hinge 15571 as tr_reg_025 does
/// (2.97 rad against its −2.98; energy sum 1.58669).
#[test]
fn issue_3_mean_of_the_10_faust_registrations_repaired() {
    let Some(dir) = common::data_dir("issue_3_mean_of_the_10_faust_registrations_repaired") else {
        return;
    };
    let mut set = load_mesh_set(
        &[dir.join("faust-registrations-subset")],
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(set.len(), 10);
    let options = shell_pca::defects::DefectOptions::default();
    let repair = shell_pca::defects::repair_defects(
        &set.topology,
        &mut set.shapes,
        &options,
        shell_pca::defects::DEFAULT_REPAIR_ROUNDS,
    );
    // One hinge of tr_reg_025 stays folded after 10 rounds (the command line
    // warns about it); the mean must cope with it.
    eprintln!("left after repair: {:?}", repair.remaining);
    let shapes = set.shape_slices();
    let energy = ShellEnergy::new(set.topology.clone(), ShellParams::for_shape(shapes[0]));
    let t = std::time::Instant::now();
    let m = elastic_mean(&energy, &shapes, &MeanOptions::default(), |_| {}).unwrap();
    eprintln!(
        "faust (10, repaired): {:?} after {} iterations ({} projected, {} without an exact attempt), energy sum {:.7}, |∇F| {:.2e} (tolerance {:.2e}), {:.1} s",
        m.report.termination,
        m.report.iterations,
        m.report.projected_iterations,
        m.report.skipped_exact,
        m.energy_sum,
        m.report.final_gradient_norm,
        m.report.tolerance,
        t.elapsed().as_secs_f64()
    );
    assert!(m.report.converged());
    assert!(full_gradient_norm(&energy, &shapes, &m.positions) <= m.report.tolerance);
    let mean_defects =
        shell_pca::defects::defects_relative_to(&set.topology, &shapes, &m.positions, &options);
    let left: Vec<usize> = repair
        .remaining
        .iter()
        .filter_map(|d| match d {
            shell_pca::defects::Defect::FoldedHinge { hinge, .. }
            | shell_pca::defects::Defect::CreasedByRepair { hinge, .. } => Some(*hinge),
            shell_pca::defects::Defect::CollapsedFace { .. } => None,
        })
        .collect();
    assert!(
        mean_defects.iter().all(|d| matches!(
            d,
            shell_pca::defects::Defect::FoldedHinge { hinge, .. } if left.contains(hinge)
        )),
        "defects of the mean's own: {mean_defects:?}"
    );
}

/// Issue 7: the face poses' lips. Umbrella smoothing (the default repair)
/// leaves over a thousand faces below 5 % of their area before the repair,
/// and a Shell mean of the repaired poses inherits them (session 8: Exp2
/// failed at its first step there); with the others' detail
/// (`RepairSmoothing::Detail`) a handful are left.
#[test]
fn issue_7_detail_repair_of_the_face_poses_leaves_few_slivers() {
    use shell_pca::defects::{DEFAULT_REPAIR_ROUNDS, DefectOptions, RepairSmoothing};
    let Some(dir) = common::data_dir("issue_7_detail_repair_of_the_face_poses_leaves_few_slivers")
    else {
        return;
    };
    let set = load_mesh_set(&[dir.join("sumner-face-poses")], &LoadOptions::default()).unwrap();
    let slivers = |smoothing| {
        let mut shapes = set.shapes.clone();
        let options = DefectOptions {
            smoothing,
            ..Default::default()
        };
        let report = shell_pca::defects::repair_defects(
            &set.topology,
            &mut shapes,
            &options,
            DEFAULT_REPAIR_ROUNDS,
        );
        assert!(report.moved.iter().any(|m| !m.is_empty()));
        set.shapes
            .iter()
            .zip(&shapes)
            .map(|(raw, repaired)| {
                let (a, b) = (
                    shell_energy::geometry::face_areas(&set.topology, raw),
                    shell_energy::geometry::face_areas(&set.topology, repaired),
                );
                a.iter().zip(&b).filter(|(a, b)| **b < 0.05 * **a).count()
            })
            .sum::<usize>()
    };
    let (umbrella, detail) = (
        slivers(RepairSmoothing::Umbrella),
        slivers(RepairSmoothing::Detail),
    );
    eprintln!(
        "face poses: faces below 5 % of their raw area: umbrella {umbrella}, detail {detail}"
    );
    assert!(umbrella > 1000, "{umbrella}");
    assert!(detail <= 30, "{detail}");
}
