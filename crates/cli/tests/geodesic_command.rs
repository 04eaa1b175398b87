//! `shellpca geodesic` and `shellpca shoot` on coarse bent tubes.

use std::path::Path;
use std::process::Command;

fn write_tubes(dir: &Path) -> (Vec<Vec<f64>>, Vec<[usize; 3]>) {
    let mut shapes = Vec::new();
    let mut faces = Vec::new();
    for (k, angle) in [0.2, 0.9].into_iter().enumerate() {
        let (x, f) = shell_pca::synthetic::bent_tube(12, 16, 4.0, 0.4, 0.6, angle, 0.4 * k as f64);
        shell_pca::io::write_mesh(&dir.join(format!("t{k}.ply")), &x, &f).unwrap();
        shapes.push(x);
        faces = f;
    }
    (shapes, faces)
}

fn run(args: &[&str]) -> (std::process::Output, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_shellpca"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, stderr)
}

#[test]
fn geodesic_writes_k_plus_one_frames_and_beats_the_linear_blend() {
    let d = tempfile::tempdir().unwrap();
    let (shapes, faces) = write_tubes(d.path());
    let out_dir = d.path().join("geo");
    let (out, stderr) = run(&[
        "geodesic",
        d.path().join("t0.ply").to_str().unwrap(),
        d.path().join("t1.ply").to_str().unwrap(),
        "--steps",
        "4",
        "-o",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("K =   4  iter"), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames"].as_array().unwrap().len(), 5);
    assert!(v["path_energy"].as_f64().unwrap() < v["linear_blend_energy"].as_f64().unwrap());
    assert!(v["final_gradient_norm"].as_f64().unwrap() <= v["tolerance"].as_f64().unwrap());
    let first =
        shell_pca::io::read_mesh(&out_dir.join("frame_000.ply"), &Default::default()).unwrap();
    assert_eq!(first.faces, faces);
    assert_eq!(first.positions, shapes[0]);
    assert_eq!(
        std::fs::read_dir(&out_dir).unwrap().count(),
        5,
        "no temporaries left"
    );
}

#[test]
fn shoot_extrapolates_and_reports_each_step() {
    let d = tempfile::tempdir().unwrap();
    let (shapes, faces) = write_tubes(d.path());
    // A small first step: a tenth of the way from t0 to t1.
    let near: Vec<f64> = shapes[0]
        .iter()
        .zip(&shell_pca::align::align_to(&shapes[1], &shapes[0]))
        .map(|(a, b)| a + 0.1 * (b - a))
        .collect();
    shell_pca::io::write_mesh(&d.path().join("near.ply"), &near, &faces).unwrap();
    let out_dir = d.path().join("shot");
    let (out, stderr) = run(&[
        "shoot",
        d.path().join("t0.ply").to_str().unwrap(),
        d.path().join("near.ply").to_str().unwrap(),
        "--steps",
        "3",
        "-o",
        out_dir.to_str().unwrap(),
        "--format",
        "obj",
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("step   3:") && stderr.contains("residual"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], true);
    assert_eq!(v["frames"].as_array().unwrap().len(), 5);
    assert!(out_dir.join("frame_004.obj").exists());
    // Constant speed along a geodesic: the segment energies barely change.
    let w: Vec<f64> = v["segment_energies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(w.iter().all(|x| (x / w[0] - 1.0).abs() < 0.1), "{w:?}");
}

#[test]
fn mismatched_shapes_name_the_file() {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let (x, f) = shell_pca::synthetic::icosphere(1);
    shell_pca::io::write_mesh(&d.path().join("ball.ply"), &x, &f).unwrap();
    let (out, stderr) = run(&[
        "geodesic",
        d.path().join("t0.ply").to_str().unwrap(),
        d.path().join("ball.ply").to_str().unwrap(),
        "-o",
        d.path().join("g").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(stderr.contains("ball.ply"), "{stderr}");
}
