//! The glTF reader's tests: documents built in code (one binary buffer and the JSON arrays that
//! point into it) for each rule of the module docs, malformed and hostile files, a real mesh
//! round-tripped, and fuzzing.

use super::accessors::{BYTE, FLOAT, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT};
use super::buffers::{decode_base64, decode_base64_canonical};
use super::glb::{CHUNK_BIN, CHUNK_JSON};
use super::scene::MAX_NODE_DEPTH;
use super::*;
use crate::mesh::{load, load_bytes, Format};
use crate::testing::encode::{self, Builder};
use base64::Engine as _;
use proptest::prelude::*;
use serde_json::{json, Value};

// -----------------------------------------------------------------------------------------
// A glTF document built in code: one binary buffer and the JSON arrays that point into it.

#[derive(Default, Clone)]
struct Doc {
    /// The buffer, its views and the accessors: the glTF writer's builder.
    buf: Builder,
    meshes: Vec<Value>,
    nodes: Vec<Value>,
    scenes: Vec<Value>,
    scene: Option<usize>,
}

impl Doc {
    /// Appends bytes as a new buffer view (4-byte aligned); returns its index.
    fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        self.buf.strided_view(bytes, stride)
    }

    fn accessor(&mut self, view: usize, component_type: u32, kind: &str, count: usize) -> usize {
        self.buf.accessor(view, component_type, kind, count)
    }

    fn positions(&mut self, ps: &[[f32; 3]]) -> usize {
        self.buf.positions(ps)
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
        let mut buffer = json!({"byteLength": self.buf.bin.len()});
        if let Some(u) = uri {
            buffer["uri"] = json!(u);
        }
        let mut doc = json!({
            "asset": {"version": "2.0"},
            "buffers": [buffer],
            "bufferViews": self.buf.views,
            "accessors": self.buf.accessors,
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
        self.json(Some(&encode::data_uri(&self.buf.bin)))
    }

    fn glb(&self) -> Vec<u8> {
        encode::glb(&self.json(None), &self.buf.bin)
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

fn encode_base64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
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
    assert_eq!(source.buffers, vec![Some(d.buf.bin.clone())]);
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
    std::fs::write(dir.path().join("quad.bin"), &d.buf.bin).unwrap();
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
fn load_with_source_reads_the_file_once_for_the_mesh_and_its_source() {
    let dir = tempfile::tempdir().unwrap();
    let d = quad_doc();
    let path = dir.path().join("quad.glb");
    std::fs::write(&path, d.glb()).unwrap();
    let (mesh, source) = crate::mesh::load_with_source(&path, &LoadOptions::default()).unwrap();
    assert_eq!(mesh, load(&path, &LoadOptions::default()).unwrap());
    let (_, expected) = parse_with_source(&d.glb(), &path, true, &LoadOptions::default()).unwrap();
    assert_eq!(source, Some(expected));
    // Other formats have no source.
    let obj = dir.path().join("quad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n").unwrap();
    let (mesh, source) = crate::mesh::load_with_source(&obj, &LoadOptions::default()).unwrap();
    assert_eq!(mesh.triangles.len(), 1);
    assert_eq!(source, None);
}

#[test]
fn percent_encoded_uri_in_a_subfolder_is_resolved() {
    let dir = tempfile::tempdir().unwrap();
    let d = quad_doc();
    std::fs::create_dir(dir.path().join("sub dir")).unwrap();
    std::fs::write(dir.path().join("sub dir/my mesh.bin"), &d.buf.bin).unwrap();
    let path = dir.path().join("quad.gltf");
    let text = serde_json::to_vec(&d.json(Some("./sub%20dir/my%20mesh.bin"))).unwrap();
    let m = parse(&text, &path, false, &LoadOptions::default()).unwrap();
    assert_eq!(m.triangles.len(), 2);
}

#[test]
fn data_uri_buffers_load_with_both_media_types() {
    let d = quad_doc();
    for media in ["application/octet-stream", "application/gltf-buffer", ""] {
        let uri = format!("data:{media};base64,{}", encode_base64(&d.buf.bin));
        let m = parse_json_value(&d.json(Some(&uri))).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]], "{media}");
        assert_eq!(m.info.format, "gltf");
    }
}

