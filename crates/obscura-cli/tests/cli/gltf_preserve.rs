//! `obscura bake in.gltf -o out.glb|out.gltf`: the input's scene, meshes, materials and vertex
//! attributes are kept and the AO is added per primitive instance; inputs that
//! cannot be rebuilt fall back to the single-node file with a warning.

use obscura::mesh::gltf::{parse_with_source, read_float_attribute, PrimitiveInstance};
use obscura::mesh::LoadOptions;
use obscura::output::gltf;
use obscura::testing::{encode, path_str as s, run, stderr};
use serde_json::{json, Value};
use std::path::Path;
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

/// The `_AO` of one of our glTF files, as `obscura::output::read_values` reads it.
fn read_ao(bytes: &[u8]) -> Option<Vec<f32>> {
    read_float_attribute(bytes, Path::new("out.glb"), "_AO").unwrap()
}

const QUAD: [[f32; 3]; 4] = [
    [-1.0, -1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
];
const UV: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];

/// A 2×2 PNG.
fn png() -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, 2, 2);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(&[0, 255, 255, 0]).unwrap();
    writer.finish().unwrap();
    out
}

/// The scene: node 0 "root" (translated) with children 1 "floor" (scaled) and 2 "wall-frame"
/// (rotated 90° about x), whose child 3 "wall" (translated) uses the same mesh as "floor"
/// and stands across the floor (at y = 1), facing its larger part.
/// The mesh "tile" has a triangle primitive (NORMAL, TEXCOORD_0, material 0 with a base
/// colour factor and texture) and a line primitive. Buffer `in.bin`, image `tile.png`.
fn scene(dir: &Path, normal_accessor: Value) -> Value {
    let mut bin = encode::floats(&QUAD); // 0..48 positions
    bin.extend(encode::floats(&[[0.0f32, 0.0, 1.0]; 4])); // 48..96 normals
    bin.extend(encode::floats(&UV)); // 96..128 uvs
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes()); // 128..140 indices
    }
    std::fs::write(dir.join("in.bin"), &bin).unwrap();
    std::fs::write(dir.join("tile.png"), png()).unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    json!({
        "asset": {"version": "2.0", "copyright": "test"},
        "scene": 0,
        "scenes": [{"name": "the scene", "nodes": [0]}],
        "nodes": [
            {"name": "root", "children": [1, 2], "translation": [0.5, 0.0, 0.0]},
            {"name": "floor", "mesh": 0, "scale": [2.0, 2.0, 1.0]},
            {"name": "wall-frame", "children": [3], "rotation": [h, 0.0, 0.0, h]},
            {"name": "wall", "mesh": 0, "translation": [0.0, 1.0, -1.0]}
        ],
        "meshes": [{"name": "tile", "primitives": [
            {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3,
             "material": 0},
            {"attributes": {"POSITION": 0}, "mode": 1}
        ]}],
        "materials": [{"name": "red", "pbrMetallicRoughness": {
            "baseColorFactor": [0.8, 0.1, 0.1, 1.0],
            "baseColorTexture": {"index": 0},
            "metallicFactor": 0.0
        }}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "wrapS": 33648}],
        "images": [{"uri": "tile.png", "name": "tile"}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "type": "VEC3", "count": 4,
             "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.0]},
            normal_accessor,
            {"bufferView": 0, "byteOffset": 96, "componentType": 5126, "type": "VEC2", "count": 4},
            {"bufferView": 1, "componentType": 5123, "type": "SCALAR", "count": 6}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 128},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12}
        ],
        "buffers": [{"uri": "in.bin", "byteLength": bin.len()}]
    })
}

fn normal_accessor() -> Value {
    json!({"bufferView": 0, "byteOffset": 48, "componentType": 5126, "type": "VEC3", "count": 4})
}

/// Splits one of our GLB files into its JSON and BIN chunk.
fn split(glb: &[u8]) -> (Value, Vec<u8>) {
    assert_eq!(&glb[..4], b"glTF");
    let u32_at = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = u32_at(12);
    let json = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin_len = u32_at(bin_at);
    (json, glb[bin_at + 8..bin_at + 8 + bin_len].to_vec())
}

