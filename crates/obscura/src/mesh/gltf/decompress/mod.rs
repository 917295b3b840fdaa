//! Compressed glTF geometry decoded on load: a document that uses `EXT_meshopt_compression`
//! / `KHR_meshopt_compression` (compressed buffer views) or `KHR_draco_mesh_compression`
//! (compressed primitives) is rewritten into the plain glTF it stands for, before anything
//! else reads it.
//!
//! The rewrite appends one buffer holding every decoded byte, points the decoded buffer views
//! and the Draco primitives' accessors at it, removes the compression extensions from the
//! views, the primitives, `extensionsUsed` and `extensionsRequired`, and leaves everything
//! else — `KHR_mesh_quantization`'s integer accessors included, which the reader reads as
//! they are — untouched. The rest of the loader and the preserving writer then see an
//! ordinary file: what a glTF output of a compressed input holds is uncompressed geometry.
//! Buffers that only stood in for compressed data (meshopt's `fallback` buffers, which have
//! no bytes) are left as they are and never read.
//!
//! One file per extension:
//! - `meshopt`: compressed buffer views, decoded with meshoptimizer's own decoders;
//! - `draco`: compressed primitives, decoded with draco-oxide (pure Rust).
//!
//! Both are optional (the `gltf-compression` feature): their build cost and the choice of Draco
//! decoder are in docs/measured-choices.md.

mod draco;
mod meshopt;

use super::buffers::Buffers;
use super::document::{array, as_index, index};
use serde_json::{json, Value};

/// The meshopt extensions: the vendor one every tool writes today and its Khronos successor
/// (the same bitstream and filters, plus the `COLOR` filter).
pub(super) const MESHOPT: [&str; 2] = ["EXT_meshopt_compression", "KHR_meshopt_compression"];
/// The Draco extension.
pub(super) const DRACO: &str = "KHR_draco_mesh_compression";

/// More decoded bytes than this (for one view or one primitive attribute) are refused: a
/// compressed stream can claim any count, and nothing real comes near it.
pub(super) const MAX_DECODED_BYTES: usize = 4 << 30;

/// Whether the document uses any extension this module decodes.
pub(super) fn used(doc: &Value) -> bool {
    ["extensionsUsed", "extensionsRequired"].iter().any(|key| {
        array(doc, key)
            .iter()
            .filter_map(Value::as_str)
            .any(|e| e == DRACO || MESHOPT.contains(&e))
    })
}

/// Every buffer's bytes (`None` where a buffer cannot be read).
pub(super) type LoadedBuffers = Vec<Option<Vec<u8>>>;

/// What [`decompress`] did, for the user.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Decompressed {
    /// Buffer views decoded with meshopt.
    pub meshopt_views: usize,
    /// Primitives decoded with Draco.
    pub draco_primitives: usize,
}

impl Decompressed {
    /// The extensions that were decoded, for a message ("EXT_meshopt_compression, …").
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.meshopt_views > 0 {
            parts.push(format!(
                "{} meshopt-compressed buffer views",
                self.meshopt_views
            ));
        }
        if self.draco_primitives > 0 {
            parts.push(format!(
                "{} Draco-compressed primitives",
                self.draco_primitives
            ));
        }
        parts.join(" and ")
    }
}

/// Rewrites `doc` (whose buffers are `buffers`) into uncompressed glTF; returns every
/// buffer's bytes afterwards (`None` for those that cannot be read, such as fallback
/// buffers) and what was decoded. Errors are messages naming the element at fault; the
/// caller adds the file.
pub(super) fn decompress(
    doc: &mut Value,
    buffers: &mut Buffers<'_>,
) -> Result<(LoadedBuffers, Decompressed), String> {
    let buffer_count = array(doc, "buffers").len();
    let mut out = NewBuffer {
        index: buffer_count,
        bytes: Vec::new(),
    };
    // 1. meshopt: each compressed view's bytes decoded into the new buffer, in place of its
    // own (whose bytes are a fallback, usually absent).
    let meshopt_views = decode_meshopt_views(doc, buffers, &mut out)?;
    // 2. Draco: each compressed primitive's stream (from a view, which step 1 may have
    // decoded) decoded into new views for its accessors.
    let draco_primitives = decode_draco_primitives(doc, buffers, &mut out)?;
    // 3. The extensions are gone from the file; the new buffer holds what they encoded.
    remove_used_extensions(doc);
    let mut loaded: Vec<Option<Vec<u8>>> = (0..buffer_count)
        .map(|b| buffers.get(b).ok().map(<[u8]>::to_vec))
        .collect();
    if !out.bytes.is_empty() {
        doc["buffers"]
            .as_array_mut()
            .ok_or("the file has no buffers")?
            .push(json!({"byteLength": out.bytes.len()}));
        loaded.push(Some(out.bytes));
    }
    let done = Decompressed {
        meshopt_views,
        draco_primitives,
    };
    Ok((loaded, done))
}

