//! The glTF writers' and checker's tests: layouts written byte for byte, round trips through
//! the reader, the checker breaking one rule at a time, and the preserving writer's padding and
//! refusals.

use super::validate::{decode_data_uri, parse, read_accessor};
use super::*;
use crate::mesh::gltf::accessors::{FLOAT, UNSIGNED_BYTE, UNSIGNED_INT};
use crate::mesh::gltf::glb::{read_u32, CHUNK_BIN, CHUNK_JSON};
use crate::mesh::gltf::{read_float_attribute, GltfSource, PrimitiveInstance};
use crate::mesh::{load_bytes, Format, LoadOptions, Mesh};
use crate::testing::{unit_square, unit_square_triangles};
use serde_json::{json, Value};

/// The `_AO` of one of our files, read as `output::read_values` reads it.
fn read_ao(bytes: &[u8]) -> Option<Vec<f32>> {
    read_float_attribute(bytes, Path::new("t.glb"), "_AO")
        .ok()
        .flatten()
}

/// The unit square and an unused vertex.
fn quad() -> Mesh {
    let mut m = unit_square();
    m.positions.push([9.0, 9.0, 9.0]);
    m
}

fn quad_with_seam() -> Mesh {
    // Two triangles; vertex 2 has a different UV in each (a seam).
    let mut m = unit_square_triangles();
    m.corner_uvs = Some(vec![
        [0.0, 1.0],
        [0.5, 1.0],
        [0.5, 0.0],
        [0.0, 1.0],
        [0.75, 0.0],
        [0.0, 0.0],
    ]);
    m
}

fn load(bytes: &[u8], container: Container) -> Mesh {
    let (format, name) = match container {
        Container::Glb => (Format::Glb, "t.glb"),
        Container::Embedded => (Format::Gltf, "t.gltf"),
    };
    load_bytes(bytes, format, Path::new(name), &LoadOptions::default()).unwrap()
}

const VALUES: [f32; 5] = [0.25, 0.5, 0.75, 1.0, f32::NAN];

#[test]
fn glb_and_gltf_validate_and_round_trip_positions_triangles_and_ao() {
    let m = quad();
    for container in [Container::Glb, Container::Embedded] {
        let bytes = encode(&m, &VALUES, container, &GltfOptions::default()).unwrap();
        validate(&bytes).unwrap_or_else(|e| panic!("{container:?}: {e:#?}"));
        let back = load(&bytes, container);
        assert_eq!(back.positions, m.positions);
        assert_eq!(back.triangles, m.triangles);
        let ao = read_ao(&bytes).unwrap();
        assert_eq!(&ao[..4], &VALUES[..4]);
        assert_eq!(ao[4], 1.0, "NaN is written as open");
    }
}

#[test]
fn glb_layout_is_exact() {
    let bytes = encode(&quad(), &VALUES, Container::Glb, &GltfOptions::default()).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    assert_eq!(read_u32(&bytes, 4), Some(2));
    assert_eq!(read_u32(&bytes, 8), Some(bytes.len() as u32));
    let json_len = read_u32(&bytes, 12).unwrap() as usize;
    assert_eq!(json_len % 4, 0);
    assert_eq!(read_u32(&bytes, 16), Some(CHUNK_JSON));
    let bin_at = 20 + json_len;
    let bin_len = read_u32(&bytes, bin_at).unwrap() as usize;
    assert_eq!(read_u32(&bytes, bin_at + 4), Some(CHUNK_BIN));
    assert_eq!(bin_at + 8 + bin_len, bytes.len());
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    assert_eq!(doc["buffers"][0]["byteLength"], json!(bin_len));
    // 5 vertices: POSITION 60, NORMAL 60, COLOR_0 20, _AO 20 bytes, 6 u16 indices 12.
    assert_eq!(bin_len, 60 + 60 + 20 + 20 + 12);
    let pos = &doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize];
    assert_eq!(pos["min"], json!([0.0, 0.0, 0.0]));
    assert_eq!(pos["max"], json!([9.0, 9.0, 9.0]));
}

