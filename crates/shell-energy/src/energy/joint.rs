//! A positive semi-definite stand-in for the joint Hessian of `W[X̄, X]` in
//! both arguments, for projected Newton steps on problems where the
//! reference moves too (discrete geodesics, where every interior shape is
//! the deformed argument of one segment and the reference of the next).

use faer::sparse::SparseColMat;

use super::ShellEnergy;
use super::hessian::pipelined;
use crate::error::EnergyError;
use crate::geometry::gather;
use crate::kernels::JointHessian;

/// The three blocks of a joint Hessian in `(X̄, X)`, each with the
/// energy's [`crate::HessianPattern`]: the `6n x 6n` matrix
/// `[[reference, mixed], [mixedᵀ, deformed]]`.
#[derive(Debug, Clone)]
pub struct JointHessianBlocks {
    /// Reference–reference (symmetric).
    pub reference: SparseColMat<usize, f64>,
    /// Deformed–deformed (symmetric).
    pub deformed: SparseColMat<usize, f64>,
    /// Reference rows, deformed columns.
    pub mixed: SparseColMat<usize, f64>,
}

/// The values of the three blocks of a joint Hessian (as
/// [`JointHessianBlocks`], each array one entry per stored entry of the
/// energy's [`crate::HessianPattern`], in its order), for callers that
/// keep many such blocks without a copy of the pattern each.
#[derive(Debug)]
pub struct JointHessianValues<'a> {
    /// Reference–reference (symmetric).
    pub reference: &'a mut [f64],
    /// Deformed–deformed (symmetric).
    pub deformed: &'a mut [f64],
    /// Reference rows, deformed columns.
    pub mixed: &'a mut [f64],
}

impl JointHessianValues<'_> {
    /// Adds `scale ·` one element's three blocks (local DOFs of `vertices`,
    /// pattern positions `blocks`) into the three value arrays.
    fn scatter<const V: usize, const N: usize>(
        &mut self,
        energy: &ShellEnergy,
        vertices: &[u32; V],
        blocks: &[u32],
        m: &JointHessian<N>,
        scale: f64,
    ) {
        let p = &energy.pattern;
        p.scatter(self.reference, vertices, blocks, &m.reference, scale);
        p.scatter(self.deformed, vertices, blocks, &m.deformed, scale);
        p.scatter(self.mixed, vertices, blocks, &m.mixed, scale);
    }
}

impl ShellEnergy {
    /// Zeroed blocks with this energy's pattern.
    pub fn joint_hessian_zeros(&self) -> JointHessianBlocks {
        JointHessianBlocks {
            reference: self.pattern.zeros(),
            deformed: self.pattern.zeros(),
            mixed: self.pattern.zeros(),
        }
    }

    /// A positive semi-definite stand-in for the joint Hessian of
    /// `W[reference, deformed]` in both arguments, into `out`: per face the
    /// membrane stand-in of
    /// [`crate::kernels::MembraneKernel::hessian_joint_projected`] (metric
    /// Hessian and constant parts projected apart), per hinge the
    /// Gauss–Newton part `2 γ w̄ ∇(θ̄ − θ)∇(θ̄ − θ)ᵀ`
    /// ([`crate::kernels::BendingKernel::hessian_joint_gauss_newton`]). A
    /// sum of PSD element matrices, so the assembled `6n x 6n` matrix is
    /// PSD; it equals the exact joint Hessian where the two shapes coincide
    /// up to a rigid motion.
    pub fn hessian_joint_projected(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut JointHessianBlocks,
    ) -> Result<(), EnergyError> {
        for m in [&out.reference, &out.deformed, &out.mixed] {
            self.pattern.check(m)?;
        }
        self.hessian_joint_projected_values(
            reference,
            deformed,
            JointHessianValues {
                reference: out.reference.val_mut(),
                deformed: out.deformed.val_mut(),
                mixed: out.mixed.val_mut(),
            },
        )
    }

    /// [`Self::hessian_joint_projected`] into the values of the three
    /// blocks (each array's length checked against the pattern).
    pub fn hessian_joint_projected_values(
        &self,
        reference: &[f64],
        deformed: &[f64],
        mut targets: JointHessianValues<'_>,
    ) -> Result<(), EnergyError> {
        self.check_pair(reference, deformed)?;
        for v in [&*targets.reference, &*targets.deformed, &*targets.mixed] {
            self.pattern.check_values(v)?;
        }
        targets.reference.fill(0.0);
        targets.deformed.fill(0.0);
        targets.mixed.fill(0.0);
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        let faces = t.faces();
        let face_local = |k: usize| {
            let f = &faces[k];
            mem.hessian_joint_projected(&gather(reference, f), &gather(deformed, f))
        };
        let face_scatter =
            |out: &mut JointHessianValues, start: usize, mats: &[JointHessian<9>]| {
                for (i, m) in mats.iter().enumerate() {
                    let k = start + i;
                    out.scatter(self, &faces[k], self.pattern.face_blocks(k), m, 1.0);
                }
            };
        pipelined(faces.len(), &face_local, &mut targets, face_scatter);
        let gamma = self.params.bending_weight;
        let hinges = t.hinges();
        let hinge_local = |k: usize| {
            let v = &hinges[k].vertices;
            bend.hessian_joint_gauss_newton(&gather(reference, v), &gather(deformed, v))
        };
        let hinge_scatter =
            |out: &mut JointHessianValues, start: usize, mats: &[JointHessian<12>]| {
                for (i, m) in mats.iter().enumerate() {
                    let k = start + i;
                    out.scatter(
                        self,
                        &hinges[k].vertices,
                        self.pattern.hinge_blocks(k),
                        m,
                        gamma,
                    );
                }
            };
        pipelined(hinges.len(), &hinge_local, &mut targets, hinge_scatter);
        Ok(())
    }
}
