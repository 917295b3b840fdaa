//! glTF 2.0 reader: the triangle geometry of a file's default scene, as one [`Mesh`].
//!
//! Implements the parts of the Khronos glTF 2.0 specification that define geometry: the GLB
//! container (§4.4), buffers, buffer views and accessors (§3.6), meshes and primitive topologies
//! (§3.7.2), and the node hierarchy with its transforms (§3.5). Written by hand with
//! `serde_json` rather than with the `gltf` crate so that every offset, length and index read
//! from the file is checked before it is used, errors name the element at fault, and nothing
//! beyond geometry (materials, images, animation, the extension zoo) is parsed at all.
//!
//! The `gltf` crate was measured as the alternative: about as fast, but fuzzing found panics in
//! it, it reads URIs wherever they point and passes out-of-range indices and NaN, and it adds
//! 19 crates to the build (docs/measured-choices.md).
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
//! Texture coordinates: when every triangle primitive read has the UV set its material's AO is
//! read with (the `occlusionTexture`'s `texCoord`, else that of its first other texture, else
//! `TEXCOORD_0`: `material.rs`; `VEC2` of
//! `FLOAT`, or of the (normalized) integers `KHR_mesh_quantization` allows, read as glTF's
//! normalized-integer rules say; unnormalized integers as their values) with one value per vertex,
//! they become [`Mesh::corner_uvs`] (per corner, as they are: glTF's convention is the
//! mesh's). Otherwise, or when one cannot be read, `corner_uvs` is `None`; this never fails a
//! load, since vertex AO does not need them.
//!
//! Every accessor the loader reads (positions, indices, texture coordinates, `_AO`) may be
//! sparse or have no buffer view (all zeros, but for a sparse accessor's substitutions): it is
//! read as the dense values the specification defines (§3.6.2.3, `sparse`), made dense in
//! memory first (also by the streaming reader); invalid sparse data (indices out of range or
//! not strictly increasing, `sparse.count` over the accessor's `count`, an index type that is
//! not unsigned, indices or values past their buffer view) is a syntax error naming the
//! accessor.
//!
//! Refused: buffer URIs that could leave the input's folder (absolute paths, `..`, any scheme
//! but `data:`, drive letters, backslashes, and, after resolving symbolic links, anything not
//! under the folder); a node hierarchy that is not a forest of trees (a cycle, a node with two
//! parents, a root listed twice); files that require GPU instancing. Compressed geometry (`EXT_meshopt_compression`,
//! `KHR_meshopt_compression`, `KHR_draco_mesh_compression`) is decoded first, with the
//! `compressed-gltf` feature (on by default; see `decompress`). Ignored: morph targets,
//! skins (the bind pose is read), and every other extension.
//!
//! [`parse_with_source`] also returns a [`GltfSource`]: which node, mesh and primitive each
//! range of vertices came from, the JSON document, and the buffers' and external images' bytes,
//! so that the file can be written back around per-vertex results.
//! [`read_vertex_floats`] reads back one float attribute of every primitive instance, one value
//! per vertex of the loaded mesh (the `_AO` of our outputs); [`read_float_attribute`] that of
//! the first primitive only.
//!
//! One file per stage, in the order of a load:
//! - `glb`: the GLB container (header, chunks; §4.4);
//! - `document`: the JSON document's typed fields and whole-document checks (§3, §5);
//! - `decompress`: compressed geometry rewritten into plain glTF (meshopt, Draco);
//! - `buffers`: buffers from the BIN chunk, `data:` URIs (base64) or files beside the input
//!   (§3.6.1, §2.8);
//! - `accessors`: buffer views and accessors as checked byte ranges, and their values
//!   (§3.6.2, §3.11);
//! - `sparse`: the elements of a sparse accessor or one without a buffer view as dense bytes
//!   (§3.6.2.3), for the loader and the preserving writer;
//! - `scene`: the node walk with world matrices, and the triangle primitives appended to the
//!   [`Mesh`] (§3.5, §3.7.2).
//!
//! After a load, `sets` groups the faces into texture sets ([`GltfSource::texture_sets`]):
//! the faces whose materials' AO shares one map.
//!
//! `stream` runs the same stages over a file whose buffers stay on disk, each accessor read a
//! piece at a time, into a sink that need not hold the mesh (the streaming pre-pass of
//! `obscura tile`).
//!
//! The glTF writers and the strict checker (`output::gltf`) use the same container walk,
//! base64 decoding and accessor ranges.