#[test]
fn color_0_is_linear_gray_bytes_and_nan_is_white() {
    let bytes = encode(&quad(), &VALUES, Container::Glb, &GltfOptions::default()).unwrap();
    let mut e = Vec::new();
    let p = parse(&bytes, &mut e).unwrap();
    let i = p.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"]
        .as_u64()
        .unwrap() as usize;
    assert_eq!(p.doc["accessors"][i]["normalized"], json!(true));
    let c = read_accessor(&p, i).unwrap();
    assert_eq!((c.kind.as_str(), c.component_type), ("VEC4", 5121));
    let expect = [64.0, 64.0, 64.0, 255.0, 128.0, 128.0, 128.0, 255.0];
    assert_eq!(&c.values[..8], &expect);
    assert_eq!(&c.values[16..], &[255.0; 4]);
}

#[test]
fn uv_seams_append_vertex_copies_after_the_original_vertices() {
    let m = quad_with_seam();
    let values = [0.1, 0.2, 0.3, 0.4];
    let bytes = encode(&m, &values, Container::Glb, &GltfOptions::default()).unwrap();
    validate(&bytes).unwrap();
    let back = load(&bytes, Container::Glb);
    assert_eq!(back.positions.len(), 5);
    assert_eq!(&back.positions[..4], &m.positions[..]);
    assert_eq!(back.positions[4], m.positions[2]);
    assert_eq!(back.triangles, vec![[0, 1, 2], [0, 4, 3]]);
    // The UVs come back with their corners.
    let uvs = back.corner_uvs.unwrap();
    assert_eq!(uvs, m.corner_uvs.clone().unwrap());
    assert_eq!(read_ao(&bytes).unwrap(), vec![0.1, 0.2, 0.3, 0.4, 0.3]);
}

