//! Restarted GMRES with right preconditioning, for non-symmetric sparse
//! systems whose symmetric neighbour has a cheap factorisation.

/// What a GMRES solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmresReport {
    /// Matrix–vector products used.
    pub iterations: usize,
    /// `|b − A x| / |b|` at the end (as GMRES estimates it).
    pub relative_residual: f64,
    /// Whether it reached the tolerance.
    pub converged: bool,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `A x = b` from `x = 0` by GMRES(`restart`) on `A M⁻¹ u = b`,
/// `x = M⁻¹ u`, until `|b − A x| ≤ tolerance · |b|` or `max_iterations`
/// products. `apply(v, out)` computes `out = A v`; `precondition(v)`
/// overwrites `v` by `M⁻¹ v`.
pub fn gmres(
    mut apply: impl FnMut(&[f64], &mut [f64]),
    mut precondition: impl FnMut(&mut [f64]),
    b: &[f64],
    x: &mut [f64],
    restart: usize,
    max_iterations: usize,
    tolerance: f64,
) -> GmresReport {
    let n = b.len();
    x.fill(0.0);
    let bnorm = norm(b);
    let mut report = GmresReport {
        iterations: 0,
        relative_residual: 0.0,
        converged: true,
    };
    if bnorm == 0.0 {
        return report;
    }
    let m = restart.max(1);
    let mut r = b.to_vec();
    let mut w = vec![0.0; n];
    let mut z = vec![0.0; n];
    loop {
        let beta = norm(&r);
        report.relative_residual = beta / bnorm;
        if beta <= tolerance * bnorm {
            report.converged = true;
            return report;
        }
        if report.iterations >= max_iterations {
            report.converged = false;
            return report;
        }
        let mut v: Vec<Vec<f64>> = vec![r.iter().map(|x| x / beta).collect()];
        let mut h = vec![vec![0.0; m]; m + 1];
        let (mut cs, mut sn) = (vec![0.0; m], vec![0.0; m]);
        let mut g = vec![0.0; m + 1];
        g[0] = beta;
        let mut k = 0;
        while k < m && report.iterations < max_iterations {
            z.copy_from_slice(&v[k]);
            precondition(&mut z);
            apply(&z, &mut w);
            report.iterations += 1;
            for (i, vi) in v.iter().enumerate() {
                let hik: f64 = w.iter().zip(vi).map(|(a, b)| a * b).sum();
                h[i][k] = hik;
                for (a, b) in w.iter_mut().zip(vi) {
                    *a -= hik * b;
                }
            }
            let hk1 = norm(&w);
            h[k + 1][k] = hk1;
            for i in 0..k {
                let t = cs[i] * h[i][k] + sn[i] * h[i + 1][k];
                h[i + 1][k] = -sn[i] * h[i][k] + cs[i] * h[i + 1][k];
                h[i][k] = t;
            }
            let d = (h[k][k] * h[k][k] + h[k + 1][k] * h[k + 1][k]).sqrt();
            (cs[k], sn[k]) = if d == 0.0 {
                (1.0, 0.0)
            } else {
                (h[k][k] / d, h[k + 1][k] / d)
            };
            h[k][k] = d;
            h[k + 1][k] = 0.0;
            g[k + 1] = -sn[k] * g[k];
            g[k] *= cs[k];
            k += 1;
            let done = g[k].abs() <= tolerance * bnorm || hk1 == 0.0;
            if !done {
                v.push(w.iter().map(|x| x / hk1).collect());
            }
            if done {
                break;
            }
        }
        // y = H⁻¹ g on the k × k triangle; x += M⁻¹ V y.
        let mut y = vec![0.0; k];
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| h[i][j] * y[j]).sum();
            y[i] = (g[i] - s) / h[i][i];
        }
        z.fill(0.0);
        for (yi, vi) in y.iter().zip(&v) {
            for (a, b) in z.iter_mut().zip(vi) {
                *a += yi * b;
            }
        }
        precondition(&mut z);
        for (a, b) in x.iter_mut().zip(&z) {
            *a += b;
        }
        // True residual for the restart (and the final report).
        apply(x, &mut w);
        for i in 0..n {
            r[i] = b[i] - w[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_nonsymmetric_system_with_and_without_a_preconditioner() {
        // A = tridiag(-1, 4, -2) (not symmetric), n = 50.
        let n = 50;
        let apply = |v: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let mut s = 4.0 * v[i];
                if i > 0 {
                    s -= v[i - 1];
                }
                if i + 1 < n {
                    s -= 2.0 * v[i + 1];
                }
                out[i] = s;
            }
        };
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        for (restart, jacobi) in [(50, false), (5, false), (10, true)] {
            let mut x = vec![0.0; n];
            let r = gmres(
                apply,
                |v: &mut [f64]| {
                    if jacobi {
                        v.iter_mut().for_each(|a| *a /= 4.0);
                    }
                },
                &b,
                &mut x,
                restart,
                500,
                1e-12,
            );
            assert!(r.converged, "{r:?}");
            let mut ax = vec![0.0; n];
            apply(&x, &mut ax);
            let err = ax
                .iter()
                .zip(&b)
                .map(|(a, c)| (a - c) * (a - c))
                .sum::<f64>()
                .sqrt();
            assert!(err <= 1e-10 * norm(&b), "restart {restart}: {err:e}");
        }
    }
}
