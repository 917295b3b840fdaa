//! The scene: the default scene's node hierarchy walked depth-first with each node's world
//! matrix, and the triangle primitives of the meshes it places appended to one [`Mesh`].
//!
//! Implements, of the Khronos glTF 2.0 specification: scenes and the node hierarchy (§3.5:
//! default scene, disjoint strict trees), transforms (§3.5.3: `matrix` column-major, or
//! translation · rotation · scale), and mesh primitives and their topologies (§3.7.2.1: modes
//! `TRIANGLES`, `TRIANGLE_STRIP`, `TRIANGLE_FAN`; a mirroring world matrix reverses the
//! winding). The order and winding rules are in the [module docs](super).

use super::accessors::{Accessors, FLOAT};
use super::buffers::Buffers;
use super::document::{Node, Primitive, Root};
use super::material::{texture_space, TextureSpace};
use super::{at, error, syntax, PrimitiveInstance};
use crate::mesh::ply::Sink;
use crate::mesh::{LoadError, LoadErrorKind, LoadOptions, Mesh};
use std::path::Path;

/// Deeper node hierarchies than this are refused (the walk is iterative, so this is a sanity
/// limit, not a stack guard).
pub(super) const MAX_NODE_DEPTH: usize = 4096;

/// A 4×4 affine matrix, column-major as in glTF: element (row r, column c) is `m[4 * c + r]`.
pub(super) type Matrix = [f64; 16];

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
pub(super) fn instances(
    doc: &Root,
    path: &Path,
) -> Result<Vec<(Option<usize>, usize, Matrix)>, LoadError> {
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

/// Appends the triangle primitives of mesh instances to a [`Mesh`] (or any [`Sink`]), keeping
/// their `TEXCOORD_0` and where each came from.
pub(super) struct Geometry<'a> {
    path: &'a Path,
    /// Vertices appended so far (those of the sink, which may not hold them).
    vertices: usize,
    options: &'a LoadOptions,
    doc: &'a Root,
    pub(super) accessors: Accessors<'a>,
    /// The UVs of every vertex read so far, in each primitive's AO set (NaN for a primitive
    /// without usable ones); `None` when the sink keeps no UVs.
    uvs: Option<Vec<[f32; 2]>>,
    /// Whether each triangle primitive instance read so far had usable UVs (parallel to
    /// `instances`).
    pub(super) uv_read: Vec<bool>,
    /// The triangle primitive instances read so far.
    pub(super) instances: Vec<PrimitiveInstance>,
    /// Their materials' texture spaces (parallel to `instances`).
    pub(super) texture_spaces: Vec<Option<TextureSpace>>,
    /// The whole document, for the materials.
    json: &'a serde_json::Value,
}

impl<'a> Geometry<'a> {
    pub(super) fn new(
        path: &'a Path,
        options: &'a LoadOptions,
        doc: &'a Root,
        buffers: Buffers<'a>,
        json: &'a serde_json::Value,
    ) -> Self {
        Geometry {
            path,
            vertices: 0,
            options,
            doc,
            accessors: Accessors::with_buffers(path, doc, buffers),
            uvs: Some(Vec::new()),
            uv_read: Vec::new(),
            instances: Vec::new(),
            texture_spaces: Vec::new(),
            json,
        }
    }

    /// Reads no texture coordinates (for a sink that does not keep them).
    pub(super) fn without_uvs(mut self) -> Self {
        self.uvs = None;
        self
    }

    /// The texture coordinates read, per corner of `mesh`'s faces, when every triangle
    /// primitive had usable ones (see [`Mesh::corner_uvs`]).
    pub(super) fn corner_uvs(&self, mesh: &Mesh) -> Option<Vec<[f32; 2]>> {
        self.uvs
            .as_ref()
            .filter(|_| self.uv_read.iter().all(|&read| read))
            .filter(|uvs| uvs.len() == mesh.positions.len() && !mesh.polygons.is_empty())
            .and_then(|uvs| {
                mesh.polygons
                    .iter()
                    .map(|&i| uvs.get(i as usize).copied())
                    .collect()
            })
    }

