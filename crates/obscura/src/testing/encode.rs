//! Encoders of test files: a scene written in every format the loaders read (OBJ, PLY ascii /
//! binary little- and big-endian / double, STL ascii / binary, glTF with a data URI or an
//! external buffer, GLB), so that valid files of different formats can be checked against each
//! other, and malformed files can be made by breaking a known-good one in exactly one place.
//! The CLI's hostile-input corpus, the loaders' tests and the fuzz targets' seeds are made here.
//!
//! Formats as specified by: Wavefront OBJ (Appendix B1 of the Advanced Visualizer manual), Greg
//! Turk's "The PLY Polygon File Format" (1994), 3D Systems' "StereoLithography Interface
//! Specification" (1989), and Khronos glTF 2.0 (§3.6 buffers and accessors, §4.4 GLB).

use crate::mesh::Mesh;
use serde_json::{json, Value};

/// A triangle mesh to encode. Coordinates are multiples of 1/4 of small magnitude, so they are
/// exact in `f32` (binary PLY, STL, glTF) and print exactly in decimal (OBJ, ascii PLY/STL): every
/// encoding of a scene loads to bitwise the same positions.
#[derive(Clone, Debug)]
pub struct Scene {
    pub positions: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Scene {
    /// The vertices and triangles of `mesh`.
    pub fn of(mesh: &Mesh) -> Scene {
        Scene {
            positions: mesh.positions.clone(),
            triangles: mesh.triangles.clone(),
        }
    }
}

/// The reference scene: a 4 × 4 ground grid (25 vertices, 32 triangles) with an open-bottomed
/// box (8 vertices, 10 triangles) standing on it and a low roof (15 vertices, 16 triangles) over
/// one side, so that ground vertices under the roof are strongly occluded, those near the box
/// a little, and those in the open not at all: 48 vertices, 58 triangles. No two vertices coincide (STL welds
/// coincident corners), and vertices are numbered in the order the triangles first use them,
/// so STL's first-seen welding order is the file's order too.
pub fn reference() -> Scene {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let n = 4u32;
    for j in 0..=n {
        for i in 0..=n {
            positions.push([i as f64, j as f64, 0.0]);
        }
    }
    let g = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            triangles.push([g(i, j), g(i + 1, j), g(i + 1, j + 1)]);
            triangles.push([g(i, j), g(i + 1, j + 1), g(i, j + 1)]);
        }
    }
    // Box corners: x, y in {1.25, 2.75}, z in {0, 1.5}; outward winding.
    let b = positions.len() as u32;
    for &z in &[0.0, 1.5] {
        for &(x, y) in &[(1.25, 1.25), (2.75, 1.25), (2.75, 2.75), (1.25, 2.75)] {
            positions.push([x, y, z]);
        }
    }
    let quads = [
        [0, 1, 5, 4], // y = 1.25
        [1, 2, 6, 5], // x = 2.75
        [2, 3, 7, 6], // y = 2.75
        [3, 0, 4, 7], // x = 1.25
        [4, 5, 6, 7], // top
    ];
    for q in quads {
        triangles.push([b + q[0], b + q[1], b + q[2]]);
        triangles.push([b + q[0], b + q[2], b + q[3]]);
    }
    // A roof facing down: 3 × 5 vertices at z = 0.5 over x in [0.25, 1], y in [0.25, 3.75];
    // the ground vertices under it are strongly occluded.
    let r0 = positions.len() as u32;
    for j in 0..5 {
        for i in 0..3 {
            positions.push([0.25 + 0.375 * i as f64, 0.25 + 0.875 * j as f64, 0.5]);
        }
    }
    let roof = |i: u32, j: u32| r0 + j * 3 + i;
    for j in 0..4 {
        for i in 0..2 {
            // Clockwise seen from above: the normal points down.
            triangles.push([roof(i, j), roof(i + 1, j + 1), roof(i + 1, j)]);
            triangles.push([roof(i, j), roof(i, j + 1), roof(i + 1, j + 1)]);
        }
    }
    first_use_order(Scene {
        positions,
        triangles,
    })
}

