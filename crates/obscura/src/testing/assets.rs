//! The checks of a texture bake on a glTF asset (the CLI's `real_assets` test on the committed
//! corpus, `obscura-eval real-assets` on any folder of assets): the output keeps the input's
//! scene, its materials but for `occlusionTexture`, gives every primitive that had UVs an
//! occlusion texture, and each AO map, read as a viewer reads it, agrees with the output's own
//! per-vertex `_AO`.
//!
//! - [`check_counts`]: the output has the input's nodes, skins (same joints), animations (same
//!   channel count), cameras and, node by node, the same primitives with the same number of
//!   morph targets; at least as many materials (a laid-out primitive may take a copy of a
//!   shared one), images, textures and samplers (the AO maps are added); its
//!   `extensionsRequired` holds every one of the input's except the compression extensions
//!   obscura decodes ([`DECODED`]: the output is uncompressed);
//! - [`check_materials`]: every input material equals its output's except for
//!   `occlusionTexture`;
//! - [`check_occlusion`]: every triangle primitive that had texture coordinates in the input
//!   has a material with an `occlusionTexture`;
//! - [`check_ao_map`]: that map, read with its `texCoord`, `KHR_texture_transform` and
//!   sampler wrap modes, sampled bilinearly at each vertex a triangle uses, is within
//!   [`TOLERANCE`] of the vertex's `_AO` on average, material by material.

use crate::texture::Texture;
use serde_json::Value;
use std::collections::hash_map::{Entry, HashMap};

/// Compression extensions the loader decodes; the output is uncompressed without them.
pub const DECODED: [&str; 3] = [
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

/// The largest mean |map − `_AO`| of a material.
pub const TOLERANCE: f64 = 0.05;

pub fn len(doc: &Value, key: &str) -> usize {
    doc.get(key).and_then(Value::as_array).map_or(0, Vec::len)
}

pub fn index(v: &Value) -> Option<usize> {
    v.as_u64().map(|i| i as usize)
}

/// The bytes of buffer view `v` of a GLB (its one buffer).
pub fn view<'a>(doc: &Value, bin: &'a [u8], v: usize) -> Result<&'a [u8], String> {
    let view = &doc["bufferViews"][v];
    if view.get("extensions").is_some() || index(&view["buffer"]) != Some(0) {
        return Err(format!(
            "bufferView {v} is not plain data of the GLB's buffer"
        ));
    }
    let o = index(&view["byteOffset"]).unwrap_or(0);
    let l = index(&view["byteLength"]).ok_or(format!("bufferView {v} has no byteLength"))?;
    bin.get(o..o + l)
        .ok_or(format!("bufferView {v} lies outside the buffer"))
}

/// Accessor `a`'s elements as floats (normalized integers scaled as glTF says, others as
/// their values); sparse accessors and accessors without a buffer view are refused.
pub fn read_accessor(doc: &Value, bin: &[u8], a: usize) -> Result<Vec<Vec<f64>>, String> {
    let acc = &doc["accessors"][a];
    if acc.get("sparse").is_some() {
        return Err(format!("accessor {a} is sparse"));
    }
    let v = index(&acc["bufferView"]).ok_or(format!("accessor {a} has no bufferView"))?;
    let data = view(doc, bin, v)?;
    let n = match acc["type"].as_str() {
        Some("SCALAR") => 1,
        Some("VEC2") => 2,
        Some("VEC3") => 3,
        Some("VEC4") => 4,
        t => return Err(format!("accessor {a} has type {t:?}")),
    };
    let component = acc["componentType"].as_u64().unwrap_or(0);
    let size = match component {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        5125 | 5126 => 4,
        c => return Err(format!("accessor {a} has componentType {c}")),
    };
    let normalized = acc["normalized"].as_bool().unwrap_or(false);
    let stride = index(&doc["bufferViews"][v]["byteStride"]).unwrap_or(n * size);
    let offset = index(&acc["byteOffset"]).unwrap_or(0);
    let count = index(&acc["count"]).ok_or(format!("accessor {a} has no count"))?;
    let mut out = Vec::with_capacity(count);
    for i in 0..count {
        let mut element = Vec::with_capacity(n);
        for c in 0..n {
            let at = offset + i * stride + c * size;
            let b = data
                .get(at..at + size)
                .ok_or(format!("accessor {a} reads past its bufferView"))?;
            let x = match component {
                5120 => {
                    let x = b[0] as i8 as f64;
                    if normalized {
                        (x / 127.0).max(-1.0)
                    } else {
                        x
                    }
                }
                5121 => b[0] as f64 / if normalized { 255.0 } else { 1.0 },
                5122 => {
                    let x = i16::from_le_bytes([b[0], b[1]]) as f64;
                    if normalized {
                        (x / 32767.0).max(-1.0)
                    } else {
                        x
                    }
                }
                5123 => {
                    u16::from_le_bytes([b[0], b[1]]) as f64 / if normalized { 65535.0 } else { 1.0 }
                }
                5125 => u32::from_le_bytes(b.try_into().unwrap()) as f64,
                _ => f32::from_le_bytes(b.try_into().unwrap()) as f64,
            };
            element.push(x);
        }
        out.push(element);
    }
    Ok(out)
}

