//! The desktop viewer draws the model: started unattended on the bundled
//! demo models (`--mode 1 --sigma ±2 --screenshot`), under the running X
//! display or an Xvfb of its own (Mesa's software rasteriser), its
//! screenshots show a mesh in both views and differ between the two mode
//! values.
//!
//! Needs an X server: with neither `DISPLAY` nor `Xvfb` the test says so
//! and passes, unless `SHELLPCA_REQUIRE_DISPLAY=1` (set by `.ci/run`, which
//! installs Xvfb and Mesa), in which case it fails.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A display to draw on: `DISPLAY`, or an Xvfb started here.
///
/// Xvfb picks a free display itself and says which once it accepts
/// connections (`-displayfd`): a display number chosen here (it was
/// `40 + pid % 200`) can meet the stale lock or socket of an Xvfb that
/// died, and the test then failed with "Failed to open connection to X
/// server" (seen on a machine with 32 stale `/tmp/.X*-lock` files).
fn display() -> Option<(String, Option<Xvfb>)> {
    if let Ok(d) = std::env::var("DISPLAY")
        && !d.is_empty()
    {
        return Some((d, None));
    }
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1280x800x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let stdout = child.stdout.take()?;
    let guard = Xvfb(child);
    // Its display number, on its stdout, once it is ready (a reader
    // thread, so that a silent Xvfb cannot hang the test).
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = BufReader::new(stdout).read_line(&mut line);
        let _ = sender.send(line);
    });
    let line = receiver.recv_timeout(Duration::from_secs(10)).ok()?;
    let number: u32 = line.trim().parse().ok()?;
    Some((format!(":{number}"), Some(guard)))
}

fn screenshot(display: &str, sigma: &str, out: &Path) -> common::Image {
    let status = Command::new(env!("CARGO_BIN_EXE_shellpca-viewer"))
        .args([
            "--mode", "1", "--sigma", sigma, "--path", "shot", "--size", "1000x600",
        ])
        .arg("--screenshot")
        .arg(out)
        .env("DISPLAY", display)
        .env("XDG_RUNTIME_DIR", out.parent().unwrap())
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .status()
        .unwrap();
    assert!(status.success(), "viewer exited with {status}");
    common::read_png(out)
}

#[test]
fn desktop_viewer_draws_the_demo_models_and_follows_the_mode_value() {
    let Some((display, _xvfb)) = display() else {
        let required = std::env::var("SHELLPCA_REQUIRE_DISPLAY").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "SHELLPCA_REQUIRE_DISPLAY=1 but there is no DISPLAY and Xvfb did not start"
        );
        eprintln!("skipped: no DISPLAY and no Xvfb (install xvfb and Mesa to run this test)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let minus = screenshot(&display, "-2", &dir.path().join("minus.png"));
    let plus = screenshot(&display, "2", &dir.path().join("plus.png"));
    common::check_pair(&minus, &plus);
}

/// Unattended runs with a mode the model lacks fail before any window opens
/// (instead of quietly rendering the mean).
#[test]
fn unattended_runs_refuse_modes_the_model_lacks() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        vec!["--mode", "99", "--screenshot"],
        vec!["--grid-modes", "1,42", "--grid"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_shellpca-viewer"))
            .args(&args)
            .arg(dir.path().join("x.png"))
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("RUST_BACKTRACE")
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("the model has modes 1 to 8"),
            "{args:?}: {err}"
        );
        assert!(!dir.path().join("x.png").exists());
    }
}
