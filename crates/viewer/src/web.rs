//! Browser entry point (wasm32): `main` finds the page's canvas
//! (`id="shellpca_canvas"`) and starts the viewer on the bundled demo
//! models; "Open…" shows a file picker made here (no page script needed);
//! the query string sets the start options, as the desktop flags do
//! (`?mode=1&sigma=2&path=shot&colour=membrane&wireframe=1&play=1`).

use std::cell::RefCell;

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

use crate::app::{StartOptions, ViewerApp};

thread_local! {
    static PICKED: RefCell<Option<(String, Vec<u8>)>> = const { RefCell::new(None) };
}

/// Hands a file's bytes to the app (it picks them up on its next frame).
fn deliver(name: String, bytes: Vec<u8>) {
    PICKED.with(|p| *p.borrow_mut() = Some((name, bytes)));
}

/// The file delivered since the last call, if any.
pub(crate) fn take_picked_file() -> Option<(String, Vec<u8>)> {
    PICKED.with(|p| p.borrow_mut().take())
}

/// Reads a file dropped on the canvas (browsers read files
/// asynchronously) and delivers it like a picked one.
pub(crate) fn read_dropped(name: String, file: eframe::egui::DroppedFileHandle) {
    wasm_bindgen_futures::spawn_local(async move {
        if let Ok(bytes) = file.bytes_async().await {
            deliver(name, bytes);
        }
    });
}

/// Opens a file picker (a detached `<input type="file">`) and delivers the
/// chosen file.
pub(crate) fn pick_file() {
    let Some(document) = web_sys::window().and_then(|w| w.document()) else {
        return;
    };
    let Ok(input) = document.create_element("input") else {
        return;
    };
    let Ok(input) = input.dyn_into::<web_sys::HtmlInputElement>() else {
        return;
    };
    input.set_type("file");
    input.set_accept(".npz,.obj,.ply,.off");
    let target = input.clone();
    // A one-shot handler: wasm-bindgen frees it after its call (only a
    // cancelled picker leaves one behind).
    let on_change = Closure::once_into_js(move || {
        let Some(file) = target.files().and_then(|list| list.get(0)) else {
            return;
        };
        let name = file.name();
        wasm_bindgen_futures::spawn_local(async move {
            let Ok(buffer) = wasm_bindgen_futures::JsFuture::from(file.array_buffer()).await else {
                return;
            };
            deliver(name, js_sys::Uint8Array::new(&buffer).to_vec());
        });
    });
    input.set_onchange(Some(on_change.unchecked_ref()));
    input.click();
}

/// Start options from the page's query string.
fn query_options() -> Result<StartOptions, String> {
    let search = web_sys::window()
        .and_then(|w| w.location().search().ok())
        .unwrap_or_default();
    StartOptions::from_query(search.trim_start_matches('?'))
}

/// Shows `message` in the page's `#status` element (errors before the app
/// runs).
fn status(message: &str) {
    if let Some(el) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("status"))
    {
        el.set_text_content(Some(message));
    }
}

/// Starts the viewer on the page's canvas.
pub fn start() {
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = run().await {
            status(&e);
        } else {
            status("");
        }
    });
}

async fn run() -> Result<(), String> {
    let start = query_options()?;
    let models = crate::open::demo_models().map_err(|e| e.to_string())?;
    let canvas = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("shellpca_canvas"))
        .and_then(|c| c.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        .ok_or("no <canvas id=\"shellpca_canvas\"> on the page")?;
    let options = eframe::WebOptions {
        depth_buffer: 24,
        ..Default::default()
    };
    eframe::WebRunner::new()
        .start(
            canvas,
            options,
            Box::new(move |cc| Ok(Box::new(ViewerApp::new(cc, models, start)))),
        )
        .await
        .map_err(|e| format!("the viewer failed to start: {e:?}"))
}
