//! Per-face membrane kernel (paper eq. 7).
//!
//! # Formula
//! For a face with corners `q0, q1, q2` (deformed) and `q̄0, q̄1, q̄2`
//! (reference), edge vectors `e1 = q1 - q0`, `e2 = q2 - q0` and the first
//! fundamental forms `G = [e1 e2]ᵀ[e1 e2]`, `Ḡ` likewise,
//!
//! ```text
//! W_T = |T̄| ( μ/2 tr(Ḡ⁻¹G) + λ/4 det(Ḡ⁻¹G) − (μ/2 + λ/4) log det(Ḡ⁻¹G) − μ − λ/4 ),
//! |T̄| = ½ sqrt(det Ḡ).
//! ```
//!
//! Units: length² (an integrated density). Zero for `G = Ḡ`, `+∞` when the
//! deformed face has zero area.
//!
//! # Local DOF order
//! `[q0x, q0y, q0z, q1x, q1y, q1z, q2x, q2y, q2z]` for both shapes. The mixed
//! block has reference DOFs as rows and deformed DOFs as columns:
//! `H_mixed[a, b] = ∂²W / ∂q̄_a ∂q_b`.
//!
//! # Derivation
//! With `g = (G11, G12, G22)`, `ḡ` likewise, write `t = tr(adj(Ḡ) G) =
//! ḡ22 g11 − 2 ḡ12 g12 + ḡ11 g22`, `d = det G`, `d̄ = det Ḡ`, `s = sqrt(d̄)`,
//! `ℓ = ln d − ln d̄`. Then
//! `W = μ t/(4s) + λ d/(8s) − c s ℓ − k s`, `c = μ/4 + λ/8`, `k = μ/2 + λ/8`.
//! Its partial derivatives in `(t, d, d̄)` are
//!
//! ```text
//! W_t  = μ/(4s)                W_d  = λ/(8s) − c s/d
//! W_d̄  = −μt/(8s³) − λd/(16s³) − cℓ/(2s) + c/s − k/(2s)
//! W_tt = W_td = 0              W_td̄ = −μ/(8s³)
//! W_dd = c s/d²                W_dd̄ = −λ/(16s³) − c/(2sd)
//! W_d̄d̄ = 3μt/(16s⁵) + 3λd/(32s⁵) + cℓ/(4s³) + k/(4s³)
//! ```
//!
//! With `α = (g22, −2g12, g11)`, `ᾱ` likewise and `K = [[0,0,1],[0,−2,0],[1,0,0]]`:
//! `∇_g t = ᾱ`, `∇_ḡ t = α`, `∇_g d = α`, `∇_ḡ d̄ = ᾱ`, `∂²t/∂ḡ∂g = ∂²d/∂g² =
//! ∂²d̄/∂ḡ² = K`. Hence
//!
//! ```text
//! W_g  = W_t ᾱ + W_d α                 W_ḡ  = W_t α + W_d̄ ᾱ
//! W_gg = W_dd ααᵀ + W_d K
//! W_ḡḡ = W_d̄d̄ ᾱᾱᵀ + W_td̄ (αᾱᵀ + ᾱαᵀ) + W_d̄ K
//! W_ḡg = W_td̄ ᾱᾱᵀ + W_dd̄ ᾱαᵀ + W_t K
//! ```
//!
//! Finally `g(e1, e2) = (e1·e1, e1·e2, e2·e2)` has Jacobian rows
//! `[2e1ᵀ 0], [e2ᵀ e1ᵀ], [0 2e2ᵀ]` and `Σ_k w_k ∇²g_k = [[2w1 I, w2 I], [w2 I, 2w3 I]]`;
//! edge vectors are spread to vertices by the (private) `kernels::local` helpers.

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector3};

use super::local::{spread_gradient, spread_hessian};
use super::psd::{project_psd_2, project_psd_6};

/// 3x6 Jacobian of `g = (e1·e1, e1·e2, e2·e2)` with respect to `[e1, e2]`.
type MetricJacobian = SMatrix<f64, 3, 6>;

/// The three entries `(G11, G12, G22)` of a triangle's first fundamental form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceMetric {
    /// Edge vector `q1 - q0`.
    pub e1: Vector3<f64>,
    /// Edge vector `q2 - q0`.
    pub e2: Vector3<f64>,
    /// `(e1·e1, e1·e2, e2·e2)`.
    pub g: Vector3<f64>,
}

