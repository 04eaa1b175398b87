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
projector!(project_psd_2, 2);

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
