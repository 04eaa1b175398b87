//! The block-tridiagonal Hessian pattern of a discrete path.
//!
//! A path energy `Σ_k W[y_{k−1}, y_k]` over free shapes `y_1 … y_B` couples
//! each shape with itself and its two neighbours only. Every block has the
//! single-shape pattern `P` of the topology ([`shell_energy::HessianPattern`];
//! all three Hessian kinds share it), so the path pattern is `P` repeated on
//! the diagonal and the two off-diagonals. Values of block `(i, j)` are written
//! by offset arithmetic: column `c` of block column `j` stores the rows of
//! block rows `j−1, j, j+1` (those that exist) one after the other, each a
//! copy of column `c` of `P`.

use std::ops::Range;

use faer::sparse::SymbolicSparseColMat;

/// A `B × B` block-tridiagonal pattern with blocks of one base pattern.
#[derive(Debug, Clone)]
pub struct BlockTridiagonal {
    symbolic: SymbolicSparseColMat<usize>,
    blocks: usize,
    base_dim: usize,
    base_col_ptr: Vec<usize>,
    /// For entry `k` of the base pattern at `(r, c)`: the entry at `(c, r)`
    /// (`u32`: half the index traffic of the transposed blocks' writes).
    base_transpose: Vec<u32>,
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
        // The transposed writes read their entries through `u32` indices.
        assert!(
            u32::try_from(br.len()).is_ok(),
            "a base pattern of {} entries (more than u32 indexes)",
            br.len()
        );
        let mut base_transpose = vec![0u32; br.len()];
        for c in 0..n {
            for k in bp[c]..bp[c + 1] {
                let r = br[k];
                let rows = &br[bp[r]..bp[r + 1]];
                // Structural symmetry: (c, r) exists whenever (r, c) does.
                let p = rows.binary_search(&c).unwrap_or_else(|_| {
                    panic!("base pattern is not structurally symmetric at ({r}, {c})")
                });
                base_transpose[k] = (bp[r] + p) as u32;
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

    /// Overwrites `values` (of [`Self::symbolic`]) with
    /// `scale · Σ terms(i, j)` in every block `(i, j)` on the three
    /// diagonals (`|i − j| ≤ 1`; an empty list leaves the block zero), each
    /// term a matrix `S` of the base pattern or its transpose, summed in
    /// list order. Every entry is written once, without zeroing `values`
    /// first; block column `j` is the contiguous range of `values` of
    /// columns `j·n … (j+1)·n − 1`, so the block columns are written in
    /// parallel on native targets (the same bits for any number of
    /// threads).
    ///
    /// # Panics
    /// If `values` does not have the pattern's length or a term's matrix
    /// not the base pattern's.
    pub fn assemble<'a>(
        &self,
        values: &mut [f64],
        scale: f64,
        terms: impl Fn(usize, usize) -> Vec<BlockTerm<'a>> + Sync,
    ) {
        let cp = self.symbolic.col_ptr();
        assert_eq!(values.len(), cp[self.blocks * self.base_dim], "path values");
        let n = self.base_dim;
        let mut columns: Vec<(usize, &mut [f64])> = Vec::with_capacity(self.blocks);
        let mut rest = values;
        for j in 0..self.blocks {
            let (column, tail) = rest.split_at_mut(cp[(j + 1) * n] - cp[j * n]);
            columns.push((j, column));
            rest = tail;
        }
        let write = |(j, column): &mut (usize, &mut [f64])| {
            let j = *j;
            let first = j.saturating_sub(1);
            let column_start = cp[j * n];
            for i in first..(j + 2).min(self.blocks) {
                let terms = terms(i, j);
                for t in &terms {
                    assert_eq!(
                        t.values.len(),
                        self.base_transpose.len(),
                        "a block term must have the base pattern"
                    );
                }
                self.write_block(column, column_start, (i - first, j), &terms, scale);
            }
        };
        #[cfg(not(target_arch = "wasm32"))]
        {
            use rayon::prelude::*;
            columns.par_iter_mut().for_each(write);
        }
        #[cfg(target_arch = "wasm32")]
        columns.iter_mut().for_each(write);
    }

    /// Writes `scale · Σ terms` into the block at position `slot` (0, 1
    /// or 2 from the top) of block column `j`, whose values are `column`
    /// (starting at `column_start` in the whole matrix).
    fn write_block(
        &self,
        column: &mut [f64],
        column_start: usize,
        (slot, j): (usize, usize),
        terms: &[BlockTerm<'_>],
        scale: f64,
    ) {
        let bp = &self.base_col_ptr;
        let cp = self.symbolic.col_ptr();
        let t = &self.base_transpose;
        for c in 0..self.base_dim {
            let len = bp[c + 1] - bp[c];
            let start = cp[j * self.base_dim + c] - column_start + slot * len;
            let dst = &mut column[start..start + len];
            let Some((head, tail)) = terms.split_first() else {
                dst.fill(0.0);
                continue;
            };
            let range = bp[c]..bp[c + 1];
            head.combine_scaled(dst, range.clone(), t, scale, |d, v| *d = v);
            for term in tail {
                term.combine_scaled(dst, range.clone(), t, scale, |d, v| *d += v);
            }
        }
    }
}

/// One term of a block in [`BlockTridiagonal::assemble`]: a matrix `S` of
/// the base pattern ([`BlockTerm::of`]), or its transpose `Sᵀ`
/// ([`BlockTerm::transpose_of`]), given by its values (one per stored
/// entry of the base pattern, in its order).
#[derive(Debug, Clone, Copy)]
pub struct BlockTerm<'a> {
    values: &'a [f64],
    transpose: bool,
}

impl<'a> BlockTerm<'a> {
    /// The term `S` with these values.
    pub fn of(values: &'a [f64]) -> Self {
        Self {
            values,
            transpose: false,
        }
    }

