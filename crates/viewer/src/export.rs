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

#[cfg(test)]
mod tests {
    use super::*;
    use eframe::egui::Color32;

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
