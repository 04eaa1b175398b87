//! Rigid alignment (Kabsch): rotation and translation, no scaling, no
//! reflection.

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};

/// `x ↦ R x + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidMotion {
    /// A proper rotation (`det R = +1`).
    pub rotation: Rotation3<f64>,
    /// The translation.
    pub translation: Vector3<f64>,
}

impl RigidMotion {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            rotation: Rotation3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The inverse motion (`x ↦ Rᵀ (x − t)`).
    pub fn inverse(&self) -> Self {
        let rotation = self.rotation.inverse();
        Self {
            rotation,
            translation: -(rotation * self.translation),
        }
    }

    /// The 4×4 homogeneous matrix `[R t; 0 1]`.
    pub fn to_homogeneous(&self) -> Matrix4<f64> {
        let mut m = self.rotation.to_homogeneous();
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// Applies the motion to vertex-interleaved positions.
    pub fn apply(&self, positions: &[f64]) -> Vec<f64> {
        positions
            .chunks_exact(3)
            .flat_map(|p| {
                let q = self.rotation * Vector3::new(p[0], p[1], p[2]) + self.translation;
                [q[0], q[1], q[2]]
            })
            .collect()
    }
}

fn centroid(x: &[f64]) -> Vector3<f64> {
    let n = (x.len() / 3).max(1) as f64;
    let mut c = Vector3::zeros();
    for p in x.chunks_exact(3) {
        c += Vector3::new(p[0], p[1], p[2]);
    }
    c / n
}

/// The rigid motion `(R, t)` minimising `Σ_i |R s_i + t − t_i|²` (`s` =
/// `source`, `t` = `target`, same length), with `R` a proper rotation.
///
/// Kabsch: `H = Σ (s_i − s̄)(t_i − t̄)ᵀ = U Σ Vᵀ`, `R = V diag(1, 1, d) Uᵀ`
/// with `d = sign det(V Uᵀ)` (so reflections are excluded), `t = t̄ − R s̄`.
///
/// # Panics
/// If the lengths differ or are not multiples of 3.
pub fn rigid_alignment(source: &[f64], target: &[f64]) -> RigidMotion {
    assert_eq!(
        source.len(),
        target.len(),
        "alignment needs shapes of one size"
    );
    assert!(source.len().is_multiple_of(3));
    let (cs, ct) = (centroid(source), centroid(target));
    let mut h = Matrix3::zeros();
    for (s, t) in source.chunks_exact(3).zip(target.chunks_exact(3)) {
        let a = Vector3::new(s[0], s[1], s[2]) - cs;
        let b = Vector3::new(t[0], t[1], t[2]) - ct;
        h += a * b.transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (
        svd.u.unwrap_or_else(Matrix3::identity),
        svd.v_t.unwrap_or_else(Matrix3::identity),
    );
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = Rotation3::from_matrix_unchecked(r);
    RigidMotion {
        rotation,
        translation: ct - rotation * cs,
    }
}

/// `source` rigidly aligned to `target` (see [`rigid_alignment`]).
pub fn align_to(source: &[f64], target: &[f64]) -> Vec<f64> {
    rigid_alignment(source, target).apply(source)
}

/// Root-mean-square vertex distance between two shapes.
pub fn rms_distance(a: &[f64], b: &[f64]) -> f64 {
    let n = (a.len() / 3).max(1) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / n).sqrt()
}

/// Root-mean-square vertex distance between `a` and `b` after rigidly
/// aligning `a` to `b`.
pub fn aligned_rms_distance(a: &[f64], b: &[f64]) -> f64 {
    rms_distance(&align_to(a, b), b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_rigid_motion_and_never_reflects() {
        let (x, _) = crate::synthetic::icosphere(1);
        let x: Vec<f64> = x
            .chunks_exact(3)
            .flat_map(|p| [2.0 * p[0], p[1], 0.5 * p[2]])
            .collect();
        let m = RigidMotion {
            rotation: Rotation3::new(Vector3::new(0.3, -1.1, 0.7)),
            translation: Vector3::new(1.0, -2.0, 0.5),
        };
        let y = m.apply(&x);
        // The homogeneous matrix maps like `apply`.
        let h = m.to_homogeneous();
        let p = h * nalgebra::Vector4::new(x[0], x[1], x[2], 1.0);
        assert!((p.xyz() - Vector3::new(y[0], y[1], y[2])).norm() < 1e-12 && p.w == 1.0);
        let found = rigid_alignment(&x, &y);
        assert!((found.rotation.matrix() - m.rotation.matrix()).norm() < 1e-12);
        assert!((found.translation - m.translation).norm() < 1e-12);
        assert!(rms_distance(&found.apply(&x), &y) < 1e-12);
        // A mirror image: the best proper rotation, not the reflection.
        let mirrored: Vec<f64> = x
            .chunks_exact(3)
            .flat_map(|p| [-p[0], p[1], p[2]])
            .collect();
        let r = rigid_alignment(&x, &mirrored);
        assert!((r.rotation.matrix().determinant() - 1.0).abs() < 1e-12);
    }
}
