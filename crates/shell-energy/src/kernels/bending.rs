//! Per-hinge bending kernel (paper eq. 8), unweighted.
//!
//! # Formula
//! For an interior edge `e` with faces `T = (x0, x1, x2)` and `T'` containing
//! `x3` (see [`crate::Hinge`] for the vertex order),
//!
//! ```text
//! W_e = (θ̄ − θ)² |ē|² / D̄,   D̄ = (|T̄| + |T̄'|) / 3,
//! ```
//!
//! `θ` the signed dihedral angle of the deformed hinge, `θ̄`, `|ē|`, `D̄`
//! from the reference, and `θ̄ − θ` reduced to `(−π, π]` (an angle: the
//! energy is then continuous through a hinge folded flat, see
//! [`angle_difference`]; its derivatives are those of `θ̄ − θ` except where
//! the reduced difference is exactly `±π`, the term's maximum, where it has
//! a cusp). Dimensionless; multiply by `γ` (length²) in the total.
//!
//! # Dihedral angle
//! In edge vectors `e = x1 − x0`, `a = x2 − x0`, `b = x3 − x0` the face normals
//! are `n = e × a` and `n' = b × e` and
//!
//! ```text
//! θ = atan2((n × n')·e/|e|, n·n') = atan2(Y, X),
//! Y = −|e| det[e, a, b],   X = (e·a)(e·b) − |e|² (a·b),
//! ```
//!
//! using `(e×a)×(b×e) = −e det[e,a,b]` and Binet–Cauchy. `θ = 0` for a flat
//! hinge, positive when `(n × n')·e > 0`. Its derivatives follow from
//! `θ_X = −Y/r²`, `θ_Y = X/r²`, `θ_XX = −θ_YY = 2XY/r⁴`, `θ_XY = (Y² − X²)/r⁴`
//! (`r² = X² + Y²`) and the polynomial pieces:
//! `∇det = [a×b; b×e; e×a]`, `∂²det/∂e∂a = −[b]×`, `∂²det/∂e∂b = [a]×`,
//! `∂²det/∂a∂b = −[e]×`; `∇|e| = ê`, `∇²|e| = (I − êêᵀ)/|e|`; dot products
//! have identity blocks.
//!
//! # Weight
//! `w̄ = |ē|²/D̄ = 3 l/(A + A')` with `l = ē·ē`, `A = ½ sqrt(l (ā·ā) − (ē·ā)²)`,
//! `A' = ½ sqrt(l (b̄·b̄) − (ē·b̄)²)`.
//!
//! # Local DOF order
//! `[x0, x1, x2, x3]`, three coordinates each (12 entries). The mixed block
//! has reference DOFs as rows, deformed DOFs as columns.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::local::{spread_gradient, spread_hessian};
use super::membrane::{ElementDerivatives, JointHessian};

type V6 = SVector<f64, 6>;
type V9 = SVector<f64, 9>;
/// An angle as the `(X, Y)` pair of its `atan2(Y, X)`.
pub(crate) type Xy = (f64, f64);
type M6 = SMatrix<f64, 6, 6>;
type M9 = SMatrix<f64, 9, 9>;

/// `[v]×`, the matrix with `[v]× w = v × w`.
#[inline]
fn cross_matrix(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

#[inline]
fn stack(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> V9 {
    V9::from_column_slice(&[a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]])
}

#[inline]
fn add_block(m: &mut M9, bi: usize, bj: usize, block: &Matrix3<f64>) {
    for c in 0..3 {
        for r in 0..3 {
            m[(3 * bi + r, 3 * bj + c)] += block[(r, c)];
        }
    }
}

/// Adds `s I` to block `(bi, bj)` and, if off-diagonal, to `(bj, bi)`.
#[inline]
fn add_identity_pair(m: &mut M9, bi: usize, bj: usize, s: f64) {
    for r in 0..3 {
        m[(3 * bi + r, 3 * bj + r)] += s;
        if bi != bj {
            m[(3 * bj + r, 3 * bi + r)] += s;
        }
    }
}

#[inline]
fn sym_outer(u: &V9, v: &V9) -> M9 {
    let uv = u * v.transpose();
    uv + uv.transpose()
}

/// Edge vectors `(e, a, b)` of a hinge `[x0, x1, x2, x3]`.
#[inline]
fn hinge_vectors(x: &[Vector3<f64>; 4]) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    (x[1] - x[0], x[2] - x[0], x[3] - x[0])
}

