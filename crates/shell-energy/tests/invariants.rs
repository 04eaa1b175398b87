//! Structural properties of the energy (DESIGN §2): zero at identity,
//! rigid-motion invariance, symmetric PSD Hessian at identity with the six
//! rigid motions in its kernel, scaling laws, determinism across thread
//! counts, multi-reference sums and the middle Hessian of a path equal to
//! the sum of their terms.

mod common;

use common::*;
use nalgebra::DMatrix;
use shell_energy::{ShellEnergy, ShellParams};

fn params(positions: &[f64]) -> ShellParams {
    let d = shell_energy::geometry::bounding_box_diagonal(positions);
    ShellParams {
        mu: 1.0,
        lambda: 1.0,
        bending_weight: 1e-2 * d * d,
    }
}

fn all_cases() -> Vec<Case> {
    let mut c = synthetic_cases();
    c.extend(real_cases());
    c
}

#[test]
fn energy_and_gradient_vanish_at_identity() {
    for case in all_cases() {
        let x = &case.positions;
        let e = case.energy(params(x));
        let w = e.energy(x, x).unwrap();
        assert!(
            w.membrane.abs() < 1e-13 && w.bending == 0.0,
            "{}: {w:?}",
            case.name
        );
        let mut g = vec![0.0; x.len()];
        e.gradient_deformed(x, x, &mut g).unwrap();
        // Compare with the gradient's size at a genuine deformation.
        let mut g_def = vec![0.0; x.len()];
        e.gradient_deformed(x, &deform(x, &case.faces, 3), &mut g_def)
            .unwrap();
        assert!(
            norm(&g) < 1e-10 * norm(&g_def),
            "{}: |∂₂W[X,X]| = {:e}",
            case.name,
            norm(&g)
        );
    }
}

#[test]
fn energy_is_rigid_motion_invariant() {
    for case in all_cases() {
        let r = &case.positions;
        let d = deform(r, &case.faces, 11);
        let e = case.energy(params(r));
        let w = e.energy(r, &d).unwrap();
        let tol = 1e-10 * w.total;
        let moved = [
            ("deformed moved", e.energy(r, &rigid(&d, 1)).unwrap()),
            ("reference moved", e.energy(&rigid(r, 2), &d).unwrap()),
            ("both moved", e.energy(&rigid(r, 3), &rigid(&d, 3)).unwrap()),
        ];
        for (what, m) in moved {
            assert!(
                (m.total - w.total).abs() < tol
                    && (m.bending - w.bending).abs() < 1e-10 * w.bending,
                "{} {what}: {m:?} vs {w:?}",
                case.name
            );
        }
    }
}

#[test]
fn hessian_at_identity_is_symmetric_psd_with_rigid_kernel() {
    for case in synthetic_cases() {
        let x = &case.positions;
        let n = x.len();
        let e = case.energy(params(x));
        let mut h = e.pattern().zeros();
        e.hessian_deformed(x, x, &mut h).unwrap();
        let dense = DMatrix::from_fn(n, n, |i, j| h.get(i, j).copied().unwrap_or(0.0));
        let scale = dense.norm();
        assert!(
            (&dense - dense.transpose()).norm() < 1e-12 * scale,
            "{}",
            case.name
        );
        let eig = dense.clone().symmetric_eigen();
        let mut ev: Vec<f64> = eig.eigenvalues.iter().copied().collect();
        ev.sort_by(f64::total_cmp);
        assert!(
            ev[0] > -1e-10 * scale,
            "{}: smallest eigenvalue {:e}",
            case.name,
            ev[0]
        );
        // Exactly six (numerically) zero eigenvalues: the rigid motions.
        assert!(
            ev[5].abs() < 1e-9 * scale,
            "{}: ev[5] = {:e}",
            case.name,
            ev[5]
        );
        assert!(
            ev[6] > 1e-7 * scale,
            "{}: ev[6] = {:e} (extra kernel)",
            case.name,
            ev[6]
        );
        // And those six are spanned by translations and rotations.
        for k in 0..6 {
            let mut v = vec![0.0; n];
            for i in 0..n / 3 {
                let p = [x[3 * i], x[3 * i + 1], x[3 * i + 2]];
                if k < 3 {
                    v[3 * i + k] = 1.0;
                } else {
                    // ω × p for ω the (k−3)-th axis.
                    let w = [
                        (k == 3) as u8 as f64,
                        (k == 4) as u8 as f64,
                        (k == 5) as u8 as f64,
                    ];
                    v[3 * i] = w[1] * p[2] - w[2] * p[1];
                    v[3 * i + 1] = w[2] * p[0] - w[0] * p[2];
                    v[3 * i + 2] = w[0] * p[1] - w[1] * p[0];
                }
            }
            let hv = matvec(&h, &v);
            assert!(
                norm(&hv) < 1e-10 * scale * norm(&v),
                "{}: rigid mode {k}",
                case.name
            );
        }
    }
}

