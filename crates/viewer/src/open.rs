//! Opening things: model files, single meshes, mesh sets (desktop) and the
//! bundled demo models.
//!
//! A single mesh opens as a model with no modes (to look at, colour by
//! nothing but its shape); a mesh set opens as a Euclidean PCA model built
//! on the spot (Procrustes mean, linear mode paths — no solving), since a
//! Shell model needs the elastic mean (`shellpca build --kind shell`).

use std::path::Path;

use shell_energy::ShellParams;
use shell_pca::model::{ModelKind, ShapeModel};

use crate::scene::{LoadedModel, OpenError, display_name};

/// The demo models `shellpca demo` builds from its embedded bent tubes
/// (regenerate with `scripts/make-demo-assets.sh`; a test checks that
/// they are what the current code builds).
pub const DEMO_SHELL: &[u8] = include_bytes!("../../../assets/demo/shell.npz");
/// See [`DEMO_SHELL`].
pub const DEMO_EUCLIDEAN: &[u8] = include_bytes!("../../../assets/demo/euclidean.npz");

/// The bundled Shell and Euclidean models of the demo tubes (Shell first).
pub fn demo_models() -> Result<Vec<LoadedModel>, OpenError> {
    Ok(vec![
        LoadedModel::from_bytes("demo/shell.npz", DEMO_SHELL.to_vec())?,
        LoadedModel::from_bytes("demo/euclidean.npz", DEMO_EUCLIDEAN.to_vec())?,
    ])
}

/// Opens a file's bytes: a `.npz` model, or an OBJ/PLY/OFF mesh.
pub fn open_bytes(name: &str, bytes: Vec<u8>) -> Result<LoadedModel, OpenError> {
    if name.to_ascii_lowercase().ends_with(".npz") {
        return LoadedModel::from_bytes(name, bytes);
    }
    let mesh = shell_pca::io::mesh_from_bytes(&bytes, Path::new(name))?;
    single_mesh_model(&display_name(name), mesh.positions, mesh.faces)
}

/// A model with the mesh as its mean and no modes.
pub fn single_mesh_model(
    name: &str,
    positions: Vec<f64>,
    faces: Vec<[usize; 3]>,
) -> Result<LoadedModel, OpenError> {
    let params = ShellParams::for_shape(&positions);
    let model = ShapeModel {
        kind: ModelKind::Euclidean,
        faces,
        mean: positions,
        modes: Vec::new(),
        eigenvalues: Vec::new(),
        training_count: 1,
        tangents: shell_pca::model::Tangents::Displacements,
        coefficients: Vec::new(),
        dropped: 0,
        params,
        mean_report: None,
        mean_levels: None,
        mode_paths: None,
        provenance: format!("mesh {name}"),
    };
    LoadedModel::new(name, model)
}

/// Opens paths given on the command line or typed in (desktop): one or two
/// `.npz` models, one mesh, or a mesh set (a folder, or several mesh
/// files in correspondence).
#[cfg(not(target_arch = "wasm32"))]
pub fn open_paths(paths: &[std::path::PathBuf]) -> Result<Vec<LoadedModel>, OpenError> {
    use shell_pca::io::{LoadOptions, load_mesh_set, read_mesh};
    use shell_pca::model::{BuildOptions, build_model, file::load_model};

    let is_model = |p: &Path| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npz"));
    if !paths.is_empty() && paths.iter().all(|p| is_model(p)) {
        return paths
            .iter()
            .map(|p| {
                let model = load_model(p)?;
                LoadedModel::new(display_name(&p.to_string_lossy()), model)
            })
            .collect();
    }
    if let [one] = paths
        && one.is_file()
    {
        let mesh = read_mesh(one, &LoadOptions::default())?;
        let name = display_name(&one.to_string_lossy());
        return Ok(vec![single_mesh_model(&name, mesh.positions, mesh.faces)?]);
    }
    let set = load_mesh_set(paths, &LoadOptions::default())?;
    let label = paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let shapes = set.shape_slices();
    let params = ShellParams::for_shape(shapes[0]);
    let options = BuildOptions::new(ModelKind::Euclidean, params);
    let mut model =
        build_model(&shapes, &set.faces, &options, |_| {}).map_err(|source| OpenError::Build {
            path: label.clone(),
            source,
        })?;
    model.provenance = format!("Euclidean PCA of {label} (built by the viewer)");
    Ok(vec![LoadedModel::new(display_name(&label), model)?])
}