    /// The term `Sᵀ`, `S` with these values.
    pub fn transpose_of(values: &'a [f64]) -> Self {
        Self {
            values,
            transpose: true,
        }
    }

    /// `combine(&mut dst[i], scale · e(k_i))` for the entries `k_i` of
    /// `range` in order, `e(k)` entry `k` of the base pattern of this term
    /// (`S_k`, or the entry of `S` at the transposed position,
    /// `transpose_of[k]`); the transpose test is made once per call, not
    /// per entry. `combine` writes (the first term of a block) or adds
    /// (the others).
    fn combine_scaled(
        &self,
        dst: &mut [f64],
        range: Range<usize>,
        transpose_of: &[u32],
        scale: f64,
        combine: impl Fn(&mut f64, f64),
    ) {
        if self.transpose {
            for (d, &t) in dst.iter_mut().zip(&transpose_of[range]) {
                combine(d, scale * self.values[t as usize]);
            }
        } else {
            for (d, v) in dst.iter_mut().zip(&self.values[range]) {
                combine(d, scale * v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use faer::sparse::SparseColMat;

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
        let s = SparseColMat::new(base.clone(), values.clone());
        let t = SparseColMat::new(base.clone(), values.iter().map(|v| v * v).collect());
        let (sd, td) = (dense(&s), dense(&t));
        let path = BlockTridiagonal::new(&base, 3);
        // Stale values everywhere: every entry is overwritten.
        let mut out = SparseColMat::new(
            path.symbolic().clone(),
            vec![f64::NAN; path.symbolic().row_idx().len()],
        );
        path.assemble(out.val_mut(), 2.0, |i, j| match (i, j) {
            (0, 0) => vec![BlockTerm::of(s.val()), BlockTerm::of(t.val())],
            (0, 1) => vec![BlockTerm::of(s.val())],
            (1, 0) => vec![BlockTerm::transpose_of(s.val())],
            (2, 1) => vec![BlockTerm::transpose_of(t.val())],
            _ => Vec::new(),
        });
        let d = dense(&out);
        for r in 0..3 {
            for c in 0..3 {
                let stored = base.row_idx()[base.col_ptr()[c]..base.col_ptr()[c + 1]].contains(&r);
                if stored {
                    assert_eq!(d[r][c], 2.0 * sd[r][c] + 2.0 * td[r][c]);
                    assert_eq!(d[r][3 + c], 2.0 * sd[r][c]);
                    assert_eq!(d[3 + r][c], 2.0 * sd[c][r]);
                    assert_eq!(d[6 + r][3 + c], 2.0 * td[c][r]);
                    assert_eq!(d[3 + r][3 + c], 0.0);
                    assert_eq!(d[3 + r][6 + c], 0.0);
                    assert_eq!(d[6 + r][6 + c], 0.0);
                }
                assert_eq!(d[r][6 + c], 0.0);
            }
        }
        assert!(out.val().iter().all(|v| v.is_finite()));
    }
}
