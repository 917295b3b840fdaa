//! The picture: an 8-bit RGB image, its pixel access, and PNG output (via the `png` crate,
//! written atomically like every obscura output).

use std::io::{self, Write};
use std::path::Path;

/// An sRGB image, 8 bits per channel, rows top to bottom, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    pixels: Vec<u8>,
}

impl Image {
    /// The largest width or height an image may have.
    pub const MAX_SIDE: u32 = 16_384;

    /// A `width × height` image filled with `color`. Sides are clamped to 1..=[`Image::MAX_SIDE`].
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Image {
        let (width, height) = (
            width.clamp(1, Self::MAX_SIDE),
            height.clamp(1, Self::MAX_SIDE),
        );
        let n = width as usize * height as usize;
        let mut pixels = Vec::with_capacity(3 * n);
        for _ in 0..n {
            pixels.extend_from_slice(&color);
        }
        Image {
            width,
            height,
            pixels,
        }
    }

    /// An image from raw RGB8 bytes, or `None` if the sizes disagree or are out of range.
    pub fn from_rgb(width: u32, height: u32, pixels: Vec<u8>) -> Option<Image> {
        let ok = (1..=Self::MAX_SIDE).contains(&width)
            && (1..=Self::MAX_SIDE).contains(&height)
            && pixels.len() == 3 * width as usize * height as usize;
        ok.then_some(Image {
            width,
            height,
            pixels,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The RGB8 bytes, row-major, top row first.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// Pixel `(x, y)` (x right, y down), or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        let i = self.index(x as i64, y as i64)?;
        Some([self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]])
    }

    /// Sets pixel `(x, y)`; does nothing outside the image.
    pub fn set(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if let Some(i) = self.index(x, y) {
            self.pixels[i..i + 3].copy_from_slice(&color);
        }
    }

    /// Mixes `color` into pixel `(x, y)` with opacity `alpha` ∈ [0, 1]; nothing outside.
    pub fn blend(&mut self, x: i64, y: i64, color: [u8; 3], alpha: f32) {
        let a = if alpha.is_nan() {
            0.0
        } else {
            alpha.clamp(0.0, 1.0)
        };
        if let Some(i) = self.index(x, y) {
            for (px, &c) in self.pixels[i..i + 3].iter_mut().zip(&color) {
                let old = *px as f32;
                *px = (old + a * (c as f32 - old)).round() as u8;
            }
        }
    }

    /// Fills the rectangle with corner `(x, y)` and size `w × h`, clipped to the image.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: [u8; 3], alpha: f32) {
        let (x0, x1) = (x.max(0), (x + w).min(self.width as i64));
        let (y0, y1) = (y.max(0), (y + h).min(self.height as i64));
        for yy in y0..y1 {
            for xx in x0..x1 {
                self.blend(xx, yy, color, alpha);
            }
        }
    }

    fn index(&self, x: i64, y: i64) -> Option<usize> {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return None;
        }
        Some(3 * (y as usize * self.width as usize + x as usize))
    }

    /// The image as PNG bytes (8-bit RGB, default compression).
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        if let Err(e) = self.write_png_to(&mut out) {
            // Only invalid dimensions can fail when writing to memory, and `Image` rules them out.
            debug_assert!(false, "PNG encoding failed: {e}");
            out.clear();
        }
        out
    }

    /// Writes the image as a PNG file, atomically (temporary file in the same folder, then
    /// rename; see [`crate::output::write_atomic`]).
    pub fn write_png(&self, path: &Path) -> io::Result<()> {
        crate::output::write_atomic(path, |w| self.write_png_to(w))
    }

    /// Encodes the image as PNG into `w`.
    pub fn write_png_to<W: Write>(&self, w: W) -> io::Result<()> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(png_error)?;
        writer.write_image_data(&self.pixels).map_err(png_error)?;
        writer.finish().map_err(png_error)
    }
}

fn png_error(e: png::EncodingError) -> io::Error {
    match e {
        png::EncodingError::IoError(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let decoder = png::Decoder::new(bytes);
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    #[test]
    fn png_round_trip_keeps_size_and_pixels() {
        let mut img = Image::new(37, 21, [10, 20, 30]);
        img.set(0, 0, [255, 0, 0]);
        img.set(36, 20, [0, 255, 0]);
        let (info, buf) = decode(&img.encode_png());
        assert_eq!((info.width, info.height), (37, 21));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        assert_eq!(buf, img.pixels());
    }

    #[test]
    fn write_png_writes_a_decodable_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("picture.png");
        let img = Image::new(8, 5, [200, 100, 50]);
        img.write_png(&path).unwrap();
        let (info, buf) = decode(&std::fs::read(&path).unwrap());
        assert_eq!((info.width, info.height), (8, 5));
        assert_eq!(&buf[..3], &[200, 100, 50]);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn sizes_are_clamped_and_raw_sizes_checked() {
        let img = Image::new(0, 0, [0; 3]);
        assert_eq!((img.width(), img.height()), (1, 1));
        assert!(Image::from_rgb(2, 2, vec![0; 11]).is_none());
        assert!(Image::from_rgb(0, 2, vec![]).is_none());
        assert!(Image::from_rgb(2, 2, vec![0; 12]).is_some());
    }

    #[test]
    fn pixel_access_outside_is_ignored() {
        let mut img = Image::new(4, 4, [0; 3]);
        img.set(-1, 0, [9; 3]);
        img.set(4, 0, [9; 3]);
        img.fill_rect(-10, -10, 100, 2, [9; 3], 1.0);
        assert_eq!(img.get(4, 0), None);
        assert_eq!(img.get(3, 0), Some([0; 3]));
        img.blend(1, 1, [200; 3], 0.5);
        assert_eq!(img.get(1, 1), Some([100; 3]));
    }
}
