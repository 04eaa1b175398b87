//! A start for a shooting step that repeats each face's motion: where a
//! limb turns by `θ` from `y_{k−1}` to `y_k`, the linear extrapolation
//! `2 y_k − y_{k−1}` carries its far end on along the chord of that turn,
//! off the circle, and stretches the limb by `√(5 − 4 cos θ)` (1.39 for
//! 40°, 2.24 for 90°), far from `Exp2`'s solution; turning each face once
//! more by its own motion keeps the limb's length.

use faer::sparse::{SparseColMat, Triplet};
use nalgebra::Matrix3;
use shell_energy::Topology;
use shell_energy::geometry::vertex_point;

use crate::align::rigid_alignment;
use crate::newton::{FactorizationError, ShiftedCholesky};

/// The shape whose every face has moved from `current` as it moved from
/// `previous` to `current`, in least squares (both `3n` DOFs, vertex-major):
/// for face `f` with edge vectors `e₁, e₂` and scaled normal
/// `n = (e₁ × e₂) / √|e₁ × e₂|` (a length), `M = [e₁ e₂ n]` in each shape and
/// `T_f = M_current M_previous⁻¹` (the face's deformation gradient, extended
/// along the normal: a rotation for a rigid motion of the face); then
///
/// ```text
/// z = argmin Σ_f Σ_{edges (i, j) of f} |z_j − z_i − T_f (c_j − c_i)|²,
/// ```
///
/// the normal equations `L z = r` with `L` the graph Laplacian of the
/// face edges (each edge counted once per face), solved by sparse Cholesky
/// with the translations fixed by a regularisation `ε I` (`ε = 1e-10 ·`
/// largest degree) towards the linear extrapolation `2c − p`, to which the
/// result is then rigidly aligned. A face degenerate in either shape keeps
/// `T_f = I` (its edges are those of `current`).
///
/// Errors: a failed factorisation (the mesh graph's Laplacian with the
/// regularisation is positive definite, so only on a malformed topology).
pub fn repeated_face_motions(
    topology: &Topology,
    previous: &[f64],
    current: &[f64],
) -> Result<Vec<f64>, FactorizationError> {
    let n = topology.vertex_count();
    let point = |x: &[f64], v: u32| vertex_point(x, v as usize);
    let frame = |x: &[f64], f: &[u32; 3]| {
        let (a, b, c) = (point(x, f[0]), point(x, f[1]), point(x, f[2]));
        let (e1, e2) = (b - a, c - a);
        let cross = e1.cross(&e2);
        let scale = cross.norm().sqrt();
        (scale > 0.0).then(|| Matrix3::from_columns(&[e1, e2, cross / scale]))
    };
    let mut degree = vec![0.0f64; n];
    let mut rhs = vec![0.0f64; 3 * n];
    let mut triplets = Vec::with_capacity(9 * topology.faces().len());
    for f in topology.faces() {
        let motion = frame(previous, f)
            .zip(frame(current, f))
            .and_then(|(mp, mc)| mp.try_inverse().map(|inv| mc * inv))
            .unwrap_or_else(Matrix3::identity);
        for (i, j) in [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])] {
            let target = motion * (point(current, j) - point(current, i));
            let (i, j) = (i as usize, j as usize);
            for c in 0..3 {
                rhs[3 * i + c] -= target[c];
                rhs[3 * j + c] += target[c];
            }
            degree[i] += 1.0;
            degree[j] += 1.0;
            triplets.push(Triplet::new(i, j, -1.0));
            triplets.push(Triplet::new(j, i, -1.0));
        }
    }
    let epsilon = 1e-10 * degree.iter().fold(0.0f64, |m, &d| m.max(d));
    let linear: Vec<f64> = current
        .iter()
        .zip(previous)
        .map(|(c, p)| 2.0 * c - p)
        .collect();
    for (v, d) in degree.iter().enumerate() {
        triplets.push(Triplet::new(v, v, d + epsilon));
    }
    let laplacian =
        SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets).map_err(|e| {
            FactorizationError::Solver {
                message: format!("{e:?}"),
            }
        })?;
    let pattern = laplacian
        .symbolic()
        .to_owned()
        .map_err(|e| FactorizationError::Solver {
            message: format!("{e:?}"),
        })?;
    let mut cholesky = ShiftedCholesky::new(&pattern, &[])?;
    cholesky.factorize(&laplacian, 0.0)?;
    let mut z = vec![0.0; 3 * n];
    let mut column = vec![0.0; n];
    for c in 0..3 {
        for v in 0..n {
            column[v] = rhs[3 * v + c] + epsilon * linear[3 * v + c];
        }
        cholesky.solve_in_place(&mut column);
        for v in 0..n {
            z[3 * v + c] = column[v];
        }
    }
    Ok(rigid_alignment(&z, &linear).apply(&z))
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Unit, Vector3};
    use shell_energy::Topology;

    use super::*;
    use crate::align::aligned_rms_distance;
    use crate::synthetic::{grid, icosphere};

    fn topology(x: &[f64], faces: &[[usize; 3]]) -> Topology {
        Topology::new(x.len() / 3, faces).unwrap()
    }

    /// `rotation · x + shift` for every vertex of `x`.
    fn moved(x: &[f64], rotation: &Rotation3<f64>, shift: Vector3<f64>) -> Vec<f64> {
        x.chunks_exact(3)
            .flat_map(|p| {
                let q = rotation * Vector3::new(p[0], p[1], p[2]) + shift;
                [q.x, q.y, q.z]
            })
            .collect()
    }

    #[test]
    fn a_rigid_motion_is_repeated_exactly() {
        let (x, faces) = icosphere(2);
        let t = topology(&x, &faces);
        let axis = Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5));
        let rotation = Rotation3::from_axis_angle(&axis, 0.9);
        let shift = Vector3::new(0.4, 0.1, -0.2);
        let current = moved(&x, &rotation, shift);
        let expected = moved(&current, &rotation, shift);
        let z = repeated_face_motions(&t, &x, &current).unwrap();
        // Congruent to the motion applied twice (the placement is the
        // linear extrapolation's, a rigid motion away).
        let d = aligned_rms_distance(&z, &expected);
        assert!(d < 1e-9, "{d:e}");
        // Unchanged shapes stay as they are.
        let same = repeated_face_motions(&t, &x, &x).unwrap();
        assert!(aligned_rms_distance(&same, &x) < 1e-12);
    }

    /// Issue 4 (`Exp2` on finger0 → finger1): half of a strip turns about
    /// its middle line by 40° from `previous` to `current`; the repeated
    /// motions turn it by another 40° with every edge keeping its length,
    /// where the linear extrapolation carries the far end on along the
    /// chord and stretches the half by `√(5 − 4 cos 40°)` = 1.39.
    #[test]
    fn issue_4_a_turning_half_keeps_its_length() {
        let (flat, faces) = grid(8, 2, 2.0, 0.5);
        let t = topology(&flat, &faces);
        // Turn the half x > 1 about the line x = 1, z = 0 (the y axis there).
        let turned = |angle: f64| -> Vec<f64> {
            let r = Rotation3::from_axis_angle(&Vector3::y_axis(), -angle);
            flat.chunks_exact(3)
                .flat_map(|p| {
                    if p[0] <= 1.0 {
                        [p[0], p[1], p[2]]
                    } else {
                        let q = r * Vector3::new(p[0] - 1.0, p[1], p[2]);
                        [q.x + 1.0, q.y, q.z]
                    }
                })
                .collect()
        };
        let angle = 40f64.to_radians();
        let (previous, current) = (flat.clone(), turned(angle));
        let z = repeated_face_motions(&t, &previous, &current).unwrap();
        let d = aligned_rms_distance(&z, &turned(2.0 * angle));
        assert!(d < 1e-9, "{d:e}");
        let linear: Vec<f64> = current
            .iter()
            .zip(&previous)
            .map(|(c, p)| 2.0 * c - p)
            .collect();
        // The far end: the linear extrapolation leaves the circle.
        let tip = 8; // vertex (8, 0): x = 2
        let hinge = 4; // vertex (4, 0): x = 1
        let length = |x: &[f64]| {
            (0..3)
                .map(|c| (x[3 * tip + c] - x[3 * hinge + c]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        assert!((length(&z) - 1.0).abs() < 1e-7, "{}", length(&z));
        let stretched = (5.0 - 4.0 * angle.cos()).sqrt();
        assert!(
            (length(&linear) - stretched).abs() < 1e-12,
            "{}",
            length(&linear)
        );
    }
}
