//! glTF / GLB reader (the `gltf` crate) and GLB writer.

use std::borrow::Cow;
use std::path::Path;

use super::error::MeshError;
use super::mesh::PolygonMesh;

fn gltf_error(path: &Path, message: impl Into<String>) -> MeshError {
    MeshError::Gltf {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Reads the first primitive of the first mesh, or of the mesh called
/// `mesh_name`. Only triangle primitives are accepted.
pub fn read_gltf(path: &Path, mesh_name: Option<&str>) -> Result<PolygonMesh, MeshError> {
    let doc = gltf::Gltf::open(path).map_err(|e| gltf_error(path, e.to_string()))?;
    let base = path.parent();
    let buffers = gltf::import_buffers(&doc.document, base, doc.blob.clone())
        .map_err(|e| gltf_error(path, format!("cannot load buffers: {e}")))?;
    let mesh = match mesh_name {
        Some(name) => doc
            .document
            .meshes()
            .find(|m| m.name() == Some(name))
            .ok_or_else(|| {
                let names: Vec<String> = doc
                    .document
                    .meshes()
                    .map(|m| m.name().unwrap_or("<unnamed>").to_string())
                    .collect();
                gltf_error(path, format!("no mesh named {name:?} (meshes: {names:?})"))
            })?,
        None => doc
            .document
            .meshes()
            .next()
            .ok_or_else(|| gltf_error(path, "the document has no mesh"))?,
    };
    let prim = mesh
        .primitives()
        .next()
        .ok_or_else(|| gltf_error(path, "the mesh has no primitive"))?;
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(gltf_error(
            path,
            format!(
                "primitive mode {:?}, only triangles are supported",
                prim.mode()
            ),
        ));
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<f64> = reader
        .read_positions()
        .ok_or_else(|| gltf_error(path, "the primitive has no POSITION attribute"))?
        .flat_map(|p| p.map(f64::from))
        .collect();
    let n = positions.len() / 3;
    let indices: Vec<usize> = match reader.read_indices() {
        Some(ix) => ix.into_u32().map(|i| i as usize).collect(),
        None => (0..n).collect(),
    };
    if !indices.len().is_multiple_of(3) {
        return Err(gltf_error(
            path,
            format!("{} indices is not a multiple of 3", indices.len()),
        ));
    }
    Ok(PolygonMesh {
        positions,
        polygons: indices.chunks_exact(3).map(|c| c.to_vec()).collect(),
    })
}

/// The GLB bytes of one triangle mesh (positions stored as `f32`, as glTF
/// requires; indices `u32`).
pub(crate) fn glb_bytes(positions: &[f64], faces: &[[usize; 3]]) -> Result<Vec<u8>, String> {
    let n = positions.len() / 3;
    let mut bin = Vec::with_capacity(n * 12 + faces.len() * 12);
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in positions.chunks_exact(3) {
        for j in 0..3 {
            let v = p[j] as f32;
            lo[j] = lo[j].min(v);
            hi[j] = hi[j].max(v);
            bin.extend_from_slice(&v.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for f in faces {
        for &i in f {
            bin.extend_from_slice(&(i as u32).to_le_bytes());
        }
    }
    let idx_len = bin.len() - pos_len;
    let json = serde_json::json!({
        "asset": { "version": "2.0", "generator": "shellpca" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1, "mode": 4 }] }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": pos_len, "target": 34962 },
            { "buffer": 0, "byteOffset": pos_len, "byteLength": idx_len, "target": 34963 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
              "min": lo, "max": hi },
            { "bufferView": 1, "componentType": 5125, "count": faces.len() * 3, "type": "SCALAR" }
        ]
    });
    glb_container(&json, bin)
}

/// A GLB file of the glTF `json` and its binary buffer `bin` (both padded
/// to 4 bytes as the container requires).
pub(crate) fn glb_container(json: &serde_json::Value, mut bin: Vec<u8>) -> Result<Vec<u8>, String> {
    let mut json = serde_json::to_vec(json).map_err(|e| e.to_string())?;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: (12 + 8 + json.len() + 8 + bin.len()) as u32,
        },
        json: Cow::Owned(json),
        bin: Some(Cow::Owned(bin)),
    };
    glb.to_vec().map_err(|e| e.to_string())
}
