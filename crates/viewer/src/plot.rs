//! Small plots drawn with egui's painter: eigenvalue spectrum with the
//! cumulative explained variance, and the colour-map legend.

use eframe::egui::{self, Color32, Pos2, Rect, Stroke, vec2};

use crate::colour::{self, Field};
use crate::scene::LoadedModel;

/// Bars of `λ_k / Σλ` per mode and the cumulative variance as a line, for
/// each model (Shell in orange, Euclidean in blue), modes on the x axis.
pub fn variance_plot(ui: &mut egui::Ui, models: &[LoadedModel]) {
    ui.label("Explained variance per mode (bars) and cumulative (lines)");
    let (response, painter) =
        ui.allocate_painter(vec2(ui.available_width(), 150.0), egui::Sense::hover());
    let rect = response.rect.shrink2(vec2(28.0, 10.0));
    let visuals = ui.visuals();
    painter.rect_stroke(
        rect,
        0.0,
        visuals.widgets.noninteractive.bg_stroke,
        egui::StrokeKind::Inside,
    );
    let modes = models
        .iter()
        .map(LoadedModel::mode_count)
        .max()
        .unwrap_or(0);
    if modes == 0 {
        return;
    }
    let x = |k: f32| rect.left() + rect.width() * (k + 0.5) / modes as f32;
    let y = |v: f32| rect.bottom() - rect.height() * v.clamp(0.0, 1.0);
    for (label, v) in [("0", 0.0), ("1", 1.0)] {
        painter.text(
            Pos2::new(rect.left() - 4.0, y(v)),
            egui::Align2::RIGHT_CENTER,
            label,
            egui::FontId::proportional(10.0),
            visuals.weak_text_color(),
        );
    }
    let bar = rect.width() / modes as f32 / (models.len().max(1) as f32 + 0.5);
    for (mi, m) in models.iter().enumerate() {
        let colour = model_colour(m);
        let total: f64 = m.model.eigenvalues.iter().sum();
        if total <= 0.0 {
            continue;
        }
        let mut cumulative = 0.0;
        let mut line = Vec::with_capacity(m.mode_count());
        for (k, l) in m.model.eigenvalues.iter().enumerate() {
            let share = (l / total) as f32;
            cumulative += share;
            let left = x(k as f32) - 0.5 * bar * models.len() as f32 + bar * mi as f32;
            painter.rect_filled(
                Rect::from_min_max(Pos2::new(left, y(share)), Pos2::new(left + bar, y(0.0))),
                0.0,
                colour.gamma_multiply(0.6),
            );
            line.push(Pos2::new(x(k as f32), y(cumulative)));
        }
        painter.add(egui::Shape::line(line, Stroke::new(1.5, colour)));
        painter.text(
            Pos2::new(rect.right() - 4.0, rect.top() + 4.0 + 12.0 * mi as f32),
            egui::Align2::RIGHT_TOP,
            m.kind_label(),
            egui::FontId::proportional(10.0),
            colour,
        );
    }
    painter.text(
        Pos2::new(rect.center().x, rect.bottom() + 1.0),
        egui::Align2::CENTER_TOP,
        format!("modes 1…{modes}"),
        egui::FontId::proportional(10.0),
        visuals.weak_text_color(),
    );
}

/// The plot colour of a model's kind.
pub fn model_colour(m: &LoadedModel) -> Color32 {
    match m.model.kind {
        shell_pca::model::ModelKind::Shell => Color32::from_rgb(235, 130, 40),
        shell_pca::model::ModelKind::Euclidean => Color32::from_rgb(60, 130, 220),
    }
}

/// A vertical colour bar in the top-right corner of `view`, from 0 to
/// `max`, titled with the field and its units, labelled in `text`.
pub fn legend(painter: &egui::Painter, view: Rect, field: Field, max: f64, text: Color32) {
    let bar = Rect::from_min_size(
        Pos2::new(view.right() - 36.0, view.top() + 30.0),
        vec2(14.0, 150.0),
    );
    let steps = 32;
    for i in 0..steps {
        let s0 = i as f32 / steps as f32;
        let s1 = (i + 1) as f32 / steps as f32;
        let c = colour::ramp(f64::from(0.5 * (s0 + s1)));
        let colour = Color32::from_rgb(
            (c[0] * 255.0) as u8,
            (c[1] * 255.0) as u8,
            (c[2] * 255.0) as u8,
        );
        painter.rect_filled(
            Rect::from_min_max(
                Pos2::new(bar.left(), bar.bottom() - s1 * bar.height()),
                Pos2::new(bar.right(), bar.bottom() - s0 * bar.height()),
            ),
            0.0,
            colour,
        );
    }
    let font = egui::FontId::proportional(11.0);
    painter.text(
        Pos2::new(bar.left() - 4.0, bar.top()),
        egui::Align2::RIGHT_CENTER,
        format!("{max:.2e}"),
        font.clone(),
        text,
    );
    painter.text(
        Pos2::new(bar.left() - 4.0, bar.bottom()),
        egui::Align2::RIGHT_CENTER,
        "0",
        font.clone(),
        text,
    );
    painter.text(
        Pos2::new(bar.right(), bar.top() - 6.0),
        egui::Align2::RIGHT_BOTTOM,
        field.legend(),
        font,
        text,
    );
}
