//! Anderson acceleration of a fixed-point iteration `x ← x + g(x)`.
//!
//! With the last `m` differences `Δx_i = x_{i+1} − x_i`, `Δg_i = g_{i+1} −
//! g_i` (columns of `ΔX`, `ΔG`), the next iterate is (type II, mixing 1)
//!
//! ```text
//! γ = argmin_γ |g_k − ΔG γ|,     x_{k+1} = x_k + g_k − (ΔX + ΔG) γ.
//! ```
//!
//! For `g(x) = P⁻¹(b − A x)` and unbounded depth this generates the iterates
//! of right-preconditioned GMRES (Walker & Ni 2011); for a nonlinear `g` it
//! is a secant method that needs no Jacobian, only `g` at each iterate. The
//! small least-squares problem is solved by an SVD that drops directions
//! with a singular value below `1e-10` of the largest (nearly dependent
//! history columns). It is not safeguarded: the caller decides whether to
//! accept an iterate (e.g. by a residual decrease) and calls
//! [`Anderson::reset`] when it restarts.

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector};

/// The history of an Anderson-accelerated fixed-point iteration.
#[derive(Debug, Clone)]
pub struct Anderson {
    depth: usize,
    dx: VecDeque<Vec<f64>>,
    dg: VecDeque<Vec<f64>>,
    /// The iterate and step of the last call.
    last: Option<(Vec<f64>, Vec<f64>)>,
}

impl Anderson {
    /// An empty history keeping the last `depth` differences (`depth = 0`:
    /// the plain iteration `x + g`).
    pub fn new(depth: usize) -> Self {
        Self {
            depth,
            dx: VecDeque::with_capacity(depth),
            dg: VecDeque::with_capacity(depth),
            last: None,
        }
    }

    /// Forgets the history (the next call takes the plain step).
    pub fn reset(&mut self) {
        self.dx.clear();
        self.dg.clear();
        self.last = None;
    }

    /// Differences stored (at most the depth).
    pub fn len(&self) -> usize {
        self.dx.len()
    }

    /// Whether no difference is stored yet.
    pub fn is_empty(&self) -> bool {
        self.dx.is_empty()
    }

    /// The next iterate from `x` and its step `g = g(x)`, into `out`; `x`
    /// and `g` join the history.
    ///
    /// # Panics
    /// If the lengths of `x`, `g` and `out` differ (or from an earlier call).
    pub fn next(&mut self, x: &[f64], g: &[f64], out: &mut [f64]) {
        let n = x.len();
        assert!(g.len() == n && out.len() == n, "Anderson: length mismatch");
        if let Some((x0, g0)) = self.last.take() {
            assert_eq!(x0.len(), n, "Anderson: length changed");
            if self.depth > 0 {
                if self.dx.len() == self.depth {
                    self.dx.pop_front();
                    self.dg.pop_front();
                }
                self.dx
                    .push_back(x.iter().zip(&x0).map(|(a, b)| a - b).collect());
                self.dg
                    .push_back(g.iter().zip(&g0).map(|(a, b)| a - b).collect());
            }
        }
        self.last = Some((x.to_vec(), g.to_vec()));
        for ((o, xi), gi) in out.iter_mut().zip(x).zip(g) {
            *o = xi + gi;
        }
        let m = self.dg.len();
        if m == 0 {
            return;
        }
        let dg = DMatrix::from_fn(n, m, |i, j| self.dg[j][i]);
        let svd = dg.svd(true, true);
        let eps = 1e-10 * svd.singular_values.max();
        let Ok(gamma) = svd.solve(&DVector::from_column_slice(g), eps) else {
            return;
        };
        for j in 0..m {
            let c = gamma[j];
            for ((o, a), b) in out.iter_mut().zip(&self.dx[j]).zip(&self.dg[j]) {
                *o -= c * (a + b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Anderson;

    fn mul(a: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
        a.iter()
            .map(|row| row.iter().zip(x).map(|(p, q)| p * q).sum())
            .collect()
    }

    fn norm(v: &[f64]) -> f64 {
        v.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// Iterations of `x ← accel(x, b − A x)` until `|b − A x| ≤ tol`, at
    /// most `limit`.
    fn iterations(depth: usize, a: &[Vec<f64>], b: &[f64], tol: f64, limit: usize) -> usize {
        let mut acc = Anderson::new(depth);
        let mut x = vec![0.0; b.len()];
        let mut next = x.clone();
        for k in 0..limit {
            let g: Vec<f64> = b.iter().zip(mul(a, &x)).map(|(p, q)| p - q).collect();
            if norm(&g) <= tol {
                return k;
            }
            acc.next(&x, &g, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        limit
    }

    /// A seeded nonsymmetric `A = I + 0.05 R − 0.95 U Uᵀ` (`U` three
    /// orthonormal columns): a good preconditioner (here the identity)
    /// except for a few slow modes, as in the `Exp2` use — Richardson
    /// contracts those by only ≈ 0.95 per step.
    fn system(n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut rand = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut u: Vec<Vec<f64>> = Vec::new();
        for _ in 0..3 {
            let mut v: Vec<f64> = (0..n).map(|_| rand()).collect();
            for w in &u {
                let c: f64 = v.iter().zip(w).map(|(p, q)| p * q).sum();
                v.iter_mut().zip(w).for_each(|(p, q)| *p -= c * q);
            }
            let s = norm(&v);
            v.iter_mut().for_each(|p| *p /= s);
            u.push(v);
        }
        let scale = 0.05 / (n as f64).sqrt();
        let a = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let low_rank: f64 = u.iter().map(|w| w[i] * w[j]).sum();
                        f64::from(u8::from(i == j)) + scale * rand() - 0.95 * low_rank
                    })
                    .collect()
            })
            .collect();
        let b = (0..n).map(|_| rand()).collect();
        (a, b)
    }

    #[test]
    fn anderson_converges_where_the_plain_iteration_crawls() {
        let (a, b) = system(80);
        let tol = 1e-10 * norm(&b);
        let plain = iterations(0, &a, &b, tol, 5000);
        let accelerated = iterations(5, &a, &b, tol, 5000);
        assert!(plain > 300, "plain Richardson should be slow here: {plain}");
        assert!(
            accelerated * 10 < plain,
            "Anderson(5) {accelerated} iterations vs plain {plain}"
        );
    }

    #[test]
    fn anderson_with_full_depth_solves_a_linear_system_in_n_plus_one_steps() {
        // Like GMRES: with a history as long as the dimension, the linear
        // problem is solved exactly (to round-off) after n + 1 steps.
        let (a, b) = system(6);
        let tol = 1e-9 * norm(&b);
        assert!(iterations(6, &a, &b, tol, 100) <= 8);
    }

    #[test]
    fn anderson_reset_restarts_with_the_plain_step() {
        let mut acc = Anderson::new(3);
        let mut out = [0.0; 2];
        acc.next(&[0.0, 0.0], &[1.0, 2.0], &mut out);
        acc.next(&[1.0, 2.0], &[0.5, 0.5], &mut out);
        assert_eq!(acc.len(), 1);
        acc.reset();
        assert!(acc.is_empty());
        acc.next(&[1.0, 1.0], &[0.25, -1.0], &mut out);
        assert_eq!(out, [1.25, 0.0]);
    }
}
