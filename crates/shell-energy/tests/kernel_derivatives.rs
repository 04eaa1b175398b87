//! Every per-element derivative against central finite differences, at
//! random, strongly nonlinear configurations (seeded).
//!
//! For each check the error is minimised over a sweep of step sizes and
//! asserted relative to the size of the derivative: a wrong term (missing
//! factor, sign, transposed block) gives errors of order 1, round-off and
//! truncation give ~1e-8.

use nalgebra::{DMatrix, DVector, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use shell_energy::kernels::{BendingKernel, MembraneKernel};

const STEPS: [f64; 5] = [1e-3, 3e-4, 1e-4, 3e-5, 1e-5];
const TOL: f64 = 1e-6;

fn random_point(rng: &mut StdRng, scale: f64) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    ) * scale
}

fn to_vec<const V: usize>(x: &[Vector3<f64>; V]) -> DVector<f64> {
    DVector::from_iterator(3 * V, x.iter().flat_map(|p| p.iter().copied()))
}

fn from_vec<const V: usize>(v: &DVector<f64>) -> [Vector3<f64>; V] {
    std::array::from_fn(|k| Vector3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]))
}

/// Best relative error over the step sweep of the central difference of
/// `f` at `x` against `analytic` (a gradient).
fn check_gradient(
    name: &str,
    x: &DVector<f64>,
    f: impl Fn(&DVector<f64>) -> f64,
    analytic: &DVector<f64>,
) {
    let scale = analytic.norm().max(1e-12);
    let best = STEPS
        .iter()
        .map(|&h| {
            let fd = DVector::from_fn(x.len(), |i, _| {
                let mut p = x.clone();
                let mut m = x.clone();
                p[i] += h;
                m[i] -= h;
                (f(&p) - f(&m)) / (2.0 * h)
            });
            (fd - analytic).norm() / scale
        })
        .fold(f64::INFINITY, f64::min);
    assert!(best < TOL, "{name}: relative FD error {best:e}");
}

/// As [`check_gradient`] for a matrix of derivatives of a vector function
/// (`∂g_r/∂x_c` in entry `(r, c)`).
fn check_jacobian(
    name: &str,
    x: &DVector<f64>,
    g: impl Fn(&DVector<f64>) -> DVector<f64>,
    analytic: &DMatrix<f64>,
) {
    let scale = analytic.norm().max(1e-12);
    let best = STEPS
        .iter()
        .map(|&h| {
            let mut fd = DMatrix::zeros(analytic.nrows(), x.len());
            for c in 0..x.len() {
                let mut p = x.clone();
                let mut m = x.clone();
                p[c] += h;
                m[c] -= h;
                fd.set_column(c, &((g(&p) - g(&m)) / (2.0 * h)));
            }
            (fd - analytic).norm() / scale
        })
        .fold(f64::INFINITY, f64::min);
    assert!(best < TOL, "{name}: relative FD error {best:e}");
}

fn dm<const N: usize>(m: &nalgebra::SMatrix<f64, N, N>) -> DMatrix<f64> {
    DMatrix::from_column_slice(N, N, m.as_slice())
}

fn dv<const N: usize>(v: &nalgebra::SVector<f64, N>) -> DVector<f64> {
    DVector::from_column_slice(v.as_slice())
}

/// Twice the area above 0.3: far from degenerate.
fn face_is_fat(q: &[Vector3<f64>; 3]) -> bool {
    (q[1] - q[0]).cross(&(q[2] - q[0])).norm() > 0.3
}

/// Both wings with twice their area above 0.2.
fn hinge_is_fat(q: &[Vector3<f64>; 4]) -> bool {
    let e = q[1] - q[0];
    e.cross(&(q[2] - q[0])).norm() > 0.2 && (q[3] - q[0]).cross(&e).norm() > 0.2
}

