//! Second derivatives `∂₂²W`, `∂₁²W`, `∂₁∂₂W`, assembled into a sparse matrix
//! with the topology's fixed [`crate::HessianPattern`] (values overwritten in
//! place; the pattern is never rebuilt).

use faer::sparse::SparseColMat;
use nalgebra::SMatrix;

use super::ShellEnergy;
use crate::error::EnergyError;
use crate::geometry::gather;
use crate::par;

/// Elements evaluated in parallel per batch before the (sequential, ordered)
/// scatter; bounds the scratch memory.
const BATCH: usize = 1024;

/// Evaluates `local` for `count` elements in batches of [`BATCH`] (in
/// parallel) and hands each batch to `scatter` in element order; the
/// sequential scatter of one batch runs alongside the evaluation of the
/// next, so the scatter's core is not idle. The result does not depend on
/// the number of threads (one scatter order). Two batch buffers serve the
/// whole call (a FAUST hinge batch of 4096 joint Hessians was ≈ 14 MB,
/// allocated afresh per batch: with two buffers and batches of 1024 a
/// FAUST `K = 8` geodesic's page faults went 347k → 310k).
pub(crate) fn pipelined<M: Send + Sync, T: Send + ?Sized>(
    count: usize,
    local: &(impl Fn(usize) -> M + Sync + Send),
    values: &mut T,
    scatter: impl Fn(&mut T, usize, &[M]) + Sync + Send,
) {
    let batch = |start: usize, out: &mut Vec<M>| {
        par::map_into(
            (start + BATCH).min(count) - start,
            |i| local(start + i),
            out,
        );
    };
    if count == 0 {
        return;
    }
    let (mut current, mut next) = (Vec::new(), Vec::new());
    batch(0, &mut current);
    let mut start = 0;
    while start + BATCH < count {
        let next_start = start + BATCH;
        par::join(
            || scatter(values, start, &current),
            || batch(next_start, &mut next),
        );
        std::mem::swap(&mut current, &mut next);
        start = next_start;
    }
    scatter(values, start, &current);
}

/// Which second derivative to assemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HessianKind {
    /// `∂₂²W`: deformed–deformed (symmetric).
    Deformed,
    /// `∂₁²W`: reference–reference (symmetric).
    Reference,
    /// `∂₁∂₂W`: rows reference, columns deformed (not symmetric).
    Mixed,
}

impl ShellEnergy {
    /// `∂₂²W[reference, deformed]` into `out` (which must have this energy's
    /// pattern, e.g. from `self.pattern().zeros()`).
    pub fn hessian_deformed(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.hessian(HessianKind::Deformed, reference, deformed, out)
    }

    /// `∂₁²W[reference, deformed]` into `out`.
    pub fn hessian_reference(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.hessian(HessianKind::Reference, reference, deformed, out)
    }

    /// `∂₁∂₂W[reference, deformed]` into `out`: entry `(a, b)` is
    /// `∂²W / ∂X̄_a ∂X_b`.
    pub fn hessian_mixed(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.hessian(HessianKind::Mixed, reference, deformed, out)
    }

    /// Any of the three Hessian kinds into `out`.
    pub fn hessian(
        &self,
        kind: HessianKind,
        reference: &[f64],
        deformed: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.pattern.check(out)?;
        self.hessian_values(kind, reference, deformed, out.val_mut())
    }

    /// [`Self::hessian`] into the values of a matrix of this energy's
    /// pattern (one entry per stored entry, in its order;
    /// [`crate::HessianPattern::check_values`]), for callers that keep
    /// many such matrices without a copy of the pattern each.
    pub fn hessian_values(
        &self,
        kind: HessianKind,
        reference: &[f64],
        deformed: &[f64],
        values: &mut [f64],
    ) -> Result<(), EnergyError> {
        self.check_pair(reference, deformed)?;
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        self.assemble_hessian(
            values,
            |k| {
                let f = &t.faces()[k];
                let (r, d) = (gather(reference, f), gather(deformed, f));
                match kind {
                    HessianKind::Deformed => mem.hessian_deformed(&r, &d),
                    HessianKind::Reference => mem.hessian_reference(&r, &d),
                    HessianKind::Mixed => mem.hessian_mixed(&r, &d),
                }
            },
            |k| {
                let h = &t.hinges()[k].vertices;
                let (r, d) = (gather(reference, h), gather(deformed, h));
                match kind {
                    HessianKind::Deformed => bend.hessian_deformed(&r, &d),
                    HessianKind::Reference => bend.hessian_reference(&r, &d),
                    HessianKind::Mixed => bend.hessian_mixed(&r, &d),
                }
            },
        )
    }

