//! The eframe application: controls, views, animation and exports.

use std::fmt::Write;
use std::sync::{Arc, Mutex};

use eframe::egui::{self, Color32, ColorImage, RichText};
use eframe::egui_wgpu;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

use crate::camera::OrbitCamera;
use crate::colour::{self, Field, FieldBuffers};
use crate::mesh::SoupBuilder;
use crate::plot;
use crate::render::{GpuScene, Uniforms, ViewCallback};
use crate::scene::{LoadedModel, PathKind, ShapeStatus};
use shell_pca::model::ModelKind;

/// What to show first, and (desktop) what to do unattended: the
/// command-line flags or the page's query string.
#[derive(Debug, Clone, Default)]
pub struct StartOptions {
    /// Mode to set and animate (1-based, as the CLI counts modes).
    pub mode: Option<usize>,
    /// Value of that mode in σ units.
    pub sigma: f64,
    /// Linear or shot paths.
    pub path: PathKind,
    /// Colour map.
    pub field: Field,
    /// Wireframe overlay.
    pub wireframe: bool,
    /// Start playing the animation along `mode`.
    pub play: bool,
    /// Write a screenshot of the first settled frame here, then quit
    /// (desktop).
    pub screenshot: Option<std::path::PathBuf>,
    /// Render a figure instead (desktop): one row per mode and model, one
    /// column per σ value, written as one PNG, then quit.
    pub grid: Option<GridPlan>,
}

/// A figure of mode paths: rows = `modes` × shown models (Shell above
/// Euclidean for each mode), columns = `sigmas`.
#[derive(Debug, Clone)]
pub struct GridPlan {
    /// Where the PNG goes.
    pub path: std::path::PathBuf,
    /// Modes, 1-based.
    pub modes: Vec<usize>,
    /// Values in σ units, left to right.
    pub sigmas: Vec<f64>,
}

impl StartOptions {
    /// Parses a query string such as
    /// `mode=1&sigma=-2&path=shot&colour=membrane&wireframe=1&play=1`
    /// (the browser's equivalent of the command-line flags).
    pub fn from_query(query: &str) -> Result<Self, String> {
        let mut o = Self::default();
        let flag = |v: &str| matches!(v, "" | "1" | "true" | "yes");
        for pair in query.split('&').filter(|p| !p.is_empty()) {
            let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
            match key {
                "mode" => {
                    o.mode = Some(
                        value
                            .parse()
                            .map_err(|_| format!("mode={value}: not a mode number"))?,
                    )
                }
                "sigma" => {
                    o.sigma = value
                        .parse()
                        .map_err(|_| format!("sigma={value}: not a number"))?
                }
                "path" => {
                    o.path = match value {
                        "linear" => PathKind::Linear,
                        "shot" => PathKind::Shot,
                        _ => return Err(format!("path={value}: expected linear or shot")),
                    }
                }
                "colour" | "color" => {
                    o.field = Field::from_name(value).ok_or_else(|| {
                        format!("colour={value}: expected none, membrane, bending or displacement")
                    })?
                }
                "wireframe" => o.wireframe = flag(value),
                "play" => o.play = flag(value),
                _ => return Err(format!("unknown option {key:?}")),
            }
        }
        Ok(o)
    }
}

/// Seconds an unattended run (`--screenshot`, `--grid`) may take.
const AUTOMATION_TIMEOUT_S: f64 = 120.0;

/// Per-view CPU buffers, reused frame to frame.
#[derive(Default)]
struct ViewBuffers {
    shape: Vec<f64>,
    fields: FieldBuffers,
    soup: SoupBuilder,
    status: ShapeStatus,
    error: Option<String>,
    /// What is shown, e.g. "mode 1 = +2.00σ (shot)".
    caption: String,
}

/// Animation along one mode: `t(τ) = A sin(2π τ / period)`, looping.
struct Animation {
    playing: bool,
    mode: usize,
    period: f64,
    phase: f64,
}

