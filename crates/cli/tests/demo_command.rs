//! `shellpca demo`: the README's main job on the embedded data.

use std::process::Command;

#[test]
fn demo_writes_shapes_mean_average_and_table() {
    let d = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shellpca"))
        .args(["demo", "-o", d.path().to_str().unwrap(), "--shapes", "6"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("elastic mean: Converged"), "{stdout}");
    for k in 0..6 {
        assert!(d.path().join(format!("shapes/tube_{k:02}.ply")).is_file());
    }
    let mean =
        shell_pca::io::read_mesh(&d.path().join("elastic_mean.ply"), &Default::default()).unwrap();
    let avg =
        shell_pca::io::read_mesh(&d.path().join("euclidean_average.ply"), &Default::default())
            .unwrap();
    assert_eq!(mean.faces, avg.faces);
    let csv = std::fs::read_to_string(d.path().join("energies.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 6 + 6, "{csv}");
    // The elastic mean has a lower energy sum than the Euclidean average
    // (it is its minimiser); the demo prints both.
    let grab = |key: &str| -> f64 {
        let line = stdout.lines().find(|l| l.contains(key)).unwrap();
        let after = &line[line.find("energy sum ").unwrap() + 11..];
        after.split_whitespace().next().unwrap().parse().unwrap()
    };
    assert!(grab("elastic mean:") < grab("Euclidean average"));
    // The models, their mode paths and the evaluation.
    for f in [
        "models/shell.npz",
        "models/euclidean.npz",
        "modes_shell/modes.glb",
        "modes_shell/mode_1_shot/frame_008.ply",
        "modes_euclidean/mode_2_linear/frame_000.ply",
        "report/summary.md",
        "report/generalisation_vertex.svg",
        "report/generalisation_vertex.png",
    ] {
        assert!(d.path().join(f).is_file(), "{f} missing");
    }
    // It says how to open both models in the viewer.
    let view = stdout
        .lines()
        .find(|l| l.contains("shellpca-viewer"))
        .unwrap_or_else(|| panic!("no viewer command in {stdout}"));
    assert!(
        view.contains("shell.npz") && view.contains("euclidean.npz"),
        "{view}"
    );
    let shell = shell_pca::model::file::load_model(&d.path().join("models/shell.npz")).unwrap();
    let ok = shell
        .mode_paths
        .as_ref()
        .unwrap()
        .shot_converged
        .as_ref()
        .unwrap();
    assert!(
        ok.iter().flatten().all(|&b| b),
        "every shot frame of the demo is reached"
    );
}
