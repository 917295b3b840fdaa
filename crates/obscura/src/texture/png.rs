//! The texture as a gray PNG (8 or 16 bits) and back: behind the `render` feature, with the
//! rest of the picture code, so the core library builds without an image codec.

use super::{PngDepth, Texture};
use crate::output::write_atomic;
use std::io;
use std::path::Path;

impl Texture {
    /// The texture as a gray PNG: value `a` → `round(clamp(a, 0, 1) · 255)` (or `· 65535`),
    /// NaN → white (open), as [`crate::output::gray`] does for vertex colours. Values are
    /// linear (no sRGB curve), which is what glTF's occlusionTexture expects.
    pub fn encode_png(&self, depth: PngDepth) -> Vec<u8> {
        let mut out = Vec::new();
        // Writing into memory can fail only on invalid parameters, which Texture rules out.
        if let Err(e) = self.write_png_to(&mut out, depth) {
            debug_assert!(false, "PNG encoding failed: {e}");
        }
        out
    }

    fn write_png_to(&self, w: &mut impl io::Write, depth: PngDepth) -> io::Result<()> {
        let mut encoder = png::Encoder::new(w, self.width, self.height);
        encoder.set_color(png::ColorType::Grayscale);
        let data: Vec<u8> = match depth {
            PngDepth::Eight => {
                encoder.set_depth(png::BitDepth::Eight);
                self.values
                    .iter()
                    .map(|&a| crate::output::gray(a))
                    .collect()
            }
            PngDepth::Sixteen => {
                encoder.set_depth(png::BitDepth::Sixteen);
                self.values
                    .iter()
                    .flat_map(|&a| {
                        let g = if a.is_nan() { 1.0 } else { a.clamp(0.0, 1.0) };
                        ((g * 65535.0).round() as u16).to_be_bytes()
                    })
                    .collect()
            }
        };
        let mut writer = encoder.write_header().map_err(io::Error::other)?;
        writer.write_image_data(&data).map_err(io::Error::other)?;
        writer.finish().map_err(io::Error::other)
    }

    /// Three textures of one size as the red, green and blue of an 8-bit RGB PNG (each value
    /// as [`Texture::encode_png`] maps it): a normal map from the channels of a
    /// [`super::TextureMap::BentNormals`] bake. `None` unless there are three of one size.
    pub fn encode_rgb_png(channels: &[Texture]) -> Option<Vec<u8>> {
        let [r, g, b] = channels else {
            return None;
        };
        if [g, b]
            .iter()
            .any(|t| (t.width, t.height) != (r.width, r.height))
        {
            return None;
        }
        let data: Vec<u8> = (0..r.values.len())
            .flat_map(|i| [r, g, b].map(|t| crate::output::gray(t.values[i])))
            .collect();
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, r.width, r.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().ok()?;
        writer.write_image_data(&data).ok()?;
        writer.finish().ok()?;
        Some(out)
    }

    /// Writes [`Texture::encode_png`] to `path` atomically.
    pub fn write_png(&self, path: &Path, depth: PngDepth) -> io::Result<()> {
        let bytes = self.encode_png(depth);
        write_atomic(path, |w| io::Write::write_all(w, &bytes))
    }

    /// Reads a PNG as a texture: the first channel (gray, or red of RGB/RGBA), scaled to
    /// [0, 1]; palette images are expanded first. Every texel is marked
    /// [`Texel::Inside`](super::Texel::Inside).
    /// Images larger than [`Texture::MAX_SIDE`] are refused before they are decoded.
    pub fn decode_png(bytes: &[u8]) -> Result<Texture, String> {
        let (buf, frame) = decode_frame(bytes, png::Transformations::EXPAND)?;
        let (w, h) = (frame.width, frame.height);
        let channels = frame.color_type.samples();
        let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
        let bytes_per_sample = if sixteen { 2 } else { 1 };
        let mut values = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h as usize {
            let row = buf
                .get(y * frame.line_size..(y + 1) * frame.line_size)
                .ok_or("truncated image data")?;
            for x in 0..w as usize {
                let at = x * channels * bytes_per_sample;
                let v = if sixteen {
                    let b = row.get(at..at + 2).ok_or("truncated image data")?;
                    u16::from_be_bytes([b[0], b[1]]) as f32 / 65535.0
                } else {
                    // EXPAND has turned palettes and gray below 8 bits into 8-bit samples.
                    *row.get(at).ok_or("truncated image data")? as f32 / 255.0
                };
                values.push(v);
            }
        }
        Texture::from_values(w, h, values).ok_or_else(|| "inconsistent image size".into())
    }