#[test]
fn hessians_at_a_deformation_are_symmetric() {
    for case in synthetic_cases() {
        let r = &case.positions;
        let d = deform(r, &case.faces, 5);
        let n = r.len();
        let e = case.energy(params(r));
        let mut h = e.pattern().zeros();
        for reference_side in [false, true] {
            if reference_side {
                e.hessian_reference(r, &d, &mut h).unwrap();
            } else {
                e.hessian_deformed(r, &d, &mut h).unwrap();
            }
            let dense = DMatrix::from_fn(n, n, |i, j| h.get(i, j).copied().unwrap_or(0.0));
            assert!(
                (&dense - dense.transpose()).norm() < 1e-12 * dense.norm(),
                "{}",
                case.name
            );
        }
    }
}

#[test]
fn membrane_scales_with_area_and_bending_is_scale_free() {
    for case in all_cases() {
        let r = &case.positions;
        let d = deform(r, &case.faces, 13);
        let e = case.energy(params(r));
        let w = e.energy(r, &d).unwrap();
        for s in [0.1, 3.0, 250.0] {
            let scale = |x: &[f64]| x.iter().map(|v| v * s).collect::<Vec<_>>();
            let ws = e.energy(&scale(r), &scale(&d)).unwrap();
            assert!((ws.membrane - s * s * w.membrane).abs() < 1e-10 * s * s * w.membrane);
            assert!((ws.bending - w.bending).abs() < 1e-10 * w.bending);
        }
    }
}

/// `f()` run in a rayon pool of `threads` threads.
fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn results_are_bitwise_identical_for_any_thread_count() {
    for case in all_cases() {
        let r = &case.positions;
        let d = deform(r, &case.faces, 17);
        let e = case.energy(params(r));
        let run = |threads: usize| {
            on_threads(threads, || {
                let w = e.energy(r, &d).unwrap();
                let mut g = vec![0.0; r.len()];
                e.gradient_deformed(r, &d, &mut g).unwrap();
                let mut h = e.pattern().zeros();
                e.hessian_mixed(r, &d, &mut h).unwrap();
                let mut hs = e.pattern().zeros();
                e.hessian_deformed_sum(&[r, &d], None, &d, &mut hs).unwrap();
                (w, g, h.val().to_vec(), hs.val().to_vec())
            })
        };
        let one = run(1);
        for t in [2, 3, 4] {
            assert!(
                one == run(t),
                "{}: results differ between 1 and {t} threads",
                case.name
            );
        }
    }
}

