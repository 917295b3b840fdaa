//! Our own glTF file: the mesh (one scene, one node, one mesh, one triangle primitive, one
//! material) with its per-vertex AO, as `.glb` or self-contained `.gltf`; and the pieces the
//! preserving writer shares (the binary buffer builder, the AO attributes, packaging).
//!
//! Implements, of the Khronos glTF 2.0 specification: the GLB container's layout (§4.4),
//! buffers, buffer views and accessors (§3.6), meshes (§3.7.2), materials with
//! `occlusionTexture` (§3.9), and textures, images and samplers (§3.8).
//!
//! What is written:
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

use super::{Container, GltfOptions, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER};
use crate::mesh::gltf::accessors::{FLOAT, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT};
use crate::mesh::gltf::glb::{CHUNK_BIN, CHUNK_JSON, MAGIC as GLB_MAGIC};
use crate::mesh::normals::vertex_normals;
use crate::mesh::uv::uv_triangles;
use crate::mesh::Mesh;
use crate::output::{gray, write_atomic};
use base64::engine::general_purpose::STANDARD as BASE64;
use base64::Engine as _;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::io;
use std::path::Path;

const LINEAR: u32 = 9729;
const LINEAR_MIPMAP_LINEAR: u32 = 9987;

/// The `asset.generator` of every file we write.
pub(super) const GENERATOR: &str = concat!("obscura ", env!("CARGO_PKG_VERSION"));

pub(super) fn invalid(message: impl Into<String>) -> io::Error {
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

/// The binary buffer and the JSON arrays that point into it (also what the tests' glTF
/// documents are built with, `crate::testing::encode`).
#[derive(Default, Clone)]
pub(crate) struct Builder {
    pub(crate) bin: Vec<u8>,
    pub(crate) views: Vec<Value>,
    pub(crate) accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a new buffer view at a 4-byte aligned offset; returns its index.
    pub(crate) fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        pad(&mut self.bin, 0);
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    pub(crate) fn accessor(
        &mut self,
        view: usize,
        component_type: u32,
        kind: &str,
        count: usize,
    ) -> usize {
        self.accessors.push(json!({
            "bufferView": view, "componentType": component_type, "type": kind, "count": count
        }));
        self.accessors.len() - 1
    }

    /// Adds per-vertex AO `values` to `attributes` (each value is one output vertex's):
    /// `COLOR_0` when `color` (gray bytes `(g, g, g, 255)`, see [`gray`]), then `_AO` (float
    /// accessibility, NaN written as 1 = open, as glTF forbids NaN).
    pub(super) fn ao_attributes(
        &mut self,
        values: &[f32],
        color: bool,
        attributes: &mut Map<String, Value>,
    ) {
        let count = values.len();
        if color {
            let colors: Vec<u8> = values
                .iter()
                .flat_map(|&v| {
                    let g = gray(v);
                    [g, g, g, 255]
                })
                .collect();
            let v = self.view(&colors, Some(ARRAY_BUFFER));
            let a = self.accessor(v, UNSIGNED_BYTE, "VEC4", count);
            self.accessors[a]["normalized"] = json!(true);
            attributes.insert("COLOR_0".into(), json!(a));
        }
        let ao: Vec<u8> = values
            .iter()
            .map(|&a| if a.is_nan() { 1.0 } else { a.clamp(0.0, 1.0) })
            .flat_map(f32::to_le_bytes)
            .collect();
        let v = self.view(&ao, Some(ARRAY_BUFFER));
        attributes.insert(
            "_AO".into(),
            json!(self.accessor(v, FLOAT, "SCALAR", count)),
        );
    }

    /// Adds per-vertex bent normals (each one output vertex's) to `attributes` as
    /// `_BENT_NORMAL`, `VEC3` float; a vertex without one (NaN) as `(0, 0, 0)`.
    pub(super) fn bent_attribute(
        &mut self,
        bent: &[[f32; 3]],
        attributes: &mut Map<String, Value>,
    ) {
        let bytes: Vec<u8> = bent
            .iter()
            .map(|b| {
                if b.iter().all(|c| c.is_finite()) {
                    *b
                } else {
                    [0.0; 3]
                }
            })
            .flat_map(|b| b.into_iter().flat_map(f32::to_le_bytes))
            .collect();
        let v = self.view(&bytes, Some(ARRAY_BUFFER));
        attributes.insert(
            "_BENT_NORMAL".into(),
            json!(self.accessor(v, FLOAT, "VEC3", bent.len())),
        );
    }

    /// The one buffer of the file: in `.gltf` its bytes as a base64 `data:` URI.
    pub(super) fn buffer(&self, container: Container) -> Value {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if container == Container::Embedded {
            buffer["uri"] = json!(format!(
                "data:application/octet-stream;base64,{}",
                BASE64.encode(&self.bin)
            ));
        }
        buffer
    }
}

/// The file's bytes: the document as JSON, in `.glb` packed with the buffer's bytes `bin`.
pub(super) fn package(doc: &Value, bin: Vec<u8>, container: Container) -> io::Result<Vec<u8>> {
    let json = serde_json::to_vec(doc).map_err(io::Error::other)?;
    let bytes = match container {
        Container::Embedded => json,
        Container::Glb => glb(json, bin)?,
    };
    Ok(bytes)
}

pub(super) fn pad(bytes: &mut Vec<u8>, with: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(with);
    }
}

