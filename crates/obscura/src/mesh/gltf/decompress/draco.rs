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
//! reearth/draco-oxide): the crates of Google's C++ decoder (`draco_decoder`, `draco-rs`) need
//! CMake (and libclang) to build, which CI lacks; draco-oxide builds with cargo alone. The
//! build costs and decoding speeds weighed are in docs/measured-choices.md.
//!
//! Correctness: the vertices are Google's decoder's points (`reference_points`: draco-oxide
//! decodes the values, the points are assigned to corners as Google's decoder assigns them),
//! so a stream decodes to the vertex count its accessors declare, the same triangles and the
//! same attribute values as with Google's decoder (`draco3dgltf` 1.5.9), in the same vertex
//! order. Measured on the shared meshes and on Khronos sample assets (BrainStem, CesiumMan,
//! DamagedHelmet, BoxTextured) compressed by glTF Transform (edgebreaker and sequential): see
//! docs/gltf-and-textures.md. The committed corpus `data/gltf/draco` holds Google's reading
//! of its files, checked by `crates/obscura/tests/library/gltf_draco_corpus.rs`.
//! Safety: Rust, so no out-of-bounds access on hostile streams; a panic inside the decoder is
//! caught and reported as a malformed stream. Limits: bitstreams older than 2.2 are refused
//! with the decoder's message (current encoders write 2.2).

use draco_oxide_core::attribute::{Attribute, ComponentDataType};

/// One decoded Draco mesh: its attributes by unique id, its vertices and its triangles.
pub(super) struct Decoded {
    mesh: draco_oxide_core::mesh::Mesh,
    /// For each output vertex, a decoder point that carries its attribute values.
    vertices: Vec<usize>,
    /// The triangles, in output vertices.
    faces: Vec<[u32; 3]>,
}

/// Decodes a Draco stream; errors are messages for the caller to place.
pub(super) fn decode(stream: &[u8]) -> Result<Decoded, String> {
    // The decoder returns errors for malformed streams, but it is young: a panic on hostile
    // input is reported as one more malformed stream instead of taking the process down.
    let result = std::panic::catch_unwind(|| {
        let mesh = draco_oxide_decoder::decode_mesh(stream)?;
        let points = reference_points(stream, &mesh)?;
        Ok::<_, draco_oxide_decoder::Err>((mesh, points))
    });
    let (mesh, points) = match result {
        Ok(Ok(decoded)) => decoded,
        Ok(Err(e)) => return Err(format!("the Draco stream cannot be decoded: {e}")),
        Err(_) => {
            return Err("the Draco stream cannot be decoded (the decoder failed on it)".into())
        }
    };
    let (vertices, faces) = match points {
        Some(points) => points?,
        None => decoder_points(&mesh)?,
    };
    Ok(Decoded {
        mesh,
        vertices,
        faces,
    })
}

/// draco-oxide's own points, one vertex each, and its faces (sequential streams, where they
/// are the stream's points, and streams whose connectivity cannot be read a second time).
#[allow(clippy::type_complexity)]
fn decoder_points(
    mesh: &draco_oxide_core::mesh::Mesh,
) -> Result<(Vec<usize>, Vec<[u32; 3]>), String> {
    let points = mesh
        .get_attributes()
        .iter()
        .map(Attribute::len)
        .max()
        .unwrap_or(0);
    let faces = mesh
        .get_faces()
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(usize::from);
            (a.max(b).max(c) < points).then_some([a as u32, b as u32, c as u32])
        })
        .collect::<Option<Vec<_>>>()
        .ok_or("a Draco face names a point that does not exist")?;
    Ok(((0..points).collect(), faces))
}

