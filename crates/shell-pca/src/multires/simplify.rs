//! Groupwise simplification: one sequence of half-edge collapses for all
//! shapes of a set, so the coarse meshes share one connectivity.
//!
//! A half-edge collapse `a → b` removes vertex `a` and the one or two faces
//! on edge `ab`, and reconnects `a`'s other faces to `b`; `b` keeps its
//! position in every shape, so a coarse shape is the fine shape restricted
//! to the kept vertices (no new positions are invented).
//!
//! **Cost** of `a → b`: the quadric error (Garland–Heckbert) summed over
//! the shapes, `Σ_i [b_i; 1]ᵀ (Q_i(a) + Q_i(b)) [b_i; 1]`, where `Q_i(v)`
//! accumulates the area-weighted plane quadrics of the faces around `v` in
//! shape `i` (units length⁴), plus boundary-preserving planes through each
//! boundary edge, plus `10⁻³ Σ_i |a_i − b_i|² Ā` (`Ā` the mean face area)
//! so that flat regions, where every plane quadric vanishes, are thinned
//! uniformly by edge length. After a collapse `Q_i(b) += Q_i(a)`.
//!
//! **Validity**, checked when a collapse is taken (lazily, from a priority
//! queue): the edge is a boundary edge when `a` is on the boundary (the
//! boundary is never pinched); the link condition (the common neighbours of
//! `a` and `b` are exactly the vertices opposite `ab`), which keeps the
//! mesh a manifold; and in *every* shape each reconnected face keeps its
//! orientation within `max_normal_turn` and a shape quality `4√3 |T| / Σ|e|²`
//! of at least `min(min_quality, its quality before)`, so no face flips and
//! no new sliver appears in any shape.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use nalgebra::{Matrix4, Vector3, Vector4};

use super::MultiresError;

/// Thresholds of [`simplify_groupwise`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimplifyOptions {
    /// Stop at this many vertices (or when no valid collapse is left).
    pub target_vertices: usize,
    /// Largest turn of a reconnected face's normal in any shape (radians).
    pub max_normal_turn: f64,
    /// Reconnected faces must keep at least this quality (or their own
    /// quality before, if lower), `4√3 |T| / Σ|e|²` (1 for equilateral).
    pub min_quality: f64,
}

impl SimplifyOptions {
    /// Defaults for a target vertex count: normals may turn by up to 60°,
    /// quality at least 0.2.
    pub fn to_vertices(target_vertices: usize) -> Self {
        Self {
            target_vertices,
            max_normal_turn: 60f64.to_radians(),
            min_quality: 0.2,
        }
    }
}

/// A coarse level of a mesh set.
#[derive(Debug, Clone, PartialEq)]
pub struct Simplified {
    /// Coarse faces (indices of coarse vertices), oriented as the fine ones.
    pub faces: Vec<[usize; 3]>,
    /// The fine index of each coarse vertex (ascending).
    pub kept: Vec<usize>,
    /// For each fine vertex the coarse vertex it was collapsed into
    /// (transitively; a kept vertex maps to itself).
    pub representative: Vec<usize>,
    /// Number of fine vertices.
    pub fine_vertices: usize,
}

impl Simplified {
    /// The coarse shape of a fine one: its kept vertices' positions.
    pub fn restrict(&self, fine: &[f64]) -> Vec<f64> {
        self.kept
            .iter()
            .flat_map(|&v| [fine[3 * v], fine[3 * v + 1], fine[3 * v + 2]])
            .collect()
    }
}

/// A quadric `[x;1]ᵀ K [x;1]` (symmetric 4×4).
type Quadric = Matrix4<f64>;

fn point(x: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(x[3 * v], x[3 * v + 1], x[3 * v + 2])
}

fn plane_quadric(normal: &Vector3<f64>, on: &Vector3<f64>, weight: f64) -> Quadric {
    let p = Vector4::new(normal.x, normal.y, normal.z, -normal.dot(on));
    p * p.transpose() * weight
}

fn quadric_error(q: &Quadric, x: &Vector3<f64>) -> f64 {
    let h = Vector4::new(x.x, x.y, x.z, 1.0);
    (h.transpose() * q * h)[(0, 0)]
}

/// `4√3 |T| / Σ|e|²` of a triangle and its (unnormalised) normal.
fn quality(p: [Vector3<f64>; 3]) -> (f64, Vector3<f64>) {
    let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
    let s =
        (p[1] - p[0]).norm_squared() + (p[2] - p[1]).norm_squared() + (p[0] - p[2]).norm_squared();
    let q = if s > 0.0 {
        2.0 * 3f64.sqrt() * n.norm() / s
    } else {
        0.0
    };
    (q, n)
}

