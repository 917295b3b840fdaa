//! glTF 2.0 reader: the triangle geometry of a file's default scene, as one [`Mesh`].
//!
//! Implements the parts of the Khronos glTF 2.0 specification that define geometry: the GLB
//! container (§4.4), buffers, buffer views and accessors (§3.6), meshes and primitive topologies
//! (§3.7.2), and the node hierarchy with its transforms (§3.5). Written by hand with
//! `serde_json` rather than with the `gltf` crate so that every offset, length and index read
//! from the file is checked before it is used, errors name the element at fault, and nothing
//! beyond geometry (materials, images, animation, the extension zoo) is parsed at all.
//!
//! What is read:
//! - `.gltf` JSON whose buffers are `data:` URIs (base64; media type `application/octet-stream`,
//!   `application/gltf-buffer` or none) or relative file references (percent-decoded, resolved
//!   against the input's folder); `.glb` whose buffer 0 without a `uri` is the BIN chunk. Bytes
//!   that start with the GLB magic are read as GLB whatever the extension says.
//! - The default scene: `scene`, else scene 0, else (no scenes) every node that is no node's
//!   child, else (no nodes either) every mesh once, untransformed.
//! - Triangle primitives (modes 4 `TRIANGLES`, the default, 5 `TRIANGLE_STRIP`, 6
//!   `TRIANGLE_FAN`); points and lines are skipped, and so are primitives without `POSITION`.
//!   Positions are `VEC3` floats or, as `KHR_mesh_quantization` allows, (normalized) integers.
//!   Indices are unsigned bytes, shorts or ints; without them the primitive is `0..count`.
//!   One or two indices left over after the last whole `TRIANGLES` triangle are ignored.
//!
//! Vertex order (the output order): scene traversal order — depth-first, a node before its
//! children, children and scene roots in listed order, a mesh's primitives in listed order. Each
//! triangle primitive *instance* appends all of its `POSITION` vertices (a mesh used by two
//! nodes appears twice; skipped primitives add none), transformed by the node's world matrix,
//! after the vertices of earlier instances.
//! Nothing is welded. Each triangle becomes a 3-gon face; strip triangle `k` is
//! `(i_k, i_k+1, i_k+2)` for even `k` and `(i_k+1, i_k, i_k+2)` for odd `k`, fan triangle `k`
//! is `(i_0, i_k+1, i_k+2)` (cyclic rotations of the specification's forms, so the same
//! winding). Under a world matrix with a negative determinant the winding is reversed, as the
//! specification says, so that the faces keep their front sides. Triangles with a repeated
//! index are counted in `info.dropped_degenerate_triangles` and not added.
//!
//! Texture coordinates: when every triangle primitive read has a `TEXCOORD_0` (`VEC2` of
//! `FLOAT`, or of normalized `UNSIGNED_BYTE` / `UNSIGNED_SHORT`) with one value per vertex,
//! they become [`Mesh::corner_uvs`] (per corner, as they are: glTF's convention is the
//! mesh's). Otherwise, or when one cannot be read, `corner_uvs` is `None`; this never fails a
//! load, since vertex AO does not need them.
//!
//! Refused: buffer URIs that could leave the input's folder (absolute paths, `..`, any scheme
//! but `data:`, drive letters, backslashes, and, after resolving symbolic links, anything not
//! under the folder); sparse accessors and accessors without a buffer view; a node hierarchy
//! that is not a forest of trees (a cycle, a node with two parents, a root listed twice);
//! files that require Draco, meshopt or GPU-instancing extensions. Ignored: morph targets,
//! skins (the bind pose is read), and every other extension.
//!
//! [`parse_with_source`] also returns a [`GltfSource`]: which node, mesh and primitive each
//! range of vertices came from, the JSON document, and the buffers' and external images' bytes,
//! so that the file can be written back around per-vertex results.

use super::{LoadError, LoadErrorKind, LoadOptions, Location, Mesh};
use serde::Deserialize;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Parses a glTF 2.0 file (`binary` = GLB container) into the geometry of its default scene.
///
/// `path` names the file in errors, and its folder is where external buffers are looked up;
/// only files inside that folder are read. The vertex order is described in the module docs.
/// Limits: `options.max_vertices` and `options.max_triangles` are checked before the data of
/// a primitive is read, and every range is checked against the bytes actually present.
pub fn parse(
    bytes: &[u8],
    path: &Path,
    binary: bool,
    options: &LoadOptions,
) -> Result<Mesh, LoadError> {
    read(bytes, path, binary, options, false).map(|(mesh, _)| mesh)
}

/// Where each vertex of a loaded glTF [`Mesh`] came from, and the file's document and data,
/// so that a writer can rebuild the file around per-vertex results (see
/// [`crate::output::gltf::encode_preserving`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfSource {
    /// The whole JSON document, as it is in the file.
    pub document: serde_json::Value,
    /// Each buffer's bytes (exactly `byteLength` of them), `None` where it cannot be read.
    pub buffers: Vec<Option<Vec<u8>>>,
    /// Each image's bytes when it is an external file inside the input's folder (at most
    /// [`MAX_IMAGE_BYTES`]); `None` for images in a buffer view or a `data:` URI, and for
    /// those that cannot be read.
    pub image_files: Vec<Option<Vec<u8>>>,
    /// The triangle primitive instances read, in the order their vertices were appended.
    pub instances: Vec<PrimitiveInstance>,
}

/// One triangle primitive instance of a loaded glTF [`Mesh`]: its vertices are
/// `first_vertex..first_vertex + vertex_count` of the mesh, in the primitive's `POSITION`
/// order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrimitiveInstance {
    /// The node that placed it; `None` when the file has no nodes (every mesh once).
    pub node: Option<usize>,
    /// Index into the document's `meshes`.
    pub mesh: usize,
    /// Index into that mesh's `primitives`.
    pub primitive: usize,
    pub first_vertex: usize,
    pub vertex_count: usize,
}

/// External image files larger than this are not read into a [`GltfSource`].
pub const MAX_IMAGE_BYTES: u64 = 256 << 20;

/// [`parse`], plus the provenance of every vertex and the file's document and data. The
/// [`Mesh`] is the one [`parse`] returns. Buffers and images that cannot be read are `None`
/// in the source; they fail the load only when the geometry needs them.
pub fn parse_with_source(
    bytes: &[u8],
    path: &Path,
    binary: bool,
    options: &LoadOptions,
) -> Result<(Mesh, GltfSource), LoadError> {
    read(bytes, path, binary, options, true)
        .map(|(mesh, source)| (mesh, source.unwrap_or_default()))
}

fn read(
    bytes: &[u8],
    path: &Path,
    binary: bool,
    options: &LoadOptions,
    record: bool,
) -> Result<(Mesh, Option<GltfSource>), LoadError> {
    let glb = binary || bytes.starts_with(GLB_MAGIC);
    let (json, bin) = if glb {
        split_glb(bytes, path)?
    } else {
        (bytes, None)
    };
    let doc = parse_json(json, path, glb)?;
    check_required_extensions(&doc, path)?;

    let mut mesh = Mesh::default();
    mesh.info.format = if glb { "glb" } else { "gltf" }.to_string();
    let mut reader = Reader {
        path,
        options,
        buffers: Buffers {
            path,
            bin,
            loaded: doc.buffers.iter().map(|_| None).collect(),
        },
        doc: &doc,
        uvs: Some(Vec::new()),
        instances: Vec::new(),
    };
    for (node, mesh_index, world) in instances(&doc, path)? {
        reader.append_mesh(&mut mesh, node, mesh_index, &world)?;
    }
    mesh.corner_uvs = reader
        .uvs
        .take()
        .filter(|uvs| uvs.len() == mesh.positions.len() && !mesh.polygons.is_empty())
        .and_then(|uvs| {
            mesh.polygons
                .iter()
                .map(|&i| uvs.get(i as usize).copied())
                .collect()
        });
    if !record {
        return Ok((mesh, None));
    }
    let document = parse_document(json);
    let buffers = (0..doc.buffers.len())
        .map(|b| reader.buffers.get(&doc.buffers, b).ok().map(<[u8]>::to_vec))
        .collect();
    let image_files = array_of(&document, "images")
        .iter()
        .map(|image| {
            let uri = image.get("uri")?.as_str()?;
            if has_prefix_ignore_case(uri, "data:") {
                return None;
            }
            read_external(path, uri, MAX_IMAGE_BYTES + 1)
                .ok()
                .filter(|data| data.len() as u64 <= MAX_IMAGE_BYTES)
        })
        .collect();
    let source = GltfSource {
        document,
        buffers,
        image_files,
        instances: reader.instances,
    };
    Ok((mesh, Some(source)))
}

/// The JSON chunk as a generic value (it parsed as a [`Root`] already, so this succeeds).
fn parse_document(json: &[u8]) -> serde_json::Value {
    let json = json.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json);
    let end = json
        .iter()
        .rposition(|&b| !(b.is_ascii_whitespace() || b == 0))
        .map_or(0, |p| p + 1);
    serde_json::from_slice(json.get(..end).unwrap_or_default()).unwrap_or_default()
}

fn array_of<'v>(doc: &'v serde_json::Value, key: &str) -> &'v [serde_json::Value] {
    doc.get(key)
        .and_then(serde_json::Value::as_array)
        .map_or(&[], Vec::as_slice)
}

// ---------------------------------------------------------------------------------------------
// The JSON document: only the fields that define geometry. Every field has a default, so a
// missing one is an empty list or `None`; unknown fields are ignored.

