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
//!
//! Block Jacobi alone sees a path's coupling in time as a discrete
//! Laplacian, whose condition number grows with the square of the path's
//! length; by default ([`BlockElimination::AlternateBlocks`]) the even
//! blocks, coupled only to odd ones, are eliminated exactly by their own
//! factors and CG runs on the odd blocks' Schur complement (odd–even
//! reduction; the odd blocks are eliminated instead where the even ones
//! cannot be): FAUST `K = 8`, the geodesic's CG iterations at `K = 8` 128 →
//! 33 on `tr_reg_000 → tr_reg_003`.

use std::convert::Infallible;

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::linear::{
    FactorizationError, ShiftedCholesky, SolvePrecision, diagonal_floor, diagonal_positions,
};
use crate::parallel::{join, threads, try_map};

/// The shifts [`BlockJacobiCg::factorize_shifting_failed_blocks`] needed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BlockShifts {
    /// The largest `τ` of a block's `H_b + τD_b` (0: every block factorised
    /// unshifted).
    pub largest: f64,
    /// How many of the shifts the block that needed the most tried (0: none).
    pub tried: usize,
}

/// What one [`BlockJacobiCg::solve_in_place`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgReport {
    /// CG iterations (matrix products).
    pub iterations: usize,
    /// `|r| / |b|` of the returned solution (of the last CG iterate
    /// before a step to the trust region's boundary).
    pub relative_residual: f64,
    /// Why CG stopped.
    pub end: CgEnd,
    /// The decrease `bᵀd − ½ dᵀAd` of the quadratic model
    /// `m(d) = ½ dᵀAd − bᵀd` from `d = 0` to the returned `d` (`A = H + τD`
    /// pinned, `b` the right-hand side; for `b = −∇f` it is the decrease of
    /// `f` that a Newton step predicts, units of `f`).
    pub model_decrease: f64,
}

/// Why a [`BlockJacobiCg`] solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CgEnd {
    /// `|r| ≤ tolerance · |b|`.
    Converged,
    /// After `max_iterations` products.
    IterationLimit,
    /// The next iterate would have left the trust region: the step ends
    /// on its boundary ([`BlockJacobiCg::solve_in_trust_region`]).
    Boundary,
    /// A search direction of non-positive curvature, followed to the trust
    /// region's boundary (or, in an unbounded region, not followed: the
    /// last iterate is returned).
    NegativeCurvature,
}

/// How [`BlockJacobiCg`] treats the diagonal blocks of a matrix whose
/// blocks of even index are coupled only to blocks of odd index (a path
/// Hessian: block `b` is interior shape `y_{b+1}`, coupled to its two
/// neighbours only).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BlockElimination {
    /// CG on the whole matrix, every diagonal block in the preconditioner
    /// (block Jacobi).
    Nothing,
    /// The blocks of even index `0, 2, 4, …` eliminated exactly by their
    /// own Cholesky factors, CG on the Schur complement
    /// `S = H_oo − H_oe H_ee⁻¹ H_eo` of the odd ones, preconditioned by
    /// the odd diagonal blocks (odd–even reduction, one step of cyclic
    /// reduction): for a path of `K − 1` interior shapes, block Jacobi sees
    /// the path's coupling in time as the discrete Laplacian on `K − 1`
    /// nodes (condition number `≈ (2K/π)²`), the reduced system as that on
    /// `K/2 − 1` nodes, a quarter of it, at the same cost per iteration:
    /// the even blocks' solves inside each product by `S` take the place
    /// of their preconditioner solves. The odd blocks are eliminated
    /// instead (CG on the even ones) where the even blocks are coupled
    /// among themselves, one of their factors is shifted
    /// ([`BlockJacobiCg::factorize_shifting_failed_blocks`]) or the even
    /// start leaves the trust region; where neither parity can be
    /// eliminated so, [`BlockJacobiCg`] falls back to
    /// [`BlockElimination::Nothing`].
    #[default]
    AlternateBlocks,
}

/// One diagonal block: where it starts, and its factorisation (which reads
/// the block's entries from the full matrix's values, pins the block's
/// fixed DOFs and adds the shift).
struct Block {
    offset: usize,
    cholesky: ShiftedCholesky,
}

