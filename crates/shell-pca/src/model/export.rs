//! Mode paths as one glTF binary (`.glb`) per model: the mean as the base
//! mesh, every frame of every stored mode path as a morph target
//! (displacement from the mean), and one animation per path that plays
//! its frames from `−S σ` to `+S σ` and back, so any glTF viewer (Blender,
//! three.js) can play the modes.

use std::path::Path;

use super::ShapeModel;
use super::file::ModelFileError;

/// Seconds between two key frames of an animation.
pub const FRAME_SECONDS: f32 = 0.25;

fn push_f32s(bin: &mut Vec<u8>, values: impl IntoIterator<Item = f32>) -> (usize, usize) {
    let start = bin.len();
    for v in values {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    (start, bin.len() - start)
}

fn bounds(values: &[f32]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in values.chunks_exact(3) {
        for j in 0..3 {
            lo[j] = lo[j].min(p[j]);
            hi[j] = hi[j].max(p[j]);
        }
    }
    (lo, hi)
}

/// The GLB of `model`'s stored mode paths.
pub fn mode_paths_glb(model: &ShapeModel) -> Result<Vec<u8>, ModelFileError> {
    let paths = model
        .mode_paths
        .as_ref()
        .ok_or_else(|| ModelFileError::Write("the model has no stored mode paths".into()))?;
    let n = model.mean.len() / 3;
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut add_view = |start: usize, len: usize, target: Option<u32>| {
        let mut v = serde_json::json!({ "buffer": 0, "byteOffset": start, "byteLength": len });
        if let Some(t) = target {
            v["target"] = t.into();
        }
        views.push(v);
        views.len() - 1
    };
    let mean: Vec<f32> = model.mean.iter().map(|&v| v as f32).collect();
    let (s, l) = push_f32s(&mut bin, mean.iter().copied());
    let (lo, hi) = bounds(&mean);
    let v = add_view(s, l, Some(34962));
    accessors.push(serde_json::json!({ "bufferView": v, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi }));
    let start = bin.len();
    for f in &model.faces {
        for &i in f {
            bin.extend_from_slice(&(i as u32).to_le_bytes());
        }
    }
    let v = add_view(start, bin.len() - start, Some(34963));
    accessors.push(serde_json::json!({ "bufferView": v, "componentType": 5125, "count": model.faces.len() * 3, "type": "SCALAR" }));

    // Morph targets: (name, path index, frame index) for every non-mean frame.
    let mut sequences: Vec<(String, &Vec<Vec<f64>>)> = Vec::new();
    for (k, frames) in paths.linear.iter().enumerate() {
        sequences.push((format!("mode{}_linear", k + 1), frames));
    }
    if let Some(shot) = &paths.shot {
        for (k, frames) in shot.iter().enumerate() {
            sequences.push((format!("mode{}_shot", k + 1), frames));
        }
    }
    let centre = paths.sigma_values.len() / 2;
    let mut targets = Vec::new();
    let mut target_names = Vec::new();
    // target_of[sequence][frame] = Some(target index).
    let mut target_of = vec![vec![None; paths.sigma_values.len()]; sequences.len()];
    for (q, (name, frames)) in sequences.iter().enumerate() {
        for (j, x) in frames.iter().enumerate() {
            if j == centre {
                continue;
            }
            let d: Vec<f32> = x
                .iter()
                .zip(&model.mean)
                .map(|(a, b)| (a - b) as f32)
                .collect();
            let (s, l) = push_f32s(&mut bin, d.iter().copied());
            let (lo, hi) = bounds(&d);
            let v = add_view(s, l, Some(34962));
            accessors.push(serde_json::json!({ "bufferView": v, "componentType": 5126, "count": n, "type": "VEC3", "min": lo, "max": hi }));
            targets.push(serde_json::json!({ "POSITION": accessors.len() - 1 }));
            target_names.push(format!("{name}_{:+.2}sigma", paths.sigma_values[j]));
            target_of[q][j] = Some(targets.len() - 1);
        }
    }
    // One animation per sequence: frames 0..F then back to 0.
    let frames = paths.sigma_values.len();
    let order: Vec<usize> = (0..frames).chain((0..frames - 1).rev()).collect();
    let times: Vec<f32> = (0..order.len()).map(|i| i as f32 * FRAME_SECONDS).collect();
    let (s, l) = push_f32s(&mut bin, times.iter().copied());
    let v = add_view(s, l, None);
    accessors.push(serde_json::json!({ "bufferView": v, "componentType": 5126, "count": times.len(), "type": "SCALAR",
        "min": [0.0], "max": [times.last().copied().unwrap_or(0.0)] }));
    let time_accessor = accessors.len() - 1;
    let mut animations = Vec::new();
    for (q, (name, _)) in sequences.iter().enumerate() {
        let mut weights = Vec::with_capacity(order.len() * targets.len());
        for &j in &order {
            for t in 0..targets.len() {
                weights.push(if target_of[q][j] == Some(t) {
                    1.0f32
                } else {
                    0.0
                });
            }
        }
        let (s, l) = push_f32s(&mut bin, weights.iter().copied());
        let v = add_view(s, l, None);
        accessors.push(serde_json::json!({ "bufferView": v, "componentType": 5126, "count": weights.len(), "type": "SCALAR" }));
        animations.push(serde_json::json!({
            "name": name,
            "samplers": [{ "input": time_accessor, "output": accessors.len() - 1, "interpolation": "LINEAR" }],
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "weights" } }]
        }));
    }
    let json = serde_json::json!({
        "asset": { "version": "2.0", "generator": "shellpca" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": format!("{} model", model.kind.name()) }],
        "meshes": [{
            "name": format!("{} mean", model.kind.name()),
            "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1, "mode": 4, "targets": targets }],
            "weights": vec![0.0; target_names.len()],
            "extras": { "targetNames": target_names }
        }],
        "animations": animations,
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": accessors,
    });
    crate::io::gltf::glb_container(&json, bin).map_err(ModelFileError::Write)
}

/// Writes [`mode_paths_glb`] to `path` atomically.
pub fn write_mode_paths_glb(model: &ShapeModel, path: &Path) -> Result<(), ModelFileError> {
    let bytes = mode_paths_glb(model)?;
    crate::io::write_atomically(path, |w| std::io::Write::write_all(w, &bytes))
        .map_err(|e| ModelFileError::Write(e.to_string()))
}