/// Renumbers vertices in the order the triangles first use them (unused ones last).
fn first_use_order(s: Scene) -> Scene {
    let mut new_of = vec![u32::MAX; s.positions.len()];
    let mut order = Vec::new();
    for t in &s.triangles {
        for &v in t {
            if new_of[v as usize] == u32::MAX {
                new_of[v as usize] = order.len() as u32;
                order.push(v);
            }
        }
    }
    for v in 0..s.positions.len() as u32 {
        if new_of[v as usize] == u32::MAX {
            new_of[v as usize] = order.len() as u32;
            order.push(v);
        }
    }
    Scene {
        positions: order.iter().map(|&v| s.positions[v as usize]).collect(),
        triangles: s
            .triangles
            .iter()
            .map(|t| t.map(|v| new_of[v as usize]))
            .collect(),
    }
}

/// A regular `n`-gon of radius 1 in the z = 0 plane, as one polygon.
pub fn ngon(n: usize) -> (Vec<[f64; 3]>, Vec<u32>) {
    let positions = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [a.cos(), a.sin(), 0.0]
        })
        .collect();
    (positions, (0..n as u32).collect())
}

/// The scene as OBJ text with 1-based `f a b c` lines, lines ending in `eol`, coordinates
/// printed as `{x}{exponent}` (e.g. exponent `"e30"` scales the scene by 10³⁰ exactly as decimal
/// text does).
pub fn obj_with(scene: &Scene, eol: &str, exponent: &str) -> Vec<u8> {
    let mut s = String::from("# obscura corpus\n").replace('\n', eol);
    for p in &scene.positions {
        s += &format!(
            "v {}{exponent} {}{exponent} {}{exponent}{eol}",
            p[0], p[1], p[2]
        );
    }
    for t in &scene.triangles {
        s += &format!("f {} {} {}{eol}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.into_bytes()
}

/// The scene as OBJ text ([`obj_with`] with `\n` line ends and no exponent).
pub fn obj(scene: &Scene) -> Vec<u8> {
    obj_with(scene, "\n", "")
}

/// A value in a PLY data section, in the encoding of the file.
#[derive(Clone, Copy, Debug)]
pub enum PlyValue {
    I8(i8),
    U8(u8),
    I16(i16),
    U16(u16),
    I32(i32),
    U32(u32),
    F32(f32),
    F64(f64),
}

/// The PLY encodings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyFormat {
    Ascii,
    BinaryLe,
    BinaryBe,
}

impl PlyFormat {
    /// Every encoding, ascii first.
    pub const ALL: [PlyFormat; 3] = [PlyFormat::Ascii, PlyFormat::BinaryLe, PlyFormat::BinaryBe];

    /// The encoding's name in the `format` line.
    pub fn name(self) -> &'static str {
        match self {
            PlyFormat::Ascii => "ascii",
            PlyFormat::BinaryLe => "binary_little_endian",
            PlyFormat::BinaryBe => "binary_big_endian",
        }
    }
}

/// `ply`, the format line, `header` (element and property lines), `end_header`, then the
/// records, one per element record.
pub fn ply_raw(format: PlyFormat, header: &str, records: &[Vec<PlyValue>]) -> Vec<u8> {
    let mut out = format!("ply\nformat {} 1.0\n{header}end_header\n", format.name()).into_bytes();
    for rec in records {
        if format == PlyFormat::Ascii {
            let words: Vec<String> = rec
                .iter()
                .map(|v| match *v {
                    PlyValue::I8(x) => x.to_string(),
                    PlyValue::U8(x) => x.to_string(),
                    PlyValue::I16(x) => x.to_string(),
                    PlyValue::U16(x) => x.to_string(),
                    PlyValue::I32(x) => x.to_string(),
                    PlyValue::U32(x) => x.to_string(),
                    PlyValue::F32(x) => x.to_string(),
                    PlyValue::F64(x) => x.to_string(),
                })
                .collect();
            out.extend_from_slice(words.join(" ").as_bytes());
            out.push(b'\n');
            continue;
        }
        let be = format == PlyFormat::BinaryBe;
        for v in rec {
            macro_rules! put {
                ($x:expr) => {
                    if be {
                        out.extend_from_slice(&$x.to_be_bytes())
                    } else {
                        out.extend_from_slice(&$x.to_le_bytes())
                    }
                };
            }
            match *v {
                PlyValue::I8(x) => put!(x),
                PlyValue::U8(x) => put!(x),
                PlyValue::I16(x) => put!(x),
                PlyValue::U16(x) => put!(x),
                PlyValue::I32(x) => put!(x),
                PlyValue::U32(x) => put!(x),
                PlyValue::F32(x) => put!(x),
                PlyValue::F64(x) => put!(x),
            }
        }
    }
    out
}

