//! The viewer's bundled demo models (`assets/demo/*.npz`) are what
//! `shellpca demo` builds with the current code (regenerate with
//! `scripts/make-demo-assets.sh` when this fails after a deliberate change).

use std::path::Path;
use std::process::Command;

use shell_pca::model::ShapeModel;
use shell_pca::model::file::load_model;

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn assert_close(name: &str, built: &[f64], asset: &[f64], scale: f64) {
    assert_eq!(built.len(), asset.len(), "{name}: lengths differ");
    let diff = built
        .iter()
        .zip(asset)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        diff <= 1e-6 * scale,
        "{name}: differs by {diff:e} (scale {scale:e}); rerun scripts/make-demo-assets.sh"
    );
}

fn compare(built: &ShapeModel, asset: &ShapeModel) {
    assert_eq!(built.kind, asset.kind);
    assert_eq!(built.faces, asset.faces);
    assert_eq!(built.training_count, asset.training_count);
    assert_eq!(built.mode_count(), asset.mode_count());
    let size = max_abs(&built.mean);
    assert_close("mean", &built.mean, &asset.mean, size);
    assert_close(
        "eigenvalues",
        &built.eigenvalues,
        &asset.eigenvalues,
        max_abs(&built.eigenvalues),
    );
    for (k, (a, b)) in built.modes.iter().zip(&asset.modes).enumerate() {
        assert_close(&format!("mode {k}"), a, b, max_abs(a));
    }
    let (pa, pb) = (
        built
            .mode_paths
            .as_ref()
            .expect("demo models store mode paths"),
        asset.mode_paths.as_ref().expect("asset stores mode paths"),
    );
    assert_eq!(pa.sigma_values, pb.sigma_values);
    assert_eq!(pa.shot_converged, pb.shot_converged);
    let (sa, sb) = (pa.shot.as_ref().unwrap(), pb.shot.as_ref().unwrap());
    for (k, (fa, fb)) in sa.iter().zip(sb).enumerate() {
        for (j, (a, b)) in fa.iter().zip(fb).enumerate() {
            assert_close(&format!("shot path {k} frame {j}"), a, b, size);
        }
    }
}

#[test]
fn demo_assets_are_what_the_demo_builds() {
    let d = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shellpca"))
        .args(["demo", "-o", d.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/demo");
    for name in ["shell.npz", "euclidean.npz"] {
        let built = load_model(&d.path().join("models").join(name)).unwrap();
        let asset = load_model(&assets.join(name)).unwrap();
        compare(&built, &asset);
    }
}
