//! `shellpca simplify` on demo tubes.

use std::path::Path;

use shell_pca::io::{LoadOptions, load_mesh_set, read_mesh};

mod common;
use common::{run, s};

/// The coarse vertex → input vertex map written next to the meshes.
fn kept_vertices(dir: &Path) -> Vec<usize> {
    std::fs::read_to_string(dir.join("kept-vertices.txt"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.parse().unwrap())
        .collect()
}

#[test]
fn simplify_writes_a_coarse_set_in_correspondence_and_held_out_shapes_follow() {
    let d = tempfile::tempdir().unwrap();
    let shapes_dir = d.path().join("shapes");
    std::fs::create_dir_all(&shapes_dir).unwrap();
    let held_dir = d.path().join("held");
    std::fs::create_dir_all(&held_dir).unwrap();
    let (shapes, faces, _) = shell_pca::synthetic::demo_tubes(5);
    for (k, x) in shapes.iter().enumerate().take(4) {
        shell_pca::io::write_mesh(&shapes_dir.join(format!("t{k}.ply")), x, &faces).unwrap();
    }
    // A folder of held-out shapes (here one).
    shell_pca::io::write_mesh(&held_dir.join("t4.ply"), &shapes[4], &faces).unwrap();
    let n = shapes[0].len() / 3;
    let target = (0.3 * n as f64).round() as usize;

    let out_dir = d.path().join("coarse");
    let (out, stderr) = run(&[
        "simplify",
        s(&shapes_dir),
        "--also",
        s(&held_dir),
        "--fraction",
        "0.3",
        "--format",
        "ply",
        "-o",
        s(&out_dir),
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["shapes"], 5);
    assert_eq!(summary["chosen_by"], 4);
    assert_eq!(summary["vertices"][0], n);
    assert_eq!(summary["vertices"][1], target, "{summary}");

    // One coarse mesh per input, named after it, sharing one valid
    // connectivity; each coarse vertex is its input vertex, unmoved.
    let kept = kept_vertices(&out_dir);
    assert_eq!(kept.len(), target);
    assert!(kept.windows(2).all(|w| w[0] < w[1]));
    let files: Vec<_> = (0..5).map(|k| out_dir.join(format!("t{k}.ply"))).collect();
    let coarse = load_mesh_set(&files, &LoadOptions::default()).unwrap();
    assert_eq!(coarse.vertex_count(), target);
    assert!(coarse.faces.len() < faces.len());
    for (x, fine) in coarse.shapes.iter().zip(&shapes) {
        for (c, &v) in kept.iter().enumerate() {
            assert_eq!(x[3 * c..3 * c + 3], fine[3 * v..3 * v + 3]);
        }
    }

    // The held-out shape follows the collapses but does not choose them.
    let alone = d.path().join("alone");
    let (out, stderr) = run(&[
        "simplify",
        s(&shapes_dir),
        "--vertices",
        &target.to_string(),
        "--format",
        "ply",
        "-o",
        s(&alone),
    ]);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(kept_vertices(&alone), kept);
    let a = read_mesh(&alone.join("t0.ply"), &LoadOptions::default()).unwrap();
    assert_eq!(a.faces, coarse.faces);
    assert!(!alone.join("t4.ply").exists());
}

#[test]
fn simplify_refuses_bad_requests_before_writing_anything() {
    let d = tempfile::tempdir().unwrap();
    let (shapes, faces, _) = shell_pca::synthetic::demo_tubes(3);
    let a = d.path().join("a");
    let b = d.path().join("b");
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    shell_pca::io::write_mesh(&a.join("t.ply"), &shapes[0], &faces).unwrap();
    shell_pca::io::write_mesh(&b.join("t.ply"), &shapes[1], &faces).unwrap();
    shell_pca::io::write_mesh(&a.join("u.ply"), &shapes[2], &faces).unwrap();
    // A different connectivity: one face dropped.
    let other = d.path().join("other.ply");
    shell_pca::io::write_mesh(&other, &shapes[2], &faces[1..]).unwrap();
    let out_dir = d.path().join("out");
    let cases: [(Vec<String>, &str); 5] = [
        (
            vec![s(&a.join("t.ply")).into(), s(&b.join("t.ply")).into()],
            "would both be written to",
        ),
        (
            vec![s(&a).into(), "--fraction".into(), "1.5".into()],
            "--fraction must lie in (0, 1]",
        ),
        (
            vec![s(&a).into(), "--vertices".into(), "2".into()],
            "--vertices 2: the coarse mesh needs at least 4 vertices",
        ),
        (
            vec![s(&a).into(), "--fraction".into(), "0.001".into()],
            "--fraction 0.001 of 842 vertices leaves 1",
        ),
        (
            vec![s(&a).into(), "--also".into(), s(&other).into()],
            "other.ply",
        ),
    ];
    for (args, expected) in cases {
        let mut full: Vec<&str> = vec!["simplify"];
        full.extend(args.iter().map(String::as_str));
        if !args.iter().any(|x| x == "--fraction" || x == "--vertices") {
            full.extend(["--vertices", "40"]);
        }
        full.extend(["-o", s(&out_dir)]);
        let (out, stderr) = run(&full);
        assert!(!out.status.success(), "{full:?} succeeded");
        assert!(stderr.contains(expected), "{full:?}: {stderr}");
        assert!(!out_dir.exists(), "{full:?} wrote {}", out_dir.display());
    }
    // Neither --vertices nor --fraction.
    let (out, stderr) = run(&["simplify", s(&a), "-o", s(&out_dir)]);
    assert!(!out.status.success());
    assert!(stderr.contains("--vertices"), "{stderr}");
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    let n = (a.len() / 3) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / n).sqrt()
}

#[test]
fn prolong_brings_a_simplified_set_back_to_the_input_resolution() {
    let d = tempfile::tempdir().unwrap();
    let shapes_dir = d.path().join("shapes");
    let (shapes, faces) = common::write_demo_tubes(&shapes_dir, 4);
    let coarse_dir = d.path().join("coarse");
    let (out, stderr) = run(&[
        "simplify",
        s(&shapes_dir),
        "--fraction",
        "0.3",
        "--format",
        "ply",
        "-o",
        s(&coarse_dir),
    ]);
    assert!(out.status.success(), "{stderr}");
    // A coarse shape that is a rigid motion of t0's (a quarter turn about z
    // and a shift) must come back as t0 moved the same way.
    let t0 = read_mesh(&coarse_dir.join("t0.ply"), &LoadOptions::default()).unwrap();
    let turn = |x: &[f64]| -> Vec<f64> {
        x.chunks_exact(3)
            .flat_map(|p| [-p[1] + 0.5, p[0] - 0.25, p[2] + 1.0])
            .collect()
    };
    shell_pca::io::write_mesh(
        &coarse_dir.join("moved.ply"),
        &turn(&t0.positions),
        &t0.faces,
    )
    .unwrap();

    let fine_dir = d.path().join("fine");
    let mut args: Vec<String> = vec!["prolong".into()];
    args.extend((0..4).map(|k| s(&coarse_dir.join(format!("t{k}.ply"))).to_string()));
    args.push(s(&coarse_dir.join("moved.ply")).into());
    args.extend([
        "--simplification".into(),
        s(&coarse_dir).into(),
        "--reference".into(),
        s(&shapes_dir.join("t0.ply")).into(),
        "-o".into(),
        s(&fine_dir).into(),
        "--json".into(),
    ]);
    let (out, stderr) = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["vertices"][1], shapes[0].len() / 3, "{summary}");
    assert_eq!(summary["files"].as_array().unwrap().len(), 5);
    let fine = |name: &str| {
        let m = read_mesh(&fine_dir.join(name), &LoadOptions::default()).unwrap();
        assert_eq!(m.faces, faces, "{name}");
        m.positions
    };
    let size = rms(&shapes[0], &vec![0.0; shapes[0].len()]);
    // The reference itself, and its rigid motion, exactly.
    assert!(rms(&fine("t0.obj"), &shapes[0]) < 1e-9 * size);
    assert!(rms(&fine("moved.obj"), &turn(&shapes[0])) < 1e-9 * size);
    // A bent tube gets t0's detail on its own coarse shape: far closer to
    // the true fine tube than the two tubes are to each other.
    for k in 1..4 {
        let error = rms(&fine(&format!("t{k}.obj")), &shapes[k]);
        let apart = rms(&shapes[k], &shapes[0]);
        assert!(error < 0.02 * apart, "t{k}: {error} vs {apart}");
    }

    // Refused, naming what is wrong, with nothing written: a shape of
    // another resolution; the right vertex count but other faces (here the
    // same triangles in another order, as another simplification would
    // give); a broken record file.
    let t1 = read_mesh(&coarse_dir.join("t1.ply"), &LoadOptions::default()).unwrap();
    let reordered: Vec<[usize; 3]> = t1.faces.iter().rev().copied().collect();
    let elsewhere = d.path().join("elsewhere.ply");
    shell_pca::io::write_mesh(&elsewhere, &t1.positions, &reordered).unwrap();
    // The broken record: a copy of the simplification with a word in it.
    let broken = d.path().join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    for entry in std::fs::read_dir(&coarse_dir).unwrap() {
        let from = entry.unwrap().path();
        std::fs::copy(&from, broken.join(from.file_name().unwrap())).unwrap();
    }
    let reps = broken.join("representatives.txt");
    let text = std::fs::read_to_string(&reps).unwrap();
    std::fs::write(&reps, text.replacen("\n0\n", "\nzero\n", 1)).unwrap();
    let cases = [
        (
            shapes_dir.join("t1.ply"),
            &coarse_dir,
            ["t1.ply", "coarse vertices"],
        ),
        (elsewhere, &coarse_dir, ["elsewhere.ply", "faces differ"]),
        (
            broken.join("t1.ply"),
            &broken,
            ["representatives.txt line", "\"zero\""],
        ),
    ];
    for (coarse, simplification, named) in &cases {
        let (out, stderr) = run(&[
            "prolong",
            s(coarse),
            "--simplification",
            s(simplification),
            "--reference",
            s(&shapes_dir.join("t0.ply")),
            "-o",
            s(&d.path().join("x")),
        ]);
        assert!(!out.status.success(), "{}", coarse.display());
        assert!(named.iter().all(|n| stderr.contains(n)), "{stderr}");
    }
    assert!(!d.path().join("x").exists());
}
