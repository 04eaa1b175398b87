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

    /// The gradient in `middle` of `W[previous, middle] + W[middle, next]`
    /// into `out` (length `3n`, overwritten): `∂₂W[previous, middle] +
    /// ∂₁W[middle, next]`, an interior shape's part of a discrete path's
    /// gradient (its segment before and after). Equal to the sum of
    /// [`Self::gradient_deformed`] and [`Self::gradient_reference`] up to
    /// round-off, in one pass that evaluates each element's derivatives in
    /// `middle` once (the bending angle's gradient, the face metric).
    pub fn gradient_middle(
        &self,
        previous: &[f64],
        middle: &[f64],
        next: &[f64],
        out: &mut [f64],
    ) -> Result<(), EnergyError> {
        self.check_pair(previous, middle)?;
        self.check_pair(middle, next)?;
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        out.fill(0.0);
        self.add_element_gradients(
            out,
            1.0,
            |k| {
                let f = &t.faces()[k];
                let (p, m, n) = (gather(previous, f), gather(middle, f), gather(next, f));
                mem.gradient_middle(&p, &m, &n)
            },
            |k| {
                let h = &t.hinges()[k].vertices;
                let (p, m, n) = (gather(previous, h), gather(middle, h), gather(next, h));
                bend.gradient_middle(&p, &m, &n)
            },
        );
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
        self.add_element_gradients(
            out,
            scale,
            |k| {
                let f = &t.faces()[k];
                let (r, d) = (gather(reference, f), gather(deformed, f));
                match arg {
                    Argument::Deformed => mem.gradient_deformed(&r, &d),
                    Argument::Reference => mem.gradient_reference(&r, &d),
                }
            },
            |k| {
                let h = &t.hinges()[k].vertices;
                let (r, d) = (gather(reference, h), gather(deformed, h));
                match arg {
                    Argument::Deformed => bend.gradient_deformed(&r, &d),
                    Argument::Reference => bend.gradient_reference(&r, &d),
                }
            },
        );
    }

    /// `out += scale · Σ_faces face(k) + scale · γ · Σ_hinges hinge(k)`,
    /// each element's gradient (local DOF order) evaluated in parallel and
    /// scattered in element order: the assembly shared by the gradients of
    /// one shape.
    fn add_element_gradients(
        &self,
        out: &mut [f64],
        scale: f64,
        face: impl Fn(usize) -> SVector<f64, 9> + Sync + Send,
        hinge: impl Fn(usize) -> SVector<f64, 12> + Sync + Send,
    ) {
        let t = &self.topology;
        let faces = par::map(t.faces().len(), face);
        for (f, g) in t.faces().iter().zip(&faces) {
            scatter_gradient(out, f, g, scale);
        }
        let hinges = par::map(t.hinges().len(), hinge);
        for (h, g) in t.hinges().iter().zip(&hinges) {
            scatter_gradient(out, &h.vertices, g, scale * self.params.bending_weight);
        }
    }
}
