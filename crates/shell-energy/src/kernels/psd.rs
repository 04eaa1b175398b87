//! Projection of element Hessians onto the positive semi-definite cone
//! (`V max(Λ, 0) Vᵀ`, the nearest PSD matrix in the Frobenius norm), for
//! projected-Newton steps far from a minimum.

use nalgebra::SMatrix;

macro_rules! projector {
    ($name:ident, $n:literal) => {
        /// The nearest positive semi-definite matrix to the symmetric `m`.
        pub fn $name(m: &SMatrix<f64, $n, $n>) -> SMatrix<f64, $n, $n> {
            let eig = m.symmetric_eigen();
            if eig.eigenvalues.iter().all(|&l| l >= 0.0) {
                return *m;
            }
            let clamped = eig.eigenvalues.map(|l| l.max(0.0));
            eig.eigenvectors
                * SMatrix::<f64, $n, $n>::from_diagonal(&clamped)
                * eig.eigenvectors.transpose()
        }
    };
}

projector!(project_psd_9, 9);
projector!(project_psd_6, 6);
#[cfg(test)]
projector!(project_psd_2_by_eigen, 2);

/// The nearest positive semi-definite matrix to the symmetric 2x2 `m`, in
/// closed form (the same as the general projector's `V max(Λ, 0) Vᵀ`,
/// without its iterative eigensolver: two of these per face in every
/// projected joint membrane Hessian). With eigenvalues
/// `λ± = (a + c)/2 ± √(((a − c)/2)² + b²)` of `m = [[a, b], [b, c]]`: `m`
/// itself when `λ− ≥ 0`, zero when `λ+ ≤ 0`, else
/// `λ+ v vᵀ = λ+ (m − λ− I) / (λ+ − λ−)`.
pub fn project_psd_2(m: &SMatrix<f64, 2, 2>) -> SMatrix<f64, 2, 2> {
    let (a, b, c) = (m[(0, 0)], 0.5 * (m[(0, 1)] + m[(1, 0)]), m[(1, 1)]);
    let mean = 0.5 * (a + c);
    let radius = (0.5 * (a - c)).hypot(b);
    let (upper, lower) = (mean + radius, mean - radius);
    if lower >= 0.0 {
        return *m;
    }
    if upper <= 0.0 {
        return SMatrix::zeros();
    }
    let shifted = SMatrix::<f64, 2, 2>::new(a - lower, b, b, c - lower);
    shifted * (upper / (upper - lower))
}

/// Orthonormal basis (9x6) of the triangle DOFs orthogonal to the three
/// translations, DOF order `[x0, y0, z0, x1, …, z2]`: columns `u_j ⊗ e_c`
/// with `u_1 = (1, −1, 0)/√2`, `u_2 = (1, 1, −2)/√6`.
fn translation_free_basis() -> SMatrix<f64, 9, 6> {
    let u = [
        [1.0 / 2f64.sqrt(), -1.0 / 2f64.sqrt(), 0.0],
        [1.0 / 6f64.sqrt(), 1.0 / 6f64.sqrt(), -2.0 / 6f64.sqrt()],
    ];
    let mut q = SMatrix::<f64, 9, 6>::zeros();
    for (j, uj) in u.iter().enumerate() {
        for (v, &w) in uj.iter().enumerate() {
            for c in 0..3 {
                q[(3 * v + c, 3 * j + c)] = w;
            }
        }
    }
    q
}

/// [`project_psd_9`] for a 9x9 triangle matrix that vanishes on the three
/// translations (every row sums to zero per coordinate, as the Hessian of
/// any energy of the edge vectors does): with `Q` an orthonormal basis of
/// the translation-free DOFs, `M = Q (QᵀMQ) Qᵀ`, so the nearest PSD matrix
/// is `Q P₆ Qᵀ` with `P₆` the projection of the 6x6 `QᵀMQ`. The same
/// result as `project_psd_9(m)` for such matrices at about a third of the
/// cost of the eigendecomposition.
pub fn project_psd_9_translation_free(m: &SMatrix<f64, 9, 9>) -> SMatrix<f64, 9, 9> {
    let q = translation_free_basis();
    let reduced = q.transpose() * m * q;
    let reduced = 0.5 * (reduced + reduced.transpose());
    q * project_psd_6(&reduced) * q.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn translation_free_projection_equals_the_full_one() {
        // M = Sᵀ A S for edge differences S (6x9) and symmetric indefinite
        // A: a translation-invariant triangle matrix.
        let mut s = SMatrix::<f64, 6, 9>::zeros();
        for c in 0..3 {
            s[(c, c)] = -1.0;
            s[(c, 3 + c)] = 1.0;
            s[(3 + c, c)] = -1.0;
            s[(3 + c, 6 + c)] = 1.0;
        }
        let mut clamped = 0;
        for seed in 0..20 {
            let a = SMatrix::<f64, 6, 6>::from_fn(|r, c| {
                (((r * 7 + c * 3 + seed * 5) % 11) as f64 - 5.0) * (1.0 + seed as f64 * 0.1)
            });
            let m = s.transpose() * (a + a.transpose()) * s;
            let full = project_psd_9(&m);
            let fast = project_psd_9_translation_free(&m);
            assert!(
                (full - fast).norm() <= 1e-12 * m.norm(),
                "seed {seed}: {:e}",
                (full - fast).norm()
            );
            if (full - m).norm() > 1e-6 * m.norm() {
                clamped += 1;
            }
        }
        assert!(clamped >= 10, "only {clamped} indefinite cases");
    }

    #[test]
    fn the_closed_form_2x2_projection_is_the_eigen_one() {
        let mut seed = 11u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut kinds = [0usize; 3];
        for i in 0..300 {
            let scale = 10f64.powi(i % 7 - 3);
            let (a, b, c) = (next() * scale, next() * scale, next() * scale);
            let m = SMatrix::<f64, 2, 2>::new(a, b, b, c);
            let closed = project_psd_2(&m);
            let eigen = project_psd_2_by_eigen(&m);
            assert!(
                (closed - eigen).norm() <= 1e-12 * m.norm(),
                "{m:?}: {closed:?} vs {eigen:?}"
            );
            let negative = m
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .filter(|&&l| l < 0.0)
                .count();
            kinds[negative] += 1;
        }
        // Definite, indefinite and negative definite cases all met.
        assert!(kinds.iter().all(|&k| k >= 30), "{kinds:?}");
        // Repeated eigenvalues: a multiple of the identity either side.
        let i2 = SMatrix::<f64, 2, 2>::identity();
        assert_eq!(project_psd_2(&(2.0 * i2)), 2.0 * i2);
        assert_eq!(project_psd_2(&(-2.0 * i2)), SMatrix::<f64, 2, 2>::zeros());
    }

    #[test]
    fn projection_is_psd_and_keeps_psd_matrices() {
        let a = SMatrix::<f64, 9, 9>::from_fn(|r, c| ((r * 5 + c * 3) % 7) as f64 - 3.0);
        let sym = a + a.transpose();
        let p = project_psd_9(&sym);
        assert!(p.symmetric_eigen().eigenvalues.iter().all(|&l| l > -1e-12));
        let psd = a * a.transpose();
        assert!((project_psd_9(&psd) - psd).norm() < 1e-12 * psd.norm());
        // Positive part only: p − sym is PSD too (what was removed is ≤ 0).
        assert!(
            (p - sym)
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .all(|&l| l > -1e-10)
        );
    }
}
