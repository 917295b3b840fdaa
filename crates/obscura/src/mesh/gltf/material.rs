//! The texture space of a primitive's material: which `KHR_texture_transform` and which
//! sampler wrap modes its textures on `TEXCOORD_0` use, so that the loader's texture
//! coordinates are where the material's textures are sampled and a texture bake wraps as a
//! viewer will.
//!
//! Implements, of the Khronos glTF 2.0 specification: materials' texture references
//! (`textureInfo`, §3.9.2: `index`, `texCoord`), textures and samplers (§3.8: `sampler`,
//! `wrapS`, `wrapT`, default `REPEAT`), and the `KHR_texture_transform` extension of a
//! texture reference (`offset`, `rotation`, `scale`, and its `texCoord` override).
//!
//! The reference that decides is the first of `baseColorTexture`, `metallicRoughnessTexture`,
//! `normalTexture`, `occlusionTexture`, `emissiveTexture` that reads `TEXCOORD_0`: they
//! normally share one layout, and the AO the baker adds joins it.

use super::document::index;
use crate::mesh::wrap::{UvTransform, Wrap};
use serde_json::Value;

/// Where a material's textures on `TEXCOORD_0` are sampled.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TextureSpace {
    /// Applied to `TEXCOORD_0` (identity without `KHR_texture_transform`).
    pub transform: UvTransform,
    /// The sampler's wrap modes (S, T).
    pub wrap: [Wrap; 2],
    /// The texture reference it came from (`"baseColorTexture"`, …).
    pub reference: &'static str,
    /// That reference's texture index.
    pub texture: usize,
}

const REFERENCES: [(&str, &str); 5] = [
    ("/pbrMetallicRoughness/baseColorTexture", "baseColorTexture"),
    (
        "/pbrMetallicRoughness/metallicRoughnessTexture",
        "metallicRoughnessTexture",
    ),
    ("/normalTexture", "normalTexture"),
    ("/occlusionTexture", "occlusionTexture"),
    ("/emissiveTexture", "emissiveTexture"),
];

/// The texture space of `material` in the document `doc` (the generic JSON), or `None` when
/// it has no texture on `TEXCOORD_0` (or does not exist).
pub fn texture_space(doc: &Value, material: usize) -> Option<TextureSpace> {
    let material = doc.get("materials")?.get(material)?;
    REFERENCES.iter().find_map(|&(pointer, name)| {
        let info = material.pointer(pointer)?;
        let texture = index(info, "index")?;
        let transform = info.pointer("/extensions/KHR_texture_transform");
        let tex_coord = transform
            .and_then(|t| index(t, "texCoord"))
            .or_else(|| index(info, "texCoord"))
            .unwrap_or(0);
        if tex_coord != 0 {
            return None;
        }
        let pair = |v: Option<&Value>, default: f64| -> [f64; 2] {
            let get = |k: usize| v.and_then(|v| v.get(k)).and_then(Value::as_f64);
            [get(0).unwrap_or(default), get(1).unwrap_or(default)]
        };
        let transform = transform.map_or_else(UvTransform::default, |t| UvTransform {
            offset: pair(t.get("offset"), 0.0),
            rotation: t.get("rotation").and_then(Value::as_f64).unwrap_or(0.0),
            scale: pair(t.get("scale"), 1.0),
        });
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
    fn references_on_other_texcoords_are_skipped_and_repeat_is_the_default() {
        let doc = json!({
            "materials": [{
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}},
                "normalTexture": {"index": 1}
            }, {}],
            "textures": [{"source": 0}, {"source": 0}]
        });
        let s = texture_space(&doc, 0).unwrap();
        assert_eq!(s.reference, "normalTexture");
        assert_eq!(s.wrap, [Wrap::Repeat; 2]);
        assert!(s.transform.is_identity());
        assert_eq!(texture_space(&doc, 1), None);
        assert_eq!(texture_space(&doc, 7), None);
    }
}
