//! A laid-out primitive's copy: the primitive that [`GltfSource::lay_out`] gave a new UV atlas
//! rebuilt with the atlas as a new `TEXCOORD_n`, its vertices copied at chart seams.
//!
//! glTF has one value of each attribute per vertex (§3.7.2.1), and a chart seam gives a vertex
//! two UVs, so the copy has one vertex per (input vertex, UV) pair of its triangles: every
//! attribute and morph target of the input vertex is copied to each, the triangles become a
//! `TRIANGLES` index list in the input's winding (the loader's triangles before a mirroring
//! matrix or orientation reversed any; degenerate ones, which cover nothing, are left out),
//! and vertices no triangle uses are left out. `_AO` is each input vertex's value, the map
//! is read at `TEXCOORD_n`.

use super::elements::{
    is_float, normalize_weights, refresh_any_bounds, refresh_bounds, unit_normals, Usage,
};
use super::occlusion::{atlas_materials, free_tex_coord, AtlasMaterials};
use super::write::{floats, Builder};
use super::ARRAY_BUFFER;
use crate::mesh::gltf::accessors::read_component;
use crate::mesh::gltf::document::{as_index, index};
use crate::mesh::gltf::{primitive_triangles, GltfSource, PrimitiveInstance};
use crate::mesh::Mesh;
use serde_json::{json, Map, Value};
use std::collections::{BTreeSet, HashMap};
use std::ops::Range;

const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// What the laid-out primitives are rebuilt with: the mesh and its new UVs, each instance's
/// faces, and the materials they take.
pub(super) struct AtlasPlan<'s> {
    mesh: &'s Mesh,
    /// The faces of each instance of the source, a range of the mesh's faces.
    faces: Vec<Range<usize>>,
    materials: AtlasMaterials,
}

impl<'s> AtlasPlan<'s> {
    pub(super) fn new(source: &GltfSource, mesh: &'s Mesh) -> Self {
        let mut faces = vec![0..0; source.instances.len()];
        for (f, k) in source.face_instances(mesh).into_iter().enumerate() {
            if let Some(range) = faces.get_mut(k) {
                if range.start == range.end {
                    *range = f..f + 1;
                } else {
                    range.end = f + 1;
                }
            }
        }
        AtlasPlan {
            mesh,
            faces,
            materials: atlas_materials(source),
        }
    }

    /// The materials the laid-out primitives take.
    pub(super) fn materials(&self) -> &AtlasMaterials {
        &self.materials
    }
}

/// The vertices of a laid-out primitive's copy and its triangles in them.
pub(super) struct Split {
    /// The input vertex of each output vertex.
    of: Vec<u32>,
    /// The UV of each output vertex.
    uvs: Vec<[f32; 2]>,
    /// The triangles, three output vertices each, back to back.
    indices: Vec<u32>,
}

/// What the rebuild of a laid-out primitive needs of the preserving writer (`preserve`): the
/// input's accessors and the output being built.
pub(super) trait Copier {
    /// Input accessor `i`: its JSON, the size of one element, its elements back to back.
    fn input_elements(&self, i: usize) -> Result<(Value, usize, Vec<u8>), String>;
    /// Appends an accessor of `bytes` to the output; returns its index.
    fn push(&mut self, a: Value, element: usize, bytes: &[u8], usage: Usage) -> usize;
    /// The output's buffer views and accessors.
    fn builder(&mut self) -> &mut Builder;
    /// Counts the normals rescaled and the vertices whose weights were renormalized.
    fn repaired(&mut self, normals: usize, weights: usize);
    /// The extensions left out so far.
    fn dropped_extensions(&mut self) -> &mut BTreeSet<String>;