/// The scene as PLY: `x y z` as `float` (or `double`), an extra `uchar` property (`quality`) after
/// them unless `plain`, and faces as `list uchar int vertex_indices`.
pub fn ply(scene: &Scene, format: PlyFormat, double: bool, plain: bool) -> Vec<u8> {
    let ty = if double { "double" } else { "float" };
    let mut header = format!(
        "comment obscura corpus\nelement vertex {}\nproperty {ty} x\nproperty {ty} y\nproperty {ty} z\n",
        scene.positions.len()
    );
    if !plain {
        header += "property uchar quality\n";
    }
    header += &format!(
        "element face {}\nproperty list uchar int vertex_indices\n",
        scene.triangles.len()
    );
    let mut records = Vec::new();
    for p in &scene.positions {
        let mut r: Vec<PlyValue> = p
            .iter()
            .map(|&c| {
                if double {
                    PlyValue::F64(c)
                } else {
                    PlyValue::F32(c as f32)
                }
            })
            .collect();
        if !plain {
            r.push(PlyValue::U8(7));
        }
        records.push(r);
    }
    for t in &scene.triangles {
        let mut r = vec![PlyValue::U8(3)];
        r.extend(t.iter().map(|&i| PlyValue::I32(i as i32)));
        records.push(r);
    }
    ply_raw(format, &header, &records)
}