/// The vertices a triangle primitive's triangles use (every vertex when it has no indices).
pub fn used_vertices(
    doc: &Value,
    bin: &[u8],
    primitive: &Value,
    count: usize,
) -> Result<Vec<usize>, String> {
    let Some(i) = index(&primitive["indices"]) else {
        return Ok((0..count).collect());
    };
    let mut used: Vec<usize> = read_accessor(doc, bin, i)?
        .into_iter()
        .map(|e| e[0] as usize)
        .collect();
    used.sort_unstable();
    used.dedup();
    Ok(used)
}

/// `t` wrapped into [0, 1] as a glTF sampler's wrap mode does.
pub fn wrap(t: f64, mode: u64) -> f64 {
    match mode {
        33071 => t.clamp(0.0, 1.0),
        33648 => {
            let p = t.rem_euclid(2.0);
            if p > 1.0 {
                2.0 - p
            } else {
                p
            }
        }
        _ => t.rem_euclid(1.0),
    }
}

/// `uv` through a texture reference's `KHR_texture_transform` (offset · rotation · scale).
pub fn transformed(uv: [f64; 2], reference: &Value) -> [f64; 2] {
    let t = &reference["extensions"]["KHR_texture_transform"];
    if t.is_null() {
        return uv;
    }
    let pair = |key: &str, default: f64| {
        let v = &t[key];
        [
            v[0].as_f64().unwrap_or(default),
            v[1].as_f64().unwrap_or(default),
        ]
    };
    let (o, s) = (pair("offset", 0.0), pair("scale", 1.0));
    let r = t["rotation"].as_f64().unwrap_or(0.0);
    let (sin, cos) = r.sin_cos();
    let (u, v) = (uv[0] * s[0], uv[1] * s[1]);
    [cos * u + sin * v + o[0], -sin * u + cos * v + o[1]]
}

/// Checks the counts of the scene (see the module docs).
pub fn check_counts(input: &Value, output: &Value) -> Result<(), String> {
    for key in ["nodes", "skins", "animations", "cameras"] {
        let (i, o) = (len(input, key), len(output, key));
        if i != o {
            return Err(format!("{i} {key} in the input, {o} in the output"));
        }
    }
    for key in ["materials", "images", "textures", "samplers"] {
        let (i, o) = (len(input, key), len(output, key));
        if o < i {
            return Err(format!("{i} {key} in the input, only {o} in the output"));
        }
    }
    for (k, skin) in input["skins"].as_array().into_iter().flatten().enumerate() {
        if skin["joints"] != output["skins"][k]["joints"] {
            return Err(format!("skin {k}'s joints differ"));
        }
    }
    for (k, animation) in input["animations"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        let (i, o) = (
            len(animation, "channels"),
            len(&output["animations"][k], "channels"),
        );
        if i != o {
            return Err(format!(
                "animation {k}: {i} channels in the input, {o} in the output"
            ));
        }
    }
    if input.get("cameras") != output.get("cameras") {
        return Err("the cameras differ".into());
    }
    for (n, node) in input["nodes"].as_array().into_iter().flatten().enumerate() {
        let out_node = &output["nodes"][n];
        for key in ["skin", "camera", "children"] {
            if node.get(key) != out_node.get(key) {
                return Err(format!("node {n}'s {key} differs"));
            }
        }
        let Some(m) = index(&node["mesh"]) else {
            continue;
        };
        let Some(om) = index(&out_node["mesh"]) else {
            return Err(format!("node {n} lost its mesh"));
        };
        let (ip, op) = (
            &input["meshes"][m]["primitives"],
            &output["meshes"][om]["primitives"],
        );
        if len(&input["meshes"][m], "primitives") != len(&output["meshes"][om], "primitives") {
            return Err(format!("node {n}'s mesh has another number of primitives"));
        }
        for (p, primitive) in ip.as_array().into_iter().flatten().enumerate() {
            let (i, o) = (len(primitive, "targets"), len(&op[p], "targets"));
            if i != o {
                return Err(format!(
                    "node {n}'s mesh, primitive {p}: {i} morph targets in the input, {o} in the output"
                ));
            }
        }
    }
    let required = |doc: &Value| -> Vec<String> {
        doc["extensionsRequired"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|e| e.as_str().map(String::from))
            .collect()
    };
    let out_required = required(output);
    for e in required(input) {
        if !DECODED.contains(&e.as_str()) && !out_required.contains(&e) {
            return Err(format!("{e} is no longer in extensionsRequired"));
        }
    }
    for e in &out_required {
        if DECODED.contains(&e.as_str()) {
            return Err(format!("the output still requires {e}"));
        }
    }
    Ok(())
}

