//! Local relaxation: Newton over a few DOFs of an objective, the rest held
//! ([`super::LocalRelaxation`]).

use faer::sparse::SparseColMat;
use nalgebra::{DMatrix, DVector};

use super::objective::Objective;
use super::options::LocalRelaxation;

/// The vertices worth relaxing at `gradient`: the fewest, largest first,
/// whose `Σ_b |g_{b,v}|²` (summed over the `gradient.len() / (3 ·
/// vertex_count)` stacked blocks, 3 DOFs per vertex, vertex-interleaved)
/// reach `options.share` of `|g|²`, if at most `options.max_vertices` do;
/// `None` otherwise (the gradient is spread out: the global step handles
/// it), for a zero or non-finite gradient, or when relaxation is off.
pub fn stiff_vertices(
    gradient: &[f64],
    vertex_count: usize,
    options: &LocalRelaxation,
) -> Option<Vec<usize>> {
    let m = options.max_vertices.min(vertex_count);
    if !options.enabled() || m == 0 || !gradient.len().is_multiple_of(3 * vertex_count) {
        return None;
    }
    let mut per_vertex = vec![0.0; vertex_count];
    for (i, g) in gradient.chunks_exact(3).enumerate() {
        per_vertex[i % vertex_count] += g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
    }
    let total: f64 = per_vertex.iter().sum();
    if !total.is_finite() || total <= 0.0 {
        return None;
    }
    let mut ranked: Vec<(f64, usize)> = per_vertex.into_iter().zip(0..).collect();
    let by_size = |a: &(f64, usize), b: &(f64, usize)| b.0.total_cmp(&a.0);
    if m < ranked.len() {
        ranked.select_nth_unstable_by(m - 1, by_size);
        ranked.truncate(m);
    }
    ranked.sort_unstable_by(by_size);
    let mut sum = 0.0;
    for (count, &(g2, _)) in ranked.iter().enumerate() {
        sum += g2;
        if sum >= options.share * total {
            return Some(ranked[..=count].iter().map(|&(_, v)| v).collect());
        }
    }
    None
}

/// Minimises `objective` over the DOFs `free` of `x` alone (every other
/// DOF held): Newton on the dense `free × free` block `H_ff` of the
/// Hessian, shifted to `H_ff + τ max|diag H_ff| I` (τ from 1e-8, ×10) where
/// it is not positive definite, with Armijo backtracking (`c₁ = 1e-4`,
/// halving; a NaN or `+∞` trial value is no decrease). Stops when the
/// gradient on `free` has dropped by `options.relative_tolerance`, after
/// `options.max_iterations`, or when no step decreases `f`. Meant for a
/// few dozen DOFs (a dense Cholesky per iteration).
///
/// Returns the number of accepted steps; `x` changes only by them, so `f`
/// never rises.
pub fn relax_dofs<O: Objective>(
    objective: &O,
    x: &mut [f64],
    free: &[usize],
    options: &LocalRelaxation,
) -> Result<usize, O::Error> {
    let m = free.len();
    let mut value = objective.value(x)?;
    if m == 0 || !value.is_finite() {
        return Ok(0);
    }
    let mut slot = vec![usize::MAX; x.len()];
    for (i, &p) in free.iter().enumerate() {
        slot[p] = i;
    }
    let pattern = objective.hessian_pattern();
    let mut hessian = SparseColMat::new(pattern.clone(), vec![0.0; pattern.row_idx().len()]);
    let mut gradient = vec![0.0; x.len()];
    let mut trial = x.to_vec();
    let mut first_norm = None;
    let mut steps = 0;
    for _ in 0..options.max_iterations {
        objective.gradient(x, &mut gradient)?;
        let g = DVector::from_iterator(m, free.iter().map(|&p| gradient[p]));
        let g_norm = g.norm();
        let g0 = *first_norm.get_or_insert(g_norm);
        if !g_norm.is_finite() || g_norm <= options.relative_tolerance * g0 || g_norm == 0.0 {
            break;
        }
        objective.hessian(x, &mut hessian)?;
        let mut h = DMatrix::zeros(m, m);
        let (symbolic, values) = hessian.parts();
        for (j, &c) in free.iter().enumerate() {
            for k in symbolic.col_ptr()[c]..symbolic.col_ptr()[c + 1] {
                let i = slot[symbolic.row_idx()[k]];
                if i != usize::MAX {
                    h[(i, j)] = values[k];
                }
            }
        }
        let Some(direction) = shifted_newton_direction(&h, &g) else {
            break;
        };
        let slope = g.dot(&direction);
        let mut alpha = 1.0;
        let accepted = loop {
            trial.copy_from_slice(x);
            for (&p, d) in free.iter().zip(direction.iter()) {
                trial[p] += alpha * d;
            }
            let v = objective.value(&trial)?;
            if v.is_finite() && v <= value + 1e-4 * alpha * slope {
                break Some(v);
            }
            alpha *= 0.5;
            if alpha < 1e-10 {
                break None;
            }
        };
        let Some(v) = accepted else {
            break;
        };
        x.copy_from_slice(&trial);
        value = v;
        steps += 1;
    }
    Ok(steps)
}