/// `(previous, middle, next)` of a path through a random element: a
/// random pair `(middle, previous)` and a second strong deformation of
/// `middle`, each far from degenerate.
fn random_triple<const V: usize>(
    rng: &mut StdRng,
    pair: impl Fn(&mut StdRng) -> ([Vector3<f64>; V], [Vector3<f64>; V]),
    fat: impl Fn(&[Vector3<f64>; V]) -> bool,
) -> [[Vector3<f64>; V]; 3] {
    let (middle, previous) = pair(rng);
    loop {
        let next: [Vector3<f64>; V] = std::array::from_fn(|k| middle[k] + random_point(rng, 0.35));
        if fat(&next) {
            return [previous, middle, next];
        }
    }
}

/// A random triangle and a strong random deformation of it.
fn random_face(rng: &mut StdRng) -> ([Vector3<f64>; 3], [Vector3<f64>; 3]) {
    loop {
        let r: [Vector3<f64>; 3] = std::array::from_fn(|_| random_point(rng, 1.0));
        let d: [Vector3<f64>; 3] = std::array::from_fn(|k| r[k] + random_point(rng, 0.4));
        if face_is_fat(&r) && face_is_fat(&d) {
            return (r, d);
        }
    }
}

/// A random hinge (two triangles on the edge x0-x1, wings on either side)
/// and a strong random deformation of it.
fn random_hinge(rng: &mut StdRng) -> ([Vector3<f64>; 4], [Vector3<f64>; 4]) {
    loop {
        let x0 = random_point(rng, 0.3);
        let x1 = x0 + Vector3::new(1.0, 0.0, 0.0) + random_point(rng, 0.3);
        let x2 = x0 + Vector3::new(0.5, 0.8, 0.0) + random_point(rng, 0.3);
        let x3 = x0 + Vector3::new(0.5, -0.8, 0.0) + random_point(rng, 0.3);
        let r = [x0, x1, x2, x3];
        let d: [Vector3<f64>; 4] = std::array::from_fn(|k| r[k] + random_point(rng, 0.35));
        if hinge_is_fat(&r) && hinge_is_fat(&d) {
            return (r, d);
        }
    }
}

/// Checks value, both gradients and the three Hessians of kernel `$k` at
/// `($r, $d)` against finite differences, and `evaluate_all` against the
/// single-purpose methods (the same code for both kernels).
macro_rules! check_kernel {
    ($name:expr, $k:expr, $r:expr, $d:expr) => {{
        let (k, r, d, n) = (&$k, &$r, &$d, $name);
        let (rv, dvv) = (to_vec(r), to_vec(d));
        let all = k.evaluate_all(r, d);
        assert!((all.value - k.energy(r, d)).abs() <= 1e-12 * all.value.abs().max(1.0));
        check_gradient(
            &format!("{n} ∂₂W"),
            &dvv,
            |x| k.energy(r, &from_vec(x)),
            &dv(&k.gradient_deformed(r, d)),
        );
        check_gradient(
            &format!("{n} ∂₁W"),
            &rv,
            |x| k.energy(&from_vec(x), d),
            &dv(&k.gradient_reference(r, d)),
        );
        check_jacobian(
            &format!("{n} ∂₂²W"),
            &dvv,
            |x| dv(&k.gradient_deformed(r, &from_vec(x))),
            &dm(&k.hessian_deformed(r, d)),
        );
        check_jacobian(
            &format!("{n} ∂₁²W"),
            &rv,
            |x| dv(&k.gradient_reference(&from_vec(x), d)),
            &dm(&k.hessian_reference(r, d)),
        );
        // Mixed: entry (a, b) = ∂/∂X̄_a of ∂W/∂X_b, i.e. the Jacobian of
        // the deformed gradient with respect to the reference, transposed.
        check_jacobian(
            &format!("{n} ∂₁∂₂W"),
            &rv,
            |x| dv(&k.gradient_deformed(&from_vec(x), d)),
            &dm(&k.hessian_mixed(r, d)).transpose(),
        );
        assert!((all.grad_deformed - k.gradient_deformed(r, d)).norm() < 1e-10);
        assert!((all.grad_reference - k.gradient_reference(r, d)).norm() < 1e-10);
        assert!((all.hess_deformed - k.hessian_deformed(r, d)).norm() < 1e-10);
        assert!((all.hess_reference - k.hessian_reference(r, d)).norm() < 1e-10);
        assert!((all.hess_mixed - k.hessian_mixed(r, d)).norm() < 1e-10);
    }};
}