    /// The UVs of every vertex read when some triangle primitives had usable ones and others
    /// none (NaN for theirs); empty otherwise.
    pub(super) fn partial_uvs(&mut self) -> Vec<[f32; 2]> {
        let some = self.uv_read.iter().any(|&r| r);
        let all = self.uv_read.iter().all(|&r| r);
        match self.uvs.take() {
            Some(uvs) if some && !all => uvs,
            _ => Vec::new(),
        }
    }

    /// Appends the triangle primitives of mesh `m`, placed by `node` with the world matrix
    /// `world`, to `out`: the vertices of each (see the [module docs](super) for the order) and
    /// its triangles as 3-gons in those vertices' indices.
    pub(super) fn append_mesh(
        &mut self,
        out: &mut impl Sink,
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
            let first_vertex = self.vertices;
            if self.append_primitive(out, m, p, primitive, world)? {
                let space = primitive.material.and_then(|m| texture_space(self.json, m));
                self.texture_spaces.push(space);
                self.instances.push(PrimitiveInstance {
                    node,
                    mesh: m,
                    primitive: p,
                    first_vertex,
                    vertex_count: self.vertices - first_vertex,
                });
            }
        }
        Ok(())
    }

    fn append_primitive(
        &mut self,
        out: &mut impl Sink,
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
        let base = self.vertices;
        let count = self.accessors.accessor(position_accessor)?.count;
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
        let vertex_count = self.accessors.read_positions(
            position_accessor,
            |p| transform_point(world, p),
            out,
            base,
        )?;
        self.vertices = base + vertex_count;
        if let Some(mut uvs) = self.uvs.take() {
            let start = uvs.len();
            let read = self.read_uvs(primitive, vertex_count, &mut uvs);
            if !read {
                // Kept in place, so that the vertices of later primitives keep their UVs.
                uvs.truncate(start);
                uvs.resize(start + vertex_count, [f32::NAN; 2]);
            }
            self.uv_read.push(read);
            self.uvs = Some(uvs);
        }

        // Indices: check the accessor and the triangle limit, then read them (each checked
        // against the vertex count) into triangles.
        let indices = match primitive.indices {
            Some(a) => Some((a, self.accessors.index_layout(a)?)),
            None => None,
        };
        // vertex_count ≤ u32::MAX was checked with the vertex limit above.
        let n = indices.as_ref().map_or(vertex_count, |(_, l)| l.count);
        let triangle_count = Triangles::count(mode, n);
        let triangle_total = out.triangle_count() as u64 + triangle_count as u64;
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

        let mut triangles = Triangles::new(mode, n, determinant3(world) < 0.0, base as u32);
        match indices {
            Some((a, layout)) => self
                .accessors
                .read_indices(a, &layout, vertex_count, |i| triangles.push(i, out))?,
            None => (0..vertex_count as u32).for_each(|i| triangles.push(i, out)),
        }
        debug_assert_eq!(triangles.emitted, triangle_count);
        Ok(true)
    }
}

impl Geometry<'_> {
    /// Appends to `uvs` the `vertex_count` UVs of `primitive` in the set its material's AO is
    /// read with (TEXCOORD_0 without a material), in the material's texture space (its
    /// KHR_texture_transform applied); false, with `uvs` in any state past its old length,
    /// when there are none that can be used.
    fn read_uvs(
        &mut self,
        primitive: &Primitive,
        vertex_count: usize,
        uvs: &mut Vec<[f32; 2]>,
    ) -> bool {
        let start = uvs.len();
        let space = primitive.material.and_then(|m| texture_space(self.json, m));
        let set = format!("TEXCOORD_{}", space.map_or(0, |s| s.tex_coord));
        if self
            .accessors
            .read_uvs(primitive, &set, vertex_count, uvs)
            .is_none()
        {
            return false;
        }
        // Unnormalized integers (KHR_mesh_quantization) mean something only through such a
        // transform; without one they are no texture coordinates.
        let transform = space.map(|s| s.transform).filter(|t| !t.is_identity());
        let integers = primitive
            .attributes
            .get(&set)
            .and_then(|&a| self.accessors.accessor(a).ok())
            .is_some_and(|a| a.component_type != FLOAT && !a.normalized);
        match transform {
            Some(t) => {
                for uv in &mut uvs[start..] {
                    *uv = t.apply(*uv);
                }
                true
            }
            None => !integers,
        }
    }
}