/// The element bytes of accessor `i`, back to back (whatever the view's stride).
fn elements(doc: &Value, bin: &[u8], i: u64) -> Vec<u8> {
    let a = &doc["accessors"][i as usize];
    let view = &doc["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let size = match a["componentType"].as_u64().unwrap() {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        _ => 4,
    } * match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        _ => 4,
    };
    let stride = view["byteStride"].as_u64().unwrap_or(size as u64) as usize;
    let start = view["byteOffset"].as_u64().unwrap_or(0) as usize
        + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    (0..a["count"].as_u64().unwrap() as usize)
        .flat_map(|k| bin[start + k * stride..start + k * stride + size].to_vec())
        .collect()
}

fn floats(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

struct Baked {
    input: Value,
    input_path: std::path::PathBuf,
    out: Vec<u8>,
    raw: Vec<f32>,
    stderr: String,
    _dir: tempfile::TempDir,
}

/// Bakes the test scene (files in a fresh folder) to `out_name`.
fn bake(out_name: &str) -> Baked {
    let dir = tempfile::tempdir().unwrap();
    let input = scene(dir.path(), normal_accessor());
    bake_in(dir, input, out_name)
}

/// Bakes `input` as `in.gltf` in `dir` (where its buffer and image files are) to `out_name`,
/// with the AO also as `--raw`, at unlimited range.
fn bake_in(dir: tempfile::TempDir, input: Value, out_name: &str) -> Baked {
    let input_path = dir.path().join("in.gltf");
    std::fs::write(&input_path, serde_json::to_vec(&input).unwrap()).unwrap();
    let out = dir.path().join(out_name);
    let raw = dir.path().join("ao.raw");
    // Unlimited range: the default L/12 is shorter than this scene's vertex spacing.
    let o = obscura(&[
        "bake",
        s(&input_path),
        "-o",
        s(&out),
        "--raw",
        s(&raw),
        "--range",
        "inf",
    ]);
    assert!(o.status.success(), "bake failed: {}", stderr(&o));
    Baked {
        input,
        input_path,
        out: std::fs::read(&out).unwrap(),
        raw: floats(&std::fs::read(&raw).unwrap()),
        stderr: stderr(&o),
        _dir: dir,
    }
}

fn instances(b: &Baked) -> Vec<PrimitiveInstance> {
    let bytes = std::fs::read(&b.input_path).unwrap();
    let (_, source) =
        parse_with_source(&bytes, &b.input_path, false, &LoadOptions::default()).unwrap();
    source.instances
}

fn preserved() -> (Baked, Value, Vec<u8>) {
    let b = bake("out.glb");
    let (doc, bin) = split(&b.out);
    (b, doc, bin)
}

#[test]
fn preserved_output_is_valid_gltf_without_warnings() {
    let (b, _, _) = preserved();
    assert_eq!(gltf::validate(&b.out), Ok(()));
    assert!(!b.stderr.contains("warning"), "{}", b.stderr);
}

#[test]
fn preserved_output_keeps_node_names_hierarchy_and_transforms() {
    let (b, doc, _) = preserved();
    for key in [
        "name",
        "children",
        "translation",
        "rotation",
        "scale",
        "matrix",
    ] {
        for n in 0..4 {
            assert_eq!(
                doc["nodes"][n].get(key),
                b.input["nodes"][n].get(key),
                "node {n} {key}"
            );
        }
    }
    assert_eq!(doc["nodes"].as_array().unwrap().len(), 4);
    assert_eq!(doc["scenes"], b.input["scenes"]);
    assert_eq!(doc["scene"], json!(0));
    assert_eq!(doc["asset"]["copyright"], json!("test"));
}

#[test]
fn preserved_output_gives_each_instance_of_a_shared_mesh_its_own_copy() {
    let (_, doc, _) = preserved();
    let floor = doc["nodes"][1]["mesh"].as_u64().unwrap();
    let wall = doc["nodes"][3]["mesh"].as_u64().unwrap();
    assert_ne!(floor, wall);
    assert_eq!(doc["meshes"].as_array().unwrap().len(), 2);
    for m in [floor, wall] {
        assert_eq!(doc["meshes"][m as usize]["name"], json!("tile"));
    }
    assert!(doc["nodes"][0].get("mesh").is_none());
}

#[test]
fn preserved_output_keeps_materials_textures_and_the_image_bytes() {
    let (b, doc, bin) = preserved();
    for key in ["materials", "textures", "samplers"] {
        assert_eq!(doc[key], b.input[key], "{key}");
    }
    for m in 0..2 {
        assert_eq!(doc["meshes"][m]["primitives"][0]["material"], json!(0));
        assert!(doc["meshes"][m]["primitives"][1].get("material").is_none());
    }
    let image = &doc["images"][0];
    assert_eq!(image["name"], json!("tile"));
    assert_eq!(image["mimeType"], json!("image/png"));
    let view = &doc["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
    let o = view["byteOffset"].as_u64().unwrap() as usize;
    let l = view["byteLength"].as_u64().unwrap() as usize;
    assert_eq!(bin[o..o + l], png()[..]);
}

#[test]
fn preserved_output_copies_normal_and_texcoord_bytes() {
    let (_, doc, bin) = preserved();
    for m in 0..2 {
        let attributes = &doc["meshes"][m]["primitives"][0]["attributes"];
        let normal = elements(&doc, &bin, attributes["NORMAL"].as_u64().unwrap());
        assert_eq!(normal, encode::floats(&[[0.0f32, 0.0, 1.0]; 4]));
        let uv = elements(&doc, &bin, attributes["TEXCOORD_0"].as_u64().unwrap());
        assert_eq!(uv, encode::floats(&UV));
        // Positions stay in the mesh's own frame: the node transforms place them.
        let p = elements(&doc, &bin, attributes["POSITION"].as_u64().unwrap());
        assert_eq!(p, encode::floats(&QUAD));
    }
}

#[test]
fn preserved_output_has_each_instances_ao_in_loader_order() {
    let (b, doc, bin) = preserved();
    let instances = instances(&b);
    assert_eq!(instances.len(), 2);
    let mut seen = Vec::new();
    for instance in &instances {
        let node = instance.node.unwrap();
        let m = doc["nodes"][node]["mesh"].as_u64().unwrap() as usize;
        let attributes = &doc["meshes"][m]["primitives"][instance.primitive]["attributes"];
        let ao = floats(&elements(&doc, &bin, attributes["_AO"].as_u64().unwrap()));
        let expected = &b.raw[instance.first_vertex..instance.first_vertex + instance.vertex_count];
        assert_eq!(ao, expected, "node {node}");
        let colors = elements(&doc, &bin, attributes["COLOR_0"].as_u64().unwrap());
        let gray: Vec<u8> = expected
            .iter()
            .flat_map(|&a| {
                let g = (a.clamp(0.0, 1.0) * 255.0).round() as u8;
                [g, g, g, 255]
            })
            .collect();
        assert_eq!(colors, gray);
        seen.push(ao);
    }
    // The wall stands on the floor, so both are occluded, and differently.
    assert_ne!(seen[0], seen[1]);
}

#[test]
fn preserved_output_copies_line_primitives_without_ao() {
    let (_, doc, _) = preserved();
    for m in 0..2 {
        let lines = &doc["meshes"][m]["primitives"][1];
        assert_eq!(lines["mode"], json!(1));
        assert!(lines["attributes"].get("_AO").is_none());
        assert!(lines["attributes"].get("POSITION").is_some());
    }
}

#[test]
fn preserved_embedded_gltf_is_valid_and_self_contained() {
    let b = bake("out.gltf");
    assert_eq!(gltf::validate(&b.out), Ok(()));
    let doc: Value = serde_json::from_slice(&b.out).unwrap();
    assert!(doc["buffers"][0]["uri"]
        .as_str()
        .unwrap()
        .starts_with("data:application/octet-stream;base64,"));
    assert!(doc["images"][0]["uri"]
        .as_str()
        .unwrap()
        .starts_with("data:image/png;base64,"));
    assert_eq!(doc["nodes"][3]["name"], json!("wall"));
}

#[test]
fn existing_color_0_is_kept_and_only_ao_is_added() {
    let dir = tempfile::tempdir().unwrap();
    let mut input = scene(dir.path(), normal_accessor());
    // Use the normals as colours (all in [0, 1]).
    input["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(1);
    let b = bake_in(dir, input, "out.glb");
    assert_eq!(gltf::validate(&b.out), Ok(()));
    let (doc, bin) = split(&b.out);
    let attributes = &doc["meshes"][0]["primitives"][0]["attributes"];
    assert_eq!(
        elements(&doc, &bin, attributes["COLOR_0"].as_u64().unwrap()),
        encode::floats(&[[0.0f32, 0.0, 1.0]; 4])
    );
    assert!(attributes.get("_AO").is_some());
    assert!(b.stderr.contains("COLOR_0 of their own"), "{}", b.stderr);
}

/// A fallback is the old single-node file: valid, one node, the whole mesh's AO.
fn assert_single_node_fallback(b: &Baked) {
    assert!(
        b.stderr.contains("warning") && b.stderr.contains("not preserved"),
        "{}",
        b.stderr
    );
    assert_eq!(gltf::validate(&b.out), Ok(()));
    let (doc, _) = split(&b.out);
    assert_eq!(doc["nodes"].as_array().unwrap().len(), 1);
    assert_eq!(read_ao(&b.out).unwrap().len(), b.raw.len());
}

/// Sparse accessors (Blender's exporter writes morph targets so) and accessors without a
/// bufferView are copied dense: the same values, the scene kept.
#[test]
fn sparse_accessors_are_written_dense_and_the_scene_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    // Vertex 0's normal replaced by the (unit) normal stored at byte 48 … the same value, so
    // the substitution is checked by the morph target below; its displacement: vertex 0 by
    // (0, 0, 1), the others none (no bufferView: zeros).
    let sparse = |values_offset: u64| {
        json!({"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
               "values": {"bufferView": 0, "byteOffset": values_offset}})
    };
    let mut normal = normal_accessor();
    normal["sparse"] = sparse(48);
    let mut input = scene(dir.path(), normal);
    input["accessors"].as_array_mut().unwrap().push(json!({
        "componentType": 5126, "type": "VEC3", "count": 4,
        "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 1.0], "sparse": sparse(48)
    }));
    // A second target without a bufferView or substitutions: zeros.
    input["accessors"].as_array_mut().unwrap().push(json!({
        "componentType": 5126, "type": "VEC3", "count": 4,
        "min": [0.0, 0.0, 0.0], "max": [0.0, 0.0, 0.0]
    }));
    for p in 0..2 {
        input["meshes"][0]["primitives"][p]["targets"] = json!([{"POSITION": 4}, {"POSITION": 5}]);
    }
    input["meshes"][0]["weights"] = json!([0.5, 0.25]);
    let b = bake_in(dir, input, "out.glb");
    assert!(!b.stderr.contains("not preserved"), "{}", b.stderr);
    assert_eq!(gltf::validate(&b.out), Ok(()));
    let (doc, bin) = split(&b.out);
    assert_eq!(
        doc["nodes"].as_array().unwrap().len(),
        4,
        "the scene is kept"
    );
    let primitive = &doc["meshes"][0]["primitives"][0];
    let target = primitive["targets"][0]["POSITION"].as_u64().unwrap();
    assert!(doc["accessors"][target as usize].get("sparse").is_none());
    let mut expected = vec![[0.0f32; 3]; 4];
    expected[0] = [0.0, 0.0, 1.0];
    assert_eq!(elements(&doc, &bin, target), encode::floats(&expected));
    let normal = primitive["attributes"]["NORMAL"].as_u64().unwrap();
    assert_eq!(
        elements(&doc, &bin, normal),
        encode::floats(&[[0.0f32, 0.0, 1.0]; 4])
    );
    let zeros = primitive["targets"][1]["POSITION"].as_u64().unwrap();
    assert_eq!(
        elements(&doc, &bin, zeros),
        encode::floats(&[[0.0f32; 3]; 4])
    );
    assert_eq!(doc["meshes"][0]["weights"], json!([0.5, 0.25]));
}

#[test]
fn unreadable_image_falls_back_to_the_single_node_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut input = scene(dir.path(), normal_accessor());
    input["images"][0]["uri"] = json!("missing.png");
    let b = bake_in(dir, input, "out.glb");
    assert_single_node_fallback(&b);
    assert!(b.stderr.contains("missing.png"), "{}", b.stderr);
}

#[test]
fn required_extension_falls_back_to_the_single_node_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut input = scene(dir.path(), normal_accessor());
    // Required extensions the writer keeps (quantization, texture transforms, image formats,
    // material models, lights) are rebuilt; one whose meaning the copy could change falls
    // back.
    input["extensionsUsed"] = json!(["VENDOR_geometry"]);
    input["extensionsRequired"] = json!(["VENDOR_geometry"]);
    let b = bake_in(dir, input, "out.glb");
    assert_single_node_fallback(&b);
}

