//! Reading screenshots and checking that a mesh was drawn.

#![allow(dead_code)]

use std::path::Path;

/// An RGBA8 image.
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgba: Vec<u8>,
}

/// Decodes an 8-bit RGB or RGBA PNG.
pub fn read_png(path: &Path) -> Image {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf,
        png::ColorType::Rgb => buf
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        other => panic!("{}: unexpected PNG colour type {other:?}", path.display()),
    };
    Image {
        width: info.width as usize,
        height: info.height as usize,
        rgba,
    }
}

fn differs(a: [u8; 3], b: [u8; 3]) -> bool {
    (0..3).any(|c| a[c].abs_diff(b[c]) > 24)
}

impl Image {
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 4 * (y * self.width + x);
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2]]
    }

    /// Fraction of pixels in columns `[x0, x1)` (rows below the top eighth)
    /// that differ from the view's background (its bottom-right corner).
    pub fn covered(&self, x0: usize, x1: usize) -> f64 {
        let background = self.pixel(x1 - 4, self.height - 4);
        let y0 = self.height / 8;
        let hit = (y0..self.height)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| differs(self.pixel(x, y), background))
            .count();
        hit as f64 / ((x1 - x0) * (self.height - y0)) as f64
    }

    /// Fraction of pixels in columns `[x0, x1)` that differ between two
    /// images of the same size.
    pub fn differing(&self, other: &Image, x0: usize, x1: usize) -> f64 {
        assert_eq!((self.width, self.height), (other.width, other.height));
        let hit = (0..self.height)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| differs(self.pixel(x, y), other.pixel(x, y)))
            .count();
        hit as f64 / ((x1 - x0) * self.height) as f64
    }
}

/// The checks both screenshot tests make on the viewer with the demo's
/// Shell and Euclidean models side by side at mode 1 = −2σ and +2σ: both
/// views show a mesh, and the two mode values differ visibly.
pub fn check_pair(minus: &Image, plus: &Image) {
    let w = minus.width;
    // The control panel takes the left third or less; the views the rest.
    let (left, mid, right) = (w * 2 / 5, w * 7 / 10, w);
    for (name, img) in [("-2σ", minus), ("+2σ", plus)] {
        let shell = img.covered(left, mid);
        let euclid = img.covered(mid, right);
        assert!(shell > 0.03, "{name}: Shell view nearly empty ({shell:.3})");
        assert!(
            euclid > 0.03,
            "{name}: Euclidean view nearly empty ({euclid:.3})"
        );
    }
    let share = minus.differing(plus, left, right);
    assert!(share > 0.01, "±2σ screenshots barely differ ({share:.4})");
}
