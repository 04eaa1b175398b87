//! Line charts of the evaluation (the paper's figures 6–8: one axis, the
//! Euclidean and the Shell curve) drawn once with plotters and written as
//! SVG and as PNG. Text uses the Ubuntu Light font embedded in the binary
//! (`epaint_default_fonts`), so the PNG looks the same on a machine without
//! system fonts.

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve: a name, a colour (RGB) and its points.
pub struct Series<'a> {
    pub name: &'a str,
    pub colour: (u8, u8, u8),
    pub points: Vec<(f64, f64)>,
}

/// A chart: title, axis labels and curves.
pub struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
}

/// Pixel size of the PNG (the SVG has the same user units).
const SIZE: (u32, u32) = (800, 520);

/// The font family name the embedded font is registered under.
pub const FAMILY: &str = "sans-serif";

fn register_font() -> Result<()> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(
            FAMILY,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the embedded plot font could not be loaded"))
    }
}

/// The data range of all finite points: `x` exactly, `y` from 0 (or below
/// if negative) to 5 % above the largest value; a degenerate range is
/// widened to 1.
fn ranges(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, f64::NEG_INFINITY);
    for &(x, y) in series.iter().flat_map(|s| s.points.iter()) {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y1) = (0.0, 1.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    ((x0, x1), (y0, y1 + 0.05 * (y1 - y0)))
}

fn tick_label(t: &f64) -> String {
    let t = *t;
    if t == 0.0 {
        "0".into()
    } else if t.abs() >= 1e-3 && t.abs() < 1e4 {
        format!("{}", (t * 1e6).round() / 1e6)
    } else {
        format!("{t:.1e}")
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, chart: &Chart) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the chart: {e}");
    root.fill(&WHITE).map_err(err)?;
    let ((x0, x1), (y0, y1)) = ranges(&chart.series);
    let mut c = ChartBuilder::on(root)
        .caption(chart.title, (FAMILY, 24))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    for s in &chart.series {
        let (r, g, b) = s.colour;
        let colour = RGBColor(r, g, b);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(err)?
            .label(s.name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2))
            });
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(err)?;
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, 16))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(120, 120, 120))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The chart as a standalone SVG document.
pub fn chart_svg(chart: &Chart) -> Result<String> {
    render_svg(SIZE, |root| draw(root, chart))
}

/// The chart as PNG bytes (RGB, 8 bit).
pub fn chart_png(chart: &Chart) -> Result<Vec<u8>> {
    render_png(SIZE, |root| draw(root, chart))
}

/// Whatever `draw` draws on a `size` SVG canvas, as a document.
pub fn render_svg(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
) -> Result<String> {
    register_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw(&root)?;
    }
    Ok(out)
}

/// Whatever `draw` draws on a `size` bitmap, as PNG bytes (RGB, 8 bit).
pub fn render_png(
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<Vec<u8>> {
    register_font()?;
    let (w, h) = size;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root)?;
    }
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&rgb)?;
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart() -> Chart<'static> {
        Chart {
            title: "Compactness",
            x_label: "number of modes K",
            y_label: "explained variance",
            series: vec![
                Series {
                    name: "Euclidean PCA",
                    colour: (31, 119, 180),
                    points: vec![(1.0, 0.4), (2.0, 0.7), (3.0, 1.0)],
                },
                Series {
                    name: "Shell PCA",
                    colour: (214, 39, 40),
                    points: vec![(1.0, 0.5), (2.0, 0.8), (3.0, 1.0)],
                },
            ],
        }
    }

    #[test]
    fn png_decodes_and_shows_both_curves_and_text() {
        let bytes = chart_png(&chart()).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), SIZE);
        let px: Vec<&[u8]> = buf[..info.buffer_size()].chunks(3).collect();
        let near = |p: &[u8], c: (u8, u8, u8)| {
            (p[0] as i32 - c.0 as i32).abs() < 30
                && (p[1] as i32 - c.1 as i32).abs() < 30
                && (p[2] as i32 - c.2 as i32).abs() < 30
        };
        for s in &chart().series {
            let n = px.iter().filter(|p| near(p, s.colour)).count();
            assert!(n > 200, "{}: {n} pixels of its colour", s.name);
        }
        // Text (title, ticks, legend) is drawn: many dark grey pixels.
        let dark = px
            .iter()
            .filter(|p| p[0] < 90 && p[1] < 90 && p[2] < 90)
            .count();
        assert!(dark > 2000, "{dark} dark pixels");
    }

    #[test]
    fn svg_has_the_title_the_labels_and_both_curves() {
        let svg = chart_svg(&chart()).unwrap();
        assert!(svg.starts_with("<svg"));
        for t in [
            "Compactness",
            "Euclidean PCA",
            "Shell PCA",
            "explained variance",
        ] {
            assert!(svg.contains(t), "{t}");
        }
        assert!(svg.matches("<polyline").count() >= 2);
    }
}
