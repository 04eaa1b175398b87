//! Where the real data sets are (tests, benchmarks and examples use them).

use std::path::PathBuf;

/// The environment variable that names the data folder.
pub const DATA_ENV: &str = "SHELLPCA_DATA";

/// The folder of real mesh sets: `$SHELLPCA_DATA` if set, else `default`
/// (typically `../shared/data` relative to the workspace); `None` if that is
/// not a folder, so callers can say clearly that they skip.
pub fn shared_data_dir(default: impl Into<PathBuf>) -> Option<PathBuf> {
    let dir = std::env::var_os(DATA_ENV)
        .map(PathBuf::from)
        .unwrap_or_else(|| default.into());
    dir.is_dir().then_some(dir)
}