#[test]
fn data_uri_with_other_media_type_or_bad_base64_is_refused() {
    let d = quad_doc();
    let uri = format!("data:image/png;base64,{}", encode_base64(&d.buf.bin));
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
fn canonical_base64_round_trips_and_rejects_malformed_text() {
    for n in 0..10 {
        let bytes: Vec<u8> = (0..n).map(|k| (k * 37 + 5) as u8).collect();
        assert_eq!(
            decode_base64_canonical(encode_base64(&bytes).as_bytes()).unwrap(),
            bytes
        );
    }
    assert_eq!(encode_base64(b"Man"), "TWFu");
    assert_eq!(encode_base64(b"Ma"), "TWE=");
    assert_eq!(decode_base64_canonical(b"TWE"), None);
    assert_eq!(decode_base64_canonical(b"T==="), None);
    assert_eq!(decode_base64_canonical(b"TW!="), None);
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
        (CHUNK_BIN, &d.buf.bin),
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
    std::fs::write(dir.path().join("x.bin"), &d.buf.bin).unwrap();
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
    d.buf.accessors[0]["type"] = json!("VEC3\nX");
    let e = parse_json_value(&d.data_uri_json()).unwrap_err();
    assert!(e.to_string().contains("\"VEC3\\nX\""), "{e}");
    assert!(!e.to_string().contains('\n'));
    let mut d = quad_doc();
    d.buf.accessors[1]["type"] = json!("SCALAR\n");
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
    std::fs::write(dir.path().join("outside.bin"), &d.buf.bin).unwrap();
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
    json["buffers"][0]["byteLength"] = json!(d.buf.bin.len() + 100);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
    assert_eq!(e.kind, LoadErrorKind::Truncated);
    assert_eq!(e.location, Some(Location::Element("buffer", 0)));
    // External file shorter than byteLength.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("q.bin"), &d.buf.bin[..d.buf.bin.len() - 1]).unwrap();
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
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{e}");
    assert_eq!(e.location, Some(Location::Element("bufferView", 1)));
    json["bufferViews"][1]["byteLength"] = json!(12);
    json["bufferViews"][1]["byteOffset"] = json!(u64::MAX - 4);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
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
        let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{field}: {e}");
        assert_eq!(e.location, Some(Location::Element("accessor", accessor)));
    }
}

