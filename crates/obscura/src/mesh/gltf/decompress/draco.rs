//! `KHR_draco_mesh_compression`: a primitive whose attributes and indices are one Draco
//! stream, decoded into the plain accessor data the primitive's accessors describe.
//!
//! Implements the extension's specification (KhronosGroup/glTF `extensions/2.0/Khronos/
//! KHR_draco_mesh_compression`): the extension's `bufferView` holds the Draco stream and its
//! `attributes` map each glTF attribute to a Draco attribute's unique id; the primitive's own
//! accessors keep their `count`, `componentType`, `type` (and `normalized`) and get the
//! decoded values, point `k` of the stream being vertex `k`; the stream's faces become the
//! `indices`. A decoded attribute whose point count differs from its accessor's `count` is
//! refused, as is a stream that is not a triangle mesh.
//!
//! The decoder is draco-oxide (`draco-oxide-decoder` 0.1.0-alpha.12, pure Rust,
//! reearth/draco-oxide). Weighed against (measured 2026-12-17, AMD EPYC, 2 cores shared with
//! other builds, load average about 14; clean `cargo build --release` of a crate with only
//! that dependency):
//! - `draco_decoder` 0.0.31 (Google's C++ through `cxx`, built with CMake): does not build
//!   here — its build script runs `cmake`, which the machine (and CI) lacks; failed after 63 s;
//! - `draco-rs` 0.1.3 (Google's C++ through autocxx): needs CMake and libclang at build time,
//!   so not built either;
//! - draco-oxide: builds with cargo alone in 165 s (it pulls `kiddo`, `fixed`, `tracing`).
//!
//! Correctness, on the corpus of `.ci/gltf-corpus.sh` (the eight shared meshes, edgebreaker
//! and sequential streams from glTF Transform's `draco3dgltf` 1.5.7 encoder): the same vertex
//! count and the same triangles (positions and UVs) as Google's own decoder (`draco3dgltf`,
//! through glTF Transform) on every file (`tests/gltf_compressed.rs`), once the points that
//! draco-oxide splits at non-manifold vertices are merged back (below). The vertex *order*
//! differs from Google's decoder: per-vertex outputs of a Draco input (raw `.f32`) follow
//! draco-oxide's order, which a Google-decoded copy of the file does not share; glTF outputs
//! carry their own (uncompressed) geometry and are unaffected.
//! Speed (one run each, same machine and load): nefertiti (99,938 triangles) 71 ms edgebreaker
//! / 27 ms sequential, against 47 / 27 ms for Google's decoder compiled to WebAssembly (best of
//! 5, Node 20); stanford-bunny 65 / 14 ms against 40 / 11 ms.
//! Safety: Rust, so no out-of-bounds access on hostile streams; a panic inside the decoder is
//! caught and reported as a malformed stream. Limits: bitstreams older than 2.2 are refused
//! with the decoder's message (current encoders write 2.2).

use draco_oxide_core::attribute::{Attribute, ComponentDataType};

/// One decoded Draco mesh: its attributes by unique id, its vertices and its triangles.
pub(super) struct Decoded {
    mesh: draco_oxide_core::mesh::Mesh,
    /// For each output vertex, the decoder's point it stands for.
    vertices: Vec<usize>,
    /// For each decoder point, its output vertex.
    vertex_of_point: Vec<u32>,
}

/// Decodes a Draco stream; errors are messages for the caller to place.
pub(super) fn decode(stream: &[u8]) -> Result<Decoded, String> {
    // The decoder returns errors for malformed streams, but it is young: a panic on hostile
    // input is reported as one more malformed stream instead of taking the process down.
    let result = std::panic::catch_unwind(|| draco_oxide_decoder::decode_mesh(stream));
    let mesh = match result {
        Ok(Ok(mesh)) => mesh,
        Ok(Err(e)) => return Err(format!("the Draco stream cannot be decoded: {e}")),
        Err(_) => {
            return Err("the Draco stream cannot be decoded (the decoder failed on it)".into())
        }
    };
    // draco-oxide splits the points of non-manifold vertices into copies that share every
    // attribute value; Google's decoder (and so the accessors' counts) does not. Points with
    // the same value of every attribute are one vertex again, in order of first appearance.
    let attributes = mesh.get_attributes();
    let points = attributes.iter().map(Attribute::len).max().unwrap_or(0);
    let value_of = |a: &Attribute, p: usize| -> usize {
        match a.point_map_as_slice() {
            Some(map) => map.get(p).map_or(usize::MAX, |&v| usize::from(v)),
            None => p,
        }
    };
    let mut first: std::collections::HashMap<Vec<usize>, u32> = std::collections::HashMap::new();
    let mut vertices = Vec::new();
    let mut vertex_of_point = Vec::with_capacity(points);
    for p in 0..points {
        let key: Vec<usize> = attributes.iter().map(|a| value_of(a, p)).collect();
        let v = *first.entry(key).or_insert_with(|| {
            vertices.push(p);
            (vertices.len() - 1) as u32
        });
        vertex_of_point.push(v);
    }
    Ok(Decoded {
        mesh,
        vertices,
        vertex_of_point,
    })
}