impl Block {
    /// Factorises the block's part of `H + shift·D` (the values `full` of
    /// the whole matrix); a failed pivot is reported at its index in the
    /// whole matrix.
    fn factorize(
        &mut self,
        full: &[f64],
        shift: f64,
        floor: f64,
    ) -> Result<(), FactorizationError> {
        self.cholesky
            .factorize_values(full, shift, floor)
            .map_err(|e| match e {
                FactorizationError::NotPositiveDefinite { index } => {
                    FactorizationError::NotPositiveDefinite {
                        index: self.offset + index,
                    }
                }
                other => other,
            })
    }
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
    /// The pattern's rows by blocks, when every column repeats one base
    /// column block row by block row (a path Hessian; `None` otherwise).
    block_rows: Option<BlockRows>,
    diagonal: Vec<usize>,
    fixed: Vec<bool>,
    blocks: Vec<Block>,
    /// `τ` and `ε` of the last factorisation's matrix (`D = diag(|H_cc| +
    /// ε)`), which CG multiplies by …
    shift: Shift,
    /// Which diagonal blocks' factors are of a block more shifted than the
    /// matrix's ([`Self::factorize_shifted_blocks`],
    /// [`Self::factorize_shifting_failed_blocks`]): those blocks cannot be
    /// eliminated.
    shifted: Vec<bool>,
    /// How the block solves of the preconditioner share the threads.
    schedule: Schedule,
    /// For each parity (`EVEN`, `ODD`), whether its blocks may be
    /// eliminated ([`BlockElimination::AlternateBlocks`] asked for, and
    /// each block of that parity coupled to blocks of the other alone).
    eliminable: [bool; 2],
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
        elimination: BlockElimination,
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
        let blocks: Vec<Block> = blocks.into_iter().map(|(_, block)| block).collect();
        let blocks_len = blocks.len();
        let schedule = Schedule::for_blocks(blocks_len, threads());
        let eliminable = [EVEN, ODD].map(|parity| {
            elimination == BlockElimination::AlternateBlocks
                && blocks_len >= 2
                && blocks_decouple(pattern, m, parity)
        });
        Ok(Self {
            len: pattern.row_idx().len(),
            block_rows: BlockRows::of(pattern, m),
            diagonal,
            fixed: mask,
            blocks,
            shift: Shift {
                tau: 0.0,
                floor: 0.0,
            },
            shifted: vec![false; blocks_len],
            factored: false,
            schedule,
            eliminable,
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
        self.factorize_blocks(h, shift, shift)
    }

    /// Prepares CG on `H` itself (no shift) preconditioned by the
    /// factors of the diagonal blocks of `H + τD` (`τ = block_shift > 0`),
    /// for an `H` whose blocks are not all positive definite: CG on an
    /// indefinite matrix is useful only truncated to a trust region
    /// ([`Self::solve_in_trust_region`], which meets its negative
    /// curvature), and needs a positive definite preconditioner. The
    /// solves run block Jacobi ([`BlockElimination::Nothing`]): eliminating
    /// indefinite blocks would not keep the whole system's model.
    ///
    /// Errors: as [`Self::factorize`], when a block of `H + τD` is not
    /// positive definite.
    ///
    /// # Panics
    /// If `h` does not have the pattern given to [`Self::new`], or
    /// `block_shift` is not positive.
    pub fn factorize_shifted_blocks(
        &mut self,
        h: &SparseColMat<usize, f64>,
        block_shift: f64,
    ) -> Result<(), FactorizationError> {
        assert!(block_shift > 0.0, "the blocks' shift must be positive");
        self.factorize_blocks(h, 0.0, block_shift)
    }

    /// Prepares CG on `H` itself (no shift), preconditioned by the factors
    /// of its diagonal blocks where they are positive definite, and of
    /// `H_b + τD_b` for each block `b` that is not, with `τ` the first of
    /// `block_shifts` (increasing, positive) that factorises it. As
    /// [`Self::factorize_shifted_blocks`] with one `τ` for every block, but
    /// neither shifting nor factorising again the blocks that factorise as
    /// they are (FAUST `K = 8`: one of seven blocks, typically, is
    /// indefinite where the path Hessian is). A shifted block cannot be
    /// eliminated: the solves eliminate the blocks of the other parity
    /// where those all factorised as they are
    /// ([`BlockElimination::AlternateBlocks`]; FAUST `K = 8`,
    /// `tr_reg_024 → tr_reg_063`: the shifted blocks were all even in four
    /// of five such iterations), and run block Jacobi where both parities
    /// have a shifted block.
    ///
    /// Errors: [`FactorizationError::NotPositiveDefinite`] for a block that
    /// none of the shifts makes positive definite.
    ///
    /// # Panics
    /// If `h` does not have the pattern given to [`Self::new`], or a shift
    /// is not positive.
    pub fn factorize_shifting_failed_blocks(
        &mut self,
        h: &SparseColMat<usize, f64>,
        block_shifts: &[f64],
    ) -> Result<BlockShifts, FactorizationError> {
        assert_eq!(h.val().len(), self.len, "h has another pattern");
        assert!(
            block_shifts.iter().all(|&tau| tau > 0.0),
            "the blocks' shifts must be positive"
        );
        self.factored = false;
        let floor = diagonal_floor(h, &self.fixed, &self.diagonal);
        let full = h.val();
        let used = try_map(self.blocks.iter_mut().collect(), |block| {
            let mut outcome = block.factorize(full, 0.0, floor);
            let mut used = BlockShifts::default();
            for &tau in block_shifts {
                if !matches!(outcome, Err(FactorizationError::NotPositiveDefinite { .. })) {
                    break;
                }
                used = BlockShifts {
                    largest: tau,
                    tried: used.tried + 1,
                };
                outcome = block.factorize(full, tau, floor);
            }
            outcome.map(|()| used)
        })?;
        for (shifted, u) in self.shifted.iter_mut().zip(&used) {
            *shifted = u.tried > 0;
        }
        let used = used
            .iter()
            .fold(BlockShifts::default(), |a, b| BlockShifts {
                largest: a.largest.max(b.largest),
                tried: a.tried.max(b.tried),
            });
        self.shift = Shift { tau: 0.0, floor };
        self.factored = true;
        Ok(used)
    }

    /// The factorisation for products by `H + shift·D` and block factors
    /// of `H + block_shift·D`.
    fn factorize_blocks(
        &mut self,
        h: &SparseColMat<usize, f64>,
        shift: f64,
        block_shift: f64,
    ) -> Result<(), FactorizationError> {
        assert_eq!(h.val().len(), self.len, "h has another pattern");
        self.factored = false;
        let floor = diagonal_floor(h, &self.fixed, &self.diagonal);
        let full = h.val();
        try_map(self.blocks.iter_mut().collect(), |block| {
            block.factorize(full, block_shift, floor)
        })?;
        self.shift = Shift { tau: shift, floor };
        self.shifted.fill(block_shift > shift);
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
        self.solve_truncated(h, rhs, tolerance, max_iterations, None)
    }

    /// [`Self::solve_in_place`] truncated to the trust region `|d| ≤ radius`
    /// (Euclidean norm over all DOFs; `radius` may be infinite) as
    /// Steihaug and Toint truncate CG: where the next iterate would leave
    /// the region, the step stops on its boundary ([`CgEnd::Boundary`]),
    /// and a search direction `p` of non-positive curvature is followed
    /// from the current iterate to the boundary
    /// ([`CgEnd::NegativeCurvature`]; in an unbounded region the current
    /// iterate is returned). Every iterate and boundary step lowers the
    /// quadratic model, so the step is a descent direction of it wherever
    /// the matrix is indefinite ([`CgReport::model_decrease`] says by how
    /// much). With [`BlockElimination::AlternateBlocks`] the iterates are
    /// those of the whole system (the even blocks' parts included), so the
    /// region bounds the whole step.
    ///
    /// Errors: [`FactorizationError::NegativeCurvature`] only where
    /// negative curvature comes before any decrease of the model (the first
    /// search direction of an unbounded region's block-Jacobi CG).
    ///
    /// # Panics
    /// As [`Self::solve_in_place`], and if `radius` is not positive.
    pub fn solve_in_trust_region(
        &mut self,
        h: &SparseColMat<usize, f64>,
        rhs: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        radius: f64,
    ) -> Result<CgReport, FactorizationError> {
        assert!(radius > 0.0, "the trust region's radius must be positive");
        self.solve_truncated(h, rhs, tolerance, max_iterations, Some(radius))
    }

    /// [`Self::solve_in_place`] (`radius` none) or
    /// [`Self::solve_in_trust_region`].
    fn solve_truncated(
        &mut self,
        h: &SparseColMat<usize, f64>,
        rhs: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        radius: Option<f64>,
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
                end: CgEnd::Converged,
                model_decrease: 0.0,
            });
        }
        let x = rhs;
        // The odd–even reduction, eliminating the even blocks, or the odd
        // ones where an even block's factor is shifted or the even start
        // leaves the trust region; block Jacobi (below) where neither
        // parity can be eliminated so.
        for parity in [EVEN, ODD] {
            if !self.eliminable[parity] || self.shifted.iter().skip(parity).step_by(2).any(|&s| s) {
                continue;
            }
            let reduced =
                self.solve_reduced(h, x, b_norm, tolerance, max_iterations, radius, parity)?;
            if let Some(report) = reduced {
                return Ok(report);
            }
        }
        self.precondition();
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        let mut residual = b_norm;
        let mut iterations = 0;
        let mut model = Model::default();
        let mut end = CgEnd::IterationLimit;
        while iterations < max_iterations {
            iterations += 1;
            pinned_mul_into(
                h,
                self.block_rows.as_ref(),
                &self.fixed,
                &self.diagonal,
                self.shift,
                &self.p,
                &mut self.q,
                Product::Whole,
            );
            let direction = Direction {
                p: &self.p,
                curvature: dot(&self.p, &self.q),
                slope: dot(&self.r, &self.p),
            };
            let alpha = rz / direction.curvature;
            if let Some(stop) = truncate(radius, direction, alpha, x, &mut model, iterations)? {
                end = stop;
                break;
            }
            for i in 0..x.len() {
                x[i] += alpha * self.p[i];
                self.r[i] -= alpha * self.q[i];
            }
            residual = dot(&self.r, &self.r).sqrt();
            if residual <= tolerance * b_norm {
                end = CgEnd::Converged;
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
            end,
            model_decrease: -model.value,
        })
    }

    /// [`Self::solve_truncated`] by [`BlockElimination::AlternateBlocks`],
    /// `self.r` holding the right-hand side `b` (zero at the fixed DOFs)
    /// of norm `b_norm > 0` and `x` zero. Subscripts `e`, `o`: the blocks
    /// of index parity `eliminated` (`b mod 2`: even by default, odd where
    /// an even block's factor is shifted or the even start left the trust
    /// region) and the others; `A = H + τD` pinned.
    ///
    /// CG solves `S x_o = b_o − A_oe A_ee⁻¹ b_e` with `S = A_oo −
    /// A_oe A_ee⁻¹ A_eo`, preconditioned by the `o` diagonal blocks; each
    /// product `S p_o` is `(A [−A_ee⁻¹ A_eo p_o; p_o])_o`. The residual of
    /// the whole system at `x = [A_ee⁻¹ (b_e − A_eo x_o); x_o]` is zero on
    /// the `e` blocks and the reduced residual on the `o` ones, so CG
    /// stops on the same `|r| ≤ tolerance · |b|` as block Jacobi does.
    ///
    /// The whole iterate is kept (its `e` part `x_e = A_ee⁻¹ (b_e −
    /// A_eo x_o)` moves by `α p_e`, `p_e = −A_ee⁻¹ A_eo p_o`, with each
    /// step `α p_o`) for the trust region, which bounds the whole step; the
    /// model is that of the whole system, `m(x) = −½ b_eᵀA_ee⁻¹b_e +
    /// m_S(x_o)` with `m_S` the reduced system's, whose curvature along
    /// `p_o` is the whole system's along `[p_e; p_o]`. Where the start
    /// `[A_ee⁻¹ b_e; 0]` lies outside the trust region, nothing is solved
    /// (`None`, `x` zero, `self.r` still `b`).
    fn solve_reduced(
        &mut self,
        h: &SparseColMat<usize, f64>,
        x: &mut [f64],
        b_norm: f64,
        tolerance: f64,
        max_iterations: usize,
        radius: Option<f64>,
        eliminated: usize,
    ) -> Result<Option<CgReport>, FactorizationError> {
        let m = self.r.len() / self.blocks.len();
        let kept = 1 - eliminated;
        let whole = Product::Blocks { m, parity: kept };
        let coupling = Product::OffDiagonal {
            m,
            parity: eliminated,
        };
        // `q ← (A p)` restricted as `part` says.
        let (rows, fixed, diagonal, shift) = (
            self.block_rows.as_ref(),
            &self.fixed,
            &self.diagonal,
            self.shift,
        );
        let mul = |p: &[f64], q: &mut [f64], part: Product| {
            pinned_mul_into(h, rows, fixed, diagonal, shift, p, q, part);
        };
        // r_o = b_o − A_oe A_ee⁻¹ b_e (r_e keeps b_e for the end).
        self.p.copy_from_slice(&self.r);
        solve_blocks(
            &mut self.blocks,
            &mut self.p,
            eliminated,
            BlockSolve::Elimination,
        );
        // The start x = [A_ee⁻¹ b_e; 0], the minimum of the model over the
        // `e` blocks, and its model value −½ b_eᵀ A_ee⁻¹ b_e.
        let mut model = Model::default();
        for (b, (chunk, x)) in self.p.chunks_mut(m).zip(x.chunks_mut(m)).enumerate() {
            if b % 2 == eliminated {
                x.copy_from_slice(chunk);
                chunk.iter_mut().for_each(|v| *v = -*v);
            } else {
                chunk.fill(0.0);
            }
        }
        model.value = -0.5 * dot(x, &self.r);
        if radius.is_some_and(|r| dot(x, x) >= r * r) {
            // The start already leaves the region, and its point on the
            // boundary would move the `e` blocks alone: the caller tries
            // the other parity, then block Jacobi from zero.
            x.fill(0.0);
            return Ok(None);
        }
        mul(&self.p, &mut self.q, whole);
        for (r, q) in parity_blocks_mut(&mut self.r, m, kept).zip(parity_blocks(&self.q, m, kept)) {
            for (ri, qi) in r.iter_mut().zip(q) {
                *ri += qi;
            }
        }
        precondition_parity(&mut self.blocks, &self.r, &mut self.z, kept);
        self.p.copy_from_slice(&self.z);
        let mut rz = dot_parity(&self.r, &self.z, m, kept);
        let mut residual = dot_parity(&self.r, &self.r, m, kept).sqrt();
        let mut iterations = 0;
        let mut end = if residual > 0.0 {
            CgEnd::IterationLimit
        } else {
            CgEnd::Converged
        };
        // At least one iteration, as block Jacobi takes: a zero `x_o` would
        // move the `e` blocks alone.
        while iterations < max_iterations && residual > 0.0 {
            iterations += 1;
            // q_o = S p_o: p_e = −A_ee⁻¹ A_eo p_o, then (A p)_o.
            mul(&self.p, &mut self.q, coupling);
            solve_blocks(
                &mut self.blocks,
                &mut self.q,
                eliminated,
                BlockSolve::Elimination,
            );
            for (b, (p, q)) in self.p.chunks_mut(m).zip(self.q.chunks(m)).enumerate() {
                if b % 2 == eliminated {
                    for (pi, qi) in p.iter_mut().zip(q) {
                        *pi = -qi;
                    }
                }
            }
            mul(&self.p, &mut self.q, whole);
            let direction = Direction {
                p: &self.p,
                curvature: dot_parity(&self.p, &self.q, m, kept),
                slope: dot_parity(&self.r, &self.p, m, kept),
            };
            let alpha = rz / direction.curvature;
            if let Some(stop) = truncate(radius, direction, alpha, x, &mut model, iterations)? {
                end = stop;
                break;
            }
            for (b, (x, p)) in x.chunks_mut(m).zip(self.p.chunks(m)).enumerate() {
                if b % 2 == eliminated {
                    axpy(x, alpha, p);
                }
            }
            for ((x, r), (p, q)) in parity_blocks_mut(x, m, kept)
                .zip(parity_blocks_mut(&mut self.r, m, kept))
                .zip(parity_blocks(&self.p, m, kept).zip(parity_blocks(&self.q, m, kept)))
            {
                for i in 0..x.len() {
                    x[i] += alpha * p[i];
                    r[i] -= alpha * q[i];
                }
            }
            residual = dot_parity(&self.r, &self.r, m, kept).sqrt();
            if residual <= tolerance * b_norm {
                end = CgEnd::Converged;
                break;
            }
            std::mem::swap(&mut self.z, &mut self.z_previous);
            precondition_parity(&mut self.blocks, &self.r, &mut self.z, kept);
            let rz_next = dot_parity(&self.r, &self.z, m, kept);
            let beta = (rz_next - dot_parity(&self.r, &self.z_previous, m, kept)) / rz;
            rz = rz_next;
            for (p, z) in
                parity_blocks_mut(&mut self.p, m, kept).zip(parity_blocks(&self.z, m, kept))
            {
                for (pi, zi) in p.iter_mut().zip(z) {
                    *pi = zi + beta * *pi;
                }
            }
        }
        // x_e = A_ee⁻¹ (b_e − A_eo x_o).
        mul(x, &mut self.q, coupling);
        for (b, (x, (r, q))) in x
            .chunks_mut(m)
            .zip(self.r.chunks(m).zip(self.q.chunks(m)))
            .enumerate()
        {
            if b % 2 == eliminated {
                for i in 0..x.len() {
                    x[i] = r[i] - q[i];
                }
            }
        }
        solve_blocks(&mut self.blocks, x, eliminated, BlockSolve::Elimination);
        Ok(Some(CgReport {
            iterations,
            relative_residual: residual / b_norm,
            end,
            model_decrease: -model.value,
        }))
    }

    /// `z = M⁻¹ r` with `M` the block diagonal of the matrix.
    fn precondition(&mut self) {
        self.z.copy_from_slice(&self.r);
        let m = self.z.len() / self.blocks.len();
        let parts = self.blocks.iter_mut().zip(self.z.chunks_mut(m)).collect();
        preconditioner_solves(parts, self.schedule);
    }

    /// Whether DOF `p` is fixed.
    pub fn is_fixed(&self, p: usize) -> bool {
        self.fixed[p]
    }

    /// Replaces the fixed DOFs (the blocks' patterns and analyses are
    /// kept; the next solve needs a factorisation): the same solver as
    /// [`Self::new`] with these DOFs fixed would be.
    ///
    /// # Panics
    /// If a DOF in `fixed` is out of range.
    pub fn set_fixed(&mut self, fixed: &[usize]) {
        self.fixed.fill(false);
        for &p in fixed {
            self.fixed[p] = true;
        }
        for block in &mut self.blocks {
            let local = block_fixed(&self.fixed, block.offset, block.cholesky.dim());
            block.cholesky.set_fixed(&local);
        }
        self.factored = false;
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

/// The quadratic model `m(x) = ½ xᵀAx − bᵀx` at CG's iterate.
#[derive(Debug, Default, Clone, Copy)]
struct Model {
    value: f64,
}

impl Model {
    /// Moves the iterate by `τ p`, where `rᵀp = slope` (`r = b − Ax`) and
    /// `pᵀAp = curvature`: `m(x + τp) = m(x) − τ rᵀp + ½ τ² pᵀAp`.
    fn advance(&mut self, tau: f64, slope: f64, curvature: f64) {
        self.value += tau * (0.5 * tau * curvature - slope);
    }
}

/// A CG search direction `p` (of the whole system, even blocks included)
/// with `pᵀAp = curvature` and `rᵀp = slope` (`r = b − Ax` at the
/// iterate; of the reduced system for the odd–even reduction, whose
/// model and curvature along `p_o` are the whole system's).
#[derive(Clone, Copy)]
struct Direction<'a> {
    p: &'a [f64],
    curvature: f64,
    slope: f64,
}