#[test]
fn byte_stride_smaller_than_an_element_is_refused() {
    let d = quad_doc();
    let mut json = d.json(None);
    json["bufferViews"][0]["byteStride"] = json!(8);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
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
    d.buf.bin[12..16].copy_from_slice(&ps[1][0].to_le_bytes());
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
fn required_geometry_extension_is_refused() {
    let d = quad_doc();
    let mut json = d.data_uri_json();
    json["extensionsRequired"] = json!(["KHR_materials_unlit", "EXT_mesh_gpu_instancing"]);
    match kind(parse_json_value(&json)) {
        LoadErrorKind::Other(m) => assert!(m.contains("EXT_mesh_gpu_instancing"), "{m}"),
        k => panic!("expected Other, got {k:?}"),
    }
    // Extensions that do not touch geometry are fine.
    json["extensionsRequired"] = json!(["KHR_materials_unlit"]);
    assert_eq!(parse_json_value(&json).unwrap().triangles.len(), 2);
}

#[cfg(feature = "compressed-gltf")]
#[test]
fn malformed_compressed_geometry_is_refused_naming_the_element() {
    // A Draco primitive whose stream is the quad's index bytes.
    let d = quad_doc();
    let mut json = d.data_uri_json();
    json["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    json["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    json["meshes"][0]["primitives"][0]["extensions"] = json!({
        "KHR_draco_mesh_compression": {"bufferView": 1, "attributes": {"POSITION": 0}}
    });
    match kind(parse_json_value(&json)) {
        LoadErrorKind::Other(m) => {
            assert!(
                m.contains("mesh 0 primitive 0 (KHR_draco_mesh_compression)"),
                "{m}"
            )
        }
        k => panic!("expected Other, got {k:?}"),
    }
    // A meshopt view whose compressed bytes are not meshopt data.
    let mut json = d.data_uri_json();
    json["extensionsRequired"] = json!(["EXT_meshopt_compression"]);
    json["bufferViews"][0]["extensions"] = json!({"EXT_meshopt_compression": {
        "buffer": 0, "byteOffset": 0, "byteLength": 8, "byteStride": 12, "count": 4,
        "mode": "ATTRIBUTES"
    }});
    match kind(parse_json_value(&json)) {
        LoadErrorKind::Other(m) => {
            assert!(m.contains("bufferView 0 (EXT_meshopt_compression)"), "{m}")
        }
        k => panic!("expected Other, got {k:?}"),
    }
}

#[test]
fn wrong_accessor_types_are_refused() {
    let d = quad_doc();
    let mut json = d.json(None);
    json["accessors"][0]["type"] = json!("VEC2");
    assert!(matches!(
        kind(parse_glb(&encode::glb(&json, &d.buf.bin))),
        LoadErrorKind::Syntax(_)
    ));
    let mut json = d.json(None);
    json["accessors"][1]["componentType"] = json!(FLOAT);
    assert!(matches!(
        kind(parse_glb(&encode::glb(&json, &d.buf.bin))),
        LoadErrorKind::Syntax(_)
    ));
    let mut json = d.json(None);
    json["accessors"][0]["bufferView"] = json!(99);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
    assert_eq!(e.location, Some(Location::Element("accessor", 0)));
    let mut json = d.json(None);
    json["meshes"][0]["primitives"][0]["indices"] = json!(99);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
    assert_eq!(e.location, Some(Location::Element("accessor", 99)));
}

// -----------------------------------------------------------------------------------------
// Sparse accessors and accessors without a buffer view (glTF 2.0 §3.6.2.3).

/// An open box (floor and four walls, no lid) from the origin to (1, 1, 1): its corners and
/// triangles, so that a bake has occlusion to find.
const BOX: [[f32; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];
const BOX_TRIANGLES: [u32; 30] = [
    0, 1, 2, 0, 2, 3, // floor (z = 0), facing in
    0, 4, 5, 0, 5, 1, // y = 0
    1, 5, 6, 1, 6, 2, // x = 1
    2, 6, 7, 2, 7, 3, // y = 1
    3, 7, 4, 3, 4, 0, // x = 0
];

/// `is` as tightly packed indices of `component_type`.
fn index_bytes(is: &[u32], component_type: u32) -> Vec<u8> {
    match component_type {
        UNSIGNED_BYTE => is.iter().map(|&i| i as u8).collect(),
        UNSIGNED_SHORT => is.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
        _ => is.iter().flat_map(|&i| i.to_le_bytes()).collect(),
    }
}

/// A `sparse` object replacing elements `is` (indices of `index_type`) with `values` (their
/// bytes, tightly packed), each in a buffer view of its own appended to `d`.
fn sparse_json(d: &mut Doc, is: &[u32], index_type: u32, values: &[u8]) -> Value {
    let iv = d.view(&index_bytes(is, index_type), None);
    let vv = d.view(values, None);
    json!({
        "count": is.len(),
        "indices": {"bufferView": iv, "componentType": index_type},
        "values": {"bufferView": vv}
    })
}

/// The box in one node; its positions accessor is 0, its index accessor 1.
fn box_doc(positions: &[[f32; 3]]) -> Doc {
    box_doc_of(positions, &BOX_TRIANGLES)
}

/// One mesh in one node, of `positions` (accessor 0) and 16-bit `indices` (accessor 1).
fn box_doc_of(positions: &[[f32; 3]], indices: &[u32]) -> Doc {
    let mut d = Doc::default();
    let m = d.indexed_mesh(positions, indices, 4);
    let n = d.node(json!({"mesh": m}));
    d.scenes.push(json!({"nodes": [n]}));
    d
}

/// The box with vertices 1, 4 and 7 wrong in its `POSITION` view and put right by a sparse
/// accessor whose indices are of `index_type`.
fn sparse_box(index_type: u32) -> Doc {
    let mut base = BOX;
    for k in [1, 4, 7] {
        base[k] = [9.0, -9.0, 9.0];
    }
    let mut d = box_doc(&base);
    let values = encode::floats(&[BOX[1], BOX[4], BOX[7]]);
    d.buf.accessors[0]["sparse"] = sparse_json(&mut d, &[1, 4, 7], index_type, &values);
    d
}

/// `positions` rounded to f32, as a glTF `POSITION` holds them.
fn f32_positions(positions: &[[f64; 3]]) -> Vec<[f32; 3]> {
    positions.iter().map(|p| p.map(|c| c as f32)).collect()
}

fn position_bits(m: &Mesh) -> Vec<[u64; 3]> {
    m.positions.iter().map(|p| p.map(f64::to_bits)).collect()
}

/// The reference scene (`encode::reference`: a ground with a box and a low roof) in one node,
/// `positions` as its `POSITION`.
fn reference_doc(positions: &[[f32; 3]]) -> Doc {
    let scene = encode::reference();
    let triangles: Vec<u32> = scene.triangles.iter().flatten().copied().collect();
    box_doc_of(positions, &triangles)
}

/// The reference scene with sparse accessors of every kind the loader reads: its positions
/// every third one wrong in their view and put right by `UNSIGNED_SHORT` sparse indices, its
/// indices with two wrong (one out of range) and put right by `UNSIGNED_BYTE` ones, and a
/// `TEXCOORD_0` without a buffer view, all zeros but for two substituted. Loads to the
/// reference scene.
fn sparse_reference_doc() -> Doc {
    let scene = encode::reference();
    let exact = f32_positions(&scene.positions);
    let mut base = exact.clone();
    let replaced: Vec<u32> = (0..exact.len() as u32).step_by(3).collect();
    for &k in &replaced {
        base[k as usize] = [9.0, -9.0, 9.0];
    }
    let mut triangles: Vec<u32> = scene.triangles.iter().flatten().copied().collect();
    let fixed = [(4usize, triangles[4]), (40, triangles[40])];
    triangles[4] = 999;
    triangles[40] = 0;
    let mut d = box_doc_of(&base, &triangles);
    let values: Vec<[f32; 3]> = replaced.iter().map(|&k| exact[k as usize]).collect();
    let values = encode::floats(&values);
    d.buf.accessors[0]["sparse"] = sparse_json(&mut d, &replaced, UNSIGNED_SHORT, &values);
    let is: Vec<u32> = fixed.iter().map(|&(at, _)| at as u32).collect();
    let values = index_bytes(&fixed.map(|(_, i)| i), UNSIGNED_SHORT);
    d.buf.accessors[1]["sparse"] = sparse_json(&mut d, &is, UNSIGNED_BYTE, &values);
    let uv: Vec<u8> = [0.5f32, 0.25, 1.0, 0.75]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let sparse = sparse_json(&mut d, &[1, 7], UNSIGNED_INT, &uv);
    let t = d.buf.accessors.len();
    d.buf.accessors.push(json!({
        "componentType": FLOAT, "type": "VEC2", "count": exact.len(), "sparse": sparse
    }));
    d.meshes[0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(t);
    d
}

#[test]
fn a_file_of_sparse_accessors_of_every_kind_loads_to_its_dense_equivalent() {
    let scene = encode::reference();
    let mesh = parse_doc(&sparse_reference_doc()).unwrap();
    assert_eq!(mesh.positions, scene.positions);
    assert_eq!(mesh.triangles, scene.triangles);
    let uvs = mesh.corner_uvs.expect("corner uvs");
    let corners = scene.triangles.iter().flatten();
    for (&v, uv) in corners.zip(&uvs) {
        let expected = match v {
            1 => [0.5, 0.25],
            7 => [1.0, 0.75],
            _ => [0.0, 0.0],
        };
        assert_eq!(*uv, expected, "vertex {v}");
    }
}

#[test]
fn sparse_positions_over_a_buffer_view_load_as_their_dense_equivalent() {
    let scene = encode::reference();
    let exact = f32_positions(&scene.positions);
    let dense = parse_doc(&reference_doc(&exact)).unwrap();
    assert_eq!(dense.positions, scene.positions);
    let baked = |m: &Mesh| {
        let options = crate::bake::BakeOptions {
            range: crate::bake::Range::Infinite,
            ..crate::bake::BakeOptions::default()
        };
        let values = crate::bake::bake(m, &options).unwrap().accessibility;
        values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    };
    let dense_bake = baked(&dense);
    // The roof occludes the ground under it: the bake has something to get right.
    assert!(dense_bake.iter().any(|&b| f32::from_bits(b) < 0.5));
    // Every third vertex wrong in the view, put right by the substitutions.
    let replaced: Vec<u32> = (0..exact.len() as u32).step_by(3).collect();
    for index_type in [UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT] {
        let mut base = exact.clone();
        for &k in &replaced {
            base[k as usize] = [9.0, -9.0, 9.0];
        }
        let mut d = reference_doc(&base);
        let values: Vec<[f32; 3]> = replaced.iter().map(|&k| exact[k as usize]).collect();
        let values = encode::floats(&values);
        d.buf.accessors[0]["sparse"] = sparse_json(&mut d, &replaced, index_type, &values);
        let sparse = parse_doc(&d).unwrap();
        assert_eq!(
            position_bits(&sparse),
            position_bits(&dense),
            "{index_type}"
        );
        assert_eq!(sparse.triangles, dense.triangles, "{index_type}");
        assert_eq!(baked(&sparse), dense_bake, "{index_type}");
        // Without the substitutions the base's wrong vertices are read.
        d.buf.accessors[0].as_object_mut().unwrap().remove("sparse");
        assert_eq!(parse_doc(&d).unwrap().positions[3], [9.0, -9.0, 9.0]);
    }
    // The box of the other tests too, for the one that reads every index type.
    for index_type in [UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT] {
        let sparse = parse_doc(&sparse_box(index_type)).unwrap();
        let expected: Vec<[f64; 3]> = BOX.iter().map(|p| p.map(f64::from)).collect();
        assert_eq!(sparse.positions, expected, "{index_type}");
    }
}

#[test]
fn sparse_accessors_without_a_buffer_view_substitute_into_zeros() {
    // Every vertex but 0 (the origin, a zero) substituted.
    let mut d = box_doc(&BOX);
    let values = encode::floats(&BOX[1..]);
    let all_but_0: Vec<u32> = (1..8).collect();
    let sparse = sparse_json(&mut d, &all_but_0, UNSIGNED_SHORT, &values);
    let a = &mut d.buf.accessors[0];
    a.as_object_mut().unwrap().remove("bufferView");
    a["sparse"] = sparse;
    let mesh = parse_doc(&d).unwrap();
    let expected: Vec<[f64; 3]> = BOX.iter().map(|p| p.map(f64::from)).collect();
    assert_eq!(mesh.positions, expected);
    // Without substitutions, all zeros (the triangles have no area but distinct indices, so
    // they are kept).
    let mut d = quad_doc();
    d.buf.accessors[0]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    assert_eq!(parse_doc(&d).unwrap().positions, vec![[0.0; 3]; 4]);
}

#[test]
fn sparse_index_accessors_read_their_substituted_indices() {
    let quad = parse_doc(&quad_doc()).unwrap();
    for index_type in [UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT] {
        // Over a base whose last two indices are wrong (one out of range): put right.
        let mut d = Doc::default();
        let p = d.positions(&QUAD);
        let i = d.indices(&[0, 1, 2, 0, 99, 1], index_type);
        let sparse = sparse_json(
            &mut d,
            &[4, 5],
            UNSIGNED_BYTE,
            &index_bytes(&[2, 3], index_type),
        );
        d.buf.accessors[i]["sparse"] = sparse;
        d.mesh(json!([{"attributes": {"POSITION": p}, "indices": i}]));
        let n = d.node(json!({"mesh": 0}));
        d.scenes.push(json!({"nodes": [n]}));
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.triangles, quad.triangles, "{index_type}");
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);

        // Over zeros: indices 0 and 3 are the zeros.
        let i = d.buf.accessors.len();
        let sparse = sparse_json(
            &mut d,
            &[1, 2, 4, 5],
            index_type,
            &index_bytes(&[1, 2, 2, 3], index_type),
        );
        d.buf.accessors.push(json!({
            "componentType": index_type, "type": "SCALAR", "count": 6, "sparse": sparse
        }));
        d.meshes[0]["primitives"][0]["indices"] = json!(i);
        let mesh = parse_doc(&d).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]], "{index_type}");
    }
    // A substituted index is checked against the vertices like any other.
    let mut d = quad_doc();
    let sparse = sparse_json(
        &mut d,
        &[2],
        UNSIGNED_BYTE,
        &index_bytes(&[4], UNSIGNED_SHORT),
    );
    d.buf.accessors[1]["sparse"] = sparse;
    let e = parse_doc(&d).unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::IndexOutOfRange {
            index: 4,
            vertices: 4
        }
    );
    assert_eq!(e.location, Some(Location::Element("accessor", 1)));
}

