//! glTF 2.0 output: the mesh and its per-vertex AO as `.glb` (the binary container) or as a
//! self-contained `.gltf` (JSON with `data:` URIs), optionally with an AO texture as the
//! material's `occlusionTexture`; and a strict checker of the files we write.
//!
//! Implements, of the Khronos glTF 2.0 specification: the GLB container (§4.4), buffers, buffer
//! views and accessors (§3.6), meshes (§3.7.2), materials with `occlusionTexture` (§3.9), and
//! textures, images and samplers (§3.8).
//!
//! What is written (one scene, one node, one mesh, one triangle primitive, one material):
//! - `POSITION` (`VEC3` float, with the `min`/`max` the specification requires), `NORMAL`
//!   (obscura's vertex normals, see [`crate::element`]; `(0, 0, 1)` for a vertex without one),
//!   `TEXCOORD_0` when the mesh has [`Mesh::corner_uvs`], and 32- or 16-bit indices (16 when
//!   every index fits below 65535).
//! - The AO as `_AO`, a float `SCALAR` per vertex (accessibility, 1 = open; an
//!   application-specific attribute, hence the underscore), and, unless an occlusion texture is
//!   written, as `COLOR_0`: normalized unsigned bytes `VEC4` `(g, g, g, 255)` with
//!   `g = round(255 · accessibility)` — linear values, as glTF defines vertex colours, which
//!   viewers multiply into the base colour. With an occlusion texture `COLOR_0` is left out, so
//!   that the AO is not applied twice. glTF forbids NaN in accessors, so vertices without a
//!   value (used by no triangle) are written as open: `_AO` 1.0, gray 255.
//! - A material with a white base colour, metallic 0, roughness 1, and with a texture its
//!   `occlusionTexture` (texCoord 0; glTF reads AO from the red channel, and our gray PNG has
//!   it in every channel), sampled linearly with mipmaps and clamped to the edge.
//! - `.glb`: the buffer is the BIN chunk and the PNG lies in it as an image with a buffer view
//!   and `mimeType` `image/png`. `.gltf`: the buffer and the image are base64 `data:` URIs, so
//!   the file stands alone (and is written atomically as one file); it is a third larger.
//!
//! Vertices: the input's vertices first, in their order and number (vertex `k` of the output is
//! vertex `k` of the mesh); then, because glTF has one UV per vertex, a copy of a vertex for
//! each further UV it has at a seam, in order of first use. Copies carry their vertex's AO.
//! Faces are fan-triangulated (glTF has triangles only); triangles with a repeated index are
//! left out, as for the computation.
//!
//! From a glTF input, [`encode_preserving`] writes instead the input's own nodes, meshes (one
//! copy per node), materials, textures, images and vertex attributes with the AO added per
//! primitive instance; see its docs for what it keeps and when it refuses (the caller then
//! falls back to [`encode`], which flattens the default scene into one mesh).

use crate::mesh::gltf::{GltfSource, PrimitiveInstance};
use crate::mesh::Mesh;
use crate::output::{gray, write_atomic};
use crate::texture::uv_triangles;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::io;
use std::path::Path;

/// How the file is packaged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Container {
    /// `.glb`: binary container, buffer and image in its BIN chunk.
    Glb,
    /// `.gltf`: JSON, buffer and image as base64 `data:` URIs.
    Embedded,
}

impl Container {
    /// The container a path's extension names (`.glb`, `.gltf`; case-insensitive).
    pub fn from_path(path: &Path) -> Option<Container> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "glb" => Some(Container::Glb),
            "gltf" => Some(Container::Embedded),
            _ => None,
        }
    }
}

/// Options of a glTF file beyond the mesh and its per-vertex AO.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GltfOptions<'a> {
    /// A PNG to reference as the material's `occlusionTexture` on `TEXCOORD_0` (e.g.
    /// [`crate::texture::Texture::encode_png`]). Needs a mesh with [`Mesh::corner_uvs`].
    pub occlusion_png: Option<&'a [u8]>,
    /// The name of the node and the mesh (e.g. the input's file stem).
    pub name: Option<&'a str>,
}

const FLOAT: u32 = 5126;
const UNSIGNED_BYTE: u32 = 5121;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const LINEAR: u32 = 9729;
const LINEAR_MIPMAP_LINEAR: u32 = 9987;
const CLAMP_TO_EDGE: u32 = 33071;
const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
const PNG_SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";

fn invalid(message: impl Into<String>) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message.into())
}

/// Writes `mesh` with per-vertex `values` (input vertex order) to `path`, as `.glb` or `.gltf`
/// by its extension, atomically. See the module docs for what is written.
pub fn write_file(
    path: &Path,
    mesh: &Mesh,
    values: &[f32],
    options: &GltfOptions<'_>,
) -> io::Result<()> {
    let container = Container::from_path(path)
        .ok_or_else(|| invalid("a glTF output needs the extension .glb or .gltf"))?;
    let bytes = encode(mesh, values, container, options)?;
    write_atomic(path, |w| io::Write::write_all(w, &bytes))
}

/// The vertices and triangles written: output vertex `k` is mesh vertex `source[k]`.
struct Layout {
    source: Vec<u32>,
    uvs: Option<Vec<[f32; 2]>>,
    indices: Vec<u32>,
}

fn layout(mesh: &Mesh) -> Layout {
    let n = mesh.positions.len();
    let Some(triangles) = uv_triangles(mesh) else {
        return Layout {
            source: (0..n as u32).collect(),
            uvs: None,
            indices: mesh.triangles.iter().flatten().copied().collect(),
        };
    };
    let mut source: Vec<u32> = (0..n as u32).collect();
    let mut uvs: Vec<Option<[f32; 2]>> = vec![None; n];
    let mut copies: HashMap<(u32, [u32; 2]), u32> = HashMap::new();
    let mut indices = Vec::with_capacity(3 * triangles.len());
    for t in &triangles {
        for (&v, &uv) in t.vertices.iter().zip(&t.uvs) {
            let bits = uv.map(f32::to_bits);
            let out = match uvs.get(v as usize).copied().flatten() {
                None => {
                    if let Some(slot) = uvs.get_mut(v as usize) {
                        *slot = Some(uv);
                    }
                    v
                }
                Some(first) if first.map(f32::to_bits) == bits => v,
                Some(_) => *copies.entry((v, bits)).or_insert_with(|| {
                    source.push(v);
                    uvs.push(Some(uv));
                    (source.len() - 1) as u32
                }),
            };
            indices.push(out);
        }
    }
    Layout {
        source,
        uvs: Some(uvs.into_iter().map(|u| u.unwrap_or([0.0; 2])).collect()),
        indices,
    }
}

/// The binary buffer and the JSON arrays that point into it.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a new buffer view at a 4-byte aligned offset; returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        pad(&mut self.bin, 0);
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, view: usize, component_type: u32, kind: &str, count: usize) -> usize {
        self.accessors.push(json!({
            "bufferView": view, "componentType": component_type, "type": kind, "count": count
        }));
        self.accessors.len() - 1
    }
}