/// One iteration of truncated CG from the iterate `x` along `direction`:
/// `Ok(None)` when its step `α p` stays in the trust region (the model
/// advanced to it; the caller moves `x` and the residual), `Ok(Some(why))`
/// when `x` was moved by `τ p` to the boundary instead (or not at all, at
/// negative curvature in an unbounded region) and CG ends. Without a trust
/// region non-positive (or NaN) curvature is an error, as it is in an
/// unbounded region at a zero iterate (nothing lowers the model yet).
fn truncate(
    radius: Option<f64>,
    direction: Direction<'_>,
    alpha: f64,
    x: &mut [f64],
    model: &mut Model,
    iteration: usize,
) -> Result<Option<CgEnd>, FactorizationError> {
    let Direction {
        p,
        curvature,
        slope,
    } = direction;
    let negative = FactorizationError::NegativeCurvature { iteration };
    if curvature.is_nan() {
        return Err(negative);
    }
    let stop = match radius {
        None if curvature <= 0.0 => return Err(negative),
        None => None,
        Some(radius) => {
            let (xx, xp, pp) = (dot(x, x), dot(x, p), dot(p, p));
            if curvature <= 0.0 {
                if radius.is_infinite() && xx == 0.0 {
                    return Err(negative);
                }
                let tau = if radius.is_infinite() {
                    0.0
                } else {
                    super::trust::step_to_boundary(xx, xp, pp, radius)
                };
                Some((tau, CgEnd::NegativeCurvature))
            } else if xx + alpha * (2.0 * xp + alpha * pp) >= radius * radius {
                let tau = super::trust::step_to_boundary(xx, xp, pp, radius);
                Some((tau, CgEnd::Boundary))
            } else {
                None
            }
        }
    };
    match stop {
        Some((tau, why)) => {
            model.advance(tau, slope, curvature);
            axpy(x, tau, p);
            Ok(Some(why))
        }
        None => {
            model.advance(alpha, slope, curvature);
            Ok(None)
        }
    }
}