impl FaceMetric {
    /// The metric of the triangle `[q0, q1, q2]`.
    #[inline]
    pub fn new(q: &[Vector3<f64>; 3]) -> Self {
        let e1 = q[1] - q[0];
        let e2 = q[2] - q[0];
        Self {
            e1,
            e2,
            g: Vector3::new(e1.dot(&e1), e1.dot(&e2), e2.dot(&e2)),
        }
    }

    /// `det G = |e1 × e2|²`, i.e. four times the squared area.
    #[inline]
    pub fn det(&self) -> f64 {
        self.g[0] * self.g[2] - self.g[1] * self.g[1]
    }

    /// True when the triangle is numerically flat: `det G <= ε g11 g22`,
    /// i.e. the sine of the angle at `q0` is below about `1.5e-8`, or when
    /// an edge has zero length.
    #[inline]
    pub fn is_degenerate(&self) -> bool {
        let d = self.det();
        let threshold = f64::EPSILON * self.g[0] * self.g[2];
        !d.is_finite() || d <= threshold || threshold.is_nan()
    }

    /// `Jᵀ w`: a gradient `w` in `g` taken to the edge vectors `[e1, e2]`.
    #[inline]
    fn pull_back(&self, w: &Vector3<f64>) -> SVector<f64, 6> {
        self.jacobian().transpose() * w
    }

    fn jacobian(&self) -> MetricJacobian {
        let mut j = MetricJacobian::zeros();
        for c in 0..3 {
            j[(0, c)] = 2.0 * self.e1[c];
            j[(1, c)] = self.e2[c];
            j[(1, c + 3)] = self.e1[c];
            j[(2, c + 3)] = 2.0 * self.e2[c];
        }
        j
    }
}

/// `α = (g22, −2 g12, g11)`, the gradient of `det` at `g`.
#[inline]
fn adjugate_vector(g: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(g[2], -2.0 * g[1], g[0])
}

/// `K`, the (constant) Hessian of `det` in `(g11, g12, g22)`.
#[inline]
fn det_hessian() -> Matrix3<f64> {
    Matrix3::new(0.0, 0.0, 1.0, 0.0, -2.0, 0.0, 1.0, 0.0, 0.0)
}

/// Edge-vector gradient `Jᵀ w` and Hessian `Jᵀ W J + Σ_k w_k ∇²g_k` of a
/// function of the metric with gradient `w` and Hessian `w2` in `g`.
#[inline]
fn metric_chain(
    m: &FaceMetric,
    w: &Vector3<f64>,
    w2: &Matrix3<f64>,
) -> (SVector<f64, 6>, SMatrix<f64, 6, 6>) {
    let j = m.jacobian();
    let grad = m.pull_back(w);
    let mut hess = j.transpose() * w2 * j;
    add_metric_constant(&mut hess, &metric_constant(w));
    (grad, hess)
}

/// The 2x2 factor `C = [[2w₀, w₁], [w₁, 2w₂]]` of the constant part
/// `Σ_k w_k ∇²g_k = C ⊗ I₃` of a metric function's edge-space Hessian.
#[inline]
fn metric_constant(w: &Vector3<f64>) -> Matrix2<f64> {
    Matrix2::new(2.0 * w[0], w[1], w[1], 2.0 * w[2])
}

/// Adds `C ⊗ I₃` to an edge-space Hessian in `[e1, e2]`.
#[inline]
fn add_metric_constant(hess: &mut SMatrix<f64, 6, 6>, c: &Matrix2<f64>) {
    for i in 0..3 {
        hess[(i, i)] += c[(0, 0)];
        hess[(i + 3, i + 3)] += c[(1, 1)];
        hess[(i, i + 3)] += c[(0, 1)];
        hess[(i + 3, i)] += c[(1, 0)];
    }
}

/// Whether the edge-space Hessian `Jᵀ w2 J + Σ_k w_k ∇²g_k` of
/// [`metric_chain`] is positive semi-definite by a sufficient test that needs
/// no eigenvalues: `w2` positive definite (3x3 Cholesky) and the constant
/// part `Σ_k w_k ∇²g_k = [[2w₀, w₁], [w₁, 2w₂]] ⊗ I₃` positive definite
/// (`w₀ > 0`, `4 w₀ w₂ > w₁²`). The sum of two PSD terms is PSD, and so is
/// the 9x9 Hessian spread from it; `false` says nothing.
#[inline]
pub(crate) fn metric_hessian_is_psd(w: &Vector3<f64>, w2: &Matrix3<f64>) -> bool {
    w[0] > 0.0 && 4.0 * w[0] * w[2] > w[1] * w[1] && w2.cholesky().is_some()
}