#[test]
fn sparse_texcoords_become_corner_uvs() {
    // Float: vertex 2's UV (1, 0.5) replaced by (0.75, 0.125).
    let mut d = quad_with_uvs(FLOAT, false);
    let values: Vec<u8> = [0.75f32, 0.125]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    d.buf.accessors[0]["sparse"] = sparse_json(&mut d, &[2], UNSIGNED_INT, &values);
    let uvs = parse_doc(&d).unwrap().corner_uvs.expect("corner uvs");
    let expected = [
        [0.0f32, 0.0],
        [1.0, 0.0],
        [0.75, 0.125],
        [0.0, 0.0],
        [0.75, 0.125],
        [0.0, 0.25],
    ];
    assert_eq!(uvs, expected);
    // Normalized unsigned shorts: the values are of the accessor's type and normalized.
    let mut d = quad_with_uvs(UNSIGNED_SHORT, true);
    let values: Vec<u8> = [32768u16, 65535, 0, 65535]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    d.buf.accessors[0]["sparse"] = sparse_json(&mut d, &[1, 3], UNSIGNED_BYTE, &values);
    let uvs = parse_doc(&d).unwrap().corner_uvs.expect("corner uvs");
    let tol = 1e-4;
    let expected = [
        [0.0f32, 0.0],
        [0.5, 1.0],
        [1.0, 0.5],
        [0.0, 0.0],
        [1.0, 0.5],
        [0.0, 1.0],
    ];
    for (a, b) in uvs.iter().zip(expected) {
        assert!(
            (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol,
            "{a:?} vs {b:?}"
        );
    }
    // A TEXCOORD_0 without a buffer view is zeros.
    let mut d = quad_with_uvs(FLOAT, false);
    d.buf.accessors[0]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    let uvs = parse_doc(&d).unwrap().corner_uvs.expect("corner uvs");
    assert_eq!(uvs, vec![[0.0f32; 2]; 6]);
}

#[test]
fn sparse_float_attributes_read_back_dense() {
    // `_AO` as a sparse accessor over zeros: read_vertex_floats reads its dense values.
    let mut d = quad_doc();
    let values = [0.25f32, 0.5];
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let sparse = sparse_json(&mut d, &[0, 3], UNSIGNED_SHORT, &bytes);
    let a = d.buf.accessors.len();
    d.buf.accessors.push(json!({
        "componentType": FLOAT, "type": "SCALAR", "count": 4, "sparse": sparse
    }));
    d.meshes[0]["primitives"][0]["attributes"]["_AO"] = json!(a);
    let read = read_vertex_floats(
        &d.glb(),
        Path::new("mem.glb"),
        "_AO",
        &LoadOptions::default(),
    )
    .unwrap()
    .unwrap();
    assert_eq!(read, vec![0.25, 0.0, 0.0, 0.5]);
    // Zeros whose count no bytes bound are not made beyond the vertices they are for.
    d.buf.accessors[a]["count"] = json!(1u64 << 40);
    let e = read_vertex_floats(
        &d.glb(),
        Path::new("mem.glb"),
        "_AO",
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::TooLarge {
            what: "values",
            count: 1 << 40,
            limit: 4
        }
    );
    assert_eq!(e.location, Some(Location::Element("accessor", a)));
}

/// `edit` applied to the JSON of [`sparse_box`] (`UNSIGNED_SHORT` indices: views 2 and 3
/// hold the sparse indices and values), loaded: the error, which must be a syntax error.
fn sparse_error(edit: impl FnOnce(&mut Value)) -> LoadError {
    let d = sparse_box(UNSIGNED_SHORT);
    let mut json = d.json(None);
    edit(&mut json);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{e}");
    e
}

#[test]
fn invalid_sparse_accessors_are_syntax_errors_naming_the_accessor() {
    let accessor_0 = Some(Location::Element("accessor", 0));
    type Edit = Box<dyn FnOnce(&mut Value)>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "accessor 0 has sparse.count 9, more than its count 8",
            Box::new(|j| j["accessors"][0]["sparse"]["count"] = json!(9)),
        ),
        (
            "accessor 0 has sparse.indices.componentType 5126; expected UNSIGNED_BYTE",
            Box::new(|j| j["accessors"][0]["sparse"]["indices"]["componentType"] = json!(5126)),
        ),
        (
            "accessor 0 has sparse.indices.componentType 5122;",
            Box::new(|j| j["accessors"][0]["sparse"]["indices"]["componentType"] = json!(5122)),
        ),
        (
            "accessor 0 is sparse without a valid sparse.count",
            Box::new(|j| j["accessors"][0]["sparse"]["count"] = json!(-1)),
        ),
        (
            "accessor 0 is sparse without a valid sparse.indices.bufferView",
            Box::new(|j| {
                j["accessors"][0]["sparse"]
                    .as_object_mut()
                    .unwrap()
                    .remove("indices");
            }),
        ),
        (
            "accessor 0 is sparse without a valid sparse.values.byteOffset",
            Box::new(|j| j["accessors"][0]["sparse"]["values"]["byteOffset"] = json!("0")),
        ),
        (
            "accessor 0's sparse indices use bufferView 99, which does not exist",
            Box::new(|j| j["accessors"][0]["sparse"]["indices"]["bufferView"] = json!(99)),
        ),
        (
            // Three u16 indices are 6 bytes; the view holds 6.
            "accessor 0's sparse indices (6 bytes, offset 2) run past the end of bufferView 2 \
             (6 bytes)",
            Box::new(|j| j["accessors"][0]["sparse"]["indices"]["byteOffset"] = json!(2)),
        ),
        (
            "accessor 0 has sparse.count 18446744073709551615, more than its count 8",
            Box::new(|j| j["accessors"][0]["sparse"]["count"] = json!(u64::MAX)),
        ),
        (
            "accessor 0's sparse values (36 bytes, offset 4) run past the end of bufferView 3 \
             (36 bytes)",
            Box::new(|j| j["accessors"][0]["sparse"]["values"]["byteOffset"] = json!(4)),
        ),
        (
            "accessor 0's sparse values (36 bytes, offset 18446744073709551615) run past",
            Box::new(|j| j["accessors"][0]["sparse"]["values"]["byteOffset"] = json!(u64::MAX)),
        ),
    ];
    for (message, edit) in cases {
        let e = sparse_error(edit);
        assert!(
            e.to_string().contains(message),
            "expected {message:?}, got: {e}"
        );
        assert_eq!(e.location, accessor_0, "{e}");
    }

    // Indices out of range or not strictly increasing: the view's bytes rewritten.
    for (indices, message) in [
        (
            [1u16, 4, 8],
            "accessor 0's sparse index 2 is 8, not below its count 8",
        ),
        (
            [4, 1, 7],
            "accessor 0's sparse indices do not strictly increase: index 1 is 1, after 4",
        ),
        (
            [1, 4, 4],
            "accessor 0's sparse indices do not strictly increase: index 2 is 4, after 4",
        ),
    ] {
        let mut d = sparse_box(UNSIGNED_SHORT);
        let start = d.buf.views[2]["byteOffset"].as_u64().unwrap() as usize;
        let bytes = index_bytes(&indices.map(u32::from), UNSIGNED_SHORT);
        d.buf.bin[start..start + 6].copy_from_slice(&bytes);
        let e = parse_doc(&d).unwrap_err();
        let m = e.to_string();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{m}");
        assert!(m.contains(message), "{m}");
        assert_eq!(e.location, accessor_0);
    }

    // A sparse view past the end of its buffer is the view's error.
    let e = sparse_error(|j| j["bufferViews"][3]["byteLength"] = json!(37));
    assert!(e.to_string().contains("bufferView 3 (offset"), "{e}");
    assert!(
        e.to_string().contains("runs past the end of buffer 0"),
        "{e}"
    );
    assert_eq!(e.location, Some(Location::Element("bufferView", 3)));

    // The base is checked as any accessor's is.
    let e = sparse_error(|j| j["accessors"][0]["count"] = json!(9));
    assert!(
        e.to_string().contains("runs past the end of bufferView 0"),
        "{e}"
    );
    assert_eq!(e.location, accessor_0);
}