/// More elements than one assembly batch (4096), so the pipelined
/// scatter (one batch scattered while the next is evaluated) is exercised
/// without the shared data sets.
#[test]
fn pipelined_assembly_is_bitwise_identical_for_any_thread_count() {
    let (x, faces) = shell_pca::synthetic::icosphere(5);
    assert!(faces.len() > 3 * 4096, "{} faces", faces.len());
    let topology = shell_energy::Topology::new(x.len() / 3, &faces).unwrap();
    let e = ShellEnergy::new(topology, params(&x));
    let refs: Vec<Vec<f64>> = (0..3).map(|k| deform(&x, &faces, 40 + k)).collect();
    let refs: Vec<&[f64]> = refs.iter().map(Vec::as_slice).collect();
    let at = deform(&x, &faces, 50);
    let run = |threads: usize| {
        on_threads(threads, || {
            let mut h = e.pattern().zeros();
            e.hessian_deformed_sum(&refs, None, &at, &mut h).unwrap();
            let mut p = e.pattern().zeros();
            e.hessian_deformed_sum_projected(&refs, None, &at, &mut p)
                .unwrap();
            let mut g = vec![0.0; at.len()];
            e.gradient_deformed_sum(&refs, None, &at, &mut g).unwrap();
            let w = e.energy_sum(&refs, None, &at).unwrap();
            (h.val().to_vec(), p.val().to_vec(), g, w)
        })
    };
    let one = run(1);
    assert!(one.0.iter().any(|v| *v != 0.0));
    for t in [2, 3] {
        assert!(one == run(t), "results differ between 1 and {t} threads");
    }
}

#[test]
fn sums_over_references_equal_the_sum_of_their_terms() {
    for case in all_cases() {
        let x = &case.positions;
        let refs: Vec<Vec<f64>> = (0..3).map(|k| deform(x, &case.faces, 20 + k)).collect();
        let refs: Vec<&[f64]> = refs.iter().map(Vec::as_slice).collect();
        let weights = [0.5, 1.0, 2.0];
        let at = deform(x, &case.faces, 30);
        let e: ShellEnergy = case.energy(params(x));

        let s = e.energy_sum(&refs, Some(&weights), &at).unwrap();
        let direct: f64 = refs
            .iter()
            .zip(weights)
            .map(|(r, w)| w * e.energy(r, &at).unwrap().total)
            .sum();
        assert!((s.total - direct).abs() < 1e-12 * direct);

        let mut g_sum = vec![0.0; x.len()];
        e.gradient_deformed_sum(&refs, Some(&weights), &at, &mut g_sum)
            .unwrap();
        let mut h_sum = e.pattern().zeros();
        e.hessian_deformed_sum(&refs, Some(&weights), &at, &mut h_sum)
            .unwrap();

        let mut g_direct = vec![0.0; x.len()];
        let mut h_direct = vec![0.0; e.pattern().nnz()];
        let mut g = vec![0.0; x.len()];
        let mut h = e.pattern().zeros();
        for (r, w) in refs.iter().zip(weights) {
            e.gradient_deformed(r, &at, &mut g).unwrap();
            e.hessian_deformed(r, &at, &mut h).unwrap();
            g_direct = axpy(&g_direct, w, &g);
            h_direct = axpy(&h_direct, w, h.val());
        }
        assert!(
            norm(&axpy(&g_sum, -1.0, &g_direct)) < 1e-12 * norm(&g_direct),
            "{}",
            case.name
        );
        assert!(
            norm(&axpy(h_sum.val(), -1.0, &h_direct)) < 1e-12 * norm(&h_direct),
            "{}",
            case.name
        );
    }
}