/// `−(H + τ max|diag H| I)⁻¹ g` for the smallest tried `τ ∈ {0, 1e-8, 1e-7,
/// …, 1e2}` whose Cholesky factorisation succeeds; `None` if none does
/// (a non-finite `H`).
fn shifted_newton_direction(h: &DMatrix<f64>, g: &DVector<f64>) -> Option<DVector<f64>> {
    let scale = h.diagonal().amax().max(f64::MIN_POSITIVE);
    std::iter::once(0.0)
        .chain((0..=10).map(|e| 1e-8 * 10f64.powi(e)))
        .find_map(|tau| {
            let mut shifted = h.clone();
            for i in 0..h.nrows() {
                shifted[(i, i)] += tau * scale;
            }
            shifted.cholesky().map(|c| -c.solve(g))
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::newton::tests::NoError;

    const ON: LocalRelaxation = LocalRelaxation {
        max_vertices: 2,
        share: 0.8,
        relative_tolerance: 1e-8,
        max_iterations: 50,
        at: crate::newton::RelaxationPoint::AcceptedStep,
    };

    #[test]
    fn stiff_vertices_are_the_fewest_that_carry_the_share() {
        // Two blocks of 4 vertices; per vertex |g|² summed: 1, 16 + 9, 0, 4 + 1.
        let mut g = vec![0.0; 24];
        g[0] = 1.0;
        g[3] = 4.0;
        g[12 + 3] = 3.0;
        g[9] = 2.0;
        g[12 + 9] = 1.0;
        // Total 31: vertex 1 alone has 25/31 ≥ 0.8.
        assert_eq!(stiff_vertices(&g, 4, &ON), Some(vec![1]));
        // 0.9 needs vertices 1 and 3 (30/31).
        let share = LocalRelaxation { share: 0.9, ..ON };
        assert_eq!(stiff_vertices(&g, 4, &share), Some(vec![1, 3]));
        // 0.99 needs three vertices, more than max_vertices = 2.
        let spread = LocalRelaxation { share: 0.99, ..ON };
        assert_eq!(stiff_vertices(&g, 4, &spread), None);
        assert_eq!(stiff_vertices(&g, 4, &LocalRelaxation::NEVER), None);
        assert_eq!(stiff_vertices(&[0.0; 24], 4, &ON), None);
        let mut bad = g.clone();
        bad[5] = f64::NAN;
        assert_eq!(stiff_vertices(&bad, 4, &ON), None);
    }

    /// `Σ (x_i − i)² + x_1⁴ x_2²`: the minimiser over DOFs 1 and 2 with
    /// the others held is found, and only they move.
    struct Coupled(faer::sparse::SymbolicSparseColMat<usize>);

    impl Objective for Coupled {
        type Error = NoError;
        fn dim(&self) -> usize {
            4
        }
        fn hessian_pattern(&self) -> &faer::sparse::SymbolicSparseColMat<usize> {
            &self.0
        }
        fn value(&self, x: &[f64]) -> Result<f64, NoError> {
            let s: f64 = x
                .iter()
                .enumerate()
                .map(|(i, v)| (v - i as f64).powi(2))
                .sum();
            Ok(s + x[1].powi(4) * x[2].powi(2))
        }
        fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), NoError> {
            for (i, (gi, v)) in g.iter_mut().zip(x).enumerate() {
                *gi = 2.0 * (v - i as f64);
            }
            g[1] += 4.0 * x[1].powi(3) * x[2].powi(2);
            g[2] += 2.0 * x[1].powi(4) * x[2];
            Ok(())
        }
        fn hessian(&self, x: &[f64], h: &mut SparseColMat<usize, f64>) -> Result<(), NoError> {
            // Dense 4x4 pattern, column-major.
            let v = h.val_mut();
            v.fill(0.0);
            for i in 0..4 {
                v[5 * i] = 2.0;
            }
            v[5] += 12.0 * x[1].powi(2) * x[2].powi(2);
            v[10] += 2.0 * x[1].powi(4);
            let c = 8.0 * x[1].powi(3) * x[2];
            v[4 + 2] = c;
            v[8 + 1] = c;
            Ok(())
        }
    }

    #[test]
    fn relax_dofs_minimises_over_the_free_dofs_alone() {
        let col_ptr = vec![0, 4, 8, 12, 16];
        let rows = (0..16).map(|k| k % 4).collect();
        let o = Coupled(faer::sparse::SymbolicSparseColMat::new_checked(
            4, 4, col_ptr, None, rows,
        ));
        let start = [5.0, -1.0, 3.0, -2.0];
        let mut x = start;
        let steps = relax_dofs(&o, &mut x, &[1, 2], &ON).unwrap();
        assert!(steps > 0);
        assert_eq!((x[0], x[3]), (start[0], start[3]));
        assert!(o.value(&x).unwrap() < o.value(&start).unwrap());
        let mut g = [0.0; 4];
        o.gradient(&x, &mut g).unwrap();
        assert!(g[1].hypot(g[2]) < 1e-8, "{g:?}");
        assert!(g[0].abs() > 1.0 && g[3].abs() > 1.0);
        // No free DOFs, or a non-finite start: nothing moves.
        let mut y = start;
        assert_eq!(relax_dofs(&o, &mut y, &[], &ON).unwrap(), 0);
        let mut z = [f64::NAN, 0.0, 0.0, 0.0];
        assert_eq!(relax_dofs(&o, &mut z, &[1], &ON).unwrap(), 0);
        assert_eq!(z[1], 0.0);
    }
}
