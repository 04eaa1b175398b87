//! Prolongation of a coarse solution to the fine level, relative to a
//! *reference* fine shape (the shape the fine solve will start near, e.g.
//! the medoid), in one of three ways.
//!
//! [`Prolongation::apply_rigid_blend`] (the default of the multiresolution
//! mean and geodesic): kept vertices take their coarse positions; every
//! coarse vertex gets the rotation that best maps its coarse one-ring in
//! the reference onto the solution's (Kabsch), and each removed vertex is
//! the barycentric blend of its coarse triangle's three rigid motions of
//! the reference. Exact for rigid motions; on articulated shapes a rotated
//! limb carries its detail along instead of shearing it.
//!
//! [`Prolongation::apply_displacement`]: kept vertices take their coarse
//! positions, each removed vertex moves by the barycentric average of the
//! displacements (coarse solution − reference) of one coarse triangle.
//!
//! [`Prolongation::apply`]: each removed fine vertex is written in the
//! local frame of one coarse triangle of the reference and rebuilt from
//! that triangle in the coarse solution:
//!
//! ```text
//! v = p₀ + α (p₁ − p₀) + β (p₂ − p₀) + γ ν,   ν = n / √|n|,  n = (p₁ − p₀) × (p₂ − p₀),
//! ```
//!
//! `(α, β, γ)` from the reference, `p_k` from the coarse solution. `ν` has
//! units of length, so the map is exact for every similarity transform of a
//! triangle (rotation, translation, uniform scale): a coarse solution that
//! moves the reference's coarse shape by a similarity prolongates to the
//! reference moved by it. Kept vertices are copied. The triangle chosen for
//! a removed vertex is the one incident to its representative coarse vertex
//! that is closest to it in the reference.

use nalgebra::{Matrix3, Vector3};

use super::simplify::Simplified;
use crate::align::rigid_alignment;

/// How one removed vertex is rebuilt.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// In the frame of a coarse triangle.
    Frame([usize; 3], [f64; 3]),
    /// As a fixed offset from a coarse vertex (only where every incident
    /// coarse triangle of the reference is degenerate).
    Offset(usize, [f64; 3]),
}

/// Per removed vertex: its fine index and how it is rebuilt.
#[derive(Debug, Clone, PartialEq)]
pub struct Prolongation {
    reference: Vec<f64>,
    /// `reference` restricted to the coarse level.
    coarse_reference: Vec<f64>,
    /// Each coarse vertex and its coarse neighbours.
    rings: Vec<Vec<usize>>,
    kept: Vec<usize>,
    removed: Vec<(usize, Rule)>,
    fine_vertices: usize,
}

fn point(x: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(x[3 * v], x[3 * v + 1], x[3 * v + 2])
}

/// `Σ_j w_j value(tri[j])` with the barycentric weights `(1 − c₀ − c₁, c₀,
/// c₁)` of the local coordinates `c` clamped to the triangle (negative
/// weights set to 0, the rest renormalised).
fn clamped_blend(
    tri: [usize; 3],
    c: [f64; 3],
    value: impl Fn(usize) -> Vector3<f64>,
) -> Vector3<f64> {
    let w = [1.0 - c[0] - c[1], c[0], c[1]].map(|x: f64| x.max(0.0));
    let s: f64 = w.iter().sum();
    (0..3).map(|j| value(tri[j]) * (w[j] / s)).sum()
}

/// `(p₁ − p₀, p₂ − p₀, ν)` as the columns of a matrix.
fn frame(p: [Vector3<f64>; 3]) -> Matrix3<f64> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let n = e1.cross(&e2);
    let scale = n.norm().sqrt();
    let nu = if scale > 0.0 { n / scale } else { n };
    Matrix3::from_columns(&[e1, e2, nu])
}