#[test]
fn membrane_derivatives_match_finite_differences() {
    let mut rng = StdRng::seed_from_u64(2);
    for (mu, lambda) in [(1.0, 1.0), (0.7, 2.5)] {
        let k = MembraneKernel { mu, lambda };
        for trial in 0..20 {
            let (r, d) = random_face(&mut rng);
            check_kernel!(format!("membrane trial {trial}"), k, r, d);
        }
    }
}

#[test]
fn bending_derivatives_match_finite_differences() {
    let mut rng = StdRng::seed_from_u64(3);
    for trial in 0..30 {
        let (r, d) = random_hinge(&mut rng);
        check_kernel!(format!("bending trial {trial}"), BendingKernel, r, d);
    }
}

/// The middle shape's block `∂₂²W[p, m] + ∂₁²W[m, n]` of a path, for both
/// kernels: against finite differences of the two gradients' sum, and equal
/// to the sum of the single-purpose Hessians; and its gradient
/// `∂₂W[p, m] + ∂₁W[m, n]` against finite differences of the two
/// energies' sum, and equal to the sum of the single-purpose gradients.
macro_rules! check_middle {
    ($name:expr, $k:expr, $t:expr) => {{
        let (k, [p, m, n], name) = (&$k, $t, $name);
        let analytic = k.hessian_middle(&p, &m, &n);
        check_jacobian(
            &format!("{name} ∂₂²W[p, m] + ∂₁²W[m, n]"),
            &to_vec(&m),
            |x| {
                let y = from_vec(x);
                dv(&k.gradient_deformed(&p, &y)) + dv(&k.gradient_reference(&y, &n))
            },
            &dm(&analytic),
        );
        let gradient = k.gradient_middle(&p, &m, &n);
        check_gradient(
            &format!("{name} ∂₂W[p, m] + ∂₁W[m, n]"),
            &to_vec(&m),
            |x| {
                let y = from_vec(x);
                k.energy(&p, &y) + k.energy(&y, &n)
            },
            &dv(&gradient),
        );
        let sum = k.gradient_deformed(&p, &m) + k.gradient_reference(&m, &n);
        assert!(
            (gradient - sum).norm() <= 1e-12 * sum.norm(),
            "{name}: middle gradient differs from the sum of its two terms"
        );
        let sum = k.hessian_deformed(&p, &m) + k.hessian_reference(&m, &n);
        assert!(
            (analytic - sum).norm() <= 1e-12 * sum.norm(),
            "{name}: middle block differs from the sum of its two terms"
        );
    }};
}

#[test]
fn middle_shape_gradients_and_hessians_match_finite_differences() {
    let mut rng = StdRng::seed_from_u64(4);
    for trial in 0..20 {
        let t = random_triple(&mut rng, random_face, face_is_fat);
        check_middle!(
            format!("membrane trial {trial}"),
            MembraneKernel {
                mu: 0.7,
                lambda: 2.5
            },
            t
        );
        let t = random_triple(&mut rng, random_hinge, hinge_is_fat);
        check_middle!(format!("bending trial {trial}"), BendingKernel, t);
    }
}