/// `y += a x`.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// Whether no column of a block (size `m`) of index parity `parity`
/// (`b mod 2`) has a row in another block of that parity
/// ([`BlockElimination::AlternateBlocks`] needs the eliminated diagonal
/// blocks to be all of the eliminated part).
fn blocks_decouple(pattern: &SymbolicSparseColMat<usize>, m: usize, parity: usize) -> bool {
    let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
    (0..pattern.ncols())
        .filter(|c| c / m % 2 == parity)
        .all(|c| {
            ri[cp[c]..cp[c + 1]]
                .iter()
                .all(|&r| r / m % 2 != parity || r / m == c / m)
        })
}

/// The blocks of size `m` of `v` of index parity `parity`.
fn parity_blocks(v: &[f64], m: usize, parity: usize) -> impl Iterator<Item = &[f64]> {
    v.chunks(m).skip(parity).step_by(2)
}

/// [`parity_blocks`], mutably.
fn parity_blocks_mut(v: &mut [f64], m: usize, parity: usize) -> impl Iterator<Item = &mut [f64]> {
    v.chunks_mut(m).skip(parity).step_by(2)
}

/// `aᵀb` over the blocks of size `m` of index parity `parity`.
fn dot_parity(a: &[f64], b: &[f64], m: usize, parity: usize) -> f64 {
    parity_blocks(a, m, parity)
        .zip(parity_blocks(b, m, parity))
        .map(|(a, b)| dot(a, b))
        .sum()
}

/// What a block solve of [`solve_blocks`] is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BlockSolve {
    /// A preconditioner's: in the blocks' solve precision, balanced over
    /// the threads as [`Schedule`] says.
    Preconditioner,
    /// An elimination's, part of the operator CG works on and of the
    /// solution: in `f64` (an `f32` solve of a stiff block is off by far
    /// more than CG's tolerance).
    Elimination,
}

/// The parity of the blocks `0, 2, 4, …` ([`BlockElimination::AlternateBlocks`]
/// eliminates them where it can) …
const EVEN: usize = 0;
/// … and of the blocks `1, 3, 5, …` (CG's unknowns, or the eliminated
/// blocks where the even ones cannot be eliminated).
const ODD: usize = 1;

/// `z_o = A_oo⁻¹ r_o` by the factors of the blocks of index parity
/// `parity` (applied as the preconditioner, in its precision; `z` is a
/// copy of `r` on the other blocks, unused).
fn precondition_parity(blocks: &mut [Block], r: &[f64], z: &mut [f64], parity: usize) {
    z.copy_from_slice(r);
    solve_blocks(blocks, z, parity, BlockSolve::Preconditioner);
}

/// Solves the blocks of index parity `parity` (`b mod 2`) in place in `v`
/// with their factors, as `kind` says.
fn solve_blocks(blocks: &mut [Block], v: &mut [f64], parity: usize, kind: BlockSolve) {
    let m = v.len() / blocks.len();
    let parts: Vec<(&mut Block, &mut [f64])> = blocks
        .iter_mut()
        .zip(v.chunks_mut(m))
        .skip(parity)
        .step_by(2)
        .collect();
    match kind {
        BlockSolve::Elimination => {
            let Ok(_) = try_map(parts, |(block, z)| {
                block.cholesky.solve_in_place_double(z);
                Ok::<_, Infallible>(())
            });
        }
        BlockSolve::Preconditioner => {
            let schedule = Schedule::for_blocks(parts.len(), threads());
            preconditioner_solves(parts, schedule);
        }
    }
}

/// The preconditioner's solves of `parts` (each block's factor on its
/// slice, in the blocks' solve precision), shared over the threads as
/// `schedule` says.
fn preconditioner_solves(mut parts: Vec<(&mut Block, &mut [f64])>, schedule: Schedule) {
    match schedule {
        Schedule::Whole => {
            // The block solves cannot fail: the error type has no values.
            let Ok(_) = try_map(parts, |(block, z)| {
                block.cholesky.solve_in_place(z);
                Ok::<_, Infallible>(())
            });
        }
        Schedule::TwoThreadsOdd => two_thread_solves(&mut parts),
    }
}

/// How the block solves of one preconditioner application share the
/// threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Schedule {
    /// Each block's solve is one task.
    Whole,
    /// An odd number `n ≥ 3` of blocks on two threads, the last two
    /// blocks' solves split into their halves ([`two_thread_solves`]).
    TwoThreadsOdd,
}

