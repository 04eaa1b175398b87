//! Exports: the current frame as PNG (desktop; the shape itself is written
//! with `shell_pca::io::write_mesh`).

use std::path::{Path, PathBuf};

use eframe::egui::ColorImage;

/// Why a PNG could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// Encoding or writing failed (nothing is left at `path`).
    #[error("{path}: {message}")]
    Write {
        /// The target.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// The RGBA8 bytes of `image` (row-major, top row first).
pub fn rgba_bytes(image: &ColorImage) -> Vec<u8> {
    image.pixels.iter().flat_map(|c| c.to_array()).collect()
}

/// Writes `image` as an 8-bit RGBA PNG, through a temporary file renamed
/// into place.
pub fn write_png(path: &Path, image: &ColorImage) -> Result<(), PngError> {
    let [w, h] = image.size;
    let data = rgba_bytes(image);
    shell_pca::io::write_atomically(path, |out| {
        let mut encoder = png::Encoder::new(out, w as u32, h as u32);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&data)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| PngError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The part of `image` under `rect` (in points, `ppp` pixels per point),
/// clamped to the image.
pub fn crop(image: &ColorImage, rect: eframe::egui::Rect, ppp: f32) -> ColorImage {
    let [w, h] = image.size;
    let x0 = ((rect.min.x * ppp).round().max(0.0) as usize).min(w);
    let y0 = ((rect.min.y * ppp).round().max(0.0) as usize).min(h);
    let x1 = ((rect.max.x * ppp).round().max(0.0) as usize).clamp(x0, w);
    let y1 = ((rect.max.y * ppp).round().max(0.0) as usize).clamp(y0, h);
    let mut pixels = Vec::with_capacity((x1 - x0) * (y1 - y0));
    for y in y0..y1 {
        pixels.extend_from_slice(&image.pixels[y * w + x0..y * w + x1]);
    }
    ColorImage::new([x1 - x0, y1 - y0], pixels)
}

/// A figure from `cells[cell][view]` (cells in row-major `(row, column)`
/// order over `rows × columns`): each cell's views are stacked as separate
/// rows (view 0 above view 1), so a row of the figure is one model at one
/// mode across the σ values. Cells are placed on a grid of the largest
/// view size, 4 px apart, on a dark background.
pub fn grid(cells: &[Vec<ColorImage>], rows: usize, columns: usize) -> ColorImage {
    use eframe::egui::Color32;
    let views = cells.iter().map(Vec::len).max().unwrap_or(0);
    let (cw, ch) = cells
        .iter()
        .flatten()
        .fold((0, 0), |(w, h), v| (w.max(v.size[0]), h.max(v.size[1])));
    let gap = 4;
    let width = columns * cw + (columns + 1) * gap;
    let height = rows * views * ch + (rows * views + 1) * gap;
    let mut out = ColorImage::new(
        [width, height],
        vec![Color32::from_gray(12); width * height],
    );
    for (c, cell) in cells.iter().enumerate().take(rows * columns) {
        let (row, column) = (c / columns, c % columns);
        for (v, view) in cell.iter().enumerate() {
            let x0 = gap + column * (cw + gap);
            let y0 = gap + (row * views + v) * (ch + gap);
            for y in 0..view.size[1] {
                let src = &view.pixels[y * view.size[0]..(y + 1) * view.size[0]];
                let dst = (y0 + y) * width + x0;
                out.pixels[dst..dst + src.len()].copy_from_slice(src);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use eframe::egui::Color32;

    #[test]
    fn crop_and_grid_place_pixels() {
        use eframe::egui::{Rect, pos2};
        let mut image = ColorImage::new([4, 3], vec![Color32::BLACK; 12]);
        image.pixels[4 + 2] = Color32::RED; // (x 2, y 1)
        // Points to pixels at 2 px per point: (1, 0)..(3, 2).
        let c = crop(
            &image,
            Rect::from_min_max(pos2(0.5, 0.0), pos2(1.5, 1.0)),
            2.0,
        );
        assert_eq!(c.size, [2, 2]);
        assert_eq!(c.pixels[3], Color32::RED);
        // Clamped to the image.
        let c = crop(
            &image,
            Rect::from_min_max(pos2(2.0, 1.0), pos2(9.0, 9.0)),
            1.0,
        );
        assert_eq!(c.size, [2, 2]);
        assert_eq!(c.pixels[0], Color32::RED);
        // 1 row × 2 columns of cells with two views each.
        let red = ColorImage::new([2, 2], vec![Color32::RED; 4]);
        let blue = ColorImage::new([2, 2], vec![Color32::BLUE; 4]);
        let g = grid(&[vec![red.clone(), blue.clone()], vec![blue, red]], 1, 2);
        assert_eq!(g.size, [2 * 2 + 3 * 4, 2 * 2 + 3 * 4]);
        let at = |x: usize, y: usize| g.pixels[y * g.size[0] + x];
        assert_eq!(at(4, 4), Color32::RED); // row 0 (view 0), column 0
        assert_eq!(at(4, 10), Color32::BLUE); // view 1 below it
        assert_eq!(at(10, 4), Color32::BLUE); // column 1
        assert_eq!(at(0, 0), Color32::from_gray(12));
    }

    #[test]
    fn png_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.png");
        let mut image = ColorImage::new([3, 2], vec![Color32::BLACK; 6]);
        image.pixels[4] = Color32::from_rgb(10, 200, 30);
        write_png(&path, &image).unwrap();
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(&buf[16..20], &[10, 200, 30, 255]);
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temp file left"
        );
    }
}
