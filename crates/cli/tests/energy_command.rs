//! `shellpca energy`: text and JSON output, errors naming the file.

use std::process::Command;

fn shellpca() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shellpca"))
}

fn write_pair(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let (pos, faces) = shell_pca::synthetic::icosphere(1);
    let bent: Vec<f64> = pos
        .chunks_exact(3)
        .flat_map(|p| [p[0] * (1.0 + 0.3 * p[2]), p[1], p[2] + 0.2 * p[0] * p[0]])
        .collect();
    let a = dir.join("a.ply");
    let b = dir.join("b.obj");
    shell_pca::io::write_mesh(&a, &pos, &faces).unwrap();
    shell_pca::io::write_mesh(&b, &bent, &faces).unwrap();
    (a, b)
}

#[test]
fn energy_json_has_the_documented_keys() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = write_pair(d.path());
    let out = shellpca()
        .args([
            "energy",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--json",
            "--bending-weight",
            "0.01",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "membrane",
        "bending",
        "total",
        "grad_deformed_norm",
        "grad_reference_norm",
    ] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {v}");
    }
    let total = v["membrane"].as_f64().unwrap() + 0.01 * v["bending"].as_f64().unwrap();
    assert!((v["total"].as_f64().unwrap() - total).abs() < 1e-12 * total);
    assert_eq!(v["bending_weight"].as_f64().unwrap(), 0.01);

    // Text output shows the default bending weight rule.
    let out = shellpca()
        .args(["energy", a.to_str().unwrap(), b.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("membrane") && text.contains("default: gamma = (1e-5/3) x bbox diagonal^2"),
        "{text}"
    );
}

#[test]
fn energy_of_mismatched_meshes_fails_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let (a, _) = write_pair(d.path());
    let c = d.path().join("c.obj");
    std::fs::write(&c, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let out = shellpca()
        .args(["energy", a.to_str().unwrap(), c.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("c.obj") && err.contains("vertices"), "{err}");
}

#[test]
fn bending_factor_scales_with_the_squared_diagonal_and_excludes_a_bending_weight() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = write_pair(d.path());
    let (pos, _) = shell_pca::synthetic::icosphere(1);
    let diag = shell_energy::geometry::bounding_box_diagonal(&pos);
    let run = |extra: &[&str]| {
        shellpca()
            .args(["energy", a.to_str().unwrap(), b.to_str().unwrap(), "--json"])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--bending-factor", "1e-4"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let g = v["bending_weight"].as_f64().unwrap();
    assert!(
        (g - 1e-4 * diag * diag).abs() < 1e-15,
        "{g} vs {}",
        1e-4 * diag * diag
    );
    // The default rule is the same with κ = 1e-5/3.
    let v: serde_json::Value = serde_json::from_slice(&run(&[]).stdout).unwrap();
    let g = v["bending_weight"].as_f64().unwrap();
    assert!((g - 1e-5 / 3.0 * diag * diag).abs() < 1e-15);
    let out = run(&["--bending-factor", "1e-4", "--bending-weight", "0.01"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
}
