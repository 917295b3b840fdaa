//! The strict check of the glTF files we write: every rule of the specification that applies to
//! what obscura writes, stricter where we always do more (4-byte aligned views), so that tests
//! and the preserving writer can prove an output valid.
//!
//! Implements checks of the Khronos glTF 2.0 specification: the GLB container (§4.4), the
//! document's indices (§3), buffers, buffer views and accessors (§3.6, alignment §3.6.2.4),
//! mesh primitives and their attribute semantics (§3.7.2.1), materials (§3.9), and textures,
//! images and samplers (§3.8). The bytes are read with [`crate::mesh::gltf`]'s container walk,
//! base64 decoding and accessor ranges; the rules are this file's.

use super::{component_size, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, PNG_SIGNATURE};
use crate::mesh::gltf::accessors::{self, component_count, LayoutError};
use crate::mesh::gltf::buffers::{decode_base64_canonical, split_data_uri};
use crate::mesh::gltf::document::{array, index};
use crate::mesh::gltf::glb::{self, ChunkError, CHUNK_BIN, CHUNK_JSON};
use serde_json::Value;
use std::collections::HashMap;

use super::elements::UNIT_TOLERANCE;

/// A parsed file: its JSON, and the bytes of each buffer (`None` where they cannot be had).
pub(super) struct Parsed {
    pub(super) doc: Value,
    pub(super) buffers: Vec<Option<Vec<u8>>>,
}

/// Parses a `.glb` (by its magic) or `.gltf`; `errors` collects what breaks the GLB layout
/// rules. Fails only when no JSON can be had.
pub(super) fn parse(bytes: &[u8], errors: &mut Vec<String>) -> Result<Parsed, String> {
    let (json, bin) = if bytes.starts_with(glb::MAGIC) {
        split_glb(bytes, errors)?
    } else {
        (bytes, None)
    };
    let doc: Value = serde_json::from_slice(json).map_err(|e| format!("invalid JSON: {e}"))?;
    let mut buffers = Vec::new();
    for (i, buffer) in array(&doc, "buffers").iter().enumerate() {
        let length = buffer.get("byteLength").and_then(Value::as_u64);
        let data = match buffer.get("uri").map(|u| u.as_str()) {
            None if i == 0 && bin.is_some() => bin.map(<[u8]>::to_vec),
            None => {
                errors.push(format!(
                    "buffer {i} has no uri and is not the GLB's BIN chunk"
                ));
                None
            }
            Some(Some(uri)) => match decode_data_uri(uri, "application/octet-stream") {
                Ok(d) => Some(d),
                Err(e) => {
                    errors.push(format!("buffer {i}: {e}"));
                    None
                }
            },
            Some(None) => {
                errors.push(format!("buffer {i}: uri is not a string"));
                None
            }
        };
        let data = data.and_then(|d| {
            let Some(length) = length.filter(|&l| l >= 1) else {
                errors.push(format!("buffer {i}: byteLength must be an integer ≥ 1"));
                return None;
            };
            let from_bin = buffer.get("uri").is_none();
            let fits = if from_bin {
                // The BIN chunk is the buffer padded to 4 bytes (§4.4.3.3).
                d.len() as u64 >= length && d.len() as u64 - length < 4
            } else {
                d.len() as u64 == length
            };
            if !fits {
                errors.push(format!(
                    "buffer {i}: byteLength {length} does not match its {} data bytes",
                    d.len()
                ));
                return None;
            }
            Some(d[..length as usize].to_vec())
        });
        buffers.push(data);
    }
    Ok(Parsed { doc, buffers })
}

