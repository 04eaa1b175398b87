use nalgebra::{Rotation3, Vector3};
use shell_energy::{ShellEnergy, ShellParams, Topology};

use super::*;
use crate::mean::{MeanOptions, elastic_mean};
use crate::synthetic;
use crate::test_util::max_abs_diff;

/// An icosphere and two smooth deformations of it (a stretched and a
/// bulged one): a closed set in correspondence.
fn spheres() -> (Vec<[usize; 3]>, Vec<Vec<f64>>) {
    let (x, faces) = synthetic::icosphere(3);
    let stretched: Vec<f64> = x
        .chunks(3)
        .flat_map(|p| [1.6 * p[0], p[1], 0.8 * p[2]])
        .collect();
    let bulged: Vec<f64> = x
        .chunks(3)
        .flat_map(|p| {
            let s = 1.0 + 0.3 * p[2] * p[2];
            [s * p[0], s * p[1], p[2]]
        })
        .collect();
    (faces, vec![x, stretched, bulged])
}

fn refs(shapes: &[Vec<f64>]) -> Vec<&[f64]> {
    shapes.iter().map(Vec::as_slice).collect()
}

/// The sphere set and its level with `1/divisor` of the vertices.
fn sphere_level(divisor: usize) -> (Vec<Vec<f64>>, Simplified) {
    let (faces, shapes) = spheres();
    let n = shapes[0].len() / 3;
    let options = SimplifyOptions::to_vertices(n / divisor);
    let level = simplify_groupwise(&faces, &refs(&shapes), &options).unwrap();
    (shapes, level)
}

#[test]
fn groupwise_simplification_keeps_a_closed_manifold_without_flips() {
    let (faces, shapes) = spheres();
    let n = shapes[0].len() / 3;
    let level =
        simplify_groupwise(&faces, &refs(&shapes), &SimplifyOptions::to_vertices(n / 8)).unwrap();
    assert_eq!(level.kept.len(), n / 8, "reached the target");
    let topo = Topology::new(level.kept.len(), &level.faces).unwrap();
    assert_eq!(topo.euler_characteristic(), 2);
    assert!(topo.boundary_edges().is_empty());
    // Every coarse face of every shape still faces outwards (no flip), and
    // the representative of every vertex is a kept vertex.
    for s in &shapes {
        let c = level.restrict(s);
        for tri in &level.faces {
            let p: Vec<Vector3<f64>> = tri
                .iter()
                .map(|&v| Vector3::new(c[3 * v], c[3 * v + 1], c[3 * v + 2]))
                .collect();
            let normal = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let centre = (p[0] + p[1] + p[2]) / 3.0;
            assert!(normal.dot(&centre) > 0.0, "a face flipped");
        }
    }
    assert!(level.representative.iter().all(|&r| r < level.kept.len()));
    for (k, &v) in level.kept.iter().enumerate() {
        assert_eq!(level.representative[v], k);
    }
}

#[test]
fn groupwise_simplification_keeps_the_boundary_of_an_open_mesh() {
    let (x, faces) = synthetic::grid(16, 12, 1.6, 1.2);
    let bent: Vec<f64> = x
        .chunks(3)
        .flat_map(|p| [p[0], p[1], 0.4 * (p[0] - 0.8).powi(2)])
        .collect();
    let shapes = vec![x, bent];
    let n = shapes[0].len() / 3;
    let level =
        simplify_groupwise(&faces, &refs(&shapes), &SimplifyOptions::to_vertices(n / 4)).unwrap();
    let topo = Topology::new(level.kept.len(), &level.faces).unwrap();
    assert_eq!(topo.euler_characteristic(), 1);
    // The four corners survive (the boundary quadrics pin the outline).
    for corner in [0, 16, 12 * 17, 12 * 17 + 16] {
        assert!(level.kept.contains(&corner), "corner {corner} removed");
    }
}