/// The `(X, Y)` pair whose `atan2` is the dihedral angle.
#[inline]
fn angle_xy(e: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (f64, f64) {
    let l = e.norm();
    let det = e.dot(&a.cross(b));
    let x = e.dot(a) * e.dot(b) - e.dot(e) * a.dot(b);
    (x, -l * det)
}

/// `atan2(y1, x1) − atan2(y2, x2)` reduced to `(−π, π]` (the difference
/// of two angles as an angle), with one `atan2`: it is the angle of
/// `(x1 x2 + y1 y2, y1 x2 − x1 y2)`.
///
/// Reduced, the bending energy is continuous in the positions everywhere:
/// when a hinge folds flat (`θ = ±π`) the principal value of `θ` jumps by
/// `2π` and an unreduced `θ̄ − θ` with it, a wall that a line search cannot
/// cross. Measured on FAUST `tr_reg_000 → tr_reg_003` (session 7): the
/// interior shape of the `K = 2` geodesic buckles a compressed hinge
/// towards the flat fold and, unreduced, stopped there (line search failed
/// at |∇E| 0.36); reduced, it converges in 14 iterations.
#[inline]
pub(crate) fn angle_difference((x1, y1): Xy, (x2, y2): Xy) -> f64 {
    (y1 * x2 - x1 * y2).atan2(x1 * x2 + y1 * y2)
}

/// The signed dihedral angle `θ ∈ (−π, π]` of the hinge `[x0, x1, x2, x3]`.
#[inline]
pub fn hinge_dihedral_angle(x: &[Vector3<f64>; 4]) -> f64 {
    let (e, a, b) = hinge_vectors(x);
    let (xx, yy) = angle_xy(&e, &a, &b);
    yy.atan2(xx)
}

/// Dihedral angle with its gradient in `(e, a, b)`.
fn angle_gradient(e: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (Xy, V9) {
    let l = e.norm();
    let axb = a.cross(b);
    let det = e.dot(&axb);
    let (p, q, s, ee) = (e.dot(a), e.dot(b), a.dot(b), e.dot(e));
    let x = p * q - ee * s;
    let y = -l * det;
    let r2 = x * x + y * y;
    let (t_x, t_y) = (-y / r2, x / r2);
    // Blockwise: ∇X = (q a + p b − 2 s e, q e − ee b, p e − ee a),
    // ∇Y = −(det ê + |e| a×b, |e| b×e, |e| e×a).
    let ge = (a * q + b * p - e * (2.0 * s)) * t_x - (e * (det / l) + axb * l) * t_y;
    let ga = (e * q - b * ee) * t_x - b.cross(e) * (l * t_y);
    let gb = (e * p - a * ee) * t_x - e.cross(a) * (l * t_y);
    ((x, y), stack(&ge, &ga, &gb))
}

/// Dihedral angle with its gradient and Hessian in `(e, a, b)`.
fn angle_hessian(e: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (Xy, V9, M9) {
    let l = e.norm();
    let det = e.dot(&a.cross(b));
    let (p, q, s, ee) = (e.dot(a), e.dot(b), a.dot(b), e.dot(e));
    let x = p * q - ee * s;
    let y = -l * det;
    let zero = Vector3::zeros();

    // Gradients of the pieces: det[e, a, b], |e|, p = e·a, q = e·b,
    // s = a·b, ee = e·e; then Y = −|e| det and X = p q − ee s.
    let g_det = stack(&a.cross(b), &b.cross(e), &e.cross(a));
    let ehat = e / l;
    let g_l = stack(&ehat, &zero, &zero);
    let g_p = stack(a, e, &zero);
    let g_q = stack(b, &zero, e);
    let g_s = stack(&zero, b, a);
    let g_ee = stack(&(2.0 * e), &zero, &zero);
    let g_y = -(g_l * det + g_det * l);
    let g_x = g_p * q + g_q * p - g_ee * s - g_s * ee;

    // θ = atan2(Y, X)
    let r2 = x * x + y * y;
    let r4 = r2 * r2;
    let (t_x, t_y) = (-y / r2, x / r2);
    let t_xx = 2.0 * x * y / r4;
    let t_xy = (y * y - x * x) / r4;
    let grad = g_x * t_x + g_y * t_y;

    // ∇²θ = θ_XX (∇X∇Xᵀ − ∇Y∇Yᵀ) + θ_XY (∇X∇Yᵀ + ∇Y∇Xᵀ) + θ_X ∇²X + θ_Y ∇²Y,
    // ∇²X = ∇p∇qᵀ + ∇q∇pᵀ − ∇s∇eeᵀ − ∇ee∇sᵀ + (identity blocks),
    // ∇²Y = −(det ∇²|e| + |e| ∇²det + ∇|e|∇detᵀ + ∇det∇|e|ᵀ).
    // All rank-one terms at once as M + Mᵀ with M = Σ_k u_k v_kᵀ.
    let u = SMatrix::<f64, 9, 6>::from_columns(&[
        g_x * (0.5 * t_xx),
        g_y * (-0.5 * t_xx),
        g_x * t_xy,
        g_p * t_x,
        g_s * (-t_x),
        g_l * (-t_y),
    ]);
    let v = SMatrix::<f64, 9, 6>::from_columns(&[g_x, g_y, g_y, g_q, g_ee, g_det]);
    let m = u * v.transpose();
    let mut hess = m + m.transpose();
    // θ_X times the identity blocks of ∇²X.
    add_identity_pair(&mut hess, 0, 1, t_x * q); // q ∇²p
    add_identity_pair(&mut hess, 0, 2, t_x * p); // p ∇²q
    add_identity_pair(&mut hess, 0, 0, -2.0 * t_x * s); // −s ∇²ee
    add_identity_pair(&mut hess, 1, 2, -t_x * ee); // −ee ∇²s
    // θ_Y times −det ∇²|e| (block (e, e)) and −|e| ∇²det (cross blocks:
    // ∂²det/∂e∂a = −[b]×, ∂²det/∂e∂b = [a]×, ∂²det/∂a∂b = −[e]×).
    add_block(
        &mut hess,
        0,
        0,
        &((Matrix3::identity() - ehat * ehat.transpose()) * (-t_y * det / l)),
    );
    let k = -t_y * l;
    let (cb, ca, ce) = (
        cross_matrix(b) * k,
        cross_matrix(a) * k,
        cross_matrix(e) * k,
    );
    add_block(&mut hess, 0, 1, &(-cb));
    add_block(&mut hess, 1, 0, &cb);
    add_block(&mut hess, 0, 2, &ca);
    add_block(&mut hess, 2, 0, &(-ca));
    add_block(&mut hess, 1, 2, &(-ce));
    add_block(&mut hess, 2, 1, &ce);
    ((x, y), grad, hess)
}

/// Area `A = ½ sqrt(d)`, `d = (e·e)(u·u) − (e·u)²`, of the triangle
/// spanned by `e` and `u`, with gradient and Hessian in `(e, u)` (6
/// entries; only these two edge vectors enter):
///
/// ```text
/// ∇d = (2(u·u) e − 2(e·u) u,  2(e·e) u − 2(e·u) e),
/// ∇²d = [[2(u·u) I − 2uuᵀ,  4euᵀ − 2ueᵀ − 2(e·u) I], [·ᵀ,  2(e·e) I − 2eeᵀ]],
/// ∇A = ∇d / (4√d),   ∇²A = ∇²d / (4√d) − ∇d∇dᵀ / (8 d^{3/2}).
/// ```
fn wing_area_hessian(e: &Vector3<f64>, u: &Vector3<f64>) -> (f64, V6, M6) {
    let (ee, uu, eu) = (e.dot(e), u.dot(u), e.dot(u));
    let d = ee * uu - eu * eu;
    let sd = d.sqrt();
    let g_d = V6::from_column_slice(&{
        let (ge, gu) = (
            e * (2.0 * uu) - u * (2.0 * eu),
            u * (2.0 * ee) - e * (2.0 * eu),
        );
        [ge[0], ge[1], ge[2], gu[0], gu[1], gu[2]]
    });
    let c = 0.25 / sd;
    let mut h = g_d * g_d.transpose() * (-0.125 / (sd * d));
    let (see, seu, suu) = (
        (Matrix3::identity() * uu - u * u.transpose()) * (2.0 * c),
        (e * u.transpose() * 4.0 - u * e.transpose() * 2.0 - Matrix3::identity() * (2.0 * eu)) * c,
        (Matrix3::identity() * ee - e * e.transpose()) * (2.0 * c),
    );
    for col in 0..3 {
        for row in 0..3 {
            h[(row, col)] += see[(row, col)];
            h[(row, col + 3)] += seu[(row, col)];
            h[(col + 3, row)] += seu[(row, col)];
            h[(row + 3, col + 3)] += suu[(row, col)];
        }
    }
    (0.5 * sd, g_d * c, h)
}

fn wing_area_gradient(e: &Vector3<f64>, u: &Vector3<f64>, ub: usize) -> (f64, V9) {
    let zero = Vector3::zeros();
    let (ee, uu, eu) = (e.dot(e), u.dot(u), e.dot(u));
    let d = ee * uu - eu * eu;
    let ge = 2.0 * uu * e - 2.0 * eu * u;
    let gu = 2.0 * ee * u - 2.0 * eu * e;
    let g_d = if ub == 1 {
        stack(&ge, &gu, &zero)
    } else {
        stack(&ge, &zero, &gu)
    };
    let sd = d.sqrt();
    (0.5 * sd, g_d * (0.25 / sd))
}

/// `w̄ = 3 |e|² / (A + A')` of a reference hinge, in `(e, a, b)`.
#[inline]
fn weight(e: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let area = 0.5 * (e.cross(a).norm() + b.cross(e).norm());
    3.0 * e.dot(e) / area
}

fn weight_gradient(e: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (f64, V9) {
    let (a1, g1) = wing_area_gradient(e, a, 1);
    let (a2, g2) = wing_area_gradient(e, b, 2);
    let sum = a1 + a2;
    let zero = Vector3::zeros();
    let ee = e.dot(e);
    let g_ee = stack(&(2.0 * e), &zero, &zero);
    let w = 3.0 * ee / sum;
    (w, (g_ee / sum - (g1 + g2) * (ee / (sum * sum))) * 3.0)
}

/// `w̄ = 3 (e·e) / S`, `S = A + A'` the two wing areas, with gradient and
/// Hessian in `(e, a, b)`:
///
/// ```text
/// ∇w̄ = 6 e_E / S − (w̄/S) ∇S,
/// ∇²w̄ = 6 I_EE / S − (∇w̄∇Sᵀ + ∇S∇w̄ᵀ) / S − (w̄/S) ∇²S,
/// ```
///
/// (`e_E`, `I_EE`: in the `e` block only), `∇²S` the two wings' `6x6`
/// Hessians of [`wing_area_hessian`] placed on `(e, a)` and `(e, b)`.
fn weight_hessian(e: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (f64, V9, M9) {
    let (a1, g1, h1) = wing_area_hessian(e, a);
    let (a2, g2, h2) = wing_area_hessian(e, b);
    let sum = a1 + a2;
    let w = 3.0 * e.dot(e) / sum;
    let mut g_s = V9::zeros();
    for r in 0..3 {
        g_s[r] = g1[r] + g2[r];
        g_s[r + 3] = g1[r + 3];
        g_s[r + 6] = g2[r + 3];
    }
    let mut g = g_s * (-w / sum);
    for r in 0..3 {
        g[r] += 6.0 * e[r] / sum;
    }
    let mut h = sym_outer(&g, &g_s) * (-1.0 / sum);
    let k = -w / sum;
    for col in 0..6 {
        // Wing `a` on blocks (e, a) = local 0..6, wing `b` on (e, b) =
        // local 0..3 and 6..9.
        let cb = if col < 3 { col } else { col + 3 };
        for row in 0..6 {
            let rb = if row < 3 { row } else { row + 3 };
            h[(row, col)] += k * h1[(row, col)];
            h[(rb, cb)] += k * h2[(row, col)];
        }
    }
    for r in 0..3 {
        h[(r, r)] += 6.0 / sum;
    }
    (w, g, h)
}

/// The deformed Hessian of `Σ_i (θ̄_i − θ)² w̄_i` in edge vectors from
/// `∇θ`, `∇²θ`, `sum_w = Σ w̄_i` and `sum_delta_w = Σ (θ̄_i − θ) w̄_i`:
/// `2 sum_w ∇θ∇θᵀ − 2 sum_delta_w ∇²θ`.
#[inline]
fn deformed_terms(g: &V9, h: &M9, sum_w: f64, sum_delta_w: f64) -> M9 {
    g * g.transpose() * (2.0 * sum_w) - h * (2.0 * sum_delta_w)
}

/// The reference Hessian of `(θ̄ − θ)² w̄` in edge vectors from `∇θ̄`,
/// `∇²θ̄`, `w̄`, `∇w̄`, `∇²w̄` and `δ = θ̄ − θ`:
/// `2 w̄ ∇θ̄∇θ̄ᵀ + 2 δ (∇θ̄∇w̄ᵀ + ∇w̄∇θ̄ᵀ) + 2 δ w̄ ∇²θ̄ + δ² ∇²w̄`.
#[inline]
fn reference_terms(g: &V9, h: &M9, (w, g_w, h_w): (f64, &V9, &M9), delta: f64) -> M9 {
    g * g.transpose() * (2.0 * w)
        + sym_outer(g, g_w) * (2.0 * delta)
        + h * (2.0 * delta * w)
        + h_w * (delta * delta)
}

/// The unweighted bending energy of one hinge (the material factor `γ` is
/// applied by the caller).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BendingKernel;

impl BendingKernel {
    /// `(θ̄ − θ)² w̄`.
    #[inline]
    pub fn energy(&self, reference: &[Vector3<f64>; 4], deformed: &[Vector3<f64>; 4]) -> f64 {
        let (e, a, b) = hinge_vectors(reference);
        let (xr, yr) = angle_xy(&e, &a, &b);
        let (ed, ad, bd) = hinge_vectors(deformed);
        let (xd, yd) = angle_xy(&ed, &ad, &bd);
        let delta = angle_difference((xr, yr), (xd, yd));
        delta * delta * weight(&e, &a, &b)
    }

    /// `Σ_i (θ̄_i − θ)² w̄_i` for several references sharing the deformed
    /// hinge: the deformed angle's `(X, Y)` pair is computed once and
    /// passed to `sum`, which adds the reference terms.
    #[inline]
    pub(crate) fn energy_from_coefficients(
        &self,
        deformed: &[Vector3<f64>; 4],
        sum: impl FnOnce(Xy) -> f64,
    ) -> f64 {
        let (e, a, b) = hinge_vectors(deformed);
        sum(angle_xy(&e, &a, &b))
    }

    /// The reference quantities `(θ̄, w̄)` of a hinge.
    #[inline]
    pub fn reference_angle_and_weight(&self, reference: &[Vector3<f64>; 4]) -> (f64, f64) {
        let ((x, y), w) = self.reference_xy_and_weight(reference);
        (y.atan2(x), w)
    }

    /// The reference weight `w̄ = |ē|²/D̄` alone.
    #[inline]
    pub(crate) fn reference_weight(&self, reference: &[Vector3<f64>; 4]) -> f64 {
        let (e, a, b) = hinge_vectors(reference);
        weight(&e, &a, &b)
    }

    /// `θ̄` as its `(X, Y)` pair (no `atan2`), and `w̄`.
    #[inline]
    pub(crate) fn reference_xy_and_weight(&self, reference: &[Vector3<f64>; 4]) -> (Xy, f64) {
        let (e, a, b) = hinge_vectors(reference);
        (angle_xy(&e, &a, &b), weight(&e, &a, &b))
    }

    /// `∂W/∂x` (deformed), 12 entries.
    pub fn gradient_deformed(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> SVector<f64, 12> {
        let (xy_ref, w) = self.reference_xy_and_weight(reference);
        let (e, a, b) = hinge_vectors(deformed);
        let (xy, g) = angle_gradient(&e, &a, &b);
        spread_gradient(&(g * (-2.0 * angle_difference(xy_ref, xy) * w)))
    }

    /// `∂W/∂x̄` (reference), 12 entries.
    pub fn gradient_reference(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> SVector<f64, 12> {
        let (e, a, b) = hinge_vectors(reference);
        let (xy_ref, g_tb) = angle_gradient(&e, &a, &b);
        let (w, g_w) = weight_gradient(&e, &a, &b);
        let (ed, ad, bd) = hinge_vectors(deformed);
        let delta = angle_difference(xy_ref, angle_xy(&ed, &ad, &bd));
        spread_gradient(&(g_tb * (2.0 * delta * w) + g_w * (delta * delta)))
    }

    /// The gradient in `y` of `W[previous, y] + W[y, next]` (12 entries):
    /// `∂₂W[previous, y] + ∂₁W[y, next]`, the middle shape's part of a
    /// discrete path's gradient, with `y`'s angle gradient computed once.
    /// With `θ` and `w̄` of `y`, `δ₋ = θ₋ − θ` (previous) and `δ₊ = θ − θ₊`
    /// (next):
    ///
    /// ```text
    /// −2 δ₋ w̄₋ ∇θ + 2 δ₊ w̄ ∇θ + δ₊² ∇w̄.
    /// ```
    pub fn gradient_middle(
        &self,
        previous: &[Vector3<f64>; 4],
        middle: &[Vector3<f64>; 4],
        next: &[Vector3<f64>; 4],
    ) -> SVector<f64, 12> {
        let (e, a, b) = hinge_vectors(middle);
        let (xy, g_t) = angle_gradient(&e, &a, &b);
        let (w, g_w) = weight_gradient(&e, &a, &b);
        let (xy_prev, w_prev) = self.reference_xy_and_weight(previous);
        let (en, an, bn) = hinge_vectors(next);
        let delta_prev = angle_difference(xy_prev, xy);
        let delta_next = angle_difference(xy, angle_xy(&en, &an, &bn));
        spread_gradient(
            &(g_t * (2.0 * (delta_next * w - delta_prev * w_prev))
                + g_w * (delta_next * delta_next)),
        )
    }

    /// `∂W/∂x` (deformed) from the reference-dependent coefficient: for
    /// `W = Σ_i (θ̄_i − θ)² w̄_i` pass `sum_delta_w = Σ (θ̄_i − θ) w̄_i`; the
    /// gradient is `−2 sum_delta_w ∇θ`, with `∇θ` computed once for all
    /// references. `coefficient` receives the deformed angle as its `(X, Y)`
    /// pair (see [`angle_difference`]).
    pub(crate) fn gradient_deformed_from_coefficient(
        &self,
        deformed: &[Vector3<f64>; 4],
        coefficient: impl FnOnce(Xy) -> f64,
    ) -> SVector<f64, 12> {
        let (e, a, b) = hinge_vectors(deformed);
        let (xy, g) = angle_gradient(&e, &a, &b);
        spread_gradient(&(g * (-2.0 * coefficient(xy))))
    }

    /// `∂²W/∂x²` from the two reference-dependent coefficients: for
    /// `W = Σ_i (θ̄_i − θ)² w̄_i` pass `sum_w = Σ w̄_i` and
    /// `sum_delta_w = Σ (θ̄_i − θ) w̄_i`; the Hessian is
    /// `2 sum_w ∇θ∇θᵀ − 2 sum_delta_w ∇²θ`. `coefficients` receives the
    /// deformed angle as its `(X, Y)` pair (see [`angle_difference`]).
    pub(crate) fn hessian_deformed_from_coefficients(
        &self,
        deformed: &[Vector3<f64>; 4],
        coefficients: impl FnOnce(Xy) -> (f64, f64),
    ) -> SMatrix<f64, 12, 12> {
        let (e, a, b) = hinge_vectors(deformed);
        let (xy, g, h) = angle_hessian(&e, &a, &b);
        let (sum_w, sum_delta_w) = coefficients(xy);
        spread_hessian(&deformed_terms(&g, &h, sum_w, sum_delta_w))
    }

    /// The Gauss–Newton part `2 sum_w ∇θ∇θᵀ` of the deformed Hessian of
    /// `Σ_i (θ̄_i − θ)² w̄_i` with `sum_w = Σ w̄_i` (positive semi-definite).
    pub(crate) fn hessian_deformed_gauss_newton(
        &self,
        deformed: &[Vector3<f64>; 4],
        sum_w: f64,
    ) -> SMatrix<f64, 12, 12> {
        let (e, a, b) = hinge_vectors(deformed);
        let (_, g) = angle_gradient(&e, &a, &b);
        spread_hessian(&(g * g.transpose() * (2.0 * sum_w)))
    }

    /// The Gauss–Newton part of the joint Hessian of `(θ̄ − θ)² w̄` in
    /// `(x̄, x)`: `2 w̄ ∇(θ̄ − θ) ∇(θ̄ − θ)ᵀ` with `∇(θ̄ − θ) = [∇θ̄; −∇θ]`
    /// (rank one, positive semi-definite). It drops the curvature terms in
    /// `θ̄ − θ` and the derivatives of `w̄`, so it is exact where the
    /// deformed angle equals the reference one.
    pub fn hessian_joint_gauss_newton(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> JointHessian<12> {
        let (e, a, b) = hinge_vectors(reference);
        let (_, g_ref) = angle_gradient(&e, &a, &b);
        let w = weight(&e, &a, &b);
        let (ed, ad, bd) = hinge_vectors(deformed);
        let (_, g) = angle_gradient(&ed, &ad, &bd);
        JointHessian {
            reference: spread_hessian(&(g_ref * g_ref.transpose() * (2.0 * w))),
            deformed: spread_hessian(&(g * g.transpose() * (2.0 * w))),
            mixed: spread_hessian(&(g_ref * g.transpose() * (-2.0 * w))),
        }
    }

    /// `∂²W/∂x²` (deformed, symmetric 12x12).
    pub fn hessian_deformed(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> SMatrix<f64, 12, 12> {
        let (xy_ref, w) = self.reference_xy_and_weight(reference);
        self.hessian_deformed_from_coefficients(deformed, |xy| {
            (w, angle_difference(xy_ref, xy) * w)
        })
    }

    /// `∂²W/∂x̄²` (reference, symmetric 12x12):
    /// `2 w̄ ∇θ̄∇θ̄ᵀ + 2 δ (∇θ̄∇w̄ᵀ + ∇w̄∇θ̄ᵀ) + 2 δ w̄ ∇²θ̄ + δ² ∇²w̄` with
    /// `δ = θ̄ − θ`. Only the deformed angle enters, not its derivatives
    /// (this block was taken from [`Self::evaluate_all`] before, which
    /// computes them: the FAUST `∂₁²W` assembly took 47 ms single-threaded
    /// then, 27 ms with this and the `6x6` wing Hessians).
    pub fn hessian_reference(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> SMatrix<f64, 12, 12> {
        let (e, a, b) = hinge_vectors(reference);
        let (xy_ref, g_tb, h_tb) = angle_hessian(&e, &a, &b);
        let (w, g_w, h_w) = weight_hessian(&e, &a, &b);
        let (ed, ad, bd) = hinge_vectors(deformed);
        let delta = angle_difference(xy_ref, angle_xy(&ed, &ad, &bd));
        spread_hessian(&reference_terms(&g_tb, &h_tb, (w, &g_w, &h_w), delta))
    }

    /// The Hessian in `y` of `W[previous, y] + W[y, next]`: the middle
    /// shape's diagonal block of a discrete path's Hessian, `∂₂²W` of the
    /// segment before it plus `∂₁²W` of the one after it, with `y`'s angle
    /// and weight derivatives computed once. With `θ` and `w̄` of `y`,
    /// `δ₋ = θ₋ − θ` (previous) and `δ₊ = θ − θ₊` (next), the deformed
    /// Hessian's terms plus the reference Hessian's:
    ///
    /// ```text
    /// 2 w̄₋ ∇θ∇θᵀ − 2 δ₋ w̄₋ ∇²θ + 2 w̄ ∇θ∇θᵀ + 2 δ₊ (∇θ∇w̄ᵀ + ∇w̄∇θᵀ) + 2 δ₊ w̄ ∇²θ + δ₊² ∇²w̄.
    /// ```
    pub fn hessian_middle(
        &self,
        previous: &[Vector3<f64>; 4],
        middle: &[Vector3<f64>; 4],
        next: &[Vector3<f64>; 4],
    ) -> SMatrix<f64, 12, 12> {
        let (e, a, b) = hinge_vectors(middle);
        let (xy, g_t, h_t) = angle_hessian(&e, &a, &b);
        let (w, g_w, h_w) = weight_hessian(&e, &a, &b);
        let (xy_prev, w_prev) = self.reference_xy_and_weight(previous);
        let (en, an, bn) = hinge_vectors(next);
        let delta_prev = angle_difference(xy_prev, xy);
        let delta_next = angle_difference(xy, angle_xy(&en, &an, &bn));
        let h = deformed_terms(&g_t, &h_t, w_prev, delta_prev * w_prev)
            + reference_terms(&g_t, &h_t, (w, &g_w, &h_w), delta_next);
        spread_hessian(&h)
    }

    /// `∂²W/∂x̄∂x`: rows reference, columns deformed.
    pub fn hessian_mixed(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> SMatrix<f64, 12, 12> {
        let (e, a, b) = hinge_vectors(reference);
        let (xy_ref, g_tb) = angle_gradient(&e, &a, &b);
        let (w, g_w) = weight_gradient(&e, &a, &b);
        let (ed, ad, bd) = hinge_vectors(deformed);
        let (xy, g_t) = angle_gradient(&ed, &ad, &bd);
        let delta = angle_difference(xy_ref, xy);
        // ∂/∂x̄ of (−2 δ w̄ ∇θ) = −2 (w̄ ∇θ̄ + δ ∇w̄) ∇θᵀ
        let h9 = (g_tb * w + g_w * delta) * g_t.transpose() * -2.0;
        spread_hessian(&h9)
    }

    /// Value, both gradients and all three Hessians.
    pub fn evaluate_all(
        &self,
        reference: &[Vector3<f64>; 4],
        deformed: &[Vector3<f64>; 4],
    ) -> ElementDerivatives<12> {
        let (e, a, b) = hinge_vectors(reference);
        let (xy_ref, g_tb, h_tb) = angle_hessian(&e, &a, &b);
        let (w, g_w, h_w) = weight_hessian(&e, &a, &b);
        let (ed, ad, bd) = hinge_vectors(deformed);
        let (xy, g_t, h_t) = angle_hessian(&ed, &ad, &bd);
        let delta = angle_difference(xy_ref, xy);
        let gd = g_t * (-2.0 * delta * w);
        let gr = g_tb * (2.0 * delta * w) + g_w * (delta * delta);
        let hd = deformed_terms(&g_t, &h_t, w, delta * w);
        let hr = reference_terms(&g_tb, &h_tb, (w, &g_w, &h_w), delta);
        let hm = (g_tb * w + g_w * delta) * g_t.transpose() * -2.0;
        ElementDerivatives {
            value: delta * delta * w,
            grad_deformed: spread_gradient(&gd),
            grad_reference: spread_gradient(&gr),
            hess_deformed: spread_hessian(&hd),
            hess_reference: spread_hessian(&hr),
            hess_mixed: spread_hessian(&hm),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::angle_difference;

    #[test]
    fn one_atan2_difference_equals_the_reduced_difference_of_two() {
        use std::f64::consts::{PI, TAU};
        let mut angles: Vec<f64> = (0..200).map(|k| -3.1 + k as f64 * 0.031).collect();
        angles.extend([PI, -PI + 1e-15, 0.0, 1e-300]);
        let points: Vec<(f64, f64)> = angles
            .iter()
            .flat_map(|&a| [(a.cos(), a.sin()), (3.7 * a.cos(), 3.7 * a.sin())])
            .chain([
                (-1.0, 0.0),
                (-1.0, -0.0),
                (1.0, -0.0),
                (0.0, 1.0),
                (-0.0, -1.0),
            ])
            .collect();
        for &p in &points {
            for &q in &points {
                let fast = angle_difference(p, q);
                assert!((-PI..=PI).contains(&fast), "{p:?} {q:?}: {fast}");
                // Equal to the plain difference modulo 2π (compared on the
                // circle, so ±π agree).
                let exact = p.1.atan2(p.0) - q.1.atan2(q.0);
                let off = (exact - fast).rem_euclid(TAU);
                assert!(off.min(TAU - off) < 1e-12, "{p:?} {q:?}: {exact} vs {fast}");
            }
        }
    }
}