#[test]
fn degenerate_inputs_are_typed_errors() {
    use shell_energy::EnergyError;
    let case = &synthetic_cases()[0];
    let x = &case.positions;
    let e = case.energy(params(x));
    // Collapse face 0 of the reference: its three corners onto one point.
    let f = case.faces[0];
    let mut flat = x.clone();
    for &v in &f[1..] {
        for j in 0..3 {
            flat[3 * v + j] = x[3 * f[0] + j];
        }
    }
    assert!(matches!(
        e.energy(&flat, x),
        Err(EnergyError::DegenerateReferenceFace { face: 0, .. })
    ));
    // As deformed shape: the energy is +∞, the gradient a typed error.
    let w = e.energy(x, &flat).unwrap();
    assert_eq!(w.total, f64::INFINITY);
    let mut g = vec![0.0; x.len()];
    assert!(matches!(
        e.gradient_deformed(x, &flat, &mut g),
        Err(EnergyError::DegenerateDeformedFace { .. })
    ));
    assert!(matches!(
        e.energy(x, &x[..x.len() - 3]),
        Err(EnergyError::WrongLength {
            which: "deformed",
            ..
        })
    ));
    let mut nan = x.clone();
    nan[7] = f64::NAN;
    assert!(matches!(
        e.energy(&nan, x),
        Err(EnergyError::NonFinite { vertex: 2, .. })
    ));
    let other = shell_energy::Topology::new(3, &[[0, 1, 2]]).unwrap();
    let mut wrong = shell_energy::HessianPattern::new(&other).zeros();
    assert!(matches!(
        e.hessian_deformed(x, x, &mut wrong),
        Err(EnergyError::PatternMismatch { .. })
    ));
}

/// Dense copy of an `n x n` sparse matrix.
fn dense(h: &faer::sparse::SparseColMat<usize, f64>) -> DMatrix<f64> {
    DMatrix::from_fn(h.nrows(), h.ncols(), |i, j| {
        h.get(i, j).copied().unwrap_or(0.0)
    })
}

/// Asserts `p` symmetric and positive semi-definite (to round-off);
/// returns its smallest eigenvalue.
fn assert_symmetric_psd(p: &DMatrix<f64>, name: &str) -> f64 {
    assert!((p - p.transpose()).norm() < 1e-12 * p.norm(), "{name}");
    let min = p.clone().symmetric_eigen().eigenvalues.min();
    assert!(
        min > -1e-10 * p.norm(),
        "{name}: smallest eigenvalue {min:e}"
    );
    min
}

#[test]
fn projected_hessian_sum_is_psd_and_exact_at_identity() {
    for case in synthetic_cases() {
        let x = &case.positions;
        let e = case.energy(params(x));
        // Far from a minimum: symmetric and positive semi-definite.
        let refs: Vec<Vec<f64>> = (0..3).map(|k| deform(x, &case.faces, 40 + k)).collect();
        let refs: Vec<&[f64]> = refs.iter().map(Vec::as_slice).collect();
        let mut h = e.pattern().zeros();
        e.hessian_deformed_sum_projected(&refs, None, x, &mut h)
            .unwrap();
        let min = assert_symmetric_psd(&dense(&h), &case.name);
        let mut exact = e.pattern().zeros();
        e.hessian_deformed_sum(&refs, None, x, &mut exact).unwrap();
        assert!(
            dense(&exact).symmetric_eigen().eigenvalues.min() < min,
            "exact is more indefinite"
        );
        // At the reference itself nothing is dropped: projected = exact.
        e.hessian_deformed_sum_projected(&[x], None, x, &mut h)
            .unwrap();
        e.hessian_deformed_sum(&[x], None, x, &mut exact).unwrap();
        let (p, q) = (dense(&h), dense(&exact));
        assert!((&p - &q).norm() < 1e-9 * q.norm(), "{}", case.name);
    }
}