    /// Reads a PNG file (see [`Texture::decode_png`]).
    pub fn read_png(path: &Path) -> io::Result<Texture> {
        let bytes = std::fs::read(path).map_err(|e| {
            io::Error::new(e.kind(), format!("{}: cannot read: {e}", path.display()))
        })?;
        Texture::decode_png(&bytes).map_err(|m| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: {m}", path.display()),
            )
        })
    }

    /// The ORM packing of glTF: a copy of the PNG `metallic_roughness` (G = roughness,
    /// B = metallic) with this texture in its red channel, sampled bilinearly at each pixel's
    /// centre (the two images cover the same texture space at any resolutions). Gray images
    /// become RGB, alpha is kept, 16-bit images are read at 8 bits. Errors: not a PNG (a JPEG
    /// included), or larger than [`Texture::MAX_SIDE`] a side.
    pub fn pack_into_red(&self, metallic_roughness: &[u8]) -> Result<Vec<u8>, String> {
        let (buf, frame) = decode_frame(
            metallic_roughness,
            png::Transformations::EXPAND | png::Transformations::STRIP_16,
        )?;
        let (w, h) = (frame.width, frame.height);
        let channels = frame.color_type.samples();
        let alpha = matches!(
            frame.color_type,
            png::ColorType::Rgba | png::ColorType::GrayscaleAlpha
        );
        let out_channels = if alpha { 4 } else { 3 };
        let mut out = Vec::with_capacity(w as usize * h as usize * out_channels);
        for y in 0..h as usize {
            let row = buf
                .get(y * frame.line_size..(y + 1) * frame.line_size)
                .ok_or("truncated image data")?;
            for x in 0..w as usize {
                let px = row
                    .get(x * channels..(x + 1) * channels)
                    .ok_or("truncated image data")?;
                let (g, b, a) = match channels {
                    1 => (px[0], px[0], 255),
                    2 => (px[0], px[0], px[1]),
                    3 => (px[1], px[2], 255),
                    _ => (px[1], px[2], px[3]),
                };
                let uv = [(x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32];
                out.extend_from_slice(&[crate::output::gray(self.sample_bilinear(uv)), g, b]);
                if alpha {
                    out.push(a);
                }
            }
        }
        let mut png_bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut png_bytes, w, h);
        encoder.set_color(if alpha {
            png::ColorType::Rgba
        } else {
            png::ColorType::Rgb
        });
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(&out).map_err(|e| e.to_string())?;
        writer.finish().map_err(|e| e.to_string())?;
        Ok(png_bytes)
    }
}

/// Decodes the first frame of the PNG `bytes` with `transformations`: its samples and layout.
/// Images larger than [`Texture::MAX_SIDE`] a side, or whose samples would take over 1 GiB,
/// are refused before they are decoded.
fn decode_frame(
    bytes: &[u8],
    transformations: png::Transformations,
) -> Result<(Vec<u8>, png::OutputInfo), String> {
    // The decoder's own limit on its allocations (its default is 64 MiB).
    let mut decoder = png::Decoder::new_with_limits(bytes, png::Limits { bytes: 1 << 30 });
    decoder.set_transformations(transformations);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let (w, h) = (reader.info().width, reader.info().height);
    if !(1..=Texture::MAX_SIDE).contains(&w) || !(1..=Texture::MAX_SIDE).contains(&h) {
        return Err(format!(
            "the image is {w} × {h}; at most {} a side is read",
            Texture::MAX_SIDE
        ));
    }
    let size = reader.output_buffer_size();
    if size > 1 << 30 {
        return Err(format!(
            "the decoded image would take {size} bytes; at most 1 GiB is read"
        ));
    }
    let mut buf = vec![0u8; size];
    let frame = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    Ok((buf, frame))
}