/// The points of an edgebreaker stream as Google's decoder (draco 1.5,
/// `MeshEdgebreakerDecoderImpl::AssignPointsToCorners`) makes them, in its order: for each
/// position vertex of the corner table in turn, its corners walked clockwise
/// (`SwingRight`), a new point wherever one attribute connectivity's vertex changes from one
/// corner to the next. draco-oxide assembles its points differently: where a seam of one
/// attribute ends inside a closed fan (one seam edge at the vertex), Google's attribute
/// corner table has one attribute vertex on both sides of it and no new point, draco-oxide a
/// second point with the same values. Merging points of equal values does not undo that
/// either, since Google's decoder keeps apart the points of different position vertices
/// that happen to have equal values (the copies of split non-manifold vertices, duplicates
/// of the source mesh). The glTF accessors' counts are those of Google's points (the
/// encoder's), so these are the vertices written.
///
/// Each point takes its values from draco-oxide's point at one of its corners; every corner
/// of a point must have the same values there, or the stream is refused. `None` for
/// sequential streams and for streams with metadata (whose connectivity this cannot reach).
#[allow(clippy::type_complexity)]
fn reference_points(
    stream: &[u8],
    mesh: &draco_oxide_core::mesh::Mesh,
) -> Result<Option<Result<(Vec<usize>, Vec<[u32; 3]>), String>>, draco_oxide_decoder::Err> {
    use draco_oxide_core::mesh::ds::GenericCornerTable;
    use draco_oxide_core::types::CornerIdx;
    use draco_oxide_decoder::connectivity::{decode_connectivity, Connectivity};
    let mut reader = draco_oxide_core::bit_coder::Reader::new(stream);
    let header = draco_oxide_decoder::header::decode_header(&mut reader)?;
    if header.metadata {
        return Ok(None);
    }
    let conn = match decode_connectivity(&mut reader, header.encoder_method)? {
        Connectivity::Edgebreaker(conn) => conn,
        Connectivity::Sequential(_) => return Ok(None),
    };
    let corners = 3 * conn.num_faces;
    let faces = mesh.get_faces();
    if faces.len() != conn.num_faces {
        return Ok(Some(Err(format!(
            "the Draco stream decodes to {} faces and {} in its connectivity",
            faces.len(),
            conn.num_faces
        ))));
    }
    const NONE: usize = usize::MAX;
    let opposite: Vec<usize> = (0..corners)
        .map(|c| {
            conn.corner_table
                .opposite(CornerIdx::from(c))
                .map_or(NONE, usize::from)
        })
        .collect();
    let next = |c: usize| if c % 3 == 2 { c - 2 } else { c + 1 };
    let previous = |c: usize| if c.is_multiple_of(3) { c + 2 } else { c - 1 };
    let swing_right = |c: usize| match opposite.get(previous(c)) {
        Some(&o) if o < corners => previous(o),
        _ => NONE,
    };
    let streams = conn.num_attribute_data;
    // Whether the edge crossed stepping (swinging right) onto corner `c` is a seam of
    // attribute connectivity `i`: both corners of an interior seam edge carry its bit.
    let seam = |c: usize, i: usize| {
        conn.seam_bits
            .get(next(c))
            .is_some_and(|b| b & (1 << i) != 0)
    };

    let mut corner_point = vec![NONE; corners];
    let mut representative: Vec<usize> = Vec::new();
    let mut fan: Vec<usize> = Vec::new();
    for (v, first) in conn.vertex_corners.iter().enumerate() {
        let first = usize::from(*first);
        if first >= corners {
            continue; // an isolated vertex
        }
        // The fan clockwise from the left-most corner; open when it ends at a boundary.
        fan.clear();
        fan.push(first);
        let mut c = swing_right(first);
        while c != NONE && c != first {
            if fan.len() > corners {
                return Ok(Some(
                    Err("the Draco connectivity has a corner cycle".into()),
                ));
            }
            fan.push(c);
            c = swing_right(c);
        }
        let open = c == NONE;
        // Seam crossings per attribute connectivity: into fan[k] from fan[k - 1], and
        // for a closed fan into fan[0] from its last corner.
        let crossings = |i: usize| -> usize {
            let inner = fan[1..].iter().filter(|&&c| seam(c, i)).count();
            inner + usize::from(!open && seam(fan[0], i))
        };
        let counts: Vec<usize> = (0..streams).map(crossings).collect();
        // An attribute vertex changes at a seam crossing, except around a closed fan with one
        // crossing only (a seam that ends here): one attribute vertex on both sides.
        let changes = |c: usize| (0..streams).any(|i| seam(c, i) && (open || counts[i] >= 2));
        // Google's decoder starts a closed fan at the first change of the first attribute
        // connectivity that has one here, an open fan (a hole vertex) at its left-most corner.
        let hole = open || conn.is_vert_hole.get(v).copied().unwrap_or(false);
        let start = if hole {
            0
        } else {
            (0..streams)
                .find(|&i| counts[i] >= 2)
                .and_then(|i| (1..fan.len()).find(|&k| seam(fan[k], i)))
                .unwrap_or(0)
        };
        let n = fan.len();
        for step in 0..n {
            let c = fan[(start + step) % n];
            if step == 0 || changes(c) {
                corner_point[c] = representative.len();
                representative.push(c);
            } else {
                corner_point[c] = representative.len() - 1;
            }
        }
    }
    // The values of each point come from draco-oxide's point at its representative corner;
    // every other corner of it must agree.
    let attributes = mesh.get_attributes();
    let value = |a: &Attribute, p: usize| -> usize {
        a.point_map_as_slice()
            .map_or(p, |m| m.get(p).map_or(NONE, |&v| usize::from(v)))
    };
    let decoder_point = |c: usize| usize::from(faces[c / 3][c % 3]);
    for (c, &point) in corner_point.iter().enumerate() {
        let Some(&r) = representative.get(point) else {
            return Ok(Some(Err("a Draco corner belongs to no vertex".into())));
        };
        let (p, q) = (decoder_point(c), decoder_point(r));
        if p != q && attributes.iter().any(|a| value(a, p) != value(a, q)) {
            return Ok(Some(Err(format!(
                "the Draco stream's corners {c} and {r} are one vertex with different values"
            ))));
        }
    }
    let vertices = representative.iter().map(|&c| decoder_point(c)).collect();
    let faces = corner_point
        .chunks_exact(3)
        .map(|f| [f[0] as u32, f[1] as u32, f[2] as u32])
        .collect();
    Ok(Some(Ok((vertices, faces))))
}

impl Decoded {
    /// The stream's triangles, as vertex indices.
    pub(super) fn triangles(&self) -> Option<Vec<[u32; 3]>> {
        Some(self.faces.clone())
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
