//! `shellpca trajectories` on the bundled demo models (issue 7: vertex
//! trajectories of mode 1, curved for Shell, straight for Euclidean).

use std::path::PathBuf;
use std::process::Command;

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/demo")
        .join(name)
}

fn run(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_shellpca"))
        .arg("trajectories")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn shot_trajectories_curve_linear_ones_do_not_and_both_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("traj.png");
    let (shell, euclid) = (asset("shell.npz"), asset("euclidean.npz"));
    let out = run(&[
        shell.as_os_str(),
        euclid.as_os_str(),
        "--vertices".as_ref(),
        "25".as_ref(),
        "-o".as_ref(),
        png.as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["vertices"].as_array().unwrap().len(), 25);
    let models = v["models"].as_array().unwrap();
    assert_eq!(models[0]["kind"], "shell");
    assert_eq!(models[0]["shot"], true);
    assert_eq!(models[1]["shot"], false);
    let (bend_shell, bend_euclid) = (
        models[0]["chord_deviation"].as_f64().unwrap(),
        models[1]["chord_deviation"].as_f64().unwrap(),
    );
    // A linear path lies on its chord; the demo's shot mode 1 bends the
    // joint, so its vertices swing on arcs.
    assert!(bend_euclid < 1e-9, "{bend_euclid}");
    assert!(bend_shell > 0.05, "{bend_shell}");
    assert_eq!(models[0]["sigma_range"], serde_json::json!([-2.0, 2.0]));

    // The PNG: two panels, red paths on the left, blue ones on the right.
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1280, 640));
    let count = |x0: usize, x1: usize, red: bool| {
        (0..info.height as usize)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let i = 3 * (y * info.width as usize + x);
                let (r, g, b) = (buf[i] as i32, buf[i + 1] as i32, buf[i + 2] as i32);
                if red {
                    r > 150 && g < 90 && b < 90
                } else {
                    b > 150 && r < 90 && g < 120
                }
            })
            .count()
    };
    assert!(count(0, 640, true) > 500 && count(0, 640, false) == 0);
    assert!(count(640, 1280, false) > 500 && count(640, 1280, true) == 0);
    let svg = std::fs::read_to_string(png.with_extension("svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("shell mode 1"));
}

#[test]
fn a_mode_without_a_stored_path_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("traj.png");
    let shell = asset("shell.npz");
    let out = run(&[
        shell.as_os_str(),
        "--mode".as_ref(),
        "9".as_ref(),
        "-o".as_ref(),
        png.as_os_str(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("shell.npz") && err.contains("not mode 9"),
        "{err}"
    );
    assert!(!png.exists());
}
