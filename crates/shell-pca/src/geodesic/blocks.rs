//! The block-tridiagonal Hessian pattern of a discrete path.
//!
//! A path energy `Σ_k W[y_{k−1}, y_k]` over free shapes `y_1 … y_B` couples
//! each shape with itself and its two neighbours only. Every block has the
//! single-shape pattern `P` of the topology ([`shell_energy::HessianPattern`];
//! all three Hessian kinds share it), so the path pattern is `P` repeated on
//! the diagonal and the two off-diagonals. Values of block `(i, j)` are added
//! by offset arithmetic: column `c` of block column `j` stores the rows of
//! block rows `j−1, j, j+1` (those that exist) one after the other, each a
//! copy of column `c` of `P`.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

/// A `B × B` block-tridiagonal pattern with blocks of one base pattern.
#[derive(Debug, Clone)]
pub struct BlockTridiagonal {
    symbolic: SymbolicSparseColMat<usize>,
    blocks: usize,
    base_dim: usize,
    base_col_ptr: Vec<usize>,
    /// For entry `k` of the base pattern at `(r, c)`: the entry at `(c, r)`.
    base_transpose: Vec<usize>,
}

impl BlockTridiagonal {
    /// The pattern for `blocks` diagonal blocks of `base` (square, rows
    /// sorted, structurally symmetric — true of every Hessian pattern here).
    pub fn new(base: &SymbolicSparseColMat<usize>, blocks: usize) -> Self {
        let n = base.ncols();
        let bp = base.col_ptr();
        let br = base.row_idx();
        let mut col_ptr = Vec::with_capacity(blocks * n + 1);
        let mut row_idx = Vec::with_capacity(3 * blocks * br.len());
        col_ptr.push(0);
        for j in 0..blocks {
            for c in 0..n {
                for i in j.saturating_sub(1)..(j + 2).min(blocks) {
                    row_idx.extend(br[bp[c]..bp[c + 1]].iter().map(|&r| i * n + r));
                }
                col_ptr.push(row_idx.len());
            }
        }
        let symbolic =
            SymbolicSparseColMat::new_checked(blocks * n, blocks * n, col_ptr, None, row_idx);
        let mut base_transpose = vec![0; br.len()];
        for c in 0..n {
            for k in bp[c]..bp[c + 1] {
                let r = br[k];
                let rows = &br[bp[r]..bp[r + 1]];
                // Structural symmetry: (c, r) exists whenever (r, c) does.
                let p = rows.binary_search(&c).unwrap_or_else(|_| {
                    panic!("base pattern is not structurally symmetric at ({r}, {c})")
                });
                base_transpose[k] = bp[r] + p;
            }
        }
        Self {
            symbolic,
            blocks,
            base_dim: n,
            base_col_ptr: bp.to_vec(),
            base_transpose,
        }
    }

    /// The assembled pattern.
    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }

    /// Number of diagonal blocks.
    pub fn blocks(&self) -> usize {
        self.blocks
    }

    /// Adds `scale · S` (or `scale · Sᵀ` when `transpose`) into block
    /// `(i, j)` (`|i − j| ≤ 1`) of `values`, where `S` has the base pattern.
    ///
    /// # Panics
    /// If the block is off the three diagonals or out of range.
    pub fn add(
        &self,
        values: &mut [f64],
        (i, j): (usize, usize),
        source: &SparseColMat<usize, f64>,
        scale: f64,
        transpose: bool,
    ) {
        assert!(
            i < self.blocks && j < self.blocks && i.abs_diff(j) <= 1,
            "block ({i}, {j}) is not on the three diagonals of a {0}x{0} block matrix",
            self.blocks
        );
        let src = source.val();
        let bp = &self.base_col_ptr;
        let cp = self.symbolic.col_ptr();
        let first = j.saturating_sub(1);
        for c in 0..self.base_dim {
            let len = bp[c + 1] - bp[c];
            let start = cp[j * self.base_dim + c] + (i - first) * len;
            let dst = &mut values[start..start + len];
            if transpose {
                for (d, k) in dst.iter_mut().zip(bp[c]..bp[c + 1]) {
                    *d += scale * src[self.base_transpose[k]];
                }
            } else {
                for (d, s) in dst.iter_mut().zip(&src[bp[c]..bp[c + 1]]) {
                    *d += scale * s;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense copy of a CSC matrix.
    fn dense(m: &SparseColMat<usize, f64>) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; m.ncols()]; m.nrows()];
        let (s, v) = m.parts();
        for c in 0..m.ncols() {
            for k in s.col_ptr()[c]..s.col_ptr()[c + 1] {
                d[s.row_idx()[k]][c] = v[k];
            }
        }
        d
    }

    #[test]
    fn blocks_land_where_they_belong() {
        // Base: 3x3 tridiagonal pattern with distinct, non-symmetric values.
        let base = SymbolicSparseColMat::new_checked(
            3,
            3,
            vec![0, 2, 5, 7],
            None,
            vec![0, 1, 0, 1, 2, 1, 2],
        );
        let values: Vec<f64> = (1..=7).map(f64::from).collect();
        let s = SparseColMat::new(base.clone(), values);
        let sd = dense(&s);
        let path = BlockTridiagonal::new(&base, 3);
        let mut out = SparseColMat::new(
            path.symbolic().clone(),
            vec![0.0; path.symbolic().row_idx().len()],
        );
        path.add(out.val_mut(), (0, 0), &s, 1.0, false);
        path.add(out.val_mut(), (0, 1), &s, 2.0, false);
        path.add(out.val_mut(), (1, 0), &s, 2.0, true);
        path.add(out.val_mut(), (2, 1), &s, -1.0, false);
        let d = dense(&out);
        for r in 0..3 {
            for c in 0..3 {
                assert_eq!(d[r][c], sd[r][c]);
                assert_eq!(d[r][3 + c], 2.0 * sd[r][c]);
                assert_eq!(d[3 + r][c], 2.0 * sd[c][r]);
                assert_eq!(d[6 + r][3 + c], -sd[r][c]);
                assert_eq!(d[r][6 + c], 0.0);
                assert_eq!(d[3 + r][3 + c], 0.0);
            }
        }
    }
}