#[test]
fn dihedral_angle_sign_and_range() {
    use shell_energy::kernels::hinge_dihedral_angle;
    let x0 = Vector3::new(0.0, 0.0, 0.0);
    let x1 = Vector3::new(1.0, 0.0, 0.0);
    let x2 = Vector3::new(0.5, 1.0, 0.0);
    for &phi in &[0.0f64, 0.3, 1.0, 2.0, 3.0, -0.3, -2.5] {
        // x3 rotated about the edge by phi away from the flat position.
        let x3 = Vector3::new(0.5, -phi.cos(), -phi.sin());
        let theta = hinge_dihedral_angle(&[x0, x1, x2, x3]);
        assert!(
            (theta.abs() - phi.abs()).abs() < 1e-12,
            "phi {phi} theta {theta}"
        );
        if phi != 0.0 {
            // Same magnitude; the sign flips with the folding direction.
            let mirrored = Vector3::new(0.5, -phi.cos(), phi.sin());
            let t2 = hinge_dihedral_angle(&[x0, x1, x2, mirrored]);
            assert!((t2 + theta).abs() < 1e-12);
        }
    }
}

/// The `2N x 2N` joint matrix `[[reference, mixed], [mixedᵀ, deformed]]`.
fn joint<const N: usize>(j: &shell_energy::kernels::JointHessian<N>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(2 * N, 2 * N);
    m.view_mut((0, 0), (N, N)).copy_from(&dm(&j.reference));
    m.view_mut((0, N), (N, N)).copy_from(&dm(&j.mixed));
    m.view_mut((N, 0), (N, N))
        .copy_from(&dm(&j.mixed).transpose());
    m.view_mut((N, N), (N, N)).copy_from(&dm(&j.deformed));
    m
}

/// The exact joint Hessian from `evaluate_all`.
fn exact_joint<const N: usize>(d: &shell_energy::kernels::ElementDerivatives<N>) -> DMatrix<f64> {
    joint(&shell_energy::kernels::JointHessian {
        reference: d.hess_reference,
        deformed: d.hess_deformed,
        mixed: d.hess_mixed,
    })
}

fn min_eigenvalue(m: &DMatrix<f64>) -> f64 {
    m.clone().symmetric_eigen().eigenvalues.min()
}

/// `q` moved by a random rotation and translation.
fn rigidly_moved<const V: usize>(rng: &mut StdRng, q: &[Vector3<f64>; V]) -> [Vector3<f64>; V] {
    let axis = nalgebra::Unit::new_normalize(random_point(rng, 1.0));
    let rotation = nalgebra::Rotation3::from_axis_angle(&axis, rng.random_range(-3.0..3.0));
    let shift = random_point(rng, 2.0);
    q.map(|p| rotation * p + shift)
}

/// The membrane's joint stand-in (geodesic projected Newton) is PSD, only
/// adds to the exact joint Hessian (stand-in − exact is PSD: it clamps
/// negative parts and drops nothing), and equals it where the deformed
/// face is a rigid motion of the reference.
#[test]
fn membrane_joint_stand_in_is_psd_above_the_exact_hessian_and_exact_at_rest() {
    let mut rng = StdRng::seed_from_u64(31);
    let k = MembraneKernel {
        mu: 1.0,
        lambda: 1.0,
    };
    let mut indefinite = 0;
    for _ in 0..300 {
        let (r, d) = random_face(&mut rng);
        let stand_in = joint(&k.hessian_joint_projected(&r, &d));
        let exact = exact_joint(&k.evaluate_all(&r, &d));
        let scale = exact.norm();
        assert!((&stand_in - stand_in.transpose()).norm() < 1e-12 * scale);
        assert!(min_eigenvalue(&stand_in) > -1e-10 * scale);
        assert!(min_eigenvalue(&(&stand_in - &exact)) > -1e-10 * scale);
        if min_eigenvalue(&exact) < -1e-6 * scale {
            indefinite += 1;
        }
        let moved = rigidly_moved(&mut rng, &r);
        let at_rest = joint(&k.hessian_joint_projected(&r, &moved));
        let exact_at_rest = exact_joint(&k.evaluate_all(&r, &moved));
        assert!(
            (&at_rest - &exact_at_rest).norm() < 1e-9 * exact_at_rest.norm(),
            "at rest: {:e}",
            (&at_rest - &exact_at_rest).norm() / exact_at_rest.norm()
        );
    }
    assert!(
        indefinite > 30,
        "only {indefinite} of 300 exact Hessians indefinite"
    );
}

