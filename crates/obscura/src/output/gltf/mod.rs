//! glTF 2.0 output: the mesh and its per-vertex AO as `.glb` (the binary container) or as a
//! self-contained `.gltf` (JSON with `data:` URIs), optionally with an AO texture as the
//! material's `occlusionTexture`; a glTF input rebuilt around its AO; and a strict checker of
//! the files we write.
//!
//! One file per stage:
//! - `write`: our own file of one scene, one node, one mesh ([`encode`], [`write_file`]);
//! - `preserve`: a glTF input's own scene, meshes and materials with the AO added
//!   ([`encode_preserving`], [`encode_preserving_with`]);
//! - `occlusion`: a baked AO texture put into those materials (`occlusionTexture`, or the
//!   red channel of the metallic-roughness image: [`AoInto`]);
//! - `validate`: the strict check of what we write ([`validate()`]);
//! - `sink` (test builds only): a copy of every file written, for the Khronos validator.
//!
//! Reading is [`crate::mesh::gltf`]'s: the checker walks GLB chunks, decodes base64 and turns
//! accessors into byte ranges with the reader's functions, and AO is read back by
//! [`crate::mesh::gltf::read_vertex_floats`] (see [`crate::output::read_values`]).
//!
//! Implements, of the Khronos glTF 2.0 specification: the GLB container (§4.4), buffers, buffer
//! views and accessors (§3.6), meshes (§3.7.2), materials with `occlusionTexture` (§3.9), and
//! textures, images and samplers (§3.8).
//!
//! From a glTF input, [`encode_preserving`] writes instead the input's own nodes, meshes (one
//! copy per node), materials, textures, images and vertex attributes with the AO added per
//! primitive instance; see its docs for what it keeps and when it refuses (the caller then
//! falls back to [`encode`], which flattens the default scene into one mesh).

mod elements;
mod extensions;
mod occlusion;
mod preserve;
mod relaid;
#[cfg(any(test, feature = "testing", debug_assertions))]
mod sink;
#[cfg(test)]
mod tests;
mod validate;
pub(crate) mod write;

pub use occlusion::{
    check as check_occlusion, AoInto, NewAtlas, Occlusion, OcclusionMap, PackIntoRed,
};
pub use preserve::{check_preservable, encode_preserving, encode_preserving_with, Preserved};
pub use validate::validate;
pub use write::{encode, write_file};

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
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GltfOptions<'a> {
    /// A PNG to reference as the material's `occlusionTexture` on `TEXCOORD_0` (e.g.
    /// [`crate::texture::Texture::encode_png`]). Needs a mesh with [`Mesh::corner_uvs`].
    ///
    /// [`Mesh::corner_uvs`]: crate::mesh::Mesh::corner_uvs
    pub occlusion_png: Option<&'a [u8]>,
    /// The name of the node and the mesh (e.g. the input's file stem).
    pub name: Option<&'a str>,
    /// Per-vertex unit bent normals (input-vertex order and count), written as the attribute
    /// `_BENT_NORMAL` (`VEC3` float, the mesh's frame; `(0, 0, 0)` where the AO is NaN, as
    /// glTF forbids NaN). See [`crate::bake::bake_with_bent_normals`].
    pub bent_normals: Option<&'a [[f32; 3]]>,
    /// The wrap modes (S, T) of the sampler of `occlusion_png`: those the texture bake
    /// followed (default `CLAMP_TO_EDGE`).
    pub occlusion_wrap: [crate::mesh::wrap::Wrap; 2],
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const PNG_SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";

/// Bytes of one component of a `componentType` read from JSON (any integer).
fn component_size(component_type: u64) -> Option<usize> {
    crate::mesh::gltf::accessors::component_size(u32::try_from(component_type).ok()?)
}