fn pad(bytes: &mut Vec<u8>, with: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(with);
    }
}

fn floats<const N: usize>(items: &[[f32; N]]) -> Vec<u8> {
    items
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect()
}

/// The file's bytes (see [`write_file`]). Errors: no vertices or triangles, values of the
/// wrong length, positions beyond the range of f32, or a texture without UVs.
pub fn encode(
    mesh: &Mesh,
    values: &[f32],
    container: Container,
    options: &GltfOptions<'_>,
) -> io::Result<Vec<u8>> {
    if values.len() != mesh.positions.len() {
        return Err(invalid(format!(
            "{} AO values for {} vertices",
            values.len(),
            mesh.positions.len()
        )));
    }
    if options.occlusion_png.is_some() && mesh.corner_uvs.is_none() {
        return Err(invalid(
            "an occlusion texture needs texture coordinates on the mesh",
        ));
    }
    let layout = layout(mesh);
    if layout.indices.is_empty() {
        return Err(invalid("the mesh has no triangles to write"));
    }
    let count = layout.source.len();
    let src = |k: usize| layout.source[k] as usize;

    let positions: Vec<[f32; 3]> = (0..count)
        .map(|k| mesh.positions[src(k)].map(|c| c as f32))
        .collect();
    if !positions.iter().flatten().all(|c| c.is_finite()) {
        return Err(invalid(
            "a position is beyond the range of 32-bit floats, which glTF stores",
        ));
    }
    let vertex_normals = crate::render::shade::vertex_normals(&mesh.positions, &mesh.triangles);
    let normals: Vec<[f32; 3]> = (0..count)
        .map(|k| {
            let n = vertex_normals[src(k)].map(|c| c as f32);
            let len = n.iter().map(|c| c * c).sum::<f32>().sqrt();
            if len > 0.0 && len.is_finite() {
                n.map(|c| c / len)
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect();
    let ao: Vec<f32> = (0..count)
        .map(|k| {
            let a = values[src(k)];
            if a.is_nan() {
                1.0
            } else {
                a.clamp(0.0, 1.0)
            }
        })
        .collect();

    let mut b = Builder::default();
    let mut attributes = Map::new();
    let v = b.view(&floats(&positions), Some(ARRAY_BUFFER));
    let a = b.accessor(v, FLOAT, "VEC3", count);
    let (lo, hi) = positions.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                std::array::from_fn(|i| lo[i].min(p[i])),
                std::array::from_fn(|i| hi[i].max(p[i])),
            )
        },
    );
    b.accessors[a]["min"] = json!(lo);
    b.accessors[a]["max"] = json!(hi);
    attributes.insert("POSITION".into(), json!(a));
    let v = b.view(&floats(&normals), Some(ARRAY_BUFFER));
    attributes.insert("NORMAL".into(), json!(b.accessor(v, FLOAT, "VEC3", count)));
    if let Some(uvs) = &layout.uvs {
        let v = b.view(&floats(uvs), Some(ARRAY_BUFFER));
        attributes.insert(
            "TEXCOORD_0".into(),
            json!(b.accessor(v, FLOAT, "VEC2", count)),
        );
    }
    if options.occlusion_png.is_none() {
        let colors: Vec<u8> = (0..count)
            .flat_map(|k| {
                let g = gray(values[src(k)]);
                [g, g, g, 255]
            })
            .collect();
        let v = b.view(&colors, Some(ARRAY_BUFFER));
        let a = b.accessor(v, UNSIGNED_BYTE, "VEC4", count);
        b.accessors[a]["normalized"] = json!(true);
        attributes.insert("COLOR_0".into(), json!(a));
    }
    let v = b.view(
        &ao.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>(),
        Some(ARRAY_BUFFER),
    );
    attributes.insert("_AO".into(), json!(b.accessor(v, FLOAT, "SCALAR", count)));
    // 16-bit indices when every index is below 65535 (the largest value is reserved for
    // primitive restart and not allowed in glTF).
    let (index_bytes, index_type): (Vec<u8>, u32) = if count < 65535 {
        let bytes = layout
            .indices
            .iter()
            .flat_map(|&i| (i as u16).to_le_bytes())
            .collect();
        (bytes, UNSIGNED_SHORT)
    } else {
        let bytes = layout
            .indices
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        (bytes, UNSIGNED_INT)
    };
    let v = b.view(&index_bytes, Some(ELEMENT_ARRAY_BUFFER));
    let indices = b.accessor(v, index_type, "SCALAR", layout.indices.len());

    let mut material = json!({
        "name": "obscura AO",
        "pbrMetallicRoughness": {
            "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0
        }
    });
    let mut image = None;
    if let Some(png) = options.occlusion_png {
        material["occlusionTexture"] = json!({"index": 0, "texCoord": 0});
        image = Some(match container {
            Container::Glb => json!({"bufferView": b.view(png, None), "mimeType": "image/png"}),
            Container::Embedded => json!({
                "uri": format!("data:image/png;base64,{}", encode_base64(png)),
                "name": "ambient occlusion"
            }),
        });
    }
    pad(&mut b.bin, 0);

    let name = options.name.unwrap_or("mesh");
    let mut buffer = json!({"byteLength": b.bin.len()});
    if container == Container::Embedded {
        buffer["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            encode_base64(&b.bin)
        ));
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": concat!("obscura ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{
            "name": name,
            "primitives": [{"attributes": attributes, "indices": indices, "material": 0, "mode": 4}],
            "extras": {"obscura": "_AO (and COLOR_0 when present) = ambient occlusion as accessibility, 1 = open"}
        }],
        "materials": [material],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [buffer],
    });
    if let Some(image) = image {
        doc["images"] = json!([image]);
        doc["samplers"] = json!([{
            "magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR,
            "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE
        }]);
        doc["textures"] = json!([{"sampler": 0, "source": 0}]);
    }
    let json = serde_json::to_vec(&doc).map_err(io::Error::other)?;
    Ok(match container {
        Container::Embedded => json,
        Container::Glb => glb(json, b.bin)?,
    })
}

/// Packs JSON and binary data into a GLB container (§4.4): a 12-byte header, the JSON chunk
/// padded with spaces and the BIN chunk padded with zeros, each to a multiple of 4 bytes.
fn glb(mut json: Vec<u8>, mut bin: Vec<u8>) -> io::Result<Vec<u8>> {
    pad(&mut json, b' ');
    pad(&mut bin, 0);
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let total32 = u32::try_from(total).map_err(|_| invalid("the mesh is too large for GLB"))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(GLB_MAGIC);
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Rebuilding a glTF input around the AO.

/// A glTF input rebuilt with per-vertex AO (see [`encode_preserving`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Preserved {
    /// The file's bytes; they pass [`validate`].
    pub bytes: Vec<u8>,
    /// What the user should know about what was changed or left out, one line each.
    pub notes: Vec<String>,
}