    /// Instance `k`'s primitive rebuilt over the new atlas (see the module docs), with the
    /// instance's AO (`values`, the instances' vertices back to back; `COLOR_0` too when
    /// `color` and it has none); also whether an existing `COLOR_0` was kept.
    fn relaid_primitive(
        &mut self,
        primitive: &Value,
        k: usize,
        instance: &PrimitiveInstance,
        atlas: &AtlasPlan<'_>,
        (values, color): (&[f32], bool),
    ) -> Result<(Value, bool), String> {
        let split = self.split(primitive, instance, atlas, k)?;
        let n = free_tex_coord(primitive);
        let mut out = Map::new();
        if let Some(v) = primitive.get("extras") {
            out.insert("extras".into(), v.clone());
        }
        super::extensions::copy_kept(primitive, &mut out, self.dropped_extensions());
        let key = (index(primitive, "material"), n);
        if let Some(&m) = atlas.materials.of.get(&key) {
            out.insert("material".into(), json!(m));
        }
        let mut attributes = Map::new();
        let input = primitive.get("attributes").and_then(Value::as_object);
        let mut weights: Vec<(u32, String, Value, usize, Vec<u8>)> = Vec::new();
        for (name, a) in input.into_iter().flatten() {
            if name == "_AO" {
                continue; // replaced below
            }
            let (mut accessor, element, bytes) = self.gathered(a, name, &split.of)?;
            if let Some(set) = name.strip_prefix("WEIGHTS_").and_then(|s| s.parse().ok()) {
                weights.push((set, name.clone(), accessor, element, bytes));
                continue;
            }
            let mut bytes = bytes;
            if name == "NORMAL" && is_float(&accessor, "VEC3") {
                let fixed = unit_normals(&mut bytes);
                self.repaired(fixed, 0);
            }
            refresh_any_bounds(&mut accessor, &bytes);
            let out = self.push(accessor, element, &bytes, Usage::Vertex);
            attributes.insert(name.clone(), json!(out));
        }
        self.relaid_weights(weights, split.of.len(), &mut attributes);
        if let Some(targets) = primitive.get("targets").and_then(Value::as_array) {
            let mut copies = Vec::new();
            for target in targets {
                let mut copy = Map::new();
                for (name, a) in target.as_object().into_iter().flatten() {
                    let (mut accessor, element, bytes) = self.gathered(a, name, &split.of)?;
                    refresh_any_bounds(&mut accessor, &bytes);
                    let out = self.push(accessor, element, &bytes, Usage::Vertex);
                    copy.insert(name.clone(), json!(out));
                }
                copies.push(Value::Object(copy));
            }
            out.insert("targets".into(), Value::Array(copies));
        }
        let count = split.of.len();
        let v = self.builder().view(&floats(&split.uvs), Some(ARRAY_BUFFER));
        let uv = self.builder().accessor(v, FLOAT, "VEC2", count);
        attributes.insert(format!("TEXCOORD_{n}"), json!(uv));
        out.insert(
            "indices".into(),
            json!(self.index_accessor(&split.indices, count)),
        );
        let first = instance.first_vertex;
        let ao: Vec<f32> = split
            .of
            .iter()
            .map(|&v| values.get(first + v as usize).copied())
            .collect::<Option<_>>()
            .ok_or("a primitive instance lies outside the AO values")?;
        let kept_color = color && attributes.contains_key("COLOR_0");
        let add_color = color && !attributes.contains_key("COLOR_0");
        self.builder()
            .ao_attributes(&ao, add_color, &mut attributes);
        out.insert("attributes".into(), Value::Object(attributes));
        Ok((Value::Object(out), kept_color))
    }

