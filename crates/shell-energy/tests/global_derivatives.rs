//! Assembled derivatives of the whole-mesh energy against central finite
//! differences along random directions, on synthetic meshes (closed, one
//! boundary, two boundaries) and real meshes, at strongly nonlinear
//! deformations. Errors are minimised over a step sweep and asserted
//! relative to the derivative's size.

mod common;

use common::*;
use shell_energy::{HessianKind, ShellEnergy, ShellParams};

const TOL: f64 = 1e-6;

fn steps(scale: f64) -> [f64; 5] {
    [1e-2, 3e-3, 1e-3, 3e-4, 1e-4].map(|s| s * scale)
}

fn total(e: &ShellEnergy, r: &[f64], d: &[f64]) -> f64 {
    e.energy(r, d).unwrap().total
}

fn grad(e: &ShellEnergy, r: &[f64], d: &[f64], deformed: bool) -> Vec<f64> {
    let mut g = vec![0.0; r.len()];
    if deformed {
        e.gradient_deformed(r, d, &mut g).unwrap();
    } else {
        e.gradient_reference(r, d, &mut g).unwrap();
    }
    g
}

/// Best relative error of `(f(x+hv) − f(x−hv))/2h` against `expected`.
fn best_error(scale: f64, expected: &[f64], f: impl Fn(f64) -> (Vec<f64>, Vec<f64>)) -> f64 {
    let size = norm(expected).max(1e-300);
    steps(scale)
        .iter()
        .map(|&h| {
            let (p, m) = f(h);
            let fd: Vec<f64> = p.iter().zip(&m).map(|(p, m)| (p - m) / (2.0 * h)).collect();
            norm(&axpy(&fd, -1.0, expected)) / size
        })
        .fold(f64::INFINITY, f64::min)
}

fn check_case(case: &Case) {
    let reference = &case.positions;
    let deformed = deform(reference, &case.faces, 7);
    let h = mean_edge_length(reference, &case.faces);
    let diag = shell_energy::geometry::bounding_box_diagonal(reference);
    let e = case.energy(ShellParams {
        mu: 0.8,
        lambda: 1.7,
        bending_weight: 1e-2 * diag * diag,
    });
    let mut hess = e.pattern().zeros();
    for seed in 0..2 {
        let v = random_direction(reference.len(), 100 + seed);
        let name = &case.name;

        // ∂₂W and ∂₁W: directional derivative.
        for deformed_arg in [true, false] {
            let g = grad(&e, reference, &deformed, deformed_arg);
            let err = best_error(h, &[dot(&g, &v)], |t| {
                let (p, m) = if deformed_arg {
                    (
                        total(&e, reference, &axpy(&deformed, t, &v)),
                        total(&e, reference, &axpy(&deformed, -t, &v)),
                    )
                } else {
                    (
                        total(&e, &axpy(reference, t, &v), &deformed),
                        total(&e, &axpy(reference, -t, &v), &deformed),
                    )
                };
                (vec![p], vec![m])
            });
            let which = if deformed_arg { "∂₂W" } else { "∂₁W" };
            assert!(err < TOL, "{name} {which}: error {err:e}");
        }

        // Hessians: H v against the difference of gradients.
        for kind in [
            HessianKind::Deformed,
            HessianKind::Reference,
            HessianKind::Mixed,
        ] {
            e.hessian(kind, reference, &deformed, &mut hess).unwrap();
            let (expected, err) = match kind {
                // d/dt ∂₂W[X̄, X + tv] = ∂₂²W v
                HessianKind::Deformed => {
                    let hv = matvec(&hess, &v);
                    let err = best_error(h, &hv, |t| {
                        (
                            grad(&e, reference, &axpy(&deformed, t, &v), true),
                            grad(&e, reference, &axpy(&deformed, -t, &v), true),
                        )
                    });
                    (hv, err)
                }
                HessianKind::Reference => {
                    let hv = matvec(&hess, &v);
                    let err = best_error(h, &hv, |t| {
                        (
                            grad(&e, &axpy(reference, t, &v), &deformed, false),
                            grad(&e, &axpy(reference, -t, &v), &deformed, false),
                        )
                    });
                    (hv, err)
                }
                // d/dt ∂₂W[X̄ + tv, X] = (∂₁∂₂W)ᵀ v (rows of the mixed block
                // are reference DOFs).
                HessianKind::Mixed => {
                    let hv = matvec_t(&hess, &v);
                    let err = best_error(h, &hv, |t| {
                        (
                            grad(&e, &axpy(reference, t, &v), &deformed, true),
                            grad(&e, &axpy(reference, -t, &v), &deformed, true),
                        )
                    });
                    (hv, err)
                }
            };
            assert!(norm(&expected) > 0.0);
            assert!(err < TOL, "{name} {kind:?} Hessian: error {err:e}");
        }
        // The mixed block also gives d/dt ∂₁W[X̄, X + tv] = (∂₁∂₂W) v.
        e.hessian_mixed(reference, &deformed, &mut hess).unwrap();
        let hv = matvec(&hess, &v);
        let err = best_error(h, &hv, |t| {
            (
                grad(&e, reference, &axpy(&deformed, t, &v), false),
                grad(&e, reference, &axpy(&deformed, -t, &v), false),
            )
        });
        assert!(err < TOL, "{name} mixed (other side): error {err:e}");
    }
}

#[test]
fn assembled_derivatives_match_finite_differences_on_synthetic_meshes() {
    for case in synthetic_cases() {
        check_case(&case);
    }
}

#[test]
fn assembled_derivatives_match_finite_differences_on_real_meshes() {
    for case in real_cases() {
        check_case(&case);
    }
}