/// The scene as binary STL with the given 80-byte header text (padded with spaces).
pub fn stl_binary(scene: &Scene, header: &str) -> Vec<u8> {
    let mut out = header.as_bytes().to_vec();
    out.resize(80, b' ');
    out.extend_from_slice(&(scene.triangles.len() as u32).to_le_bytes());
    for t in &scene.triangles {
        out.extend_from_slice(&[0u8; 12]); // normal: ignored by the reader
        for &v in t {
            for c in scene.positions[v as usize] {
                out.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&0u16.to_le_bytes());
    }
    out
}

/// The scene as ascii STL.
pub fn stl_ascii(scene: &Scene) -> Vec<u8> {
    let mut s = String::from("solid corpus\n");
    for t in &scene.triangles {
        s += "  facet normal 0 0 1\n    outer loop\n";
        for &v in t {
            let p = scene.positions[v as usize];
            s += &format!("      vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        s += "    endloop\n  endfacet\n";
    }
    s += "endsolid corpus\n";
    s.into_bytes()
}

/// The scene as a glTF document and its one buffer: positions (`FLOAT VEC3`, bufferView 0,
/// accessor 0) then indices (`UNSIGNED_INT SCALAR`, bufferView 1, accessor 1). The buffer has no
/// `uri`: set one with [`with_uri`] or pack both with [`glb`].
pub fn gltf(scene: &Scene) -> (Value, Vec<u8>) {
    let mut bin = Vec::new();
    for p in &scene.positions {
        for &c in p {
            bin.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    let positions_len = bin.len();
    for t in &scene.triangles {
        for &i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let indices_len = bin.len() - positions_len;
    let (lo, hi) = bounds(&scene.positions);
    let doc = json!({
        "asset": { "version": "2.0", "generator": "obscura corpus" },
        "scene": 0,
        "scenes": [ { "nodes": [0] } ],
        "nodes": [ { "mesh": 0 } ],
        "meshes": [ { "primitives": [ { "attributes": { "POSITION": 0 }, "indices": 1, "mode": 4 } ] } ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": scene.positions.len(), "type": "VEC3",
              "min": lo, "max": hi },
            { "bufferView": 1, "componentType": 5125, "count": scene.triangles.len() * 3, "type": "SCALAR" }
        ],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": positions_len },
            { "buffer": 0, "byteOffset": positions_len, "byteLength": indices_len }
        ],
        "buffers": [ { "byteLength": bin.len() } ]
    });
    (doc, bin)
}

fn bounds(p: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in p {
        for a in 0..3 {
            lo[a] = lo[a].min(q[a]);
            hi[a] = hi[a].max(q[a]);
        }
    }
    (lo, hi)
}

/// `doc` with buffer 0's `uri` set.
pub fn with_uri(mut doc: Value, uri: &str) -> Value {
    doc["buffers"][0]["uri"] = Value::String(uri.to_string());
    doc
}

/// A base64 `data:` URI of `bytes`.
pub fn data_uri(bytes: &[u8]) -> String {
    use base64::Engine as _;
    let text = base64::engine::general_purpose::STANDARD.encode(bytes);
    format!("data:application/octet-stream;base64,{text}")
}

/// The JSON chunk of a GLB (parsed) and its BIN chunk (empty when it has none): the inverse of
/// [`glb`], for tests that read a file obscura wrote. Panics on anything but a GLB.
pub fn split_glb(bytes: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(bytes.get(..4), Some(&b"glTF"[..]), "not a GLB");
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().expect("a GLB header")) as usize;
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).expect("a JSON chunk");
    let bin = bytes.get(20 + json_len + 8..).unwrap_or_default().to_vec();
    (doc, bin)
}

/// A GLB container: the JSON chunk (padded with spaces) and, if non-empty, the BIN chunk
/// (padded with zeros).
pub fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).expect("serializable");
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

/// A `.gltf` file's bytes: the document as pretty JSON.
pub fn gltf_text(doc: &Value) -> Vec<u8> {
    serde_json::to_vec_pretty(doc).expect("serializable")
}

pub use crate::output::gltf::write::floats;
/// The glTF writer's buffer builder, for documents built in code.
pub(crate) use crate::output::gltf::write::Builder;

/// What the glTF documents built in code ([`gltf_zoo`], the glTF reader's tests) add to the
/// writer's own buffer [`Builder`]: strides, accessor offsets and normalized integers, which the
/// writer never writes (an `impl` of the writer's type here, with the tests' encoders).
impl Builder {
    /// A buffer view of `bytes` (4-byte aligned in the buffer), with `stride` if given.
    pub(crate) fn strided_view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        let v = self.view(bytes, None);
        if let Some(s) = stride {
            self.views[v]["byteStride"] = json!(s);
        }
        v
    }

    /// An accessor of `count` elements of `kind` (`VEC3`, `SCALAR`, ...) and
    /// `component_type`, `offset` bytes into `view`.
    pub(crate) fn accessor_at(
        &mut self,
        view: usize,
        offset: usize,
        component_type: u32,
        normalized: bool,
        count: usize,
        kind: &str,
    ) -> usize {
        let a = self.accessor(view, component_type, kind, count);
        self.accessors[a]["byteOffset"] = json!(offset);
        self.accessors[a]["normalized"] = json!(normalized);
        a
    }

    /// Float positions in a view of their own, tightly packed.
    pub(crate) fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let v = self.view(&floats(p), None);
        self.accessor_at(v, 0, 5126, false, p.len(), "VEC3")
    }
}

/// Indices of `size` bytes each (1, 2 or 4), in a view of their own.
fn zoo_indices(g: &mut Builder, i: &[u32], size: usize) -> usize {
    let bytes: Vec<u8> = i
        .iter()
        .flat_map(|&x| x.to_le_bytes()[..size].to_vec())
        .collect();
    let v = g.view(&bytes, None);
    let ty = match size {
        1 => 5121,
        2 => 5123,
        _ => 5125,
    };
    g.accessor_at(v, 0, ty, false, i.len(), "SCALAR")
}

fn zoo_grid(w: usize, h: usize) -> (Vec<[f32; 3]>, Vec<u32>) {
    let mut p = Vec::new();
    for r in 0..h {
        for c in 0..w {
            p.push([
                c as f32 * 0.25,
                r as f32 * 0.25,
                ((c * r) % 5) as f32 * 0.125,
            ]);
        }
    }
    let mut t = Vec::new();
    for r in 0..h - 1 {
        for c in 0..w - 1 {
            let a = (r * w + c) as u32;
            let (b, d) = (a + 1, a + w as u32);
            t.extend_from_slice(&[a, b, d, b, d + 1, d]);
        }
    }
    (p, t)
}