/// Every material equals the input's but for `occlusionTexture`.
pub fn check_materials(input: &Value, output: &Value) -> Result<(), String> {
    for (m, material) in input["materials"]
        .as_array()
        .into_iter()
        .flatten()
        .enumerate()
    {
        let strip = |v: &Value| {
            let mut v = v.clone();
            if let Some(o) = v.as_object_mut() {
                o.remove("occlusionTexture");
            }
            v
        };
        if strip(material) != strip(&output["materials"][m]) {
            return Err(format!(
                "material {m} changed: {} became {}",
                material, output["materials"][m]
            ));
        }
    }
    Ok(())
}

/// Whether a triangle primitive (mode 4, the default).
pub fn triangles(primitive: &Value) -> bool {
    primitive["mode"].as_u64().unwrap_or(4) == 4
}

pub fn has_uvs(primitive: &Value) -> bool {
    primitive["attributes"]
        .as_object()
        .is_some_and(|a| a.keys().any(|k| k.starts_with("TEXCOORD_")))
}

/// Every primitive that had UVs in the input has an occlusion texture in the output.
pub fn check_occlusion(input: &Value, output: &Value) -> Result<(), String> {
    for (n, node) in input["nodes"].as_array().into_iter().flatten().enumerate() {
        let (Some(m), Some(om)) = (index(&node["mesh"]), index(&output["nodes"][n]["mesh"])) else {
            continue;
        };
        for (p, primitive) in input["meshes"][m]["primitives"]
            .as_array()
            .into_iter()
            .flatten()
            .enumerate()
        {
            if !triangles(primitive) || !has_uvs(primitive) {
                continue;
            }
            let material = index(&output["meshes"][om]["primitives"][p]["material"]);
            let Some(material) = material else {
                return Err(format!("node {n}, primitive {p} has UVs and no material"));
            };
            if output["materials"][material]["occlusionTexture"].is_null() {
                return Err(format!(
                    "material {material} (node {n}, primitive {p}) has no occlusionTexture"
                ));
            }
        }
    }
    Ok(())
}

/// The output's AO maps against its `_AO`, material by material; returns each material's mean
/// |difference| on success too (for the message of a known failure).
pub fn check_ao_map(output: &Value, bin: &[u8]) -> Result<Vec<(usize, f64)>, String> {
    let mut maps: HashMap<usize, Texture> = HashMap::new();
    // material → (sum of |difference|, vertices)
    let mut sums: HashMap<usize, (f64, usize)> = HashMap::new();
    for mesh in output["meshes"].as_array().into_iter().flatten() {
        for primitive in mesh["primitives"].as_array().into_iter().flatten() {
            let Some(material) = index(&primitive["material"]) else {
                continue;
            };
            let reference = &output["materials"][material]["occlusionTexture"];
            if !triangles(primitive) || reference.is_null() {
                continue;
            }
            let texture = &output["textures"][index(&reference["index"]).ok_or("no index")?];
            let wrap_modes = match index(&texture["sampler"]) {
                Some(s) => [
                    output["samplers"][s]["wrapS"].as_u64().unwrap_or(10497),
                    output["samplers"][s]["wrapT"].as_u64().unwrap_or(10497),
                ],
                None => [10497, 10497],
            };
            let source = index(&texture["source"]).ok_or("the AO texture has no PNG source")?;
            if let Entry::Vacant(slot) = maps.entry(source) {
                let v = index(&output["images"][source]["bufferView"])
                    .ok_or("the AO image is not in the GLB")?;
                let map = Texture::decode_png(view(output, bin, v)?)
                    .map_err(|e| format!("image {source}: {e}"))?;
                slot.insert(map);
            }
            let map = &maps[&source];
            let set = reference["texCoord"].as_u64().unwrap_or(0);
            let attributes = &primitive["attributes"];
            let uv = index(&attributes[format!("TEXCOORD_{set}")]).ok_or(format!(
                "material {material}'s AO is on TEXCOORD_{set}, which a primitive lacks"
            ))?;
            let ao = index(&attributes["_AO"]).ok_or("a triangle primitive without _AO")?;
            let (uv, ao) = (
                read_accessor(output, bin, uv)?,
                read_accessor(output, bin, ao)?,
            );
            let entry = sums.entry(material).or_insert((0.0, 0));
            for v in used_vertices(output, bin, primitive, ao.len())? {
                let t = transformed([uv[v][0], uv[v][1]], reference);
                let t = [wrap(t[0], wrap_modes[0]), wrap(t[1], wrap_modes[1])];
                let sampled = map.sample_bilinear([t[0] as f32, t[1] as f32]) as f64;
                if sampled.is_finite() && ao[v][0].is_finite() {
                    entry.0 += (sampled - ao[v][0]).abs();
                    entry.1 += 1;
                }
            }
        }
    }
    let mut means: Vec<(usize, f64)> = sums
        .into_iter()
        .map(|(m, (sum, n))| (m, sum / n.max(1) as f64))
        .collect();
    means.sort_by_key(|m| m.0);
    let bad: Vec<String> = means
        .iter()
        .filter(|(_, d)| *d > TOLERANCE)
        .map(|(m, d)| format!("material {m}: mean |map - _AO| {d:.3}"))
        .collect();
    if bad.is_empty() {
        Ok(means)
    } else {
        Err(bad.join("; "))
    }
}
