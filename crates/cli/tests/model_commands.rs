//! `shellpca build | modes | synth | project | sample | eval` on demo tubes.

use std::path::Path;

mod common;
use common::{run, s};

/// `count` demo tubes written as `shapes/t{k}.ply` under `dir`; the folder.
fn write_tubes(dir: &Path, count: usize) -> std::path::PathBuf {
    let shapes_dir = dir.join("shapes");
    common::write_demo_tubes(&shapes_dir, count);
    shapes_dir
}

#[test]
fn build_then_use_a_shell_model_end_to_end() {
    let d = tempfile::tempdir().unwrap();
    let shapes_dir = d.path().join("shapes");
    // The tubes are kept to damage one below.
    let (shapes, faces) = common::write_demo_tubes(&shapes_dir, 5);
    let model = d.path().join("out/shell.npz");
    let (out, stderr) = run(&[
        "build",
        s(&shapes_dir),
        "--kind",
        "shell",
        "-o",
        s(&model),
        "--path-modes",
        "2",
        "--frames-per-side",
        "2",
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("mean iter") && stderr.contains("mode 2 path (shot) done"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["kind"], "shell");
    let c = v["compactness"].as_array().unwrap();
    assert!((c.last().unwrap().as_f64().unwrap() - 1.0).abs() < 1e-12);

    let modes_dir = d.path().join("modes");
    let (out, stderr) = run(&["modes", s(&model), "-o", s(&modes_dir), "--glb"]);
    assert!(out.status.success(), "{stderr}");
    // The GLB: a mesh with one morph target per non-mean frame (2 modes x
    // 2 kinds x 4 frames) and one animation per path, readable by gltf.
    let (doc, buffers, _) = gltf::import(modes_dir.join("modes.glb")).unwrap();
    let mesh = doc.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), 16);
    assert_eq!(doc.animations().count(), 4);
    let names: Vec<String> = doc
        .animations()
        .map(|a| a.name().unwrap().to_string())
        .collect();
    assert!(names.contains(&"mode2_shot".to_string()), "{names:?}");
    // Base + the +1σ-side last target of mode 1 linear = that frame.
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let (disp, _, _) = reader.read_morph_targets().nth(3).unwrap();
    let last: Vec<[f32; 3]> = disp.unwrap().collect();
    let frame = shell_pca::io::read_mesh(
        &modes_dir.join("mode_1_linear/frame_004.ply"),
        &Default::default(),
    )
    .unwrap();
    for (i, (b, t)) in base.iter().zip(&last).enumerate() {
        for j in 0..3 {
            assert!((b[j] + t[j] - frame.positions[3 * i + j] as f32).abs() < 1e-4);
        }
    }
    assert!(modes_dir.join("mode_2_shot/frame_004.ply").exists());
    assert!(modes_dir.join("mode_1_linear/frame_000.ply").exists());

    let rec = d.path().join("rec.ply");
    let (out, stderr) = run(&[
        "project",
        s(&model),
        s(&shapes_dir.join("t2.ply")),
        "-o",
        s(&rec),
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // All modes: a training shape comes back (linear reconstruction).
    assert!(v["mean_vertex_distance"].as_f64().unwrap() < 1e-8, "{v}");
    let clean = v["coefficients_sigma"].as_array().unwrap().clone();
    // Written where the projected shape lies (`--frame shape`, the
    // default): it overlays t2.ply itself; `--frame model` leaves it in the
    // mean's frame, a rigid motion away.
    let size = shell_pca::align::rms_distance(&shapes[2], &vec![0.0; shapes[2].len()]);
    let written = shell_pca::io::read_mesh(&rec, &Default::default()).unwrap();
    let off = shell_pca::align::rms_distance(&written.positions, &shapes[2]);
    assert!(off < 1e-8 * size, "{off}");
    let rec_model = d.path().join("rec-model.ply");
    let (out, stderr) = run(&[
        "project",
        s(&model),
        s(&shapes_dir.join("t2.ply")),
        "-o",
        s(&rec_model),
        "--frame",
        "model",
    ]);
    assert!(out.status.success(), "{stderr}");
    let in_model = shell_pca::io::read_mesh(&rec_model, &Default::default()).unwrap();
    let back = shell_pca::align::align_to(&in_model.positions, &shapes[2]);
    assert!(shell_pca::align::rms_distance(&back, &shapes[2]) < 1e-8 * size);

    // The same shape with a collapsed face: refused against the model's
    // mean by default (it would dominate the projection), projected as the
    // clean shape nearly is once repaired.
    let mut damaged = shapes[2].clone();
    let [a, b, c] = faces[40];
    for j in 0..3 {
        damaged[3 * a + j] = 0.5 * (shapes[2][3 * b + j] + shapes[2][3 * c + j]);
    }
    let damaged_path = d.path().join("t2_damaged.ply");
    shell_pca::io::write_mesh(&damaged_path, &damaged, &faces).unwrap();
    let (out, stderr) = run(&["project", s(&model), s(&damaged_path), "-o", s(&rec)]);
    assert!(!out.status.success());
    assert!(
        stderr.contains("t2_damaged.ply") && stderr.contains("relative to the model's mean"),
        "{stderr}"
    );
    let (out, stderr) = run(&[
        "project",
        s(&model),
        s(&damaged_path),
        "-o",
        s(&rec),
        "--json",
        "--defects",
        "repair",
    ]);
    assert!(
        out.status.success() && stderr.contains("repaired:"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let repaired = v["coefficients_sigma"].as_array().unwrap();
    eprintln!("clean {clean:?}, repaired {repaired:?}");
    for (x, y) in clean.iter().zip(repaired) {
        assert!(
            (x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < 0.1,
            "{clean:?} vs {repaired:?}"
        );
    }

    let samples = d.path().join("samples");
    let (out, stderr) = run(&[
        "sample",
        s(&model),
        "-n",
        "2",
        "-o",
        s(&samples),
        "--shot",
        "--steps",
        "2",
    ]);
    assert!(out.status.success(), "{stderr}");
    assert!(samples.join("sample_0001.ply").exists() && samples.join("coefficients.csv").exists());

    let synth = d.path().join("synth.obj");
    let (out, stderr) = run(&["synth", s(&model), "--coeffs", "1,-0.5", "-o", s(&synth)]);
    assert!(out.status.success(), "{stderr}");
    assert!(synth.exists());

    // A damaged model file is a clear error naming it.
    let broken = d.path().join("broken.npz");
    std::fs::write(&broken, b"not a zip").unwrap();
    let (out, stderr) = run(&["modes", s(&broken), "-o", s(&d.path().join("x"))]);
    assert!(!out.status.success());
    assert!(
        stderr.contains("broken.npz") && stderr.contains("npz"),
        "{stderr}"
    );
}

#[test]
fn eval_writes_tables_for_both_models() {
    let d = tempfile::tempdir().unwrap();
    let shapes_dir = write_tubes(d.path(), 4);
    let report = d.path().join("report");
    let (out, stderr) = run(&["eval", s(&shapes_dir), "-o", s(&report), "--samples", "20"]);
    assert!(out.status.success(), "{stderr}");
    let errors = std::fs::read_to_string(report.join("errors.csv")).unwrap();
    for needle in [
        "euclidean,generalisation,1,",
        "shell,generalisation,3,",
        "euclidean,specificity,1,",
        "shell,specificity,3,",
    ] {
        assert!(errors.contains(needle), "{needle} missing in\n{errors}");
    }
    let summary = std::fs::read_to_string(report.join("summary.md")).unwrap();
    assert!(summary.contains("| shell |") && summary.contains("| euclidean |"));
    for fig in [
        "compactness.svg",
        "generalisation_vertex.svg",
        "specificity_energy.svg",
    ] {
        let svg = std::fs::read_to_string(report.join(fig)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("Shell PCA") && svg.contains("<polyline"),
            "{fig}"
        );
        // The same figure as a PNG that decodes to the chart's size.
        let png = std::fs::read(report.join(fig.replace(".svg", ".png"))).unwrap();
        let info = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap();
        assert!(
            info.info().width >= 640 && info.info().height >= 400,
            "{fig}"
        );
    }
    // Resuming: with the folds kept, a second run reuses all of them and
    // writes the same tables.
    let (out, stderr) = run(&["eval", s(&shapes_dir), "-o", s(&report), "--samples", "20"]);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("resuming, 4 of 4 folds already done"),
        "{stderr}"
    );
    assert!(!stderr.contains("generalisation fold"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(report.join("errors.csv")).unwrap(),
        errors
    );
    let compactness = std::fs::read_to_string(report.join("compactness.csv")).unwrap();
    assert!(compactness.lines().count() >= 7);
    // Another setup (a different bending weight) must not reuse them.
    let (out, stderr) = run(&[
        "eval",
        s(&shapes_dir),
        "-o",
        s(&report),
        "--samples",
        "20",
        "--bending-weight",
        "0.01",
    ]);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("resuming"), "{stderr}");
    assert!(stderr.contains("generalisation fold 4/4"), "{stderr}");
}

/// Issue 7: `build --tangents logarithms` solves one geodesic per input,
/// says so, records the tangents, and `project` of a training shape gives
/// back its coefficients; a Euclidean model refuses them before any work.
#[test]
fn issue_7_build_with_logarithm_tangents_and_project_onto_it() {
    let d = tempfile::tempdir().unwrap();
    let shapes_dir = write_tubes(d.path(), 4);
    let model = d.path().join("log.npz");
    let (out, stderr) = run(&[
        "build",
        s(&shapes_dir),
        "-o",
        s(&model),
        "--tangents",
        "logarithms",
        "--log-segments",
        "2",
        "--paths",
        "none",
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("log 4/4 done: path energy"), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["tangents"], "logarithms");
    assert_eq!(v["log_segments"], 2);
    let loaded = shell_pca::model::file::load_model(&model).unwrap();
    assert_eq!(
        loaded.tangents,
        shell_pca::model::Tangents::Logarithms(shell_pca::model::LogarithmSettings::with_segments(
            2
        ))
    );
    let rec = d.path().join("rec.ply");
    let (out, stderr) = run(&[
        "project",
        s(&model),
        s(&shapes_dir.join("t1.ply")),
        "-o",
        s(&rec),
        "--json",
    ]);
    assert!(out.status.success(), "{stderr}");
    let p: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let got: Vec<f64> = p["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect();
    for (a, b) in got.iter().zip(&loaded.coefficients[1]) {
        assert!(
            (a - b).abs() <= 1e-6 * (1.0 + b.abs()),
            "{got:?} vs {:?}",
            loaded.coefficients[1]
        );
    }

    let (out, stderr) = run(&[
        "build",
        s(&shapes_dir),
        "--kind",
        "euclidean",
        "-o",
        s(&d.path().join("e.npz")),
        "--tangents",
        "logarithms",
    ]);
    assert!(!out.status.success());
    assert!(stderr.contains("needs --kind shell"), "{stderr}");
    assert!(!d.path().join("e.npz").exists());
    // Nor is a logarithm of no segments solved.
    let (out, stderr) = run(&[
        "build",
        s(&shapes_dir),
        "-o",
        s(&d.path().join("z.npz")),
        "--tangents",
        "logarithms",
        "--log-segments",
        "0",
    ]);
    assert!(!out.status.success());
    assert!(
        stderr.contains("--log-segments must be at least 1"),
        "{stderr}"
    );
    assert!(!stderr.contains("mean iter"), "{stderr}");
}

/// Issue 8: `build --levels 2` lists every level of its mean and the
/// coarsest level's starts, as `mean --levels` does.
#[test]
fn issue_8_build_with_levels_reports_each_mean_level() {
    let d = tempfile::tempdir().unwrap();
    let shapes_dir = write_tubes(d.path(), 4);
    let model = d.path().join("m.npz");
    // A Shell build with `levels` levels: its stderr and JSON summary.
    let build = |levels: &str| {
        let (out, stderr) = run(&[
            "build",
            s(&shapes_dir),
            "--kind",
            "shell",
            "--levels",
            levels,
            "--paths",
            "none",
            "-o",
            s(&model),
            "--json",
        ]);
        assert!(out.status.success(), "{stderr}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (stderr, v)
    };
    let (stderr, v) = build("2");
    assert!(
        stderr.contains("level 0: ") && stderr.contains("level 1: "),
        "{stderr}"
    );
    let levels = v["mean_levels"].as_array().unwrap();
    assert_eq!(levels.len(), 2, "{v}");
    assert_eq!(levels[1]["iterations"], v["mean_iterations"], "{v}");
    assert_eq!(v["mean_coarse_starts"].as_array().unwrap().len(), 4, "{v}");
    // One level: neither.
    let (_, v) = build("1");
    assert!(v["mean_levels"].is_null(), "{v}");
}
