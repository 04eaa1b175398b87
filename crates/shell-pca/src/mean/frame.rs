//! Exact removal of rigid motions by 3-2-1 pinning.
//!
//! Every energy here is invariant under a rigid motion of the free shape, so
//! its Hessian has six zero directions and Newton's system is singular. We
//! choose three well-spread vertices `i, j, k` of the start shape, move the
//! shape rigidly so that `x_i = 0`, `x_j` lies on the positive x axis and
//! `x_k` in the xy plane, and hold the six coordinates `x_i (3)`, `y_j, z_j
//! (2)`, `z_k (1)` fixed. This slice meets every nearby rigid orbit exactly
//! once, so it removes the rigid motions and nothing else: a minimiser on the
//! slice is a minimiser of the unconstrained problem. (By invariance the
//! gradient is orthogonal to the six rigid velocity fields, and those fields
//! restricted to the six pinned coordinates are linearly independent when
//! `i, j, k` are not collinear; so once the free gradient entries vanish the
//! pinned ones do too — the full gradient is zero.) Unlike fixing a patch of
//! vertices this does not change the minimiser, and unlike Lagrange
//! multipliers it keeps the Newton system symmetric positive definite near
//! the minimum, so plain Cholesky applies.

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::align::RigidMotion;

/// The three pinned vertices of a 3-2-1 frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PinnedFrame {
    /// `[i, j, k]`: origin, x-axis and xy-plane vertices.
    pub vertices: [usize; 3],
}

fn point(x: &[f64], i: usize) -> Vector3<f64> {
    Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2])
}

impl PinnedFrame {
    /// Picks `i` farthest from the centroid, `j` farthest from `i`, `k`
    /// farthest from the line `ij` (well-spread, hence well-conditioned).
    /// `None` if all vertices are collinear.
    pub fn choose(x: &[f64]) -> Option<Self> {
        let n = x.len() / 3;
        let c = (0..n).map(|v| point(x, v)).sum::<Vector3<f64>>() / n as f64;
        let argmax =
            |f: &dyn Fn(usize) -> f64| (0..n).max_by(|&a, &b| f(a).total_cmp(&f(b))).unwrap_or(0);
        let i = argmax(&|v| (point(x, v) - c).norm_squared());
        let j = argmax(&|v| (point(x, v) - point(x, i)).norm_squared());
        let axis = (point(x, j) - point(x, i)).try_normalize(0.0)?;
        let off_line = |v: usize| {
            let d = point(x, v) - point(x, i);
            (d - axis * axis.dot(&d)).norm_squared()
        };
        let k = argmax(&off_line);
        (off_line(k) > 1e-24 * (point(x, j) - point(x, i)).norm_squared()).then_some(Self {
            vertices: [i, j, k],
        })
    }

    /// The rigid motion that puts `x_i` at the origin, `x_j` on the positive
    /// x axis and `x_k` in the xy plane with positive y.
    pub fn motion_into(&self, x: &[f64]) -> RigidMotion {
        let [i, j, k] = self.vertices;
        let o = point(x, i);
        let ex = (point(x, j) - o).normalize();
        let d = point(x, k) - o;
        let ey = (d - ex * ex.dot(&d)).normalize();
        let ez = ex.cross(&ey);
        // Rows are the new axes: R maps ex ↦ e1, ey ↦ e2, ez ↦ e3.
        let r = Matrix3::from_rows(&[ex.transpose(), ey.transpose(), ez.transpose()]);
        let rotation = Rotation3::from_matrix_unchecked(r);
        RigidMotion {
            rotation,
            translation: -(rotation * o),
        }
    }

    /// The six pinned DOFs `[3i, 3i+1, 3i+2, 3j+1, 3j+2, 3k+2]`.
    pub fn fixed_dofs(&self) -> [usize; 6] {
        let [i, j, k] = self.vertices;
        [3 * i, 3 * i + 1, 3 * i + 2, 3 * j + 1, 3 * j + 2, 3 * k + 2]
    }
}