#[test]
fn sparse_files_preserved_read_back_dense() {
    // The preserving writer copies the sparse positions through the loader's `sparse::dense`:
    // the rebuilt file, without `sparse`, loads to the same positions.
    let mut d = sparse_box(UNSIGNED_BYTE);
    // POSITION's bounds (glTF requires them), those of the dense values.
    d.buf.accessors[0]["min"] = json!([0.0, 0.0, 0.0]);
    d.buf.accessors[0]["max"] = json!([1.0, 1.0, 1.0]);
    let (mesh, source) = source_of(&d);
    let values = vec![0.5f32; mesh.positions.len()];
    let out = crate::output::gltf::encode_preserving(
        &source,
        &values,
        crate::output::gltf::Container::Glb,
    )
    .unwrap();
    let (doc, _) = encode::split_glb(&out.bytes);
    let accessors = doc["accessors"].as_array().unwrap();
    assert!(accessors.iter().all(|a| a.get("sparse").is_none()));
    let again = parse_glb(&out.bytes).unwrap();
    assert_eq!(position_bits(&again), position_bits(&mesh));
    let dense = parse_doc(&box_doc(&BOX)).unwrap();
    assert_eq!(position_bits(&again), position_bits(&dense));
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
    d.mesh(json!([{"attributes": {"POSITION": p}}, {"attributes": {"POSITION": s}, "mode": 5}]));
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
    d.buf.accessors[p]["byteOffset"] = json!(12);
    let i = d.indices(&[0, 1, 2, 0, 2, 3], UNSIGNED_SHORT);
    d.mesh(json!([{"attributes": {"POSITION": p, "NORMAL": p}, "indices": i}]));
    d.node(json!({"mesh": 0}));
    d.scenes.push(json!({"nodes": [0]}));
    let mesh = parse_doc(&d).unwrap();
    for (got, want) in mesh.positions.iter().zip(QUAD) {
        assert_close(*got, want.map(f64::from));
    }
    // One more element would read past the view: (4 − 1)·24 + 12 + 12 = 96 = its length.
    d.buf.accessors[p]["count"] = json!(5);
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
    d.buf.accessors[p]["normalized"] = json!(true);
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
        d.buf.accessors[t]["normalized"] = json!(true);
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
fn texcoords_are_read_in_the_materials_texture_space() {
    // Unnormalized 16-bit UVs (KHR_mesh_quantization) with the material's transform that
    // maps them to [0, 1]: 1/65535 scale, and an offset of one tile in u.
    let mut json = quad_with_uvs(UNSIGNED_SHORT, false).data_uri_json();
    json["meshes"][0]["primitives"][0]["material"] = json!(0);
    json["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {
        "index": 0,
        "extensions": {"KHR_texture_transform": {
            "offset": [1.0, 0.0], "scale": [1.0 / 65535.0, 1.0 / 65535.0]}}
    }}}]);
    json["textures"] = json!([{"source": 0}]);
    let mesh = parse_json_value(&json).unwrap();
    let uvs = mesh
        .corner_uvs
        .expect("transformed integer UVs are texture coordinates");
    let per_vertex = [[1.0f32, 0.0], [2.0, 0.0], [2.0, 0.5], [1.0, 0.25]];
    for (&v, uv) in mesh.polygons.iter().zip(&uvs) {
        let want = per_vertex[v as usize];
        assert!(
            (uv[0] - want[0]).abs() < 1e-4 && (uv[1] - want[1]).abs() < 1e-4,
            "{uv:?} vs {want:?}"
        );
    }
    let (_, source) = parse_with_source(
        &serde_json::to_vec(&json).unwrap(),
        Path::new("mem.gltf"),
        false,
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(
        source.texture_wrap(),
        Ok([crate::mesh::wrap::Wrap::Repeat; 2])
    );
}

