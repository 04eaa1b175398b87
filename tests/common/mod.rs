//! Shared helpers of the workspace-level integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The real-data folder (`SHELLPCA_DATA` or `../shared/data`), or `None`
/// after saying clearly that the calling test skips.
pub fn data_dir(test: &str) -> Option<PathBuf> {
    let default = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let found = shell_pca::data::shared_data_dir(&default);
    if found.is_none() {
        eprintln!(
            "SKIPPED {test}: needs the data folder {} (or SHELLPCA_DATA)",
            default.display()
        );
    }
    found
}

/// The mesh set of `files`, loaded with the default options and repaired
/// as `--defects repair` does (default thresholds and rounds).
pub fn load_repaired(files: &[PathBuf]) -> shell_pca::io::MeshSet {
    let mut set = shell_pca::io::load_mesh_set(files, &Default::default()).unwrap();
    shell_pca::defects::repair_defects(
        &set.topology,
        &mut set.shapes,
        &shell_pca::defects::DefectOptions::default(),
        shell_pca::defects::DEFAULT_REPAIR_ROUNDS,
    );
    set
}

pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