    /// The vertices and triangles of instance `k`'s copy: the primitive's own triangles (in
    /// its winding), each corner with the UV the atlas gave the instance's face.
    fn split(
        &self,
        primitive: &Value,
        instance: &PrimitiveInstance,
        atlas: &AtlasPlan<'_>,
        k: usize,
    ) -> Result<Split, String> {
        let mesh = atlas.mesh;
        let uvs = mesh
            .corner_uvs
            .as_deref()
            .ok_or("the new atlas has no UVs")?;
        let indices: Vec<u32> = match primitive.get("indices") {
            Some(i) => {
                let i = as_index(i).ok_or("indices is not an index")?;
                let (a, element, bytes) = self.input_elements(i)?;
                let ct = a.get("componentType").and_then(Value::as_u64).unwrap_or(0);
                bytes
                    .chunks_exact(element)
                    .map(|e| read_component(e, ct as u32, false) as u32)
                    .collect()
            }
            None => (0..instance.vertex_count as u32).collect(),
        };
        let mode = primitive.get("mode").and_then(Value::as_u64).unwrap_or(4) as u32;
        let triangles = primitive_triangles(mode, &indices);
        let faces = atlas.faces.get(k).cloned().unwrap_or(0..0);
        let mismatch = || {
            format!(
                "mesh {} primitive {}: its triangles do not match the laid-out faces",
                instance.mesh, instance.primitive
            )
        };
        if triangles.len() != faces.len() {
            return Err(mismatch());
        }
        // Each corner's UV; a triangle flat in the layout (the atlas gives the corners of a
        // zero-area triangle one point) covers no texel, so its corners take a copy of their
        // vertex that a triangle with area made, where there is one, rather than a copy of
        // their own at that point.
        let mut corners: Vec<[(u32, [f32; 2]); 3]> = Vec::with_capacity(triangles.len());
        for (triangle, f) in triangles.iter().zip(faces) {
            let face = mesh.face(f);
            let start = mesh.polygon_starts[f] as usize;
            let mut corner = [(0, [0.0; 2]); 3];
            for (slot, &v) in corner.iter_mut().zip(triangle) {
                let loaded = (instance.first_vertex + v as usize) as u32;
                let c = face
                    .iter()
                    .position(|&w| w == loaded)
                    .ok_or_else(mismatch)?;
                *slot = (v, uvs[start + c]);
            }
            corners.push(corner);
        }
        let flat = |t: &[(u32, [f32; 2]); 3]| {
            let [a, b, c] = t.map(|(_, uv)| uv);
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) == 0.0
        };
        let mut split = Split {
            of: Vec::new(),
            uvs: Vec::new(),
            indices: vec![0; 3 * triangles.len()],
        };
        let mut id: HashMap<(u32, [u32; 2]), u32> = HashMap::new();
        let mut first_copy: HashMap<u32, u32> = HashMap::new();
        for pass_flat in [false, true] {
            for (t, corner) in corners.iter().enumerate() {
                if flat(corner) != pass_flat {
                    continue;
                }
                for (j, &(v, uv)) in corner.iter().enumerate() {
                    let reuse = pass_flat.then(|| first_copy.get(&v).copied()).flatten();
                    let next = split.of.len() as u32;
                    let at = reuse.unwrap_or_else(|| {
                        *id.entry((v, uv.map(f32::to_bits))).or_insert_with(|| {
                            split.of.push(v);
                            split.uvs.push(uv);
                            next
                        })
                    });
                    first_copy.entry(v).or_insert(at);
                    split.indices[3 * t + j] = at;
                }
            }
        }
        Ok(split)
    }

    /// Input accessor `a` (attribute `name`) gathered at the input vertices `of`: its JSON
    /// with the new count, its element size and its elements.
    fn gathered(
        &self,
        a: &Value,
        name: &str,
        of: &[u32],
    ) -> Result<(Value, usize, Vec<u8>), String> {
        let i = as_index(a).ok_or(format!("attribute {name} is not an index"))?;
        let (mut accessor, element, bytes) = self.input_elements(i)?;
        let mut out = Vec::with_capacity(of.len() * element);
        for &v in of {
            let at = v as usize * element;
            let e = bytes
                .get(at..at + element)
                .ok_or(format!("attribute {name} has fewer elements than POSITION"))?;
            out.extend_from_slice(e);
        }
        accessor["count"] = json!(of.len());
        Ok((accessor, element, out))
    }

    /// The `WEIGHTS_n` sets of a copy (gathered), renormalized together as the preserving
    /// writer does, into `attributes`.
    fn relaid_weights(
        &mut self,
        mut weights: Vec<(u32, String, Value, usize, Vec<u8>)>,
        count: usize,
        attributes: &mut Map<String, Value>,
    ) {
        weights.sort_by_key(|w| w.0);
        let float_vec4 = weights.iter().all(|w| is_float(&w.2, "VEC4"));
        if float_vec4 && !weights.is_empty() {
            let mut sets: Vec<&mut Vec<u8>> = weights.iter_mut().map(|w| &mut w.4).collect();
            let fixed = normalize_weights(&mut sets, count);
            self.repaired(0, fixed);
        }
        for (_, name, mut accessor, element, bytes) in weights {
            if is_float(&accessor, "VEC4") {
                refresh_bounds(&mut accessor, &bytes, 4);
            } else {
                refresh_any_bounds(&mut accessor, &bytes);
            }
            let out = self.push(accessor, element, &bytes, Usage::Vertex);
            attributes.insert(name, json!(out));
        }
    }

    /// A `TRIANGLES` index accessor of `indices` (into `count` vertices): unsigned shorts
    /// where they fit, else unsigned ints.
    fn index_accessor(&mut self, indices: &[u32], count: usize) -> usize {
        let (component_type, size, bytes): (u32, usize, Vec<u8>) = if count <= 65535 {
            let bytes = indices
                .iter()
                .flat_map(|&i| (i as u16).to_le_bytes())
                .collect();
            (UNSIGNED_SHORT, 2, bytes)
        } else {
            let bytes = indices.iter().flat_map(|&i| i.to_le_bytes()).collect();
            (UNSIGNED_INT, 4, bytes)
        };
        let a = json!({"componentType": component_type, "type": "SCALAR", "count": indices.len()});
        self.push(a, size, &bytes, Usage::Index)
    }
}