impl Decoded {
    /// The stream's triangles, as vertex indices (`None` for a point that does not exist).
    pub(super) fn triangles(&self) -> Option<Vec<[u32; 3]>> {
        self.mesh
            .get_faces()
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|p| self.vertex_of_point.get(usize::from(p)).copied());
                Some([a?, b?, c?])
            })
            .collect()
    }

    /// How many vertices the stream has.
    pub(super) fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// The values of the attribute with unique id `id`, written as `count` elements of
    /// `components` components of glTF `component_type` (`normalized` for integers that are
    /// read as [0, 1] or [-1, 1]).
    ///
    /// Decoded floats written to a float accessor are copied; decoded integers written to an
    /// integer accessor of the same size and signedness are copied; decoded floats written to
    /// a normalized integer accessor are rounded to it. Anything else is refused.
    pub(super) fn attribute_bytes(
        &self,
        id: usize,
        component_type: u32,
        normalized: bool,
        components: usize,
        count: usize,
    ) -> Result<Vec<u8>, String> {
        use crate::mesh::gltf::accessors::{
            component_size, BYTE, FLOAT, SHORT, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT,
        };
        let attribute = self
            .mesh
            .get_attributes()
            .iter()
            .find(|a| a.get_id().as_usize() == id)
            .ok_or_else(|| format!("the Draco stream has no attribute with id {id}"))?;
        if self.vertices.len() != count {
            return Err(format!(
                "the Draco stream has {} vertices, the accessor of attribute {id} {count}",
                self.vertices.len()
            ));
        }
        if attribute.get_num_components() != components {
            return Err(format!(
                "Draco attribute {id} has {} components, its accessor {components}",
                attribute.get_num_components()
            ));
        }
        let from = attribute.get_component_type();
        let from_size = from.size();
        let to_size = component_size(component_type).unwrap_or(0);
        let same_integer = matches!(
            (from, component_type),
            (ComponentDataType::I8, BYTE)
                | (ComponentDataType::U8, UNSIGNED_BYTE)
                | (ComponentDataType::I16, SHORT)
                | (ComponentDataType::U16, UNSIGNED_SHORT)
                | (ComponentDataType::U32, UNSIGNED_INT)
        );
        let float_to_float = from == ComponentDataType::F32 && component_type == FLOAT;
        let float_to_normalized = from == ComponentDataType::F32
            && normalized
            && matches!(
                component_type,
                BYTE | UNSIGNED_BYTE | SHORT | UNSIGNED_SHORT
            );
        if !(same_integer || float_to_float || float_to_normalized) {
            return Err(format!(
                "Draco attribute {id} holds {from:?} values, which do not convert to its \
                 accessor's componentType {component_type}"
            ));
        }
        let values = attribute.get_data_as_bytes();
        let value_size = from_size * components;
        let map = attribute.point_map_as_slice();
        let mut out = Vec::with_capacity(count * components * to_size);
        for &p in &self.vertices {
            let v = map.map_or(p, |m| m.get(p).map_or(usize::MAX, |&v| usize::from(v)));
            let bytes = v
                .checked_mul(value_size)
                .and_then(|start| values.get(start..start + value_size))
                .ok_or_else(|| format!("Draco attribute {id} maps point {p} to no value"))?;
            if !float_to_normalized {
                out.extend_from_slice(bytes);
                continue;
            }
            for c in bytes.chunks_exact(4) {
                let x = f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
                match component_type {
                    BYTE => out.push(((x.clamp(-1.0, 1.0) * 127.0).round() as i8) as u8),
                    UNSIGNED_BYTE => out.push((x.clamp(0.0, 1.0) * 255.0).round() as u8),
                    SHORT => out.extend_from_slice(
                        &((x.clamp(-1.0, 1.0) * 32767.0).round() as i16).to_le_bytes(),
                    ),
                    _ => out.extend_from_slice(
                        &((x.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes(),
                    ),
                }
            }
        }
        Ok(out)
    }
}