/// A directed collapse `from → to` in the queue.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    cost: f64,
    from: usize,
    to: usize,
    stamp_from: u32,
    stamp_to: u32,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    /// Reversed, so the `BinaryHeap` pops the cheapest; ties by index
    /// (deterministic).
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.from.cmp(&self.from))
            .then_with(|| other.to.cmp(&self.to))
    }
}

struct State<'a> {
    shapes: &'a [&'a [f64]],
    faces: Vec<[usize; 3]>,
    face_alive: Vec<bool>,
    alive_faces: usize,
    vertex_faces: Vec<Vec<usize>>,
    vertex_alive: Vec<bool>,
    boundary: Vec<bool>,
    /// `quadrics[v * m + i]`: vertex `v`, shape `i`.
    quadrics: Vec<Quadric>,
    stamps: Vec<u32>,
    length_weight: f64,
    options: SimplifyOptions,
}

impl State<'_> {
    fn neighbours(&self, v: usize) -> Vec<usize> {
        let mut n: Vec<usize> = self.vertex_faces[v]
            .iter()
            .flat_map(|&f| self.faces[f])
            .filter(|&u| u != v)
            .collect();
        n.sort_unstable();
        n.dedup();
        n
    }

    fn cost(&self, from: usize, to: usize) -> f64 {
        let m = self.shapes.len();
        (0..m)
            .map(|i| {
                let q = self.quadrics[from * m + i] + self.quadrics[to * m + i];
                let b = point(self.shapes[i], to);
                let a = point(self.shapes[i], from);
                quadric_error(&q, &b) + self.length_weight * (a - b).norm_squared()
            })
            .sum()
    }

    fn candidate(&self, from: usize, to: usize) -> Candidate {
        Candidate {
            cost: self.cost(from, to),
            from,
            to,
            stamp_from: self.stamps[from],
            stamp_to: self.stamps[to],
        }
    }

    /// Whether `a → b` keeps a manifold with the same boundary and no
    /// flipped or degraded face in any shape.
    fn valid(&self, a: usize, b: usize) -> bool {
        let shared: Vec<usize> = self.vertex_faces[a]
            .iter()
            .copied()
            .filter(|&f| self.faces[f].contains(&b))
            .collect();
        match (self.boundary[a], shared.len()) {
            (true, 1) | (false, 2) => {}
            _ => return false,
        }
        // An interior edge between two boundary vertices would pinch.
        if shared.len() == 2 && self.boundary[b] && self.boundary[a] {
            return false;
        }
        let na = self.neighbours(a);
        let nb = self.neighbours(b);
        let common = na.iter().filter(|v| nb.binary_search(v).is_ok()).count();
        if common != shared.len() {
            return false;
        }
        // A closed mesh must keep at least a tetrahedron.
        if self.alive_faces <= 4 + shared.len() {
            return false;
        }
        let cos_max = self.options.max_normal_turn.cos();
        for &f in &self.vertex_faces[a] {
            if shared.contains(&f) {
                continue;
            }
            let tri = self.faces[f];
            for x in self.shapes {
                let old = tri.map(|v| point(x, v));
                let new = tri.map(|v| point(x, if v == a { b } else { v }));
                let (q_old, n_old) = quality(old);
                let (q_new, n_new) = quality(new);
                let denom = n_old.norm() * n_new.norm();
                if denom <= 0.0 || n_old.dot(&n_new) < cos_max * denom {
                    return false;
                }
                if q_new < self.options.min_quality.min(q_old) {
                    return false;
                }
            }
        }
        true
    }

    /// Performs `a → b` (assumed valid).
    fn collapse(&mut self, a: usize, b: usize) {
        let m = self.shapes.len();
        for f in std::mem::take(&mut self.vertex_faces[a]) {
            if self.faces[f].contains(&b) {
                self.face_alive[f] = false;
                self.alive_faces -= 1;
                for v in self.faces[f] {
                    if v != a {
                        self.vertex_faces[v].retain(|&g| g != f);
                    }
                }
            } else {
                for v in self.faces[f].iter_mut() {
                    if *v == a {
                        *v = b;
                    }
                }
                self.vertex_faces[b].push(f);
            }
        }
        self.vertex_alive[a] = false;
        for i in 0..m {
            let qa = self.quadrics[a * m + i];
            self.quadrics[b * m + i] += qa;
        }
        self.stamps[b] += 1;
    }
}