#[test]
fn occlusion_texture_is_embedded_and_color_0_left_out() {
    let m = quad_with_seam();
    let png = crate::texture::Texture::from_values(2, 2, vec![0.5; 4])
        .unwrap()
        .encode_png(crate::texture::PngDepth::Eight);
    let options = GltfOptions {
        occlusion_png: Some(&png),
        name: Some("quad"),
        bent_normals: None,
        ..GltfOptions::default()
    };
    for container in [Container::Glb, Container::Embedded] {
        let bytes = encode(&m, &[0.5; 4], container, &options).unwrap();
        validate(&bytes).unwrap_or_else(|e| panic!("{container:?}: {e:#?}"));
        let mut e = Vec::new();
        let p = parse(&bytes, &mut e).unwrap();
        let doc = &p.doc;
        assert_eq!(doc["materials"][0]["occlusionTexture"]["index"], json!(0));
        assert!(doc["meshes"][0]["primitives"][0]["attributes"]
            .get("COLOR_0")
            .is_none());
        assert_eq!(doc["textures"][0]["source"], json!(0));
        assert_eq!(doc["nodes"][0]["name"], json!("quad"));
        let image = &doc["images"][0];
        let embedded = match container {
            Container::Glb => {
                assert_eq!(image["mimeType"], json!("image/png"));
                let v = &doc["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
                let (o, l) = (
                    v["byteOffset"].as_u64().unwrap() as usize,
                    v["byteLength"].as_u64().unwrap() as usize,
                );
                p.buffers[0].as_ref().unwrap()[o..o + l].to_vec()
            }
            Container::Embedded => {
                decode_data_uri(image["uri"].as_str().unwrap(), "image/png").unwrap()
            }
        };
        assert_eq!(embedded, png);
    }
    assert!(encode(&quad(), &VALUES, Container::Glb, &options).is_err());
}

#[test]
fn large_meshes_use_32_bit_indices() {
    // 70,000 vertices in a strip of triangles.
    let n = 70_000u32;
    let positions = (0..n)
        .map(|k| [(k / 2) as f64, (k % 2) as f64, 0.0])
        .collect();
    let m = Mesh::from_polygons(positions, (0..n - 2).map(|k| [k, k + 1, k + 2]));
    let values = vec![1.0; n as usize];
    let bytes = encode(&m, &values, Container::Glb, &GltfOptions::default()).unwrap();
    validate(&bytes).unwrap();
    let mut e = Vec::new();
    let p = parse(&bytes, &mut e).unwrap();
    let i = p.doc["meshes"][0]["primitives"][0]["indices"]
        .as_u64()
        .unwrap() as usize;
    assert_eq!(p.doc["accessors"][i]["componentType"], json!(UNSIGNED_INT));
    assert_eq!(load(&bytes, Container::Glb).triangles, m.triangles);
}

#[test]
fn unwritable_meshes_are_errors_not_panics() {
    let m = quad();
    assert!(encode(&m, &[1.0; 3], Container::Glb, &GltfOptions::default()).is_err());
    let mut huge = m.clone();
    huge.positions[0] = [1e300, 0.0, 0.0];
    assert!(encode(&huge, &VALUES, Container::Glb, &GltfOptions::default()).is_err());
    assert!(encode(
        &Mesh::default(),
        &[],
        Container::Glb,
        &GltfOptions::default()
    )
    .is_err());
}

/// The checker catches each rule we rely on: break one thing at a time.
#[test]
fn the_checker_rejects_each_broken_rule() {
    let good = encode(
        &quad(),
        &VALUES,
        Container::Embedded,
        &GltfOptions::default(),
    )
    .unwrap();
    let doc: Value = serde_json::from_slice(&good).unwrap();
    type Breakage = Box<dyn Fn(&mut Value)>;
    let breakages: Vec<(&str, Breakage)> = vec![
        (
            "asset.version",
            Box::new(|d| d["asset"]["version"] = json!("1.0")),
        ),
        (
            "min and max",
            Box::new(|d| {
                d["accessors"][0].as_object_mut().unwrap().remove("min");
            }),
        ),
        (
            "max[0]",
            Box::new(|d| d["accessors"][0]["max"][0] = json!(8.0)),
        ),
        (
            "multiple of 4",
            Box::new(|d| d["bufferViews"][1]["byteOffset"] = json!(62)),
        ),
        (
            "run past",
            Box::new(|d| d["accessors"][1]["count"] = json!(6)),
        ),
        (
            "differs",
            Box::new(|d| {
                d["accessors"][1]["count"] = json!(4);
            }),
        ),
        (
            "componentType",
            Box::new(|d| d["accessors"][0]["componentType"] = json!(5125)),
        ),
        (
            "is ≥ the vertex count",
            Box::new(|d| {
                // Accessors 0..4 are the vertex attributes; indices 2 and 3 are then too large.
                for a in 0..4 {
                    d["accessors"][a]["count"] = json!(2);
                }
            }),
        ),
        (
            "byteLength",
            Box::new(|d| d["buffers"][0]["byteLength"] = json!(7)),
        ),
        (
            "target",
            Box::new(|d| d["bufferViews"][0]["target"] = json!(34963)),
        ),
        (
            "normalized must not",
            Box::new(|d| d["accessors"][0]["normalized"] = json!(true)),
        ),
        (
            "not an index",
            Box::new(|d| d["meshes"][0]["primitives"][0]["material"] = json!(3)),
        ),
        (
            "unknown attribute",
            Box::new(|d| {
                d["meshes"][0]["primitives"][0]["attributes"]["AO"] = json!(4);
            }),
        ),
        (
            "without TEXCOORD_0",
            Box::new(|d| {
                d["materials"][0]["occlusionTexture"] = json!({"index": 0});
                d["textures"] = json!([{"source": 0}]);
                d["images"] = json!([{"uri": "data:image/png;base64,iVBORw0KGgo="}]);
            }),
        ),
        (
            "is not a PNG",
            Box::new(|d| {
                d["images"] = json!([{"uri": "data:image/png;base64,AAAA"}]);
            }),
        ),
    ];
    for (expect, breakage) in &breakages {
        let mut d = doc.clone();
        breakage(&mut d);
        let errors = validate(&serde_json::to_vec(&d).unwrap()).unwrap_err();
        assert!(
            errors.iter().any(|e| e.contains(expect)),
            "{expect:?} not among {errors:#?}"
        );
    }
}

#[test]
fn the_checker_rejects_broken_glb_containers() {
    let good = encode(&quad(), &VALUES, Container::Glb, &GltfOptions::default()).unwrap();
    validate(&good).unwrap();
    let mut longer = good.clone();
    longer.extend_from_slice(&[0; 4]);
    assert!(validate(&longer).is_err(), "header length vs file length");
    let mut version = good.clone();
    version[4] = 1;
    assert!(validate(&version).is_err());
    let mut short_json = good.clone();
    short_json[12] = short_json[12].wrapping_sub(1);
    assert!(validate(&short_json).is_err());
    assert!(validate(&good[..good.len() - 4]).is_err());
    assert!(validate(b"glTF").is_err());
    assert!(validate(b"").is_err());
    // Garbage never panics.
    for k in 0..good.len().min(400) {
        let mut b = good.clone();
        b[k] ^= 0x5a;
        let _ = validate(&b);
        let _ = read_ao(&b);
    }
}

/// One triangle, `TEXCOORD_0` as normalized bytes (2-byte elements), in node 0.
fn byte_uv_source() -> GltfSource {
    let mut bin: Vec<u8> = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]]
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    bin.extend([0, 0, 255, 0, 0, 255, 0, 0]);
    let document = json!({
        "asset": {"version": "2.0"},
        "nodes": [{"name": "only", "mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}}]}],
        "accessors": [
            {"bufferView": 0, "componentType": FLOAT, "type": "VEC3", "count": 3,
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": UNSIGNED_BYTE, "normalized": true,
             "type": "VEC2", "count": 3}
        ],
        "bufferViews": [
            {"buffer": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 6}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    GltfSource {
        document,
        buffers: vec![Some(bin)],
        image_files: Vec::new(),
        instances: vec![PrimitiveInstance {
            node: Some(0),
            mesh: 0,
            primitive: 0,
            first_vertex: 0,
            vertex_count: 3,
        }],
        texture_spaces: vec![None],
        ..GltfSource::default()
    }
}

#[test]
fn preserving_pads_two_byte_vertex_elements_to_a_stride_of_four() {
    let out = encode_preserving(&byte_uv_source(), &[0.25, 0.5, f32::NAN], Container::Glb)
        .expect("rebuilds");
    assert_eq!(validate(&out.bytes), Ok(()));
    let p = parse(&out.bytes, &mut Vec::new()).unwrap();
    let uv = p.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]
        .as_u64()
        .unwrap() as usize;
    let data = read_accessor(&p, uv).unwrap();
    assert_eq!(data.values, vec![0.0, 0.0, 255.0, 0.0, 0.0, 255.0]);
    assert_eq!(p.doc["bufferViews"][data.view]["byteStride"], json!(4));
    // NaN (an unused vertex) is written as open.
    assert_eq!(read_ao(&out.bytes).unwrap(), vec![0.25, 0.5, 1.0]);
}

#[test]
fn preserving_refuses_values_of_the_wrong_length() {
    let e = encode_preserving(&byte_uv_source(), &[0.5; 2], Container::Glb).unwrap_err();
    assert!(e.contains("2 AO values for 3 vertices"), "{e}");
}

#[test]
fn preserving_refuses_a_file_without_nodes() {
    let mut source = byte_uv_source();
    source.instances[0].node = None;
    let e = encode_preserving(&source, &[0.5; 3], Container::Glb).unwrap_err();
    assert!(e.contains("no nodes"), "{e}");
}

#[test]
fn preserving_falls_back_when_the_result_would_be_invalid() {
    let mut source = byte_uv_source();
    // A declared max that the data does not have.
    source.document["accessors"][0]["max"] = json!([2.0, 1.0, 0.0]);
    let e = encode_preserving(&source, &[0.5; 3], Container::Glb).unwrap_err();
    assert!(e.contains("would not be valid glTF"), "{e}");
}

/// One vertex's two sets of four weights.
type Weights = [[f32; 4]; 2];

/// Two triangles over four vertices with `NORMAL`, two sets of `JOINTS_n`/`WEIGHTS_n` and a
/// skin of four joints (nodes 1..=4). Vertices 0 and 2 are within the specification (unit
/// normals, weights summing to 1 bit for bit); vertex 1 has a normal of length 2 and weights
/// summing to 1.000122 (as Draco-decoded weights do), vertex 3 a normal of length 0.9 and
/// weights that sum to 1.0001 over the two sets.
fn skinned_source() -> (GltfSource, [[f32; 3]; 4], [Weights; 4]) {
    let positions = [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
    let normals = [[0f32, 0., 1.], [0., 0., 2.], [0.6, 0., 0.8], [0., 0., 0.9]];
    let weights = [
        [[0.5f32, 0.5, 0.0, 0.0], [0.0; 4]],
        [[0.600061, 0.400061, 0.0, 0.0], [0.0; 4]],
        [[0.25, 0.25, 0.25, 0.25], [0.0; 4]],
        [[0.4, 0.3, 0.0, 0.0], [0.3001, 0.0, 0.0, 0.0]],
    ];
    let f32s = |v: &[f32]| v.iter().flat_map(|c| c.to_le_bytes()).collect::<Vec<u8>>();
    let mut bin = f32s(positions.as_flattened()); // 0..48
    bin.extend(f32s(normals.as_flattened())); // 48..96
    let set = |s: usize| -> Vec<f32> { weights.iter().flat_map(|w| w[s]).collect() };
    bin.extend(f32s(&set(0))); // 96..160
    bin.extend(f32s(&set(1))); // 160..224
    bin.extend([0u8, 1, 0, 0, 0, 1, 0, 0, 0, 1, 2, 3, 0, 1, 0, 0]); // 224..240 JOINTS_0
    bin.extend([0u8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0]); // 240..256 JOINTS_1
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes()); // 256..268
    }
    let view = |offset: usize, length: usize| json!({"buffer": 0, "byteOffset": offset, "byteLength": length});
    let document = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"name": "skinned", "mesh": 0, "skin": 0},
            {"name": "j0", "children": [2, 3, 4]}, {"name": "j1"}, {"name": "j2"}, {"name": "j3"}
        ],
        "skins": [{"joints": [1, 2, 3, 4]}],
        "meshes": [{"primitives": [{"attributes": {
            "POSITION": 0, "NORMAL": 1, "WEIGHTS_0": 2, "WEIGHTS_1": 3,
            "JOINTS_0": 4, "JOINTS_1": 5
        }, "indices": 6}]}],
        "accessors": [
            {"bufferView": 0, "componentType": FLOAT, "type": "VEC3", "count": 4,
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": FLOAT, "type": "VEC3", "count": 4},
            {"bufferView": 2, "componentType": FLOAT, "type": "VEC4", "count": 4},
            {"bufferView": 3, "componentType": FLOAT, "type": "VEC4", "count": 4,
             "min": [0.0, 0.0, 0.0, 0.0], "max": [0.3001, 0.0, 0.0, 0.0]},
            {"bufferView": 4, "componentType": UNSIGNED_BYTE, "type": "VEC4", "count": 4},
            {"bufferView": 5, "componentType": UNSIGNED_BYTE, "type": "VEC4", "count": 4},
            {"bufferView": 6, "componentType": 5123, "type": "SCALAR", "count": 6}
        ],
        "bufferViews": [view(0, 48), view(48, 48), view(96, 64), view(160, 64),
                        view(224, 16), view(240, 16), view(256, 12)],
        "buffers": [{"byteLength": bin.len()}]
    });
    let source = GltfSource {
        document,
        buffers: vec![Some(bin)],
        image_files: Vec::new(),
        instances: vec![PrimitiveInstance {
            node: Some(0),
            mesh: 0,
            primitive: 0,
            first_vertex: 0,
            vertex_count: 4,
        }],
        texture_spaces: vec![None],
        ..GltfSource::default()
    };
    (source, normals, weights)
}