/// How an accessor is used, which decides its buffer view's target and layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Usage {
    Vertex,
    Index,
}

/// Rebuilds the glTF file that `source` describes with the AO of each triangle primitive
/// instance added, as `.glb` or `.gltf` (self-contained either way).
///
/// `values` are per vertex of the mesh the loader returned with `source` (its order: the
/// instances' vertices back to back). What is kept:
/// - every node with its index, name, transform (`matrix` or TRS), children and extras, and
///   the scenes and default scene as they are;
/// - meshes, one copy per node that uses one (a mesh used by `k` nodes is written `k` times,
///   since each instance has its own AO); meshes no node uses are left out. Each copy keeps
///   its name, `weights`, extras and primitives with their `mode`, `material`, morph
///   `targets`, indices and every attribute (the accessor data is copied element by element,
///   each vertex element padded to 4 bytes as glTF requires);
/// - materials, textures and samplers as they are; images with their bytes (from a buffer
///   view, a `data:` URI, or an external file the loader read) put into the output;
/// - `extensionsUsed` entries still used by what is copied.
///
/// Added to each triangle primitive instance the loader read: `_AO` (float accessibility,
/// NaN written as 1 = open) and `COLOR_0` (gray, as [`encode`] writes it) unless the
/// primitive has a `COLOR_0` already (a note says so); an existing `_AO` is replaced.
/// Points and lines are copied without AO.
///
/// Left out (a note names those present): skins (nodes lose `skin`), cameras, animations,
/// and the extensions of the document, nodes, meshes and primitives.
///
/// Errors (the caller falls back to [`encode`]): a file that requires an extension, a file
/// without nodes, sparse accessors or accessors without a buffer view, buffers or images that
/// cannot be read, data out of range, values of the wrong length, or a result that fails
/// [`validate`] (the message lists the first problems).
pub fn encode_preserving(
    source: &GltfSource,
    values: &[f32],
    container: Container,
) -> Result<Preserved, String> {
    let doc = &source.document;
    if let Some(e) = array(doc, "extensionsRequired").first() {
        return Err(format!("the input requires the glTF extension {e}"));
    }
    let total: usize = source.instances.iter().map(|i| i.vertex_count).sum();
    if total != values.len() {
        return Err(format!(
            "{} AO values for {total} vertices of primitive instances",
            values.len()
        ));
    }
    let mut by_node: HashMap<(usize, usize), &PrimitiveInstance> = HashMap::new();
    for instance in &source.instances {
        let node = instance
            .node
            .ok_or("the input has no nodes (its meshes were read as they stand)")?;
        by_node.insert((node, instance.primitive), instance);
    }

    let mut w = Rebuild {
        source,
        b: Builder::default(),
        copied: HashMap::new(),
        notes: Vec::new(),
    };
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut color_kept = 0usize;
    for (n, node) in array(doc, "nodes").iter().enumerate() {
        let mut out = Map::new();
        for key in [
            "name",
            "children",
            "matrix",
            "translation",
            "rotation",
            "scale",
            "weights",
            "extras",
        ] {
            if let Some(v) = node.get(key) {
                out.insert(key.into(), v.clone());
            }
        }
        if let Some(m) = node.get("mesh") {
            let def = m
                .as_u64()
                .and_then(|m| array(doc, "meshes").get(m as usize))
                .ok_or(format!("node {n}: mesh {m} does not exist"))?;
            let mut mesh = Map::new();
            for key in ["name", "weights", "extras"] {
                if let Some(v) = def.get(key) {
                    mesh.insert(key.into(), v.clone());
                }
            }
            mesh.entry("extras").or_insert_with(|| {
                json!({"obscura": "_AO (and COLOR_0 when obscura added it) = ambient occlusion as accessibility, 1 = open"})
            });
            let mut primitives = Vec::new();
            for (p, primitive) in array(def, "primitives").iter().enumerate() {
                let instance = by_node.get(&(n, p)).copied();
                let (primitive, kept) = w.primitive(primitive, instance, values)?;
                color_kept += usize::from(kept);
                primitives.push(primitive);
            }
            mesh.insert("primitives".into(), Value::Array(primitives));
            out.insert("mesh".into(), json!(meshes.len()));
            meshes.push(Value::Object(mesh));
        }
        nodes.push(Value::Object(out));
    }
    if color_kept > 0 {
        w.notes.push(format!(
            "{color_kept} primitive instances have a COLOR_0 of their own, kept as it is; \
             their AO is in _AO only"
        ));
    }
    let images = array(doc, "images")
        .iter()
        .enumerate()
        .map(|(i, image)| w.image(i, image, container))
        .collect::<Result<Vec<_>, String>>()?;
    for key in ["skins", "cameras", "animations", "extensions"] {
        if doc.get(key).is_some_and(|v| !v.is_null()) {
            let what = if key == "extensions" {
                "the document's extensions"
            } else {
                key
            };
            w.notes.push(format!("not preserved: {what}"));
        }
    }
    pad(&mut w.b.bin, 0);

    let mut out = Map::new();
    let mut asset =
        json!({"version": "2.0", "generator": concat!("obscura ", env!("CARGO_PKG_VERSION"))});
    if let Some(c) = doc.pointer("/asset/copyright") {
        asset["copyright"] = c.clone();
    }
    out.insert("asset".into(), asset);
    for key in ["scene", "scenes", "materials", "textures", "samplers"] {
        if let Some(v) = doc.get(key) {
            out.insert(key.into(), v.clone());
        }
    }
    out.insert("nodes".into(), Value::Array(nodes));
    out.insert("meshes".into(), Value::Array(meshes));
    if !images.is_empty() {
        out.insert("images".into(), Value::Array(images));
    }
    let mut used = std::collections::BTreeSet::new();
    for key in ["materials", "textures", "samplers", "images"] {
        if let Some(v) = out.get(key) {
            extension_names(v, &mut used);
        }
    }
    let kept: Vec<&Value> = array(doc, "extensionsUsed")
        .iter()
        .filter(|e| e.as_str().is_some_and(|e| used.contains(e)))
        .collect();
    if !kept.is_empty() {
        out.insert("extensionsUsed".into(), json!(kept));
    }
    let mut buffer = json!({"byteLength": w.b.bin.len()});
    if container == Container::Embedded {
        buffer["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            encode_base64(&w.b.bin)
        ));
    }
    out.insert("accessors".into(), Value::Array(w.b.accessors));
    out.insert("bufferViews".into(), Value::Array(w.b.views));
    out.insert("buffers".into(), json!([buffer]));
    let json = serde_json::to_vec(&Value::Object(out)).map_err(|e| e.to_string())?;
    let bytes = match container {
        Container::Embedded => json,
        Container::Glb => glb(json, w.b.bin).map_err(|e| e.to_string())?,
    };
    if let Err(errors) = validate(&bytes) {
        let first: Vec<&str> = errors.iter().take(3).map(String::as_str).collect();
        return Err(format!(
            "the rebuilt file would not be valid glTF ({} problems: {})",
            errors.len(),
            first.join("; ")
        ));
    }
    Ok(Preserved {
        bytes,
        notes: w.notes,
    })
}