/// Where an unattended screenshot or figure run stands.
struct Automation {
    path: std::path::PathBuf,
    /// egui time of the first unattended frame.
    started: Option<f64>,
    settled_frames: u32,
    requested: bool,
    /// For a figure: the `(mode index, σ)` cells left to capture (the
    /// first is being shown) and the captured cells, one image per view.
    grid: Option<GridRun>,
}

struct GridRun {
    pending: Vec<(usize, f64)>,
    rows: usize,
    columns: usize,
    /// `[cell][view]`, cells in (mode, σ) order.
    cells: Vec<Vec<ColorImage>>,
}

type Shot = Arc<Mutex<Option<Arc<ColorImage>>>>;

/// The viewer.
pub struct ViewerApp {
    models: Vec<LoadedModel>,
    coeffs: Vec<f64>,
    shown: Vec<f64>,
    range: f64,
    path: PathKind,
    /// Whether "shot" also applies to Euclidean models (by default they are
    /// shown linearly, as Euclidean PCA defines them).
    shot_euclidean: bool,
    field: Field,
    scale_auto: bool,
    scale_fixed: f64,
    wireframe: bool,
    side_by_side: bool,
    camera: OrbitCamera,
    /// Per shown model, the placement of its frame in the first model's:
    /// the rigid alignment of its mean to the first mean (or, for meshes
    /// that do not correspond, the shift between their box centres), so
    /// side-by-side views look at both from the same side.
    placements: Vec<nalgebra::Matrix4<f32>>,
    animation: Animation,
    views: [ViewBuffers; 2],
    dirty: bool,
    rng: StdRng,
    message: Option<String>,
    automation: Option<Automation>,
    screenshot: Shot,
    export_path: String,
    srgb: bool,
    /// The views' rectangles in points, as last drawn.
    view_rects: Vec<egui::Rect>,
    #[cfg(not(target_arch = "wasm32"))]
    open_path: String,
}