impl Schedule {
    fn for_blocks(blocks: usize, threads: usize) -> Self {
        if threads == 2 && blocks >= 3 && blocks % 2 == 1 {
            Self::TwoThreadsOdd
        } else {
            Self::Whole
        }
    }
}

/// The solves of `n = 2h + 1` blocks of equal size on two threads in the
/// time of `n` block solves instead of `n + 1` (a block's solve with `L`
/// and its solve with `Lᵀ` each take half of it): one thread solves blocks
/// `0 … h−1` while the other solves blocks `h … 2h−2` and the forward
/// halves of the last two, then each thread finishes one of the last two.
/// The results are those of the blocks' whole solves, bit for bit.
/// (A path of `K = 8` segments has seven interior shapes, `K = 4` three:
/// whole solves left one thread idle for an eighth and a quarter of every
/// application.)
fn two_thread_solves(parts: &mut [(&mut Block, &mut [f64])]) {
    let h = parts.len() / 2;
    let (first, rest) = parts.split_at_mut(h);
    let split = rest.len() - 2;
    let (middle, last) = rest.split_at_mut(split);
    join(
        || {
            for (block, z) in first.iter_mut() {
                block.cholesky.solve_in_place(z);
            }
        },
        || {
            for (block, z) in middle.iter_mut() {
                block.cholesky.solve_in_place(z);
            }
            for (block, z) in last.iter_mut() {
                block.cholesky.solve_forward_in_place(z);
            }
        },
    );
    let (a, b) = last.split_at_mut(1);
    join(
        || a[0].0.cholesky.solve_backward_in_place(a[0].1),
        || b[0].0.cholesky.solve_backward_in_place(b[0].1),
    );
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

/// The DOFs flagged in `fixed` among the `m` from `offset` on, counted
/// from `offset` (a diagonal block's own fixed DOFs).
fn block_fixed(fixed: &[bool], offset: usize, m: usize) -> Vec<usize> {
    (0..m).filter(|&i| fixed[offset + i]).collect()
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
    let local_fixed = block_fixed(fixed, offset, m);
    // Only a block of a pattern not analysed yet needs the pattern itself
    // (a block sharing an analysis reads its values through `source`).
    let mut cholesky = match analysed {
        Some(c) => c.with_same_pattern(&local_fixed)?,
        None => ShiftedCholesky::new(
            &SymbolicSparseColMat::new_checked(m, m, col_ptr, None, row_idx),
            &local_fixed,
        )?,
    };
    cholesky.set_solve_precision(precision);
    cholesky.gather_from(&source);
    Ok(Block { offset, cholesky })
}

/// The shift `τD`, `D = diag(|H_cc| + floor)`, of a product.
#[derive(Debug, Clone, Copy)]
struct Shift {
    tau: f64,
    floor: f64,
}

/// The rows of a pattern whose every column `c'` (`c = c' mod m`) is
/// made of runs, one per block row `i` it touches, each run the rows
/// `i·m + r` for the rows `r` of column `c` of one `m × m` base pattern:
/// the pattern of a path Hessian (the block-tridiagonal one of
/// [`crate::geodesic::discrete_geodesic`]), whose global row indices (8
/// bytes per entry) a product then need not stream — only the base
/// pattern's (4 bytes each, one block's worth: a nineteenth as many for
/// `K = 8`'s seven diagonal and twelve off-diagonal blocks, small enough
/// to stay in cache) and each column's block rows.
struct BlockRows {
    m: usize,
    base_ptr: Vec<usize>,
    base_rows: Vec<u32>,
    /// Block rows of column `c'`: `blocks[blocks_ptr[c']..blocks_ptr[c' + 1]]`.
    blocks_ptr: Vec<usize>,
    blocks: Vec<u32>,
}

impl BlockRows {
    /// The block rows of `pattern` (rows sorted) with blocks of size `m`,
    /// the base column `c` being the first run of column `c`; `None` when
    /// some run differs from its base column or an index does not fit in
    /// `u32`.
    fn of(pattern: &SymbolicSparseColMat<usize>, m: usize) -> Option<Self> {
        let n = pattern.ncols();
        if m == 0 || !n.is_multiple_of(m) || u32::try_from(n).is_err() {
            return None;
        }
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        let mut base_ptr = Vec::with_capacity(m + 1);
        let mut base_rows = Vec::new();
        base_ptr.push(0);
        for c in 0..m {
            let rows = &ri[cp[c]..cp[c + 1]];
            let block = *rows.first()? / m;
            for &r in rows.iter().take_while(|&&r| r / m == block) {
                base_rows.push(u32::try_from(r - block * m).ok()?);
            }
            base_ptr.push(base_rows.len());
        }
        let mut blocks_ptr = Vec::with_capacity(n + 1);
        let mut blocks = Vec::new();
        blocks_ptr.push(0);
        for col in 0..n {
            let c = col % m;
            let base = &base_rows[base_ptr[c]..base_ptr[c + 1]];
            let mut rows = &ri[cp[col]..cp[col + 1]];
            while let Some(&first) = rows.first() {
                let block = first / m;
                if rows.len() < base.len()
                    || rows[..base.len()]
                        .iter()
                        .zip(base)
                        .any(|(&r, &b)| r != block * m + b as usize)
                {
                    return None;
                }
                blocks.push(u32::try_from(block).ok()?);
                rows = &rows[base.len()..];
            }
            blocks_ptr.push(blocks.len());
        }
        Some(Self {
            m,
            base_ptr,
            base_rows,
            blocks_ptr,
            blocks,
        })
    }
}

/// Which entries of `q = (H + τD) p` a [`pinned_mul_into`] writes (the
/// others are left as they are), for blocks of size `m`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Product {
    /// All of them.
    Whole,
    /// The entries of the blocks of index parity `parity` (`b mod 2`),
    /// each the whole sum over its column.
    Blocks { m: usize, parity: usize },
    /// The entries of the blocks of index parity `parity`, each summed over
    /// the rows outside its own block only (the off-diagonal blocks of
    /// `H`: no shift, and zero at a fixed DOF, whose row is the identity's).
    OffDiagonal { m: usize, parity: usize },
}

impl Product {
    /// Whether entry `c` is written, and whether its own block's rows are
    /// left out of its sum.
    fn of(self, c: usize) -> Option<bool> {
        match self {
            Self::Whole => Some(false),
            Self::Blocks { m, parity } => (c / m % 2 == parity).then_some(false),
            Self::OffDiagonal { m, parity } => (c / m % 2 == parity).then_some(true),
        }
    }
}