/// Derivatives of the membrane density in the metric entries `(ḡ, g)`.
#[derive(Debug, Clone, Copy)]
struct MetricDerivatives {
    value: f64,
    /// `∂W/∂g`.
    g: Vector3<f64>,
    /// `∂W/∂ḡ`.
    gbar: Vector3<f64>,
    /// `∂²W/∂g²`.
    gg: Matrix3<f64>,
    /// `∂²W/∂ḡ²`.
    gbar_gbar: Matrix3<f64>,
    /// `∂²W/∂ḡ∂g` (rows ḡ, columns g).
    gbar_g: Matrix3<f64>,
}

/// The membrane material: Lamé-like constants `μ` and `λ` (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MembraneKernel {
    /// Shear weight `μ`.
    pub mu: f64,
    /// Area weight `λ`.
    pub lambda: f64,
}

/// Scalars shared by every evaluation: `t`, `d`, `s = sqrt(d̄)`, `ℓ`.
struct Invariants {
    t: f64,
    d: f64,
    s: f64,
    log_ratio: f64,
}

impl Invariants {
    /// `(W_t, W_d)`: the first partials that every deformed-side
    /// derivative needs.
    #[inline]
    fn first_partials(&self, k: &MembraneKernel) -> (f64, f64) {
        (
            k.mu / (4.0 * self.s),
            k.lambda / (8.0 * self.s) - k.c() * self.s / self.d,
        )
    }

    /// `W_d̄ = ∂W/∂d̄` at fixed `t` and `d` (`d̄ = det ḡ`, `s = √d̄`):
    /// with `W_t`, the reference side's metric gradient is
    /// `∂W/∂ḡ = W_t α + W_d̄ ᾱ`.
    #[inline]
    fn reference_partial(&self, k: &MembraneKernel) -> f64 {
        let (mu, lambda, c) = (k.mu, k.lambda, k.c());
        let (t, d, s, l) = (self.t, self.d, self.s, self.log_ratio);
        let s3 = s * s * s;
        -mu * t / (8.0 * s3) - lambda * d / (16.0 * s3) - c * l / (2.0 * s) + c / s
            - k.k() / (2.0 * s)
    }

    #[inline]
    fn new(gbar: &Vector3<f64>, g: &Vector3<f64>) -> Self {
        let t = gbar[2] * g[0] - 2.0 * gbar[1] * g[1] + gbar[0] * g[2];
        let d = g[0] * g[2] - g[1] * g[1];
        let dbar = gbar[0] * gbar[2] - gbar[1] * gbar[1];
        Self {
            t,
            d,
            s: dbar.sqrt(),
            log_ratio: (d / dbar).ln(),
        }
    }
}

impl MembraneKernel {
    #[inline]
    fn c(&self) -> f64 {
        0.25 * self.mu + 0.125 * self.lambda
    }

    #[inline]
    fn k(&self) -> f64 {
        0.5 * self.mu + 0.125 * self.lambda
    }

    /// The energy as a function of the two metrics (`+∞` if `det g = 0`).
    #[inline]
    pub fn energy_from_metrics(&self, gbar: &Vector3<f64>, g: &Vector3<f64>) -> f64 {
        let v = Invariants::new(gbar, g);
        if v.d <= 0.0 {
            return f64::INFINITY;
        }
        self.mu * v.t / (4.0 * v.s) + self.lambda * v.d / (8.0 * v.s)
            - self.c() * v.s * v.log_ratio
            - self.k() * v.s
    }

    /// The energy `W_T` of one face.
    #[inline]
    pub fn energy(&self, reference: &[Vector3<f64>; 3], deformed: &[Vector3<f64>; 3]) -> f64 {
        self.energy_from_metrics(&FaceMetric::new(reference).g, &FaceMetric::new(deformed).g)
    }

    /// `∂W/∂g = W_t ᾱ + W_d α`.
    #[inline]
    fn deformed_metric_gradient(
        &self,
        v: &Invariants,
        gbar: &Vector3<f64>,
        g: &Vector3<f64>,
    ) -> Vector3<f64> {
        let (w_t, w_d) = v.first_partials(self);
        adjugate_vector(gbar) * w_t + adjugate_vector(g) * w_d
    }

