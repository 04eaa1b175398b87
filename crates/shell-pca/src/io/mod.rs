//! Mesh input and output.
//!
//! Reads OBJ, PLY (ASCII and binary, either endianness), OFF and
//! glTF/GLB; writes OBJ, binary PLY and GLB (atomically). Polygons with more
//! than three corners are fan-triangulated. [`load_mesh_set`] loads a folder
//! or a list of files and checks that they share one connectivity.
//!
//! ```no_run
//! use std::path::PathBuf;
//! use shell_pca::io::{LoadOptions, load_mesh_set, write_mesh};
//!
//! let set = load_mesh_set(&[PathBuf::from("shapes/")], &LoadOptions::default())?;
//! for w in &set.warnings {
//!     eprintln!("warning: {w}");
//! }
//! write_mesh("first.ply".as_ref(), &set.shapes[0], &set.faces)?;
//! # Ok::<(), shell_pca::io::MeshError>(())
//! ```

mod error;
pub(crate) mod gltf;
mod mesh;
mod obj;
mod off;
mod ply;
mod set;
mod write;

use std::path::Path;

pub use error::MeshError;
pub use mesh::{Mesh, PolygonMesh};
pub use obj::parse_obj;
pub use off::parse_off;
pub use ply::parse_ply;
pub use set::{LoadWarning, MeshSet, list_mesh_files, load_mesh_set, natural_cmp, resolve_inputs};
pub use write::{write_atomically, write_mesh};

/// File formats, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront `.obj`.
    Obj,
    /// Stanford `.ply`.
    Ply,
    /// `.off`.
    Off,
    /// `.gltf` (JSON, external or embedded buffers).
    Gltf,
    /// `.glb` (binary glTF).
    Glb,
}

impl MeshFormat {
    /// The format of `path` by its extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self, MeshError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "obj" => Self::Obj,
            "ply" => Self::Ply,
            "off" => Self::Off,
            "gltf" => Self::Gltf,
            "glb" => Self::Glb,
            _ => {
                return Err(MeshError::UnsupportedFormat {
                    path: path.to_path_buf(),
                });
            }
        })
    }
}

/// Whether shapes must have positive area on every face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AreaCheck {
    /// Refuse zero-area faces (shapes used as references: the default).
    #[default]
    RequirePositive,
    /// Accept them (shapes used only as deformed arguments).
    Allow,
}

/// How to read meshes.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// For glTF/GLB: the mesh to read (default: the first).
    pub gltf_mesh: Option<String>,
    /// Zero-area policy for [`load_mesh_set`].
    pub area_check: AreaCheck,
}

/// Reads one file as polygons (not yet triangulated), validated for
/// emptiness, finite coordinates and index range.
pub fn read_polygon_mesh(path: &Path, options: &LoadOptions) -> Result<PolygonMesh, MeshError> {
    let format = MeshFormat::from_path(path)?;
    let mesh = match format {
        MeshFormat::Gltf | MeshFormat::Glb => gltf::read_gltf(path, options.gltf_mesh.as_deref())?,
        _ => {
            let bytes = std::fs::read(path).map_err(|e| MeshError::io(path, e))?;
            return polygon_mesh_from_bytes(&bytes, path);
        }
    };
    mesh.validate(path)?;
    Ok(mesh)
}

/// Parses the bytes of an OBJ, PLY or OFF file (chosen by the extension
/// of `path`, which also names the source in errors) as polygons,
/// validated as [`read_polygon_mesh`] does. glTF needs its files on disk
/// (buffers may live beside it): it is refused here with
/// [`MeshError::UnsupportedFormat`].
pub fn polygon_mesh_from_bytes(bytes: &[u8], path: &Path) -> Result<PolygonMesh, MeshError> {
    let text = || -> Result<&str, MeshError> {
        std::str::from_utf8(bytes).map_err(|e| MeshError::Binary {
            path: path.to_path_buf(),
            offset: e.valid_up_to() as u64,
            message: "not UTF-8 text".into(),
        })
    };
    let mesh = match MeshFormat::from_path(path)? {
        MeshFormat::Obj => parse_obj(text()?, path)?,
        MeshFormat::Off => parse_off(text()?, path)?,
        MeshFormat::Ply => parse_ply(bytes, path)?,
        MeshFormat::Gltf | MeshFormat::Glb => {
            return Err(MeshError::UnsupportedFormat {
                path: path.to_path_buf(),
            });
        }
    };
    mesh.validate(path)?;
    Ok(mesh)
}

/// Parses a mesh file's bytes as [`polygon_mesh_from_bytes`] does, then
/// triangulates and checks the topology as [`read_mesh`] does.
pub fn mesh_from_bytes(bytes: &[u8], path: &Path) -> Result<Mesh, MeshError> {
    checked_topology(polygon_mesh_from_bytes(bytes, path)?.triangulate(), path)
}

/// Reads one file as a triangle mesh (fan-triangulated) with a validated
/// topology.
pub fn read_mesh(path: &Path, options: &LoadOptions) -> Result<Mesh, MeshError> {
    checked_topology(read_polygon_mesh(path, options)?.triangulate(), path)
}

fn checked_topology(mesh: Mesh, path: &Path) -> Result<Mesh, MeshError> {
    shell_energy::Topology::new(mesh.vertex_count(), &mesh.faces).map_err(|source| {
        MeshError::Topology {
            path: path.to_path_buf(),
            source,
        }
    })?;
    Ok(mesh)
}