/// `q = (H + τD) p` with the DOFs flagged in `fixed` pinned (identity rows
/// and columns), for `p` zero at the fixed DOFs (as every CG search
/// direction is: the residual is zero there and the pinned blocks' factors
/// map it to zero); `diagonal` the positions of `H`'s diagonal entries;
/// only the entries `part` names written, `part` also saying which rows
/// their sums run over.
/// Column by column, `q_c = Σ_k H_{r_k c} p_{r_k}` (`H` symmetric, both
/// triangles stored) plus the shift, or `p_c` at a fixed DOF, so every
/// entry of `q` is written by one task (in parallel on native targets; the
/// same bits for any number of threads), each sum in [`LANES`] partial
/// sums. With `block_rows` (`H`'s pattern by blocks) the rows come from
/// its base pattern (FAUST `K = 8`, the whole geodesic's products
/// 1.5–1.7 → 1.2–1.4 s against the global rows with the same partial
/// sums).
#[allow(clippy::too_many_arguments)]
fn pinned_mul_into(
    h: &SparseColMat<usize, f64>,
    block_rows: Option<&BlockRows>,
    fixed: &[bool],
    diagonal: &[usize],
    shift: Shift,
    p: &[f64],
    q: &mut [f64],
    part: Product,
) {
    let (sym, val) = h.parts();
    let (cp, ri) = (sym.col_ptr(), sym.row_idx());
    // The sum of column `c` over all its rows, or (`off_diagonal`) over
    // those outside the block of size `m` that holds `c`.
    let sum = |c: usize, off_diagonal: Option<usize>| -> f64 {
        let mut acc = [0.0; LANES];
        match block_rows {
            Some(b) => {
                let base = &b.base_rows[b.base_ptr[c % b.m]..b.base_ptr[c % b.m + 1]];
                let own = c / b.m;
                for (run, &block) in b.blocks[b.blocks_ptr[c]..b.blocks_ptr[c + 1]]
                    .iter()
                    .enumerate()
                {
                    if off_diagonal.is_some() && block as usize == own {
                        continue;
                    }
                    let start = cp[c] + run * base.len();
                    let pb = &p[block as usize * b.m..];
                    gather_into(&mut acc, &val[start..start + base.len()], base, |r| {
                        pb[r as usize]
                    });
                }
            }
            None => {
                let rows = &ri[cp[c]..cp[c + 1]];
                let vals = &val[cp[c]..cp[c + 1]];
                match off_diagonal {
                    None => gather_into(&mut acc, vals, rows, |r| p[r]),
                    Some(m) => {
                        // Rows are sorted: the own block's rows are one run.
                        let first = c / m * m;
                        let lo = rows.partition_point(|&r| r < first);
                        let hi = rows.partition_point(|&r| r < first + m);
                        gather_into(&mut acc, &vals[..lo], &rows[..lo], |r| p[r]);
                        gather_into(&mut acc, &vals[hi..], &rows[hi..], |r| p[r]);
                    }
                }
            }
        }
        lanes_sum(acc)
    };
    let off_block = match part {
        Product::OffDiagonal { m, .. } => Some(m),
        _ => None,
    };
    let column = |c: usize, qc: &mut f64| {
        let Some(off_diagonal) = part.of(c) else {
            return;
        };
        if fixed[c] {
            *qc = if off_diagonal { 0.0 } else { p[c] };
            return;
        }
        let sum = sum(c, off_block);
        *qc = if shift.tau == 0.0 || off_diagonal {
            sum
        } else {
            sum + shift.tau * (val[diagonal[c]].abs() + shift.floor) * p[c]
        };
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        q.par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(c, qc)| column(c, qc));
    }
    #[cfg(target_arch = "wasm32")]
    for (c, qc) in q.iter_mut().enumerate() {
        column(c, qc);
    }
}

/// Partial sums kept apart in a product or dot product: one chain of
/// dependent additions waits out the latency of every addition (a CG
/// product on FAUST `K = 8`, 8.2 M entries: 1.7–1.9 → 1.2–1.4 s of the
/// whole geodesic's products with four chains; eight were no faster).
const LANES: usize = 4;

/// `acc[l] += values[k] · x(rows[k])` for `k ≡ l (mod LANES)`, the
/// remainder into `acc[0]`.
#[inline]
fn gather_into<R: Copy>(acc: &mut [f64; LANES], values: &[f64], rows: &[R], x: impl Fn(R) -> f64) {
    let whole = values.len() / LANES * LANES;
    let (head, tail) = values.split_at(whole);
    for (v, r) in head.chunks_exact(LANES).zip(rows.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += v[l] * x(r[l]);
        }
    }
    for (v, &r) in tail.iter().zip(&rows[whole..]) {
        acc[0] += v * x(r);
    }
}

/// The sum of the partial sums, pairwise (written out for four lanes).
#[inline]
fn lanes_sum(acc: [f64; LANES]) -> f64 {
    const { assert!(LANES == 4, "lanes_sum adds exactly four partial sums") };
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; LANES];
    gather_into(&mut acc, a, &b[..a.len()], |y| y);
    lanes_sum(acc)
}

#[cfg(test)]
mod tests {
    use faer::sparse::{SparseColMat, SymbolicSparseColMat};

    use super::*;
    use crate::geodesic::blocks::BlockTridiagonal;

    /// Rows `c − 2 … c + 2` of column `c` of an `m × m` band.
    fn band_rows(m: usize, c: usize) -> std::ops::Range<usize> {
        c.saturating_sub(2)..(c + 3).min(m)
    }

    /// The path Hessian pattern ([`BlockTridiagonal`]) of `blocks` blocks
    /// of the `m × m` band.
    fn band_path_pattern(m: usize, blocks: usize) -> SymbolicSparseColMat<usize> {
        let (mut col_ptr, mut rows) = (vec![0], Vec::new());
        for c in 0..m {
            rows.extend(band_rows(m, c));
            col_ptr.push(rows.len());
        }
        let base = SymbolicSparseColMat::new_checked(m, m, col_ptr, None, rows);
        BlockTridiagonal::new(&base, blocks).symbolic().clone()
    }

    /// The path Hessian pattern ([`band_path_pattern`]) of `blocks` blocks
    /// of the `m × m` band, with values from a seeded sequence, made
    /// diagonally dominant.
    fn block_tridiagonal(m: usize, blocks: usize) -> SparseColMat<usize, f64> {
        let symbolic = band_path_pattern(m, blocks);
        let mut seed = 7u64;
        let mut values: Vec<f64> = (0..symbolic.row_idx().len())
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        for k in diagonal_positions(symbolic.as_ref()).unwrap() {
            values[k] += 10.0;
        }
        SparseColMat::new(symbolic, values)
    }

    /// `T ⊗ M` on the path pattern of `blocks` blocks of the `m × m` band:
    /// `M` the band with diagonal `3 + 0.1 i` and off-diagonal entries in
    /// `[−0.5, −0.4]` (diagonally dominant), `T` tridiagonal with diagonal
    /// `2 + growth · b` and off-diagonal `−1` (for `growth = 0` the
    /// discrete Laplacian of a path of `blocks` interior nodes).
    fn path_kronecker(m: usize, blocks: usize, growth: f64) -> SparseColMat<usize, f64> {
        let symbolic = band_path_pattern(m, blocks);
        let (cp, ri) = (symbolic.col_ptr(), symbolic.row_idx());
        let values: Vec<f64> = (0..symbolic.ncols())
            .flat_map(|c| {
                ri[cp[c]..cp[c + 1]].iter().map(move |&r| {
                    let (i, j) = (r % m, c % m);
                    let band = if i == j {
                        3.0 + 0.1 * i as f64
                    } else {
                        -0.4 - 0.05 * ((i + j) % 3) as f64
                    };
                    let (br, bc) = (r / m, c / m);
                    let t = if br == bc {
                        2.0 + growth * br as f64
                    } else {
                        -1.0
                    };
                    t * band
                })
            })
            .collect();
        SparseColMat::new(symbolic, values)
    }

    /// `max |x − y| / max |y|`.
    fn relative_difference(x: &[f64], y: &[f64]) -> f64 {
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
            / scale
    }

    /// Block CG in `f64` with the odd–even reduction (where the pattern
    /// allows it) for `pattern` in `blocks` blocks, `fixed` pinned.
    fn reduced_cg(
        pattern: &SymbolicSparseColMat<usize>,
        fixed: &[usize],
        blocks: usize,
    ) -> BlockJacobiCg {
        BlockJacobiCg::new(
            pattern,
            fixed,
            blocks,
            SolvePrecision::Double,
            BlockElimination::AlternateBlocks,
        )
        .unwrap()
    }

    /// `h⁻¹ rhs` by Cholesky, `fixed` pinned (zero there).
    fn cholesky_solution(h: &SparseColMat<usize, f64>, fixed: &[usize], rhs: &[f64]) -> Vec<f64> {
        let pattern = h.symbolic().to_owned().unwrap();
        let mut chol = ShiftedCholesky::new(&pattern, fixed).unwrap();
        chol.factorize(h, 0.0).unwrap();
        let mut y = rhs.to_vec();
        for &p in fixed {
            y[p] = 0.0;
        }
        chol.solve_in_place(&mut y);
        y
    }