#[derive(Deserialize, Default)]
#[serde(default, rename_all = "camelCase")]
struct Root {
    scene: Option<usize>,
    scenes: Vec<Scene>,
    nodes: Vec<Node>,
    meshes: Vec<MeshDef>,
    accessors: Vec<Accessor>,
    buffer_views: Vec<BufferView>,
    buffers: Vec<Buffer>,
    extensions_required: Vec<String>,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct Scene {
    nodes: Vec<usize>,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct Node {
    children: Vec<usize>,
    mesh: Option<usize>,
    matrix: Option<[f64; 16]>,
    translation: Option<[f64; 3]>,
    rotation: Option<[f64; 4]>,
    scale: Option<[f64; 3]>,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct MeshDef {
    primitives: Vec<Primitive>,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct Primitive {
    attributes: BTreeMap<String, usize>,
    indices: Option<usize>,
    mode: Option<u32>,
}

#[derive(Deserialize, Default)]
#[serde(default, rename_all = "camelCase")]
struct Accessor {
    buffer_view: Option<usize>,
    byte_offset: u64,
    component_type: u32,
    normalized: bool,
    count: u64,
    #[serde(rename = "type")]
    kind: String,
    sparse: Option<serde_json::Value>,
}

#[derive(Deserialize, Default)]
#[serde(default, rename_all = "camelCase")]
struct BufferView {
    buffer: usize,
    byte_offset: u64,
    byte_length: u64,
    byte_stride: Option<u64>,
}

#[derive(Deserialize, Default)]
#[serde(default, rename_all = "camelCase")]
struct Buffer {
    uri: Option<String>,
    byte_length: u64,
}

/// Read first, so that a glTF 1.0 file is named as such instead of failing on its layout.
#[derive(Deserialize, Default)]
#[serde(default)]
struct VersionProbe {
    asset: AssetProbe,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct AssetProbe {
    version: Option<serde_json::Value>,
}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// Deeper node hierarchies than this are refused (the walk is iterative, so this is a sanity
/// limit, not a stack guard).
const MAX_NODE_DEPTH: usize = 4096;

/// Extensions that change how geometry is stored; a file that requires one cannot be read
/// correctly without it.
const UNSUPPORTED_GEOMETRY_EXTENSIONS: &[&str] = &[
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
    "EXT_mesh_gpu_instancing",
];

const BYTE: u32 = 5120;
const UNSIGNED_BYTE: u32 = 5121;
const SHORT: u32 = 5122;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;
const FLOAT: u32 = 5126;

fn error(path: &Path, location: Option<Location>, kind: LoadErrorKind) -> LoadError {
    LoadError::new(path, location, kind)
}

fn at(what: &'static str, i: usize) -> Option<Location> {
    Some(Location::Element(what, i))
}

fn syntax(path: &Path, location: Option<Location>, message: String) -> LoadError {
    error(path, location, LoadErrorKind::Syntax(message))
}

// ---------------------------------------------------------------------------------------------
// Containers.

fn read_u32(bytes: &[u8], offset: usize) -> Option<u32> {
    let b = bytes.get(offset..offset.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB file into its JSON chunk and its BIN chunk (if any). Chunks of unknown types
/// are skipped, as the specification requires; the first BIN chunk after the JSON is used.
fn split_glb<'a>(bytes: &'a [u8], path: &Path) -> Result<(&'a [u8], Option<&'a [u8]>), LoadError> {
    if bytes.is_empty() {
        return Err(error(path, None, LoadErrorKind::Empty));
    }
    if !bytes.starts_with(GLB_MAGIC) {
        if GLB_MAGIC.starts_with(bytes) {
            return Err(error(
                path,
                Some(Location::Byte(0)),
                LoadErrorKind::Truncated,
            ));
        }
        return Err(error(
            path,
            Some(Location::Byte(0)),
            LoadErrorKind::WrongFormat(
                "the file does not start with the GLB magic \"glTF\"".into(),
            ),
        ));
    }
    let (Some(version), Some(length)) = (read_u32(bytes, 4), read_u32(bytes, 8)) else {
        return Err(error(
            path,
            Some(Location::Byte(4)),
            LoadErrorKind::Truncated,
        ));
    };
    if version != 2 {
        return Err(error(
            path,
            Some(Location::Byte(4)),
            LoadErrorKind::WrongFormat(format!("GLB version {version}; only version 2 is read")),
        ));
    }
    let length = length as usize;
    if length < 12 {
        return Err(error(
            path,
            Some(Location::Byte(8)),
            LoadErrorKind::WrongFormat(format!("GLB length {length} is smaller than its header")),
        ));
    }
    // Bytes after the announced length are not part of the container; fewer bytes are.
    let Some(file) = bytes.get(..length) else {
        return Err(error(
            path,
            Some(Location::Byte(8)),
            LoadErrorKind::Truncated,
        ));
    };

    let mut json: Option<&[u8]> = None;
    let mut bin: Option<&[u8]> = None;
    let mut offset = 12usize;
    while offset < file.len() {
        let (Some(chunk_length), Some(chunk_type)) =
            (read_u32(file, offset), read_u32(file, offset + 4))
        else {
            return Err(error(
                path,
                Some(Location::Byte(offset as u64)),
                LoadErrorKind::Truncated,
            ));
        };
        let start = offset + 8;
        let Some(data) = start
            .checked_add(chunk_length as usize)
            .and_then(|end| file.get(start..end))
        else {
            return Err(error(
                path,
                Some(Location::Byte(offset as u64)),
                LoadErrorKind::Truncated,
            ));
        };
        match (json.is_some(), chunk_type) {
            (false, CHUNK_JSON) => json = Some(data),
            (false, _) => {
                return Err(error(
                    path,
                    Some(Location::Byte(offset as u64)),
                    LoadErrorKind::WrongFormat("the first GLB chunk is not JSON".into()),
                ))
            }
            (true, CHUNK_BIN) if bin.is_none() => bin = Some(data),
            (true, _) => {}
        }
        offset = start + data.len();
    }
    match json {
        Some(json) => Ok((json, bin)),
        None => Err(error(
            path,
            Some(Location::Byte(12)),
            LoadErrorKind::Truncated,
        )),
    }
}

fn parse_json(json: &[u8], path: &Path, glb: bool) -> Result<Root, LoadError> {
    let json = json.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json);
    // GLB writers pad the JSON chunk with spaces; some (wrongly) with zeros.
    let end = json
        .iter()
        .rposition(|&b| !(b.is_ascii_whitespace() || b == 0))
        .map_or(0, |p| p + 1);
    let json = &json[..end];
    if json.is_empty() {
        return Err(error(path, None, LoadErrorKind::Empty));
    }
    let where_ = if glb { "GLB JSON chunk" } else { "glTF JSON" };
    let json_error = |e: serde_json::Error| {
        syntax(
            path,
            Some(Location::Line(e.line())),
            format!("invalid {where_}: {e}"),
        )
    };
    let probe: VersionProbe = serde_json::from_slice(json).map_err(json_error)?;
    if let Some(version) = probe.asset.version {
        let text = version.as_str().unwrap_or_default();
        if text.split('.').next() != Some("2") {
            return Err(error(
                path,
                None,
                LoadErrorKind::WrongFormat(format!(
                    "glTF asset version {version}; only glTF 2.x is read"
                )),
            ));
        }
    }
    serde_json::from_slice(json).map_err(json_error)
}

fn check_required_extensions(doc: &Root, path: &Path) -> Result<(), LoadError> {
    match doc
        .extensions_required
        .iter()
        .find(|e| UNSUPPORTED_GEOMETRY_EXTENSIONS.contains(&e.as_str()))
    {
        Some(e) => Err(error(
            path,
            None,
            LoadErrorKind::Other(format!(
                "the file requires the glTF extension {e}, which is not supported"
            )),
        )),
        None => Ok(()),
    }
}

// ---------------------------------------------------------------------------------------------
// The scene graph.

/// A 4×4 affine matrix, column-major as in glTF: element (row r, column c) is `m[4 * c + r]`.
type Matrix = [f64; 16];

const IDENTITY: Matrix = [
    1.0, 0.0, 0.0, 0.0, //
    0.0, 1.0, 0.0, 0.0, //
    0.0, 0.0, 1.0, 0.0, //
    0.0, 0.0, 0.0, 1.0,
];

fn multiply(a: &Matrix, b: &Matrix) -> Matrix {
    let mut m = [0.0; 16];
    for c in 0..4 {
        for r in 0..4 {
            m[4 * c + r] = (0..4).map(|k| a[4 * k + r] * b[4 * c + k]).sum();
        }
    }
    m
}

/// The node's local matrix: `matrix` if given, else translation · rotation · scale.
fn local_matrix(node: &Node) -> Matrix {
    if let Some(m) = node.matrix {
        return m;
    }
    let [tx, ty, tz] = node.translation.unwrap_or([0.0; 3]);
    let [sx, sy, sz] = node.scale.unwrap_or([1.0; 3]);
    let [mut x, mut y, mut z, mut w] = node.rotation.unwrap_or([0.0, 0.0, 0.0, 1.0]);
    // The specification requires unit quaternions; normalizing forgives exporters' rounding.
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    if norm > 0.0 && norm.is_finite() {
        (x, y, z, w) = (x / norm, y / norm, z / norm, w / norm);
    }
    let rotation = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let scale = [sx, sy, sz];
    let mut m = IDENTITY;
    for (r, row) in rotation.iter().enumerate() {
        for c in 0..3 {
            m[4 * c + r] = row[c] * scale[c];
        }
    }
    m[12] = tx;
    m[13] = ty;
    m[14] = tz;
    m
}

fn transform_point(m: &Matrix, p: [f64; 3]) -> [f64; 3] {
    [
        m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12],
        m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13],
        m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14],
    ]
}

/// Determinant of the upper-left 3×3 block: negative for a mirroring transform.
fn determinant3(m: &Matrix) -> f64 {
    m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2])
        + m[8] * (m[1] * m[6] - m[5] * m[2])
}

/// The mesh instances of the default scene in traversal order, with their world matrices.
fn instances(doc: &Root, path: &Path) -> Result<Vec<(Option<usize>, usize, Matrix)>, LoadError> {
    let roots: Vec<usize> = if let Some(s) = doc.scene {
        match doc.scenes.get(s) {
            Some(scene) => scene.nodes.clone(),
            None => {
                return Err(syntax(
                    path,
                    at("scene", s),
                    format!(
                        "the default scene {s} does not exist (the file has {} scenes)",
                        doc.scenes.len()
                    ),
                ))
            }
        }
    } else if let Some(scene) = doc.scenes.first() {
        scene.nodes.clone()
    } else if !doc.nodes.is_empty() {
        let mut has_parent = vec![false; doc.nodes.len()];
        for node in &doc.nodes {
            for &c in &node.children {
                if let Some(flag) = has_parent.get_mut(c) {
                    *flag = true;
                }
            }
        }
        (0..doc.nodes.len()).filter(|&n| !has_parent[n]).collect()
    } else {
        // No scene graph at all: every mesh once, where it stands.
        return Ok((0..doc.meshes.len()).map(|m| (None, m, IDENTITY)).collect());
    };

    // Iterative depth-first walk. Marking nodes as visited bounds the work by the number of
    // nodes and catches cycles, self-references, shared children and repeated roots alike
    // (the specification requires the hierarchy to be disjoint strict trees).
    let mut visited = vec![false; doc.nodes.len()];
    let mut out = Vec::new();
    let mut stack: Vec<(usize, Matrix, usize)> =
        roots.iter().rev().map(|&n| (n, IDENTITY, 0)).collect();
    while let Some((n, parent, depth)) = stack.pop() {
        let (Some(node), Some(seen)) = (doc.nodes.get(n), visited.get_mut(n)) else {
            return Err(syntax(
                path,
                at("node", n),
                format!(
                    "node {n} does not exist (the file has {} nodes)",
                    doc.nodes.len()
                ),
            ));
        };
        if *seen {
            return Err(syntax(
                path,
                at("node", n),
                format!(
                    "node {n} is reached twice: the node hierarchy has a cycle or a node with \
                     two parents"
                ),
            ));
        }
        *seen = true;
        if depth > MAX_NODE_DEPTH {
            return Err(error(
                path,
                at("node", n),
                LoadErrorKind::Other(format!(
                    "the node hierarchy is deeper than {MAX_NODE_DEPTH} levels"
                )),
            ));
        }
        let world = multiply(&parent, &local_matrix(node));
        if let Some(m) = node.mesh {
            if m >= doc.meshes.len() {
                return Err(syntax(
                    path,
                    at("node", n),
                    format!(
                        "node {n} uses mesh {m}, which does not exist (the file has {} meshes)",
                        doc.meshes.len()
                    ),
                ));
            }
            out.push((Some(n), m, world));
        }
        stack.extend(node.children.iter().rev().map(|&c| (c, world, depth + 1)));
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Buffers.

/// Buffer bytes, loaded on first use (a file's image buffers are never read).
struct Buffers<'a> {
    path: &'a Path,
    bin: Option<&'a [u8]>,
    loaded: Vec<Option<Cow<'a, [u8]>>>,
}

impl<'a> Buffers<'a> {
    /// Buffer `b`'s bytes, exactly `byteLength` of them.
    fn get(&mut self, defs: &[Buffer], b: usize) -> Result<&[u8], LoadError> {
        let path = self.path;
        let Some(def) = defs.get(b) else {
            return Err(syntax(
                path,
                at("buffer", b),
                format!(
                    "buffer {b} does not exist (the file has {} buffers)",
                    defs.len()
                ),
            ));
        };
        if matches!(self.loaded.get(b), Some(None)) {
            let mut data: Cow<'a, [u8]> = match (&def.uri, self.bin) {
                (None, Some(bin)) if b == 0 => Cow::Borrowed(bin),
                (None, _) => {
                    return Err(syntax(
                        path,
                        at("buffer", b),
                        format!("buffer {b} has no uri and is not the GLB's BIN chunk"),
                    ))
                }
                (Some(uri), _) if has_prefix_ignore_case(uri, "data:") => {
                    Cow::Owned(decode_data_uri(uri).map_err(|k| error(path, at("buffer", b), k))?)
                }
                (Some(uri), _) => Cow::Owned(
                    read_external(path, uri, def.byte_length)
                        .map_err(|k| error(path, at("buffer", b), k))?,
                ),
            };
            let Ok(length) = usize::try_from(def.byte_length) else {
                return Err(error(path, at("buffer", b), LoadErrorKind::Truncated));
            };
            if data.len() < length {
                return Err(error(path, at("buffer", b), LoadErrorKind::Truncated));
            }
            match &mut data {
                Cow::Borrowed(d) => *d = &d[..length],
                Cow::Owned(d) => d.truncate(length),
            }
            if let Some(slot) = self.loaded.get_mut(b) {
                *slot = Some(data);
            }
        }
        match self.loaded.get(b) {
            Some(Some(data)) => Ok(data),
            _ => {
                debug_assert!(false, "buffer cache out of step with the buffer list");
                Err(error(path, at("buffer", b), LoadErrorKind::Truncated))
            }
        }
    }
}