impl Prolongation {
    /// The prolongation of `level` with the local coordinates taken in the
    /// fine shape `reference`.
    pub fn new(level: &Simplified, reference: &[f64]) -> Self {
        let coarse = level.restrict(reference);
        let mut incident: Vec<Vec<usize>> = vec![Vec::new(); level.kept.len()];
        for (f, tri) in level.faces.iter().enumerate() {
            for &v in tri {
                incident[v].push(f);
            }
        }
        let mut rings: Vec<Vec<usize>> = (0..level.kept.len()).map(|c| vec![c]).collect();
        for tri in &level.faces {
            for j in 0..3 {
                let (a, b) = (tri[j], tri[(j + 1) % 3]);
                if !rings[a].contains(&b) {
                    rings[a].push(b);
                }
                if !rings[b].contains(&a) {
                    rings[b].push(a);
                }
            }
        }
        let mut is_kept = vec![false; level.fine_vertices];
        for &v in &level.kept {
            is_kept[v] = true;
        }
        let removed = (0..level.fine_vertices)
            .filter(|&v| !is_kept[v])
            .map(|v| {
                let x = point(reference, v);
                let r = level.representative[v];
                let best = incident[r]
                    .iter()
                    .filter_map(|&f| {
                        let tri = level.faces[f];
                        let p = tri.map(|c| point(&coarse, c));
                        let f = frame(p);
                        let c = f.try_inverse()? * (x - p[0]);
                        // Distance-like score: the normal offset plus how far
                        // the projection lies outside the triangle.
                        let outside =
                            (-c.x).max(0.0) + (-c.y).max(0.0) + (c.x + c.y - 1.0).max(0.0);
                        let size = (p[1] - p[0]).norm() + (p[2] - p[0]).norm();
                        let nu_len = f.column(2).norm();
                        let score = c.z.abs() * nu_len + outside * size;
                        Some((score, tri, [c.x, c.y, c.z]))
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let rule = match best {
                    Some((_, tri, c)) => Rule::Frame(tri, c),
                    None => {
                        let d = x - point(&coarse, r);
                        Rule::Offset(r, [d.x, d.y, d.z])
                    }
                };
                (v, rule)
            })
            .collect();
        Self {
            reference: reference.to_vec(),
            coarse_reference: coarse,
            rings,
            kept: level.kept.clone(),
            removed,
            fine_vertices: level.fine_vertices,
        }
    }

    /// Fine positions from coarse ones as displacements of the reference:
    /// each removed vertex moves by the barycentric average of its coarse
    /// triangle's displacements (weights clamped to the triangle), so the
    /// fine start is the reference's detail on a smoothly interpolated
    /// motion.
    pub fn apply_displacement(&self, coarse: &[f64]) -> Vec<f64> {
        let mut fine = self.reference.clone();
        let disp = |c: usize| -> Vector3<f64> {
            let v = self.kept[c];
            point(coarse, c) - point(&self.reference, v)
        };
        for (k, &v) in self.kept.iter().enumerate() {
            fine[3 * v..3 * v + 3].copy_from_slice(&coarse[3 * k..3 * k + 3]);
        }
        for &(v, rule) in &self.removed {
            let d = match rule {
                Rule::Frame(tri, c) => clamped_blend(tri, c, disp),
                Rule::Offset(r, _) => disp(r),
            };
            for (dim, x) in d.iter().enumerate() {
                fine[3 * v + dim] += x;
            }
        }
        fine
    }

    /// Fine positions from coarse ones as rigid motions of the reference:
    /// every coarse vertex `c` gets the rotation `R_c` that best maps its
    /// coarse one-ring in the reference onto the one in `coarse` (Kabsch),
    /// and each removed vertex `x` becomes the barycentric blend
    /// `Σ_j w_j (p_j + R_j (x − q_j))` over its coarse triangle (`q` the
    /// reference's coarse positions, `p` the solution's). Exact for a rigid
    /// motion of the whole shape and, unlike [`Self::apply_displacement`],
    /// for a rigid motion of each limb away from its joints.
    pub fn apply_rigid_blend(&self, coarse: &[f64]) -> Vec<f64> {
        let q = &self.coarse_reference;
        let rotations: Vec<Matrix3<f64>> = self
            .rings
            .iter()
            .map(|ring| {
                let gather = |x: &[f64]| -> Vec<f64> {
                    ring.iter()
                        .flat_map(|&c| x[3 * c..3 * c + 3].iter().copied())
                        .collect()
                };
                *rigid_alignment(&gather(q), &gather(coarse))
                    .rotation
                    .matrix()
            })
            .collect();
        let moved =
            |c: usize, x: &Vector3<f64>| point(coarse, c) + rotations[c] * (x - point(q, c));
        let mut fine = vec![0.0; 3 * self.fine_vertices];
        for (k, &v) in self.kept.iter().enumerate() {
            fine[3 * v..3 * v + 3].copy_from_slice(&coarse[3 * k..3 * k + 3]);
        }
        for &(v, rule) in &self.removed {
            let x = point(&self.reference, v);
            let y = match rule {
                Rule::Frame(tri, c) => clamped_blend(tri, c, |t| moved(t, &x)),
                Rule::Offset(r, _) => moved(r, &x),
            };
            fine[3 * v..3 * v + 3].copy_from_slice(y.as_slice());
        }
        fine
    }

    /// Fine positions from coarse ones.
    pub fn apply(&self, coarse: &[f64]) -> Vec<f64> {
        let mut fine = vec![0.0; 3 * self.fine_vertices];
        for (k, &v) in self.kept.iter().enumerate() {
            fine[3 * v..3 * v + 3].copy_from_slice(&coarse[3 * k..3 * k + 3]);
        }
        for &(v, rule) in &self.removed {
            let x = match rule {
                Rule::Frame(tri, c) => {
                    let p = tri.map(|t| point(coarse, t));
                    p[0] + frame(p) * Vector3::new(c[0], c[1], c[2])
                }
                Rule::Offset(r, d) => point(coarse, r) + Vector3::new(d[0], d[1], d[2]),
            };
            fine[3 * v..3 * v + 3].copy_from_slice(x.as_slice());
        }
        fine
    }
}