/// The buffer the rewrite appends, holding every decoded byte; its index is the one after
/// the file's own buffers.
struct NewBuffer {
    /// Its index in the document's `buffers`.
    index: usize,
    /// Its bytes so far.
    bytes: Vec<u8>,
}

/// Step 1: decodes every meshopt-compressed buffer view into `out` and points the view at
/// it; returns how many views were decoded.
fn decode_meshopt_views(
    doc: &mut Value,
    buffers: &mut Buffers<'_>,
    out: &mut NewBuffer,
) -> Result<usize, String> {
    let mut decoded = 0;
    let views = array(doc, "bufferViews").len();
    for v in 0..views {
        if decode_meshopt_view(doc, buffers, v, out)? {
            decoded += 1;
        }
    }
    Ok(decoded)
}

/// Decodes buffer view `v` into `out` when it is meshopt-compressed (returns whether it
/// was): its bytes are appended, padded to the view's `byteLength`, and the view loses the
/// extension.
fn decode_meshopt_view(
    doc: &mut Value,
    buffers: &mut Buffers<'_>,
    v: usize,
    out: &mut NewBuffer,
) -> Result<bool, String> {
    let view = &doc["bufferViews"][v];
    let Some((name, ext)) = MESHOPT
        .iter()
        .find_map(|name| Some((*name, view.pointer(&format!("/extensions/{name}"))?)))
    else {
        return Ok(false);
    };
    let field = |key: &str| ext.get(key).and_then(Value::as_u64);
    let here = |m: String| format!("bufferView {v} ({name}): {m}");
    let b = index(ext, "buffer").ok_or_else(|| here("no buffer".into()))?;
    let (Some(length), Some(stride), Some(count)) =
        (field("byteLength"), field("byteStride"), field("count"))
    else {
        return Err(here("byteLength, byteStride and count are required".into()));
    };
    let offset = field("byteOffset").unwrap_or(0);
    let mode = ext.get("mode").and_then(Value::as_str).unwrap_or_default();
    let filter = ext.get("filter").and_then(Value::as_str).unwrap_or("NONE");
    let data = buffers.get(b).map_err(|e| here(e.to_string()))?;
    let encoded = super::accessors::view_bytes(data, offset, length)
        .ok_or_else(|| here(format!("the compressed bytes run past buffer {b}")))?;
    let (count, stride) = (usize::try_from(count), usize::try_from(stride));
    let (Ok(count), Ok(stride)) = (count, stride) else {
        return Err(here("count or byteStride is too large".into()));
    };
    let mut decoded = meshopt::decode_view(encoded, count, stride, mode, filter).map_err(here)?;
    let view_length = view.get("byteLength").and_then(Value::as_u64).unwrap_or(0);
    if (decoded.len() as u64) > view_length {
        return Err(here(format!(
            "{} decoded bytes do not fit the view's byteLength {view_length}",
            decoded.len()
        )));
    }
    decoded.resize(view_length as usize, 0);
    let at = append(&mut out.bytes, &decoded);
    let view = &mut doc["bufferViews"][v];
    view["buffer"] = json!(out.index);
    view["byteOffset"] = json!(at);
    remove_extension(view, name);
    Ok(true)
}

/// Where a Draco primitive is (`meshes[mesh].primitives[primitive]`), for its messages.
#[derive(Clone, Copy)]
struct PrimitiveAt {
    /// The mesh's index.
    mesh: usize,
    /// The primitive's index in the mesh.
    primitive: usize,
}

