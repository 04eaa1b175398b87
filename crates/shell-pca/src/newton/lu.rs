//! Sparse LU for non-symmetric Jacobians with pinned DOFs, reusing one
//! symbolic analysis for every numeric factorisation.

use faer::MatMut;
use faer::prelude::Solve;
use faer::sparse::linalg::LuError;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::linear::{FactorizationError, diagonal_positions, pin_to_identity};

/// `J d = r` for matrices `J` of one pattern, with some rows and columns
/// replaced by those of the identity.
///
/// Used for square systems whose Jacobian has a known right null space
/// (unknowns that do not matter, e.g. a rigid motion of the solution) and a
/// known left null space (equations implied by the others): pinning the
/// columns `fixed_columns` and dropping the rows `dropped_rows`, each
/// replaced by an identity row/column, makes the system regular without
/// changing the pattern, so the symbolic analysis (COLAMD ordering,
/// supernodes) is computed once in [`PinnedLu::new`]. The caller sets
/// `r_p = 0` on the dropped rows; the solution is then `0` on the pinned
/// columns when the pinned and dropped indices coincide (the only use here).
pub struct PinnedLu {
    symbolic: SymbolicLu<usize>,
    work: SparseColMat<usize, f64>,
    diagonal: Vec<usize>,
    pinned: Vec<bool>,
    factor: Option<Lu<usize, f64>>,
}

impl PinnedLu {
    /// Symbolic analysis of `pattern` (square, with its diagonal).
    pub fn new(pattern: &SymbolicSparseColMat<usize>) -> Result<Self, FactorizationError> {
        let n = pattern.ncols();
        let symbolic =
            SymbolicLu::try_new(pattern.as_ref()).map_err(|e| FactorizationError::Solver {
                message: format!("{e:?}"),
            })?;
        let diagonal = diagonal_positions(pattern.as_ref())?;
        Ok(Self {
            symbolic,
            work: SparseColMat::new(pattern.clone(), vec![0.0; pattern.row_idx().len()]),
            diagonal,
            pinned: vec![false; n],
            factor: None,
        })
    }

    /// Sets the pinned indices (rows and columns replaced by the identity).
    pub fn set_pinned(&mut self, pinned: &[usize]) {
        self.pinned.fill(false);
        for &p in pinned {
            self.pinned[p] = true;
        }
    }

    /// Whether index `p` is pinned.
    pub fn is_pinned(&self, p: usize) -> bool {
        self.pinned[p]
    }

    /// Factorises `J` with the pinned rows and columns replaced by the
    /// identity. A numerically singular `J` is not detected here (partial
    /// pivoting goes on with tiny pivots); callers check the residual.
    pub fn factorize(&mut self, j: &SparseColMat<usize, f64>) -> Result<(), FactorizationError> {
        self.factor = None;
        pin_to_identity(j, self.work.val_mut(), &self.pinned, &self.diagonal);
        match Lu::try_new_with_symbolic(self.symbolic.clone(), self.work.as_ref()) {
            Ok(f) => {
                self.factor = Some(f);
                Ok(())
            }
            Err(LuError::SymbolicSingular { index }) => Err(FactorizationError::Singular { index }),
            Err(e) => Err(FactorizationError::Solver {
                message: format!("{e:?}"),
            }),
        }
    }

    /// Solves in place with the last successful factorisation.
    ///
    /// # Panics
    /// If no factorisation succeeded yet.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        let f = self
            .factor
            .as_ref()
            .expect("solve_in_place needs a successful factorize first");
        let n = rhs.len();
        f.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, 1));
    }
}
