//! The browser build draws the model: `target/web-dist` (made by
//! `scripts/build-web.sh`) served on 127.0.0.1 by a small server here,
//! opened in headless Chromium (WebGL2 on SwiftShader) at
//! `?mode=1&sigma=±2&path=shot`; both screenshots show a mesh in both views
//! and differ.
//!
//! Needs the built page and Chromium: without either the test says so and
//! passes, unless `SHELLPCA_REQUIRE_BROWSER=1` (set by `.ci/run`, which
//! builds the page and installs Chromium), in which case it fails.

mod common;

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn dist() -> PathBuf {
    std::env::var_os("SHELLPCA_WEB_DIST").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/web-dist"),
        PathBuf::from,
    )
}

fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|p| p.join(name))
                    .find(|p| p.is_file())
            })
        })
}

/// Answers GET requests for files under `root` (enough for the page, its
/// JS and its wasm with the MIME types browsers insist on).
fn serve(root: PathBuf) -> u16 {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let root = root.clone();
            std::thread::spawn(move || answer(stream, &root));
        }
    });
    port
}

fn answer(mut stream: TcpStream, root: &Path) {
    let mut line = String::new();
    let mut reader = BufReader::new(stream.try_clone().unwrap());
    if reader.read_line(&mut line).is_err() {
        return;
    }
    // Skip the headers.
    let mut header = String::new();
    while reader.read_line(&mut header).is_ok_and(|n| n > 2) {
        header.clear();
    }
    let target = line.split_whitespace().nth(1).unwrap_or("/");
    let path = target
        .split('?')
        .next()
        .unwrap_or("/")
        .trim_start_matches('/');
    let path = if path.is_empty() { "index.html" } else { path };
    let file = root.join(path);
    let (status, body) = match (path.contains(".."), std::fs::read(&file)) {
        (false, Ok(body)) => ("200 OK", body),
        _ => ("404 Not Found", b"not found".to_vec()),
    };
    let mime = match file.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        _ => "application/octet-stream",
    };
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {mime}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(&body);
}

fn screenshot(chromium: &Path, port: u16, sigma: &str, out: &Path) -> common::Image {
    let profile = tempfile::tempdir().unwrap();
    let url = format!("http://127.0.0.1:{port}/index.html?mode=1&sigma={sigma}&path=shot");
    let status = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--use-angle=swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-quic",
            "--no-first-run",
            "--hide-scrollbars",
            "--window-size=1000,600",
            "--virtual-time-budget=20000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--screenshot={}", out.display()))
        .arg(&url)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "chromium exited with {status} on {url}");
    common::read_png(out)
}

#[test]
fn browser_viewer_draws_the_demo_models_and_follows_the_mode_value() {
    let root = dist();
    let required = std::env::var("SHELLPCA_REQUIRE_BROWSER").is_ok_and(|v| v == "1");
    let (Some(chromium), true) = (chromium(), root.join("index.html").is_file()) else {
        assert!(
            !required,
            "SHELLPCA_REQUIRE_BROWSER=1 but Chromium or {} is missing (scripts/build-web.sh)",
            root.display()
        );
        eprintln!(
            "skipped: needs Chromium and the page built by scripts/build-web.sh in {}",
            root.display()
        );
        return;
    };
    let port = serve(root);
    let dir = tempfile::tempdir().unwrap();
    let minus = screenshot(&chromium, port, "-2", &dir.path().join("minus.png"));
    let plus = screenshot(&chromium, port, "2", &dir.path().join("plus.png"));
    common::check_pair(&minus, &plus);
}
