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
        let all: Vec<usize> = (0..x.len() / 3).collect();
        Self::choose_from(x, &all)
    }

    /// [`Self::choose`] among the vertices flagged in `candidates` (one
    /// flag per vertex of `x`) only: `i` farthest from their centroid, `j`
    /// farthest from `i`, `k` farthest from the line `ij`. `None` if the
    /// candidates are collinear (or fewer than three).
    ///
    /// # Panics
    /// If `candidates` has another length than `x` has vertices.
    pub fn choose_among(x: &[f64], candidates: &[bool]) -> Option<Self> {
        assert_eq!(candidates.len() * 3, x.len(), "one flag per vertex");
        let pool: Vec<usize> = (0..candidates.len()).filter(|&v| candidates[v]).collect();
        Self::choose_from(x, &pool)
    }

    /// [`Self::choose_among`] the vertices `pool`.
    fn choose_from(x: &[f64], pool: &[usize]) -> Option<Self> {
        if pool.len() < 3 {
            return None;
        }
        let c = pool.iter().map(|&v| point(x, v)).sum::<Vector3<f64>>() / pool.len() as f64;
        let argmax = |f: &dyn Fn(usize) -> f64| {
            pool.iter()
                .copied()
                .max_by(|&a, &b| f(a).total_cmp(&f(b)))
                .unwrap_or(pool[0])
        };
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

/// The `fraction` (in `(0, 1]`) of the vertices of `a` that move least on
/// the way to `b` (same vertex count; `b` rigidly aligned to `a` first, so
/// a rigid motion of either moves nothing): `true` for the
/// `⌈fraction · n⌉` vertices (at least three, at most all) of smallest
/// `|b_v − a_v|`, ties broken by index.
///
/// Where a shape is pinned ([`PinnedFrame`]) for a problem between `a` and
/// `b`, pinning vertices that move between them makes every step carry
/// the rigid motion about the pins of whatever moves less (the rest of the
/// shape), which a linear step can only follow by stretching.
///
/// # Panics
/// If `a` and `b` differ in length or `fraction` is not in `(0, 1]`.
pub fn least_moving_vertices(a: &[f64], b: &[f64], fraction: f64) -> Vec<bool> {
    assert_eq!(a.len(), b.len(), "both shapes need the same vertices");
    assert!(
        fraction > 0.0 && fraction <= 1.0,
        "the fraction must be in (0, 1], got {fraction}"
    );
    let b = crate::align::align_to(b, a);
    let n = a.len() / 3;
    let moved: Vec<f64> = (0..n)
        .map(|v| (point(&b, v) - point(a, v)).norm_squared())
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&u, &v| moved[u].total_cmp(&moved[v]).then(u.cmp(&v)));
    let count = ((fraction * n as f64).ceil() as usize).clamp(3.min(n), n);
    let mut flags = vec![false; n];
    for &v in &order[..count] {
        flags[v] = true;
    }
    flags
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Vector3};

    use super::{PinnedFrame, least_moving_vertices, point};
    use crate::align::RigidMotion;
    use crate::synthetic::bent_tube;

    /// A closed tube bent at its middle by `angle` (`0`: straight); the
    /// bend turns its far half rigidly.
    fn tube(angle: f64) -> Vec<f64> {
        bent_tube(10, 12, 4.0, 0.4, 0.6, angle, 0.3).0
    }

    #[test]
    fn choosing_among_all_vertices_is_choosing() {
        let x = tube(0.8);
        let all = vec![true; x.len() / 3];
        assert_eq!(PinnedFrame::choose_among(&x, &all), PinnedFrame::choose(&x));
        // Too few or collinear candidates give no frame.
        let mut two = vec![false; x.len() / 3];
        two[0] = true;
        two[5] = true;
        assert_eq!(PinnedFrame::choose_among(&x, &two), None);
        let line = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let mut flags = [true, true, true, false];
        assert_eq!(PinnedFrame::choose_among(&line, &flags), None);
        flags[3] = true;
        assert!(PinnedFrame::choose_among(&line, &flags).is_some());
    }

    #[test]
    fn issue_4_the_pins_of_a_bent_tube_stay_on_the_part_that_moves_least() {
        let (straight, bent) = (tube(0.0), tube(1.2));
        let n = straight.len() / 3;
        // The bent tube moved rigidly as well: the flags see the bend only.
        let moved = RigidMotion {
            rotation: Rotation3::from_axis_angle(&Vector3::y_axis(), 0.7),
            translation: Vector3::new(3.0, -1.0, 2.0),
        }
        .apply(&bent);
        for fraction in [0.1, 0.25, 0.5] {
            let flags = least_moving_vertices(&straight, &moved, fraction);
            assert_eq!(
                flags.iter().filter(|&&f| f).count(),
                (fraction * n as f64).ceil() as usize
            );
            // Every flagged vertex moves less than every other one (the
            // bent tube aligned to the straight one).
            let aligned = crate::align::align_to(&moved, &straight);
            let distance = |v: usize| (point(&aligned, v) - point(&straight, v)).norm();
            let most_flagged = (0..n)
                .filter(|&v| flags[v])
                .map(distance)
                .fold(0.0, f64::max);
            let least_other = (0..n)
                .filter(|&v| !flags[v])
                .map(distance)
                .fold(f64::INFINITY, f64::min);
            assert!(most_flagged <= least_other, "{fraction}");
            // The pins lie among them, unlike the spread pins, one of which
            // is at an end of the tube.
            let frame = PinnedFrame::choose_among(&straight, &flags).unwrap();
            assert!(frame.vertices.iter().all(|&v| flags[v]), "{fraction}");
            let spread = PinnedFrame::choose(&straight).unwrap();
            assert!(spread.vertices.iter().any(|&v| !flags[v]), "{fraction}");
        }
        // All vertices for a fraction of one, at least three for a tiny one.
        assert!(
            least_moving_vertices(&straight, &moved, 1.0)
                .iter()
                .all(|&f| f)
        );
        let few = least_moving_vertices(&straight, &moved, 1e-9);
        assert_eq!(few.iter().filter(|&&f| f).count(), 3);
    }
}
