//! From edge-vector variables to vertex variables.
//!
//! Both kernels are written in *edge vectors* relative to the element's first
//! vertex, `E = [x1 - x0, x2 - x0, ...]` (`k` vectors, `3k` scalars). With
//! `X = [x0, x1, ..., xk]` (`3(k+1)` scalars) this is the linear map `E = S X`,
//! `S = [-1 1 0 ..; -1 0 1 ..; ...] ⊗ I3`, so `∇_X = Sᵀ ∇_E` and
//! `∇²_X = Sᵀ ∇²_E S` (also for a mixed block: the same `S` on both sides).
//! The functions here apply `Sᵀ · S` without forming `S`.

use nalgebra::{SMatrix, SVector};

/// `Sᵀ g` for a gradient `g` in `K` edge vectors (`KE = 3K` entries); returns
/// the `KV = 3(K+1)` entries in vertex order `[x0, x1, ..., xK]`.
pub(crate) fn spread_gradient<const KE: usize, const KV: usize>(
    g: &SVector<f64, KE>,
) -> SVector<f64, KV> {
    debug_assert_eq!(KV, KE + 3);
    let mut out = SVector::<f64, KV>::zeros();
    for r in 0..KE {
        out[r + 3] = g[r];
        out[r % 3] -= g[r];
    }
    out
}

/// `Sᵀ H S` for a `KE x KE` matrix `H` in edge-vector variables (rows and
/// columns may belong to different shapes: a mixed block spreads the same
/// way). Returns the `KV x KV` matrix in vertex order.
pub(crate) fn spread_hessian<const KE: usize, const KV: usize>(
    h: &SMatrix<f64, KE, KE>,
) -> SMatrix<f64, KV, KV> {
    debug_assert_eq!(KV, KE + 3);
    // Columns first: C = H S  (KE x KV).
    let mut out = SMatrix::<f64, KV, KV>::zeros();
    for c in 0..KE {
        for r in 0..KE {
            let v = h[(r, c)];
            out[(r + 3, c + 3)] = v;
            out[(r + 3, c % 3)] -= v;
        }
    }
    // Then rows: Sᵀ C, the x0 row block is minus the sum of the others.
    for c in 0..KV {
        for r in 3..KV {
            let v = out[(r, c)];
            out[(r % 3, c)] -= v;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The explicit `S` for `K` edge vectors.
    fn s_matrix<const KE: usize, const KV: usize>() -> SMatrix<f64, KE, KV> {
        let mut s = SMatrix::<f64, KE, KV>::zeros();
        for r in 0..KE {
            s[(r, r + 3)] = 1.0;
            s[(r, r % 3)] = -1.0;
        }
        s
    }

    #[test]
    fn spreading_equals_the_explicit_product() {
        let h = SMatrix::<f64, 9, 9>::from_fn(|r, c| ((r * 7 + c * 3) % 11) as f64 - 4.5);
        let g = SVector::<f64, 9>::from_fn(|r, _| r as f64 * 0.7 - 2.0);
        let s = s_matrix::<9, 12>();
        let h12: SMatrix<f64, 12, 12> = spread_hessian(&h);
        let g12: SVector<f64, 12> = spread_gradient(&g);
        assert!((h12 - s.transpose() * h * s).norm() < 1e-12);
        assert!((g12 - s.transpose() * g).norm() < 1e-12);
    }
}
