//! Material parameters of the shell energy.

/// Factor `κ` of the default bending-weight rule `γ = κ · diag²`
/// (see [`ShellParams::for_shape`]): `1e-5 / 3`.
///
/// `γ` stands for the squared thickness of the shell (for a plate the
/// bending-to-stretching ratio is `δ²/12`), so `κ = 1e-5/3` is a shell about
/// `δ ≈ √(12 γ) ≈ 0.6 %` of the bounding-box diagonal thick: 1.2 cm on a
/// 1.9 m FAUST body, thinner than its fingers and than the legs of the
/// horse. The earlier `1e-3/3` (GOAST's customary `1e-3` for a unit-size
/// shape, whose bending term lacks our factor 3 of `D̄_e`) is a shell 6 %
/// of the diagonal thick, thicker than those limbs: with it the FAUST mean
/// collapsed finger triangles and took 234 Newton iterations for 5 bodies
/// and did not converge for 10, the `sumner-face-poses` mean failed, and
/// shooting `goast-finger` failed at its first step. `scripts/bending-sweep.sh`
/// measures the rule on the shared sets (see the README).
pub const DEFAULT_BENDING_FACTOR: f64 = 1e-5 / 3.0;

/// The default rule in words, for reports.
pub const DEFAULT_BENDING_RULE: &str = "gamma = (1e-5/3) x bbox diagonal^2";

/// `μ`, `λ` and `γ` of `W = W_mem(μ, λ) + γ W_bend`.
///
/// `μ` and `λ` are dimensionless; `γ` has units of length² (it stands for
/// thickness²), so it has to follow the scale of the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellParams {
    /// Membrane shear weight `μ`.
    pub mu: f64,
    /// Membrane area weight `λ`.
    pub lambda: f64,
    /// Bending weight `γ` (length²).
    pub bending_weight: f64,
}

impl ShellParams {
    /// `μ = λ = 1` and the given bending weight.
    pub fn with_bending_weight(bending_weight: f64) -> Self {
        Self {
            mu: 1.0,
            lambda: 1.0,
            bending_weight,
        }
    }

    /// `μ = λ = 1` and the default bending weight for a data set whose
    /// (first) shape has `positions`: `γ = κ · diag²` with
    /// `κ = DEFAULT_BENDING_FACTOR = 1e-5/3` and `diag` the diagonal of the
    /// axis-aligned bounding box. Scaling the data by `s` scales `γ` by `s²`,
    /// so the ratio of bending to membrane energy does not depend on units.
    pub fn for_shape(positions: &[f64]) -> Self {
        Self::with_bending_weight(default_bending_weight(positions))
    }
}

/// `γ = (1e-5/3) · diag²` (see [`ShellParams::for_shape`]).
pub fn default_bending_weight(positions: &[f64]) -> f64 {
    let d = crate::geometry::bounding_box_diagonal(positions);
    DEFAULT_BENDING_FACTOR * d * d
}
