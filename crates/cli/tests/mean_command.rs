//! `shellpca mean`: progress on stderr, JSON summary, atomically written output.

use std::process::Command;

mod common;

/// A temporary folder with four demo tubes as PLY, and their faces.
fn tube_folder() -> (tempfile::TempDir, Vec<[usize; 3]>) {
    let d = tempfile::tempdir().unwrap();
    let (_, faces) = common::write_demo_tubes(d.path(), 4);
    (d, faces)
}

/// `shellpca mean <folder> -o <out> <extra...> --json`.
fn run_mean(
    folder: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shellpca"))
        .args([
            "mean",
            folder.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .arg("--json")
        .output()
        .unwrap()
}

#[test]
fn mean_of_demo_tubes_converges_and_writes_the_mesh() {
    let (d, faces) = tube_folder();
    let out_path = d.path().join("out/mean.obj");
    std::fs::create_dir_all(out_path.parent().unwrap()).unwrap();
    let out = run_mean(d.path(), &out_path, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("iter    1") && stderr.contains("|grad F|"),
        "{stderr}"
    );
    assert!(stderr.contains("default: gamma = (1e-5/3)"), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], true, "{v}");
    assert!(v["final_gradient_norm"].as_f64().unwrap() <= v["tolerance"].as_f64().unwrap());
    assert!(v["energy_sum"].as_f64().unwrap() < v["initial_energy_sum"].as_f64().unwrap());
    let mean = shell_pca::io::read_mesh(&out_path, &Default::default()).unwrap();
    assert_eq!(mean.faces, faces);
    // Only the output itself in the folder: no temporary left behind.
    assert_eq!(
        std::fs::read_dir(out_path.parent().unwrap())
            .unwrap()
            .count(),
        1
    );
}

#[test]
fn mean_with_two_levels_reports_each_level() {
    let (d, faces) = tube_folder();
    let outputs = tempfile::tempdir().unwrap();
    let out_path = outputs.path().join("mean.ply");
    let out = run_mean(d.path(), &out_path, &["--levels", "2"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("level 0  iter") && stderr.contains("level 1  iter"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let levels = v["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 2, "{v}");
    assert!(levels[0]["vertices"].as_u64().unwrap() < levels[1]["vertices"].as_u64().unwrap());
    let vertices = 1 + faces.iter().flatten().max().unwrap();
    assert_eq!(levels[1]["vertices"], vertices);
    assert_eq!(v["converged"], true);
    // The coarsest level from every tube (4 < the default 10 starts), one
    // of them chosen and named on stderr.
    let starts = v["coarse_starts"].as_array().unwrap();
    assert_eq!(starts.len(), 4, "{v}");
    assert_eq!(starts.iter().filter(|c| c["chosen"] == true).count(), 1);
    assert!(stderr.contains("solved from up to 4 starts"), "{stderr}");
    assert!(stderr.contains("<- lowest, goes on"), "{stderr}");
    let one = run_mean(
        d.path(),
        &out_path,
        &["--levels", "2", "--coarse-starts", "1"],
    );
    let v: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    assert_eq!(v["coarse_starts"].as_array().unwrap().len(), 0, "{v}");
}

#[test]
fn a_mean_stopped_short_of_the_tolerance_exits_with_status_2_and_says_so() {
    let (d, _) = tube_folder();
    let outputs = tempfile::tempdir().unwrap();
    let out_path = outputs.path().join("mean.ply");
    let out = run_mean(d.path(), &out_path, &["--max-iterations", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("did not reach the tolerance (MaxIterations)"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], false);
    assert_eq!(v["converged_to_round_off"], false);
    // The last iterate is still written, whole.
    assert!(shell_pca::io::read_mesh(&out_path, &Default::default()).is_ok());
}