/// The JSON and BIN chunks of a GLB, checking the header and chunk lengths strictly.
fn split_glb<'a>(
    bytes: &'a [u8],
    errors: &mut Vec<String>,
) -> Result<(&'a [u8], Option<&'a [u8]>), String> {
    let Some((version, length)) = glb::header(bytes) else {
        return Err("GLB header truncated".into());
    };
    if version != 2 {
        errors.push(format!("GLB version {version}, not 2"));
    }
    if length as usize != bytes.len() {
        errors.push(format!(
            "GLB header length {length} but the file has {} bytes",
            bytes.len()
        ));
    }
    if !bytes.len().is_multiple_of(4) {
        errors.push("GLB length is not a multiple of 4".into());
    }
    let mut json = None;
    let mut bin = None;
    for (chunk, walked) in glb::chunks(bytes).enumerate() {
        let (kind, data) = match walked {
            Ok(c) => (c.kind, c.data),
            Err(ChunkError::HeaderTruncated(at)) => {
                return Err(format!("GLB chunk header at byte {at} truncated"))
            }
            Err(ChunkError::DataTruncated(_)) => {
                return Err(format!("GLB chunk {chunk} runs past the end of the file"))
            }
        };
        let len = data.len();
        if len % 4 != 0 {
            errors.push(format!(
                "GLB chunk {chunk} length {len} is not a multiple of 4"
            ));
        }
        match (chunk, kind) {
            (0, CHUNK_JSON) => {
                let text_end = data.iter().rposition(|&b| b != b' ').map_or(0, |p| p + 1);
                if data.len() - text_end > 3 {
                    errors.push("the JSON chunk has more than 3 bytes of padding".into());
                }
                if data[..text_end].last() != Some(&b'}') {
                    errors.push(
                        "the JSON chunk is not a JSON object padded with spaces (0x20)".into(),
                    );
                }
                json = Some(data);
            }
            (0, _) => return Err("the first GLB chunk is not JSON".into()),
            (1, CHUNK_BIN) => bin = Some(data),
            (_, CHUNK_JSON | CHUNK_BIN) => {
                errors.push(format!("GLB chunk {chunk}: a second JSON or BIN chunk"))
            }
            _ => {} // unknown chunk types are allowed and ignored
        }
    }
    json.map(|j| (j, bin))
        .ok_or_else(|| "GLB has no JSON chunk".into())
}

/// Reads `data:<media type>;base64,<data>` whose media type is `media`, exactly as we write
/// it: lower-case `data:`, no other parameter, canonical base64.
pub(super) fn decode_data_uri(uri: &str, media: &str) -> Result<Vec<u8>, String> {
    if !uri.starts_with("data:") {
        return Err("not a data: URI".into());
    }
    let (header, data) = split_data_uri(uri).ok_or("a data URI without ','")?;
    let expected = format!("{media};base64");
    if header != expected {
        return Err(format!("data URI header {header:?}, expected {expected:?}"));
    }
    decode_base64_canonical(data.as_bytes()).ok_or_else(|| "invalid base64".into())
}

/// An accessor's values (raw components, not normalized).
pub(super) struct AccessorData {
    pub(super) component_type: u64,
    pub(super) kind: String,
    pub(super) count: usize,
    pub(super) components: usize,
    pub(super) values: Vec<f64>,
    pub(super) view: usize,
}

/// Accessor `i`'s values, or the first rule it breaks of those that make them readable
/// (a buffer view, `count` ≥ 1, in range and aligned to its component size).
pub(super) fn read_accessor(p: &Parsed, i: usize) -> Result<AccessorData, String> {
    let a = array(&p.doc, "accessors")
        .get(i)
        .ok_or(format!("accessor {i} does not exist"))?;
    let view_index = index(a, "bufferView")
        .ok_or(format!("accessor {i}: no bufferView (we always write one)"))?;
    if a.get("sparse").is_some() {
        return Err(format!(
            "accessor {i}: sparse accessors are not written by us"
        ));
    }
    let component_type = a.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let size = component_size(component_type).ok_or(format!(
        "accessor {i}: componentType {component_type} is invalid"
    ))?;
    let kind = a
        .get("type")
        .and_then(Value::as_str)
        .unwrap_or("")
        .to_string();
    let components =
        component_count(&kind).ok_or(format!("accessor {i}: type {kind:?} is invalid"))?;
    let count = index(a, "count")
        .filter(|&c| c >= 1)
        .ok_or(format!("accessor {i}: count must be an integer ≥ 1"))?;
    let offset = a
        .get("byteOffset")
        .map_or(Some(0), Value::as_u64)
        .unwrap_or(u64::MAX);
    let view = array(&p.doc, "bufferViews").get(view_index).ok_or(format!(
        "accessor {i}: bufferView {view_index} does not exist"
    ))?;
    let buffer = index(view, "buffer").unwrap_or(usize::MAX);
    let data = p
        .buffers
        .get(buffer)
        .and_then(Option::as_ref)
        .ok_or(format!(
            "bufferView {view_index}: buffer {buffer} is not readable"
        ))?;
    let view_offset = view
        .get("byteOffset")
        .map_or(Some(0), Value::as_u64)
        .unwrap_or(u64::MAX);
    let view_length = view.get("byteLength").and_then(Value::as_u64).unwrap_or(0);
    let view_data = accessors::view_bytes(data, view_offset, view_length)
        .ok_or(format!("bufferView {view_index} runs past its buffer"))?;
    if (view_offset.saturating_add(offset)) % size as u64 != 0 {
        return Err(format!(
            "accessor {i}: its start is not aligned to its component size {size}"
        ));
    }
    let element = size * components;
    let stride = view
        .get("byteStride")
        .and_then(Value::as_u64)
        .unwrap_or(element as u64);
    let elements = accessors::elements(view_data, offset, count as u64, element, Some(stride))
        .map_err(|e| match e {
            LayoutError::StrideTooSmall(_) => format!(
                "accessor {i}: bufferView {view_index} stride {stride} is below the element size \
                 {element}"
            ),
            LayoutError::PastView { .. } => format!(
                "accessor {i}: {count} elements of {element} bytes (stride {stride}, offset \
                 {offset}) run past bufferView {view_index} ({view_length} bytes)"
            ),
        })?;
    // A valid componentType, so one of u32's.
    let values = elements.values(component_type as u32, false);
    Ok(AccessorData {
        component_type,
        kind,
        count,
        components,
        values,
        view: view_index,
    })
}