/// Extensions that point only at what the rebuilt file keeps (lights, material models, a
/// vendor's tags) pass through; one that points into renumbered data (instancing's accessors)
/// is left out and named; a required material extension and a WebP image are rebuilt.
#[test]
fn extensions_pass_through_unless_they_point_into_renumbered_data() {
    let dir = tempfile::tempdir().unwrap();
    let mut input = scene(dir.path(), normal_accessor());
    let lights = json!({"lights": [{"type": "point", "intensity": 2.0}]});
    input["extensions"] = json!({"KHR_lights_punctual": lights});
    input["nodes"][0]["extensions"] = json!({"KHR_lights_punctual": {"light": 0}});
    input["nodes"][1]["extensions"] = json!({
        "VENDOR_tag": {"label": "floor"},
        "EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 0}}
    });
    input["materials"][0]["emissiveFactor"] = json!([1.0, 0.5, 0.0]);
    input["materials"][0]["extensions"] = json!({"KHR_materials_emissive_strength":
        {"emissiveStrength": 2.0}});
    input["extensionsUsed"] = json!([
        "KHR_lights_punctual",
        "VENDOR_tag",
        "EXT_mesh_gpu_instancing",
        "KHR_materials_emissive_strength"
    ]);
    input["extensionsRequired"] = json!(["KHR_materials_emissive_strength"]);
    let b = bake_in(dir, input, "out.glb");
    assert_eq!(gltf::validate(&b.out), Ok(()));
    let (doc, _) = split(&b.out);
    assert_eq!(
        doc["nodes"].as_array().unwrap().len(),
        4,
        "the scene is kept"
    );
    assert_eq!(doc["extensions"]["KHR_lights_punctual"], lights);
    assert_eq!(
        doc["nodes"][0]["extensions"]["KHR_lights_punctual"]["light"],
        0
    );
    assert_eq!(
        doc["nodes"][1]["extensions"]["VENDOR_tag"]["label"],
        "floor"
    );
    assert!(doc["nodes"][1]["extensions"]
        .get("EXT_mesh_gpu_instancing")
        .is_none());
    assert_eq!(
        doc["materials"][0]["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"],
        2.0
    );
    assert_eq!(
        doc["extensionsUsed"],
        json!([
            "KHR_lights_punctual",
            "VENDOR_tag",
            "KHR_materials_emissive_strength"
        ])
    );
    assert_eq!(
        doc["extensionsRequired"],
        json!(["KHR_materials_emissive_strength"])
    );
    assert!(
        b.stderr
            .contains("not preserved: the extensions EXT_mesh_gpu_instancing"),
        "{}",
        b.stderr
    );
}

#[test]
fn rebaking_a_preserved_file_replaces_its_ao_without_adding_accessors() {
    let b = bake("out.glb");
    let dir = b._dir.path();
    let again = dir.join("again.glb");
    let o = obscura(&[
        "bake",
        s(&dir.join("out.glb")),
        "-o",
        s(&again),
        "--range",
        "inf",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&again).unwrap();
    assert_eq!(gltf::validate(&bytes), Ok(()));
    let ((first, _), (second, _)) = (split(&b.out), split(&bytes));
    assert_eq!(second["nodes"], first["nodes"]);
    assert_eq!(
        second["accessors"].as_array().unwrap().len(),
        first["accessors"].as_array().unwrap().len()
    );
    // The same scene, so the same AO.
    assert_eq!(read_ao(&bytes), read_ao(&b.out));
}
