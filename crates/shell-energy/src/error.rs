//! Typed errors of this crate. Every variant names the element it is about.

use thiserror::Error;

/// A face list that cannot be turned into a [`crate::Topology`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TopologyError {
    /// The mesh has no faces (or no vertices).
    #[error("the mesh is empty: {vertices} vertices, {faces} faces")]
    Empty {
        /// Number of vertices given.
        vertices: usize,
        /// Number of faces given.
        faces: usize,
    },
    /// A face refers to a vertex index `>= vertex_count`.
    #[error("face {face} refers to vertex {vertex}, but there are only {vertex_count} vertices")]
    IndexOutOfRange {
        /// Face index (0-based, in file order).
        face: usize,
        /// The offending vertex index.
        vertex: usize,
        /// Number of vertices of the mesh.
        vertex_count: usize,
    },
    /// A face uses the same vertex twice.
    #[error("face {face} repeats vertex {vertex}: {corners:?}")]
    RepeatedVertex {
        /// Face index.
        face: usize,
        /// The repeated vertex.
        vertex: usize,
        /// The face's three corners.
        corners: [usize; 3],
    },
    /// More than two faces share one edge.
    #[error("edge ({}, {}) is non-manifold: it is shared by faces {faces:?}", .edge[0], .edge[1])]
    NonManifoldEdge {
        /// The edge's two vertices (smaller index first).
        edge: [usize; 2],
        /// All faces that contain the edge.
        faces: Vec<usize>,
    },
    /// Two faces share the same three vertices.
    #[error("faces {first} and {second} have the same three vertices")]
    DuplicateFace {
        /// The earlier face.
        first: usize,
        /// The later face.
        second: usize,
    },
    /// A vertex is not used by any face.
    #[error("vertex {vertex} is not used by any face")]
    UnreferencedVertex {
        /// The unused vertex.
        vertex: usize,
    },
}

/// Positions that do not fit a topology, or a configuration where a derivative
/// does not exist.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnergyError {
    /// A positions slice whose length is not `3 * vertex_count`.
    #[error("{which} positions have {len} entries, expected 3 x {vertices} = {}", 3 * .vertices)]
    WrongLength {
        /// "reference" or "deformed".
        which: &'static str,
        /// The slice length.
        len: usize,
        /// Number of vertices of the topology.
        vertices: usize,
    },
    /// A face of the reference shape has (numerically) zero area, so the
    /// reference metric is singular.
    #[error("face {face} of the reference shape has zero area ({area:e})")]
    DegenerateReferenceFace {
        /// Face index.
        face: usize,
        /// Its area.
        area: f64,
    },
    /// A face of the deformed shape has zero area: the energy is `+inf` there
    /// and has no derivative.
    #[error("face {face} of the deformed shape has zero area: the energy is infinite there")]
    DegenerateDeformedFace {
        /// Face index.
        face: usize,
    },
    /// A position is NaN or infinite.
    #[error("{which} vertex {vertex} has a non-finite coordinate")]
    NonFinite {
        /// "reference" or "deformed".
        which: &'static str,
        /// The vertex.
        vertex: usize,
    },
    /// Weights of a sum do not match the number of reference shapes.
    #[error("{weights} weights given for {shapes} reference shapes")]
    WeightCount {
        /// Number of weights.
        weights: usize,
        /// Number of shapes.
        shapes: usize,
    },
    /// A sparse matrix passed in does not have this energy's pattern.
    #[error("the matrix does not have the Hessian pattern of this topology ({reason})")]
    PatternMismatch {
        /// What differs.
        reason: &'static str,
    },
}