pub(crate) mod accessors;
pub(crate) mod buffers;
#[cfg(feature = "compressed-gltf")]
mod decompress;
pub(crate) mod document;
pub(crate) mod glb;
mod layout;
pub mod material;
mod scene;
mod sets;
pub(crate) mod sparse;
pub(crate) mod stream;
#[cfg(test)]
mod tests;

use super::{LoadError, LoadErrorKind, LoadOptions, Location, Mesh};
pub use layout::AtlasScope;
pub(crate) use scene::primitive_triangles;
pub use sets::TextureSet;
use std::path::Path;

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
/// so that a writer can rebuild the file around per-vertex results (the preserving writer,
/// `output::gltf::encode_preserving`).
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
    /// Each instance's material's texture space (parallel to `instances`): the
    /// `KHR_texture_transform` already applied to its [`Mesh::corner_uvs`] and the wrap modes
    /// of its textures; `None` for a primitive without a textured material.
    pub texture_spaces: Vec<Option<material::TextureSpace>>,
    /// Whether each instance's primitive has usable UVs in the set its material's AO is read
    /// with (parallel to `instances`; see [`Mesh::corner_uvs`]).
    pub uv_read: Vec<bool>,
    /// When some instances have such UVs and others none (so the mesh has no
    /// [`Mesh::corner_uvs`]): the UVs of every loaded vertex, NaN for the vertices of those
    /// without; empty otherwise. A new atlas for the others completes them
    /// ([`GltfSource::lay_out`]).
    pub vertex_uvs: Vec<[f32; 2]>,
    /// The instances given a new UV atlas by [`GltfSource::lay_out`] (parallel to
    /// `instances`; empty before): their map is the atlas's, and the writer adds its UVs to
    /// their primitives as a new `TEXCOORD_n`.
    pub laid_out: Vec<bool>,
}

impl GltfSource {
    /// The wrap modes with which the materials of the instances sample their AO, which one AO
    /// texture over all of them must follow (a bake per texture set follows each set's own
    /// instead, see [`GltfSource::texture_sets`]): the one their textured materials agree on,
    /// `CLAMP_TO_EDGE` when none has a texture. Errors when two disagree.
    pub fn texture_wrap(&self) -> Result<[crate::mesh::wrap::Wrap; 2], String> {
        let mut modes = self.texture_spaces.iter().flatten().map(|s| s.wrap);
        let Some(first) = modes.next() else {
            return Ok([crate::mesh::wrap::Wrap::ClampToEdge; 2]);
        };
        match modes.find(|&w| w != first) {
            None => Ok(first),
            Some(other) => Err(format!(
                "the materials sample their textures with different wrap modes ({first:?} and \
                 {other:?}); one AO texture cannot follow both"
            )),
        }
    }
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
    load_then(
        bytes,
        path,
        binary,
        options,
        |mesh, geometry, doc, value| {
            if !record {
                return Ok((mesh, None));
            }
            let source = record_source(path, geometry, doc, value);
            Ok((mesh, Some(source)))
        },
    )
}

