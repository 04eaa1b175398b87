//! Mesh connectivity, built from the face list alone.
//!
//! Positions are never stored here: every geometric query takes them per
//! call, so one [`Topology`] serves every shape of a data set.

use crate::error::TopologyError;

/// An interior edge with its two faces: the element of the bending energy.
///
/// Local vertex order `[x0, x1, x2, x3]`: `(x0, x1)` is the edge, oriented
/// as it is traversed by `faces[0]` (so `faces[0] = (x0, x1, x2)` up to a
/// cyclic shift), `x2` is the vertex of `faces[0]` opposite the edge and `x3`
/// the vertex of `faces[1]` opposite the edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hinge {
    /// Index into [`Topology::edges`].
    pub edge: u32,
    /// `[x0, x1, x2, x3]` as described above.
    pub vertices: [u32; 4],
    /// The two faces `[T, T']`.
    pub faces: [u32; 2],
}

/// A boundary edge: an edge with exactly one face.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoundaryEdge {
    /// Index into [`Topology::edges`].
    pub edge: u32,
    /// The one face containing it.
    pub face: u32,
}

/// Validated connectivity of a triangle mesh.
///
/// Built by [`Topology::new`], which rejects index-out-of-range, repeated
/// vertices in a face, non-manifold edges (three or more faces), duplicated
/// faces, unreferenced vertices and empty meshes. Several components and
/// boundaries are fine; consistent orientation is not required (the
/// dihedral angle is computed from the hinge geometry alone).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topology {
    vertex_count: usize,
    faces: Vec<[u32; 3]>,
    edges: Vec<[u32; 2]>,
    face_edges: Vec<[u32; 3]>,
    hinges: Vec<Hinge>,
    boundary_edges: Vec<BoundaryEdge>,
}

