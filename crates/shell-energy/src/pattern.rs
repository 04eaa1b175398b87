//! The sparsity pattern of every Hessian of a topology, and the one scatter
//! that adds element matrices into it.
//!
//! The pattern has a dense 3x3 block for each pair of vertices that share a
//! face or a hinge (including each vertex with itself). It is stored in full
//! (both triangles), column-compressed, with the rows of each column sorted.
//! All three Hessian kinds (`∂₂²W`, `∂₁²W`, `∂₁∂₂W`) share it; the mixed
//! block just holds non-symmetric values.
//!
//! Because every column of vertex `j` has the same row structure (the three
//! rows of each neighbour `i`), block `(i, j)` starts in column `3j + c` at
//! `col_ptr[3j + c] + 3·pos(i in neighbours(j))`. The positions are computed
//! once per element here, so a scatter is pure index arithmetic: no search,
//! no triplet sort.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use nalgebra::SMatrix;

use crate::error::EnergyError;
use crate::topology::Topology;

/// Where each 3x3 block of each element lives in the value array.
#[derive(Debug, Clone)]
pub struct HessianPattern {
    symbolic: SymbolicSparseColMat<usize>,
    /// For each vertex `j`: the value offset of its first column.
    column_start: Vec<usize>,
    /// For each vertex `j`: `3 · degree(j)` (entries per column).
    column_len: Vec<usize>,
    /// Per face, the 9 block offsets `(a, b)` (row-vertex `a`,
    /// column-vertex `b`, index `3b + a`) relative to `column_start`.
    face_blocks: Vec<[u32; 9]>,
    /// Per hinge, the 16 block offsets, index `4b + a`.
    hinge_blocks: Vec<[u32; 16]>,
}

impl HessianPattern {
    /// Builds the pattern of `topology` (faces and hinges).
    pub fn new(topology: &Topology) -> Self {
        let n = topology.vertex_count();
        let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
        let mut link = |list: &[u32]| {
            for &a in list {
                for &b in list {
                    neighbours[b as usize].push(a);
                }
            }
        };
        for f in topology.faces() {
            link(f);
        }
        for h in topology.hinges() {
            link(&h.vertices);
        }
        for list in &mut neighbours {
            list.sort_unstable();
            list.dedup();
        }

        let mut col_ptr = Vec::with_capacity(3 * n + 1);
        let mut row_idx = Vec::new();
        let mut column_start = Vec::with_capacity(n);
        let mut column_len = Vec::with_capacity(n);
        col_ptr.push(0usize);
        for list in &neighbours {
            column_start.push(row_idx.len());
            column_len.push(3 * list.len());
            for _ in 0..3 {
                for &i in list {
                    let i = i as usize;
                    row_idx.extend_from_slice(&[3 * i, 3 * i + 1, 3 * i + 2]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(3 * n, 3 * n, col_ptr, None, row_idx);

        let position = |a: u32, b: u32| -> u32 {
            let list = &neighbours[b as usize];
            // Invariant: every element's vertex pairs were linked above.
            let p = list.binary_search(&a).unwrap_or_else(|_| unreachable!());
            3 * p as u32
        };
        let face_blocks = topology
            .faces()
            .iter()
            .map(|f| std::array::from_fn(|k| position(f[k % 3], f[k / 3])))
            .collect();
        let hinge_blocks = topology
            .hinges()
            .iter()
            .map(|h| std::array::from_fn(|k| position(h.vertices[k % 4], h.vertices[k / 4])))
            .collect();
        Self {
            symbolic,
            column_start,
            column_len,
            face_blocks,
            hinge_blocks,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }

    /// Matrix dimension (`3 n`).
    pub fn dim(&self) -> usize {
        self.symbolic.nrows()
    }

    /// The symbolic structure (for a solver's symbolic factorisation).
    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }

    /// A matrix with this pattern and all values zero.
    pub fn zeros(&self) -> SparseColMat<usize, f64> {
        SparseColMat::new(self.symbolic.clone(), vec![0.0; self.nnz()])
    }

    /// Checks that `m` has exactly this pattern (same dimensions and nnz;
    /// matrices made by [`Self::zeros`] always pass).
    pub fn check(&self, m: &SparseColMat<usize, f64>) -> Result<(), EnergyError> {
        if m.nrows() != self.dim() || m.ncols() != self.dim() {
            return Err(EnergyError::PatternMismatch {
                reason: "dimensions differ",
            });
        }
        if m.symbolic().col_ptr() != self.symbolic.col_ptr() {
            return Err(EnergyError::PatternMismatch {
                reason: "column pointers differ",
            });
        }
        if m.symbolic().row_idx() != self.symbolic.row_idx() {
            return Err(EnergyError::PatternMismatch {
                reason: "row indices differ",
            });
        }
        Ok(())
    }

    /// Checks that `values` has one entry per stored entry of this pattern
    /// (the values of a matrix of this pattern, kept without its own copy
    /// of the pattern).
    pub fn check_values(&self, values: &[f64]) -> Result<(), EnergyError> {
        if values.len() != self.nnz() {
            return Err(EnergyError::PatternMismatch {
                reason: "value count differs",
            });
        }
        Ok(())
    }

    /// Block offsets of face `f`.
    pub(crate) fn face_blocks(&self, f: usize) -> &[u32] {
        &self.face_blocks[f]
    }

    /// Block offsets of hinge `h`.
    pub(crate) fn hinge_blocks(&self, h: usize) -> &[u32] {
        &self.hinge_blocks[h]
    }

    /// Adds the element matrix `local` (`3V x 3V`, local DOF order
    /// `[v0, v1, ...]`, three coordinates each) of an element with vertices
    /// `vertices` and block offsets `blocks` (from [`Self::face_blocks`] or
    /// [`Self::hinge_blocks`]), scaled by `scale`, into `values`.
    ///
    /// The one scatter used for every energy and every Hessian kind.
    #[inline]
    pub(crate) fn scatter<const V: usize, const N: usize>(
        &self,
        values: &mut [f64],
        vertices: &[u32; V],
        blocks: &[u32],
        local: &SMatrix<f64, N, N>,
        scale: f64,
    ) {
        debug_assert_eq!(N, 3 * V);
        let local = local.as_slice(); // column-major, N x N
        for b in 0..V {
            let vb = vertices[b] as usize;
            let start = self.column_start[vb];
            let len = self.column_len[vb];
            for c in 0..3 {
                let src_col = &local[(3 * b + c) * N..(3 * b + c + 1) * N];
                let dst_col = &mut values[start + c * len..start + (c + 1) * len];
                for a in 0..V {
                    let at = blocks[V * b + a] as usize;
                    let dst = &mut dst_col[at..at + 3];
                    let src = &src_col[3 * a..3 * a + 3];
                    for (d, s) in dst.iter_mut().zip(src) {
                        *d += scale * s;
                    }
                }
            }
        }
    }
}