    #[test]
    fn issue_4_odd_even_reduced_cg_agrees_with_cholesky_on_a_pinned_shifted_path_system() {
        let m = 9;
        for blocks in [2, 3, 4, 7] {
            let h = path_kronecker(m, blocks, 0.1);
            let pattern = h.symbolic().to_owned().unwrap();
            let n = m * blocks;
            // Fixed DOFs in the first (even) and last blocks and, with
            // three or more blocks, in block 1 (odd).
            let mut fixed = vec![2, n - 4];
            if blocks >= 3 {
                fixed.push(m + 5);
            }
            let rhs: Vec<f64> = (0..n).map(|i| (1.3 * i as f64).sin() + 0.2).collect();
            for precision in [SolvePrecision::Double, SolvePrecision::Single] {
                for shift in [0.0, 0.3] {
                    let mut cg = BlockJacobiCg::new(
                        &pattern,
                        &fixed,
                        blocks,
                        precision,
                        BlockElimination::AlternateBlocks,
                    )
                    .unwrap();
                    assert_eq!(cg.eliminable, [true, true]);
                    assert!(cg.block_rows.is_some());
                    cg.factorize(&h, shift).unwrap();
                    let mut x = rhs.clone();
                    let report = cg.solve_in_place(&h, &mut x, 1e-12, 200).unwrap();
                    assert!(report.relative_residual <= 1e-12, "{report:?}");
                    let mut chol = ShiftedCholesky::new(&pattern, &fixed).unwrap();
                    chol.factorize(&h, shift).unwrap();
                    let mut y = rhs.clone();
                    for &p in &fixed {
                        y[p] = 0.0;
                    }
                    chol.solve_in_place(&mut y);
                    let error = relative_difference(&x, &y);
                    assert!(
                        error <= 1e-10,
                        "{blocks} blocks, {precision:?}, shift {shift}: {error:e}"
                    );
                    for &p in &fixed {
                        assert_eq!(x[p], 0.0, "fixed DOF {p}");
                    }
                    // The residual CG reports is that of the whole system.
                    let mut residual = vec![0.0; n];
                    pinned_mul_into(
                        &h,
                        None,
                        &cg.fixed,
                        &cg.diagonal,
                        cg.shift,
                        &x,
                        &mut residual,
                        Product::Whole,
                    );
                    let mut r2 = 0.0;
                    let mut b2 = 0.0;
                    for i in (0..n).filter(|i| !fixed.contains(i)) {
                        r2 += (rhs[i] - residual[i]).powi(2);
                        b2 += rhs[i] * rhs[i];
                    }
                    assert!((r2 / b2).sqrt() <= 1e-11, "{}", (r2 / b2).sqrt());
                }
            }
        }
    }

    #[test]
    fn issue_4_odd_even_reduction_needs_fewer_cg_iterations_than_block_jacobi_on_a_path() {
        // `T ⊗ M` with `T` the Laplacian of a path of seven interior nodes
        // (`K = 8`): block Jacobi preconditions it to `T/2 ⊗ I`, seven
        // distinct eigenvalues, so CG takes seven iterations; the reduced
        // system is the Laplacian of three nodes, three eigenvalues.
        let (m, blocks) = (12, 7);
        let h = path_kronecker(m, blocks, 0.0);
        let pattern = h.symbolic().to_owned().unwrap();
        let rhs: Vec<f64> = (0..m * blocks)
            .map(|i| (0.37 * i as f64).sin() + 0.1)
            .collect();
        let mut iterations = Vec::new();
        for elimination in [BlockElimination::Nothing, BlockElimination::AlternateBlocks] {
            let mut cg =
                BlockJacobiCg::new(&pattern, &[], blocks, SolvePrecision::Double, elimination)
                    .unwrap();
            cg.factorize(&h, 0.0).unwrap();
            let mut x = rhs.clone();
            let report = cg.solve_in_place(&h, &mut x, 1e-10, 100).unwrap();
            assert!(report.relative_residual <= 1e-10, "{report:?}");
            iterations.push(report.iterations);
        }
        assert_eq!(iterations[0], 7, "block Jacobi: {iterations:?}");
        assert!(iterations[1] <= 3, "reduced: {iterations:?}");
    }

    #[test]
    fn coupled_blocks_of_a_parity_are_not_eliminated() {
        // Dense patterns: with three blocks the even blocks 0 and 2 are
        // coupled but the single odd block can be eliminated; with four,
        // the odd blocks 1 and 3 are coupled too (block Jacobi). Either
        // way the solve agrees with Cholesky.
        let m = 4;
        for (blocks, eliminable) in [(3, [false, true]), (4, [false, false])] {
            let n = m * blocks;
            let (mut col_ptr, mut rows) = (vec![0], Vec::new());
            for _ in 0..n {
                rows.extend(0..n);
                col_ptr.push(rows.len());
            }
            let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
            let values: Vec<f64> = (0..n * n)
                .map(|k| if k / n == k % n { 2.0 * n as f64 } else { -1.0 })
                .collect();
            let h = SparseColMat::new(pattern.clone(), values);
            let mut cg = reduced_cg(&pattern, &[1], blocks);
            assert_eq!(cg.eliminable, eliminable, "{blocks} blocks");
            cg.factorize(&h, 0.0).unwrap();
            let rhs: Vec<f64> = (0..n)
                .map(|i| if i == 1 { 0.0 } else { 1.0 + i as f64 })
                .collect();
            let mut x = rhs.clone();
            cg.solve_in_place(&h, &mut x, 1e-12, 100).unwrap();
            let y = cholesky_solution(&h, &[1], &rhs);
            assert!(relative_difference(&x, &y) <= 1e-10, "{blocks} blocks");
        }
        // A path pattern is reduced by either parity.
        let blocks = 3;
        let path = path_kronecker(m, blocks, 0.0);
        let cg = reduced_cg(&path.symbolic().to_owned().unwrap(), &[1], blocks);
        assert_eq!(cg.eliminable, [true, true]);
    }

    #[test]
    fn issue_4_odd_blocks_are_eliminated_where_an_even_block_is_shifted() {
        // Each block's factor marked shifted in turn, as
        // `factorize_shifting_failed_blocks` marks a block that needed a
        // shift (the factors are left unshifted here, so the solve must
        // still agree with Cholesky): a shifted even block leaves the odd
        // blocks to eliminate, shifted blocks of both parities leave
        // block Jacobi.
        let m = 8;
        for blocks in [2, 3, 4, 7] {
            let h = path_kronecker(m, blocks, 0.1);
            let pattern = h.symbolic().to_owned().unwrap();
            let n = m * blocks;
            let fixed = [1, n - 2];
            let rhs: Vec<f64> = (0..n).map(|i| (0.7 * i as f64).cos() - 0.1).collect();
            let expected = cholesky_solution(&h, &fixed, &rhs);
            for shifted in 0..blocks {
                let mut cg = reduced_cg(&pattern, &fixed, blocks);
                cg.factorize(&h, 0.0).unwrap();
                cg.shifted[shifted] = true;
                let mut x = rhs.clone();
                let report = cg.solve_in_place(&h, &mut x, 1e-12, 200).unwrap();
                assert!(report.relative_residual <= 1e-12, "{report:?}");
                let error = relative_difference(&x, &expected);
                assert!(
                    error <= 1e-10,
                    "{blocks} blocks, block {shifted} shifted: {error:e}"
                );
            }
        }
        // `T ⊗ M` on a path of seven interior nodes (see
        // `issue_4_odd_even_reduction_needs_fewer_cg_iterations_than_block_jacobi_on_a_path`):
        // eliminating the odd nodes leaves four coupled even ones, so CG
        // takes at most four iterations; with an even and an odd block
        // shifted, block Jacobi takes seven.
        let (m, blocks) = (12, 7);
        let h = path_kronecker(m, blocks, 0.0);
        let pattern = h.symbolic().to_owned().unwrap();
        let rhs: Vec<f64> = (0..m * blocks)
            .map(|i| (0.37 * i as f64).sin() + 0.1)
            .collect();
        let iterations = |shifted: &[usize]| {
            let mut cg = reduced_cg(&pattern, &[], blocks);
            cg.factorize(&h, 0.0).unwrap();
            for &b in shifted {
                cg.shifted[b] = true;
            }
            let mut x = rhs.clone();
            let report = cg.solve_in_place(&h, &mut x, 1e-10, 100).unwrap();
            assert!(report.relative_residual <= 1e-10, "{report:?}");
            report.iterations
        };
        assert!(iterations(&[]) <= 3);
        assert!(iterations(&[4]) <= 4);
        assert_eq!(iterations(&[4, 5]), 7);
    }