/// Loads the file's geometry as [`parse`] does (decompressing first where needed), then hands
/// the mesh, the geometry reader (its accessors and the instances read) and the (decoded)
/// document to `finish`.
fn load_then<T>(
    bytes: &[u8],
    path: &Path,
    binary: bool,
    options: &LoadOptions,
    finish: impl FnOnce(
        Mesh,
        scene::Geometry<'_>,
        &document::Root,
        &serde_json::Value,
    ) -> Result<T, LoadError>,
) -> Result<T, LoadError> {
    let glb = binary || bytes.starts_with(glb::MAGIC);
    let (json, bin) = if glb {
        glb::split(bytes, path)?
    } else {
        (bytes, None)
    };
    let doc = document::parse_json(json, path, glb)?;
    document::check_required_extensions(&doc, path)?;

    // Compressed geometry: the document is rewritten into the plain glTF it encodes, with
    // the decoded bytes in one more buffer, and read from then on like any other file.
    let (decompressed_json, decompressed);
    let (doc, json, preloaded) = if decompress_used(json) {
        let mut value = document::parse_document(json);
        let mut buffers = buffers::Buffers::new(path, &doc.buffers, bin);
        let (loaded, done) = decompress_document(&mut value, &mut buffers, path)?;
        decompressed_json = serde_json::to_vec(&value).unwrap_or_default();
        decompressed = Some(done);
        let doc = document::parse_json(&decompressed_json, path, glb)?;
        (doc, decompressed_json.as_slice(), Some(loaded))
    } else {
        decompressed = None;
        (doc, json, None)
    };
    let buffers = match preloaded {
        Some(loaded) => buffers::Buffers::preloaded(path, &doc.buffers, bin, loaded),
        None => buffers::Buffers::new(path, &doc.buffers, bin),
    };

    let mut mesh = Mesh::default();
    mesh.info.format = if glb { "glb" } else { "gltf" }.to_string();
    mesh.info.decoded_compression = decompressed.as_ref().map(Decompressed::describe);
    let value = document::parse_document(json);
    let mut geometry = scene::Geometry::new(path, options, &doc, buffers, &value);
    for (node, mesh_index, world) in scene::instances(&doc, path)? {
        geometry.append_mesh(&mut mesh, node, mesh_index, &world)?;
    }
    mesh.corner_uvs = geometry.corner_uvs(&mesh);
    finish(mesh, geometry, &doc, &value)
}

/// The [`GltfSource`] of a loaded file: its document, buffers, images and the instances read.
fn record_source(
    path: &Path,
    mut geometry: scene::Geometry<'_>,
    doc: &document::Root,
    value: &serde_json::Value,
) -> GltfSource {
    let buffers = (0..doc.buffers.len())
        .map(|b| geometry.accessors.buffers.get(b).ok().map(<[u8]>::to_vec))
        .collect();
    let image_files = document::array(value, "images")
        .iter()
        .map(|image| {
            let uri = image.get("uri")?.as_str()?;
            if buffers::has_prefix_ignore_case(uri, "data:") {
                return None;
            }
            buffers::read_external(path, uri, MAX_IMAGE_BYTES + 1)
                .ok()
                .filter(|data| data.len() as u64 <= MAX_IMAGE_BYTES)
        })
        .collect();
    let vertex_uvs = geometry.partial_uvs();
    GltfSource {
        document: value.clone(),
        buffers,
        image_files,
        instances: geometry.instances,
        texture_spaces: geometry.texture_spaces,
        vertex_uvs,
        uv_read: geometry.uv_read,
        laid_out: Vec::new(),
    }
}

/// The values of the float `SCALAR` vertex attribute `semantic` (e.g. `_AO`) of the first
/// primitive of the first mesh of a `.glb` (by its magic) or `.gltf` file, in its vertex
/// order, as stored; `Ok(None)` when that primitive has no such attribute.
///
/// The file is read as [`parse`] reads it (`path` names it in errors and is where external
/// buffers are looked up), but only the attribute's accessor, buffer view and buffer are
/// needed: no scene or other geometry. Errors: those of the container, the document and the
/// accessor, and an attribute that is not a float `SCALAR`.
pub fn read_float_attribute(
    bytes: &[u8],
    path: &Path,
    semantic: &str,
) -> Result<Option<Vec<f32>>, LoadError> {
    let glb = bytes.starts_with(glb::MAGIC);
    let (json, bin) = if glb {
        glb::split(bytes, path)?
    } else {
        (bytes, None)
    };
    let doc = document::parse_json(json, path, glb)?;
    let attribute = doc
        .meshes
        .first()
        .and_then(|m| m.primitives.first())
        .and_then(|p| p.attributes.get(semantic));
    let Some(&i) = attribute else {
        return Ok(None);
    };
    // No options here: an accessor without a buffer view gets the default vertex limit.
    let max = LoadOptions::default().max_vertices;
    accessors::Accessors::new(path, &doc, bin)
        .read_float_scalars(i, semantic, max)
        .map(Some)
}