/// A glTF scene (document and its one buffer, without a `uri`) that uses every geometry
/// layout the loader reads, for checking one reader against another (the streamed one against
/// the load): a nested node hierarchy with translation, (slightly unnormalized) rotation,
/// scale, `matrix` and mirroring transforms, a mesh placed twice, a second scene that is not
/// the default, and primitives with
/// - float positions interleaved with normals (`byteStride` 24) and `UNSIGNED_SHORT`
///   indices, a degenerate triangle and two indices left over;
/// - a points primitive and a primitive without `POSITION` (both skipped);
/// - `UNSIGNED_BYTE` indices with a degenerate triangle;
/// - a `TRIANGLE_STRIP` of `UNSIGNED_INT` indices joining rows by degenerate triangles, over
///   positions at `byteStride` 16;
/// - a non-indexed `TRIANGLE_FAN` of unnormalized `UNSIGNED_BYTE` positions (`byteStride` 4);
/// - non-indexed triangles with a vertex left over;
/// - normalized `SHORT` positions (`byteStride` 8).
///
/// Loaded: 1003 vertices, 1692 triangles, 31 degenerate ones dropped.
pub fn gltf_zoo() -> (Value, Vec<u8>) {
    let mut g = Builder::default();
    let f32s = |p: &[[f32; 3]], pad: usize| -> Vec<u8> {
        p.iter()
            .flat_map(|v| {
                let mut b: Vec<u8> = v.iter().flat_map(|c| c.to_le_bytes()).collect();
                b.resize(12 + pad, 0);
                b
            })
            .collect()
    };

    // A: interleaved positions and normals, u16 indices.
    let (pa, mut ta) = zoo_grid(20, 15);
    let mut interleaved = Vec::new();
    for p in &pa {
        interleaved.extend(p.iter().flat_map(|c| c.to_le_bytes()));
        interleaved.extend([0f32, 0.0, 1.0].iter().flat_map(|c| c.to_le_bytes()));
    }
    let v = g.strided_view(&interleaved, Some(24));
    let a_pos = g.accessor_at(v, 0, 5126, false, pa.len(), "VEC3");
    let a_normal = g.accessor_at(v, 12, 5126, false, pa.len(), "VEC3");
    ta.extend_from_slice(&[5, 5, 6, 1, 2]);
    let a_idx = zoo_indices(&mut g, &ta, 2);

    // B: u8 indices.
    let (pb, mut tb) = zoo_grid(12, 10);
    let b_pos = g.positions(&pb);
    tb.extend_from_slice(&[7, 8, 7]);
    let b_idx = zoo_indices(&mut g, &tb, 1);

    // C: a strip of u32 indices over positions at stride 16.
    let (w, h) = (16usize, 9usize);
    let (pc, _) = zoo_grid(w, h);
    let mut strip = Vec::new();
    for r in 0..h - 1 {
        if r > 0 {
            strip.push(*strip.last().unwrap());
            strip.push(((r + 1) * w) as u32);
        }
        for c in 0..w {
            strip.push(((r + 1) * w + c) as u32);
            strip.push((r * w + c) as u32);
        }
    }
    let v = g.strided_view(&f32s(&pc, 4), Some(16));
    let c_pos = g.accessor_at(v, 0, 5126, false, pc.len(), "VEC3");
    let c_idx = zoo_indices(&mut g, &strip, 4);

    // D: a fan of unnormalized u8 positions, not indexed.
    let mut fan = vec![[8u8, 8, 1, 0]];
    for k in 0..=24 {
        let a = (k % 24) as f64 * std::f64::consts::TAU / 24.0;
        let (x, y) = (8.0 + 7.0 * a.cos(), 8.0 + 7.0 * a.sin());
        fan.push([x.round() as u8, y.round() as u8, (k % 3) as u8, 0]);
    }
    let v = g.strided_view(&fan.concat(), Some(4));
    let d_pos = g.accessor_at(v, 0, 5121, false, fan.len(), "VEC3");

    // E: non-indexed triangles, one vertex left over.
    let soup: Vec<[f32; 3]> = (0..13)
        .map(|k| {
            let k = k as f32;
            [k * 0.5, (k * 0.75) % 2.0, (k * 0.25) % 1.5]
        })
        .collect();
    let e_pos = g.positions(&soup);

    // F: normalized i16 positions at stride 8, u16 indices.
    let (pf, tf) = zoo_grid(10, 10);
    let mut shorts = Vec::new();
    for p in &pf {
        for c in p {
            shorts.extend_from_slice(&((c * 3000.0) as i16).to_le_bytes());
        }
        shorts.extend_from_slice(&[0, 0]);
    }
    let v = g.strided_view(&shorts, Some(8));
    let f_pos = g.accessor_at(v, 0, 5122, true, pf.len(), "VEC3");
    let f_idx = zoo_indices(&mut g, &tf, 2);

    let doc = json!({
        "asset": { "version": "2.0", "generator": "obscura test zoo" },
        "scene": 0,
        "scenes": [ { "nodes": [0] }, { "nodes": [7] } ],
        "nodes": [
            { "children": [1, 2, 5] },
            { "mesh": 0, "translation": [4.0, 0.0, 0.0],
              "rotation": [0.0, 0.38268343, 0.0, 0.9238795], "scale": [1.0, 2.0, 1.0] },
            { "matrix": [0.0, 1.0, 0.0, 0.0,  -1.0, 0.0, 0.0, 0.0,  0.0, 0.0, 1.0, 0.0,
                         0.0, 5.0, 0.0, 1.0], "children": [3] },
            { "mesh": 1, "scale": [-1.0, 1.0, 1.0], "translation": [2.0, 0.0, 0.0],
              "children": [4] },
            { "mesh": 0, "translation": [0.0, 0.0, 3.0] },
            { "mesh": 2, "translation": [-6.0, 0.0, 0.0], "scale": [0.25, 0.25, 0.25],
              "children": [6] },
            { "mesh": 3, "rotation": [0.6, 0.0, 0.0, 0.8],
              "translation": [0.0, 0.0, 10.0] },
            { "mesh": 1 }
        ],
        "meshes": [
            { "primitives": [
                { "attributes": { "POSITION": a_pos, "NORMAL": a_normal }, "indices": a_idx },
                { "attributes": { "POSITION": a_pos }, "mode": 0 },
                { "attributes": { "NORMAL": a_normal }, "indices": a_idx }
            ] },
            { "primitives": [
                { "attributes": { "POSITION": b_pos }, "indices": b_idx, "mode": 4 },
                { "attributes": { "POSITION": c_pos }, "indices": c_idx, "mode": 5 }
            ] },
            { "primitives": [
                { "attributes": { "POSITION": d_pos }, "mode": 6 },
                { "attributes": { "POSITION": e_pos } }
            ] },
            { "primitives": [ { "attributes": { "POSITION": f_pos }, "indices": f_idx } ] }
        ],
        "accessors": g.accessors,
        "bufferViews": g.views,
        "buffers": [ { "byteLength": g.bin.len() } ]
    });
    (doc, g.bin)
}

