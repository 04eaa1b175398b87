//! Per-element energies and densities (for colour maps).

use super::ShellEnergy;
use crate::error::EnergyError;
use crate::geometry::gather;
use crate::kernels::FaceMetric;
use crate::par;

impl ShellEnergy {
    /// Membrane energy `W_T` of each face (length²), in face order.
    pub fn face_membrane_energies(
        &self,
        reference: &[f64],
        deformed: &[f64],
    ) -> Result<Vec<f64>, EnergyError> {
        let mut out = Vec::new();
        self.face_membrane_energies_into(reference, deformed, &mut out)?;
        Ok(out)
    }

    /// As [`Self::face_membrane_energies`], into `out` (resized to the face
    /// count; no allocation once it has that capacity — for viewers that
    /// recolour every frame).
    pub fn face_membrane_energies_into(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<(), EnergyError> {
        self.check_reference(reference)?;
        self.check_positions("deformed", deformed)?;
        let mem = self.membrane();
        let faces = self.topology.faces();
        out.resize(faces.len(), 0.0);
        par::fill(out, |k| {
            mem.energy(&gather(reference, &faces[k]), &gather(deformed, &faces[k]))
        });
        Ok(())
    }

    /// Membrane energy density of each face: `W_T / |T̄|` (dimensionless).
    pub fn face_membrane_densities(
        &self,
        reference: &[f64],
        deformed: &[f64],
    ) -> Result<Vec<f64>, EnergyError> {
        let mut w = self.face_membrane_energies(reference, deformed)?;
        for (k, f) in self.topology.faces().iter().enumerate() {
            let area = 0.5 * FaceMetric::new(&gather(reference, f)).det().sqrt();
            w[k] /= area;
        }
        Ok(w)
    }

    /// Unweighted bending energy `(θ̄ − θ)² |ē|²/D̄` of each *edge*, in
    /// [`crate::Topology::edges`] order (boundary edges carry no bending
    /// energy and get 0).
    pub fn edge_bending_energies(
        &self,
        reference: &[f64],
        deformed: &[f64],
    ) -> Result<Vec<f64>, EnergyError> {
        let mut per_hinge = Vec::new();
        self.hinge_bending_energies_into(reference, deformed, &mut per_hinge)?;
        let mut out = vec![0.0; self.topology.edges().len()];
        for (h, w) in self.topology.hinges().iter().zip(per_hinge) {
            out[h.edge as usize] = w;
        }
        Ok(out)
    }

    /// Unweighted bending energy of each *hinge* (interior edge), in
    /// [`crate::Topology::hinges`] order, into `out` (resized to the hinge
    /// count; no allocation once it has that capacity).
    pub fn hinge_bending_energies_into(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut Vec<f64>,
    ) -> Result<(), EnergyError> {
        self.check_reference(reference)?;
        self.check_positions("deformed", deformed)?;
        let bend = self.bending();
        let hinges = self.topology.hinges();
        out.resize(hinges.len(), 0.0);
        par::fill(out, |k| {
            let v = &hinges[k].vertices;
            bend.energy(&gather(reference, v), &gather(deformed, v))
        });
        Ok(())
    }

    /// Bending energy density of each edge, `W_e / D̄_e` (per unit area,
    /// `D̄_e = (|T̄| + |T̄'|)/3`); 0 on boundary edges.
    pub fn edge_bending_densities(
        &self,
        reference: &[f64],
        deformed: &[f64],
    ) -> Result<Vec<f64>, EnergyError> {
        let mut w = self.edge_bending_energies(reference, deformed)?;
        for h in self.topology.hinges() {
            let area: f64 = h
                .faces
                .iter()
                .map(|&f| {
                    let q = gather(reference, &self.topology.faces()[f as usize]);
                    0.5 * (q[1] - q[0]).cross(&(q[2] - q[0])).norm()
                })
                .sum();
            w[h.edge as usize] /= area / 3.0;
        }
        Ok(w)
    }
}