    /// `∂W/∂g` and `∂²W/∂g²` only (what the deformed-side derivatives and
    /// the multi-reference Hessian sum need).
    #[inline]
    pub(crate) fn deformed_metric_derivatives(
        &self,
        gbar: &Vector3<f64>,
        g: &Vector3<f64>,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let v = Invariants::new(gbar, g);
        let (_, w_d) = v.first_partials(self);
        let w_dd = self.c() * v.s / (v.d * v.d);
        let alpha = adjugate_vector(g);
        let hess = alpha * alpha.transpose() * w_dd + det_hessian() * w_d;
        (self.deformed_metric_gradient(&v, gbar, g), hess)
    }

    fn metric_derivatives(&self, gbar: &Vector3<f64>, g: &Vector3<f64>) -> MetricDerivatives {
        let v = Invariants::new(gbar, g);
        let (mu, lambda, c, k) = (self.mu, self.lambda, self.c(), self.k());
        let (t, d, s, l) = (v.t, v.d, v.s, v.log_ratio);
        let s3 = s * s * s;
        let s5 = s3 * s * s;
        let (w_t, w_d) = v.first_partials(self);
        let w_db = v.reference_partial(self);
        let w_tdb = -mu / (8.0 * s3);
        let w_dd = c * s / (d * d);
        let w_ddb = -lambda / (16.0 * s3) - c / (2.0 * s * d);
        let w_dbdb = 3.0 * mu * t / (16.0 * s5)
            + 3.0 * lambda * d / (32.0 * s5)
            + c * l / (4.0 * s3)
            + k / (4.0 * s3);
        let alpha = adjugate_vector(g);
        let ab = adjugate_vector(gbar);
        let kk = det_hessian();
        MetricDerivatives {
            value: mu * t / (4.0 * s) + lambda * d / (8.0 * s) - c * s * l - k * s,
            g: self.deformed_metric_gradient(&v, gbar, g),
            gbar: alpha * w_t + ab * w_db,
            gg: alpha * alpha.transpose() * w_dd + kk * w_d,
            gbar_gbar: ab * ab.transpose() * w_dbdb
                + (alpha * ab.transpose() + ab * alpha.transpose()) * w_tdb
                + kk * w_db,
            gbar_g: ab * ab.transpose() * w_tdb + ab * alpha.transpose() * w_ddb + kk * w_t,
        }
    }

    /// `∂W/∂q` (deformed), 9 entries in local DOF order.
    pub fn gradient_deformed(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> SVector<f64, 9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let v = Invariants::new(&mb.g, &m.g);
        spread_gradient(&m.pull_back(&self.deformed_metric_gradient(&v, &mb.g, &m.g)))
    }

    /// `∂W/∂g` alone (the multi-reference gradient sum adds these up).
    #[inline]
    pub(crate) fn deformed_metric_gradient_only(
        &self,
        gbar: &Vector3<f64>,
        g: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.deformed_metric_gradient(&Invariants::new(gbar, g), gbar, g)
    }

    /// `∂W/∂q` (deformed) from a given metric gradient `w = ∂W/∂g`
    /// (possibly summed over several reference shapes).
    #[inline]
    pub(crate) fn gradient_deformed_from_metric_gradient(
        &self,
        m: &FaceMetric,
        w: &Vector3<f64>,
    ) -> SVector<f64, 9> {
        spread_gradient(&m.pull_back(w))
    }

    /// The gradient in `q` of `W[previous, q] + W[q, next]` (9 entries in
    /// local DOF order): `∂₂W[previous, q] + ∂₁W[q, next]`, the middle
    /// shape's part of a discrete path's gradient. Both terms are
    /// functions of `q`'s metric `g`, so their metric gradients (`∂W/∂g` of
    /// the first, `∂W/∂ḡ` of the second) are added before one chain rule
    /// to the vertices, and `q`'s metric is computed once.
    pub fn gradient_middle(
        &self,
        previous: &[Vector3<f64>; 3],
        middle: &[Vector3<f64>; 3],
        next: &[Vector3<f64>; 3],
    ) -> SVector<f64, 9> {
        let (mp, m, mn) = (
            FaceMetric::new(previous),
            FaceMetric::new(middle),
            FaceMetric::new(next),
        );
        let before = self.deformed_metric_gradient(&Invariants::new(&mp.g, &m.g), &mp.g, &m.g);
        let v = Invariants::new(&m.g, &mn.g);
        let (w_t, _) = v.first_partials(self);
        let after =
            adjugate_vector(&mn.g) * w_t + adjugate_vector(&m.g) * v.reference_partial(self);
        spread_gradient(&m.pull_back(&(before + after)))
    }

