//! The in-memory mesh: positions plus polygons as read, and its triangulation.

use std::path::Path;

use super::error::MeshError;

/// A mesh as read from a file: vertex positions (interleaved, file order)
/// and polygons (corner lists, 0-based, file order).
#[derive(Debug, Clone, PartialEq)]
pub struct PolygonMesh {
    /// `3n` coordinates, `positions[3i + j]` = coordinate `j` of vertex `i`.
    pub positions: Vec<f64>,
    /// Polygons with three or more corners.
    pub polygons: Vec<Vec<usize>>,
}

/// A triangle mesh: positions and triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// `3n` coordinates, vertex-interleaved, in file order.
    pub positions: Vec<f64>,
    /// Triangles (0-based vertex indices).
    pub faces: Vec<[usize; 3]>,
    /// How many polygons with more than three corners were fan-triangulated.
    pub triangulated_polygons: usize,
}

impl Mesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }
}

impl PolygonMesh {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len() / 3
    }

    /// Checks emptiness, coordinates and indices (naming `path`).
    pub(crate) fn validate(&self, path: &Path) -> Result<(), MeshError> {
        let n = self.vertex_count();
        if n == 0 || self.polygons.is_empty() {
            return Err(MeshError::Empty {
                path: path.to_path_buf(),
                vertices: n,
                faces: self.polygons.len(),
            });
        }
        if let Some(k) = self.positions.iter().position(|v| !v.is_finite()) {
            return Err(MeshError::NonFinite {
                path: path.to_path_buf(),
                vertex: k / 3,
                value: self.positions[k],
            });
        }
        for (face, p) in self.polygons.iter().enumerate() {
            if p.len() < 3 {
                return Err(MeshError::ShortPolygon {
                    path: path.to_path_buf(),
                    face,
                    corners: p.len(),
                });
            }
            if let Some(&v) = p.iter().find(|&&v| v >= n) {
                return Err(MeshError::IndexOutOfRange {
                    path: path.to_path_buf(),
                    face,
                    vertex: v as i64,
                    vertex_count: n,
                });
            }
        }
        Ok(())
    }

    /// Fan triangulation `(p0, p_k, p_k+1)` of every polygon; the same
    /// polygon list always gives the same triangles, so a set in
    /// correspondence stays in correspondence.
    pub fn triangulate(self) -> Mesh {
        let mut faces = Vec::with_capacity(self.polygons.len());
        let mut triangulated = 0;
        for p in &self.polygons {
            if p.len() > 3 {
                triangulated += 1;
            }
            for k in 1..p.len() - 1 {
                faces.push([p[0], p[k], p[k + 1]]);
            }
        }
        Mesh {
            positions: self.positions,
            faces,
            triangulated_polygons: triangulated,
        }
    }
}