/// The little-endian bytes of `items`, component after component: the data of a float
/// accessor (`obscura::testing::encode::floats` for the tests).
pub fn floats<const N: usize>(items: &[[f32; N]]) -> Vec<u8> {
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
    check_encodable(mesh, values, options)?;
    let layout = layout(mesh);
    if layout.indices.is_empty() {
        return Err(invalid("the mesh has no triangles to write"));
    }
    let vertices = vertices(mesh, values, &layout)?;
    let mut b = Builder::default();
    let attributes = attributes(&mut b, &vertices, &layout, options);
    let indices = index_accessor(&mut b, &layout);
    let (material, image) = material(&mut b, options, container);
    pad(&mut b.bin, 0);
    let primitive = Primitive {
        attributes,
        indices,
        material,
        image,
    };
    let doc = document(primitive, &mut b, container, options);
    let bytes = package(&doc, b.bin, container)?;
    #[cfg(any(test, feature = "testing", debug_assertions))]
    super::sink::record(&bytes, container);
    Ok(bytes)
}

/// The checks on the inputs of [`encode`] that come before any work: the values and bent
/// normals match the vertices, and a texture has UVs to be mapped with.
fn check_encodable(mesh: &Mesh, values: &[f32], options: &GltfOptions<'_>) -> io::Result<()> {
    if values.len() != mesh.positions.len() {
        return Err(invalid(format!(
            "{} AO values for {} vertices",
            values.len(),
            mesh.positions.len()
        )));
    }
    if options
        .bent_normals
        .is_some_and(|b| b.len() != values.len())
    {
        return Err(invalid("bent normals of the wrong length"));
    }
    if options.occlusion_png.is_some() && mesh.corner_uvs.is_none() {
        return Err(invalid(
            "an occlusion texture needs texture coordinates on the mesh",
        ));
    }
    Ok(())
}

/// The per-vertex data written, one entry per output vertex (see [`Layout`]).
struct Vertices {
    /// Positions as f32, all finite.
    positions: Vec<[f32; 3]>,
    /// Unit normals, `(0, 0, 1)` where a vertex has none.
    normals: Vec<[f32; 3]>,
    /// The AO value of each output vertex's mesh vertex.
    values: Vec<f32>,
}

/// The output vertices' positions, normals and AO values, taken from their mesh vertices;
/// a position beyond the range of f32 is an error.
fn vertices(mesh: &Mesh, values: &[f32], layout: &Layout) -> io::Result<Vertices> {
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
    let vertex_normals = vertex_normals(&mesh.positions, &mesh.triangles);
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
    let values: Vec<f32> = (0..count).map(|k| values[src(k)]).collect();
    Ok(Vertices {
        positions,
        normals,
        values,
    })
}