impl ViewerApp {
    /// A viewer showing `models` (the first one, and the second beside it
    /// when there are two), set up by `start`.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        models: Vec<LoadedModel>,
        start: StartOptions,
    ) -> Self {
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            GpuScene::install(rs);
        }
        let mut app = Self {
            models: Vec::new(),
            coeffs: Vec::new(),
            shown: Vec::new(),
            range: 2.0,
            path: start.path,
            shot_euclidean: false,
            field: start.field,
            scale_auto: true,
            scale_fixed: 1.0,
            wireframe: start.wireframe,
            side_by_side: true,
            camera: OrbitCamera::framing([-1.0; 3], [1.0; 3]),
            placements: Vec::new(),
            animation: Animation {
                playing: start.play,
                mode: 0,
                period: 4.0,
                phase: 0.0,
            },
            views: Default::default(),
            dirty: true,
            rng: StdRng::seed_from_u64(1),
            message: None,
            automation: start
                .screenshot
                .clone()
                .map(|path| Automation {
                    path,
                    started: None,
                    settled_frames: 0,
                    requested: false,
                    grid: None,
                })
                .or_else(|| {
                    start.grid.as_ref().map(|g| Automation {
                        path: g.path.clone(),
                        started: None,
                        settled_frames: 0,
                        requested: false,
                        grid: Some(GridRun {
                            pending: g
                                .modes
                                .iter()
                                .flat_map(|&m| {
                                    g.sigmas.iter().map(move |&t| (m.saturating_sub(1), t))
                                })
                                .collect(),
                            rows: g.modes.len(),
                            columns: g.sigmas.len(),
                            cells: Vec::new(),
                        }),
                    })
                }),
            screenshot: Arc::new(Mutex::new(None)),
            export_path: "shellpca-view.png".into(),
            srgb: false,
            view_rects: Vec::new(),
            #[cfg(not(target_arch = "wasm32"))]
            open_path: String::new(),
        };
        app.set_models(models);
        if let Some(g) = &start.grid {
            app.range = g.sigmas.iter().fold(app.range, |r, t| r.max(t.abs()));
        }
        app.start_grid_cell();
        if let Some(m) = start.mode.filter(|&m| m >= 1) {
            if m <= app.coeffs.len() {
                app.coeffs[m - 1] = start.sigma;
                app.animation.mode = m - 1;
                app.range = app.range.max(start.sigma.abs());
            } else {
                app.message = Some(format!(
                    "mode {m} asked for, the model has {}",
                    app.coeffs.len()
                ));
            }
        }
        app
    }

    /// Replaces the shown models (at most two are shown).
    pub fn set_models(&mut self, mut models: Vec<LoadedModel>) {
        models.truncate(2);
        if let Some(first) = models.first() {
            let (lo, hi) = shell_energy::geometry::bounding_box(&first.model.mean);
            self.camera = OrbitCamera::framing(lo, hi);
            if let Some((_, hi)) = first.stored_range() {
                self.range = hi.abs().max(0.5);
            }
        }
        self.placements = models
            .iter()
            .map(|m| placement(&m.model.mean, &models[0].model.mean))
            .collect();
        let modes = models
            .iter()
            .map(LoadedModel::mode_count)
            .max()
            .unwrap_or(0);
        self.coeffs = vec![0.0; modes];
        self.animation.mode = 0;
        self.models = models;
        self.dirty = true;
    }

    /// Adds one model: a Shell and a Euclidean model go side by side,
    /// anything else replaces what is shown.
    pub fn add_model(&mut self, model: LoadedModel) {
        let pairs = self.models.len() == 1
            && self.models[0].model.kind != model.model.kind
            && self.models[0].model.faces == model.model.faces;
        let mut models = if pairs {
            std::mem::take(&mut self.models)
        } else {
            Vec::new()
        };
        models.push(model);
        // Shell on the left, Euclidean on the right.
        models.sort_by_key(|m| m.model.kind != ModelKind::Shell);
        self.set_models(models);
    }

    fn visible_count(&self) -> usize {
        if self.side_by_side {
            self.models.len().min(2)
        } else {
            self.models.len().min(1)
        }
    }

    /// The coefficients shown this frame (animation applied).
    fn update_shown(&mut self, dt: f64) {
        self.shown.clone_from(&self.coeffs);
        if self.animation.playing && self.animation.mode < self.shown.len() {
            self.animation.phase =
                (self.animation.phase + dt / self.animation.period.max(0.1)).fract();
            self.shown[self.animation.mode] =
                self.range * (std::f64::consts::TAU * self.animation.phase).sin();
            self.dirty = true;
        }
    }

    fn refresh(&mut self, frame: &eframe::Frame) {
        if !self.dirty {
            return;
        }
        self.dirty = false;
        let visible = self.visible_count();
        let mut max = 0.0f64;
        for i in 0..visible {
            let m = &self.models[i];
            let v = &mut self.views[i];
            let kind = if m.model.kind == ModelKind::Euclidean && !self.shot_euclidean {
                PathKind::Linear
            } else {
                self.path
            };
            v.status = m.shape_into(&self.shown, kind, &mut v.shape);
            v.caption.clear();
            for (k, t) in self.shown.iter().enumerate().take(m.mode_count()) {
                if *t != 0.0 {
                    let sep = if v.caption.is_empty() { "" } else { ", " };
                    let _ = write!(v.caption, "{sep}mode {} = {t:+.2}σ", k + 1);
                }
            }
            if v.caption.is_empty() {
                v.caption.push_str("mean");
            } else {
                let _ = write!(v.caption, " ({})", kind.name());
                if v.status.unreached {
                    v.caption.push_str(" — not reached: last reached frame");
                } else if v.status.clamped {
                    v.caption.push_str(" — beyond the stored range: end frame");
                } else if v.status.linear_fallback {
                    v.caption.push_str(" — no shot path stored: linear");
                }
            }
            v.error = v
                .fields
                .evaluate(m, &v.shape, self.field)
                .err()
                .map(|e| e.to_string());
            if v.error.is_some() {
                v.fields.values.clear();
            }
            max = max.max(v.fields.quantile(colour::AUTO_QUANTILE));
        }
        // The scale's top: the automatic one (kept in `scale_fixed` so the
        // box shows it and the legend reads it) or the chosen one.
        if self.scale_auto {
            self.scale_fixed = max;
        }
        let top = self.scale_fixed;
        let Some(rs) = frame.wgpu_render_state() else {
            return;
        };
        let mut renderer = rs.renderer.write();
        let Some(scene) = renderer.callback_resources.get_mut::<GpuScene>() else {
            return;
        };
        for i in 0..visible {
            let m = &self.models[i];
            let v = &mut self.views[i];
            let field = if v.fields.values.is_empty() {
                Field::None
            } else {
                self.field
            };
            v.soup
                .build(&v.shape, &m.model.faces, field, &v.fields.values, top);
            scene.upload(&rs.device, &rs.queue, i, &v.soup.vertices);
        }
    }

    #[cfg(target_arch = "wasm32")]
    fn open_bytes(&mut self, name: &str, bytes: Vec<u8>) {
        match crate::open::open_bytes(name, bytes) {
            Ok(m) => {
                self.message = None;
                self.add_model(m);
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    fn handle_drops(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for file in dropped {
            #[cfg(not(target_arch = "wasm32"))]
            self.open_path_now(file.path());
            #[cfg(target_arch = "wasm32")]
            crate::web::read_dropped(file.path().to_string_lossy().into_owned(), file);
        }
        #[cfg(target_arch = "wasm32")]
        if let Some((name, bytes)) = crate::web::take_picked_file() {
            self.open_bytes(&name, bytes);
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn open_path_now(&mut self, path: &std::path::Path) {
        match crate::open::open_paths(&[path.to_path_buf()]) {
            Ok(mut models) => {
                self.message = None;
                if models.len() == 1 {
                    self.add_model(models.remove(0));
                } else {
                    self.set_models(models);
                }
            }
            Err(e) => self.message = Some(format!("{e:#}")),
        }
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("shellpca viewer");
            ui.separator();
            if ui
                .button("Demo")
                .on_hover_text("the bundled demo models")
                .clicked()
            {
                match crate::open::demo_models() {
                    Ok(models) => self.set_models(models),
                    Err(e) => self.message = Some(e.to_string()),
                }
            }
            #[cfg(not(target_arch = "wasm32"))]
            ui.menu_button("File", |ui| self.file_menu(ui));
            #[cfg(not(target_arch = "wasm32"))]
            {
                ui.add(
                    egui::TextEdit::singleline(&mut self.open_path)
                        .hint_text("model.npz, mesh or folder")
                        .desired_width(220.0),
                );
                if ui.button("Open").clicked() {
                    let p = std::path::PathBuf::from(self.open_path.trim());
                    self.open_path_now(&p);
                }
            }
            #[cfg(target_arch = "wasm32")]
            if ui
                .button("Open…")
                .on_hover_text("a .npz model or a mesh")
                .clicked()
            {
                crate::web::pick_file();
            }
            ui.label(RichText::new("or drop a file here").weak());
            ui.separator();
            if ui.button("Reset view").clicked() {
                self.camera.reset();
            }
            ui.checkbox(&mut self.wireframe, "Wireframe");
            if self.models.len() == 2
                && ui
                    .checkbox(&mut self.side_by_side, "Side by side")
                    .changed()
            {
                self.dirty = true;
            }
            #[cfg(not(target_arch = "wasm32"))]
            {
                ui.separator();
                ui.add(egui::TextEdit::singleline(&mut self.export_path).desired_width(150.0));
                if ui.button("Save PNG").clicked() {
                    self.request_png(ui.ctx());
                }
                if ui
                    .button("Save shape")
                    .on_hover_text(".obj or .ply, by extension")
                    .clicked()
                {
                    self.save_shape();
                }
            }
        });
        if let Some(m) = &self.message {
            ui.colored_label(Color32::from_rgb(230, 90, 80), m);
        }
    }

    /// Native file dialogs (xdg portal on Linux); where none is available
    /// the typed paths in the top bar do the same.
    #[cfg(not(target_arch = "wasm32"))]
    fn file_menu(&mut self, ui: &mut egui::Ui) {
        if ui.button("Open model or mesh…").clicked() {
            ui.close();
            if let Some(path) = rfd::FileDialog::new()
                .add_filter("shape model", &["npz"])
                .add_filter("mesh", &["obj", "ply", "off", "gltf", "glb"])
                .pick_file()
            {
                self.open_path_now(&path);
            }
        }
        if ui.button("Open mesh set (folder)…").clicked() {
            ui.close();
            if let Some(path) = rfd::FileDialog::new().pick_folder() {
                self.open_path_now(&path);
            }
        }
        ui.separator();
        if ui.button("Save PNG as…").clicked() {
            ui.close();
            if let Some(path) = rfd::FileDialog::new()
                .add_filter("PNG", &["png"])
                .set_file_name("shellpca-view.png")
                .save_file()
            {
                self.export_path = path.display().to_string();
                self.request_png(ui.ctx());
            }
        }
        if ui.button("Save shape as…").clicked() {
            ui.close();
            if let Some(path) = rfd::FileDialog::new()
                .add_filter("mesh", &["ply", "obj"])
                .set_file_name("shape.ply")
                .save_file()
            {
                self.export_path = path.display().to_string();
                self.save_shape();
            }
        }
    }

    fn request_png(&self, ctx: &egui::Context) {
        let slot = self.screenshot.clone();
        ctx.request_screenshot(move |image| {
            if let Ok(mut s) = slot.lock() {
                *s = Some(image);
            }
        });
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn save_shape(&mut self) {
        let Some(m) = self.models.first() else {
            return;
        };
        let path = std::path::PathBuf::from(self.export_path.trim());
        let result = shell_pca::io::write_mesh(&path, &self.views[0].shape, &m.model.faces);
        self.message = Some(match result {
            Ok(()) => format!("wrote {}", path.display()),
            Err(e) => e.to_string(),
        });
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        if self.models.is_empty() {
            ui.label("No model open.");
            return;
        }
        for m in self.models.iter().take(self.visible_count()) {
            ui.label(format!(
                "{} — {}: {} vertices, {} modes, {} training shapes",
                m.kind_label(),
                m.name,
                m.vertex_count(),
                m.mode_count(),
                m.model.training_count
            ));
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Paths");
            let mut changed = ui
                .radio_value(&mut self.path, PathKind::Linear, "linear")
                .changed();
            changed |= ui
                .radio_value(&mut self.path, PathKind::Shot, "shot")
                .on_hover_text("nonlinear paths (discrete EXP) stored in the model")
                .changed();
            self.dirty |= changed;
        });
        if self.path == PathKind::Shot
            && self
                .models
                .iter()
                .any(|m| m.model.kind == ModelKind::Euclidean && m.has_shot_path(0))
        {
            self.dirty |= ui
                .checkbox(&mut self.shot_euclidean, "shot paths for Euclidean too")
                .on_hover_text("EXP from the Euclidean mean along its modes; off: Euclidean PCA's own linear paths")
                .changed();
        }
        ui.horizontal(|ui| {
            ui.label("Range ±");
            ui.add(
                egui::DragValue::new(&mut self.range)
                    .speed(0.05)
                    .range(0.1..=10.0)
                    .suffix(" σ"),
            );
            if ui.button("Reset").clicked() {
                self.coeffs.iter_mut().for_each(|c| *c = 0.0);
                self.animation.playing = false;
                self.dirty = true;
            }
            if ui
                .button("Random")
                .on_hover_text("coefficients drawn from N(0, 1) in σ units")
                .clicked()
            {
                let r = self.range;
                for c in &mut self.coeffs {
                    let z: f64 = StandardNormal.sample(&mut self.rng);
                    *c = z.clamp(-r, r);
                }
                self.dirty = true;
            }
        });
        if let Some((lo, hi)) = self.models.first().and_then(LoadedModel::stored_range) {
            ui.label(RichText::new(format!("stored paths: {lo:+.1}σ … {hi:+.1}σ")).weak());
        }
        let status = self.views[0].status;
        if status.linear_fallback {
            ui.label(RichText::new("some modes have no shot path: shown linearly").weak());
        }
        if status.clamped {
            ui.label(RichText::new("beyond the stored shot range: held at the last frame").weak());
        }
        if status.unreached {
            ui.colored_label(
                Color32::from_rgb(230, 160, 60),
                "some shot frames were not reached when the model was built",
            );
        }
        ui.separator();
        let sigmas: Vec<(f64, f64)> = {
            let m = &self.models[0];
            let total: f64 = m.model.eigenvalues.iter().sum();
            m.sigmas
                .iter()
                .zip(&m.model.eigenvalues)
                .map(|(&s, &l)| (s, if total > 0.0 { l / total } else { 0.0 }))
                .collect()
        };
        egui::ScrollArea::vertical()
            .id_salt("modes")
            .max_height(330.0)
            .show(ui, |ui| {
                let r = self.range;
                for (k, c) in self.coeffs.iter_mut().enumerate() {
                    ui.horizontal(|ui| {
                        let label = match sigmas.get(k) {
                            Some((s, v)) => {
                                format!("mode {:>2}", k + 1)
                                    + &format!("  σ {s:.2e}, {:.1}%", 100.0 * v)
                            }
                            None => format!("mode {:>2}", k + 1),
                        };
                        ui.label(RichText::new(label).monospace());
                    });
                    ui.horizontal(|ui| {
                        let mut changed = ui
                            .add(egui::Slider::new(c, -r..=r).show_value(false))
                            .changed();
                        changed |= ui
                            .add(
                                egui::DragValue::new(c)
                                    .speed(0.02)
                                    .fixed_decimals(2)
                                    .suffix(" σ"),
                            )
                            .changed();
                        if ui
                            .small_button("0")
                            .on_hover_text("reset this mode")
                            .clicked()
                        {
                            *c = 0.0;
                            changed = true;
                        }
                        if changed {
                            self.dirty = true;
                        }
                    });
                }
            });
        ui.separator();
        ui.horizontal(|ui| {
            let label = if self.animation.playing {
                "Pause"
            } else {
                "Play"
            };
            if ui.button(label).clicked() {
                self.animation.playing = !self.animation.playing;
                self.dirty = true;
            }
            let modes = self.coeffs.len().max(1);
            egui::ComboBox::from_id_salt("anim-mode")
                .selected_text(format!("mode {}", self.animation.mode + 1))
                .show_ui(ui, |ui| {
                    for k in 0..modes {
                        ui.selectable_value(&mut self.animation.mode, k, format!("mode {}", k + 1));
                    }
                });
            ui.add(
                egui::DragValue::new(&mut self.animation.period)
                    .speed(0.1)
                    .range(0.5..=60.0)
                    .suffix(" s period"),
            );
        });
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Colour");
            let before = self.field;
            egui::ComboBox::from_id_salt("field")
                .selected_text(self.field.name())
                .show_ui(ui, |ui| {
                    for f in Field::ALL {
                        ui.selectable_value(&mut self.field, f, f.name());
                    }
                });
            self.dirty |= before != self.field;
        });
        if self.field != Field::None {
            ui.horizontal(|ui| {
                self.dirty |= ui.checkbox(&mut self.scale_auto, "auto scale").changed();
                let speed = self.scale_fixed.abs().max(1e-12) * 0.01;
                let drag = ui.add_enabled(
                    !self.scale_auto,
                    egui::DragValue::new(&mut self.scale_fixed)
                        .speed(speed)
                        .range(0.0..=f64::MAX)
                        .custom_formatter(|v, _| format!("{v:.3e}"))
                        .prefix("max "),
                );
                self.dirty |= drag.changed();
            });
        }
        ui.separator();
        plot::variance_plot(ui, &self.models);
    }

    fn central(&mut self, ui: &mut egui::Ui) {
        let visible = self.visible_count();
        if visible == 0 {
            ui.centered_and_justified(|ui| {
                ui.label("Open a model (.npz), a mesh or a mesh folder, or press Demo.");
            });
            return;
        }
        let full = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(full, egui::Sense::click_and_drag());
        // Camera: left drag orbits, right/middle drag (or shift + left) pans,
        // scroll or pinch zooms; the camera is shared by both views.
        let (shift, scroll, zoom) = ui
            .ctx()
            .input(|i| (i.modifiers.shift, i.smooth_scroll_delta.y, i.zoom_delta()));
        let d = response.drag_delta();
        if response.dragged_by(egui::PointerButton::Primary) && !shift {
            self.camera.orbit(d.x, d.y);
        } else if response.dragged() {
            self.camera.pan(d.x, d.y, full.height());
        }
        if response.hovered() {
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
            }
            if zoom != 1.0 {
                self.camera.zoom(zoom.ln() / 0.105);
            }
        }
        if response.double_clicked() {
            self.camera.reset();
        }
        let srgb = self.srgb;
        let width = full.width() / visible as f32;
        self.view_rects.clear();
        for i in 0..visible {
            let rect = egui::Rect::from_min_size(
                full.min + egui::vec2(width * i as f32, 0.0),
                egui::vec2(width, full.height()),
            );
            self.view_rects.push(rect);
            let aspect = rect.width() / rect.height().max(1.0);
            // One camera for all views, each model placed in the first's frame.
            let view = self.camera.view() * self.placements[i];
            let proj = self.camera.projection(aspect);
            let uniforms = Uniforms::new(proj * view, view, self.wireframe, srgb);
            ui.painter().add(egui_wgpu::Callback::new_paint_callback(
                rect,
                ViewCallback { index: i, uniforms },
            ));
            let m = &self.models[i];
            let v = &self.views[i];
            ui.painter().text(
                rect.left_top() + egui::vec2(8.0, 6.0),
                egui::Align2::LEFT_TOP,
                m.kind_label(),
                egui::FontId::proportional(16.0),
                ui.visuals().strong_text_color(),
            );
            ui.painter().text(
                rect.left_top() + egui::vec2(8.0, 26.0),
                egui::Align2::LEFT_TOP,
                &v.caption,
                egui::FontId::proportional(12.0),
                ui.visuals().text_color(),
            );
            if let Some(e) = &v.error {
                ui.painter().text(
                    rect.left_top() + egui::vec2(8.0, 44.0),
                    egui::Align2::LEFT_TOP,
                    e,
                    egui::FontId::proportional(12.0),
                    Color32::from_rgb(230, 90, 80),
                );
            }
            if self.field != Field::None && i + 1 == visible {
                plot::legend(
                    ui.painter(),
                    rect,
                    self.field,
                    self.scale_fixed,
                    ui.visuals().text_color(),
                );
            }
            if i > 0 {
                ui.painter().vline(
                    rect.left(),
                    rect.y_range(),
                    ui.visuals().widgets.noninteractive.bg_stroke,
                );
            }
        }
    }

    fn automation(&mut self, ctx: &egui::Context) {
        let Some(a) = &mut self.automation else {
            return;
        };
        ctx.request_repaint();
        // Unattended runs never hang: a screenshot that has not arrived a
        // minute after the first frame is an error.
        let now = ctx.input(|i| i.time);
        let started = *a.started.get_or_insert(now);
        if now - started > AUTOMATION_TIMEOUT_S {
            eprintln!(
                "error: no screenshot after {AUTOMATION_TIMEOUT_S} s (is the window visible to the compositor?)"
            );
            std::process::exit(1);
        }
        // A few frames for the window and the first upload to settle.
        a.settled_frames += 1;
        if !a.requested && a.settled_frames >= 4 {
            a.requested = true;
            self.request_png(ctx);
        }
    }

    /// Shows the first pending figure cell (all other modes at 0).
    fn start_grid_cell(&mut self) {
        let Some(run) = self.automation.as_ref().and_then(|a| a.grid.as_ref()) else {
            return;
        };
        let Some(&(mode, t)) = run.pending.first() else {
            return;
        };
        self.coeffs.iter_mut().for_each(|c| *c = 0.0);
        if let Some(c) = self.coeffs.get_mut(mode) {
            *c = t;
        }
        self.dirty = true;
    }

    fn take_screenshot(&mut self, ctx: &egui::Context) {
        let image = self.screenshot.lock().ok().and_then(|mut s| s.take());
        let Some(image) = image else {
            return;
        };
        if self.automation.as_ref().is_some_and(|a| a.grid.is_some()) {
            self.grid_captured(ctx, &image);
            return;
        }
        let path = match &self.automation {
            Some(a) => a.path.clone(),
            None => std::path::PathBuf::from(self.export_path.trim()),
        };
        let result = crate::export::write_png(&path, &image);
        match (&self.automation, result) {
            (Some(_), Ok(())) => {
                eprintln!("wrote {}", path.display());
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            (Some(_), Err(e)) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
            (None, Ok(())) => self.message = Some(format!("wrote {}", path.display())),
            (None, Err(e)) => self.message = Some(e.to_string()),
        }
    }

    /// Stores the views of a captured figure cell; after the last one,
    /// writes the figure and quits.
    fn grid_captured(&mut self, ctx: &egui::Context, image: &ColorImage) {
        let ppp = ctx.pixels_per_point();
        let views: Vec<ColorImage> = self
            .view_rects
            .iter()
            .map(|r| crate::export::crop(image, *r, ppp))
            .collect();
        let Some(a) = self.automation.as_mut() else {
            return;
        };
        let Some(run) = a.grid.as_mut() else {
            return;
        };
        run.cells.push(views);
        if !run.pending.is_empty() {
            run.pending.remove(0);
        }
        a.requested = false;
        a.settled_frames = 0;
        if !run.pending.is_empty() {
            self.start_grid_cell();
            return;
        }
        let figure = crate::export::grid(&run.cells, run.rows, run.columns);
        match crate::export::write_png(&a.path, &figure) {
            Ok(()) => {
                eprintln!(
                    "wrote {} ({} × {} cells of {} view(s))",
                    a.path.display(),
                    run.rows,
                    run.columns,
                    run.cells.first().map_or(0, Vec::len)
                );
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
    }
}

/// The matrix taking `shape`'s frame into `target`'s: their rigid (Kabsch)
/// alignment when they have the same vertices, else the shift between
/// their bounding-box centres.
fn placement(shape: &[f64], target: &[f64]) -> nalgebra::Matrix4<f32> {
    if shape.len() == target.len() {
        let m = shell_pca::align::rigid_alignment(shape, target).to_homogeneous();
        return m.cast::<f32>();
    }
    let centre = |x: &[f64]| {
        let (lo, hi) = shell_energy::geometry::bounding_box(x);
        nalgebra::Vector3::from_fn(|d, _| (0.5 * (lo[d] + hi[d])) as f32)
    };
    nalgebra::Matrix4::new_translation(&(centre(target) - centre(shape)))
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        if let Some(rs) = frame.wgpu_render_state() {
            self.srgb = rs.target_format.is_srgb();
        }
        self.handle_drops(&ctx);
        self.take_screenshot(&ctx);
        let dt = ctx.input(|i| f64::from(i.stable_dt)).min(0.1);
        self.update_shown(dt);
        self.refresh(frame);
        egui::Panel::top("top").show(ui, |ui| self.top_bar(ui));
        egui::Panel::left("controls")
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .id_salt("controls")
                    .show(ui, |ui| self.controls(ui));
            });
        egui::CentralPanel::default().show(ui, |ui| self.central(ui));
        if self.animation.playing || self.dirty {
            ctx.request_repaint();
        }
        #[cfg(target_arch = "wasm32")]
        ctx.request_repaint_after(std::time::Duration::from_millis(250));
        self.automation(&ctx);
    }

    #[cfg(target_arch = "wasm32")]
    fn as_any_mut(&mut self) -> Option<&mut dyn std::any::Any> {
        Some(&mut *self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_string_sets_start_options() {
        let o =
            StartOptions::from_query("mode=2&sigma=-1.5&path=shot&colour=bending&wireframe=1&play")
                .unwrap();
        assert_eq!(o.mode, Some(2));
        assert_eq!(o.sigma, -1.5);
        assert_eq!(o.path, PathKind::Shot);
        assert_eq!(o.field, Field::Bending);
        assert!(o.wireframe && o.play);
        assert!(StartOptions::from_query("").unwrap().mode.is_none());
        assert!(StartOptions::from_query("sigma=x").is_err());
        assert!(StartOptions::from_query("path=curvy").is_err());
        assert!(StartOptions::from_query("zoom=2").is_err());
    }
}
