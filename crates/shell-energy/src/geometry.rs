//! Geometric quantities of a shape, per element. Positions are
//! vertex-interleaved (`x[3i + j]` is coordinate `j` of vertex `i`).

use nalgebra::{Point3, Vector3};

use crate::kernels::{FaceMetric, hinge_dihedral_angle};
use crate::topology::Topology;

/// Vertex `i` of `positions` as a point.
#[inline]
pub fn vertex_point(positions: &[f64], i: usize) -> Point3<f64> {
    Point3::new(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2])
}

/// The positions of the listed vertices, as vectors from the origin.
#[inline]
pub(crate) fn gather<const V: usize>(positions: &[f64], vertices: &[u32; V]) -> [Vector3<f64>; V] {
    std::array::from_fn(|k| {
        let i = 3 * vertices[k] as usize;
        Vector3::new(positions[i], positions[i + 1], positions[i + 2])
    })
}

/// `|(q1 − q0) × (q2 − q0)|` per face: twice the area.
pub fn face_double_areas(topology: &Topology, positions: &[f64]) -> Vec<f64> {
    topology
        .faces()
        .iter()
        .map(|f| {
            let q = gather(positions, f);
            (q[1] - q[0]).cross(&(q[2] - q[0])).norm()
        })
        .collect()
}

/// Area per face.
pub fn face_areas(topology: &Topology, positions: &[f64]) -> Vec<f64> {
    face_double_areas(topology, positions)
        .into_iter()
        .map(|a| 0.5 * a)
        .collect()
}

/// Unit normal per face, oriented by the corner order (zero vector for a
/// degenerate face).
pub fn face_normals(topology: &Topology, positions: &[f64]) -> Vec<Vector3<f64>> {
    topology
        .faces()
        .iter()
        .map(|f| {
            let q = gather(positions, f);
            (q[1] - q[0])
                .cross(&(q[2] - q[0]))
                .try_normalize(0.0)
                .unwrap_or_else(Vector3::zeros)
        })
        .collect()
}

/// Length per edge (in [`Topology::edges`] order).
pub fn edge_lengths(topology: &Topology, positions: &[f64]) -> Vec<f64> {
    topology
        .edges()
        .iter()
        .map(|e| {
            let q = gather(positions, e);
            (q[1] - q[0]).norm()
        })
        .collect()
}

/// Signed dihedral angle per hinge (in [`Topology::hinges`] order), radians.
pub fn hinge_dihedral_angles(topology: &Topology, positions: &[f64]) -> Vec<f64> {
    topology
        .hinges()
        .iter()
        .map(|h| hinge_dihedral_angle(&gather(positions, &h.vertices)))
        .collect()
}

/// The first face whose metric is numerically degenerate (see
/// [`FaceMetric::is_degenerate`]), with its area.
pub fn first_degenerate_face(topology: &Topology, positions: &[f64]) -> Option<(usize, f64)> {
    topology.faces().iter().enumerate().find_map(|(k, f)| {
        let m = FaceMetric::new(&gather(positions, f));
        m.is_degenerate()
            .then(|| (k, 0.5 * m.det().max(0.0).sqrt()))
    })
}

/// Axis-aligned bounding box `(min, max)` of vertex-interleaved positions
/// (`(+∞, −∞)` per axis for an empty slice).
pub fn bounding_box(positions: &[f64]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in positions.chunks_exact(3) {
        for j in 0..3 {
            lo[j] = lo[j].min(p[j]);
            hi[j] = hi[j].max(p[j]);
        }
    }
    (lo, hi)
}

/// Diagonal of the axis-aligned bounding box (0 for an empty slice).
pub fn bounding_box_diagonal(positions: &[f64]) -> f64 {
    if positions.len() < 3 {
        return 0.0;
    }
    let (lo, hi) = bounding_box(positions);
    (0..3).map(|j| (hi[j] - lo[j]).powi(2)).sum::<f64>().sqrt()
}
