//! The texture as OpenEXR and back (feature `exr`, on by default): one channel `Y` of 32-bit
//! floats, the linear accessibility exactly as baked (no clamping, quantization or curve; a
//! texture never holds NaN: unbaked texels hold the mean), lossless ZIP compression, one
//! scanline block per 16 rows. For pipelines that process the AO further (EXR keeps values
//! bit for bit); glTF cannot reference it (its images are PNG or JPEG).

use super::Texture;
use exr::prelude::*;
use std::io::Cursor;

impl Texture {
    /// The texture as a single-channel (`Y`, f32) OpenEXR file in memory.
    pub fn encode_exr(&self) -> Vec<u8> {
        let channel = AnyChannel::new("Y", FlatSamples::F32(self.values.clone()));
        let layer = Layer::new(
            (self.width as usize, self.height as usize),
            LayerAttributes::named("accessibility"),
            Encoding::SMALL_LOSSLESS,
            AnyChannels::sort(SmallVec::from_vec(vec![channel])),
        );
        let mut out = Vec::new();
        // Writing into memory can fail only on invalid parameters, which Texture rules out.
        if let Err(e) = Image::from_layer(layer)
            .write()
            .to_buffered(Cursor::new(&mut out))
        {
            debug_assert!(false, "EXR encoding failed: {e}");
        }
        out
    }

    /// Reads an OpenEXR image as a texture: channel `Y` of its first layer (or, without one,
    /// its first channel), as f32. Every texel is marked [`super::Texel::Inside`]. Images
    /// larger than [`Texture::MAX_SIDE`] are refused.
    pub fn decode_exr(bytes: &[u8]) -> std::result::Result<Texture, String> {
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_buffered(Cursor::new(bytes))
            .map_err(|e| e.to_string())?;
        let layer = &image.layer_data;
        let (w, h) = (layer.size.width(), layer.size.height());
        if !(1..=Self::MAX_SIDE as usize).contains(&w)
            || !(1..=Self::MAX_SIDE as usize).contains(&h)
        {
            return Err(format!(
                "the image is {w} × {h}; at most {} a side is read",
                Self::MAX_SIDE
            ));
        }
        let channels = &layer.channel_data.list;
        let channel = channels
            .iter()
            .find(|c| c.name.eq("Y"))
            .or(channels.first())
            .ok_or("the image has no channels")?;
        let values: Vec<f32> = channel.sample_data.values_as_f32().collect();
        Texture::from_values(w as u32, h as u32, values)
            .ok_or_else(|| "inconsistent image size".into())
    }
}
