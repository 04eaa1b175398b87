//! Conjugate gradients on `H + τD` with fixed DOFs, preconditioned by the
//! Cholesky factors of its diagonal blocks (block Jacobi).
//!
//! For a Hessian made of `B` equal diagonal blocks coupled by off-diagonal
//! blocks (a discrete path: block `k` is shape `y_k`, coupled to its two
//! neighbours), factorising each diagonal block separately costs `B` times a
//! single shape's factorisation, while the factorisation of the whole
//! block-tridiagonal matrix fills in across the blocks (FAUST, `K = 8`:
//! ≈ 7 s against ≈ 50 ms per shape). The coupled system is then solved by
//! preconditioned CG to a relative residual chosen by the caller (inexact
//! Newton).

use std::convert::Infallible;

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::linear::{
    FactorizationError, ShiftedCholesky, SolvePrecision, diagonal_floor, diagonal_positions,
};
use crate::parallel::try_map;

/// What one [`BlockJacobiCg::solve_in_place`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgReport {
    /// CG iterations (matrix products).
    pub iterations: usize,
    /// `|r| / |b|` of the returned solution.
    pub relative_residual: f64,
}

/// One diagonal block: its pattern, where its entries come from in the
/// full matrix, and its factorisation (which pins the block's fixed DOFs
/// and adds the shift).
struct Block {
    offset: usize,
    matrix: SparseColMat<usize, f64>,
    /// For every entry of `matrix`: its index in the full matrix's values.
    source: Vec<usize>,
    cholesky: ShiftedCholesky,
}

