//! The energy value.

use super::ShellEnergy;
use crate::error::EnergyError;
use crate::geometry::gather;
use crate::par;

/// The two terms of the energy and their weighted total.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyParts {
    /// `W_mem` (length²); `+∞` if a deformed face has zero area.
    pub membrane: f64,
    /// `W_bend`, unweighted (dimensionless, the paper's scale).
    pub bending: f64,
    /// `W_mem + γ W_bend`.
    pub total: f64,
}

impl ShellEnergy {
    /// `W[reference, deformed]` and its parts.
    ///
    /// Errors on a wrong length, a non-finite coordinate or a degenerate
    /// reference face; a degenerate *deformed* face is not an error: the
    /// energy is `+∞` there (as the line search of a solver needs to see).
    pub fn energy(&self, reference: &[f64], deformed: &[f64]) -> Result<EnergyParts, EnergyError> {
        self.check_reference(reference)?;
        self.check_positions("deformed", deformed)?;
        Ok(self.energy_unchecked(reference, deformed))
    }

    pub(crate) fn energy_unchecked(&self, reference: &[f64], deformed: &[f64]) -> EnergyParts {
        let t = &self.topology;
        let mem = self.membrane();
        let bend = self.bending();
        let membrane = par::sum(t.faces().len(), |k| {
            let f = &t.faces()[k];
            mem.energy(&gather(reference, f), &gather(deformed, f))
        });
        let bending = par::sum(t.hinges().len(), |k| {
            let h = &t.hinges()[k].vertices;
            bend.energy(&gather(reference, h), &gather(deformed, h))
        });
        EnergyParts {
            membrane,
            bending,
            total: membrane + self.params.bending_weight * bending,
        }
    }
}