    #[test]
    fn shifting_failed_blocks_marks_only_the_blocks_it_shifted() {
        let m = 6;
        let blocks = 3;
        for indefinite in 0..blocks {
            let mut h = path_kronecker(m, blocks, 0.1);
            let pattern = h.symbolic().to_owned().unwrap();
            // One diagonal entry of block `indefinite` made negative.
            let c = indefinite * m + 2;
            let k = diagonal_positions(pattern.as_ref()).unwrap()[c];
            h.val_mut()[k] = -0.5;
            let mut cg = reduced_cg(&pattern, &[], blocks);
            let used = cg
                .factorize_shifting_failed_blocks(&h, &[1e-2, 1.0, 1e2])
                .unwrap();
            assert!(used.tried > 0);
            let expected: Vec<bool> = (0..blocks).map(|b| b == indefinite).collect();
            assert_eq!(cg.shifted, expected);
            // A factorisation without shifts clears the marks.
            cg.factorize(&path_kronecker(m, blocks, 0.1), 0.0).unwrap();
            assert_eq!(cg.shifted, vec![false; blocks]);
        }
    }

    #[test]
    fn two_threads_split_the_solves_of_an_odd_number_of_blocks_only() {
        assert_eq!(Schedule::for_blocks(7, 2), Schedule::TwoThreadsOdd);
        assert_eq!(Schedule::for_blocks(3, 2), Schedule::TwoThreadsOdd);
        assert_eq!(Schedule::for_blocks(8, 2), Schedule::Whole);
        assert_eq!(Schedule::for_blocks(1, 2), Schedule::Whole);
        assert_eq!(Schedule::for_blocks(7, 4), Schedule::Whole);
        assert_eq!(Schedule::for_blocks(7, 1), Schedule::Whole);
    }

    #[test]
    fn issue_4_the_two_thread_schedule_solves_the_blocks_as_the_whole_solves_do() {
        // A dense base block, large enough for a supernodal factor (the
        // one whose solves split into halves).
        let m = 130;
        let (mut col_ptr, mut rows) = (vec![0], Vec::new());
        for _ in 0..m {
            rows.extend(0..m);
            col_ptr.push(rows.len());
        }
        let base = SymbolicSparseColMat::new_checked(m, m, col_ptr, None, rows);
        for blocks in [3, 7] {
            let symbolic = BlockTridiagonal::new(&base, blocks).symbolic().clone();
            let (cp, ri) = (symbolic.col_ptr(), symbolic.row_idx());
            // Symmetric values, diagonally dominant.
            let values: Vec<f64> = (0..symbolic.ncols())
                .flat_map(|c| {
                    ri[cp[c]..cp[c + 1]].iter().map(move |&r| {
                        if r == c {
                            3.0 * m as f64
                        } else {
                            ((0.37 * (r + c) as f64).sin() + (0.11 * (r * c) as f64).cos()) * 0.5
                        }
                    })
                })
                .collect();
            let h = SparseColMat::new(symbolic, values);
            let n = m * blocks;
            let fixed = [4, m + 9];
            for precision in [SolvePrecision::Double, SolvePrecision::Single] {
                let pattern = h.symbolic().to_owned().unwrap();
                let mut cg = BlockJacobiCg::new(
                    &pattern,
                    &fixed,
                    blocks,
                    precision,
                    BlockElimination::Nothing,
                )
                .unwrap();
                cg.factorize(&h, 0.0).unwrap();
                assert!(cg.blocks.iter().all(|b| b.cholesky.is_supernodal()));
                for (i, r) in cg.r.iter_mut().enumerate() {
                    *r = if fixed.contains(&i) {
                        0.0
                    } else {
                        (1.3 * i as f64).sin() + 0.1
                    };
                }
                let mut by_schedule = Vec::new();
                for schedule in [Schedule::Whole, Schedule::TwoThreadsOdd] {
                    cg.schedule = schedule;
                    cg.precondition();
                    by_schedule.push(cg.z.clone());
                }
                assert_eq!(by_schedule[0].len(), n);
                assert!(by_schedule[0].iter().any(|&v| v != 0.0));
                assert_eq!(
                    by_schedule[0], by_schedule[1],
                    "{blocks} blocks, {precision:?}"
                );
            }
        }
    }

    #[test]
    fn the_product_by_block_rows_is_the_product_by_the_whole_pattern() {
        let (m, blocks) = (13, 4);
        let h = block_tridiagonal(m, blocks);
        let pattern = h.symbolic().to_owned().unwrap();
        let rows = BlockRows::of(&pattern, m).expect("a block pattern");
        let base_entries: usize = (0..m).map(|c| band_rows(m, c).len()).sum();
        assert_eq!(rows.base_rows.len(), base_entries);
        assert_eq!(rows.blocks.len(), m * (3 * blocks - 2));
        // Not a block pattern at another block size.
        assert!(BlockRows::of(&pattern, 2 * m).is_none());
        let n = m * blocks;
        let fixed: Vec<bool> = (0..n).map(|i| i == 5 || i == 30).collect();
        let diagonal = diagonal_positions(pattern.as_ref()).unwrap();
        let p: Vec<f64> = (0..n)
            .map(|i| {
                if fixed[i] {
                    0.0
                } else {
                    (0.7 * i as f64).cos()
                }
            })
            .collect();
        for shift in [0.0, 0.25] {
            let shift = Shift {
                tau: shift,
                floor: 1e-3,
            };
            let (mut by_blocks, mut whole) = (vec![0.0; n], vec![0.0; n]);
            pinned_mul_into(
                &h,
                Some(&rows),
                &fixed,
                &diagonal,
                shift,
                &p,
                &mut by_blocks,
                Product::Whole,
            );
            pinned_mul_into(
                &h,
                None,
                &fixed,
                &diagonal,
                shift,
                &p,
                &mut whole,
                Product::Whole,
            );
            // The plain product, entry by entry, in one sum.
            let (cp, ri, val) = (pattern.col_ptr(), pattern.row_idx(), h.val());
            for c in 0..n {
                let expected = if fixed[c] {
                    p[c]
                } else {
                    (cp[c]..cp[c + 1]).map(|k| val[k] * p[ri[k]]).sum::<f64>()
                        + shift.tau * (val[diagonal[c]].abs() + shift.floor) * p[c]
                };
                // Round-off of up to fifteen terms of magnitude ≤ 11 summed
                // in another order (far below this in practice).
                let tolerance = 16.0 * f64::EPSILON * 11.0 * 12.0;
                for got in [by_blocks[c], whole[c]] {
                    assert!(
                        (got - expected).abs() <= tolerance,
                        "column {c}: {got} vs {expected}"
                    );
                }
            }
        }
    }
}