    /// `∂W/∂q̄` (reference), 9 entries in local DOF order.
    pub fn gradient_reference(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> SVector<f64, 9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let md = self.metric_derivatives(&mb.g, &m.g);
        spread_gradient(&mb.pull_back(&md.gbar))
    }

    /// `∂²W/∂q²` (deformed, symmetric 9x9).
    pub fn hessian_deformed(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> SMatrix<f64, 9, 9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let (w, w2) = self.deformed_metric_derivatives(&mb.g, &m.g);
        self.hessian_deformed_from_metric_derivatives(&m, &w, &w2)
    }

    /// The deformed Hessian from given metric derivatives `w = ∂W/∂g`,
    /// `w2 = ∂²W/∂g²` (possibly summed over several reference shapes).
    #[inline]
    pub(crate) fn hessian_deformed_from_metric_derivatives(
        &self,
        m: &FaceMetric,
        w: &Vector3<f64>,
        w2: &Matrix3<f64>,
    ) -> SMatrix<f64, 9, 9> {
        let (_, h) = metric_chain(m, w, w2);
        spread_hessian(&h)
    }

    /// `∂²W/∂q̄²` (reference, symmetric 9x9).
    pub fn hessian_reference(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> SMatrix<f64, 9, 9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let md = self.metric_derivatives(&mb.g, &m.g);
        let (_, h) = metric_chain(&mb, &md.gbar, &md.gbar_gbar);
        spread_hessian(&h)
    }

    /// The Hessian in `q` of `W[previous, q] + W[q, next]` (symmetric 9x9):
    /// the middle shape's diagonal block of a discrete path's Hessian. Both
    /// terms are functions of `q`'s metric `g`, so their metric gradients
    /// and Hessians (`∂W/∂g` of the first, `∂W/∂ḡ` of the second) are added
    /// before one chain rule to the vertices.
    pub fn hessian_middle(
        &self,
        previous: &[Vector3<f64>; 3],
        middle: &[Vector3<f64>; 3],
        next: &[Vector3<f64>; 3],
    ) -> SMatrix<f64, 9, 9> {
        let m = FaceMetric::new(middle);
        let (w, w2) = self.deformed_metric_derivatives(&FaceMetric::new(previous).g, &m.g);
        let after = self.metric_derivatives(&m.g, &FaceMetric::new(next).g);
        let (_, h) = metric_chain(&m, &(w + after.gbar), &(w2 + after.gbar_gbar));
        spread_hessian(&h)
    }

    /// `∂²W/∂q̄∂q`: rows reference DOFs, columns deformed DOFs (not symmetric).
    pub fn hessian_mixed(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> SMatrix<f64, 9, 9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let md = self.metric_derivatives(&mb.g, &m.g);
        let h = mb.jacobian().transpose() * md.gbar_g * m.jacobian();
        spread_hessian(&h)
    }