fn has_prefix_ignore_case(s: &str, prefix: &str) -> bool {
    s.len() >= prefix.len() && s.as_bytes()[..prefix.len()].eq_ignore_ascii_case(prefix.as_bytes())
}

/// Decodes a `data:[<media type>];base64,<data>` URI.
fn decode_data_uri(uri: &str) -> Result<Vec<u8>, LoadErrorKind> {
    let rest = &uri["data:".len()..];
    let Some((header, data)) = rest.split_once(',') else {
        return Err(LoadErrorKind::Syntax(
            "a data URI has no ',' before its data".into(),
        ));
    };
    let mut params = header.split(';');
    let media_type = params.next().unwrap_or_default().trim();
    if !(media_type.is_empty()
        || media_type.eq_ignore_ascii_case("application/octet-stream")
        || media_type.eq_ignore_ascii_case("application/gltf-buffer"))
    {
        return Err(LoadErrorKind::Other(format!(
            "a buffer's data URI has media type {media_type:?}, not application/octet-stream \
             or application/gltf-buffer"
        )));
    }
    if !params.any(|p| p.trim().eq_ignore_ascii_case("base64")) {
        return Err(LoadErrorKind::Other(
            "only base64 data URIs are supported for buffers".into(),
        ));
    }
    decode_base64(data.as_bytes())
        .ok_or_else(|| LoadErrorKind::Syntax("a data URI holds invalid base64".into()))
}

/// Standard (and URL-safe) base64, with or without `=` padding; `None` if malformed.
fn decode_base64(text: &[u8]) -> Option<Vec<u8>> {
    let mut text = text;
    for _ in 0..2 {
        text = text.strip_suffix(b"=").unwrap_or(text);
    }
    if text.len() % 4 == 1 {
        return None;
    }
    let mut out = Vec::with_capacity(text.len() / 4 * 3 + 2);
    let (mut acc, mut bits) = (0u32, 0u32);
    for &c in text {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// Resolves a relative buffer URI against the input's folder, refusing anything that could
/// name a file outside it. The textual checks run on both the raw and the percent-decoded
/// form; the canonical-path check then catches symbolic links that lead out.
fn resolve_uri(input: &Path, uri: &str) -> Result<PathBuf, LoadErrorKind> {
    let unsafe_uri = || LoadErrorKind::UnsafeUri(uri.to_string());
    // A query or fragment is not part of the path.
    let raw = uri.split(['?', '#']).next().unwrap_or_default();
    let looks_unsafe = |s: &str| {
        s.starts_with('/')
            || s.contains('\\')
            || s.contains(':') // schemes (http:, file:), drive letters, NTFS streams
            || s.contains('\0')
            || s.split('/').any(|segment| segment == "..")
    };
    if looks_unsafe(raw) {
        return Err(unsafe_uri());
    }
    let decoded = percent_decode(raw)?;
    if looks_unsafe(&decoded) {
        return Err(unsafe_uri());
    }
    // No URI holds control characters (RFC 3986), and a newline in the file name would break
    // the one-line error that names it (fuzz input gltf/crash-0f421266).
    if decoded.chars().any(char::is_control) {
        return Err(LoadErrorKind::Syntax(format!(
            "buffer URI {uri:?} contains a control character"
        )));
    }
    if decoded.split('/').all(|s| s.is_empty() || s == ".") {
        return Err(LoadErrorKind::Syntax(format!(
            "buffer URI {uri:?} names no file"
        )));
    }
    let folder = match input.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut file = folder.clone();
    for segment in decoded.split('/').filter(|s| !s.is_empty() && *s != ".") {
        file.push(segment);
    }
    let canonical_folder = folder
        .canonicalize()
        .map_err(|e| LoadErrorKind::Io(format!("{}: {e}", folder.display())))?;
    let canonical_file = file
        .canonicalize()
        .map_err(|e| LoadErrorKind::Io(format!("buffer file {}: {e}", file.display())))?;
    if !canonical_file.starts_with(&canonical_folder) {
        return Err(unsafe_uri());
    }
    Ok(canonical_file)
}

fn percent_decode(s: &str) -> Result<String, LoadErrorKind> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while let Some(&b) = bytes.get(i) {
        if b == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            match hex {
                Some(v) => out.push(v),
                None => {
                    return Err(LoadErrorKind::Syntax(format!(
                        "buffer URI {s:?} has a malformed %-escape"
                    )))
                }
            }
            i += 3;
        } else {
            out.push(b);
            i += 1;
        }
    }
    String::from_utf8(out)
        .map_err(|_| LoadErrorKind::Syntax(format!("buffer URI {s:?} is not UTF-8 once decoded")))
}

/// Reads at most `byte_length` bytes of an external buffer file (the length check is the
/// caller's). Never reads more than that, whatever the file's size.
fn read_external(input: &Path, uri: &str, byte_length: u64) -> Result<Vec<u8>, LoadErrorKind> {
    let file = resolve_uri(input, uri)?;
    let io = |e: std::io::Error| LoadErrorKind::Io(format!("buffer file {}: {e}", file.display()));
    let handle = std::fs::File::open(&file).map_err(io)?;
    let mut data = Vec::new();
    handle
        .take(byte_length)
        .read_to_end(&mut data)
        .map_err(io)?;
    Ok(data)
}

// ---------------------------------------------------------------------------------------------
// Accessors and primitives.

/// The checked bytes of an accessor: element `k` starts at `k * stride` in `data`.
struct Elements<'b> {
    data: &'b [u8],
    stride: usize,
    count: usize,
    size: usize,
    component_type: u32,
    normalized: bool,
}

impl Elements<'_> {
    fn element(&self, k: usize) -> Option<&[u8]> {
        let start = k.checked_mul(self.stride)?;
        self.data.get(start..start.checked_add(self.size)?)
    }
}

/// Bytes of one component of a glTF `componentType` (shared with the glTF writer).
pub(crate) fn component_size(component_type: u32) -> Option<usize> {
    match component_type {
        BYTE | UNSIGNED_BYTE => Some(1),
        SHORT | UNSIGNED_SHORT => Some(2),
        UNSIGNED_INT | FLOAT => Some(4),
        _ => None,
    }
}

/// Components of a glTF accessor `type` (shared with the glTF writer).
pub(crate) fn component_count(kind: &str) -> Option<usize> {
    match kind {
        "SCALAR" => Some(1),
        "VEC2" => Some(2),
        "VEC3" => Some(3),
        "VEC4" | "MAT2" => Some(4),
        "MAT3" => Some(9),
        "MAT4" => Some(16),
        _ => None,
    }
}

/// One component as a float, with glTF's normalized-integer rules (§3.11).
fn read_component(bytes: &[u8], component_type: u32, normalized: bool) -> f64 {
    let b = |i: usize| bytes.get(i).copied().unwrap_or(0);
    match (component_type, normalized) {
        (FLOAT, _) => f64::from(f32::from_le_bytes([b(0), b(1), b(2), b(3)])),
        (BYTE, false) => f64::from(b(0) as i8),
        (BYTE, true) => (f64::from(b(0) as i8) / 127.0).max(-1.0),
        (UNSIGNED_BYTE, false) => f64::from(b(0)),
        (UNSIGNED_BYTE, true) => f64::from(b(0)) / 255.0,
        (SHORT, false) => f64::from(i16::from_le_bytes([b(0), b(1)])),
        (SHORT, true) => (f64::from(i16::from_le_bytes([b(0), b(1)])) / 32767.0).max(-1.0),
        (UNSIGNED_SHORT, false) => f64::from(u16::from_le_bytes([b(0), b(1)])),
        (UNSIGNED_SHORT, true) => f64::from(u16::from_le_bytes([b(0), b(1)])) / 65535.0,
        _ => {
            debug_assert!(false, "component type {component_type} was not validated");
            f64::NAN
        }
    }
}

struct Reader<'a> {
    path: &'a Path,
    options: &'a LoadOptions,
    doc: &'a Root,
    buffers: Buffers<'a>,
    /// `TEXCOORD_0` of every vertex read so far, or `None` once a primitive had none.
    uvs: Option<Vec<[f32; 2]>>,
    /// The triangle primitive instances read so far.
    instances: Vec<PrimitiveInstance>,
}

impl<'a> Reader<'a> {
    fn append_mesh(
        &mut self,
        mesh: &mut Mesh,
        node: Option<usize>,
        m: usize,
        world: &Matrix,
    ) -> Result<(), LoadError> {
        let Some(def) = self.doc.meshes.get(m) else {
            debug_assert!(false, "mesh index was checked in the walk");
            return Err(syntax(
                self.path,
                at("mesh", m),
                format!("mesh {m} does not exist"),
            ));
        };
        for (p, primitive) in def.primitives.iter().enumerate() {
            let first_vertex = mesh.positions.len();
            if self.append_primitive(mesh, m, p, primitive, world)? {
                self.instances.push(PrimitiveInstance {
                    node,
                    mesh: m,
                    primitive: p,
                    first_vertex,
                    vertex_count: mesh.positions.len() - first_vertex,
                });
            }
        }
        Ok(())
    }