    /// The Hessian in `middle` of `W[previous, middle] + W[middle, next]`
    /// into `out`: `∂₂²W[previous, middle] + ∂₁²W[middle, next]`, the
    /// diagonal block of an interior shape of a discrete path (its
    /// segment before and after). Equal to the sum of
    /// [`Self::hessian_deformed`] and [`Self::hessian_reference`], in one
    /// pass that evaluates each element's derivatives in `middle` once
    /// (the bending angle and weight Hessians dominate both).
    pub fn hessian_middle(
        &self,
        previous: &[f64],
        middle: &[f64],
        next: &[f64],
        out: &mut SparseColMat<usize, f64>,
    ) -> Result<(), EnergyError> {
        self.pattern.check(out)?;
        self.hessian_middle_values(previous, middle, next, out.val_mut())
    }

    /// [`Self::hessian_middle`] into the values of a matrix of this
    /// energy's pattern (as [`Self::hessian_values`]).
    pub fn hessian_middle_values(
        &self,
        previous: &[f64],
        middle: &[f64],
        next: &[f64],
        values: &mut [f64],
    ) -> Result<(), EnergyError> {
        self.check_pair(previous, middle)?;
        self.check_pair(middle, next)?;
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        self.assemble_hessian(
            values,
            |k| {
                let f = &t.faces()[k];
                let (p, m, n) = (gather(previous, f), gather(middle, f), gather(next, f));
                mem.hessian_middle(&p, &m, &n)
            },
            |k| {
                let h = &t.hinges()[k].vertices;
                let (p, m, n) = (gather(previous, h), gather(middle, h), gather(next, h));
                bend.hessian_middle(&p, &m, &n)
            },
        )
    }

    /// Overwrites `values` (of this energy's pattern, its length checked)
    /// with the sum of every face's `face(k)` and every hinge's
    /// `γ · hinge(k)`: the assembly shared by all Hessians of one shape.
    pub(crate) fn assemble_hessian(
        &self,
        values: &mut [f64],
        face: impl Fn(usize) -> SMatrix<f64, 9, 9> + Sync + Send,
        hinge: impl Fn(usize) -> SMatrix<f64, 12, 12> + Sync + Send,
    ) -> Result<(), EnergyError> {
        self.pattern.check_values(values)?;
        values.fill(0.0);
        self.assemble_faces(values, 1.0, face);
        self.assemble_hinges(values, self.params.bending_weight, hinge);
        Ok(())
    }

    /// Evaluates `local(k)` for every face (in parallel batches) and scatters
    /// `scale · local(k)` in face order.
    pub(crate) fn assemble_faces(
        &self,
        values: &mut [f64],
        scale: f64,
        local: impl Fn(usize) -> SMatrix<f64, 9, 9> + Sync + Send,
    ) {
        let faces = self.topology.faces();
        let scatter = |values: &mut [f64], start: usize, mats: &[SMatrix<f64, 9, 9>]| {
            for (i, m) in mats.iter().enumerate() {
                let k = start + i;
                self.pattern
                    .scatter(values, &faces[k], self.pattern.face_blocks(k), m, scale);
            }
        };
        pipelined(faces.len(), &local, values, scatter);
    }

    /// As [`Self::assemble_faces`], for hinges.
    pub(crate) fn assemble_hinges(
        &self,
        values: &mut [f64],
        scale: f64,
        local: impl Fn(usize) -> SMatrix<f64, 12, 12> + Sync + Send,
    ) {
        let hinges = self.topology.hinges();
        let scatter = |values: &mut [f64], start: usize, mats: &[SMatrix<f64, 12, 12>]| {
            for (i, m) in mats.iter().enumerate() {
                let k = start + i;
                self.pattern.scatter(
                    values,
                    &hinges[k].vertices,
                    self.pattern.hinge_blocks(k),
                    m,
                    scale,
                );
            }
        };
        pipelined(hinges.len(), &local, values, scatter);
    }
}