impl PrimitiveAt {
    /// `message`, prefixed with the primitive and the extension.
    fn here(self, message: String) -> String {
        let (m, p) = (self.mesh, self.primitive);
        format!("mesh {m} primitive {p} ({DRACO}): {message}")
    }

    /// The primitive in `doc`.
    fn of(self, doc: &Value) -> &Value {
        &doc["meshes"][self.mesh]["primitives"][self.primitive]
    }
}

/// Decoded bytes bound for one accessor: a new view of them becomes its `bufferView`.
struct AccessorWrite {
    /// The accessor's index.
    accessor: usize,
    /// Its elements, tightly packed.
    bytes: Vec<u8>,
    /// Its new `min` and `max`, where they are replaced.
    bounds: Option<(Vec<f32>, Vec<f32>)>,
}

/// What step 2 builds: the views over the new buffer that the decoded accessors use.
struct NewViews {
    /// The index of the first one: after every view the file has.
    first: usize,
    /// The views, in order.
    views: Vec<Value>,
}

/// Step 2: decodes every Draco-compressed primitive into `out`, with new buffer views for
/// its accessors (appended to the document's); returns how many primitives were decoded.
fn decode_draco_primitives(
    doc: &mut Value,
    buffers: &mut Buffers<'_>,
    out: &mut NewBuffer,
) -> Result<usize, String> {
    let mut decoded = 0;
    let mut new_views = NewViews {
        first: array(doc, "bufferViews").len(),
        views: Vec::new(),
    };
    let meshes = array(doc, "meshes").len();
    for mesh in 0..meshes {
        let primitives = array(&doc["meshes"][mesh], "primitives").len();
        for primitive in 0..primitives {
            let at = PrimitiveAt { mesh, primitive };
            if decode_draco_primitive(doc, buffers, at, out, &mut new_views)? {
                decoded += 1;
            }
        }
    }
    let new_views = new_views.views;
    if let Some(views) = doc.get_mut("bufferViews").and_then(Value::as_array_mut) {
        views.extend(new_views);
    } else if !new_views.is_empty() {
        doc["bufferViews"] = Value::Array(new_views);
    }
    Ok(decoded)
}

/// Decodes the primitive at `at` when it is Draco-compressed (returns whether it was): its
/// attributes and indices are appended to `out`, each with a new view in `new_views`, and
/// the primitive loses the extension.
fn decode_draco_primitive(
    doc: &mut Value,
    buffers: &mut Buffers<'_>,
    at: PrimitiveAt,
    out: &mut NewBuffer,
    new_views: &mut NewViews,
) -> Result<bool, String> {
    let primitive = at.of(doc);
    let Some(ext) = primitive.pointer(&format!("/extensions/{DRACO}")) else {
        return Ok(false);
    };
    let mode = primitive.get("mode").and_then(Value::as_u64).unwrap_or(4);
    if mode != 4 {
        return Err(at.here(format!("mode {mode}; Draco primitives are TRIANGLES")));
    }
    let v = index(ext, "bufferView").ok_or_else(|| at.here("no bufferView".into()))?;
    let stream = view_data(doc, buffers, v, &out.bytes, out.index).map_err(|e| at.here(e))?;
    let decoded = draco::decode(&stream).map_err(|e| at.here(e))?;
    let mut writes = attribute_writes(doc, at, ext, &decoded)?;
    // Indices: the stream's faces, in the index accessor's component type (or a new
    // accessor of 32-bit indices when the primitive has none).
    let points = decoded.vertex_count();
    let triangles = decoded
        .triangles()
        .filter(|t| t.iter().flatten().all(|&i| (i as usize) < points))
        .ok_or_else(|| at.here("a face uses a point the stream does not have".into()))?;
    let indices = primitive.get("indices").and_then(as_index);
    let (accessor_index, component_type) = index_accessor(doc, at, indices, triangles.len())?;
    let bytes = encode_indices(&triangles, component_type, at)?;
    restate_index_bounds(doc, accessor_index, &triangles);
    writes.push(AccessorWrite {
        accessor: accessor_index,
        bytes,
        bounds: None,
    });
    for write in writes {
        let offset = append(&mut out.bytes, &write.bytes);
        new_views.views.push(json!({
            "buffer": out.index,
            "byteOffset": offset,
            "byteLength": write.bytes.len(),
        }));
        let accessor = &mut doc["accessors"][write.accessor];
        accessor["bufferView"] = json!(new_views.first + new_views.views.len() - 1);
        if let Some((min, max)) = write.bounds {
            accessor["min"] = json!(min);
            accessor["max"] = json!(max);
        }
        if let Some(map) = accessor.as_object_mut() {
            map.remove("byteOffset");
        }
    }
    let primitive = &mut doc["meshes"][at.mesh]["primitives"][at.primitive];
    if indices.is_none() {
        primitive["indices"] = json!(accessor_index);
    }
    remove_extension(primitive, DRACO);
    Ok(true)
}