    fn append_primitive(
        &mut self,
        mesh: &mut Mesh,
        m: usize,
        p: usize,
        primitive: &Primitive,
        world: &Matrix,
    ) -> Result<bool, LoadError> {
        let path = self.path;
        let mode = primitive.mode.unwrap_or(4);
        match mode {
            0..=3 => return Ok(false), // points, lines, line loops, line strips
            4..=6 => {}
            _ => {
                return Err(syntax(
                    path,
                    at("mesh", m),
                    format!("primitive {p} has unknown mode {mode}"),
                ))
            }
        }
        let Some(&position_accessor) = primitive.attributes.get("POSITION") else {
            return Ok(false);
        };

        // Positions: check the limits, then read and transform.
        let base = mesh.positions.len();
        let count = self.accessor(position_accessor)?.count;
        let limit = self.options.max_vertices.min(u32::MAX as usize);
        let total = usize::try_from(count)
            .ok()
            .and_then(|c| c.checked_add(base))
            .filter(|&t| t <= limit);
        if total.is_none() {
            return Err(error(
                path,
                at("accessor", position_accessor),
                LoadErrorKind::TooLarge {
                    what: "vertices",
                    count: count.saturating_add(base as u64),
                    limit: limit as u64,
                },
            ));
        }
        let vertex_count = self.read_positions(position_accessor, world, &mut mesh.positions)?;
        debug_assert_eq!(mesh.positions.len(), base + vertex_count);
        if let Some(mut uvs) = self.uvs.take() {
            if self.read_uvs(primitive, vertex_count, &mut uvs).is_some() {
                self.uvs = Some(uvs);
            }
        }

        let indices: Vec<u32> = match primitive.indices {
            Some(a) => self.read_indices(a, vertex_count)?,
            // vertex_count ≤ u32::MAX was checked with the vertex limit above.
            None => (0..vertex_count as u32).collect(),
        };
        let n = indices.len();
        let triangle_count = match mode {
            4 => n / 3,
            _ => n.saturating_sub(2),
        };
        let triangle_total = mesh.triangles.len() as u64 + triangle_count as u64;
        if triangle_total > self.options.max_triangles as u64 {
            return Err(error(
                path,
                at("mesh", m),
                LoadErrorKind::TooLarge {
                    what: "triangles",
                    count: triangle_total,
                    limit: self.options.max_triangles as u64,
                },
            ));
        }

        let flip = determinant3(world) < 0.0;
        let base = base as u32;
        let idx = |k: usize| indices.get(k).copied().unwrap_or(0);
        for k in 0..triangle_count {
            let [a, b, c] = match mode {
                4 => [idx(3 * k), idx(3 * k + 1), idx(3 * k + 2)],
                5 if k % 2 == 0 => [idx(k), idx(k + 1), idx(k + 2)],
                5 => [idx(k + 1), idx(k), idx(k + 2)],
                _ => [idx(0), idx(k + 1), idx(k + 2)],
            };
            if a == b || b == c || a == c {
                mesh.info.dropped_degenerate_triangles += 1;
                continue;
            }
            let (b, c) = if flip { (c, b) } else { (b, c) };
            mesh.push_polygon(&[base + a, base + b, base + c]);
        }
        Ok(true)
    }

