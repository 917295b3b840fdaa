//! Our glTF outputs read back by `obscura render` and `obscura compare`: a file of several
//! nodes, several primitives and a mesh placed by two nodes (the preserving writer's output),
//! and one with a new atlas's vertex copies (the single-node writer's), each with its `_AO`
//! per primitive, read so that value `k` is vertex `k` of the mesh the loader returns.

use obscura::mesh::{self, LoadOptions};
use obscura::testing::{path_str as s, run, shared_mesh, stderr, stdout};
use serde_json::{json, Value};
use std::path::Path;
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

/// A glTF scene in `dir/in.gltf` (buffer `in.bin`): mesh 0 "pair" has two triangle
/// primitives (suzanne, and a quad standing behind it) and is placed by nodes 1 and 3 (3 the
/// child of 2, translated and rotated); mesh 1 "floor" (a quad under them) by node 4. Five
/// triangle primitive instances.
fn scene(dir: &Path) -> std::path::PathBuf {
    let suzanne = shared_mesh("suzanne");
    let mut bin: Vec<u8> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut add = |bytes: Vec<u8>, accessor: Value, bin: &mut Vec<u8>| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend(bytes);
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    let mut positions = |p: &[[f32; 3]], bin: &mut Vec<u8>| {
        let lo: Vec<f32> = (0..3)
            .map(|k| p.iter().map(|v| v[k]).fold(f32::INFINITY, f32::min))
            .collect();
        let hi: Vec<f32> = (0..3)
            .map(|k| p.iter().map(|v| v[k]).fold(f32::NEG_INFINITY, f32::max))
            .collect();
        let bytes = p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        add(
            bytes,
            json!({"componentType": 5126, "type": "VEC3", "count": p.len(), "min": lo, "max": hi}),
            bin,
        )
    };
    let monkey: Vec<[f32; 3]> = suzanne
        .positions
        .iter()
        .map(|p| p.map(|c| c as f32))
        .collect();
    let wall = [
        [-2f32, -1.5, -1.5],
        [2., -1.5, -1.5],
        [2., 1.5, -1.5],
        [-2., 1.5, -1.5],
    ];
    let floor = [
        [-3f32, -1.2, -3.],
        [-3., -1.2, 3.],
        [3., -1.2, 3.],
        [3., -1.2, -3.],
    ];
    let p_monkey = positions(&monkey, &mut bin);
    let p_wall = positions(&wall, &mut bin);
    let p_floor = positions(&floor, &mut bin);
    let quad: Vec<u8> = [0u32, 1, 2, 0, 2, 3]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let tri: Vec<u8> = suzanne
        .triangles
        .iter()
        .flatten()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let i_monkey = add(
        tri,
        json!({"componentType": 5125, "type": "SCALAR", "count": suzanne.triangles.len() * 3}),
        &mut bin,
    );
    let i_quad = add(
        quad,
        json!({"componentType": 5125, "type": "SCALAR", "count": 6}),
        &mut bin,
    );
    std::fs::write(dir.join("in.bin"), &bin).unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "root", "children": [1, 2, 4]},
            {"name": "left", "mesh": 0, "translation": [-3.0, 0.0, 0.0]},
            {"name": "frame", "children": [3], "rotation": [0.0, h, 0.0, h]},
            {"name": "right", "mesh": 0, "translation": [0.0, 0.0, 3.0]},
            {"name": "ground", "mesh": 1, "scale": [2.0, 1.0, 2.0]}
        ],
        "meshes": [
            {"name": "pair", "primitives": [
                {"attributes": {"POSITION": p_monkey}, "indices": i_monkey},
                {"attributes": {"POSITION": p_wall}, "indices": i_quad}
            ]},
            {"name": "floor", "primitives": [{"attributes": {"POSITION": p_floor}, "indices": i_quad}]}
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"uri": "in.bin", "byteLength": bin.len()}]
    });
    let path = dir.join("in.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    path
}

/// `compare FILE FILE --json`: its count and RMSE.
fn compare_with_itself(file: &Path) -> (u64, f64) {
    let o = obscura(&["compare", s(file), s(file), "--json"]);
    assert!(o.status.success(), "compare failed: {}", stderr(&o));
    let c: Value = serde_json::from_str(&stdout(&o)).unwrap();
    (c["count"].as_u64().unwrap(), c["rmse"].as_f64().unwrap())
}