/// The per-element energies the viewer colours by add up to the parts of
/// `W`, and the `_into` variants write the same values into a reused buffer.
#[test]
fn per_element_energies_sum_to_the_energy_parts() {
    for case in all_cases() {
        let e = case.energy(params(&case.positions));
        let d = deform(&case.positions, &case.faces, 11);
        let parts = e.energy(&case.positions, &d).unwrap();
        let faces = e.face_membrane_energies(&case.positions, &d).unwrap();
        let edges = e.edge_bending_energies(&case.positions, &d).unwrap();
        let scale = parts.membrane.abs() + parts.bending.abs() + 1e-300;
        let mem: f64 = faces.iter().sum();
        let bend: f64 = edges.iter().sum();
        assert!(
            (mem - parts.membrane).abs() <= 1e-12 * scale,
            "{}: membrane {mem} vs {}",
            case.name,
            parts.membrane
        );
        assert!(
            (bend - parts.bending).abs() <= 1e-12 * scale,
            "{}: bending {bend} vs {}",
            case.name,
            parts.bending
        );
        // Reused buffers: start with stale, wrongly sized contents.
        let mut face_buf = vec![f64::NAN; 3];
        let mut hinge_buf = vec![f64::NAN; faces.len() + 7];
        e.face_membrane_energies_into(&case.positions, &d, &mut face_buf)
            .unwrap();
        e.hinge_bending_energies_into(&case.positions, &d, &mut hinge_buf)
            .unwrap();
        assert_eq!(face_buf, faces, "{}", case.name);
        assert_eq!(hinge_buf.len(), e.topology().hinges().len());
        for (h, w) in e.topology().hinges().iter().zip(&hinge_buf) {
            assert_eq!(*w, edges[h.edge as usize], "{}", case.name);
        }
        // Densities are the energies over the reference areas.
        let dens = e.face_membrane_densities(&case.positions, &d).unwrap();
        assert!(
            dens.iter()
                .zip(&faces)
                .all(|(a, b)| a.is_finite() && (*a > 0.0) == (*b > 0.0))
        );
    }
}

/// The assembled joint stand-in of the geodesic's projected Newton steps:
/// the `6n x 6n` matrix `[[reference, mixed], [mixedᵀ, deformed]]` is
/// symmetric PSD for a strongly deformed pair and equals the exact joint
/// Hessian (`∂₁²W`, `∂₂²W`, `∂₁∂₂W`) where the two shapes coincide.
#[test]
fn joint_hessian_stand_in_is_psd_and_exact_at_identity() {
    for case in synthetic_cases() {
        let x = &case.positions;
        let n = x.len();
        let e = case.energy(params(x));
        let joint = |r: &DMatrix<f64>, d: &DMatrix<f64>, m: &DMatrix<f64>| {
            let mut j = DMatrix::zeros(2 * n, 2 * n);
            j.view_mut((0, 0), (n, n)).copy_from(r);
            j.view_mut((0, n), (n, n)).copy_from(m);
            j.view_mut((n, 0), (n, n)).copy_from(&m.transpose());
            j.view_mut((n, n), (n, n)).copy_from(d);
            j
        };
        let mut blocks = e.joint_hessian_zeros();
        let y = deform(x, &case.faces, 50);
        e.hessian_joint_projected(x, &y, &mut blocks).unwrap();
        let p = joint(
            &dense(&blocks.reference),
            &dense(&blocks.deformed),
            &dense(&blocks.mixed),
        );
        assert_symmetric_psd(&p, &case.name);
        e.hessian_joint_projected(x, x, &mut blocks).unwrap();
        let mut exact = e.pattern().zeros();
        for (kind, block) in [
            (shell_energy::HessianKind::Reference, &blocks.reference),
            (shell_energy::HessianKind::Deformed, &blocks.deformed),
            (shell_energy::HessianKind::Mixed, &blocks.mixed),
        ] {
            e.hessian(kind, x, x, &mut exact).unwrap();
            let (a, b) = (dense(block), dense(&exact));
            assert!((&a - &b).norm() < 1e-9 * b.norm(), "{} {kind:?}", case.name);
        }
    }
}

#[test]
fn the_middle_hessian_of_a_path_is_the_sum_of_its_two_terms() {
    for case in all_cases() {
        let x = &case.positions;
        let previous = deform(x, &case.faces, 60);
        let next = deform(x, &case.faces, 61);
        let e: ShellEnergy = case.energy(params(x));
        let mut middle = e.pattern().zeros();
        e.hessian_middle(&previous, x, &next, &mut middle).unwrap();
        let mut h = e.pattern().zeros();
        e.hessian_deformed(&previous, x, &mut h).unwrap();
        let mut sum = h.val().to_vec();
        e.hessian_reference(x, &next, &mut h).unwrap();
        sum = axpy(&sum, 1.0, h.val());
        assert!(
            norm(&axpy(middle.val(), -1.0, &sum)) < 1e-12 * norm(&sum),
            "{}",
            case.name
        );
    }
}