    fn accessor(&self, i: usize) -> Result<&'a Accessor, LoadError> {
        self.doc.accessors.get(i).ok_or_else(|| {
            syntax(
                self.path,
                at("accessor", i),
                format!(
                    "accessor {i} does not exist (the file has {} accessors)",
                    self.doc.accessors.len()
                ),
            )
        })
    }

    /// Checks accessor `i`'s whole byte range against its buffer view and buffer, and returns
    /// the bytes it covers.
    fn elements(&mut self, i: usize) -> Result<Elements<'_>, LoadError> {
        let path = self.path;
        let doc = self.doc;
        let accessor = self.accessor(i)?;
        let here = at("accessor", i);
        if accessor.sparse.is_some() {
            return Err(error(
                path,
                here,
                LoadErrorKind::Other("sparse accessors are not supported".into()),
            ));
        }
        let Some(v) = accessor.buffer_view else {
            return Err(error(
                path,
                here,
                LoadErrorKind::Other(
                    "accessors without a bufferView (all zeros) are not supported".into(),
                ),
            ));
        };
        let (Some(component), Some(components)) = (
            component_size(accessor.component_type),
            component_count(&accessor.kind),
        ) else {
            return Err(syntax(
                path,
                here,
                format!(
                    "accessor {i} has unknown componentType {} or type {:?}",
                    accessor.component_type, accessor.kind
                ),
            ));
        };
        let size = component * components;
        let Some(view) = doc.buffer_views.get(v) else {
            return Err(syntax(
                path,
                here,
                format!(
                    "accessor {i} uses bufferView {v}, which does not exist (the file has {})",
                    doc.buffer_views.len()
                ),
            ));
        };
        let data = self.buffers.get(&doc.buffers, view.buffer)?;
        let buffer_length = data.len() as u64;

        let view_here = at("bufferView", v);
        let view_end = view.byte_offset.checked_add(view.byte_length);
        if view_end.is_none_or(|end| end > buffer_length) {
            return Err(syntax(
                path,
                view_here,
                format!(
                    "bufferView {v} (offset {}, length {}) runs past the end of buffer {} \
                     ({buffer_length} bytes)",
                    view.byte_offset, view.byte_length, view.buffer
                ),
            ));
        }
        let stride = view.byte_stride.unwrap_or(size as u64);
        if stride < size as u64 {
            return Err(syntax(
                path,
                view_here,
                format!("bufferView {v} has byteStride {stride}, less than accessor {i}'s element size {size}"),
            ));
        }
        // Bytes the accessor spans: (count − 1) strides and one element.
        let span = match accessor.count {
            0 => Some(0),
            c => (c - 1)
                .checked_mul(stride)
                .and_then(|s| s.checked_add(size as u64)),
        };
        let end = span.and_then(|s| s.checked_add(accessor.byte_offset));
        let Some(end) = end.filter(|&e| e <= view.byte_length) else {
            return Err(syntax(
                path,
                here,
                format!(
                    "accessor {i} ({} elements of {size} bytes, stride {stride}, offset {}) runs \
                     past the end of bufferView {v} ({} bytes)",
                    accessor.count, accessor.byte_offset, view.byte_length
                ),
            ));
        };
        // All of these are ≤ buffer_length = data.len(), so they fit in usize.
        let start = (view.byte_offset + accessor.byte_offset) as usize;
        let end = (view.byte_offset + end) as usize;
        let Some(bytes) = data.get(start..end) else {
            debug_assert!(false, "checked accessor range is outside its buffer");
            return Err(error(path, here, LoadErrorKind::Truncated));
        };
        Ok(Elements {
            data: bytes,
            stride: stride as usize,
            count: accessor.count as usize,
            size,
            component_type: accessor.component_type,
            normalized: accessor.normalized,
        })
    }

    /// Appends accessor `i`'s positions, transformed by `world`; returns how many.
    fn read_positions(
        &mut self,
        i: usize,
        world: &Matrix,
        out: &mut Vec<[f64; 3]>,
    ) -> Result<usize, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        let quantized = matches!(
            accessor.component_type,
            BYTE | UNSIGNED_BYTE | SHORT | UNSIGNED_SHORT
        );
        if accessor.kind != "VEC3" || !(accessor.component_type == FLOAT || quantized) {
            return Err(syntax(
                path,
                at("accessor", i),
                format!(
                    "POSITION accessor {i} is {:?} of componentType {}; expected VEC3 of FLOAT \
                     (or of integers, per KHR_mesh_quantization)",
                    accessor.kind, accessor.component_type
                ),
            ));
        }
        let elements = self.elements(i)?;
        let component = elements.size / 3;
        out.reserve(elements.count);
        for k in 0..elements.count {
            let Some(e) = elements.element(k) else {
                debug_assert!(false, "checked accessor element {k} is out of range");
                return Err(error(path, at("accessor", i), LoadErrorKind::Truncated));
            };
            let c = |axis: usize| {
                let b = e.get(axis * component..).unwrap_or_default();
                read_component(b, elements.component_type, elements.normalized)
            };
            let p = transform_point(world, [c(0), c(1), c(2)]);
            if !p.iter().all(|x| x.is_finite()) {
                return Err(error(path, at("accessor", i), LoadErrorKind::NonFinite));
            }
            out.push(p);
        }
        Ok(elements.count)
    }

    /// Appends the primitive's `TEXCOORD_0` (one per vertex) to `out`; `None` if it has none or
    /// it cannot be read (`out` is then abandoned by the caller).
    fn read_uvs(
        &mut self,
        primitive: &Primitive,
        vertex_count: usize,
        out: &mut Vec<[f32; 2]>,
    ) -> Option<()> {
        let &i = primitive.attributes.get("TEXCOORD_0")?;
        let accessor = self.accessor(i).ok()?;
        let readable = match accessor.component_type {
            FLOAT => true,
            UNSIGNED_BYTE | UNSIGNED_SHORT => accessor.normalized,
            _ => false,
        };
        if accessor.kind != "VEC2" || !readable || accessor.count != vertex_count as u64 {
            return None;
        }
        let elements = self.elements(i).ok()?;
        let component = elements.size / 2;
        out.reserve(elements.count);
        for k in 0..elements.count {
            let e = elements.element(k)?;
            let c = |axis: usize| {
                let b = e.get(axis * component..).unwrap_or_default();
                read_component(b, elements.component_type, elements.normalized) as f32
            };
            let uv = [c(0), c(1)];
            if !uv.iter().all(|x| x.is_finite()) {
                return None;
            }
            out.push(uv);
        }
        Some(())
    }

    /// Reads index accessor `i`, checking every index against `vertex_count`.
    fn read_indices(&mut self, i: usize, vertex_count: usize) -> Result<Vec<u32>, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        if accessor.kind != "SCALAR"
            || !matches!(
                accessor.component_type,
                UNSIGNED_BYTE | UNSIGNED_SHORT | UNSIGNED_INT
            )
        {
            return Err(syntax(
                path,
                at("accessor", i),
                format!(
                    "index accessor {i} is {:?} of componentType {}; expected SCALAR of \
                     UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                    accessor.kind, accessor.component_type
                ),
            ));
        }
        let elements = self.elements(i)?;
        let mut out = Vec::with_capacity(elements.count);
        for k in 0..elements.count {
            let Some(e) = elements.element(k) else {
                debug_assert!(false, "checked accessor element {k} is out of range");
                return Err(error(path, at("accessor", i), LoadErrorKind::Truncated));
            };
            let index = match e {
                [a] => u32::from(*a),
                [a, b] => u32::from(u16::from_le_bytes([*a, *b])),
                [a, b, c, d] => u32::from_le_bytes([*a, *b, *c, *d]),
                _ => u32::MAX,
            };
            if index as usize >= vertex_count {
                return Err(error(
                    path,
                    at("accessor", i),
                    LoadErrorKind::IndexOutOfRange {
                        index: i64::from(index),
                        vertices: vertex_count,
                    },
                ));
            }
            out.push(index);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{load, load_bytes, Format};
    use proptest::prelude::*;
    use serde_json::{json, Value};

    // -----------------------------------------------------------------------------------------
    // A glTF document built in code: one binary buffer and the JSON arrays that point into it.

    #[derive(Default, Clone)]
    struct Doc {
        bin: Vec<u8>,
        views: Vec<Value>,
        accessors: Vec<Value>,
        meshes: Vec<Value>,
        nodes: Vec<Value>,
        scenes: Vec<Value>,
        scene: Option<usize>,
    }

    impl Doc {
        /// Appends bytes as a new buffer view (4-byte aligned); returns its index.
        fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
            while !self.bin.len().is_multiple_of(4) {
                self.bin.push(0);
            }
            let mut v =
                json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
            if let Some(s) = stride {
                v["byteStride"] = json!(s);
            }
            self.bin.extend_from_slice(bytes);
            self.views.push(v);
            self.views.len() - 1
        }

        fn accessor(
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

        fn positions(&mut self, ps: &[[f32; 3]]) -> usize {
            let bytes: Vec<u8> = ps.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
            let v = self.view(&bytes, None);
            self.accessor(v, FLOAT, "VEC3", ps.len())
        }

        fn indices(&mut self, is: &[u32], component_type: u32) -> usize {
            let bytes: Vec<u8> = match component_type {
                UNSIGNED_BYTE => is.iter().map(|&i| i as u8).collect(),
                UNSIGNED_SHORT => is.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
                _ => is.iter().flat_map(|&i| i.to_le_bytes()).collect(),
            };
            let v = self.view(&bytes, None);
            self.accessor(v, component_type, "SCALAR", is.len())
        }

        fn mesh(&mut self, primitives: Value) -> usize {
            self.meshes.push(json!({ "primitives": primitives }));
            self.meshes.len() - 1
        }

        /// A mesh with one primitive of `mode` over these positions and 16-bit indices.
        fn indexed_mesh(&mut self, ps: &[[f32; 3]], is: &[u32], mode: u32) -> usize {
            let p = self.positions(ps);
            let i = self.indices(is, UNSIGNED_SHORT);
            self.mesh(json!([{"attributes": {"POSITION": p}, "indices": i, "mode": mode}]))
        }

        fn node(&mut self, node: Value) -> usize {
            self.nodes.push(node);
            self.nodes.len() - 1
        }

        /// The JSON with buffer 0 at `uri` (`None`: the GLB BIN chunk).
        fn json(&self, uri: Option<&str>) -> Value {
            let mut buffer = json!({"byteLength": self.bin.len()});
            if let Some(u) = uri {
                buffer["uri"] = json!(u);
            }
            let mut doc = json!({
                "asset": {"version": "2.0"},
                "buffers": [buffer],
                "bufferViews": self.views,
                "accessors": self.accessors,
                "meshes": self.meshes,
                "nodes": self.nodes,
                "scenes": self.scenes,
            });
            if let Some(s) = self.scene {
                doc["scene"] = json!(s);
            }
            doc
        }

        fn data_uri_json(&self) -> Value {
            self.json(Some(&format!(
                "data:application/octet-stream;base64,{}",
                encode_base64(&self.bin)
            )))
        }

        fn glb(&self) -> Vec<u8> {
            glb(&self.json(None), &self.bin)
        }
    }

    /// A quad (two triangles) at z = 0, in one node of scene 0.
    fn quad_doc() -> Doc {
        let mut d = Doc::default();
        let m = d.indexed_mesh(&QUAD, &[0, 1, 2, 0, 2, 3], 4);
        let n = d.node(json!({"mesh": m}));
        d.scenes.push(json!({"nodes": [n]}));
        d
    }

    const QUAD: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];

    fn glb(json: &Value, bin: &[u8]) -> Vec<u8> {
        let mut text = serde_json::to_vec(json).unwrap();
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let mut bin = bin.to_vec();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + text.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(GLB_MAGIC);
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(text.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        out.extend_from_slice(&text);
        if !bin.is_empty() {
            out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
            out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
            out.extend_from_slice(&bin);
        }
        out
    }

    fn encode_base64(bytes: &[u8]) -> String {
        crate::output::gltf::encode_base64(bytes)
    }

    fn parse_glb(bytes: &[u8]) -> Result<Mesh, LoadError> {
        parse(bytes, Path::new("mem.glb"), true, &LoadOptions::default())
    }

    fn parse_doc(d: &Doc) -> Result<Mesh, LoadError> {
        parse_glb(&d.glb())
    }

    fn parse_json_value(json: &Value) -> Result<Mesh, LoadError> {
        let text = serde_json::to_vec(json).unwrap();
        parse(&text, Path::new("mem.gltf"), false, &LoadOptions::default())
    }

    fn source_of(d: &Doc) -> (Mesh, GltfSource) {
        parse_with_source(
            &d.glb(),
            Path::new("mem.glb"),
            true,
            &LoadOptions::default(),
        )
        .expect("the document loads")
    }

    #[test]
    fn source_lists_each_instance_of_a_shared_mesh_with_its_node_and_vertex_range() {
        let mut d = Doc::default();
        let m = d.indexed_mesh(&QUAD, &[0, 1, 2, 0, 2, 3], 4);
        let a = d.node(json!({"mesh": m}));
        let b = d.node(json!({"mesh": m, "translation": [0.0, 0.0, 2.0]}));
        let root = d.node(json!({"children": [b, a]}));
        d.scenes.push(json!({"nodes": [root]}));
        let (mesh, source) = source_of(&d);
        let instance = |node, first_vertex| PrimitiveInstance {
            node: Some(node),
            mesh: m,
            primitive: 0,
            first_vertex,
            vertex_count: 4,
        };
        // Traversal order: root's children as listed, b then a.
        assert_eq!(source.instances, vec![instance(b, 0), instance(a, 4)]);
        assert_eq!(mesh.positions.len(), 8);
        assert_eq!(mesh.positions[0][2], 2.0);
    }

    #[test]
    fn source_does_not_change_the_loaded_mesh() {
        let d = quad_doc();
        let (mesh, source) = source_of(&d);
        assert_eq!(mesh, parse_doc(&d).unwrap());
        assert_eq!(source.buffers, vec![Some(d.bin.clone())]);
        assert_eq!(source.document["meshes"], d.json(None)["meshes"]);
    }

    #[test]
    fn source_skips_line_primitives_and_has_no_node_without_a_scene_graph() {
        let mut d = Doc::default();
        let p = d.positions(&QUAD);
        let i = d.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
        d.mesh(json!([
            {"attributes": {"POSITION": p}, "mode": 1},
            {"attributes": {"POSITION": p}, "indices": i}
        ]));
        let (_, source) = source_of(&d);
        assert_eq!(
            source.instances,
            vec![PrimitiveInstance {
                node: None,
                mesh: 0,
                primitive: 1,
                first_vertex: 0,
                vertex_count: 4
            }]
        );
    }

    fn kind(r: Result<Mesh, LoadError>) -> LoadErrorKind {
        r.expect_err("expected a load error").kind
    }

    fn assert_close(a: [f64; 3], b: [f64; 3]) {
        let d = (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max);
        assert!(d < 1e-9, "{a:?} != {b:?}");
    }

    // -----------------------------------------------------------------------------------------
    // Containers and buffers.

    #[test]
    fn external_bin_quad_loads_through_the_dispatcher() {
        let dir = tempfile::tempdir().unwrap();
        let d = quad_doc();
        std::fs::write(dir.path().join("quad.bin"), &d.bin).unwrap();
        let path = dir.path().join("quad.gltf");
        std::fs::write(
            &path,
            serde_json::to_vec(&d.json(Some("quad.bin"))).unwrap(),
        )
        .unwrap();
        let m = load(&path, &LoadOptions::default()).unwrap();
        assert_eq!(m.info.format, "gltf");
        assert_eq!(m.positions.len(), 4);
        assert_close(m.positions[2], [1.0, 1.0, 0.0]);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.face_count(), 2);
        assert_eq!(m.face(1), &[0, 2, 3]);
    }

    #[test]
    fn percent_encoded_uri_in_a_subfolder_is_resolved() {
        let dir = tempfile::tempdir().unwrap();
        let d = quad_doc();
        std::fs::create_dir(dir.path().join("sub dir")).unwrap();
        std::fs::write(dir.path().join("sub dir/my mesh.bin"), &d.bin).unwrap();
        let path = dir.path().join("quad.gltf");
        let text = serde_json::to_vec(&d.json(Some("./sub%20dir/my%20mesh.bin"))).unwrap();
        let m = parse(&text, &path, false, &LoadOptions::default()).unwrap();
        assert_eq!(m.triangles.len(), 2);
    }

    #[test]
    fn data_uri_buffers_load_with_both_media_types() {
        let d = quad_doc();
        for media in ["application/octet-stream", "application/gltf-buffer", ""] {
            let uri = format!("data:{media};base64,{}", encode_base64(&d.bin));
            let m = parse_json_value(&d.json(Some(&uri))).unwrap();
            assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]], "{media}");
            assert_eq!(m.info.format, "gltf");
        }
    }

    #[test]
    fn data_uri_with_other_media_type_or_bad_base64_is_refused() {
        let d = quad_doc();
        let uri = format!("data:image/png;base64,{}", encode_base64(&d.bin));
        assert!(matches!(
            kind(parse_json_value(&d.json(Some(&uri)))),
            LoadErrorKind::Other(_)
        ));
        let uri = "data:application/octet-stream;base64,AA*A";
        let e = parse_json_value(&d.json(Some(uri))).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)));
        assert_eq!(e.location, Some(Location::Element("buffer", 0)));
    }

    #[test]
    fn base64_decodes_with_and_without_padding() {
        assert_eq!(decode_base64(b"TWFu").unwrap(), b"Man");
        assert_eq!(decode_base64(b"TWE=").unwrap(), b"Ma");
        assert_eq!(decode_base64(b"TWE").unwrap(), b"Ma");
        assert_eq!(decode_base64(b"TQ==").unwrap(), b"M");
        assert_eq!(decode_base64(b"").unwrap(), b"");
        assert_eq!(decode_base64(b"T"), None);
        assert_eq!(decode_base64(b"TW E"), None);
        let all: Vec<u8> = (0..=255).collect();
        assert_eq!(decode_base64(encode_base64(&all).as_bytes()).unwrap(), all);
    }

    #[test]
    fn glb_quad_loads_through_the_dispatcher() {
        let d = quad_doc();
        let m = load_bytes(
            &d.glb(),
            Format::Glb,
            Path::new("q.glb"),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.info.format, "glb");
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn glb_bytes_under_a_gltf_name_are_read_as_glb() {
        let m = parse(
            &quad_doc().glb(),
            Path::new("q.gltf"),
            false,
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.info.format, "glb");
        assert_eq!(m.triangles.len(), 2);
    }

    #[test]
    fn glb_with_unknown_chunk_before_bin_and_zero_padded_json_loads() {
        let d = quad_doc();
        let mut text = serde_json::to_vec(&d.json(None)).unwrap();
        while !text.len().is_multiple_of(4) {
            text.push(0);
        }
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes()); // patched below
        for (kind, data) in [
            (CHUNK_JSON, &text),
            (0x1234_5678, &vec![7u8; 8]),
            (CHUNK_BIN, &d.bin),
        ] {
            out.extend_from_slice(&(data.len() as u32).to_le_bytes());
            out.extend_from_slice(&kind.to_le_bytes());
            out.extend_from_slice(data);
        }
        let total = out.len() as u32;
        out[8..12].copy_from_slice(&total.to_le_bytes());
        assert_eq!(parse_glb(&out).unwrap().triangles.len(), 2);
    }

    #[test]
    fn glb_with_wrong_magic_or_version_is_wrong_format() {
        let mut bytes = quad_doc().glb();
        bytes[0] = b'x';
        assert!(matches!(
            kind(parse_glb(&bytes)),
            LoadErrorKind::WrongFormat(_)
        ));
        let mut bytes = quad_doc().glb();
        bytes[4] = 1;
        let e = parse_glb(&bytes).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::WrongFormat(_)));
        assert_eq!(e.location, Some(Location::Byte(4)));
        assert_eq!(kind(parse_glb(b"")), LoadErrorKind::Empty);
        assert_eq!(kind(parse_glb(b"glT")), LoadErrorKind::Truncated);
    }

    #[test]
    fn glb_lengths_past_the_file_are_truncated() {
        let good = quad_doc().glb();
        // Header length larger than the file.
        let mut bytes = good.clone();
        bytes[8..12].copy_from_slice(&(good.len() as u32 + 4).to_le_bytes());
        assert_eq!(kind(parse_glb(&bytes)), LoadErrorKind::Truncated);
        // JSON chunk length past the file.
        let mut bytes = good.clone();
        bytes[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse_glb(&bytes).unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::Truncated);
        assert_eq!(e.location, Some(Location::Byte(12)));
        // Cut inside the BIN chunk (header length adjusted to match).
        let mut bytes = good[..good.len() - 4].to_vec();
        let n = bytes.len() as u32;
        bytes[8..12].copy_from_slice(&n.to_le_bytes());
        assert_eq!(kind(parse_glb(&bytes)), LoadErrorKind::Truncated);
        // Header only: no JSON chunk.
        let mut bytes = good[..12].to_vec();
        bytes[8..12].copy_from_slice(&12u32.to_le_bytes());
        assert_eq!(kind(parse_glb(&bytes)), LoadErrorKind::Truncated);
        // Header length below the header's own size.
        let mut bytes = good.clone();
        bytes[8..12].copy_from_slice(&8u32.to_le_bytes());
        assert!(matches!(
            kind(parse_glb(&bytes)),
            LoadErrorKind::WrongFormat(_)
        ));
    }

    #[test]
    fn glb_whose_first_chunk_is_bin_is_wrong_format() {
        let mut bytes = quad_doc().glb();
        bytes[16..20].copy_from_slice(&CHUNK_BIN.to_le_bytes());
        assert!(matches!(
            kind(parse_glb(&bytes)),
            LoadErrorKind::WrongFormat(_)
        ));
    }

    #[test]
    fn buffer_without_uri_outside_glb_is_refused() {
        let d = quad_doc();
        let e = parse_json_value(&d.json(None)).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)));
        assert_eq!(e.location, Some(Location::Element("buffer", 0)));
    }

    #[test]
    fn unsafe_uris_are_refused_before_any_file_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let inner = dir.path().join("in");
        std::fs::create_dir(&inner).unwrap();
        let d = quad_doc();
        // A real file one level up, so that a resolver which followed ".." would succeed.
        std::fs::write(dir.path().join("x.bin"), &d.bin).unwrap();
        std::fs::create_dir(inner.join("sub")).unwrap();
        let path = inner.join("m.gltf");
        for uri in [
            "../x.bin",
            "/etc/passwd",
            "file:///x",
            "http://x",
            "https://example.com/x.bin",
            "C:\\x.bin",
            "C:/x.bin",
            "sub\\x.bin",
            "sub/../../x.bin",
            "sub/../x.bin",
            "%2e%2e/x.bin",
            "sub/%2E%2E/%2e%2e/x.bin",
            "%2Fetc/passwd",
            "C%3A/x.bin",
            "sub%5C..%5Cx.bin",
            "//server/share/x.bin",
        ] {
            let text = serde_json::to_vec(&d.json(Some(uri))).unwrap();
            let e = parse(&text, &path, false, &LoadOptions::default()).unwrap_err();
            assert_eq!(e.kind, LoadErrorKind::UnsafeUri(uri.to_string()), "{uri}");
            assert_eq!(e.location, Some(Location::Element("buffer", 0)));
        }
    }

    #[test]
    fn fuzz_gltf_crash_0f421266_control_characters_in_a_buffer_uri_give_a_one_line_error() {
        // The fuzz input named an external buffer whose URI held a JSON-escaped newline; the
        // "cannot read" error then printed the file name, newline and all, on two lines.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.gltf");
        let d = quad_doc();
        for uri in [
            "AA\nAA.bin",
            "a%0Ab.bin",
            "tab\there.bin",
            "bell%07.bin",
            "del\u{7f}.bin",
        ] {
            let text = serde_json::to_vec(&d.json(Some(uri))).unwrap();
            let e = parse(&text, &path, false, &LoadOptions::default()).unwrap_err();
            assert_eq!(
                e.kind,
                LoadErrorKind::Syntax(format!("buffer URI {uri:?} contains a control character")),
                "{uri:?}"
            );
            assert_eq!(e.location, Some(Location::Element("buffer", 0)));
            let line = e.to_string();
            assert!(!line.contains('\n') && !line.contains('\t'), "{line:?}");
        }
    }

    #[test]
    fn fuzz_accessor_type_with_a_newline_is_quoted_in_the_error() {
        // Accessor types are file text: the errors that name them must stay on one line.
        let mut d = quad_doc();
        d.accessors[0]["type"] = json!("VEC3\nX");
        let e = parse_json_value(&d.data_uri_json()).unwrap_err();
        assert!(e.to_string().contains("\"VEC3\\nX\""), "{e}");
        assert!(!e.to_string().contains('\n'));
        let mut d = quad_doc();
        d.accessors[1]["type"] = json!("SCALAR\n");
        let e = parse_json_value(&d.data_uri_json()).unwrap_err();
        assert!(!e.to_string().contains('\n'), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn symlink_leading_out_of_the_folder_is_unsafe() {
        let dir = tempfile::tempdir().unwrap();
        let inner = dir.path().join("in");
        std::fs::create_dir(&inner).unwrap();
        let d = quad_doc();
        std::fs::write(dir.path().join("outside.bin"), &d.bin).unwrap();
        std::os::unix::fs::symlink(dir.path().join("outside.bin"), inner.join("x.bin")).unwrap();
        let text = serde_json::to_vec(&d.json(Some("x.bin"))).unwrap();
        let e = parse(&text, &inner.join("m.gltf"), false, &LoadOptions::default()).unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::UnsafeUri("x.bin".into()));
    }

    #[test]
    fn missing_buffer_file_is_io_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let d = quad_doc();
        let text = serde_json::to_vec(&d.json(Some("missing.bin"))).unwrap();
        let e = parse(
            &text,
            &dir.path().join("m.gltf"),
            false,
            &LoadOptions::default(),
        )
        .unwrap_err();
        match &e.kind {
            LoadErrorKind::Io(m) => assert!(m.contains("missing.bin"), "{m}"),
            k => panic!("expected Io, got {k:?}"),
        }
        assert_eq!(e.location, Some(Location::Element("buffer", 0)));
    }

    #[test]
    fn buffer_shorter_than_its_byte_length_is_truncated() {
        // GLB: BIN chunk shorter than buffer 0's byteLength.
        let d = quad_doc();
        let mut json = d.json(None);
        json["buffers"][0]["byteLength"] = json!(d.bin.len() + 100);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::Truncated);
        assert_eq!(e.location, Some(Location::Element("buffer", 0)));
        // External file shorter than byteLength.
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("q.bin"), &d.bin[..d.bin.len() - 1]).unwrap();
        let text = serde_json::to_vec(&d.json(Some("q.bin"))).unwrap();
        let e = parse(
            &text,
            &dir.path().join("q.gltf"),
            false,
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::Truncated);
    }

    #[test]
    fn buffer_view_past_its_buffer_is_refused() {
        let d = quad_doc();
        let mut json = d.json(None);
        json["bufferViews"][1]["byteLength"] = json!(1000);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{e}");
        assert_eq!(e.location, Some(Location::Element("bufferView", 1)));
        json["bufferViews"][1]["byteLength"] = json!(12);
        json["bufferViews"][1]["byteOffset"] = json!(u64::MAX - 4);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("bufferView", 1)));
    }

    #[test]
    fn accessor_past_its_buffer_view_is_refused() {
        let d = quad_doc();
        for (accessor, field, value) in [
            (0, "count", json!(5)),
            (0, "byteOffset", json!(4)),
            (1, "count", json!(7)),
            (1, "count", json!(u64::MAX)), // (count − 1) · stride overflows
            (1, "byteOffset", json!(u64::MAX)),
        ] {
            let mut json = d.json(None);
            json["accessors"][accessor][field] = value;
            let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
            assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{field}: {e}");
            assert_eq!(e.location, Some(Location::Element("accessor", accessor)));
        }
    }

    #[test]
    fn byte_stride_smaller_than_an_element_is_refused() {
        let d = quad_doc();
        let mut json = d.json(None);
        json["bufferViews"][0]["byteStride"] = json!(8);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("bufferView", 0)));
    }

    #[test]
    fn index_out_of_range_names_the_index_accessor() {
        let mut d = Doc::default();
        let m = d.indexed_mesh(&QUAD[..3], &[0, 1, 3], 4);
        let n = d.node(json!({"mesh": m}));
        d.scenes.push(json!({"nodes": [n]}));
        let e = parse_doc(&d).unwrap_err();
        assert_eq!(
            e.kind,
            LoadErrorKind::IndexOutOfRange {
                index: 3,
                vertices: 3
            }
        );
        assert_eq!(e.location, Some(Location::Element("accessor", 1)));
    }

    #[test]
    fn vertex_and_triangle_limits_are_enforced_before_reading() {
        let bytes = quad_doc().glb();
        let opts = LoadOptions {
            max_vertices: 3,
            ..LoadOptions::default()
        };
        let e = parse(&bytes, Path::new("q.glb"), true, &opts).unwrap_err();
        assert_eq!(
            e.kind,
            LoadErrorKind::TooLarge {
                what: "vertices",
                count: 4,
                limit: 3
            }
        );
        let opts = LoadOptions {
            max_triangles: 1,
            ..LoadOptions::default()
        };
        let e = parse(&bytes, Path::new("q.glb"), true, &opts).unwrap_err();
        assert_eq!(
            e.kind,
            LoadErrorKind::TooLarge {
                what: "triangles",
                count: 2,
                limit: 1
            }
        );
        // The limits count across primitive instances.
        let mut d = quad_doc();
        let n = d.node(json!({"mesh": 0}));
        d.scenes[0] = json!({"nodes": [0, n]});
        let opts = LoadOptions {
            max_vertices: 7,
            ..LoadOptions::default()
        };
        let e = parse(&d.glb(), Path::new("q.glb"), true, &opts).unwrap_err();
        assert_eq!(
            e.kind,
            LoadErrorKind::TooLarge {
                what: "vertices",
                count: 8,
                limit: 7
            }
        );
    }

    #[test]
    fn non_finite_positions_are_refused() {
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut d = Doc::default();
            let mut ps = QUAD;
            ps[2][1] = bad;
            let m = d.indexed_mesh(&ps, &[0, 1, 2], 4);
            let n = d.node(json!({"mesh": m}));
            d.scenes.push(json!({"nodes": [n]}));
            let e = parse_doc(&d).unwrap_err();
            assert_eq!(e.kind, LoadErrorKind::NonFinite);
            assert_eq!(e.location, Some(Location::Element("accessor", 0)));
        }
        // Finite in the file, overflowing once transformed.
        let mut d = quad_doc();
        d.nodes[0]["scale"] = json!([1e300, 1e300, 1e300]);
        let mut ps = QUAD;
        ps[1][0] = f32::MAX;
        d.bin[12..16].copy_from_slice(&ps[1][0].to_le_bytes());
        assert_eq!(kind(parse_doc(&d)), LoadErrorKind::NonFinite);
    }

    #[test]
    fn bad_json_is_syntax_with_its_line() {
        let text = b"{\n  \"asset\": {\"version\": \"2.0\"},\n  \"meshes\": [,]\n}";
        let e = parse(text, Path::new("b.gltf"), false, &LoadOptions::default()).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)));
        assert_eq!(e.location, Some(Location::Line(3)));
        // A wrongly typed field is a syntax error too.
        let text = b"{\"accessors\": [{\"count\": -1}]}";
        let e = parse(text, Path::new("b.gltf"), false, &LoadOptions::default()).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)));
        assert_eq!(
            kind(parse(
                b"  \n",
                Path::new("b.gltf"),
                false,
                &LoadOptions::default()
            )),
            LoadErrorKind::Empty
        );
    }

    #[test]
    fn gltf_1_is_wrong_format() {
        let text = br#"{"asset": {"version": "1.0"}, "meshes": {"m": {}}}"#;
        assert!(matches!(
            kind(parse(
                text,
                Path::new("old.gltf"),
                false,
                &LoadOptions::default()
            )),
            LoadErrorKind::WrongFormat(_)
        ));
    }

    #[test]
    fn required_compression_extension_is_refused() {
        let d = quad_doc();
        let mut json = d.data_uri_json();
        json["extensionsRequired"] = json!(["KHR_materials_unlit", "KHR_draco_mesh_compression"]);
        match kind(parse_json_value(&json)) {
            LoadErrorKind::Other(m) => assert!(m.contains("KHR_draco_mesh_compression"), "{m}"),
            k => panic!("expected Other, got {k:?}"),
        }
        // Extensions that do not touch geometry are fine.
        json["extensionsRequired"] = json!(["KHR_materials_unlit"]);
        assert_eq!(parse_json_value(&json).unwrap().triangles.len(), 2);
    }

    #[test]
    fn sparse_accessor_is_refused_clearly() {
        let d = quad_doc();
        let mut json = d.json(None);
        json["accessors"][0]["sparse"] = json!({"count": 1});
        match kind(parse_glb(&glb(&json, &d.bin))) {
            LoadErrorKind::Other(m) => assert!(m.contains("sparse accessors are not supported")),
            k => panic!("expected Other, got {k:?}"),
        }
    }

    #[test]
    fn wrong_accessor_types_are_refused() {
        let d = quad_doc();
        let mut json = d.json(None);
        json["accessors"][0]["type"] = json!("VEC2");
        assert!(matches!(
            kind(parse_glb(&glb(&json, &d.bin))),
            LoadErrorKind::Syntax(_)
        ));
        let mut json = d.json(None);
        json["accessors"][1]["componentType"] = json!(FLOAT);
        assert!(matches!(
            kind(parse_glb(&glb(&json, &d.bin))),
            LoadErrorKind::Syntax(_)
        ));
        let mut json = d.json(None);
        json["accessors"][0]["bufferView"] = json!(99);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("accessor", 0)));
        let mut json = d.json(None);
        json["meshes"][0]["primitives"][0]["indices"] = json!(99);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("accessor", 99)));
    }

    #[test]
    fn accessor_without_buffer_view_is_refused() {
        let d = quad_doc();
        let mut json = d.json(None);
        json["accessors"][0]
            .as_object_mut()
            .unwrap()
            .remove("bufferView");
        assert!(matches!(
            kind(parse_glb(&glb(&json, &d.bin))),
            LoadErrorKind::Other(_)
        ));
    }

    // -----------------------------------------------------------------------------------------
    // Scene graph and transforms.

    #[test]
    fn trs_composes_scale_then_rotation_then_translation_down_the_hierarchy() {
        let mut d = Doc::default();
        let m = d.indexed_mesh(
            &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            &[0, 1, 2],
            4,
        );
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let child = d.node(json!({
            "mesh": m,
            "translation": [1.0, 2.0, 3.0],
            "rotation": [0.0, 0.0, h, h], // 90° about +z
            "scale": [2.0, 3.0, 4.0],
        }));
        let root = d.node(json!({"translation": [10.0, 0.0, 0.0], "children": [child]}));
        d.scenes.push(json!({"nodes": [root]}));
        let mesh = parse_doc(&d).unwrap();
        // (1,0,0) → scale (2,0,0) → rotate (0,2,0) → translate (1,4,3) → parent (11,4,3).
        assert_close(mesh.positions[0], [11.0, 4.0, 3.0]);
        // (0,1,0) → (0,3,0) → (−3,0,0) → (−2,2,3) → (8,2,3).
        assert_close(mesh.positions[1], [8.0, 2.0, 3.0]);
        // (0,0,1) → (0,0,4) → (0,0,4) → (1,2,7) → (11,2,7).
        assert_close(mesh.positions[2], [11.0, 2.0, 7.0]);
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn matrix_is_column_major_and_overrides_trs() {
        let mut d = Doc::default();
        let m = d.indexed_mesh(
            &[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            &[0, 1, 2],
            4,
        );
        // Columns: x' = x + 2y, y' = y, z' = z, translated by (5, 6, 7).
        d.node(json!({
            "mesh": m,
            "matrix": [1.0, 0.0, 0.0, 0.0,  2.0, 1.0, 0.0, 0.0,  0.0, 0.0, 1.0, 0.0,  5.0, 6.0, 7.0, 1.0],
            "translation": [100.0, 100.0, 100.0],
        }));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_close(mesh.positions[0], [7.0, 7.0, 7.0]);
        assert_close(mesh.positions[1], [6.0, 6.0, 7.0]);
        assert_close(mesh.positions[2], [5.0, 6.0, 8.0]);
    }

    #[test]
    fn unnormalized_rotation_quaternion_is_normalized() {
        let mut d = quad_doc();
        d.nodes[0]["rotation"] = json!([0.0, 0.0, 2.0, 2.0]);
        let mesh = parse_doc(&d).unwrap();
        assert_close(mesh.positions[1], [0.0, 1.0, 0.0]);
    }

    #[test]
    fn mirroring_transform_reverses_the_winding() {
        let mut d = quad_doc();
        d.nodes[0]["scale"] = json!([-1.0, 1.0, 1.0]);
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 2, 1], [0, 3, 2]]);
        assert_close(mesh.positions[1], [-1.0, 0.0, 0.0]);
    }

    #[test]
    fn meshes_and_primitives_concatenate_in_traversal_order() {
        let mut d = Doc::default();
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let a = d.indexed_mesh(&tri, &[0, 1, 2], 4);
        // Mesh b: two primitives (a triangle and the quad).
        let p0 = d.positions(&tri);
        let i0 = d.indices(&[2, 1, 0], UNSIGNED_BYTE);
        let p1 = d.positions(&QUAD);
        let i1 = d.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_INT);
        let b = d.mesh(json!([
            {"attributes": {"POSITION": p0}, "indices": i0},
            {"attributes": {"POSITION": p1}, "indices": i1},
        ]));
        // Scene roots [r1, r0]; r1 has children [c_late, c_early] listed in that order.
        let r0 = d.node(json!({"mesh": a, "translation": [0.0, 0.0, 1.0]}));
        let c_late = d.node(json!({"mesh": a, "translation": [0.0, 0.0, 3.0]}));
        let c_early = d.node(json!({"mesh": b, "translation": [0.0, 0.0, 2.0]}));
        let r1 = d.node(json!({"children": [c_late, c_early]}));
        d.scenes.push(json!({"nodes": [r1, r0]}));
        let mesh = parse_doc(&d).unwrap();
        // Order: c_late (a, z=3), c_early (b: tri then quad, z=2), r0 (a, z=1).
        assert_eq!(mesh.positions.len(), 3 + 3 + 4 + 3);
        let z: Vec<f64> = mesh.positions.iter().map(|p| p[2]).collect();
        assert_eq!(
            z,
            [3.0, 3.0, 3.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
        );
        assert_eq!(
            mesh.triangles,
            vec![[0, 1, 2], [5, 4, 3], [6, 7, 8], [6, 8, 9], [10, 11, 12]]
        );
        assert_eq!(mesh.face_count(), 5);
    }

    #[test]
    fn strips_alternate_winding() {
        let mut d = Doc::default();
        let ps: Vec<[f32; 3]> = (0..5).map(|k| [k as f32, (k % 2) as f32, 0.0]).collect();
        let m = d.indexed_mesh(&ps, &[0, 1, 2, 3, 4], 5);
        d.node(json!({"mesh": m}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]);
        // All three face the same way (+z or −z consistently).
        let normal_z = |t: [u32; 3]| {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        };
        let signs: Vec<bool> = mesh.triangles.iter().map(|&t| normal_z(t) > 0.0).collect();
        assert!(signs.iter().all(|&s| s == signs[0]), "{signs:?}");
    }

    #[test]
    fn fans_share_the_first_index() {
        let mut d = Doc::default();
        let ps: Vec<[f32; 3]> = (0..5).map(|k| [k as f32, (k * k) as f32, 0.0]).collect();
        let m = d.indexed_mesh(&ps, &[4, 0, 1, 2, 3], 6);
        d.node(json!({"mesh": m}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.triangles, vec![[4, 0, 1], [4, 1, 2], [4, 2, 3]]);
    }

    #[test]
    fn non_indexed_primitives_use_vertex_order() {
        let mut d = Doc::default();
        let ps: Vec<[f32; 3]> = (0..7).map(|k| [k as f32, (k % 3) as f32, 0.0]).collect();
        let p = d.positions(&ps);
        let s = d.positions(&ps[..4]);
        // Default mode (absent) is TRIANGLES; the 7th vertex is a leftover.
        d.mesh(
            json!([{"attributes": {"POSITION": p}}, {"attributes": {"POSITION": s}, "mode": 5}]),
        );
        d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.positions.len(), 11);
        assert_eq!(
            mesh.triangles,
            vec![[0, 1, 2], [3, 4, 5], [7, 8, 9], [9, 8, 10]]
        );
    }

    #[test]
    fn interleaved_positions_honour_byte_stride_and_offset() {
        let mut d = Doc::default();
        // Each vertex: a normal (garbage) then the position, 24 bytes.
        let mut bytes = Vec::new();
        for p in QUAD {
            for c in [9.0f32, 9.0, 9.0].iter().chain(p.iter()) {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        let v = d.view(&bytes, Some(24));
        let p = d.accessor(v, FLOAT, "VEC3", 4);
        d.accessors[p]["byteOffset"] = json!(12);
        let i = d.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
        d.mesh(json!([{"attributes": {"POSITION": p, "NORMAL": p}, "indices": i}]));
        d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        for (got, want) in mesh.positions.iter().zip(QUAD) {
            assert_close(*got, want.map(f64::from));
        }
        // One more element would read past the view: (4 − 1)·24 + 12 + 12 = 96 = its length.
        d.accessors[p]["count"] = json!(5);
        assert_eq!(
            parse_doc(&d).unwrap_err().location,
            Some(Location::Element("accessor", p))
        );
    }

    #[test]
    fn quantized_positions_follow_the_normalization_rules() {
        let mut d = Doc::default();
        let mut bytes = Vec::new();
        for p in [[0u16, 0, 0], [65535, 0, 0], [0, 65535, 0]] {
            for c in p {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
            bytes.extend_from_slice(&[0, 0]); // each element padded to 4-byte alignment
        }
        let v = d.view(&bytes, Some(8));
        let p = d.accessor(v, UNSIGNED_SHORT, "VEC3", 3);
        d.accessors[p]["normalized"] = json!(true);
        let sb: Vec<u8> = [[-127i8, 0, 0, 0], [127, 0, 0, 0], [0, 2, 0, 0]]
            .iter()
            .flatten()
            .map(|&b| b as u8)
            .collect();
        let v2 = d.view(&sb, Some(4));
        let q = d.accessor(v2, BYTE, "VEC3", 3);
        d.mesh(json!([{"attributes": {"POSITION": p}}, {"attributes": {"POSITION": q}}]));
        d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_close(mesh.positions[1], [1.0, 0.0, 0.0]);
        assert_close(mesh.positions[2], [0.0, 1.0, 0.0]);
        // Non-normalized bytes are plain integers.
        assert_close(mesh.positions[3], [-127.0, 0.0, 0.0]);
        assert_close(mesh.positions[5], [0.0, 2.0, 0.0]);
    }

    /// The quad of [`quad_doc`] with a `TEXCOORD_0` accessor of the given component type.
    fn quad_with_uvs(component_type: u32, normalized: bool) -> Doc {
        let uv = [[0.0f32, 0.0], [1.0, 0.0], [1.0, 0.5], [0.0, 0.25]];
        let mut d = Doc::default();
        let bytes: Vec<u8> = match component_type {
            FLOAT => uv.iter().flatten().flat_map(|c| c.to_le_bytes()).collect(),
            UNSIGNED_SHORT => uv
                .iter()
                .flatten()
                .flat_map(|&c| ((c * 65535.0).round() as u16).to_le_bytes())
                .collect(),
            // Bytes: each VEC2 padded to 4 (vertex attributes are 4-byte aligned).
            _ => uv
                .iter()
                .flat_map(|c| {
                    [
                        (c[0] * 255.0).round() as u8,
                        (c[1] * 255.0).round() as u8,
                        0,
                        0,
                    ]
                })
                .collect(),
        };
        let stride = (component_type == UNSIGNED_BYTE).then_some(4);
        let v = d.view(&bytes, stride);
        let t = d.accessor(v, component_type, "VEC2", 4);
        if normalized {
            d.accessors[t]["normalized"] = json!(true);
        }
        let p = d.positions(&QUAD);
        let i = d.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
        d.mesh(json!([{"attributes": {"POSITION": p, "TEXCOORD_0": t}, "indices": i}]));
        let n = d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [n]}));
        d
    }

    #[test]
    fn texcoord_0_becomes_corner_uvs_for_float_and_normalized_integers() {
        for (ct, tol) in [(FLOAT, 0.0), (UNSIGNED_SHORT, 1e-4), (UNSIGNED_BYTE, 3e-3)] {
            let mesh = parse_doc(&quad_with_uvs(ct, true)).unwrap();
            let uvs = mesh.corner_uvs.clone().expect("corner uvs");
            mesh.validate().unwrap();
            let expect = [
                [0.0f32, 0.0],
                [1.0, 0.0],
                [1.0, 0.5],
                [0.0, 0.0],
                [1.0, 0.5],
                [0.0, 0.25],
            ];
            assert_eq!(uvs.len(), 6);
            for (a, b) in uvs.iter().zip(expect) {
                assert!(
                    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol,
                    "{ct}: {a:?} vs {b:?}"
                );
            }
        }
    }

    #[test]
    fn uvs_follow_their_vertices_when_a_mirror_reverses_the_winding() {
        let mut d = quad_with_uvs(FLOAT, false);
        d.nodes[0]["scale"] = json!([-1.0, 1.0, 1.0]);
        let mesh = parse_doc(&d).unwrap();
        let uvs = mesh.corner_uvs.unwrap();
        let per_vertex = [[0.0f32, 0.0], [1.0, 0.0], [1.0, 0.5], [0.0, 0.25]];
        for (&v, uv) in mesh.polygons.iter().zip(&uvs) {
            assert_eq!(*uv, per_vertex[v as usize]);
        }
    }

    #[test]
    fn unusable_or_partial_texcoords_give_none_and_still_load() {
        // Non-normalized integers, a wrong type, a wrong count, a range past the view.
        let mut cases = vec![quad_with_uvs(UNSIGNED_SHORT, false)];
        let mut d = quad_with_uvs(FLOAT, false);
        d.accessors[0]["type"] = json!("VEC3");
        cases.push(d);
        let mut d = quad_with_uvs(FLOAT, false);
        d.accessors[0]["count"] = json!(3);
        cases.push(d);
        let mut d = quad_with_uvs(FLOAT, false);
        d.accessors[0]["byteOffset"] = json!(16);
        cases.push(d);
        // A second primitive without TEXCOORD_0.
        let mut d = quad_with_uvs(FLOAT, false);
        d.meshes[0]["primitives"]
            .as_array_mut()
            .unwrap()
            .push(json!({"attributes": {"POSITION": 1}, "indices": 2}));
        cases.push(d);
        for (k, d) in cases.iter().enumerate() {
            let mesh = parse_doc(d).unwrap_or_else(|e| panic!("case {k}: {e}"));
            assert_eq!(mesh.corner_uvs, None, "case {k}");
            assert!(mesh.triangles.len() >= 2);
        }
        // Without any TEXCOORD_0 at all.
        assert_eq!(parse_doc(&quad_doc()).unwrap().corner_uvs, None);
    }

    #[test]
    fn degenerate_triangles_are_counted_and_not_added() {
        let mut d = Doc::default();
        let m = d.indexed_mesh(&QUAD, &[0, 1, 1, 0, 1, 2, 3, 3, 3], 4);
        d.node(json!({"mesh": m}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(mesh.face_count(), 1);
        assert_eq!(mesh.info.dropped_degenerate_triangles, 2);
    }

    #[test]
    fn points_lines_and_positionless_primitives_are_skipped() {
        let mut d = Doc::default();
        let p = d.positions(&QUAD);
        d.mesh(json!([
            {"attributes": {"POSITION": p}, "mode": 0},
            {"attributes": {"POSITION": p}, "mode": 1},
            {"attributes": {"NORMAL": p}},
            {"attributes": {"POSITION": p}, "mode": 6},
        ]));
        d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        d.meshes[0]["primitives"][0]["mode"] = json!(7);
        let e = parse_doc(&d).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("mesh", 0)));
    }

    #[test]
    fn scene_field_picks_the_default_scene() {
        let mut d = quad_doc();
        let n = d.node(json!({"mesh": 0, "translation": [0.0, 0.0, 5.0]}));
        d.scenes.push(json!({"nodes": [n]}));
        assert_eq!(parse_doc(&d).unwrap().positions[0][2], 0.0);
        d.scene = Some(1);
        assert_eq!(parse_doc(&d).unwrap().positions[0][2], 5.0);
        d.scene = Some(2);
        let e = parse_doc(&d).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("scene", 2)));
    }

    #[test]
    fn without_scenes_every_root_node_is_walked() {
        let mut d = quad_doc();
        d.scenes.clear();
        // Node 1 is a root with node 0 as its child; node 2 is a second root.
        d.node(json!({"mesh": 0, "translation": [0.0, 0.0, 1.0], "children": [0]}));
        d.node(json!({"mesh": 0, "translation": [0.0, 0.0, 2.0]}));
        let mesh = parse_doc(&d).unwrap();
        let z: Vec<f64> = mesh.positions.iter().step_by(4).map(|p| p[2]).collect();
        assert_eq!(z, [1.0, 1.0, 2.0]);
    }

    #[test]
    fn without_nodes_every_mesh_is_read_once() {
        let mut d = quad_doc();
        d.scenes.clear();
        d.nodes.clear();
        assert_eq!(parse_doc(&d).unwrap().triangles.len(), 2);
    }

    #[test]
    fn node_cycles_and_shared_children_are_errors() {
        for (nodes, roots) in [
            (
                json!([{"mesh": 0, "children": [1]}, {"children": [0]}]),
                json!([0]),
            ),
            (json!([{"mesh": 0, "children": [0]}]), json!([0])),
            (
                json!([{"children": [2]}, {"children": [2]}, {"mesh": 0}]),
                json!([0, 1]),
            ),
            (json!([{"mesh": 0}]), json!([0, 0])),
        ] {
            let d = quad_doc();
            let mut json = d.json(None);
            json["nodes"] = nodes.clone();
            json["scenes"][0]["nodes"] = roots;
            let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
            assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{nodes}: {e}");
            assert!(e.to_string().contains("reached twice"), "{e}");
        }
        // A cycle with no root at all (no scenes): nothing to walk, so no faces.
        let d = quad_doc();
        let mut json = d.json(None);
        json["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
        json["scenes"] = json!([]);
        assert!(parse_glb(&glb(&json, &d.bin)).unwrap().triangles.is_empty());
        assert_eq!(
            load_bytes(
                &glb(&json, &d.bin),
                Format::Glb,
                Path::new("c.glb"),
                &LoadOptions::default()
            )
            .unwrap_err()
            .kind,
            LoadErrorKind::NoFaces
        );
    }

    #[test]
    fn dangling_node_and_mesh_references_are_errors() {
        let d = quad_doc();
        let mut json = d.json(None);
        json["nodes"][0]["children"] = json!([7]);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("node", 7)));
        let mut json = d.json(None);
        json["nodes"][0]["mesh"] = json!(3);
        let e = parse_glb(&glb(&json, &d.bin)).unwrap_err();
        assert_eq!(e.location, Some(Location::Element("node", 0)));
    }

    #[test]
    fn very_deep_hierarchy_is_an_error_not_a_stack_overflow() {
        let mut d = quad_doc();
        let depth = MAX_NODE_DEPTH + 10;
        d.nodes = (0..depth)
            .map(|k| {
                if k + 1 < depth {
                    json!({"children": [k + 1]})
                } else {
                    json!({"mesh": 0})
                }
            })
            .collect();
        match kind(parse_doc(&d)) {
            LoadErrorKind::Other(m) => assert!(m.contains("deeper"), "{m}"),
            k => panic!("expected Other, got {k:?}"),
        }
        // Just under the limit loads.
        d.nodes = (0..MAX_NODE_DEPTH)
            .map(|k| {
                if k + 1 < MAX_NODE_DEPTH {
                    json!({"children": [k + 1]})
                } else {
                    json!({"mesh": 0})
                }
            })
            .collect();
        assert_eq!(parse_doc(&d).unwrap().triangles.len(), 2);
    }

    // -----------------------------------------------------------------------------------------
    // A real mesh, round-tripped.

    #[test]
    fn teapot_round_trips_through_glb() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/meshes/teapot.obj"
        );
        let bytes = std::fs::read(path)
            .unwrap_or_else(|e| panic!("shared test mesh {path} is missing: {e}"));
        let obj =
            crate::mesh::obj::parse(&bytes, Path::new(path), &LoadOptions::default()).unwrap();
        assert_eq!(obj.positions.len(), 3644);
        let mut d = Doc::default();
        let ps: Vec<[f32; 3]> = obj.positions.iter().map(|p| p.map(|c| c as f32)).collect();
        let is: Vec<u32> = obj.triangles.iter().flatten().copied().collect();
        let p = d.positions(&ps);
        let i = d.indices(&is, UNSIGNED_INT);
        d.mesh(json!([{"attributes": {"POSITION": p}, "indices": i}]));
        d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [0]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.positions.len(), obj.positions.len());
        for (got, want) in mesh.positions.iter().zip(&obj.positions) {
            for k in 0..3 {
                assert_eq!(got[k], f64::from(want[k] as f32));
                assert!((got[k] - want[k]).abs() <= 1e-6 * want[k].abs().max(1.0));
            }
        }
        assert_eq!(mesh.triangles, obj.triangles);
        assert_eq!(mesh.info.dropped_degenerate_triangles, 0);
    }

    // -----------------------------------------------------------------------------------------
    // Fuzzing: no input may panic.

    fn fuzz_parse(bytes: &[u8], binary: bool) {
        let opts = LoadOptions {
            max_vertices: 1 << 16,
            max_triangles: 1 << 16,
        };
        let path = Path::new("/nonexistent-obscura-fuzz/m.glb");
        if let Ok(mesh) = parse(bytes, path, binary, &opts) {
            assert!(mesh.validate().is_ok(), "{:?}", mesh.validate());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512),
                                       binary in any::<bool>()) {
            fuzz_parse(&bytes, binary);
            let mut framed = b"glTF\x02\0\0\0".to_vec();
            framed.extend_from_slice(&(bytes.len() as u32 + 12).to_le_bytes());
            framed.extend_from_slice(&bytes);
            fuzz_parse(&framed, true);
        }

        #[test]
        fn mutated_glb_never_panics(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
                                    cut in any::<Option<usize>>()) {
            let mut bytes = quad_doc().glb();
            let n = bytes.len();
            for (at, value) in edits {
                bytes[at % n] = value;
            }
            if let Some(c) = cut {
                bytes.truncate(c % (n + 1));
            }
            fuzz_parse(&bytes, true);
        }

        #[test]
        fn mutated_json_numbers_never_panic(edits in proptest::collection::vec((any::<usize>(), 0u8..12), 1..6)) {
            let d = quad_doc();
            let mut text = serde_json::to_vec(&d.data_uri_json()).unwrap();
            let digits: Vec<usize> = (0..text.len()).filter(|&k| text[k].is_ascii_digit()).collect();
            for (at, v) in edits {
                let k = digits[at % digits.len()];
                text[k] = match v { 10 => b'-', 11 => b'9', d => b'0' + d };
            }
            fuzz_parse(&text, false);
        }
    }
}