// ---------------------------------------------------------------------------------------------
// The checker.

/// Checks `bytes` (a `.glb`, or `.gltf` JSON) against the rules of the glTF 2.0 specification
/// that apply to what we write, strictly, and returns every violation found:
///
/// - GLB: magic, version 2, header length = file length, JSON chunk first and padded with
///   spaces, at most one BIN chunk, chunk lengths multiples of 4, buffer 0's `byteLength`
///   equal to the BIN chunk's length less at most 3 bytes of padding;
/// - `asset.version` "2.0"; every index (scene, node, mesh, material, texture, image, sampler,
///   accessor, buffer view, buffer) in range;
/// - buffers: `byteLength` ≥ 1 and equal to the data (`data:` URIs decoded);
/// - buffer views: inside their buffer, `byteOffset` a multiple of 4 (stricter than the
///   specification, as we align every view), `byteStride` in 4..=252 and a multiple of 4,
///   `target` ARRAY_BUFFER or ELEMENT_ARRAY_BUFFER; one view is not used for both;
/// - accessors: valid `componentType`/`type`, `count` ≥ 1, start aligned to the component size,
///   every element inside the view, `normalized` only for 8/16-bit integers, `min`/`max` (when
///   present) with one entry per component and equal to the data, no NaN or infinity;
/// - primitives: mode in 0..=6, `POSITION` `VEC3` float with `min` and `max`, `NORMAL` `VEC3`
///   float of unit length, `TEXCOORD_n` `VEC2` float or normalized 8/16-bit, `COLOR_n`
///   `VEC3`/`VEC4` float in [0, 1] or normalized 8/16-bit, `TANGENT` `VEC4` float (with
///   `KHR_mesh_quantization` used: integer positions and texture coordinates of 8 or 16
///   bits, normalized signed normals and tangents),
///   `JOINTS_n` `VEC4` unsigned 8/16-bit, `WEIGHTS_n` `VEC4` float (summing to 1 over the
///   sets, as the Khronos validator sums them) or normalized 8/16-bit,
///   any other attribute named with a leading `_`; all attribute counts equal; vertex
///   attributes 4-byte aligned; indices unsigned 8/16/32-bit `SCALAR`s below the vertex count
///   and below the type's maximum, a multiple of 3 for triangles;
/// - materials: factors in range, texture references valid and their `TEXCOORD_n` present on
///   the primitives that use them; textures, images (exactly one of `uri`/`bufferView`, a
///   `mimeType` with a view, PNG bytes for image/png, views without target or stride) and
///   samplers (filter and wrap enums).
pub fn validate(bytes: &[u8]) -> Result<(), Vec<String>> {
    let mut errors = Vec::new();
    let p = match parse(bytes, &mut errors) {
        Ok(p) => p,
        Err(e) => {
            errors.push(e);
            return Err(errors);
        }
    };
    Checker {
        p: &p,
        errors: &mut errors,
    }
    .run();
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

struct Checker<'a> {
    p: &'a Parsed,
    errors: &'a mut Vec<String>,
}

