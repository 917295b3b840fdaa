//! Which glTF extensions a rebuilt file keeps (glTF 2.0 §3.12, and the Khronos extension
//! registry for the ones named here).
//!
//! The preserving writer renumbers accessors, buffer views, buffers and meshes (one mesh copy
//! per node), and keeps the indices of nodes, materials, textures, samplers, images, skins,
//! animations, cameras and scenes. An extension object is kept as it is when nothing in it can
//! point into what is renumbered:
//!
//! - the known ones whose data are only values or indices that are kept:
//!   [`KNOWN_KEPT`] (lights, material variants, XMP metadata, image formats reached through a
//!   texture's extension, every `KHR_materials_*`);
//! - any other (unknown) extension none of whose objects has a key that names a renumbered
//!   kind (`accessor`, `bufferView`, `buffer`, `mesh`, `attributes`, `indices`, and their
//!   plurals): its meaning cannot depend on them.
//!
//! Every other extension object (e.g. `EXT_mesh_gpu_instancing`'s accessors) is left out, and
//! the writer's notes name it. A file that *requires* an extension is rebuilt only when each
//! required one is kept or is one whose data the writer copies ([`KEPT_REQUIRED`]).

use serde_json::{Map, Value};
use std::collections::BTreeSet;

/// Extensions kept wherever they appear (see the module docs).
const KNOWN_KEPT: [&str; 7] = [
    "KHR_lights_punctual",
    "KHR_materials_variants",
    "KHR_xmp_json_ld",
    "KHR_texture_basisu",
    "EXT_texture_webp",
    "EXT_texture_avif",
    "KHR_texture_transform",
];

/// Extensions a rebuilt file may require: those whose data are copied as they are
/// (quantized accessors, transformed texture references) and the kept ones a file may need
/// to be read at all (KTX2, WebP and AVIF images; material models).
pub(super) const KEPT_REQUIRED: [&str; 6] = [
    "KHR_mesh_quantization",
    "KHR_texture_transform",
    "KHR_texture_basisu",
    "EXT_texture_webp",
    "EXT_texture_avif",
    "KHR_lights_punctual",
];

/// Keys whose values index what the rebuilt file renumbers.
const RENUMBERED: [&str; 10] = [
    "accessor",
    "accessors",
    "bufferView",
    "bufferViews",
    "buffer",
    "buffers",
    "mesh",
    "meshes",
    "attributes",
    "indices",
];

/// Whether a file requiring extension `name` can be rebuilt.
pub(super) fn may_require(name: &str) -> bool {
    KEPT_REQUIRED.contains(&name) || name.starts_with("KHR_materials_")
}

/// Whether extension `name` with the object `value` is kept.
fn is_kept(name: &str, value: &Value) -> bool {
    KNOWN_KEPT.contains(&name) || name.starts_with("KHR_materials_") || !names_renumbered(value)
}

/// Whether some object inside `v` has a key of [`RENUMBERED`].
fn names_renumbered(v: &Value) -> bool {
    match v {
        Value::Object(map) => map
            .iter()
            .any(|(k, child)| RENUMBERED.contains(&k.as_str()) || names_renumbered(child)),
        Value::Array(items) => items.iter().any(names_renumbered),
        _ => false,
    }
}

/// The kept part of `item`'s `extensions` (`None` when nothing is kept); the names of the
/// others go into `dropped`.
pub(super) fn kept(item: &Value, dropped: &mut BTreeSet<String>) -> Option<Value> {
    let all = item.get("extensions")?.as_object()?;
    let mut keep = Map::new();
    for (name, value) in all {
        if is_kept(name, value) {
            keep.insert(name.clone(), value.clone());
        } else {
            dropped.insert(name.clone());
        }
    }
    (!keep.is_empty()).then_some(Value::Object(keep))
}

/// Copies the kept part of `from`'s `extensions` into `to` (see [`kept`]).
pub(super) fn copy_kept(from: &Value, to: &mut Map<String, Value>, dropped: &mut BTreeSet<String>) {
    if let Some(e) = kept(from, dropped) {
        to.insert("extensions".into(), e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn extensions_that_point_into_renumbered_data_are_dropped_and_named() {
        let node = json!({"extensions": {
            "KHR_lights_punctual": {"light": 0},
            "EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 4}},
            "VENDOR_tag": {"label": "crate", "nested": [{"weight": 2}]},
            "VENDOR_lod": {"ids": [1, 2], "nested": {"mesh": 3}},
        }});
        let mut dropped = BTreeSet::new();
        let kept = kept(&node, &mut dropped).unwrap();
        let names: Vec<&String> = kept.as_object().unwrap().keys().collect();
        assert_eq!(names, ["KHR_lights_punctual", "VENDOR_tag"]);
        let dropped: Vec<String> = dropped.into_iter().collect();
        assert_eq!(dropped, ["EXT_mesh_gpu_instancing", "VENDOR_lod"]);
        assert_eq!(kept_none(), None);
    }

    fn kept_none() -> Option<Value> {
        kept(&json!({"name": "no extensions"}), &mut BTreeSet::new())
    }

    #[test]
    fn required_image_formats_and_material_models_can_be_kept() {
        for name in [
            "KHR_texture_basisu",
            "EXT_texture_webp",
            "KHR_materials_transmission",
        ] {
            assert!(may_require(name), "{name}");
        }
        for name in ["EXT_mesh_gpu_instancing", "VENDOR_unknown"] {
            assert!(!may_require(name), "{name}");
        }
    }
}
