//! Shared helpers of the workspace-level integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The real-data folder (`SHELLPCA_DATA` or `../shared/data`), or `None`
/// after saying clearly that the calling test skips.
pub fn data_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("SHELLPCA_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED {test}: needs the data folder {} (or SHELLPCA_DATA)",
            dir.display()
        );
        None
    }
}

pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