/// Simplifies the mesh set (`faces` shared by `shapes`) by groupwise
/// half-edge collapses to `options.target_vertices` vertices (see the
/// module docs), or fewer collapses if no valid one is left.
pub fn simplify_groupwise(
    faces: &[[usize; 3]],
    shapes: &[&[f64]],
    options: &SimplifyOptions,
) -> Result<Simplified, MultiresError> {
    let Some(first) = shapes.first() else {
        return Err(MultiresError::NoShapes);
    };
    let n = first.len() / 3;
    let m = shapes.len();
    let mut vertex_faces = vec![Vec::new(); n];
    for (f, tri) in faces.iter().enumerate() {
        for &v in tri {
            vertex_faces[v].push(f);
        }
    }
    // Edge → face count (1: boundary), and boundary vertices.
    let mut edge_faces: HashMap<(usize, usize), usize> = HashMap::new();
    for tri in faces {
        for k in 0..3 {
            let (u, v) = (tri[k], tri[(k + 1) % 3]);
            *edge_faces.entry((u.min(v), u.max(v))).or_default() += 1;
        }
    }
    let mut boundary = vec![false; n];
    for (&(u, v), &c) in &edge_faces {
        if c == 1 {
            boundary[u] = true;
            boundary[v] = true;
        }
    }
    let mut quadrics = vec![Quadric::zeros(); n * m];
    let mut area_sum = 0.0;
    for (i, x) in shapes.iter().enumerate() {
        for tri in faces {
            let p = tri.map(|v| point(x, v));
            let cross = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let area = 0.5 * cross.norm();
            area_sum += area;
            if area <= 0.0 {
                continue;
            }
            let normal = cross / (2.0 * area);
            let q = plane_quadric(&normal, &p[0], area);
            for &v in tri {
                quadrics[v * m + i] += q;
            }
            // Boundary edges: a plane through the edge, perpendicular to
            // the face, weighted like a large face so the outline stays.
            for k in 0..3 {
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                if edge_faces[&(u.min(v), u.max(v))] == 1 {
                    let e = p[(k + 1) % 3] - p[k];
                    let side = e.cross(&normal);
                    let len = side.norm();
                    if len > 0.0 {
                        let q = plane_quadric(&(side / len), &p[k], 10.0 * e.norm_squared());
                        quadrics[u * m + i] += q;
                        quadrics[v * m + i] += q;
                    }
                }
            }
        }
    }
    let mean_area = area_sum / (m * faces.len()).max(1) as f64;
    let mut state = State {
        shapes,
        faces: faces.to_vec(),
        face_alive: vec![true; faces.len()],
        alive_faces: faces.len(),
        vertex_faces,
        vertex_alive: vec![true; n],
        boundary,
        quadrics,
        stamps: vec![0; n],
        length_weight: 1e-3 * mean_area,
        options: *options,
    };
    let mut heap = BinaryHeap::new();
    for &(u, v) in edge_faces.keys() {
        heap.push(state.candidate(u, v));
        heap.push(state.candidate(v, u));
    }
    let mut collapsed_into: Vec<usize> = (0..n).collect();
    let mut alive = n;
    while alive > options.target_vertices {
        let Some(c) = heap.pop() else { break };
        let (a, b) = (c.from, c.to);
        if !state.vertex_alive[a]
            || !state.vertex_alive[b]
            || c.stamp_from != state.stamps[a]
            || c.stamp_to != state.stamps[b]
            || !state.valid(a, b)
        {
            continue;
        }
        state.collapse(a, b);
        collapsed_into[a] = b;
        alive -= 1;
        let around = state.neighbours(b);
        for &u in &around {
            state.stamps[u] += 1;
        }
        for u in around {
            heap.push(state.candidate(u, b));
            heap.push(state.candidate(b, u));
            // Edges around the neighbours: their validity may have changed
            // and their stamps moved on.
            for w in state.neighbours(u) {
                if w != b {
                    heap.push(state.candidate(u, w));
                    heap.push(state.candidate(w, u));
                }
            }
        }
    }
    let kept: Vec<usize> = (0..n).filter(|&v| state.vertex_alive[v]).collect();
    let mut coarse_index = vec![usize::MAX; n];
    for (k, &v) in kept.iter().enumerate() {
        coarse_index[v] = k;
    }
    let representative = (0..n)
        .map(|mut v| {
            while !state.vertex_alive[v] {
                v = collapsed_into[v];
            }
            coarse_index[v]
        })
        .collect();
    let faces = state
        .faces
        .iter()
        .zip(&state.face_alive)
        .filter(|(_, alive)| **alive)
        .map(|(tri, _)| tri.map(|v| coarse_index[v]))
        .collect();
    Ok(Simplified {
        faces,
        kept,
        representative,
        fine_vertices: n,
    })
}