/// The float `VEC3`/`VEC4` elements of attribute `name` of the first primitive of `bytes`.
fn float_attribute(bytes: &[u8], name: &str) -> (Vec<Vec<f32>>, Value) {
    let p = parse(bytes, &mut Vec::new()).unwrap();
    let i = p.doc["meshes"][0]["primitives"][0]["attributes"][name]
        .as_u64()
        .unwrap() as usize;
    let data = read_accessor(&p, i).unwrap();
    let accessor = p.doc["accessors"][i].clone();
    let values = data
        .values
        .chunks(data.components)
        .map(|e| e.iter().map(|&x| x as f32).collect())
        .collect();
    (values, accessor)
}

#[test]
fn preserving_renormalizes_weights_that_do_not_sum_to_1_and_keeps_those_that_do() {
    let (source, _, weights) = skinned_source();
    let out = encode_preserving(&source, &[0.5; 4], Container::Glb).expect("rebuilds");
    assert_eq!(validate(&out.bytes), Ok(()));
    let (w0, a0) = float_attribute(&out.bytes, "WEIGHTS_0");
    let (w1, a1) = float_attribute(&out.bytes, "WEIGHTS_1");
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for k in 0..4 {
        let written = [
            <[f32; 4]>::try_from(&w0[k][..]).unwrap(),
            <[f32; 4]>::try_from(&w1[k][..]).unwrap(),
        ];
        assert_eq!(
            super::elements::weights_normalized(&written),
            Some(true),
            "vertex {k}: {written:?}"
        );
        let input = weights[k];
        if k % 2 == 0 {
            // Already summing to 1: written bit for bit.
            assert_eq!(bits(&w0[k]), bits(&input[0]), "vertex {k}");
            assert_eq!(bits(&w1[k]), bits(&input[1]), "vertex {k}");
            continue;
        }
        // Divided by their sum: the same proportions.
        let sum: f64 = input.iter().flatten().map(|&x| f64::from(x)).sum();
        for (set, w) in [&w0[k], &w1[k]].into_iter().enumerate() {
            for c in 0..4 {
                let want = f64::from(input[set][c]) / sum;
                assert!((f64::from(w[c]) - want).abs() <= 1e-7, "vertex {k} {w:?}");
            }
        }
    }
    assert!(weights_before_fix_fail_the_rule(&weights));
    // The bounds of a changed accessor follow its data; one without them gets none.
    assert_eq!(a0.get("max"), None);
    let max1 = (0..4).map(|k| w1[k][0]).fold(0.0f32, f32::max);
    assert_eq!(a1["max"][0].as_f64().unwrap() as f32, max1);
    assert!(max1 < 0.3001, "{max1}");
    assert!(
        out.notes
            .iter()
            .any(|n| n.contains("skin weights of 2 vertices")),
        "{:?}",
        out.notes
    );
}