/// The values of the float `SCALAR` vertex attribute `semantic` (e.g. `_AO`) of every
/// triangle primitive instance of the default scene, back to back in the order [`parse`]
/// appends their vertices: value `k` belongs to vertex `k` of the mesh [`parse`] returns from
/// the same file, whatever its nodes, meshes, primitives and instancing. `Ok(None)` when no
/// primitive instance has the attribute.
///
/// The file is loaded as [`parse`] loads it (`options` are its limits; `.glb` is recognized
/// by its magic). Errors: those of the load; an instance whose primitive lacks the attribute
/// while others have it, or whose attribute has another count than its `POSITION` (the values
/// would not line up with the vertices); an attribute that is not a float `SCALAR`.
pub fn read_vertex_floats(
    bytes: &[u8],
    path: &Path,
    semantic: &str,
    options: &LoadOptions,
) -> Result<Option<Vec<f32>>, LoadError> {
    load_then(bytes, path, false, options, |mesh, mut geometry, doc, _| {
        let instances = std::mem::take(&mut geometry.instances);
        let accessor = |i: &PrimitiveInstance| {
            doc.meshes
                .get(i.mesh)
                .and_then(|m| m.primitives.get(i.primitive))
                .and_then(|p| p.attributes.get(semantic))
                .copied()
        };
        if instances.iter().all(|i| accessor(i).is_none()) {
            return Ok(None);
        }
        let mut out = Vec::with_capacity(mesh.positions.len());
        for instance in &instances {
            let place = || {
                let node = instance
                    .node
                    .map_or(String::new(), |n| format!(" (placed by node {n})"));
                format!(
                    "mesh {} primitive {}{node}",
                    instance.mesh, instance.primitive
                )
            };
            let Some(a) = accessor(instance) else {
                return Err(error(
                    path,
                    at("mesh", instance.mesh),
                    LoadErrorKind::Other(format!(
                        "{} has no {semantic} attribute, other primitives have one",
                        place()
                    )),
                ));
            };
            let max = instance.vertex_count;
            let values = geometry.accessors.read_float_scalars(a, semantic, max)?;
            if values.len() != instance.vertex_count {
                return Err(error(
                    path,
                    at("mesh", instance.mesh),
                    LoadErrorKind::Other(format!(
                        "{}: {semantic} has {} values for {} vertices",
                        place(),
                        values.len(),
                        instance.vertex_count
                    )),
                ));
            }
            out.extend_from_slice(&values);
        }
        Ok(Some(out))
    })
}

/// Whether the JSON document uses a compression extension that [`decompress`] decodes.
#[cfg(feature = "compressed-gltf")]
fn decompress_used(json: &[u8]) -> bool {
    decompress::used(&document::parse_document(json))
}

#[cfg(feature = "compressed-gltf")]
use decompress::Decompressed;

/// [`decompress::decompress`], its errors placed in the file.
#[cfg(feature = "compressed-gltf")]
fn decompress_document(
    value: &mut serde_json::Value,
    buffers: &mut buffers::Buffers<'_>,
    path: &Path,
) -> Result<(decompress::LoadedBuffers, Decompressed), LoadError> {
    decompress::decompress(value, buffers).map_err(|m| error(path, None, LoadErrorKind::Other(m)))
}

/// Without the `compressed-gltf` feature, compressed files are refused by
/// [`document::check_required_extensions`] and nothing is decoded.
#[cfg(not(feature = "compressed-gltf"))]
fn decompress_used(_json: &[u8]) -> bool {
    false
}

#[cfg(not(feature = "compressed-gltf"))]
#[derive(Clone, Debug)]
enum Decompressed {}

#[cfg(not(feature = "compressed-gltf"))]
impl Decompressed {
    fn describe(&self) -> String {
        match *self {}
    }
}

#[cfg(not(feature = "compressed-gltf"))]
#[allow(clippy::type_complexity)]
fn decompress_document(
    _value: &mut serde_json::Value,
    _buffers: &mut buffers::Buffers<'_>,
    _path: &Path,
) -> Result<(Vec<Option<Vec<u8>>>, Decompressed), LoadError> {
    Err(error(
        _path,
        None,
        LoadErrorKind::Other("compressed glTF is not supported by this build".into()),
    ))
}

fn error(path: &Path, location: Option<Location>, kind: LoadErrorKind) -> LoadError {
    LoadError::new(path, location, kind)
}

fn at(what: &'static str, i: usize) -> Option<Location> {
    Some(Location::Element(what, i))
}

fn syntax(path: &Path, location: Option<Location>, message: String) -> LoadError {
    error(path, location, LoadErrorKind::Syntax(message))
}
