//! Errors of mesh reading, writing and set validation. Every variant names
//! the file and, where there is one, the element, line or byte offset.

use std::path::PathBuf;

use shell_energy::TopologyError;
use thiserror::Error;

/// What went wrong reading, validating or writing meshes.
#[derive(Debug, Error)]
pub enum MeshError {
    /// The operating system refused a read or write.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The extension is none of obj, ply, off, gltf, glb.
    #[error("{}: unsupported mesh format (expected .obj, .ply, .off, .gltf or .glb)", .path.display())]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
    },
    /// A malformed line in a text format (1-based line number).
    #[error("{}:{line}: {message}", .path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A malformed binary file (byte offset from the start of the file).
    #[error("{}: at byte {offset}: {message}", .path.display())]
    Binary {
        /// The file.
        path: PathBuf,
        /// Byte offset.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// The file ends before all declared data was read.
    #[error("{}: truncated: {message}", .path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What was expected (with the line or byte offset where it ended).
        message: String,
    },
    /// A glTF document that cannot be used.
    #[error("{}: glTF: {message}", .path.display())]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file has no vertices or no faces.
    #[error("{}: empty mesh ({vertices} vertices, {faces} faces)", .path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// Vertex count.
        vertices: usize,
        /// Face count.
        faces: usize,
    },
    /// A polygon with fewer than three corners.
    #[error("{}: face {face} has only {corners} corners", .path.display())]
    ShortPolygon {
        /// The file.
        path: PathBuf,
        /// Polygon index in the file.
        face: usize,
        /// Its corner count.
        corners: usize,
    },
    /// A vertex index outside the vertex list.
    #[error("{}: face {face} refers to vertex {vertex}, but the file has {vertex_count} vertices", .path.display())]
    IndexOutOfRange {
        /// The file.
        path: PathBuf,
        /// Polygon index in the file.
        face: usize,
        /// The index (0-based).
        vertex: i64,
        /// Vertices in the file.
        vertex_count: usize,
    },
    /// A NaN or infinite coordinate.
    #[error("{}: vertex {vertex} has a non-finite coordinate {value}", .path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The vertex (0-based).
        vertex: usize,
        /// The value read.
        value: f64,
    },
    /// The faces do not form a valid triangle mesh.
    #[error("{}: {source}", .path.display())]
    Topology {
        /// The file.
        path: PathBuf,
        /// The topological defect.
        source: TopologyError,
    },
    /// A face of zero area in a shape used as a reference.
    #[error("{}: face {face} has zero area ({area:e}); a reference shape needs positive areas", .path.display())]
    ZeroAreaFace {
        /// The file.
        path: PathBuf,
        /// Face index (after triangulation).
        face: usize,
        /// Its area.
        area: f64,
    },
    /// A set member with a different vertex count than the first.
    #[error("{}: {found} vertices, but {} has {expected}", .path.display(), .first.display())]
    VertexCountMismatch {
        /// The offending file.
        path: PathBuf,
        /// The set's first file.
        first: PathBuf,
        /// Vertices in the first file.
        expected: usize,
        /// Vertices in this file.
        found: usize,
    },
    /// A set member with a different face count than the first.
    #[error("{}: {found} faces, but {} has {expected}", .path.display(), .first.display())]
    FaceCountMismatch {
        /// The offending file.
        path: PathBuf,
        /// The set's first file.
        first: PathBuf,
        /// Faces in the first file.
        expected: usize,
        /// Faces in this file.
        found: usize,
    },
    /// A set member whose face list differs from the first file's.
    #[error("{}: face {face} is {found:?}, but in {} it is {expected:?} (meshes are not in correspondence)", .path.display(), .first.display())]
    FaceMismatch {
        /// The offending file.
        path: PathBuf,
        /// The set's first file.
        first: PathBuf,
        /// First differing polygon (in file order).
        face: usize,
        /// Its corners in the first file.
        expected: Vec<usize>,
        /// Its corners here.
        found: Vec<usize>,
    },
    /// No mesh files were given or found.
    #[error("{}: no mesh files (.obj, .ply, .off, .gltf, .glb) found", .path.display())]
    EmptySet {
        /// The folder (or the first argument).
        path: PathBuf,
    },
    /// Data that cannot be written (e.g. positions of the wrong length).
    #[error("{}: cannot write: {message}", .path.display())]
    Write {
        /// The target file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl MeshError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