/// Every key of every `extensions` object inside `v`.
fn extension_names(v: &Value, out: &mut std::collections::BTreeSet<String>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                if k == "extensions" {
                    if let Some(e) = child.as_object() {
                        out.extend(e.keys().cloned());
                    }
                }
                extension_names(child, out);
            }
        }
        Value::Array(items) => items.iter().for_each(|c| extension_names(c, out)),
        _ => {}
    }
}

struct Rebuild<'s> {
    source: &'s GltfSource,
    b: Builder,
    /// Input accessor (and use) → output accessor, so shared data is written once.
    copied: HashMap<(usize, Usage), usize>,
    notes: Vec<String>,
}

impl Rebuild<'_> {
    /// The bytes of buffer view `v` of the input, checked against its buffer.
    fn view_bytes(&self, v: usize) -> Result<(&[u8], &Value), String> {
        let view = array(&self.source.document, "bufferViews")
            .get(v)
            .ok_or(format!("bufferView {v} does not exist"))?;
        let b = index(view, "buffer").ok_or(format!("bufferView {v} has no buffer"))?;
        let data = self
            .source
            .buffers
            .get(b)
            .and_then(Option::as_ref)
            .ok_or(format!("buffer {b} cannot be read"))?;
        let offset = view.get("byteOffset").map_or(Some(0), Value::as_u64);
        let length = view.get("byteLength").and_then(Value::as_u64);
        let bytes = offset
            .zip(length)
            .and_then(|(o, l)| {
                let o = usize::try_from(o).ok()?;
                data.get(o..o.checked_add(usize::try_from(l).ok()?)?)
            })
            .ok_or(format!("bufferView {v} runs past buffer {b}"))?;
        Ok((bytes, view))
    }

    /// Copies input accessor `i` into the output, tightly packed (vertex elements padded to
    /// a multiple of 4 bytes); returns its output index.
    fn accessor(&mut self, i: usize, usage: Usage) -> Result<usize, String> {
        if let Some(&out) = self.copied.get(&(i, usage)) {
            return Ok(out);
        }
        let a = array(&self.source.document, "accessors")
            .get(i)
            .ok_or(format!("accessor {i} does not exist"))?;
        if a.get("sparse").is_some() {
            return Err(format!("accessor {i} is sparse"));
        }
        let v = index(a, "bufferView").ok_or(format!("accessor {i} has no bufferView"))?;
        let ct = a.get("componentType").and_then(Value::as_u64).unwrap_or(0);
        let kind = a.get("type").and_then(Value::as_str).unwrap_or_default();
        let (Some(size), Some(components)) = (component_size(ct), component_count(kind)) else {
            return Err(format!("accessor {i} has an invalid componentType or type"));
        };
        let element = size * components;
        let count = index(a, "count").ok_or(format!("accessor {i} has no count"))?;
        let offset = a
            .get("byteOffset")
            .map_or(Some(0), Value::as_u64)
            .and_then(|o| usize::try_from(o).ok())
            .ok_or(format!("accessor {i} has an invalid byteOffset"))?;
        let (data, view) = self.view_bytes(v)?;
        let stride = view
            .get("byteStride")
            .map_or(Some(element as u64), Value::as_u64)
            .and_then(|s| usize::try_from(s).ok())
            .filter(|&s| s >= element)
            .ok_or(format!("bufferView {v} has an invalid byteStride"))?;
        let padded = match usage {
            Usage::Vertex => element.next_multiple_of(4),
            Usage::Index => element,
        };
        // Bounded by the view's length, which the buffer's bytes bound.
        let span = count
            .checked_sub(1)
            .map_or(Some(0), |c| c.checked_mul(stride)?.checked_add(element))
            .and_then(|s| s.checked_add(offset))
            .filter(|&end| end <= data.len())
            .ok_or(format!("accessor {i} runs past bufferView {v}"))?;
        debug_assert!(span <= data.len());
        let mut bytes = Vec::with_capacity(count.saturating_mul(padded).min(data.len() * 4 + 4));
        for k in 0..count {
            let start = offset + k * stride;
            let e = data
                .get(start..start + element)
                .ok_or(format!("accessor {i} runs past bufferView {v}"))?;
            bytes.extend_from_slice(e);
            bytes.resize(bytes.len() + padded - element, 0);
        }
        let target = match usage {
            Usage::Vertex => ARRAY_BUFFER,
            Usage::Index => ELEMENT_ARRAY_BUFFER,
        };
        let new_view = self.b.view(&bytes, Some(target));
        if padded != element {
            self.b.views[new_view]["byteStride"] = json!(padded);
        }
        let mut out = a.clone();
        if let Some(map) = out.as_object_mut() {
            map.remove("byteOffset");
            map.remove("extensions");
            map.insert("bufferView".into(), json!(new_view));
        }
        self.b.accessors.push(out);
        let index = self.b.accessors.len() - 1;
        self.copied.insert((i, usage), index);
        Ok(index)
    }

    /// A primitive's copy, with the AO of `instance` added; also whether an existing
    /// `COLOR_0` was kept.
    fn primitive(
        &mut self,
        primitive: &Value,
        instance: Option<&PrimitiveInstance>,
        values: &[f32],
    ) -> Result<(Value, bool), String> {
        let mut out = Map::new();
        for key in ["mode", "material", "extras"] {
            if let Some(v) = primitive.get(key) {
                out.insert(key.into(), v.clone());
            }
        }
        let mut attributes = Map::new();
        let input = primitive.get("attributes").and_then(Value::as_object);
        for (name, a) in input.into_iter().flatten() {
            if name == "_AO" && instance.is_some() {
                continue; // replaced below
            }
            let i = index_of(a).ok_or(format!("attribute {name} is not an index"))?;
            attributes.insert(name.clone(), json!(self.accessor(i, Usage::Vertex)?));
        }
        if let Some(targets) = primitive.get("targets").and_then(Value::as_array) {
            let mut copies = Vec::new();
            for target in targets {
                let mut copy = Map::new();
                for (name, a) in target.as_object().into_iter().flatten() {
                    let i = index_of(a).ok_or(format!("morph target {name} is not an index"))?;
                    copy.insert(name.clone(), json!(self.accessor(i, Usage::Vertex)?));
                }
                copies.push(Value::Object(copy));
            }
            out.insert("targets".into(), Value::Array(copies));
        }
        if let Some(i) = primitive.get("indices") {
            let i = index_of(i).ok_or("indices is not an index")?;
            out.insert("indices".into(), json!(self.accessor(i, Usage::Index)?));
        }
        let mut kept_color = false;
        if let Some(instance) = instance {
            let ao: Vec<f32> = values
                .get(instance.first_vertex..instance.first_vertex + instance.vertex_count)
                .ok_or("a primitive instance lies outside the AO values")?
                .iter()
                .map(|&a| if a.is_nan() { 1.0 } else { a.clamp(0.0, 1.0) })
                .collect();
            let count = ao.len();
            if attributes.contains_key("COLOR_0") {
                kept_color = true;
            } else {
                let colors: Vec<u8> = values
                    .get(instance.first_vertex..instance.first_vertex + count)
                    .unwrap_or_default()
                    .iter()
                    .flat_map(|&v| {
                        let g = gray(v);
                        [g, g, g, 255]
                    })
                    .collect();
                let v = self.b.view(&colors, Some(ARRAY_BUFFER));
                let a = self.b.accessor(v, UNSIGNED_BYTE, "VEC4", count);
                self.b.accessors[a]["normalized"] = json!(true);
                attributes.insert("COLOR_0".into(), json!(a));
            }
            let bytes: Vec<u8> = ao.iter().flat_map(|x| x.to_le_bytes()).collect();
            let v = self.b.view(&bytes, Some(ARRAY_BUFFER));
            attributes.insert(
                "_AO".into(),
                json!(self.b.accessor(v, FLOAT, "SCALAR", count)),
            );
        }
        out.insert("attributes".into(), Value::Object(attributes));
        Ok((Value::Object(out), kept_color))
    }

    /// Image `i`'s copy, its bytes inside the output (a buffer view in `.glb`, a buffer view
    /// or `data:` URI in `.gltf`).
    fn image(&mut self, i: usize, image: &Value, container: Container) -> Result<Value, String> {
        let mut out = image.clone();
        let Some(map) = out.as_object_mut() else {
            return Err(format!("image {i} is not an object"));
        };
        map.remove("extensions");
        if let Some(v) = image.get("bufferView") {
            let v = index_of(v).ok_or(format!("image {i}: bufferView is not an index"))?;
            let bytes = self.view_bytes(v)?.0.to_vec();
            map.insert("bufferView".into(), json!(self.b.view(&bytes, None)));
            return Ok(out);
        }
        let uri = image
            .get("uri")
            .and_then(Value::as_str)
            .ok_or(format!("image {i} has neither uri nor bufferView"))?;
        if uri.len() >= 5 && uri[..5].eq_ignore_ascii_case("data:") {
            return Ok(out);
        }
        let bytes = self
            .source
            .image_files
            .get(i)
            .and_then(Option::as_ref)
            .ok_or(format!("image {i} ({uri:?}) cannot be read"))?;
        let mime = match image.get("mimeType").and_then(Value::as_str) {
            Some(m) => m.to_string(),
            None if bytes.starts_with(PNG_SIGNATURE) => "image/png".into(),
            None if bytes.starts_with(b"\xFF\xD8\xFF") => "image/jpeg".into(),
            None => return Err(format!("image {i} ({uri:?}) is neither PNG nor JPEG")),
        };
        map.remove("uri");
        match container {
            Container::Glb => {
                let v = self.b.view(bytes, None);
                map.insert("bufferView".into(), json!(v));
                map.insert("mimeType".into(), json!(mime));
            }
            Container::Embedded => {
                map.insert(
                    "uri".into(),
                    json!(format!("data:{mime};base64,{}", encode_base64(bytes))),
                );
            }
        }
        Ok(out)
    }
}