/// The primitive's vertex attributes, each in its own view of `b`: `POSITION` (with its
/// bounds), `NORMAL`, `TEXCOORD_0` when there are UVs, the AO, and the bent normals when
/// `options` has them.
fn attributes(
    b: &mut Builder,
    vertices: &Vertices,
    layout: &Layout,
    options: &GltfOptions<'_>,
) -> Map<String, Value> {
    let count = layout.source.len();
    let positions = &vertices.positions;
    let mut attributes = Map::new();
    let v = b.view(&floats(positions), Some(ARRAY_BUFFER));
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
    let v = b.view(&floats(&vertices.normals), Some(ARRAY_BUFFER));
    attributes.insert("NORMAL".into(), json!(b.accessor(v, FLOAT, "VEC3", count)));
    if let Some(uvs) = &layout.uvs {
        let v = b.view(&floats(uvs), Some(ARRAY_BUFFER));
        attributes.insert(
            "TEXCOORD_0".into(),
            json!(b.accessor(v, FLOAT, "VEC2", count)),
        );
    }
    b.ao_attributes(
        &vertices.values,
        options.occlusion_png.is_none(),
        &mut attributes,
    );
    if let Some(bent) = options.bent_normals {
        let copies: Vec<[f32; 3]> = (0..count)
            .map(|k| bent[layout.source[k] as usize])
            .collect();
        b.bent_attribute(&copies, &mut attributes);
    }
    attributes
}

/// The indices' accessor (in a view of `b`): 16-bit when every index is below 65535 (the
/// largest value is reserved for primitive restart and not allowed in glTF), else 32-bit.
fn index_accessor(b: &mut Builder, layout: &Layout) -> usize {
    let (index_bytes, index_type): (Vec<u8>, u32) = if layout.source.len() < 65535 {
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
    b.accessor(v, index_type, "SCALAR", layout.indices.len())
}

/// The one material, and with an occlusion texture in `options` its image: in `.glb` a view
/// of `b`, in `.gltf` a `data:` URI.
fn material(
    b: &mut Builder,
    options: &GltfOptions<'_>,
    container: Container,
) -> (Value, Option<Value>) {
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
                "uri": format!("data:image/png;base64,{}", BASE64.encode(png)),
                "name": "ambient occlusion"
            }),
        });
    }
    (material, image)
}

/// The one primitive's parts that the document points to.
struct Primitive {
    /// Its vertex attributes.
    attributes: Map<String, Value>,
    /// Its indices' accessor.
    indices: usize,
    /// Its material.
    material: Value,
    /// The occlusion texture's image, when there is one.
    image: Option<Value>,
}

/// The glTF document: one scene, node, mesh and material around `primitive`, with the
/// accessors and views taken from `b` and its buffer; with an image, its sampler and texture.
fn document(
    primitive: Primitive,
    b: &mut Builder,
    container: Container,
    options: &GltfOptions<'_>,
) -> Value {
    let Primitive {
        attributes,
        indices,
        material,
        image,
    } = primitive;
    let name = options.name.unwrap_or("mesh");
    let buffer = b.buffer(container);
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": GENERATOR},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{
            "name": name,
            "primitives": [{"attributes": attributes, "indices": indices, "material": 0, "mode": 4}],
            "extras": {"obscura": if options.bent_normals.is_some() {
                "_AO (and COLOR_0 when present) = ambient occlusion as accessibility, 1 = open; _BENT_NORMAL = unit bent normal (mean unoccluded direction)"
            } else {
                "_AO (and COLOR_0 when present) = ambient occlusion as accessibility, 1 = open"
            }}
        }],
        "materials": [material],
        "accessors": std::mem::take(&mut b.accessors),
        "bufferViews": std::mem::take(&mut b.views),
        "buffers": [buffer],
    });
    if let Some(image) = image {
        doc["images"] = json!([image]);
        doc["samplers"] = json!([{
            "magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR,
            "wrapS": options.occlusion_wrap[0].gltf_code(),
            "wrapT": options.occlusion_wrap[1].gltf_code()
        }]);
        doc["textures"] = json!([{"sampler": 0, "source": 0}]);
    }
    doc
}

/// Packs JSON and binary data into a GLB container (§4.4): a 12-byte header, the JSON chunk
/// padded with spaces and the BIN chunk padded with zeros, each to a multiple of 4 bytes.
pub(super) fn glb(mut json: Vec<u8>, mut bin: Vec<u8>) -> io::Result<Vec<u8>> {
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
