//! Colour maps: which scalar field colours the surface, its scale, and the
//! colour ramp.
//!
//! Fields (all relative to the model's mean `X̂` as the undeformed shell):
//! - [`Field::Membrane`]: per-face membrane energy density `W_T / |T̄|`
//!   (dimensionless: energy per reference area).
//! - [`Field::Bending`]: per-edge bending energy `(θ̄ − θ)² |ē|² / D̄`
//!   shown on faces: each face gets half of each of its edges' energies,
//!   divided by its reference area, `Σ_{e ∈ T} ½ W_e / |T̄|` (per area,
//!   unweighted by γ).
//! - [`Field::Displacement`]: per-vertex distance `|R x_i + t − x̂_i|`
//!   after rigid (Kabsch) alignment of the shape to the mean (length).

use shell_energy::EnergyError;

use crate::scene::LoadedModel;

/// The scalar field shown on the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Field {
    /// Uniform grey.
    #[default]
    None,
    /// Membrane energy density per face.
    Membrane,
    /// Bending energy per edge, shown on faces.
    Bending,
    /// Distance of each vertex from the mean.
    Displacement,
}

impl Field {
    /// All fields, in menu order.
    pub const ALL: [Self; 4] = [
        Self::None,
        Self::Membrane,
        Self::Bending,
        Self::Displacement,
    ];

    /// Name for menus and command-line flags.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Membrane => "membrane",
            Self::Bending => "bending",
            Self::Displacement => "displacement",
        }
    }

    /// Legend title with units.
    pub fn legend(self) -> &'static str {
        match self {
            Self::None => "",
            Self::Membrane => "membrane energy / area",
            Self::Bending => "bending energy / area",
            Self::Displacement => "distance from mean (aligned)",
        }
    }

    /// Whether the field lives on faces (else on vertices).
    pub fn per_face(self) -> bool {
        matches!(self, Self::Membrane | Self::Bending)
    }

    /// Parses [`Self::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// The automatic colour scale is `[0, q]` with `q` this quantile of the
/// current field (over every shown view), so a few degenerate faces do not
/// wash the map out; values above `q` saturate.
pub const AUTO_QUANTILE: f64 = 0.99;

/// Reusable buffers for evaluating a field (sized once per mesh).
#[derive(Debug, Default)]
pub struct FieldBuffers {
    /// The field, per face or per vertex.
    pub values: Vec<f64>,
    hinge: Vec<f64>,
    scratch: Vec<f64>,
}

impl FieldBuffers {
    /// Evaluates `field` of `shape` (vertex-interleaved) into
    /// [`Self::values`]; for [`Field::None`] the values are emptied.
    pub fn evaluate(
        &mut self,
        model: &LoadedModel,
        shape: &[f64],
        field: Field,
    ) -> Result<(), EnergyError> {
        let mean = &model.model.mean;
        match field {
            Field::None => self.values.clear(),
            Field::Membrane => {
                model
                    .energy
                    .face_membrane_energies_into(mean, shape, &mut self.values)?;
                for (v, a) in self.values.iter_mut().zip(&model.face_areas) {
                    *v /= a;
                }
            }
            Field::Bending => {
                model
                    .energy
                    .hinge_bending_energies_into(mean, shape, &mut self.hinge)?;
                let topology = model.energy.topology();
                self.values.clear();
                self.values.resize(topology.faces().len(), 0.0);
                for (h, w) in topology.hinges().iter().zip(&self.hinge) {
                    for f in h.faces {
                        self.values[f as usize] += 0.5 * w;
                    }
                }
                for (v, a) in self.values.iter_mut().zip(&model.face_areas) {
                    *v /= a;
                }
            }
            Field::Displacement => {
                // After rigid alignment to the mean: shot frames carry the
                // gauge of their shooting, which is not a deformation.
                let motion = shell_pca::align::rigid_alignment(shape, mean);
                let (r, t) = (motion.rotation, motion.translation);
                self.values.clear();
                self.values
                    .extend(
                        shape
                            .chunks_exact(3)
                            .zip(mean.chunks_exact(3))
                            .map(|(x, m)| {
                                let y = r * nalgebra::Vector3::new(x[0], x[1], x[2]) + t;
                                (y - nalgebra::Vector3::new(m[0], m[1], m[2])).norm()
                            }),
                    );
            }
        }
        Ok(())
    }