fn index_of(v: &Value) -> Option<usize> {
    v.as_u64().and_then(|i| usize::try_from(i).ok())
}

// ---------------------------------------------------------------------------------------------
// Reading our files back.

/// A parsed file: its JSON, and the bytes of each buffer (`None` where they cannot be had).
struct Parsed {
    doc: Value,
    buffers: Vec<Option<Vec<u8>>>,
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Parses a `.glb` (by its magic) or `.gltf`; `errors` collects what breaks the GLB layout
/// rules. Fails only when no JSON can be had.
fn parse(bytes: &[u8], errors: &mut Vec<String>) -> Result<Parsed, String> {
    let (json, bin) = if bytes.starts_with(GLB_MAGIC) {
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
    let (Some(version), Some(length)) = (read_u32(bytes, 4), read_u32(bytes, 8)) else {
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
    let mut at = 12usize;
    let mut chunk = 0;
    while at < bytes.len() {
        let (Some(len), Some(kind)) = (read_u32(bytes, at), read_u32(bytes, at + 4)) else {
            return Err(format!("GLB chunk header at byte {at} truncated"));
        };
        let start = at + 8;
        let Some(data) = start
            .checked_add(len as usize)
            .and_then(|end| bytes.get(start..end))
        else {
            return Err(format!("GLB chunk {chunk} runs past the end of the file"));
        };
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
        at = start + data.len();
        chunk += 1;
    }
    json.map(|j| (j, bin))
        .ok_or_else(|| "GLB has no JSON chunk".into())
}

fn array<'v>(doc: &'v Value, key: &str) -> &'v [Value] {
    doc.get(key)
        .and_then(Value::as_array)
        .map_or(&[], |a| a.as_slice())
}

fn index(v: &Value, key: &str) -> Option<usize> {
    v.get(key)
        .and_then(Value::as_u64)
        .and_then(|i| usize::try_from(i).ok())
}

/// Reads `data:<media type>;base64,<data>` whose media type is `media`.
fn decode_data_uri(uri: &str, media: &str) -> Result<Vec<u8>, String> {
    let rest = uri.strip_prefix("data:").ok_or("not a data: URI")?;
    let (header, data) = rest.split_once(',').ok_or("a data URI without ','")?;
    let expected = format!("{media};base64");
    if header != expected {
        return Err(format!("data URI header {header:?}, expected {expected:?}"));
    }
    decode_base64(data.as_bytes()).ok_or_else(|| "invalid base64".into())
}

const BASE64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with `=` padding (RFC 4648 §4).
pub(crate) fn encode_base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(BASE64[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Strict standard base64: length a multiple of 4, `=` only as padding.
fn decode_base64(text: &[u8]) -> Option<Vec<u8>> {
    if !text.len().is_multiple_of(4) {
        return None;
    }
    let pad = text.iter().rev().take_while(|&&c| c == b'=').count();
    if pad > 2 {
        return None;
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for &c in &text[..text.len() - pad] {
        let v = BASE64.iter().position(|&x| x == c)? as u32;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

fn component_size(component_type: u64) -> Option<usize> {
    crate::mesh::gltf::component_size(u32::try_from(component_type).ok()?)
}

use crate::mesh::gltf::component_count;

/// An accessor's values (raw components, not normalized), or why they cannot be read.
struct AccessorData {
    component_type: u64,
    kind: String,
    count: usize,
    components: usize,
    values: Vec<f64>,
    view: usize,
}

fn read_accessor(p: &Parsed, i: usize) -> Result<AccessorData, String> {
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
    if view_offset
        .checked_add(view_length)
        .is_none_or(|e| e > data.len() as u64)
    {
        return Err(format!("bufferView {view_index} runs past its buffer"));
    }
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
    if stride < element as u64 {
        return Err(format!(
            "accessor {i}: bufferView {view_index} stride {stride} is below the element size \
             {element}"
        ));
    }
    let span = (count as u64 - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(element as u64))
        .and_then(|s| s.checked_add(offset));
    if span.is_none_or(|s| s > view_length) {
        return Err(format!(
            "accessor {i}: {count} elements of {element} bytes (stride {stride}, offset \
             {offset}) run past bufferView {view_index} ({view_length} bytes)"
        ));
    }
    let start = (view_offset + offset) as usize;
    let mut values = Vec::with_capacity(count * components);
    for k in 0..count {
        let e = start + k * stride as usize;
        for c in 0..components {
            let at = e + c * size;
            let b = data
                .get(at..at + size)
                .ok_or("accessor data out of range")?;
            values.push(match component_type {
                5120 => f64::from(b[0] as i8),
                5121 => f64::from(b[0]),
                5122 => f64::from(i16::from_le_bytes([b[0], b[1]])),
                5123 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                5125 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                _ => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            });
        }
    }
    Ok(AccessorData {
        component_type,
        kind,
        count,
        components,
        values,
        view: view_index,
    })
}

/// The `_AO` values of the first primitive of the first mesh of one of our glTF files (`.glb`
/// or `.gltf` bytes), in its vertex order.
pub fn read_ao(bytes: &[u8]) -> Result<Vec<f32>, String> {
    let mut ignored = Vec::new();
    let p = parse(bytes, &mut ignored)?;
    let accessor = p
        .doc
        .pointer("/meshes/0/primitives/0/attributes/_AO")
        .and_then(Value::as_u64)
        .and_then(|i| usize::try_from(i).ok())
        .ok_or("no _AO attribute in the first primitive (not an obscura glTF file?)")?;
    let data = read_accessor(&p, accessor)?;
    if data.kind != "SCALAR" || data.component_type != u64::from(FLOAT) {
        return Err("_AO is not a float SCALAR".into());
    }
    Ok(data.values.iter().map(|&v| v as f32).collect())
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
///   `VEC3`/`VEC4` float in [0, 1] or normalized 8/16-bit, `TANGENT` `VEC4` float,
///   `JOINTS_n` `VEC4` unsigned 8/16-bit, `WEIGHTS_n` `VEC4` float or normalized 8/16-bit,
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
        let mut count = None;
        for (name, a) in attributes {
            let Some(i) = a.as_u64().map(|i| i as usize) else {
                self.err(format!("{here}: attribute {name} is not an index"));
                continue;
            };
            let Ok(data) = read_accessor(self.p, i) else {
                continue; // reported with the accessors
            };
            let a_here = format!("{here}: {name} (accessor {i})");
            let accessor = &array(&self.p.doc, "accessors")[i];
            let normalized = accessor.get("normalized").and_then(Value::as_bool) == Some(true);
            let (ct, kind) = (data.component_type, data.kind.as_str());
            let float = ct == 5126;
            let norm_int = normalized && matches!(ct, 5121 | 5123);
            let ok = match name.as_str() {
                "POSITION" => {
                    if accessor.get("min").is_none() || accessor.get("max").is_none() {
                        self.err(format!("{a_here}: POSITION needs min and max"));
                    }
                    kind == "VEC3" && float
                }
                "NORMAL" => {
                    let unit = data.values.chunks(3).all(|n| {
                        ((n.iter().map(|c| c * c).sum::<f64>()).sqrt() - 1.0).abs() <= 5e-4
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
            };
            if !ok {
                self.err(format!(
                    "{a_here}: type {kind} of componentType {ct} is not allowed here"
                ));
            }
            let element = component_size(ct).unwrap_or(1) * data.components;
            self.vertex_alignment(&a_here, accessor, data.view, element);
            self.view_use(uses, data.view, "vertex", ARRAY_BUFFER, &a_here);
            match count {
                None => count = Some(data.count),
                Some(c) if c != data.count => {
                    self.err(format!("{a_here}: count {} differs from {c}", data.count))
                }
                _ => {}
            }
        }
        let vertices = count.unwrap_or(0);
        if let Some(i) = self.reference(primitive, "indices", "accessors", here) {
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
            if mode == Some(4) && data.count % 3 != 0 {
                self.err(format!("{i_here}: {} is not a multiple of 3", data.count));
            }
            let view = &array(&self.p.doc, "bufferViews")[data.view];
            if view.get("byteStride").is_some() {
                self.err(format!("{i_here}: an index view must not have byteStride"));
            }
            self.view_use(uses, data.view, "index", ELEMENT_ARRAY_BUFFER, &i_here);
        }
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
                    "image/png" | "image/jpeg" => {}
                    m => self.err(format!(
                        "{here}: mime type {m:?} is not image/png or image/jpeg"
                    )),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{load_bytes, Format, LoadOptions};

    fn quad() -> Mesh {
        Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [9.0, 9.0, 9.0], // unused
            ],
            [[0u32, 1, 2, 3]],
        )
    }

    fn quad_with_seam() -> Mesh {
        // Two triangles; vertex 2 has a different UV in each (a seam).
        let mut m = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            [[0u32, 1, 2], [0, 2, 3]],
        );
        m.corner_uvs = Some(vec![
            [0.0, 1.0],
            [0.5, 1.0],
            [0.5, 0.0],
            [0.0, 1.0],
            [0.75, 0.0],
            [0.0, 0.0],
        ]);
        m
    }

    fn load(bytes: &[u8], container: Container) -> Mesh {
        let (format, name) = match container {
            Container::Glb => (Format::Glb, "t.glb"),
            Container::Embedded => (Format::Gltf, "t.gltf"),
        };
        load_bytes(bytes, format, Path::new(name), &LoadOptions::default()).unwrap()
    }

    const VALUES: [f32; 5] = [0.25, 0.5, 0.75, 1.0, f32::NAN];

    #[test]
    fn glb_and_gltf_validate_and_round_trip_positions_triangles_and_ao() {
        let m = quad();
        for container in [Container::Glb, Container::Embedded] {
            let bytes = encode(&m, &VALUES, container, &GltfOptions::default()).unwrap();
            validate(&bytes).unwrap_or_else(|e| panic!("{container:?}: {e:#?}"));
            let back = load(&bytes, container);
            assert_eq!(back.positions, m.positions);
            assert_eq!(back.triangles, m.triangles);
            let ao = read_ao(&bytes).unwrap();
            assert_eq!(&ao[..4], &VALUES[..4]);
            assert_eq!(ao[4], 1.0, "NaN is written as open");
        }
    }

    #[test]
    fn glb_layout_is_exact() {
        let bytes = encode(&quad(), &VALUES, Container::Glb, &GltfOptions::default()).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        assert_eq!(read_u32(&bytes, 4), Some(2));
        assert_eq!(read_u32(&bytes, 8), Some(bytes.len() as u32));
        let json_len = read_u32(&bytes, 12).unwrap() as usize;
        assert_eq!(json_len % 4, 0);
        assert_eq!(read_u32(&bytes, 16), Some(CHUNK_JSON));
        let bin_at = 20 + json_len;
        let bin_len = read_u32(&bytes, bin_at).unwrap() as usize;
        assert_eq!(read_u32(&bytes, bin_at + 4), Some(CHUNK_BIN));
        assert_eq!(bin_at + 8 + bin_len, bytes.len());
        let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        assert_eq!(doc["buffers"][0]["byteLength"], json!(bin_len));
        // 5 vertices: POSITION 60, NORMAL 60, COLOR_0 20, _AO 20 bytes, 6 u16 indices 12.
        assert_eq!(bin_len, 60 + 60 + 20 + 20 + 12);
        let pos = &doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
            .as_u64()
            .unwrap() as usize];
        assert_eq!(pos["min"], json!([0.0, 0.0, 0.0]));
        assert_eq!(pos["max"], json!([9.0, 9.0, 9.0]));
    }

    #[test]
    fn color_0_is_linear_gray_bytes_and_nan_is_white() {
        let bytes = encode(&quad(), &VALUES, Container::Glb, &GltfOptions::default()).unwrap();
        let mut e = Vec::new();
        let p = parse(&bytes, &mut e).unwrap();
        let i = p.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"]
            .as_u64()
            .unwrap() as usize;
        assert_eq!(p.doc["accessors"][i]["normalized"], json!(true));
        let c = read_accessor(&p, i).unwrap();
        assert_eq!((c.kind.as_str(), c.component_type), ("VEC4", 5121));
        let expect = [64.0, 64.0, 64.0, 255.0, 128.0, 128.0, 128.0, 255.0];
        assert_eq!(&c.values[..8], &expect);
        assert_eq!(&c.values[16..], &[255.0; 4]);
    }

    #[test]
    fn uv_seams_append_vertex_copies_after_the_original_vertices() {
        let m = quad_with_seam();
        let values = [0.1, 0.2, 0.3, 0.4];
        let bytes = encode(&m, &values, Container::Glb, &GltfOptions::default()).unwrap();
        validate(&bytes).unwrap();
        let back = load(&bytes, Container::Glb);
        assert_eq!(back.positions.len(), 5);
        assert_eq!(&back.positions[..4], &m.positions[..]);
        assert_eq!(back.positions[4], m.positions[2]);
        assert_eq!(back.triangles, vec![[0, 1, 2], [0, 4, 3]]);
        // The UVs come back with their corners.
        let uvs = back.corner_uvs.unwrap();
        assert_eq!(uvs, m.corner_uvs.clone().unwrap());
        assert_eq!(read_ao(&bytes).unwrap(), vec![0.1, 0.2, 0.3, 0.4, 0.3]);
    }

    #[test]
    fn occlusion_texture_is_embedded_and_color_0_left_out() {
        let m = quad_with_seam();
        let png = crate::texture::Texture::from_values(2, 2, vec![0.5; 4])
            .unwrap()
            .encode_png(crate::texture::PngDepth::Eight);
        let options = GltfOptions {
            occlusion_png: Some(&png),
            name: Some("quad"),
        };
        for container in [Container::Glb, Container::Embedded] {
            let bytes = encode(&m, &[0.5; 4], container, &options).unwrap();
            validate(&bytes).unwrap_or_else(|e| panic!("{container:?}: {e:#?}"));
            let mut e = Vec::new();
            let p = parse(&bytes, &mut e).unwrap();
            let doc = &p.doc;
            assert_eq!(doc["materials"][0]["occlusionTexture"]["index"], json!(0));
            assert!(doc["meshes"][0]["primitives"][0]["attributes"]
                .get("COLOR_0")
                .is_none());
            assert_eq!(doc["textures"][0]["source"], json!(0));
            assert_eq!(doc["nodes"][0]["name"], json!("quad"));
            let image = &doc["images"][0];
            let embedded = match container {
                Container::Glb => {
                    assert_eq!(image["mimeType"], json!("image/png"));
                    let v = &doc["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
                    let (o, l) = (
                        v["byteOffset"].as_u64().unwrap() as usize,
                        v["byteLength"].as_u64().unwrap() as usize,
                    );
                    p.buffers[0].as_ref().unwrap()[o..o + l].to_vec()
                }
                Container::Embedded => {
                    decode_data_uri(image["uri"].as_str().unwrap(), "image/png").unwrap()
                }
            };
            assert_eq!(embedded, png);
        }
        assert!(encode(&quad(), &VALUES, Container::Glb, &options).is_err());
    }

    #[test]
    fn large_meshes_use_32_bit_indices() {
        // 70,000 vertices in a strip of triangles.
        let n = 70_000u32;
        let positions = (0..n)
            .map(|k| [(k / 2) as f64, (k % 2) as f64, 0.0])
            .collect();
        let m = Mesh::from_polygons(positions, (0..n - 2).map(|k| [k, k + 1, k + 2]));
        let values = vec![1.0; n as usize];
        let bytes = encode(&m, &values, Container::Glb, &GltfOptions::default()).unwrap();
        validate(&bytes).unwrap();
        let mut e = Vec::new();
        let p = parse(&bytes, &mut e).unwrap();
        let i = p.doc["meshes"][0]["primitives"][0]["indices"]
            .as_u64()
            .unwrap() as usize;
        assert_eq!(p.doc["accessors"][i]["componentType"], json!(UNSIGNED_INT));
        assert_eq!(load(&bytes, Container::Glb).triangles, m.triangles);
    }

    #[test]
    fn unwritable_meshes_are_errors_not_panics() {
        let m = quad();
        assert!(encode(&m, &[1.0; 3], Container::Glb, &GltfOptions::default()).is_err());
        let mut huge = m.clone();
        huge.positions[0] = [1e300, 0.0, 0.0];
        assert!(encode(&huge, &VALUES, Container::Glb, &GltfOptions::default()).is_err());
        assert!(encode(
            &Mesh::default(),
            &[],
            Container::Glb,
            &GltfOptions::default()
        )
        .is_err());
    }

    #[test]
    fn base64_round_trips_and_rejects_malformed_text() {
        for n in 0..10 {
            let bytes: Vec<u8> = (0..n).map(|k| (k * 37 + 5) as u8).collect();
            assert_eq!(
                decode_base64(encode_base64(&bytes).as_bytes()).unwrap(),
                bytes
            );
        }
        assert_eq!(encode_base64(b"Man"), "TWFu");
        assert_eq!(encode_base64(b"Ma"), "TWE=");
        assert_eq!(decode_base64(b"TWE"), None);
        assert_eq!(decode_base64(b"T==="), None);
        assert_eq!(decode_base64(b"TW!="), None);
    }

    /// The checker catches each rule we rely on: break one thing at a time.
    #[test]
    fn the_checker_rejects_each_broken_rule() {
        let good = encode(
            &quad(),
            &VALUES,
            Container::Embedded,
            &GltfOptions::default(),
        )
        .unwrap();
        let doc: Value = serde_json::from_slice(&good).unwrap();
        type Breakage = Box<dyn Fn(&mut Value)>;
        let breakages: Vec<(&str, Breakage)> = vec![
            (
                "asset.version",
                Box::new(|d| d["asset"]["version"] = json!("1.0")),
            ),
            (
                "min and max",
                Box::new(|d| {
                    d["accessors"][0].as_object_mut().unwrap().remove("min");
                }),
            ),
            (
                "max[0]",
                Box::new(|d| d["accessors"][0]["max"][0] = json!(8.0)),
            ),
            (
                "multiple of 4",
                Box::new(|d| d["bufferViews"][1]["byteOffset"] = json!(62)),
            ),
            (
                "run past",
                Box::new(|d| d["accessors"][1]["count"] = json!(6)),
            ),
            (
                "differs",
                Box::new(|d| {
                    d["accessors"][1]["count"] = json!(4);
                }),
            ),
            (
                "componentType",
                Box::new(|d| d["accessors"][0]["componentType"] = json!(5125)),
            ),
            (
                "is ≥ the vertex count",
                Box::new(|d| {
                    // Accessors 0..4 are the vertex attributes; indices 2 and 3 are then too large.
                    for a in 0..4 {
                        d["accessors"][a]["count"] = json!(2);
                    }
                }),
            ),
            (
                "byteLength",
                Box::new(|d| d["buffers"][0]["byteLength"] = json!(7)),
            ),
            (
                "target",
                Box::new(|d| d["bufferViews"][0]["target"] = json!(34963)),
            ),
            (
                "normalized must not",
                Box::new(|d| d["accessors"][0]["normalized"] = json!(true)),
            ),
            (
                "not an index",
                Box::new(|d| d["meshes"][0]["primitives"][0]["material"] = json!(3)),
            ),
            (
                "unknown attribute",
                Box::new(|d| {
                    d["meshes"][0]["primitives"][0]["attributes"]["AO"] = json!(4);
                }),
            ),
            (
                "without TEXCOORD_0",
                Box::new(|d| {
                    d["materials"][0]["occlusionTexture"] = json!({"index": 0});
                    d["textures"] = json!([{"source": 0}]);
                    d["images"] = json!([{"uri": "data:image/png;base64,iVBORw0KGgo="}]);
                }),
            ),
            (
                "is not a PNG",
                Box::new(|d| {
                    d["images"] = json!([{"uri": "data:image/png;base64,AAAA"}]);
                }),
            ),
        ];
        for (expect, breakage) in &breakages {
            let mut d = doc.clone();
            breakage(&mut d);
            let errors = validate(&serde_json::to_vec(&d).unwrap()).unwrap_err();
            assert!(
                errors.iter().any(|e| e.contains(expect)),
                "{expect:?} not among {errors:#?}"
            );
        }
    }

    #[test]
    fn the_checker_rejects_broken_glb_containers() {
        let good = encode(&quad(), &VALUES, Container::Glb, &GltfOptions::default()).unwrap();
        validate(&good).unwrap();
        let mut longer = good.clone();
        longer.extend_from_slice(&[0; 4]);
        assert!(validate(&longer).is_err(), "header length vs file length");
        let mut version = good.clone();
        version[4] = 1;
        assert!(validate(&version).is_err());
        let mut short_json = good.clone();
        short_json[12] = short_json[12].wrapping_sub(1);
        assert!(validate(&short_json).is_err());
        assert!(validate(&good[..good.len() - 4]).is_err());
        assert!(validate(b"glTF").is_err());
        assert!(validate(b"").is_err());
        // Garbage never panics.
        for k in 0..good.len().min(400) {
            let mut b = good.clone();
            b[k] ^= 0x5a;
            let _ = validate(&b);
            let _ = read_ao(&b);
        }
    }

    /// One triangle, `TEXCOORD_0` as normalized bytes (2-byte elements), in node 0.
    fn byte_uv_source() -> GltfSource {
        let mut bin: Vec<u8> = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        bin.extend([0, 0, 255, 0, 0, 255, 0, 0]);
        let document = json!({
            "asset": {"version": "2.0"},
            "nodes": [{"name": "only", "mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}}]}],
            "accessors": [
                {"bufferView": 0, "componentType": FLOAT, "type": "VEC3", "count": 3,
                 "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
                {"bufferView": 1, "componentType": UNSIGNED_BYTE, "normalized": true,
                 "type": "VEC2", "count": 3}
            ],
            "bufferViews": [
                {"buffer": 0, "byteLength": 36},
                {"buffer": 0, "byteOffset": 36, "byteLength": 6}
            ],
            "buffers": [{"byteLength": bin.len()}]
        });
        GltfSource {
            document,
            buffers: vec![Some(bin)],
            image_files: Vec::new(),
            instances: vec![PrimitiveInstance {
                node: Some(0),
                mesh: 0,
                primitive: 0,
                first_vertex: 0,
                vertex_count: 3,
            }],
        }
    }

    #[test]
    fn preserving_pads_two_byte_vertex_elements_to_a_stride_of_four() {
        let out = encode_preserving(&byte_uv_source(), &[0.25, 0.5, f32::NAN], Container::Glb)
            .expect("rebuilds");
        assert_eq!(validate(&out.bytes), Ok(()));
        let p = parse(&out.bytes, &mut Vec::new()).unwrap();
        let uv = p.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]
            .as_u64()
            .unwrap() as usize;
        let data = read_accessor(&p, uv).unwrap();
        assert_eq!(data.values, vec![0.0, 0.0, 255.0, 0.0, 0.0, 255.0]);
        assert_eq!(p.doc["bufferViews"][data.view]["byteStride"], json!(4));
        // NaN (an unused vertex) is written as open.
        assert_eq!(read_ao(&out.bytes).unwrap(), vec![0.25, 0.5, 1.0]);
    }

    #[test]
    fn preserving_refuses_values_of_the_wrong_length() {
        let e = encode_preserving(&byte_uv_source(), &[0.5; 2], Container::Glb).unwrap_err();
        assert!(e.contains("2 AO values for 3 vertices"), "{e}");
    }

    #[test]
    fn preserving_refuses_a_file_without_nodes() {
        let mut source = byte_uv_source();
        source.instances[0].node = None;
        let e = encode_preserving(&source, &[0.5; 3], Container::Glb).unwrap_err();
        assert!(e.contains("no nodes"), "{e}");
    }

    #[test]
    fn preserving_falls_back_when_the_result_would_be_invalid() {
        let mut source = byte_uv_source();
        // A declared max that the data does not have.
        source.document["accessors"][0]["max"] = json!([2.0, 1.0, 0.0]);
        let e = encode_preserving(&source, &[0.5; 3], Container::Glb).unwrap_err();
        assert!(e.contains("would not be valid glTF"), "{e}");
    }
}