/// The input's vertices 1 and 3 break the rule the fix is for (so the test above can fail).
fn weights_before_fix_fail_the_rule(weights: &[Weights; 4]) -> bool {
    let check = |k: usize| super::elements::weights_normalized(&weights[k]);
    check(0) == Some(true)
        && check(1) == Some(false)
        && check(2) == Some(true)
        && check(3) == Some(false)
}

#[test]
fn preserving_rescales_normals_to_unit_length_and_keeps_unit_ones_bit_for_bit() {
    let (source, normals, _) = skinned_source();
    let out = encode_preserving(&source, &[0.5; 4], Container::Glb).expect("rebuilds");
    let (n, _) = float_attribute(&out.bytes, "NORMAL");
    for k in 0..4 {
        let len = n[k]
            .iter()
            .map(|&c| f64::from(c).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((len - 1.0).abs() <= 1e-6, "vertex {k}: length {len}");
        let input_len = normals[k]
            .iter()
            .map(|&c| f64::from(c).powi(2))
            .sum::<f64>()
            .sqrt();
        if (input_len - 1.0).abs() <= 5e-4 {
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&n[k]), bits(&normals[k]), "vertex {k}");
        } else {
            for c in 0..3 {
                let want = f64::from(normals[k][c]) / input_len;
                assert!((f64::from(n[k][c]) - want).abs() <= 1e-7, "vertex {k}");
            }
        }
    }
    assert!(
        out.notes.iter().any(|n| n.contains("2 normals")),
        "{:?}",
        out.notes
    );
}

