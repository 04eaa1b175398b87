//! Shared helpers of the CLI's integration tests.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs the `shellpca` binary with `args`: its output, and its stderr as
/// text (what the assertions print when they fail).
pub fn run(args: &[&str]) -> (Output, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shellpca"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, stderr)
}

/// `p` as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes the first `count` demo tubes into `dir` (created) as `t0.ply`,
/// `t1.ply`, … and returns them and their shared faces.
pub fn write_demo_tubes(dir: &Path, count: usize) -> (Vec<Vec<f64>>, Vec<[usize; 3]>) {
    std::fs::create_dir_all(dir).unwrap();
    let (shapes, faces, _) = shell_pca::synthetic::demo_tubes(count);
    for (k, x) in shapes.iter().enumerate() {
        shell_pca::io::write_mesh(&dir.join(format!("t{k}.ply")), x, &faces).unwrap();
    }
    (shapes, faces)
}