/// [`gltf_zoo`] written into `dir` in every container the loader reads, as the files' paths:
/// a GLB with an unknown chunk after its BIN chunk; a `.gltf` with its buffer in a `.bin`
/// file beside it; a `.gltf` with a `data:` URI; a GLB whose odd-numbered buffer views are in
/// a second buffer, an external file (a copy of the BIN chunk); and GLB bytes named `.gltf`.
pub fn gltf_zoo_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let (doc, bin) = gltf_zoo();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).expect("writable test folder");
        path
    };
    let mut glb_bytes = glb(&doc, &bin);
    glb_bytes.extend_from_slice(&4u32.to_le_bytes());
    glb_bytes.extend_from_slice(b"XTRA\x01\x02\x03\x04");
    let total = glb_bytes.len() as u32;
    glb_bytes[8..12].copy_from_slice(&total.to_le_bytes());
    write("zoo.bin", &bin);
    write("zoo-copy.bin", &bin);
    let mut two = doc.clone();
    two["buffers"] = json!([{ "byteLength": bin.len() },
                            { "byteLength": bin.len(), "uri": "zoo-copy.bin" }]);
    if let Some(views) = two["bufferViews"].as_array_mut() {
        for (k, v) in views.iter_mut().enumerate() {
            v["buffer"] = json!(k % 2);
        }
    }
    vec![
        write("zoo.glb", &glb_bytes),
        write("zoo.gltf", &gltf_text(&with_uri(doc.clone(), "zoo.bin"))),
        write(
            "zoo-data.gltf",
            &gltf_text(&with_uri(doc.clone(), &data_uri(&bin))),
        ),
        write("zoo-two.glb", &glb(&two, &bin)),
        write("zoo-glb-bytes.gltf", &glb(&doc, &bin)),
    ]
}