#[test]
fn prolongation_is_exact_for_similarity_transforms() {
    let (shapes, level) = sphere_level(6);
    let reference = &shapes[2];
    let p = Prolongation::new(&level, reference);
    // The reference itself.
    let back = p.apply(&level.restrict(reference));
    let err = max_abs_diff(&back, reference);
    assert!(err < 1e-12, "identity: {err}");
    // A rotated, scaled and translated copy.
    let r = Rotation3::new(Vector3::new(0.3, -1.1, 0.7));
    let moved: Vec<f64> = reference
        .chunks(3)
        .flat_map(|q| {
            let y = r * Vector3::new(q[0], q[1], q[2]) * 2.5 + Vector3::new(1.0, -2.0, 0.5);
            [y.x, y.y, y.z]
        })
        .collect();
    let out = p.apply(&level.restrict(&moved));
    let err = max_abs_diff(&out, &moved);
    assert!(err < 1e-11, "similarity: {err}");
}

#[test]
fn displacement_prolongation_is_exact_for_translations_and_interpolates() {
    let (shapes, level) = sphere_level(6);
    let reference = &shapes[0];
    let p = Prolongation::new(&level, reference);
    let shifted: Vec<f64> = reference
        .chunks(3)
        .flat_map(|q| [q[0] + 0.7, q[1] - 0.2, q[2] + 3.0])
        .collect();
    let out = p.apply_displacement(&level.restrict(&shifted));
    let err = max_abs_diff(&out, &shifted);
    assert!(err < 1e-12, "translation: {err}");
    // Prolongating another shape's coarse version: kept vertices exact,
    // removed ones close to that shape (a smooth deformation of the
    // reference), far closer than the reference itself is.
    let target = &shapes[1];
    let out = p.apply_displacement(&level.restrict(target));
    for &v in &level.kept {
        assert_eq!(&out[3 * v..3 * v + 3], &target[3 * v..3 * v + 3]);
    }
    let rms = |a: &[f64], b: &[f64]| {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    };
    assert!(
        rms(&out, target) < 0.1 * rms(reference, target),
        "{} vs {}",
        rms(&out, target),
        rms(reference, target)
    );
}

#[test]
fn hierarchy_levels_shrink_geometrically() {
    let (faces, shapes) = spheres();
    let n = shapes[0].len() / 3;
    let h = Hierarchy::build(&faces, &refs(&shapes), &MultiresOptions::with_levels(3)).unwrap();
    assert_eq!(h.levels.len(), 2);
    let sizes: Vec<usize> = h.levels.iter().map(|l| l.kept.len()).collect();
    assert_eq!(sizes[0], (n as f64 * 0.1).round() as usize);
    assert_eq!(sizes[1], (n as f64 * 0.1f64.sqrt()).round() as usize);
    let all = h.restrict_all(&shapes[1]);
    assert_eq!(all.len(), 3);
    assert_eq!(all[2], shapes[1]);
    assert_eq!(all[0].len(), 3 * sizes[0]);
}