    /// A positive semi-definite stand-in for the joint Hessian of `W_T` in
    /// `(q̄, q)` (18x18, returned as its three 9x9 blocks), for projected
    /// Newton steps on problems where both shapes move (discrete
    /// geodesics).
    ///
    /// The exact joint Hessian in edge vectors is `Jᵀ M J + diag(C̄, C) ⊗ I₃`
    /// with `J = diag(J̄, J)` the metric Jacobians, `M` the 6x6 Hessian of
    /// `W` in `(ḡ, g)` and `C̄`, `C` the 2x2 constant-part factors of
    /// `∂W/∂ḡ`, `∂W/∂g` (`metric_constant`). The stand-in projects `M`
    /// (6x6 eigenvalues) and `C̄`, `C` (2x2) onto the PSD cone separately:
    /// a sum of PSD terms, so PSD, and exact wherever the three are PSD
    /// already — in particular for `q = q̄` up to a rigid motion, where
    /// `W` has its minimum in `(ḡ, g)` and both metric gradients vanish.
    pub fn hessian_joint_projected(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> JointHessian<9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let md = self.metric_derivatives(&mb.g, &m.g);
        let mut joint = SMatrix::<f64, 6, 6>::zeros();
        joint.fixed_view_mut::<3, 3>(0, 0).copy_from(&md.gbar_gbar);
        joint.fixed_view_mut::<3, 3>(0, 3).copy_from(&md.gbar_g);
        joint
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&md.gbar_g.transpose());
        joint.fixed_view_mut::<3, 3>(3, 3).copy_from(&md.gg);
        let p = if joint.cholesky().is_some() {
            joint
        } else {
            project_psd_6(&(0.5 * (joint + joint.transpose())))
        };
        let (jb, j) = (mb.jacobian(), m.jacobian());
        let mut rr = jb.transpose() * p.fixed_view::<3, 3>(0, 0) * jb;
        add_metric_constant(&mut rr, &project_psd_2(&metric_constant(&md.gbar)));
        let mut dd = j.transpose() * p.fixed_view::<3, 3>(3, 3) * j;
        add_metric_constant(&mut dd, &project_psd_2(&metric_constant(&md.g)));
        let rd = jb.transpose() * p.fixed_view::<3, 3>(0, 3) * j;
        JointHessian {
            reference: spread_hessian(&rr),
            deformed: spread_hessian(&dd),
            mixed: spread_hessian(&rd),
        }
    }

    /// Everything at once: value, both gradients and all three Hessians.
    pub fn evaluate_all(
        &self,
        reference: &[Vector3<f64>; 3],
        deformed: &[Vector3<f64>; 3],
    ) -> ElementDerivatives<9> {
        let (mb, m) = (FaceMetric::new(reference), FaceMetric::new(deformed));
        let md = self.metric_derivatives(&mb.g, &m.g);
        let (gd, hd) = metric_chain(&m, &md.g, &md.gg);
        let (gr, hr) = metric_chain(&mb, &md.gbar, &md.gbar_gbar);
        let hm = mb.jacobian().transpose() * md.gbar_g * m.jacobian();
        ElementDerivatives {
            value: md.value,
            grad_deformed: spread_gradient(&gd),
            grad_reference: spread_gradient(&gr),
            hess_deformed: spread_hessian(&hd),
            hess_reference: spread_hessian(&hr),
            hess_mixed: spread_hessian(&hm),
        }
    }
}

/// The three blocks of a symmetric `2N x 2N` Hessian in `(reference,
/// deformed)` of one element with `N` local DOFs per shape: `[[reference,
/// mixed], [mixedᵀ, deformed]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct JointHessian<const N: usize> {
    /// The reference–reference block.
    pub reference: SMatrix<f64, N, N>,
    /// The deformed–deformed block.
    pub deformed: SMatrix<f64, N, N>,
    /// The reference–deformed block: rows reference, columns deformed.
    pub mixed: SMatrix<f64, N, N>,
}

/// Value and all derivatives of one element with `N` local DOFs.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementDerivatives<const N: usize> {
    /// The element energy.
    pub value: f64,
    /// `∂₂W` (deformed).
    pub grad_deformed: SVector<f64, N>,
    /// `∂₁W` (reference).
    pub grad_reference: SVector<f64, N>,
    /// `∂₂²W`.
    pub hess_deformed: SMatrix<f64, N, N>,
    /// `∂₁²W`.
    pub hess_reference: SMatrix<f64, N, N>,
    /// `∂₁∂₂W`, rows reference, columns deformed.
    pub hess_mixed: SMatrix<f64, N, N>,
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, Vector3};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    use super::{FaceMetric, metric_chain, metric_hessian_is_psd};
    use crate::kernels::local::spread_hessian;

    /// The eigenvalue-free PSD test never accepts an indefinite Hessian, and
    /// accepts a fair share of random cases (so it is tested at all).
    #[test]
    fn metric_hessian_psd_test_accepts_only_psd_hessians() {
        let mut rng = StdRng::seed_from_u64(7);
        let mut accepted = 0;
        for _ in 0..2000 {
            let q = [(); 3].map(|_| Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)));
            let m = FaceMetric::new(&q);
            let w = Vector3::from_fn(|_, _| rng.random_range(-0.3..1.0));
            let a = Matrix3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let w2 =
                a * a.transpose() + Matrix3::from_diagonal_element(rng.random_range(-0.5..0.5));
            if !metric_hessian_is_psd(&w, &w2) {
                continue;
            }
            accepted += 1;
            let h: nalgebra::SMatrix<f64, 9, 9> = spread_hessian(&metric_chain(&m, &w, &w2).1);
            let min = h.symmetric_eigen().eigenvalues.min();
            assert!(min >= -1e-12 * h.norm(), "accepted, min eigenvalue {min}");
        }
        assert!(accepted > 200, "accepted only {accepted} of 2000");
    }
}