/// The bending joint stand-in is `2 w̄ ∇(θ̄ − θ)∇(θ̄ − θ)ᵀ` with the gradient
/// taken by central differences of the two dihedral angles, PSD of rank
/// one, and the exact joint Hessian where the hinge keeps its angle.
#[test]
fn bending_joint_stand_in_is_the_gauss_newton_part_and_exact_at_rest() {
    use shell_energy::kernels::hinge_dihedral_angle;
    let mut rng = StdRng::seed_from_u64(32);
    let k = BendingKernel;
    for _ in 0..100 {
        let (r, d) = random_hinge(&mut rng);
        let stand_in = joint(&k.hessian_joint_gauss_newton(&r, &d));
        let (_, w) = k.reference_angle_and_weight(&r);
        let x = DVector::from_iterator(24, to_vec(&r).iter().chain(to_vec(&d).iter()).copied());
        let delta = |x: &DVector<f64>| {
            let r: [Vector3<f64>; 4] = from_vec(&x.rows(0, 12).into_owned());
            let d: [Vector3<f64>; 4] = from_vec(&x.rows(12, 12).into_owned());
            hinge_dihedral_angle(&r) - hinge_dihedral_angle(&d)
        };
        let h = 1e-6;
        let g = DVector::from_fn(24, |i, _| {
            let (mut p, mut m) = (x.clone(), x.clone());
            p[i] += h;
            m[i] -= h;
            (delta(&p) - delta(&m)) / (2.0 * h)
        });
        let expected = &g * g.transpose() * (2.0 * w);
        assert!(
            (&stand_in - &expected).norm() < 1e-6 * expected.norm(),
            "{:e}",
            (&stand_in - &expected).norm() / expected.norm()
        );
        let eig = stand_in.clone().symmetric_eigen().eigenvalues;
        let scale = stand_in.norm();
        assert!(eig.iter().all(|&l| l > -1e-10 * scale));
        assert_eq!(eig.iter().filter(|&&l| l > 1e-10 * scale).count(), 1);
        let moved = rigidly_moved(&mut rng, &r);
        let at_rest = joint(&k.hessian_joint_gauss_newton(&r, &moved));
        let exact = exact_joint(&k.evaluate_all(&r, &moved));
        assert!((&at_rest - &exact).norm() < 1e-8 * exact.norm());
    }
}

/// Folding one wing of a hinge all the way round: the dihedral angle's
/// principal value jumps by 2π where the hinge lies folded flat, the
/// bending energy (with `θ̄ − θ` reduced to `(−π, π]`) does not.
#[test]
fn bending_energy_is_continuous_through_a_flat_fold() {
    use shell_energy::kernels::hinge_dihedral_angle;
    let wing = |phi: f64| Vector3::new(0.5, -phi.cos(), phi.sin());
    let base = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.5, 1.0, 0.0),
    ];
    let hinge = |phi: f64| [base[0], base[1], base[2], wing(phi)];
    let reference = hinge(2.8);
    let steps = 4000;
    let (mut jumps, mut largest_step, mut largest) = (0, 0.0f64, 0.0f64);
    let mut last: Option<(f64, f64)> = None;
    for k in 0..steps {
        let phi = 0.05 + (std::f64::consts::TAU - 0.1) * k as f64 / steps as f64;
        let x = hinge(phi);
        let (theta, w) = (
            hinge_dihedral_angle(&x),
            BendingKernel.energy(&reference, &x),
        );
        if let Some((t0, w0)) = last {
            if (theta - t0).abs() > 3.0 {
                jumps += 1;
            }
            largest_step = largest_step.max((w - w0).abs());
        }
        largest = largest.max(w);
        last = Some((theta, w));
    }
    assert_eq!(jumps, 1, "the sweep passes the flat fold once");
    assert!(
        largest_step < 1e-2 * largest,
        "energy jumps by {largest_step:e} of at most {largest:e}"
    );
}