#[test]
fn the_checker_rejects_weights_that_do_not_sum_to_1() {
    let (mut source, _, _) = skinned_source();
    // Only vertex 0's weights, made to sum to 1.0002; the normals made unit.
    let mut bin = source.buffers[0].take().unwrap();
    bin[96..100].copy_from_slice(&0.5002f32.to_le_bytes());
    for (k, n) in [[0f32, 0., 1.]; 4].iter().enumerate() {
        for (c, x) in n.iter().enumerate() {
            let at = 48 + 12 * k + 4 * c;
            bin[at..at + 4].copy_from_slice(&x.to_le_bytes());
        }
    }
    source.buffers[0] = Some(bin.clone());
    let fixed = encode_preserving(&source, &[0.5; 4], Container::Glb).expect("rebuilds");
    assert_eq!(validate(&fixed.bytes), Ok(()));
    // The same file with the input's weights put back is refused by the checker.
    let p = parse(&fixed.bytes, &mut Vec::new()).unwrap();
    let i = p.doc["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"]
        .as_u64()
        .unwrap() as usize;
    let view =
        &p.doc["bufferViews"][p.doc["accessors"][i]["bufferView"].as_u64().unwrap() as usize];
    let json_len = read_u32(&fixed.bytes, 12).unwrap() as usize;
    let at = 20 + json_len + 8 + view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let mut broken = fixed.bytes.clone();
    broken[at..at + 64].copy_from_slice(&bin[96..160]);
    let errors = validate(&broken).unwrap_err();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("weights of vertex 0 do not sum to 1")),
        "{errors:?}"
    );
}
