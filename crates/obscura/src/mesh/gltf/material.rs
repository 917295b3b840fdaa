//! The texture space of a primitive's material: which UV set (`TEXCOORD_n`), which
//! `KHR_texture_transform` and which sampler wrap modes the AO texture will be read with, so
//! that the loader's texture coordinates are where the material's occlusion is sampled and a
//! texture bake wraps as a viewer will.
//!
//! Implements, of the Khronos glTF 2.0 specification: materials' texture references
//! (`textureInfo`, §3.9.2: `index`, `texCoord`), textures and samplers (§3.8: `sampler`,
//! `wrapS`, `wrapT`, default `REPEAT`), and the `KHR_texture_transform` extension of a
//! texture reference (`offset`, `rotation`, `scale`, and its `texCoord` override).
//!
//! The reference that decides is the material's `occlusionTexture` when it has one (the slot
//! the bake fills, in the UV set the asset gave it: often a clean `TEXCOORD_1` beside a tiled
//! `TEXCOORD_0`), else the first of `baseColorTexture`, `metallicRoughnessTexture`,
//! `normalTexture`, `emissiveTexture`: they normally share one layout, and the AO joins it.

use super::document::index;
use crate::mesh::wrap::{UvTransform, Wrap};
use serde_json::Value;

/// Where a material's AO texture is sampled.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TextureSpace {
    /// The UV set: `TEXCOORD_<tex_coord>`.
    pub tex_coord: usize,
    /// Applied to that UV set (identity without `KHR_texture_transform`).
    pub transform: UvTransform,
    /// The sampler's wrap modes (S, T).
    pub wrap: [Wrap; 2],
    /// The texture reference it came from (`"baseColorTexture"`, …).
    pub reference: &'static str,
    /// That reference's texture index.
    pub texture: usize,
}

/// The references in the order they decide (see the module docs).
pub(crate) const REFERENCES: [(&str, &str); 5] = [
    ("/occlusionTexture", "occlusionTexture"),
    ("/pbrMetallicRoughness/baseColorTexture", "baseColorTexture"),
    (
        "/pbrMetallicRoughness/metallicRoughnessTexture",
        "metallicRoughnessTexture",
    ),
    ("/normalTexture", "normalTexture"),
    ("/emissiveTexture", "emissiveTexture"),
];

/// The UV set a texture reference reads: its `KHR_texture_transform`'s `texCoord` override,
/// else its own `texCoord`, else 0.
pub fn reference_tex_coord(info: &Value) -> usize {
    info.pointer("/extensions/KHR_texture_transform")
        .and_then(|t| index(t, "texCoord"))
        .or_else(|| index(info, "texCoord"))
        .unwrap_or(0)
}

/// The `KHR_texture_transform` of a texture reference (the identity without one; missing
/// fields take the extension's defaults).
pub fn reference_transform(info: &Value) -> UvTransform {
    let Some(t) = info.pointer("/extensions/KHR_texture_transform") else {
        return UvTransform::default();
    };
    let pair = |v: Option<&Value>, default: f64| -> [f64; 2] {
        let get = |k: usize| v.and_then(|v| v.get(k)).and_then(Value::as_f64);
        [get(0).unwrap_or(default), get(1).unwrap_or(default)]
    };
    UvTransform {
        offset: pair(t.get("offset"), 0.0),
        rotation: t.get("rotation").and_then(Value::as_f64).unwrap_or(0.0),
        scale: pair(t.get("scale"), 1.0),
    }
}

/// The texture space of `material` in the document `doc` (the generic JSON), or `None` when
/// it has no texture (or does not exist).
pub fn texture_space(doc: &Value, material: usize) -> Option<TextureSpace> {
    let material = doc.get("materials")?.get(material)?;
    REFERENCES.iter().find_map(|&(pointer, name)| {
        let info = material.pointer(pointer)?;
        let texture = index(info, "index")?;
        let tex_coord = reference_tex_coord(info);
        let transform = reference_transform(info);
        let sampler = doc
            .get("textures")
            .and_then(|t| t.get(texture))
            .and_then(|t| index(t, "sampler"))
            .and_then(|s| doc.get("samplers")?.get(s));
        let wrap_of = |key: &str| {
            sampler
                .and_then(|s| s.get(key))
                .and_then(Value::as_u64)
                .and_then(Wrap::from_gltf)
                .unwrap_or(Wrap::Repeat)
        };
        Some(TextureSpace {
            tex_coord,
            transform,
            wrap: [wrap_of("wrapS"), wrap_of("wrapT")],
            reference: name,
            texture,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn base_color_decides_with_its_transform_and_sampler() {
        let doc = json!({
            "materials": [{"pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
                    "offset": [0.5, 0.0], "scale": [2.0, 2.0], "rotation": 0.5}}},
                "metallicRoughnessTexture": {"index": 1}
            }}],
            "textures": [{"sampler": 0, "source": 0}, {"source": 0}],
            "samplers": [{"wrapS": 33648, "wrapT": 33071}]
        });
        let s = texture_space(&doc, 0).unwrap();
        assert_eq!(s.reference, "baseColorTexture");
        assert_eq!(s.wrap, [Wrap::MirroredRepeat, Wrap::ClampToEdge]);
        assert_eq!(s.transform.offset, [0.5, 0.0]);
        assert_eq!(s.transform.scale, [2.0, 2.0]);
        assert_eq!(s.transform.rotation, 0.5);
    }

    #[test]
    fn the_first_reference_gives_its_uv_set_and_repeat_is_the_default() {
        let doc = json!({
            "materials": [{
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}},
                "normalTexture": {"index": 1}
            }, {}],
            "textures": [{"source": 0}, {"source": 0}]
        });
        let s = texture_space(&doc, 0).unwrap();
        assert_eq!((s.reference, s.tex_coord), ("baseColorTexture", 1));
        assert_eq!(s.wrap, [Wrap::Repeat; 2]);
        assert!(s.transform.is_identity());
        assert_eq!(texture_space(&doc, 1), None);
        assert_eq!(texture_space(&doc, 7), None);
    }

    #[test]
    fn an_occlusion_texture_decides_with_its_own_uv_set_and_sampler() {
        // A tiled base colour on TEXCOORD_0 and the occlusion slot on a clean TEXCOORD_1
        // (the transform's texCoord overrides the reference's).
        let doc = json!({
            "materials": [{
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                "occlusionTexture": {"index": 1, "texCoord": 0, "extensions": {
                    "KHR_texture_transform": {"texCoord": 1, "scale": [0.5, 0.5]}}}
            }],
            "textures": [{"sampler": 0, "source": 0}, {"sampler": 1, "source": 0}],
            "samplers": [{}, {"wrapS": 33071, "wrapT": 33071}]
        });
        let s = texture_space(&doc, 0).unwrap();
        assert_eq!((s.reference, s.tex_coord), ("occlusionTexture", 1));
        assert_eq!(s.wrap, [Wrap::ClampToEdge; 2]);
        assert_eq!(s.transform.scale, [0.5, 0.5]);
    }
}