/// The decoded bytes of each attribute the extension (`ext`) names, bound for the
/// primitive's accessor of that attribute in its component type.
fn attribute_writes(
    doc: &Value,
    at: PrimitiveAt,
    ext: &Value,
    decoded: &draco::Decoded,
) -> Result<Vec<AccessorWrite>, String> {
    let primitive = at.of(doc);
    let here = |m: String| at.here(m);
    let mut writes = Vec::new();
    for (name, id) in ext
        .get("attributes")
        .and_then(Value::as_object)
        .into_iter()
        .flatten()
    {
        let id = as_index(id).ok_or_else(|| here(format!("attribute {name}'s id")))?;
        let a = primitive
            .pointer(&format!("/attributes/{name}"))
            .and_then(as_index)
            .ok_or_else(|| here(format!("{name} is not one of its attributes")))?;
        let accessor = array(doc, "accessors")
            .get(a)
            .ok_or_else(|| here(format!("accessor {a} does not exist")))?;
        let component_type = accessor
            .get("componentType")
            .and_then(Value::as_u64)
            .unwrap_or(0) as u32;
        let kind = accessor.get("type").and_then(Value::as_str).unwrap_or("");
        let components = super::accessors::component_count(kind)
            .ok_or_else(|| here(format!("accessor {a} has type {kind:?}")))?;
        let count = index(accessor, "count").unwrap_or(usize::MAX);
        let normalized = accessor.get("normalized") == Some(&Value::Bool(true));
        let bytes = decoded
            .attribute_bytes(id, component_type, normalized, components, count)
            .map_err(|e| here(format!("{name}: {e}")))?;
        // The accessor's bounds describe the values before Draco quantized them; the
        // decoded values are what the file now holds.
        let bounds = (component_type == super::accessors::FLOAT
            && (name == "POSITION" || accessor.get("min").is_some()))
        .then(|| float_bounds(&bytes, components));
        writes.push(AccessorWrite {
            accessor: a,
            bytes,
            bounds,
        });
    }
    Ok(writes)
}

/// The accessor a Draco primitive's `triangles` indices go to, and its component type: the
/// primitive's `indices` (whose count must match), or a new accessor of 32-bit indices.
fn index_accessor(
    doc: &mut Value,
    at: PrimitiveAt,
    indices: Option<usize>,
    triangles: usize,
) -> Result<(usize, u32), String> {
    match indices {
        Some(i) => {
            let accessor = array(doc, "accessors")
                .get(i)
                .ok_or_else(|| at.here(format!("indices accessor {i} does not exist")))?;
            let count = index(accessor, "count").unwrap_or(usize::MAX);
            if count != triangles * 3 {
                return Err(at.here(format!(
                    "the stream has {triangles} triangles, the indices accessor {i} count \
                     {count}"
                )));
            }
            let ct = accessor.get("componentType").and_then(Value::as_u64);
            Ok((i, ct.unwrap_or(0) as u32))
        }
        None => {
            let accessors = doc["accessors"]
                .as_array_mut()
                .ok_or_else(|| at.here("the file has no accessors".into()))?;
            accessors.push(json!({
                "componentType": super::accessors::UNSIGNED_INT,
                "count": triangles * 3,
                "type": "SCALAR",
            }));
            Ok((accessors.len() - 1, super::accessors::UNSIGNED_INT))
        }
    }
}

