//! Writing meshes: every file is written to a temporary file in the target
//! folder and renamed into place, so a failure never leaves a half-written
//! file behind (and never destroys an existing one).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::error::MeshError;
use super::{MeshFormat, gltf, obj, ply};

/// Writes `path` through `fill`, atomically (temp file + rename).
pub fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<(), MeshError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".shellpca-").suffix(".tmp");
    // Temporary files are created owner-only (0600); the renamed result is
    // an ordinary output file, readable like any other (0644).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder
        .tempfile_in(dir)
        .map_err(|e| MeshError::io(path, e))?;
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        fill(&mut w).map_err(|e| MeshError::io(path, e))?;
        w.flush().map_err(|e| MeshError::io(path, e))?;
    }
    tmp.as_file()
        .sync_all()
        .map_err(|e| MeshError::io(path, e))?;
    tmp.persist(path)
        .map_err(|e| MeshError::io(path, e.error))?;
    Ok(())
}

/// Writes a triangle mesh in the format given by the extension of `path`
/// (`.obj`, `.ply` binary, `.glb`).
pub fn write_mesh(path: &Path, positions: &[f64], faces: &[[usize; 3]]) -> Result<(), MeshError> {
    let n = positions.len() / 3;
    if !positions.len().is_multiple_of(3) {
        return Err(MeshError::Write {
            path: path.to_path_buf(),
            message: format!("{} coordinates is not a multiple of 3", positions.len()),
        });
    }
    if let Some((k, f)) = faces
        .iter()
        .enumerate()
        .find(|(_, f)| f.iter().any(|&v| v >= n))
    {
        return Err(MeshError::Write {
            path: path.to_path_buf(),
            message: format!("face {k} {f:?} refers past the {n} vertices"),
        });
    }
    match MeshFormat::from_path(path)? {
        MeshFormat::Obj => write_atomically(path, |w| obj::write_obj_to(w, positions, faces)),
        MeshFormat::Ply => write_atomically(path, |w| ply::write_ply_to(w, positions, faces)),
        MeshFormat::Glb => {
            let bytes = gltf::glb_bytes(positions, faces).map_err(|message| MeshError::Write {
                path: path.to_path_buf(),
                message,
            })?;
            write_atomically(path, |w| w.write_all(&bytes))
        }
        MeshFormat::Off | MeshFormat::Gltf => Err(MeshError::Write {
            path: path.to_path_buf(),
            message: "writing is supported for .obj, .ply and .glb".into(),
        }),
    }
}
