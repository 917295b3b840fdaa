//! The glTF JSON document: the typed fields that define geometry, the checks on the document as
//! a whole (asset version, required extensions), and small readers of the generic JSON value
//! that the preserving writer and the strict checker work on.
//!
//! Implements, of the Khronos glTF 2.0 specification: the JSON schema of `asset` (§5.2),
//! `scene`/`scenes` (§3.5), `nodes` (§3.5.2), `meshes` and their primitives (§3.7.2),
//! `accessors` (§3.6.2), `bufferViews` and `buffers` (§3.6.1), and `extensionsRequired`
//! (§3.12). Only these fields are read; every field has a default, so a missing one is an
//! empty list or `None`, and unknown fields are ignored.

use super::{error, syntax};

// `componentType` values (§3.6.2.2), shared by the accessor readers and the sparse arrays.
pub(crate) const BYTE: u32 = 5120;
pub(crate) const UNSIGNED_BYTE: u32 = 5121;
pub(crate) const SHORT: u32 = 5122;
pub(crate) const UNSIGNED_SHORT: u32 = 5123;
pub(crate) const UNSIGNED_INT: u32 = 5125;
pub(crate) const FLOAT: u32 = 5126;
use crate::mesh::{LoadError, LoadErrorKind, Location};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The schema objects read. Each derives `Deserialize` and `Default` with `#[serde(default,
/// rename_all = "camelCase")]`: every field defaults (a missing one is an empty list or
/// `None`), keys are the schema's camelCase names, and unknown keys are ignored.
macro_rules! schema {
    ($($(#[$m:meta])* $v:vis struct $name:ident { $($body:tt)* })*) => {
        $(
            #[derive(Deserialize, Default)]
            #[serde(default, rename_all = "camelCase")]
            $(#[$m])*
            $v struct $name { $($body)* }
        )*
    };
}

schema! {
    pub(super) struct Root {
        pub(super) scene: Option<usize>,
        pub(super) scenes: Vec<Scene>,
        pub(super) nodes: Vec<Node>,
        pub(super) meshes: Vec<MeshDef>,
        pub(super) accessors: Vec<Accessor>,
        pub(super) buffer_views: Vec<BufferView>,
        pub(super) buffers: Vec<Buffer>,
        pub(super) extensions_required: Vec<String>,
    }

    pub(super) struct Scene {
        pub(super) nodes: Vec<usize>,
    }

    pub(super) struct Node {
        pub(super) children: Vec<usize>,
        pub(super) mesh: Option<usize>,
        pub(super) matrix: Option<[f64; 16]>,
        pub(super) translation: Option<[f64; 3]>,
        pub(super) rotation: Option<[f64; 4]>,
        pub(super) scale: Option<[f64; 3]>,
    }

    pub(super) struct MeshDef {
        pub(super) primitives: Vec<Primitive>,
    }

    pub(super) struct Primitive {
        pub(super) attributes: BTreeMap<String, usize>,
        pub(super) indices: Option<usize>,
        pub(super) mode: Option<u32>,
        pub(super) material: Option<usize>,
    }

    pub(super) struct Accessor {
        pub(super) buffer_view: Option<usize>,
        pub(super) byte_offset: u64,
        pub(super) component_type: u32,
        pub(super) normalized: bool,
        pub(super) count: u64,
        #[serde(rename = "type")]
        pub(super) kind: String,
        pub(super) sparse: Option<serde_json::Value>,
    }

    pub(super) struct BufferView {
        pub(super) buffer: usize,
        pub(super) byte_offset: u64,
        pub(super) byte_length: u64,
        pub(super) byte_stride: Option<u64>,
    }

    pub(super) struct Buffer {
        pub(super) uri: Option<String>,
        pub(super) byte_length: u64,
    }

    /// Read first, so that a glTF 1.0 file is named as such instead of failing on its layout.
    struct VersionProbe {
        asset: AssetProbe,
    }

    struct AssetProbe {
        version: Option<serde_json::Value>,
    }
}

/// Extensions that change how geometry is stored; a file that requires one cannot be read
/// correctly without it.
#[cfg(not(feature = "compressed-gltf"))]
const UNSUPPORTED_GEOMETRY_EXTENSIONS: &[&str] = &[
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
    "EXT_mesh_gpu_instancing",
];
/// With the `compressed-gltf` feature, Draco and meshopt are decoded on load
/// (`mesh::gltf::decompress`).
#[cfg(feature = "compressed-gltf")]
const UNSUPPORTED_GEOMETRY_EXTENSIONS: &[&str] = &["EXT_mesh_gpu_instancing"];

/// The JSON text without a UTF-8 byte order mark and without trailing whitespace: GLB writers
/// pad the JSON chunk with spaces; some (wrongly) with zeros.
fn trimmed(json: &[u8]) -> &[u8] {
    let json = json.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(json);
    let end = json
        .iter()
        .rposition(|&b| !(b.is_ascii_whitespace() || b == 0))
        .map_or(0, |p| p + 1);
    &json[..end]
}

/// Parses the JSON text (`glb`: it is a GLB's JSON chunk, for the messages) into a [`Root`],
/// refusing glTF versions other than 2.x.
pub(super) fn parse_json(json: &[u8], path: &Path, glb: bool) -> Result<Root, LoadError> {
    let json = trimmed(json);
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

/// The JSON text as a generic value (it parsed as a [`Root`] already, so this succeeds).
pub(super) fn parse_document(json: &[u8]) -> serde_json::Value {
    serde_json::from_slice(trimmed(json)).unwrap_or_default()
}

/// Refuses files that require an extension that changes how geometry is stored.
pub(super) fn check_required_extensions(doc: &Root, path: &Path) -> Result<(), LoadError> {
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

/// The array `doc[key]`, empty when it is missing or not an array.
pub(crate) fn array<'v>(doc: &'v serde_json::Value, key: &str) -> &'v [serde_json::Value] {
    doc.get(key)
        .and_then(serde_json::Value::as_array)
        .map_or(&[], Vec::as_slice)
}

/// `v` as an index (a non-negative integer).
pub(crate) fn as_index(v: &serde_json::Value) -> Option<usize> {
    v.as_u64().and_then(|i| usize::try_from(i).ok())
}

/// The index property `v[key]`, `None` when it is missing or not an index.
pub(crate) fn index(v: &serde_json::Value, key: &str) -> Option<usize> {
    v.get(key).and_then(as_index)
}