#[test]
fn multiresolution_mean_reaches_the_single_level_minimum() {
    let (shapes, faces, _) = synthetic::demo_tubes(5);
    let topology = Topology::new(shapes[0].len() / 3, &faces).unwrap();
    let energy = ShellEnergy::new(topology, ShellParams::for_shape(&shapes[0]));
    let r = refs(&shapes);
    let single = elastic_mean(&energy, &r, &MeanOptions::default(), |_| {}).unwrap();
    let multi = multires_mean(
        &energy,
        &r,
        &MeanOptions::default(),
        &MultiresOptions::with_levels(2),
        |_, _| {},
    )
    .unwrap();
    assert_eq!(multi.levels.len(), 2);
    assert!(multi.levels[0].vertices < multi.levels[1].vertices);
    assert!(
        single.report.converged() && multi.mean.report.converged(),
        "{:?} {} its |g| {:e} tol {:e}; {:?} {:?}",
        single.report.termination,
        single.report.iterations,
        single.report.final_gradient_norm,
        single.report.tolerance,
        multi
            .levels
            .iter()
            .map(|l| (l.report.iterations, l.report.termination))
            .collect::<Vec<_>>(),
        multi.mean.report.termination
    );
    let rel = (multi.mean.energy_sum - single.energy_sum).abs() / single.energy_sum;
    assert!(
        rel < 1e-8,
        "energy sums {} vs {}",
        multi.mean.energy_sum,
        single.energy_sum
    );
    let diag = shell_energy::geometry::bounding_box_diagonal(&shapes[0]);
    let d = crate::align::aligned_rms_distance(&multi.mean.positions, &single.positions);
    assert!(d < 1e-5 * diag, "means differ by {d}");

    // The coarse starts: every input, the medoid first, the rest by their
    // energy sums; the tubes have one minimum, so the medoid's goes on.
    let starts = &multi.coarse_starts;
    assert_eq!(starts.len(), 5);
    let crate::mean::StartUsed::Medoid { index, .. } = single.start else {
        panic!("the single-level mean starts from the medoid");
    };
    assert_eq!(starts[0].shape, index);
    assert!(
        starts[1..]
            .windows(2)
            .all(|w| w[0].start_energy_sum <= w[1].start_energy_sum)
    );
    let mut seen: Vec<usize> = starts.iter().map(|c| c.shape).collect();
    seen.sort_unstable();
    assert_eq!(seen, vec![0, 1, 2, 3, 4]);
    assert!(starts[0].chosen && starts.iter().filter(|c| c.chosen).count() == 1);
    for c in starts {
        let rel = (c.energy_sum - starts[0].energy_sum).abs() / starts[0].energy_sum;
        assert!(c.report.converged() && rel < SAME_MINIMUM, "{c:?}");
    }
    // Fewer starts than inputs: the medoid and the next lowest.
    let two = multires_mean(
        &energy,
        &r,
        &MeanOptions::default(),
        &MultiresOptions {
            coarse_starts: 2,
            ..MultiresOptions::with_levels(2)
        },
        |_, _| {},
    )
    .unwrap();
    assert_eq!(
        two.coarse_starts
            .iter()
            .map(|c| c.shape)
            .collect::<Vec<_>>(),
        vec![starts[0].shape, starts[1].shape]
    );
    // Another start than the medoid is the caller's choice: no others.
    let given = multires_mean(
        &energy,
        &r,
        &MeanOptions {
            init: crate::mean::MeanInit::EuclideanAverage,
            ..MeanOptions::default()
        },
        &MultiresOptions::with_levels(2),
        |_, _| {},
    )
    .unwrap();
    assert!(given.coarse_starts.is_empty());
}

#[test]
fn rigid_blend_prolongation_is_exact_for_rigid_motions() {
    let (shapes, level) = sphere_level(6);
    let reference = &shapes[2];
    let p = Prolongation::new(&level, reference);
    let back = p.apply_rigid_blend(&level.restrict(reference));
    assert!(max_abs_diff(&back, reference) < 1e-12);
    // A rotation by about 1.4 rad: exact here, while the displacement rule
    // shears the removed vertices off their coarse triangles' planes.
    let moved = crate::align::RigidMotion {
        rotation: Rotation3::new(Vector3::new(0.3, -1.1, 0.7)),
        translation: Vector3::new(1.0, -2.0, 0.5),
    }
    .apply(reference);
    let coarse = level.restrict(&moved);
    let err = max_abs_diff(&p.apply_rigid_blend(&coarse), &moved);
    assert!(err < 1e-11, "rotation: {err}");
    let displaced = max_abs_diff(&p.apply_displacement(&coarse), &moved);
    assert!(
        displaced > 1e-3,
        "the displacement rule is exact too: {displaced}"
    );
}

/// Tubes bent at a joint by different angles: carrying one tube's detail to
/// another's coarse shape, rigid one-ring motions give about half the
/// elastic energy (relative to that tube) of interpolated displacements,
/// which shear the detail of the rotated half (measured 0.51–0.57; with
/// every rotation the identity the rigid blend *is* the displacement rule).
#[test]
fn rigid_blend_prolongation_follows_an_articulation() {
    let (shapes, faces, _) = synthetic::demo_tubes(5);
    let n = shapes[0].len() / 3;
    let level =
        simplify_groupwise(&faces, &refs(&shapes), &SimplifyOptions::to_vertices(n / 8)).unwrap();
    let energy = ShellEnergy::new(
        Topology::new(n, &faces).unwrap(),
        ShellParams::for_shape(&shapes[0]),
    );
    let p = Prolongation::new(&level, &shapes[0]);
    for target in &shapes[1..] {
        let coarse = level.restrict(target);
        let w = |x: &[f64]| energy.energy(target, x).unwrap().total;
        let (rigid, displaced) = (
            w(&p.apply_rigid_blend(&coarse)),
            w(&p.apply_displacement(&coarse)),
        );
        eprintln!(
            "W: rigid blend {rigid:.3e}, displacement {displaced:.3e}, reference {:.3e}",
            w(&shapes[0])
        );
        assert!(rigid < 0.7 * displaced);
    }
}
