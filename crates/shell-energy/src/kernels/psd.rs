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

#[cfg(test)]
mod tests {
    use super::*;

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
