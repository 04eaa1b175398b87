//! `shellpca check` and the `--defects` policy (regression for the Shell
//! modes that were a collapsed triangle of one input, issue 4).

use std::path::Path;

mod common;

/// Four bent tubes, the third with vertex `a` of face 40 moved onto the
/// midpoint of the face's other edge (the face collapses in that shape only).
fn write_set(dir: &Path) -> usize {
    let (mut shapes, faces, _) = shell_pca::synthetic::demo_tubes(4);
    let face = 40;
    let [a, b, c] = faces[face];
    let x = &mut shapes[2];
    for d in 0..3 {
        x[3 * a + d] = 0.5 * (x[3 * b + d] + x[3 * c + d]);
    }
    x[3 * a] += 1e-6;
    for (k, x) in shapes.iter().enumerate() {
        shell_pca::io::write_mesh(&dir.join(format!("t{k}.ply")), x, &faces).unwrap();
    }
    face
}

fn run(args: &[&str]) -> std::process::Output {
    common::run(args).0
}

#[test]
fn check_names_the_file_face_and_vertices_and_exits_1() {
    let d = tempfile::tempdir().unwrap();
    let face = write_set(d.path());
    let out = run(&["check", d.path().to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("t2.ply: "), "{stdout}");
    assert!(stdout.contains(&format!("face {face} ")), "{stdout}");
    assert!(stdout.contains("1 of 4 shapes have defects"), "{stdout}");
    let out = run(&["check", d.path().to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let bad = v["defective_shapes"].as_array().unwrap();
    assert_eq!(bad.len(), 1);
    assert_eq!(bad[0]["index"], 2);
    assert!(
        bad[0]["defects"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["face"] == face)
    );
}

#[test]
fn mean_refuses_exclude_drops_and_repair_fixes_a_defective_shape() {
    let d = tempfile::tempdir().unwrap();
    let outputs = tempfile::tempdir().unwrap();
    write_set(d.path());
    let set = d.path().to_str().unwrap();
    let out_path = outputs.path().join("mean.ply");
    let out = out_path.to_str().unwrap();
    // Default: an error that names the file, and nothing written.
    let r = run(&["mean", set, "-o", out]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "{stderr}");
    assert!(
        stderr.contains("t2.ply") && stderr.contains("collapsed"),
        "{stderr}"
    );
    assert!(!out_path.exists());
    // Exclude: the mean of the three others.
    let r = run(&["mean", set, "-o", out, "--defects", "exclude", "--json"]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("excluded: ") && stderr.contains("t2.ply"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["shapes"], 3);
    // Repair: all four, the defect smoothed away.
    let r = run(&["mean", set, "-o", out, "--defects", "repair", "--json"]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("repaired: ") && !stderr.contains("not repaired"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["shapes"], 4);
    // The same with the others' detail, with the repair's own creases
    // smoothed, and with its rings widened where it is stuck.
    for (flag, value) in [
        ("--repair-smoothing", "detail"),
        ("--repair-creases", "smoothed"),
        ("--repair-rings", "widen-when-stuck"),
    ] {
        let r = run(&[
            "mean",
            set,
            "-o",
            out,
            "--defects",
            "repair",
            flag,
            value,
            "--json",
        ]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(
            r.status.success() && stderr.contains("repaired: ") && !stderr.contains("not repaired"),
            "{flag} {value}: {stderr}"
        );
    }
    // A Euclidean model only warns by default.
    let model = outputs.path().join("e.npz");
    let r = run(&[
        "build",
        set,
        "--kind",
        "euclidean",
        "--paths",
        "none",
        "-o",
        model.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: ") && stderr.contains("t2.ply"),
        "{stderr}"
    );
}
