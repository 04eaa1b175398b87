//! First derivatives `∂₂W` (deformed) and `∂₁W` (reference), assembled into
//! a vertex-interleaved vector of length `3n`.

use nalgebra::SVector;

use super::ShellEnergy;
use crate::error::EnergyError;
use crate::geometry::gather;
use crate::par;

/// Adds an element gradient (local DOF order) into the global vector.
#[inline]
pub(crate) fn scatter_gradient<const V: usize, const N: usize>(
    out: &mut [f64],
    vertices: &[u32; V],
    local: &SVector<f64, N>,
    scale: f64,
) {
    for (a, &v) in vertices.iter().enumerate() {
        let v = 3 * v as usize;
        for r in 0..3 {
            out[v + r] += scale * local[3 * a + r];
        }
    }
}

/// Which argument a gradient is taken with respect to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Argument {
    Reference,
    Deformed,
}

impl ShellEnergy {
    /// `∂₂W[reference, deformed]`, written to `out` (length `3n`, overwritten).
    pub fn gradient_deformed(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut [f64],
    ) -> Result<(), EnergyError> {
        self.check_pair(reference, deformed)?;
        self.gradient_into(Argument::Deformed, reference, deformed, out);
        Ok(())
    }

    /// `∂₁W[reference, deformed]`, written to `out` (length `3n`, overwritten).
    pub fn gradient_reference(
        &self,
        reference: &[f64],
        deformed: &[f64],
        out: &mut [f64],
    ) -> Result<(), EnergyError> {
        self.check_pair(reference, deformed)?;
        self.gradient_into(Argument::Reference, reference, deformed, out);
        Ok(())
    }

    fn gradient_into(&self, arg: Argument, reference: &[f64], deformed: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        self.add_gradient(arg, reference, deformed, 1.0, out);
    }

    /// `out += scale · ∂W` (checked inputs).
    fn add_gradient(
        &self,
        arg: Argument,
        reference: &[f64],
        deformed: &[f64],
        scale: f64,
        out: &mut [f64],
    ) {
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        let gamma = self.params.bending_weight;
        let faces = par::map(t.faces().len(), |k| {
            let f = &t.faces()[k];
            let (r, d) = (gather(reference, f), gather(deformed, f));
            match arg {
                Argument::Deformed => mem.gradient_deformed(&r, &d),
                Argument::Reference => mem.gradient_reference(&r, &d),
            }
        });
        for (f, g) in t.faces().iter().zip(&faces) {
            scatter_gradient(out, f, g, scale);
        }
        let hinges = par::map(t.hinges().len(), |k| {
            let h = &t.hinges()[k].vertices;
            let (r, d) = (gather(reference, h), gather(deformed, h));
            match arg {
                Argument::Deformed => bend.gradient_deformed(&r, &d),
                Argument::Reference => bend.gradient_reference(&r, &d),
            }
        });
        for (h, g) in t.hinges().iter().zip(&hinges) {
            scatter_gradient(out, &h.vertices, g, scale * gamma);
        }
    }
}
