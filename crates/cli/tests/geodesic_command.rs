//! `shellpca geodesic` and `shellpca shoot` on coarse bent tubes.

use std::path::Path;

mod common;
use common::run;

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

/// `geodesic t0.ply t1.ply --steps 4 <extra> -o <dir>/<output> --json` on
/// the tubes in `dir`, which must succeed: its JSON summary and its log.
fn tube_geodesic_json(dir: &Path, output: &str, extra: &[&str]) -> (serde_json::Value, String) {
    let (t0, t1, out_dir) = (dir.join("t0.ply"), dir.join("t1.ply"), dir.join(output));
    let mut args = vec![
        "geodesic",
        t0.to_str().unwrap(),
        t1.to_str().unwrap(),
        "--steps",
        "4",
    ];
    args.extend_from_slice(extra);
    args.extend(["-o", out_dir.to_str().unwrap(), "--json"]);
    let (out, stderr) = run(&args);
    assert!(out.status.success(), "{stderr}");
    (
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap(),
        stderr,
    )
}

#[test]
fn geodesic_writes_k_plus_one_frames_and_beats_the_linear_blend() {
    let d = tempfile::tempdir().unwrap();
    let (shapes, faces) = write_tubes(d.path());
    let out_dir = d.path().join("geo");
    let (v, stderr) = tube_geodesic_json(d.path(), "geo", &[]);
    assert!(stderr.contains("K =   4  iter"), "{stderr}");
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
fn a_start_tolerance_outside_zero_to_one_is_an_error_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let out_dir = d.path().join("geo");
    let cases = ["--average-tolerance", "--coarse-level-tolerance"]
        .into_iter()
        .flat_map(|name| ["0", "1", "-1e-3", "NaN"].map(|bad| (name, bad)));
    for (name, bad) in cases {
        let flag = format!("{name}={bad}");
        let (out, stderr) = run(&[
            "geodesic",
            d.path().join("t0.ply").to_str().unwrap(),
            d.path().join("t1.ply").to_str().unwrap(),
            &flag,
            "-o",
            out_dir.to_str().unwrap(),
        ]);
        assert!(!out.status.success(), "{flag}: {stderr}");
        assert!(
            stderr.contains(&format!("{name} must be in (0, 1)")),
            "{flag}: {stderr}"
        );
        assert!(!out_dir.exists(), "{flag}: nothing is written");
    }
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
    // No shot frame crushes a face of the tube.
    assert_eq!(
        v["frame_defects"],
        serde_json::json!([0, 0, 0, 0, 0]),
        "{v}"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    // One report per Exp2 step, each converged to its tolerance.
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 3, "{v}");
    for s in steps {
        assert_eq!(s["converged"], true, "{s}");
        assert_eq!(s["start"], "linear-extrapolation", "{s}");
        assert!(s["residual"].as_f64().unwrap() <= s["tolerance"].as_f64().unwrap());
        let iterations = s["newton_iterations"].as_u64().unwrap()
            + s["accelerated_iterations"].as_u64().unwrap();
        assert!(iterations > 0, "{s}");
    }
    // Constant speed along a geodesic: the segment energies barely change.
    let w: Vec<f64> = v["segment_energies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(w.iter().all(|x| (x / w[0] - 1.0).abs() < 0.1), "{w:?}");
}

/// A step that cannot converge within the iteration limit (the whole
/// motion t0 → t1 extrapolated, at most 2 Newton iterations per step):
/// status 2, the frames before it written, and its report last in `steps`.
#[test]
fn a_failed_shooting_step_exits_with_status_2_and_reports_its_residual() {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let out_dir = d.path().join("shot");
    let (out, stderr) = run(&[
        "shoot",
        d.path().join("t0.ply").to_str().unwrap(),
        d.path().join("t1.ply").to_str().unwrap(),
        "--steps",
        "3",
        "--max-iterations",
        "2",
        "-o",
        out_dir.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("did not converge"), "{stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["converged"], false);
    let steps = v["steps"].as_array().unwrap();
    let last = steps.last().unwrap();
    assert_eq!(last["converged"], false, "{v}");
    assert!(last["residual"].as_f64().unwrap() > last["tolerance"].as_f64().unwrap());
    // The two given frames and one per converged step.
    assert_eq!(
        v["frames"].as_array().unwrap().len(),
        steps.len() + 1,
        "{v}"
    );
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

/// Issue 4: `--linear-solver block-cg` (the default) and `cholesky` solve
/// the same path; CG reports its iterations.
#[test]
fn issue_4_geodesic_linear_solvers_reach_the_same_path() {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let solve = |solver: Option<&str>| {
        let extra = solver.map_or(vec![], |s| vec!["--linear-solver", s]);
        tube_geodesic_json(
            d.path(),
            &format!("geo-{}", solver.unwrap_or("default")),
            &extra,
        )
    };
    let (cg, cg_log) = solve(None);
    let (direct, direct_log) = solve(Some("cholesky"));
    assert!(cg["linear_iterations"].as_u64().unwrap() > 0);
    assert_eq!(direct["linear_iterations"].as_u64().unwrap(), 0);
    assert!(cg_log.contains("  CG ") && !direct_log.contains("  CG "));
    let (e1, e2) = (
        cg["path_energy"].as_f64().unwrap(),
        direct["path_energy"].as_f64().unwrap(),
    );
    assert!((e1 - e2).abs() <= 1e-9 * e2, "{e1} vs {e2}");
}

/// Issue 4: `--after-damped-step try-exact` and the default `stand-in`
/// solve the same path; the JSON reports the iterations that skipped the
/// exact Hessian (on the finest level; on these tubes the stand-in rule
/// skips at least as many).
/// `geodesic` on the tubes in `dir` with `flag sometimes` fails, names the
/// bad value and writes nothing.
fn assert_bad_value_refused(dir: &Path, flag: &str) {
    let (out, stderr) = run(&[
        "geodesic",
        dir.join("t0.ply").to_str().unwrap(),
        dir.join("t1.ply").to_str().unwrap(),
        flag,
        "sometimes",
        "-o",
        dir.join("never").to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(stderr.contains("sometimes"), "{stderr}");
    assert!(!dir.join("never").exists());
}

/// The tubes' geodesic with `flag` set to each of `choices`: both must
/// reach the same path energy, and a bad value of `flag` be refused.
/// Returns the two JSON summaries.
fn same_path_for_both_choices(flag: &str, choices: [&str; 2]) -> [serde_json::Value; 2] {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let summaries = choices
        .map(|choice| tube_geodesic_json(d.path(), &format!("geo-{choice}"), &[flag, choice]).0);
    let [e1, e2] = summaries
        .each_ref()
        .map(|v| v["path_energy"].as_f64().unwrap());
    assert!((e1 - e2).abs() <= 1e-9 * e2, "{flag}: {e1} vs {e2}");
    assert_bad_value_refused(d.path(), flag);
    summaries
}

#[test]
fn issue_4_geodesic_after_damped_step_choices_reach_the_same_path() {
    let [exact, stand_in] =
        same_path_for_both_choices("--after-damped-step", ["try-exact", "stand-in"]);
    let skipped = |v: &serde_json::Value| v["skipped_exact"].as_u64().unwrap();
    let projected = |v: &serde_json::Value| v["projected_iterations"].as_u64().unwrap();
    assert!(
        skipped(&stand_in) >= skipped(&exact),
        "{exact} vs {stand_in}"
    );
    assert!(skipped(&stand_in) <= projected(&stand_in));
}

#[test]
fn issue_4_geodesic_negative_curvature_choices_reach_the_same_path() {
    let [_, stand_in] =
        same_path_for_both_choices("--negative-curvature", ["trust-region", "stand-in"]);
    assert_eq!(stand_in["truncated_steps"].as_u64(), Some(0), "{stand_in}");
}

#[test]
fn issue_4_geodesic_finer_level_start_choices_reach_the_same_path() {
    same_path_for_both_choices("--finer-level-start", ["try-exact", "like-coarsest"]);
}

#[test]
fn issue8_geodesic_levels_reports_each_mesh_level_and_reaches_the_same_path() {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let solve = |levels: &str| {
        tube_geodesic_json(
            d.path(),
            &format!("geo{levels}"),
            &["--levels", levels, "--coarsest-fraction", "0.3"],
        )
        .0
    };
    let single = solve("1");
    let multi = solve("2");
    assert!(single["mesh_levels"].as_array().unwrap().is_empty());
    let levels = multi["mesh_levels"].as_array().unwrap();
    assert_eq!(levels.len(), 1);
    assert!(levels[0]["vertices"].as_u64().unwrap() < 194 / 2);
    let (e1, e2) = (
        single["path_energy"].as_f64().unwrap(),
        multi["path_energy"].as_f64().unwrap(),
    );
    assert!((e1 - e2).abs() <= 1e-8 * e1, "{e1} vs {e2}");
}

#[test]
fn geodesic_defects_policy_warns_by_default_and_repairs_on_request() {
    let d = tempfile::tempdir().unwrap();
    let (shapes, faces) = write_tubes(d.path());
    // Nearly collapse one face of the end shape onto an edge: a defect.
    let mut bad = shapes[1].clone();
    let [a, b, c] = faces[7];
    for k in 0..3 {
        let mid = 0.5 * (bad[3 * a + k] + bad[3 * b + k]);
        bad[3 * c + k] = mid + 1e-3 * (bad[3 * c + k] - mid);
    }
    let bad_path = d.path().join("bad.ply");
    shell_pca::io::write_mesh(&bad_path, &bad, &faces).unwrap();
    let args = |policy: Option<&str>| {
        let mut v = vec![
            "geodesic".to_string(),
            d.path().join("t0.ply").to_str().unwrap().to_string(),
            bad_path.to_str().unwrap().to_string(),
            "--steps".into(),
            "2".into(),
            "-o".into(),
            d.path().join("g").to_str().unwrap().to_string(),
        ];
        if let Some(p) = policy {
            v.extend(["--defects".to_string(), p.to_string()]);
        }
        v
    };
    let (_, stderr) = run(&args(None).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        stderr.contains("warning:") && stderr.contains("bad.ply"),
        "{stderr}"
    );
    let (out, stderr) = run(&args(Some("error"))
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert!(!out.status.success());
    assert!(stderr.contains("bad.ply"), "{stderr}");
    let (_, stderr) = run(&args(Some("repair"))
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    assert!(
        stderr.contains("repaired:") && stderr.contains("bad.ply"),
        "{stderr}"
    );
}

/// Issue 4 (session 39): `--init-from` starts a geodesic from an earlier
/// one's frames: the `K = 2` path refined to `K = 4` (one elastic average
/// inserted per segment, none of the ends) reaches the default `K = 4`
/// path, and a folder of other meshes is refused by name before any work.
#[test]
fn issue_4_geodesic_init_from_an_earlier_path() {
    let d = tempfile::tempdir().unwrap();
    write_tubes(d.path());
    let (cold, _) = tube_geodesic_json(d.path(), "geo4", &[]);
    let (t0, t1) = (d.path().join("t0.ply"), d.path().join("t1.ply"));
    // `geodesic t0.ply t1.ply --steps <steps> <extra> -o <out>`.
    let geodesic = |steps: &str, extra: &[&str], out: &Path| {
        let mut args = vec!["geodesic", t0.to_str().unwrap(), t1.to_str().unwrap()];
        args.extend(["--steps", steps]);
        args.extend_from_slice(extra);
        args.extend(["-o", out.to_str().unwrap()]);
        run(&args)
    };
    let coarse = d.path().join("geo2");
    let (out, stderr) = geodesic("2", &[], &coarse);
    assert!(out.status.success(), "{stderr}");
    let (warm, stderr) =
        tube_geodesic_json(d.path(), "warm", &["--init-from", coarse.to_str().unwrap()]);
    assert!(stderr.contains("start: the K' = 2 path in"), "{stderr}");
    let (e_cold, e_warm) = (
        cold["path_energy"].as_f64().unwrap(),
        warm["path_energy"].as_f64().unwrap(),
    );
    assert!(
        (e_cold - e_warm).abs() <= 1e-9 * e_cold,
        "E = {e_warm} vs {e_cold}"
    );
    assert_eq!(warm["start_averages"].as_array().unwrap().len(), 2);
    assert_eq!(warm["init_from"].as_str(), coarse.to_str());
    assert!(cold["init_from"].is_null());

    let never3 = d.path().join("never3");
    let (out, stderr) = geodesic("3", &["--init-from", coarse.to_str().unwrap()], &never3);
    assert!(!out.status.success());
    assert!(
        stderr.contains("--init-from")
            && stderr.contains("not its 2 segments times a power of two"),
        "{stderr}"
    );
    assert!(!never3.exists());

    let other = d.path().join("other");
    std::fs::create_dir(&other).unwrap();
    let (x, f) = shell_pca::synthetic::bent_tube(8, 10, 4.0, 0.4, 0.6, 0.5, 0.0);
    for k in 0..3 {
        shell_pca::io::write_mesh(&other.join(format!("frame_{k:03}.ply")), &x, &f).unwrap();
    }
    let out_dir = d.path().join("never");
    let (out, stderr) = geodesic("4", &["--init-from", other.to_str().unwrap()], &out_dir);
    assert!(!out.status.success());
    assert!(
        stderr.contains("--init-from") && stderr.contains("other"),
        "{stderr}"
    );
    assert!(!stderr.contains("iter "), "{stderr}");
    assert!(!out_dir.exists());
}