    /// The `q` quantile (`0 ≤ q ≤ 1`) of the finite values (0 when there
    /// are none); uses a reused scratch buffer, no allocation after the
    /// first call.
    pub fn quantile(&mut self, q: f64) -> f64 {
        self.scratch.clear();
        self.scratch
            .extend(self.values.iter().copied().filter(|v| v.is_finite()));
        if self.scratch.is_empty() {
            return 0.0;
        }
        let k = ((q.clamp(0.0, 1.0) * (self.scratch.len() - 1) as f64).round() as usize)
            .min(self.scratch.len() - 1);
        *self.scratch.select_nth_unstable_by(k, f64::total_cmp).1
    }

    /// The largest finite value (0 when empty).
    pub fn max(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
    }
}

/// Control points of the viridis ramp (at 0, 1/8, …, 1), sRGB.
const VIRIDIS: [[f32; 3]; 9] = [
    [0.267, 0.005, 0.329],
    [0.283, 0.141, 0.458],
    [0.254, 0.265, 0.530],
    [0.207, 0.372, 0.553],
    [0.164, 0.471, 0.558],
    [0.128, 0.567, 0.551],
    [0.135, 0.659, 0.518],
    [0.267, 0.749, 0.441],
    [0.993, 0.906, 0.144],
];

/// The ramp colour of `s ∈ [0, 1]` (clamped; NaN maps to 0).
pub fn ramp(s: f64) -> [f32; 3] {
    let s = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) } as f32;
    let x = s * (VIRIDIS.len() - 1) as f32;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let w = x - i as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|c| (1.0 - w) * a[c] + w * b[c])
}

/// sRGB to linear RGB (the surface shader lights in linear RGB).
pub fn linear(c: [f32; 3]) -> [f32; 3] {
    c.map(|v| {
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_clamping() {
        assert_eq!(ramp(0.0), VIRIDIS[0]);
        assert_eq!(ramp(1.0), VIRIDIS[8]);
        assert_eq!(ramp(-1.0), VIRIDIS[0]);
        assert_eq!(ramp(7.0), VIRIDIS[8]);
        assert_eq!(ramp(f64::NAN), VIRIDIS[0]);
        let mid = ramp(1.0 / 16.0);
        for c in 0..3 {
            assert!((mid[c] - 0.5 * (VIRIDIS[0][c] + VIRIDIS[1][c])).abs() < 1e-6);
        }
    }

    #[test]
    fn srgb_to_linear_fixes_ends_and_darkens_mid_tones() {
        assert_eq!(linear([0.0, 1.0, 0.5])[0], 0.0);
        assert!((linear([1.0; 3])[1] - 1.0).abs() < 1e-6);
        assert!((linear([0.5; 3])[2] - 0.214).abs() < 1e-3);
    }

    #[test]
    fn quantile_ignores_outliers_and_non_finite_values() {
        let mut f = FieldBuffers {
            values: (0..=100).map(f64::from).collect(),
            ..Default::default()
        };
        f.values.push(f64::INFINITY);
        f.values.push(f64::NAN);
        assert_eq!(f.quantile(0.5), 50.0);
        assert_eq!(f.quantile(0.99), 99.0);
        assert_eq!(f.quantile(1.0), 100.0);
        assert_eq!(f.max(), 100.0);
        f.values.clear();
        assert_eq!(f.quantile(0.99), 0.0);
    }

    #[test]
    fn field_names_round_trip() {
        for f in Field::ALL {
            assert_eq!(Field::from_name(f.name()), Some(f));
        }
        assert_eq!(Field::from_name("stress"), None);
    }
}