impl Topology {
    /// Builds the connectivity of `faces` over `vertex_count` vertices.
    ///
    /// Edges are numbered in lexicographic order of their sorted endpoints;
    /// hinges and boundary edges follow the edge order.
    pub fn new(vertex_count: usize, faces: &[[usize; 3]]) -> Result<Self, TopologyError> {
        if vertex_count == 0 || faces.is_empty() {
            return Err(TopologyError::Empty {
                vertices: vertex_count,
                faces: faces.len(),
            });
        }
        let mut used = vec![false; vertex_count];
        let mut tri = Vec::with_capacity(faces.len());
        for (f, face) in faces.iter().enumerate() {
            for &v in face {
                if v >= vertex_count {
                    return Err(TopologyError::IndexOutOfRange {
                        face: f,
                        vertex: v,
                        vertex_count,
                    });
                }
            }
            let [a, b, c] = *face;
            let repeated = if a == b || a == c {
                Some(a)
            } else if b == c {
                Some(b)
            } else {
                None
            };
            if let Some(vertex) = repeated {
                return Err(TopologyError::RepeatedVertex {
                    face: f,
                    vertex,
                    corners: *face,
                });
            }
            for &v in face {
                used[v] = true;
            }
            tri.push([a as u32, b as u32, c as u32]);
        }
        if let Some(vertex) = used.iter().position(|&u| !u) {
            return Err(TopologyError::UnreferencedVertex { vertex });
        }

        // Duplicate faces (same vertex set) would make a doubly covered edge
        // look manifold; find them first.
        let mut sorted_faces: Vec<([u32; 3], u32)> = tri
            .iter()
            .enumerate()
            .map(|(f, t)| {
                let mut s = *t;
                s.sort_unstable();
                (s, f as u32)
            })
            .collect();
        sorted_faces.sort_unstable();
        for w in sorted_faces.windows(2) {
            if w[0].0 == w[1].0 {
                return Err(TopologyError::DuplicateFace {
                    first: w[0].1 as usize,
                    second: w[1].1 as usize,
                });
            }
        }

        // Half-edges (min, max, face, local corner opposite), sorted: equal
        // edges become neighbours.
        let mut half: Vec<(u32, u32, u32, u8)> = Vec::with_capacity(3 * tri.len());
        for (f, t) in tri.iter().enumerate() {
            for k in 0..3 {
                let a = t[(k + 1) % 3];
                let b = t[(k + 2) % 3];
                half.push((a.min(b), a.max(b), f as u32, k as u8));
            }
        }
        half.sort_unstable();

        let mut edges = Vec::new();
        let mut hinges = Vec::new();
        let mut boundary_edges = Vec::new();
        let mut face_edges = vec![[0u32; 3]; tri.len()];
        let mut i = 0;
        while i < half.len() {
            let mut j = i + 1;
            while j < half.len() && half[j].0 == half[i].0 && half[j].1 == half[i].1 {
                j += 1;
            }
            let edge = edges.len() as u32;
            edges.push([half[i].0, half[i].1]);
            for h in &half[i..j] {
                face_edges[h.2 as usize][h.3 as usize] = edge;
            }
            match j - i {
                1 => boundary_edges.push(BoundaryEdge {
                    edge,
                    face: half[i].2,
                }),
                2 => {
                    let (f0, k0) = (half[i].2, half[i].3 as usize);
                    let (f1, k1) = (half[i + 1].2, half[i + 1].3 as usize);
                    let t0 = tri[f0 as usize];
                    let t1 = tri[f1 as usize];
                    hinges.push(Hinge {
                        edge,
                        vertices: [t0[(k0 + 1) % 3], t0[(k0 + 2) % 3], t0[k0], t1[k1]],
                        faces: [f0, f1],
                    });
                }
                _ => {
                    return Err(TopologyError::NonManifoldEdge {
                        edge: [half[i].0 as usize, half[i].1 as usize],
                        faces: half[i..j].iter().map(|h| h.2 as usize).collect(),
                    });
                }
            }
            i = j;
        }

        Ok(Self {
            vertex_count,
            faces: tri,
            edges,
            face_edges,
            hinges,
            boundary_edges,
        })
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// Number of degrees of freedom of one shape, `3 * vertex_count`.
    pub fn dof_count(&self) -> usize {
        3 * self.vertex_count
    }

    /// Faces as given (corner order preserved).
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Edges, each with its smaller vertex first, sorted lexicographically.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// For each face, the edge opposite each corner: `face_edges()[f][k]`
    /// joins corners `k+1` and `k+2` (mod 3) of face `f`.
    pub fn face_edges(&self) -> &[[u32; 3]] {
        &self.face_edges
    }

    /// Interior edges with their faces and opposite vertices.
    pub fn hinges(&self) -> &[Hinge] {
        &self.hinges
    }

    /// Edges with only one face.
    pub fn boundary_edges(&self) -> &[BoundaryEdge] {
        &self.boundary_edges
    }

    /// Euler characteristic `V - E + F`.
    pub fn euler_characteristic(&self) -> i64 {
        self.vertex_count as i64 - self.edges.len() as i64 + self.faces.len() as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tetrahedron_is_closed() {
        let t = Topology::new(4, &[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]).unwrap();
        assert_eq!(t.edges().len(), 6);
        assert_eq!(t.hinges().len(), 6);
        assert!(t.boundary_edges().is_empty());
        assert_eq!(t.euler_characteristic(), 2);
        for h in t.hinges() {
            let f0 = t.faces()[h.faces[0] as usize];
            // x0 -> x1 is traversed by face 0, x2 is its third corner.
            let k = f0.iter().position(|&v| v == h.vertices[0]).unwrap();
            assert_eq!(f0[(k + 1) % 3], h.vertices[1]);
            assert_eq!(f0[(k + 2) % 3], h.vertices[2]);
            let f1 = t.faces()[h.faces[1] as usize];
            assert!(f1.contains(&h.vertices[3]));
            assert!(!f0.contains(&h.vertices[3]));
        }
    }

    #[test]
    fn errors_name_the_element() {
        assert!(matches!(
            Topology::new(3, &[[0, 1, 3]]),
            Err(TopologyError::IndexOutOfRange {
                face: 0,
                vertex: 3,
                ..
            })
        ));
        assert!(matches!(
            Topology::new(3, &[[0, 1, 1]]),
            Err(TopologyError::RepeatedVertex {
                face: 0,
                vertex: 1,
                ..
            })
        ));
        assert!(matches!(
            Topology::new(4, &[[0, 1, 2]]),
            Err(TopologyError::UnreferencedVertex { vertex: 3 })
        ));
        let err = Topology::new(5, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap_err();
        assert_eq!(
            err,
            TopologyError::NonManifoldEdge {
                edge: [0, 1],
                faces: vec![0, 1, 2]
            }
        );
        assert!(matches!(
            Topology::new(3, &[[0, 1, 2], [2, 1, 0]]),
            Err(TopologyError::DuplicateFace {
                first: 0,
                second: 1
            })
        ));
        assert!(matches!(
            Topology::new(0, &[]),
            Err(TopologyError::Empty { .. })
        ));
    }
}