/// What a primitive's attributes have shown so far ([`Checker::attribute`]).
#[derive(Default)]
struct Attributes {
    /// The first readable attribute's count: the primitive's vertex count.
    count: Option<usize>,
    /// Float `WEIGHTS_n` values by set, for the sum over the sets.
    weights: Vec<(u32, Vec<f64>)>,
}

/// A primitive's `indices`, with what they are checked against ([`Checker::indices`]).
struct Indices {
    /// The accessor's index.
    accessor: usize,
    /// The primitive's mode (`None` when it is not an integer).
    mode: Option<u64>,
    /// The primitive's vertex count.
    vertices: usize,
}

impl Checker<'_> {
    fn err(&mut self, m: String) {
        self.errors.push(m);
    }

    fn len(&self, key: &str) -> usize {
        array(&self.p.doc, key).len()
    }

    /// An optional index property: `Some(i)` when present and in range of `key`'s array.
    fn reference(&mut self, v: &Value, field: &str, key: &str, here: &str) -> Option<usize> {
        let raw = v.get(field)?;
        match raw.as_u64().and_then(|i| usize::try_from(i).ok()) {
            Some(i) if i < self.len(key) => Some(i),
            _ => {
                self.err(format!("{here}: {field} {raw} is not an index of {key}"));
                None
            }
        }
    }

    fn run(&mut self) {
        let doc = &self.p.doc;
        if doc.pointer("/asset/version").and_then(Value::as_str) != Some("2.0") {
            self.err("asset.version must be \"2.0\"".into());
        }
        if array(doc, "buffers").is_empty() {
            self.err("no buffers (we always write one)".into());
        }
        self.buffer_views();
        if doc.get("scene").is_some() {
            self.reference(doc, "scene", "scenes", "the document");
        }
        for (s, scene) in array(doc, "scenes").iter().enumerate() {
            for n in array(scene, "nodes") {
                if n.as_u64().is_none_or(|n| n as usize >= self.len("nodes")) {
                    self.err(format!("scene {s}: node {n} does not exist"));
                }
            }
        }
        for (n, node) in array(doc, "nodes").iter().enumerate() {
            self.reference(node, "mesh", "meshes", &format!("node {n}"));
            for c in array(node, "children") {
                if c.as_u64().is_none_or(|c| c as usize >= self.len("nodes")) {
                    self.err(format!("node {n}: child {c} does not exist"));
                }
            }
        }
        let mut uses: HashMap<usize, &'static str> = HashMap::new();
        for (m, mesh) in array(doc, "meshes").iter().enumerate() {
            let primitives = array(mesh, "primitives");
            if primitives.is_empty() {
                self.err(format!("mesh {m} has no primitives"));
            }
            for (k, primitive) in primitives.iter().enumerate() {
                self.primitive(&format!("mesh {m} primitive {k}"), primitive, &mut uses);
            }
        }
        self.accessors();
        self.materials();
        self.textures();
    }

    fn buffer_views(&mut self) {
        let doc = &self.p.doc;
        for (v, view) in array(doc, "bufferViews").iter().enumerate() {
            let here = format!("bufferView {v}");
            let Some(b) = self.reference(view, "buffer", "buffers", &here) else {
                if view.get("buffer").is_none() {
                    self.err(format!("{here}: no buffer"));
                }
                continue;
            };
            let length = array(doc, "buffers")[b]
                .get("byteLength")
                .and_then(Value::as_u64)
                .unwrap_or(0);
            let offset = view.get("byteOffset").map_or(Some(0), Value::as_u64);
            let size = view.get("byteLength").and_then(Value::as_u64);
            match (offset, size) {
                (Some(o), Some(s)) if s >= 1 => {
                    if o.checked_add(s).is_none_or(|e| e > length) {
                        self.err(format!(
                            "{here}: offset {o} + length {s} runs past buffer {b} ({length} bytes)"
                        ));
                    }
                    if o % 4 != 0 {
                        self.err(format!("{here}: byteOffset {o} is not a multiple of 4"));
                    }
                }
                _ => self.err(format!(
                    "{here}: byteOffset and byteLength must be integers, byteLength ≥ 1"
                )),
            }
            if let Some(stride) = view.get("byteStride") {
                if stride
                    .as_u64()
                    .is_none_or(|s| !(4..=252).contains(&s) || s % 4 != 0)
                {
                    self.err(format!(
                        "{here}: byteStride {stride} must be a multiple of 4 in 4..=252"
                    ));
                }
            }
            if let Some(t) = view.get("target") {
                if !matches!(t.as_u64(), Some(34962 | 34963)) {
                    self.err(format!("{here}: target {t} is not 34962 or 34963"));
                }
            }
        }
    }

    fn accessors(&mut self) {
        for (i, a) in array(&self.p.doc, "accessors").iter().enumerate() {
            let here = format!("accessor {i}");
            let data = match read_accessor(self.p, i) {
                Ok(d) => d,
                Err(e) => {
                    self.err(e);
                    continue;
                }
            };
            let normalized = a.get("normalized").map_or(Some(false), Value::as_bool);
            match normalized {
                None => self.err(format!("{here}: normalized is not a boolean")),
                Some(true) if matches!(data.component_type, 5125 | 5126) => self.err(format!(
                    "{here}: normalized must not be true for FLOAT or UNSIGNED_INT"
                )),
                _ => {}
            }
            if data.component_type == 5126 && !data.values.iter().all(|v| v.is_finite()) {
                self.err(format!("{here}: NaN or infinite float values"));
            }
            for (key, pick) in [("min", f64::min as fn(f64, f64) -> f64), ("max", f64::max)] {
                let Some(bound) = a.get(key) else { continue };
                let Some(bound) = bound.as_array().filter(|b| b.len() == data.components) else {
                    self.err(format!(
                        "{here}: {key} must have {} numbers",
                        data.components
                    ));
                    continue;
                };
                for (c, b) in bound.iter().enumerate() {
                    let actual = data
                        .values
                        .iter()
                        .skip(c)
                        .step_by(data.components)
                        .copied()
                        .reduce(pick)
                        .unwrap_or(f64::NAN);
                    // Float bounds are compared as the f32 they denote: the JSON holds the
                    // f32's exact value in decimal, which serde_json's fast float parser may
                    // read back one f64 ulp off.
                    let declared = b.as_f64();
                    let equal = if data.component_type == 5126 {
                        declared.map(|d| d as f32) == Some(actual as f32)
                    } else {
                        declared == Some(actual)
                    };
                    if !equal {
                        self.err(format!(
                            "{here}: {key}[{c}] is {b} but the data's is {actual}"
                        ));
                    }
                }
            }
        }
    }

    /// One mesh primitive (`here` names it): its mode and material, each vertex attribute
    /// ([`Self::attribute`]), the skin weights' sums and the indices; `uses` records how
    /// each buffer view is used, across primitives.
    fn primitive(
        &mut self,
        here: &str,
        primitive: &Value,
        uses: &mut HashMap<usize, &'static str>,
    ) {
        let mode = primitive.get("mode").map_or(Some(4), Value::as_u64);
        if mode.is_none_or(|m| m > 6) {
            self.err(format!("{here}: invalid mode"));
        }
        self.reference(primitive, "material", "materials", here);
        let Some(attributes) = primitive.get("attributes").and_then(Value::as_object) else {
            self.err(format!("{here}: no attributes object"));
            return;
        };
        if !attributes.contains_key("POSITION") {
            self.err(format!("{here}: no POSITION (we always write it)"));
        }
        let mut seen = Attributes::default();
        for (name, a) in attributes {
            self.attribute(here, name, a, uses, &mut seen);
        }
        let vertices = seen.count.unwrap_or(0);
        self.weight_sums(here, vertices, seen.weights);
        if let Some(i) = self.reference(primitive, "indices", "accessors", here) {
            let indices = Indices {
                accessor: i,
                mode,
                vertices,
            };
            self.indices(here, &indices, uses);
        }
    }

    /// One vertex attribute `name` of the primitive `here`, whose accessor is `a`: its type
    /// for its semantic ([`Self::attribute_type`]), alignment and view use, and its count
    /// against the attributes before it (in `seen`, which also gathers float weights).
    fn attribute(
        &mut self,
        here: &str,
        name: &str,
        a: &Value,
        uses: &mut HashMap<usize, &'static str>,
        seen: &mut Attributes,
    ) {
        let Some(i) = a.as_u64().map(|i| i as usize) else {
            self.err(format!("{here}: attribute {name} is not an index"));
            return;
        };
        let Ok(data) = read_accessor(self.p, i) else {
            return; // reported with the accessors
        };
        if let Some(set) = name.strip_prefix("WEIGHTS_").and_then(|n| n.parse().ok()) {
            if data.component_type == 5126 && data.kind == "VEC4" {
                seen.weights.push((set, data.values.clone()));
            }
        }
        let a_here = format!("{here}: {name} (accessor {i})");
        let accessor = &array(&self.p.doc, "accessors")[i];
        if !self.attribute_type(&a_here, name, accessor, &data) {
            self.err(format!(
                "{a_here}: type {} of componentType {} is not allowed here",
                data.kind, data.component_type
            ));
        }
        let element = component_size(data.component_type).unwrap_or(1) * data.components;
        self.vertex_alignment(&a_here, accessor, data.view, element);
        self.view_use(uses, data.view, "vertex", ARRAY_BUFFER, &a_here);
        match seen.count {
            None => seen.count = Some(data.count),
            Some(c) if c != data.count => {
                self.err(format!("{a_here}: count {} differs from {c}", data.count))
            }
            _ => {}
        }
    }

    /// Whether attribute `name`'s type and component type are allowed for its semantic
    /// (§3.7.2.1, with `KHR_mesh_quantization`'s integer forms where the file uses it);
    /// reports, on the way, what the semantic demands of the values (`a_here` names it).
    fn attribute_type(
        &mut self,
        a_here: &str,
        name: &str,
        accessor: &Value,
        data: &AccessorData,
    ) -> bool {
        let normalized = accessor.get("normalized").and_then(Value::as_bool) == Some(true);
        let (ct, kind) = (data.component_type, data.kind.as_str());
        let float = ct == 5126;
        let norm_int = normalized && matches!(ct, 5121 | 5123);
        // KHR_mesh_quantization: positions and texture coordinates may be (normalized)
        // integers of 8 or 16 bits, normals and tangents normalized signed ones.
        let quantized = array(&self.p.doc, "extensionsUsed")
            .iter()
            .any(|e| e.as_str() == Some("KHR_mesh_quantization"));
        let small_int = quantized && matches!(ct, 5120..=5123);
        let signed_norm = quantized && normalized && matches!(ct, 5120 | 5122);
        match name {
            "POSITION" => {
                if accessor.get("min").is_none() || accessor.get("max").is_none() {
                    self.err(format!("{a_here}: POSITION needs min and max"));
                }
                kind == "VEC3" && (float || small_int)
            }
            "NORMAL" if signed_norm => kind == "VEC3",
            n if n.starts_with("TEXCOORD_") && small_int => kind == "VEC2",
            "NORMAL" => {
                let unit = data.values.chunks(3).all(|n| {
                    ((n.iter().map(|c| c * c).sum::<f64>()).sqrt() - 1.0).abs() <= UNIT_TOLERANCE
                });
                if kind == "VEC3" && float && !unit {
                    self.err(format!("{a_here}: a normal is not of unit length"));
                }
                kind == "VEC3" && float
            }
            n if n.starts_with("TEXCOORD_") => kind == "VEC2" && (float || norm_int),
            n if n.starts_with("COLOR_") => {
                if float && data.values.iter().any(|v| !(0.0..=1.0).contains(v)) {
                    self.err(format!("{a_here}: colour outside [0, 1]"));
                }
                matches!(kind, "VEC3" | "VEC4") && (float || norm_int)
            }
            "TANGENT" if signed_norm => kind == "VEC4",
            "TANGENT" => kind == "VEC4" && float,
            n if n.starts_with("JOINTS_") => {
                kind == "VEC4" && !normalized && matches!(ct, 5121 | 5123)
            }
            n if n.starts_with("WEIGHTS_") => kind == "VEC4" && (float || norm_int),
            n if n.starts_with('_') => true,
            _ => {
                self.err(format!("{a_here}: unknown attribute semantic"));
                true
            }
        }
    }

    /// The skin weights of each of the primitive's `vertices` (float `WEIGHTS_n` values by
    /// set) sum to 1; the first vertex whose do not is reported.
    fn weight_sums(&mut self, here: &str, vertices: usize, mut weights: Vec<(u32, Vec<f64>)>) {
        weights.sort_by_key(|w| w.0);
        let at = |k: usize| -> Vec<[f32; 4]> {
            weights
                .iter()
                .map(|(_, v)| std::array::from_fn(|c| v.get(4 * k + c).map_or(0.0, |&x| x as f32)))
                .collect()
        };
        if let Some(k) = (0..vertices)
            .take_while(|_| !weights.is_empty())
            .find(|&k| super::elements::weights_normalized(&at(k)) == Some(false))
        {
            self.err(format!("{here}: the weights of vertex {k} do not sum to 1"));
        }
    }

    /// The primitive's indices (of the primitive `here`): unsigned integer scalars below its
    /// vertex count and the restart value, whole triangles, in a view without a stride.
    fn indices(&mut self, here: &str, indices: &Indices, uses: &mut HashMap<usize, &'static str>) {
        let (i, vertices) = (indices.accessor, indices.vertices);
        let Ok(data) = read_accessor(self.p, i) else {
            return;
        };
        let i_here = format!("{here}: indices (accessor {i})");
        let accessor = &array(&self.p.doc, "accessors")[i];
        let max = match data.component_type {
            5121 => 255.0,
            5123 => 65535.0,
            5125 => 4_294_967_295.0,
            _ => {
                self.err(format!("{i_here}: not an unsigned integer type"));
                f64::NAN
            }
        };
        if data.kind != "SCALAR"
            || accessor.get("normalized").and_then(Value::as_bool) == Some(true)
        {
            self.err(format!("{i_here}: must be non-normalized SCALARs"));
        }
        if data
            .values
            .iter()
            .any(|&v| v >= vertices as f64 || v == max)
        {
            self.err(format!(
                "{i_here}: an index is ≥ the vertex count {vertices} or the restart value"
            ));
        }
        if indices.mode == Some(4) && data.count % 3 != 0 {
            self.err(format!("{i_here}: {} is not a multiple of 3", data.count));
        }
        let view = &array(&self.p.doc, "bufferViews")[data.view];
        if view.get("byteStride").is_some() {
            self.err(format!("{i_here}: an index view must not have byteStride"));
        }
        self.view_use(uses, data.view, "index", ELEMENT_ARRAY_BUFFER, &i_here);
    }

    /// §3.6.2.4: vertex attribute elements start on 4-byte boundaries.
    fn vertex_alignment(&mut self, here: &str, accessor: &Value, view: usize, element: usize) {
        let v = &array(&self.p.doc, "bufferViews")[view];
        let offset = accessor
            .get("byteOffset")
            .and_then(Value::as_u64)
            .unwrap_or(0);
        let stride = v
            .get("byteStride")
            .and_then(Value::as_u64)
            .unwrap_or(element as u64);
        if !offset.is_multiple_of(4) || !stride.is_multiple_of(4) {
            self.err(format!(
                "{here}: vertex attribute not 4-byte aligned (offset {offset}, stride {stride})"
            ));
        }
    }

    fn view_use(
        &mut self,
        uses: &mut HashMap<usize, &'static str>,
        view: usize,
        what: &'static str,
        target: u32,
        here: &str,
    ) {
        if let Some(&other) = uses.get(&view) {
            if other != what {
                self.err(format!(
                    "{here}: bufferView {view} is used for {other} and {what} data"
                ));
            }
        }
        uses.insert(view, what);
        let t = array(&self.p.doc, "bufferViews")[view].get("target");
        if t.is_some_and(|t| t.as_u64() != Some(u64::from(target))) {
            self.err(format!("{here}: bufferView {view} has the wrong target"));
        }
    }

    fn materials(&mut self) {
        let doc = &self.p.doc;
        for (m, material) in array(doc, "materials").iter().enumerate() {
            let here = format!("material {m}");
            let unit = |v: Option<&Value>| {
                v.is_none_or(|v| v.as_f64().is_some_and(|x| (0.0..=1.0).contains(&x)))
            };
            let pbr = material.get("pbrMetallicRoughness");
            let base = pbr.and_then(|p| p.get("baseColorFactor"));
            if base.is_some_and(|b| {
                b.as_array()
                    .is_none_or(|a| a.len() != 4 || !a.iter().all(|x| unit(Some(x))))
            }) {
                self.err(format!(
                    "{here}: baseColorFactor must be 4 numbers in [0, 1]"
                ));
            }
            for key in ["metallicFactor", "roughnessFactor"] {
                if !unit(pbr.and_then(|p| p.get(key))) {
                    self.err(format!("{here}: {key} must be in [0, 1]"));
                }
            }
            let textures = [
                material.get("occlusionTexture"),
                material.get("normalTexture"),
                material.get("emissiveTexture"),
                pbr.and_then(|p| p.get("baseColorTexture")),
                pbr.and_then(|p| p.get("metallicRoughnessTexture")),
            ];
            if let Some(o) = material.get("occlusionTexture") {
                if !unit(o.get("strength")) {
                    self.err(format!(
                        "{here}: occlusionTexture.strength must be in [0, 1]"
                    ));
                }
            }
            for t in textures.into_iter().flatten() {
                if t.get("index").is_none() {
                    self.err(format!("{here}: a texture reference without index"));
                }
                self.reference(t, "index", "textures", &here);
                let set = t.get("texCoord").map_or(Some(0), Value::as_u64);
                let Some(set) = set else {
                    self.err(format!("{here}: texCoord is not an integer"));
                    continue;
                };
                let semantic = format!("TEXCOORD_{set}");
                for (k, mesh) in array(doc, "meshes").iter().enumerate() {
                    for primitive in array(mesh, "primitives") {
                        let uses_it =
                            primitive.get("material").and_then(Value::as_u64) == Some(m as u64);
                        let has = primitive
                            .get("attributes")
                            .and_then(|a| a.get(&semantic))
                            .is_some();
                        if uses_it && !has {
                            self.err(format!("{here}: mesh {k} uses it without {semantic}"));
                        }
                    }
                }
            }
        }
    }

    fn textures(&mut self) {
        let doc = &self.p.doc;
        for (t, texture) in array(doc, "textures").iter().enumerate() {
            let here = format!("texture {t}");
            self.reference(texture, "sampler", "samplers", &here);
            if texture.get("source").is_none() {
                self.err(format!("{here}: no source image"));
            }
            self.reference(texture, "source", "images", &here);
        }
        for (s, sampler) in array(doc, "samplers").iter().enumerate() {
            let ok = |key: &str, allowed: &[u64]| {
                sampler
                    .get(key)
                    .is_none_or(|v| v.as_u64().is_some_and(|x| allowed.contains(&x)))
            };
            if !ok("magFilter", &[9728, 9729])
                || !ok("minFilter", &[9728, 9729, 9984, 9985, 9986, 9987])
                || !ok("wrapS", &[33071, 33648, 10497])
                || !ok("wrapT", &[33071, 33648, 10497])
            {
                self.err(format!("sampler {s}: invalid filter or wrap value"));
            }
        }
        for (i, image) in array(doc, "images").iter().enumerate() {
            let here = format!("image {i}");
            let mime = image.get("mimeType").and_then(Value::as_str);
            let bytes = match (image.get("uri"), image.get("bufferView")) {
                (Some(uri), None) => {
                    let uri = uri.as_str().unwrap_or_default();
                    let media = uri
                        .strip_prefix("data:")
                        .and_then(|r| r.split(';').next())
                        .unwrap_or_default();
                    match decode_data_uri(uri, media) {
                        Ok(b) => Some((b, media.to_string())),
                        Err(e) => {
                            self.err(format!("{here}: {e} (we embed images as data URIs)"));
                            None
                        }
                    }
                }
                (None, Some(_)) => {
                    let Some(v) = self.reference(image, "bufferView", "bufferViews", &here) else {
                        continue;
                    };
                    let Some(mime) = mime else {
                        self.err(format!("{here}: a bufferView image needs a mimeType"));
                        continue;
                    };
                    let view = &array(doc, "bufferViews")[v];
                    if view.get("target").is_some() || view.get("byteStride").is_some() {
                        self.err(format!(
                            "{here}: its bufferView must have no target or stride"
                        ));
                    }
                    let data = index(view, "buffer")
                        .and_then(|b| self.p.buffers.get(b))
                        .and_then(Option::as_ref);
                    let o = view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
                    let l = view.get("byteLength").and_then(Value::as_u64).unwrap_or(0) as usize;
                    data.and_then(|d| d.get(o..o.checked_add(l)?))
                        .map(|b| (b.to_vec(), mime.to_string()))
                }
                _ => {
                    self.err(format!("{here}: needs exactly one of uri and bufferView"));
                    None
                }
            };
            if let Some((bytes, media)) = bytes {
                match media.as_str() {
                    "image/png" if !bytes.starts_with(PNG_SIGNATURE) => {
                        self.err(format!("{here}: image/png data is not a PNG"))
                    }
                    // KTX2, WebP and AVIF through their texture extensions.
                    "image/png" | "image/jpeg" | "image/ktx2" | "image/webp" | "image/avif" => {}
                    m => self.err(format!(
                        "{here}: mime type {m:?} is not image/png, image/jpeg, image/ktx2, \
                         image/webp or image/avif"
                    )),
                }
            }
        }
    }
}