/// `triangles`' indices as little-endian integers of `component_type`; an index the type
/// cannot hold is an error.
fn encode_indices(
    triangles: &[[u32; 3]],
    component_type: u32,
    at: PrimitiveAt,
) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    for &i in triangles.iter().flatten() {
        match component_type {
            super::accessors::UNSIGNED_BYTE if i <= 0xff => bytes.push(i as u8),
            super::accessors::UNSIGNED_SHORT if i <= 0xffff => {
                bytes.extend_from_slice(&(i as u16).to_le_bytes())
            }
            super::accessors::UNSIGNED_INT => bytes.extend_from_slice(&i.to_le_bytes()),
            _ => {
                return Err(at.here(format!(
                    "index {i} does not fit the indices' componentType {component_type}"
                )))
            }
        }
    }
    Ok(bytes)
}

/// The encoder's bounds of the indices may be those of the mesh before Draco renumbered its
/// points; where the index accessor has them, they become the stream's.
fn restate_index_bounds(doc: &mut Value, accessor: usize, triangles: &[[u32; 3]]) {
    if doc["accessors"][accessor].get("max").is_some() {
        let flat = triangles.iter().flatten();
        let (lo, hi) = (flat.clone().min(), flat.max());
        if let (Some(lo), Some(hi)) = (lo, hi) {
            doc["accessors"][accessor]["min"] = json!([lo]);
            doc["accessors"][accessor]["max"] = json!([hi]);
        }
    }
}

/// Step 3: removes the decoded extensions from `extensionsUsed` and `extensionsRequired`,
/// and each list that is left empty.
fn remove_used_extensions(doc: &mut Value) {
    for key in ["extensionsUsed", "extensionsRequired"] {
        if let Some(list) = doc.get_mut(key).and_then(Value::as_array_mut) {
            list.retain(|e| {
                e.as_str()
                    .is_none_or(|e| e != DRACO && !MESHOPT.contains(&e))
            });
            if list.is_empty() {
                if let Some(d) = doc.as_object_mut() {
                    d.remove(key);
                }
            }
        }
    }
}

/// Per-component minimum and maximum of tightly packed little-endian floats with
/// `components` per element (glTF's accessor `min`/`max`).
fn float_bounds(bytes: &[u8], components: usize) -> (Vec<f32>, Vec<f32>) {
    let mut min = vec![f32::INFINITY; components];
    let mut max = vec![f32::NEG_INFINITY; components];
    for (k, c) in bytes.chunks_exact(4).enumerate() {
        let x = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        let i = k % components;
        min[i] = min[i].min(x);
        max[i] = max[i].max(x);
    }
    (min, max)
}

/// Appends `bytes` to `out` at a 4-byte aligned offset; returns the offset.
fn append(out: &mut Vec<u8>, bytes: &[u8]) -> usize {
    out.resize(out.len().next_multiple_of(4), 0);
    let at = out.len();
    out.extend_from_slice(bytes);
    at
}

/// Buffer view `v`'s bytes: from its buffer, or from the buffer being built (`new`, index
/// `new_index`) when step 1 decoded it.
fn view_data(
    doc: &Value,
    buffers: &mut Buffers<'_>,
    v: usize,
    new: &[u8],
    new_index: usize,
) -> Result<Vec<u8>, String> {
    let view = array(doc, "bufferViews")
        .get(v)
        .ok_or_else(|| format!("bufferView {v} does not exist"))?;
    let b = index(view, "buffer").ok_or_else(|| format!("bufferView {v} has no buffer"))?;
    let offset = view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0);
    let length = view.get("byteLength").and_then(Value::as_u64).unwrap_or(0);
    let data = if b == new_index {
        new
    } else {
        buffers.get(b).map_err(|e| e.to_string())?
    };
    super::accessors::view_bytes(data, offset, length)
        .map(<[u8]>::to_vec)
        .ok_or_else(|| format!("bufferView {v} runs past buffer {b}"))
}

/// Removes `extensions[name]` from `v`, and `extensions` when it is left empty.
fn remove_extension(v: &mut Value, name: &str) {
    let Some(map) = v.as_object_mut() else { return };
    if let Some(e) = map.get_mut("extensions").and_then(Value::as_object_mut) {
        e.remove(name);
        if e.is_empty() {
            map.remove("extensions");
        }
    }
}