/// Block-Jacobi preconditioned CG for `(H + τD) d = r` on the free DOFs
/// (fixed DOFs as identity rows and columns, the shift as in
/// [`ShiftedCholesky::factorize`]), for matrices `H` of one pattern split
/// into `blocks` equal diagonal blocks.
///
/// CG multiplies by `H` itself, pinning and shifting in the product, so
/// no copy of the (large) matrix is kept: for FAUST `K = 8` that copy and
/// its pattern were 245 MB, and writing it ≈ 31 ms of every ≈ 230 ms
/// factorisation.
pub struct BlockJacobiCg {
    /// Entries of the pattern (the length of the values of `H`).
    len: usize,
    diagonal: Vec<usize>,
    fixed: Vec<bool>,
    blocks: Vec<Block>,
    /// `τ` and `ε` of the last factorisation (`D = diag(|H_cc| + ε)`).
    shift: Shift,
    factored: bool,
    /// CG vectors: residual, preconditioned residual (and the previous
    /// one), search direction and its product with the matrix.
    r: Vec<f64>,
    z: Vec<f64>,
    z_previous: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl BlockJacobiCg {
    /// Splits `pattern` (full storage, rows sorted, containing its
    /// diagonal) into `blocks` equal diagonal blocks and analyses each one
    /// symbolically, once per distinct block pattern (the blocks of a path
    /// Hessian all have the pattern of one shape, so they share one
    /// analysis: FAUST `K = 8`, seven AMD orderings and supernodal
    /// structures of 20 670 DOFs each became one); the blocks' factors are
    /// applied in `precision` (the products, residuals and iterates of CG
    /// are `f64` either way, so the precision changes how fast CG
    /// converges, not what it converges to).
    ///
    /// Errors: `blocks` is zero or does not divide the dimension, or a
    /// block's symbolic analysis failed.
    pub fn new(
        pattern: &SymbolicSparseColMat<usize>,
        fixed: &[usize],
        blocks: usize,
        precision: SolvePrecision,
    ) -> Result<Self, FactorizationError> {
        let n = pattern.ncols();
        if blocks == 0 || !n.is_multiple_of(blocks) {
            return Err(FactorizationError::Solver {
                message: format!("{blocks} diagonal blocks do not divide dimension {n}"),
            });
        }
        let m = n / blocks;
        let diagonal = diagonal_positions(pattern.as_ref())?;
        let mut mask = vec![false; n];
        for &p in fixed {
            mask[p] = true;
        }
        // The blocks' patterns (in parallel), the first block of each
        // distinct pattern analysed (in parallel), then every other block
        // sharing the analysis of the first of its pattern (in parallel):
        // FAUST `K = 8`, 0.30 s sequential.
        let patterns = try_map((0..blocks).collect(), |b| {
            Ok(BlockPattern::of(pattern, b * m, m))
        })?;
        let first_of_pattern: Vec<usize> = (0..blocks)
            .map(|b| {
                (0..b)
                    .find(|&e| patterns[e].same_as(&patterns[b]))
                    .unwrap_or(b)
            })
            .collect();
        let (firsts, others): (Vec<_>, Vec<_>) = patterns
            .into_iter()
            .enumerate()
            .partition(|&(b, _)| first_of_pattern[b] == b);
        let firsts = try_map(firsts, |(b, p)| {
            Ok((b, diagonal_block(p, &mask, precision, None)?))
        })?;
        let others = try_map(others, |(b, p)| {
            let first = firsts
                .iter()
                .find(|(f, _)| *f == first_of_pattern[b])
                .map(|(_, block)| &block.cholesky);
            Ok((b, diagonal_block(p, &mask, precision, first)?))
        })?;
        let mut blocks: Vec<(usize, Block)> = firsts.into_iter().chain(others).collect();
        blocks.sort_by_key(|&(b, _)| b);
        let blocks = blocks.into_iter().map(|(_, block)| block).collect();
        Ok(Self {
            len: pattern.row_idx().len(),
            diagonal,
            fixed: mask,
            blocks,
            shift: Shift {
                tau: 0.0,
                floor: 0.0,
            },
            factored: false,
            r: vec![0.0; n],
            z: vec![0.0; n],
            z_previous: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
        })
    }

    /// Factorises the diagonal blocks of `H + τD` on the free DOFs (see
    /// [`ShiftedCholesky::factorize`]; `ε` that of the whole of `h`).
    ///
    /// Errors: [`FactorizationError::NotPositiveDefinite`] when a diagonal
    /// block is not positive definite (`index` counts from the start of the
    /// whole matrix, in the block's permuted order); then `H + τD` is not
    /// positive definite either.
    ///
    /// # Panics
    /// If `h` does not have the pattern given to [`Self::new`].
    pub fn factorize(
        &mut self,
        h: &SparseColMat<usize, f64>,
        shift: f64,
    ) -> Result<(), FactorizationError> {
        assert_eq!(h.val().len(), self.len, "h has another pattern");
        self.factored = false;
        let floor = diagonal_floor(h, &self.fixed, &self.diagonal);
        let full = h.val();
        try_map(self.blocks.iter_mut().collect(), |block| {
            let values = block.matrix.val_mut();
            for (v, &s) in values.iter_mut().zip(&block.source) {
                *v = full[s];
            }
            block
                .cholesky
                .factorize_with_floor(&block.matrix, shift, floor)
                .map_err(|e| match e {
                    FactorizationError::NotPositiveDefinite { index } => {
                        FactorizationError::NotPositiveDefinite {
                            index: block.offset + index,
                        }
                    }
                    other => other,
                })
        })?;
        self.shift = Shift { tau: shift, floor };
        self.factored = true;
        Ok(())
    }

    /// Solves `(H + τD) d = rhs` in place (`rhs` taken as zero at the fixed
    /// DOFs, where `d` is zero; `h` the matrix of the last factorisation,
    /// unchanged) by CG from `d = 0`
    /// until `|r| ≤ tolerance · |rhs|` or `max_iterations`
    /// products; the last iterate is returned in either case (every CG
    /// iterate of a positive definite system is a descent direction of the
    /// quadratic model).
    ///
    /// The search directions use the flexible (Polak–Ribière) coefficient
    /// `β = r₊ᵀ(z₊ − z) / rᵀz`, equal to the usual `r₊ᵀz₊ / rᵀz` for an exact
    /// symmetric preconditioner and robust to one applied with rounding
    /// errors ([`SolvePrecision::Single`]), which is not exactly linear or
    /// symmetric.
    ///
    /// Errors: [`FactorizationError::NegativeCurvature`] when a search
    /// direction `p` has `pᵀ(H + τD)p ≤ 0` (the matrix is not positive
    /// definite).
    ///
    /// # Panics
    /// If no factorisation succeeded yet, or `h` or `rhs` does not fit.
    pub fn solve_in_place(
        &mut self,
        h: &SparseColMat<usize, f64>,
        rhs: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> Result<CgReport, FactorizationError> {
        assert!(
            self.factored,
            "solve_in_place needs a successful factorize first"
        );
        assert_eq!(h.val().len(), self.len, "h has another pattern");
        assert_eq!(rhs.len(), self.fixed.len(), "rhs has another dimension");
        self.r.copy_from_slice(rhs);
        for (r, &f) in self.r.iter_mut().zip(&self.fixed) {
            if f {
                *r = 0.0;
            }
        }
        rhs.fill(0.0);
        let b_norm = dot(&self.r, &self.r).sqrt();
        if b_norm == 0.0 {
            return Ok(CgReport {
                iterations: 0,
                relative_residual: 0.0,
            });
        }
        let x = rhs;
        self.precondition();
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        let mut residual = b_norm;
        let mut iterations = 0;
        while iterations < max_iterations {
            iterations += 1;
            pinned_mul_into(
                h,
                &self.fixed,
                &self.diagonal,
                self.shift,
                &self.p,
                &mut self.q,
            );
            let curvature = dot(&self.p, &self.q);
            if curvature.is_nan() || curvature <= 0.0 {
                return Err(FactorizationError::NegativeCurvature {
                    iteration: iterations,
                });
            }
            let alpha = rz / curvature;
            for i in 0..x.len() {
                x[i] += alpha * self.p[i];
                self.r[i] -= alpha * self.q[i];
            }
            residual = dot(&self.r, &self.r).sqrt();
            if residual <= tolerance * b_norm {
                break;
            }
            std::mem::swap(&mut self.z, &mut self.z_previous);
            self.precondition();
            let rz_next = dot(&self.r, &self.z);
            let beta = (rz_next - dot(&self.r, &self.z_previous)) / rz;
            rz = rz_next;
            for (p, z) in self.p.iter_mut().zip(&self.z) {
                *p = z + beta * *p;
            }
        }
        Ok(CgReport {
            iterations,
            relative_residual: residual / b_norm,
        })
    }

    /// `z = M⁻¹ r` with `M` the block diagonal of the matrix.
    fn precondition(&mut self) {
        self.z.copy_from_slice(&self.r);
        let m = self.z.len() / self.blocks.len();
        let parts: Vec<(&mut Block, &mut [f64])> =
            self.blocks.iter_mut().zip(self.z.chunks_mut(m)).collect();
        // The block solves cannot fail: the error type has no values.
        let Ok(_) = try_map(parts, |(block, z)| {
            block.cholesky.solve_in_place(z);
            Ok::<_, Infallible>(())
        });
    }

    /// Whether DOF `p` is fixed.
    pub fn is_fixed(&self, p: usize) -> bool {
        self.fixed[p]
    }

    /// How many symbolic analyses the diagonal blocks hold (blocks of one
    /// pattern share theirs, see [`Self::new`]).
    pub fn distinct_analyses(&self) -> usize {
        (0..self.blocks.len())
            .filter(|&i| {
                !self.blocks[..i]
                    .iter()
                    .any(|b| b.cholesky.shares_analysis_with(&self.blocks[i].cholesky))
            })
            .count()
    }
}

/// The pattern of the diagonal block of a matrix on DOFs
/// `offset .. offset + m`, and where its entries come from.
struct BlockPattern {
    offset: usize,
    m: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// For every entry: its index in the whole matrix's values.
    source: Vec<usize>,
}

impl BlockPattern {
    fn of(pattern: &SymbolicSparseColMat<usize>, offset: usize, m: usize) -> Self {
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        let most = cp[offset + m] - cp[offset];
        let mut col_ptr = Vec::with_capacity(m + 1);
        let (mut row_idx, mut source) = (Vec::with_capacity(most), Vec::with_capacity(most));
        col_ptr.push(0);
        for c in offset..offset + m {
            for k in cp[c]..cp[c + 1] {
                let r = ri[k];
                if (offset..offset + m).contains(&r) {
                    row_idx.push(r - offset);
                    source.push(k);
                }
            }
            col_ptr.push(row_idx.len());
        }
        Self {
            offset,
            m,
            col_ptr,
            row_idx,
            source,
        }
    }

    fn same_as(&self, other: &Self) -> bool {
        self.col_ptr == other.col_ptr && self.row_idx == other.row_idx
    }
}

/// The block of `pattern` (the DOFs flagged in `fixed` pinned), with a
/// symbolic Cholesky analysis of its own, or shared with `analysed` (a
/// block of the same pattern).
fn diagonal_block(
    pattern: BlockPattern,
    fixed: &[bool],
    precision: SolvePrecision,
    analysed: Option<&ShiftedCholesky>,
) -> Result<Block, FactorizationError> {
    let BlockPattern {
        offset,
        m,
        col_ptr,
        row_idx,
        source,
    } = pattern;
    let symbolic = SymbolicSparseColMat::new_checked(m, m, col_ptr, None, row_idx);
    let local_fixed: Vec<usize> = (0..m).filter(|&i| fixed[offset + i]).collect();
    let mut cholesky = match analysed {
        Some(c) => c.with_same_pattern(&local_fixed)?,
        None => ShiftedCholesky::new(&symbolic, &local_fixed)?,
    };
    cholesky.set_solve_precision(precision);
    let values = vec![0.0; source.len()];
    Ok(Block {
        offset,
        matrix: SparseColMat::new(symbolic, values),
        source,
        cholesky,
    })
}

/// The shift `τD`, `D = diag(|H_cc| + floor)`, of a product.
#[derive(Debug, Clone, Copy)]
struct Shift {
    tau: f64,
    floor: f64,
}

/// `q = (H + τD) p` with the DOFs flagged in `fixed` pinned (identity rows
/// and columns), for `p` zero at the fixed DOFs (as every CG search
/// direction is: the residual is zero there and the pinned blocks' factors
/// map it to zero); `diagonal` the positions of `H`'s diagonal entries.
/// Column by column, `q_c = Σ_k H_{r_k c} p_{r_k}` (`H` symmetric, both
/// triangles stored) plus the shift, or `p_c` at a fixed DOF, so every
/// entry of `q` is written by one task (in parallel on native targets; the
/// same bits for any number of threads). With `τ = 0` these are the bits
/// of the product with the pinned matrix.
fn pinned_mul_into(
    h: &SparseColMat<usize, f64>,
    fixed: &[bool],
    diagonal: &[usize],
    shift: Shift,
    p: &[f64],
    q: &mut [f64],
) {
    let (sym, val) = h.parts();
    let (cp, ri) = (sym.col_ptr(), sym.row_idx());
    let column = |c: usize| -> f64 {
        if fixed[c] {
            return p[c];
        }
        let sum: f64 = (cp[c]..cp[c + 1]).map(|k| val[k] * p[ri[k]]).sum();
        if shift.tau == 0.0 {
            sum
        } else {
            sum + shift.tau * (val[diagonal[c]].abs() + shift.floor) * p[c]
        }
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        q.par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(c, qc)| *qc = column(c));
    }
    #[cfg(target_arch = "wasm32")]
    for (c, qc) in q.iter_mut().enumerate() {
        *qc = column(c);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