#[test]
fn unusable_or_partial_texcoords_give_none_and_still_load() {
    // Non-normalized integers, a wrong type, a wrong count, a range past the view.
    let mut cases = vec![quad_with_uvs(UNSIGNED_SHORT, false)];
    let mut d = quad_with_uvs(FLOAT, false);
    d.buf.accessors[0]["type"] = json!("VEC3");
    cases.push(d);
    let mut d = quad_with_uvs(FLOAT, false);
    d.buf.accessors[0]["count"] = json!(3);
    cases.push(d);
    let mut d = quad_with_uvs(FLOAT, false);
    d.buf.accessors[0]["byteOffset"] = json!(16);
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
        let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::Syntax(_)), "{nodes}: {e}");
        assert!(e.to_string().contains("reached twice"), "{e}");
    }
    // A cycle with no root at all (no scenes): nothing to walk, so no faces.
    let d = quad_doc();
    let mut json = d.json(None);
    json["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    json["scenes"] = json!([]);
    assert!(parse_glb(&encode::glb(&json, &d.buf.bin))
        .unwrap()
        .triangles
        .is_empty());
    assert_eq!(
        load_bytes(
            &encode::glb(&json, &d.buf.bin),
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
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
    assert_eq!(e.location, Some(Location::Element("node", 7)));
    let mut json = d.json(None);
    json["nodes"][0]["mesh"] = json!(3);
    let e = parse_glb(&encode::glb(&json, &d.buf.bin)).unwrap_err();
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
    let obj = crate::testing::shared_mesh("teapot");
    assert_eq!(obj.positions.len(), 3644);
    let mut d = Doc::default();
    let ps = f32_positions(&obj.positions);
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
}

/// The streaming reader (`stream`), over files of every layout and container and at block
/// sizes that cut accessors anywhere (1 byte: one element a read), hands its sink exactly what
/// a load puts in its mesh: the vertices bit for bit, the faces, the dropped triangles.
#[test]
fn the_streaming_reader_reads_what_a_load_reads() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = encode::gltf_zoo_files(dir.path());
    let sphere = crate::testing::uv_sphere(1.0, 9, 17, true);
    let (doc, bin) = encode::gltf(&encode::Scene::of(&sphere));
    let path = dir.path().join("sphere.glb");
    std::fs::write(&path, encode::glb(&doc, &bin)).unwrap();
    files.push(path);
    // Sparse accessors, in the BIN chunk and in an external buffer file.
    let sparse = sparse_reference_doc();
    let path = dir.path().join("sparse.glb");
    std::fs::write(&path, sparse.glb()).unwrap();
    files.push(path);
    std::fs::write(dir.path().join("sparse.bin"), &sparse.buf.bin).unwrap();
    let path = dir.path().join("sparse.gltf");
    std::fs::write(&path, encode::gltf_text(&sparse.json(Some("sparse.bin")))).unwrap();
    files.push(path);
    let options = LoadOptions::default();
    for path in &files {
        let loaded = load(path, &options).unwrap();
        if path.to_string_lossy().contains("zoo") {
            assert_eq!(loaded.positions.len(), 1003, "{}", path.display());
            assert_eq!(loaded.triangles.len(), 1692, "{}", path.display());
            assert_eq!(loaded.info.dropped_degenerate_triangles, 31);
        }
        let binary = Format::from_path(path) == Some(Format::Glb);
        for block in [1, 5, 24, 100, 4096, 1 << 20] {
            let case = format!("{} block {block}", path.display());
            let s = stream::GltfStream::open(path, binary, &options)
                .unwrap()
                .unwrap_or_else(|why| panic!("{case}: {why}"))
                .with_block(block);
            assert_eq!(s.format(), loaded.info.format, "{case}");
            let mut m = Mesh::default();
            s.read(&mut m).unwrap();
            let bits = |m: &Mesh| -> Vec<[u64; 3]> {
                m.positions.iter().map(|p| p.map(f64::to_bits)).collect()
            };
            assert!(bits(&m) == bits(&loaded), "{case}: positions differ");
            assert_eq!(m.triangles, loaded.triangles, "{case}");
            assert_eq!(m.polygons, loaded.polygons, "{case}");
            assert_eq!(m.polygon_starts, loaded.polygon_starts, "{case}");
            assert_eq!(
                m.info.dropped_degenerate_triangles, loaded.info.dropped_degenerate_triangles,
                "{case}"
            );
        }
    }
}

/// The zoo GLB damaged at `edits` (offset, byte) and cut to `keep` bytes, loaded and streamed
/// (block `block`): both read the same mesh, or both refuse it with the same message.
fn stream_agrees_with_load(edits: &[(usize, u8)], keep: usize, block: u64) {
    let (doc, bin) = encode::gltf_zoo();
    stream_agrees_with_load_of(encode::glb(&doc, &bin), edits, keep, block);
}

/// [`stream_agrees_with_load`] of the GLB `bytes`.
fn stream_agrees_with_load_of(mut bytes: Vec<u8>, edits: &[(usize, u8)], keep: usize, block: u64) {
    for &(at, b) in edits {
        let at = at % bytes.len();
        bytes[at] = b;
    }
    bytes.truncate(keep);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.glb");
    std::fs::write(&path, &bytes).unwrap();
    let options = LoadOptions::default();
    let streamed = stream::GltfStream::open(&path, true, &options).and_then(|s| {
        let s = s.expect("the zoo is not compressed").with_block(block);
        let mut m = Mesh::default();
        s.read(&mut m).map(|()| m)
    });
    match (load(&path, &options), streamed) {
        (Ok(a), Ok(b)) => {
            assert!(a.positions == b.positions && a.triangles == b.triangles);
            assert_eq!(
                a.info.dropped_degenerate_triangles,
                b.info.dropped_degenerate_triangles
            );
        }
        // A load's last check, which the streamed reader leaves to its caller.
        (Err(a), Ok(b)) if a.kind == LoadErrorKind::NoFaces => assert!(b.triangles.is_empty()),
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        (a, b) => panic!("load {:?}, stream {:?}", a.map(|_| ()), b.map(|_| ())),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_streaming_reader_refuses_what_a_load_refuses(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..4),
        keep in 0usize..10_000,
        block in 1u64..64,
    ) {
        stream_agrees_with_load(&edits, keep, block);
    }

    /// The same over a file of sparse accessors ([`sparse_reference_doc`]), damaged in its
    /// JSON or in the sparse indices and values: never a panic, and the same result either way.
    #[test]
    fn the_streaming_reader_refuses_damaged_sparse_accessors_as_a_load_does(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..4),
        keep in 0usize..4_000,
        block in 1u64..64,
    ) {
        stream_agrees_with_load_of(sparse_reference_doc().glb(), &edits, keep, block);
    }
}

#[test]
fn primitive_triangles_are_the_loaders_in_the_primitives_own_winding() {
    use super::primitive_triangles;
    assert_eq!(primitive_triangles(4, &[0, 0, 1, 1, 2, 3, 4]), [[1, 2, 3]]);
    assert_eq!(
        primitive_triangles(5, &[0, 1, 2, 3, 4]),
        [[0, 1, 2], [2, 1, 3], [2, 3, 4]]
    );
    assert_eq!(
        primitive_triangles(6, &[0, 1, 2, 3]),
        [[0, 1, 2], [0, 2, 3]]
    );
    assert!(primitive_triangles(5, &[0, 1]).is_empty());
}