fn render(file: &Path, png: &Path) {
    let o = obscura(&[
        "render",
        s(file),
        "-o",
        s(png),
        "--width",
        "64",
        "--height",
        "48",
    ]);
    assert!(o.status.success(), "render failed: {}", stderr(&o));
    assert!(std::fs::metadata(png).unwrap().len() > 0);
}

#[test]
fn render_and_compare_read_a_multi_node_multi_primitive_instanced_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = scene(dir.path());
    let (out, raw) = (dir.path().join("out.glb"), dir.path().join("ao.f32"));
    let o = obscura(&[
        "bake",
        s(&input),
        "-o",
        s(&out),
        "--raw",
        s(&raw),
        "--quiet",
    ]);
    assert!(o.status.success(), "bake failed: {}", stderr(&o));

    // The preserving writer's file: five nodes, three mesh copies (one per placing node),
    // five triangle primitives, each with an _AO of its own.
    let bytes = std::fs::read(&out).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    assert_eq!(doc["nodes"].as_array().unwrap().len(), 5);
    let meshes = doc["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), 3);
    let primitives: Vec<&Value> = meshes
        .iter()
        .flat_map(|m| m["primitives"].as_array().unwrap())
        .collect();
    assert_eq!(primitives.len(), 5);
    assert!(primitives.iter().all(|p| p["attributes"]["_AO"].is_u64()));

    let loaded = mesh::load(&out, &LoadOptions::default()).unwrap();
    let suzanne = shared_mesh("suzanne").positions.len();
    assert_eq!(loaded.positions.len(), 2 * (suzanne + 4) + 4);
    // Every value, in the loader's vertex order: those the bake computed (--raw), bit for
    // bit, NaN (suzanne's vertices in no triangle) written as 1 = open.
    let values = obscura::output::read_values(&out).unwrap();
    let baked: Vec<f32> = obscura::output::read_raw(&raw)
        .unwrap()
        .into_iter()
        .map(|v| if v.is_nan() { 1.0 } else { v })
        .collect();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&values), bits(&baked));
    assert!(
        values.iter().any(|&v| v < 0.9),
        "the floor and wall occlude"
    );

    render(&out, &dir.path().join("out.png"));
    assert_eq!(
        compare_with_itself(&out),
        (loaded.positions.len() as u64, 0.0)
    );
    // Against the raw values too: the same order (the NaN vertices are left out).
    let o = obscura(&["compare", s(&raw), s(&out), "--json"]);
    assert!(o.status.success(), "compare failed: {}", stderr(&o));
    let c: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(c["rmse"].as_f64(), Some(0.0));
    let nan = obscura::output::read_raw(&raw)
        .unwrap()
        .iter()
        .filter(|v| v.is_nan())
        .count();
    assert_eq!(c["compared"].as_u64(), Some((values.len() - nan) as u64));
}

#[test]
fn render_and_compare_read_an_output_with_a_new_atlas() {
    let dir = tempfile::tempdir().unwrap();
    let input = scene(dir.path());
    let (out, png) = (dir.path().join("atlas.glb"), dir.path().join("ao.png"));
    let o = obscura(&[
        "bake",
        s(&input),
        "-o",
        s(&out),
        "--texture",
        "64",
        "--atlas",
        "new",
        "--texture-out",
        s(&png),
        "--quiet",
    ]);
    assert!(o.status.success(), "bake failed: {}", stderr(&o));
    let loaded = mesh::load(&out, &LoadOptions::default()).unwrap();
    let input_vertices = mesh::load(&input, &LoadOptions::default())
        .unwrap()
        .positions
        .len();
    assert!(
        loaded.positions.len() > input_vertices,
        "the atlas adds vertex copies at its seams: {} vs {input_vertices}",
        loaded.positions.len()
    );
    render(&out, &dir.path().join("atlas.png"));
    assert_eq!(
        compare_with_itself(&out),
        (loaded.positions.len() as u64, 0.0)
    );
}

#[test]
fn a_primitive_without_ao_among_primitives_with_it_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let input = scene(dir.path());
    let out = dir.path().join("out.gltf");
    let o = obscura(&["bake", s(&input), "-o", s(&out), "--quiet"]);
    assert!(o.status.success(), "bake failed: {}", stderr(&o));
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let attributes = doc["meshes"][1]["primitives"][1]["attributes"]
        .as_object_mut()
        .unwrap();
    assert!(attributes.remove("_AO").is_some());
    std::fs::write(&out, serde_json::to_vec(&doc).unwrap()).unwrap();
    let o = obscura(&["compare", s(&out), s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("mesh 1 primitive 1 (placed by node 3) has no _AO attribute"),
        "{}",
        stderr(&o)
    );
}