#[test]
fn the_middle_gradient_of_a_path_is_the_sum_of_its_two_terms() {
    for case in all_cases() {
        let x = &case.positions;
        let previous = deform(x, &case.faces, 62);
        let next = deform(x, &case.faces, 63);
        let e: ShellEnergy = case.energy(params(x));
        // Stale entries in `out` are overwritten.
        let mut middle = vec![1.0; x.len()];
        e.gradient_middle(&previous, x, &next, &mut middle).unwrap();
        let (mut before, mut after) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        e.gradient_deformed(&previous, x, &mut before).unwrap();
        e.gradient_reference(x, &next, &mut after).unwrap();
        let sum = axpy(&before, 1.0, &after);
        assert!(norm(&sum) > 0.0, "{}", case.name);
        assert!(
            norm(&axpy(&middle, -1.0, &sum)) < 1e-12 * norm(&sum),
            "{}",
            case.name
        );
    }
}

/// The value-only entry points (`hessian_values`, `hessian_middle_values`,
/// `hessian_joint_projected_values`) write the same bits as the matrix
/// ones into arrays with stale values, and refuse arrays of another
/// length with a typed error.
#[test]
fn value_only_hessians_equal_the_matrix_ones() {
    use shell_energy::{EnergyError, HessianKind, JointHessianValues};
    for case in synthetic_cases() {
        let x = &case.positions;
        let e = case.energy(params(x));
        let (y, z) = (deform(x, &case.faces, 7), deform(x, &case.faces, 8));
        let nnz = e.pattern().nnz();
        let stale = || vec![f64::NAN; nnz];
        let mut m = e.pattern().zeros();
        for kind in [
            HessianKind::Reference,
            HessianKind::Deformed,
            HessianKind::Mixed,
        ] {
            e.hessian(kind, x, &y, &mut m).unwrap();
            let mut v = stale();
            e.hessian_values(kind, x, &y, &mut v).unwrap();
            assert_eq!(v, m.val(), "{} {kind:?}", case.name);
        }
        e.hessian_middle(x, &y, &z, &mut m).unwrap();
        let mut v = stale();
        e.hessian_middle_values(x, &y, &z, &mut v).unwrap();
        assert_eq!(v, m.val(), "{} middle", case.name);
        let mut blocks = e.joint_hessian_zeros();
        e.hessian_joint_projected(x, &y, &mut blocks).unwrap();
        let (mut r, mut d, mut mx) = (stale(), stale(), stale());
        e.hessian_joint_projected_values(
            x,
            &y,
            JointHessianValues {
                reference: &mut r,
                deformed: &mut d,
                mixed: &mut mx,
            },
        )
        .unwrap();
        assert_eq!(r, blocks.reference.val(), "{} joint reference", case.name);
        assert_eq!(d, blocks.deformed.val(), "{} joint deformed", case.name);
        assert_eq!(mx, blocks.mixed.val(), "{} joint mixed", case.name);
        let mut short = vec![0.0; nnz - 1];
        let mismatch = |r: Result<(), EnergyError>| {
            assert!(
                matches!(r, Err(EnergyError::PatternMismatch { .. })),
                "{}: {r:?}",
                case.name
            )
        };
        mismatch(e.hessian_values(HessianKind::Deformed, x, &y, &mut short));
        mismatch(e.hessian_middle_values(x, &y, &z, &mut short));
        let (mut a, mut b) = (stale(), stale());
        mismatch(e.hessian_joint_projected_values(
            x,
            &y,
            JointHessianValues {
                reference: &mut a,
                deformed: &mut b,
                mixed: &mut short,
            },
        ));
    }
}