/// The triangles of a primitive of `mode` (4, 5 or 6) with the index sequence `indices`, in
/// the primitive's own vertex numbers and winding, without the degenerate ones: the faces the
/// loader appends for it, in their order, before a mirroring world matrix or orientation
/// reverses any.
pub(crate) fn primitive_triangles(mode: u32, indices: &[u32]) -> Vec<[u32; 3]> {
    struct Collect(Vec<[u32; 3]>);
    impl Sink for Collect {
        fn vertex(&mut self, _k: usize, _p: [f64; 3]) {}
        fn polygon(&mut self, poly: &[u32]) {
            self.0.push([poly[0], poly[1], poly[2]]);
        }
        fn dropped(&mut self) {}
        fn triangle_count(&self) -> usize {
            self.0.len()
        }
    }
    let mut triangles = Triangles::new(mode, indices.len(), false, 0);
    let mut out = Collect(Vec::with_capacity(triangles.count));
    for &i in indices {
        triangles.push(i, &mut out);
    }
    out.0
}

/// The triangles of a primitive's index sequence, assembled index by index as they are read
/// (mode 4 `TRIANGLES`, 5 `TRIANGLE_STRIP`, 6 `TRIANGLE_FAN`; the forms of the
/// [module docs](super)) and handed to a [`Sink`]: degenerate ones are dropped, the others
/// reversed under a mirroring world matrix and offset by the primitive's first vertex.
struct Triangles {
    mode: u32,
    /// Indices seen so far.
    seen: usize,
    /// The first index (of a fan).
    first: u32,
    /// The two indices before this one.
    last: [u32; 2],
    /// Triangles handed on so far, and how many the primitive has (one or two `TRIANGLES`
    /// indices after the last whole triangle are ignored).
    emitted: usize,
    count: usize,
    flip: bool,
    base: u32,
}

impl Triangles {
    /// For `n` indices of `mode`, reversed when `flip`, offset by `base`.
    fn new(mode: u32, n: usize, flip: bool, base: u32) -> Self {
        Triangles {
            mode,
            seen: 0,
            first: 0,
            last: [0; 2],
            emitted: 0,
            count: Triangles::count(mode, n),
            flip,
            base,
        }
    }

    /// The triangles `n` indices of `mode` make (one or two `TRIANGLES` indices after the
    /// last whole triangle make none).
    fn count(mode: u32, n: usize) -> usize {
        match mode {
            4 => n / 3,
            _ => n.saturating_sub(2),
        }
    }

    fn push(&mut self, i: u32, out: &mut impl Sink) {
        let k = self.seen;
        self.seen += 1;
        let [p, q] = self.last;
        self.last = [q, i];
        if k == 0 {
            self.first = i;
        }
        let triangle = match self.mode {
            4 if k % 3 == 2 => [p, q, i],
            4 => return,
            _ if k < 2 => return,
            // Strip triangle t = k − 2: (i_t, i_t+1, i_t+2), or (i_t+1, i_t, i_t+2) for odd t.
            5 if k.is_multiple_of(2) => [p, q, i],
            5 => [q, p, i],
            // Fan triangle t = k − 2: (i_0, i_t+1, i_t+2).
            _ => [self.first, q, i],
        };
        if self.emitted == self.count {
            return;
        }
        self.emitted += 1;
        let [a, b, c] = triangle;
        if a == b || b == c || a == c {
            out.dropped();
            return;
        }
        let (b, c) = if self.flip { (c, b) } else { (b, c) };
        out.polygon(&[self.base + a, self.base + b, self.base + c]);
    }
}
