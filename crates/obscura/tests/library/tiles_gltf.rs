//! The streaming pre-pass of `obscura tile` over glTF (`obscura::tiles::stream` through
//! `mesh::gltf::stream`): the chunks cut from a GLB or glTF without loading it are the chunks
//! cut from its load, and the files a load refuses are refused with the load's error.

use super::tiles::{identity, streamed_is_cut};
use obscura::bake::{BakeOptions, Range};
use obscura::mesh::orientation::Policy;
use obscura::mesh::{LoadOptions, Mesh};
use obscura::testing::encode::{self, Scene};
use obscura::testing::shared_mesh;
use obscura::tiles::{self, stream::Streaming, TileError};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// `mesh` as a GLB of one node, one primitive (float positions, `UNSIGNED_INT` indices).
fn glb_of(mesh: &Mesh, dir: &Path, name: &str) -> PathBuf {
    let (doc, bin) = encode::gltf(&Scene::of(mesh));
    let path = dir.join(format!("{name}.glb"));
    std::fs::write(&path, encode::glb(&doc, &bin)).unwrap();
    path
}

#[test]
fn chunks_streamed_from_a_glb_are_the_chunks_cut_in_memory() {
    let dir = tempfile::tempdir().unwrap();
    let bunny = glb_of(&shared_mesh("stanford-bunny"), dir.path(), "bunny");
    // The teapot as `bake -o teapot.glb` writes it (positions, normals, _AO, 16-bit indices).
    let teapot = dir.path().join("teapot.glb");
    let mesh = shared_mesh("teapot");
    let values = vec![0.5f32; mesh.positions.len()];
    let container = obscura::output::gltf::Container::Glb;
    let written =
        obscura::output::gltf::encode(&mesh, &values, container, &Default::default()).unwrap();
    std::fs::write(&teapot, written).unwrap();
    let inward = glb_of(
        &obscura::testing::uv_sphere(1.0, 12, 24, true),
        dir.path(),
        "inward",
    );
    let zoo = encode::gltf_zoo_files(dir.path());
    let mut k = 0;
    let mut cut = |path: &Path, n: usize, flip: bool, policy: Policy| {
        streamed_is_cut(path, n, (flip, policy), &dir.path().join(format!("{k}")));
        k += 1;
    };
    for path in [&bunny, &teapot, &zoo[0]] {
        for n in [1, 2, 7] {
            cut(path, n, false, Policy::Auto);
        }
    }
    // Every container of the zoo: external .bin, data: URI, two buffers, GLB named .gltf.
    for path in &zoo[1..] {
        cut(path, 3, false, Policy::Auto);
    }
    cut(&zoo[3], 5, true, Policy::Warn);
    cut(&bunny, 3, true, Policy::Keep);
    cut(&inward, 3, false, Policy::Auto);
    cut(&inward, 3, true, Policy::Auto);
    cut(&inward, 2, false, Policy::Warn);
    cut(&inward, 2, false, Policy::Keep);
    // The sphere is closed and inside out: auto flipped it (checked against the load above).
    let sphere = obscura::mesh::load(&inward, &LoadOptions::default()).unwrap();
    assert!(
        obscura::mesh::orientation::analyze(&sphere).verdict
            == obscura::mesh::orientation::Verdict::Inward
    );
}

fn cut_into(path: &Path, out: &Path, load: &LoadOptions) -> Result<Streaming, TileError> {
    let options = BakeOptions::for_choice(None, None, Range::PAPER);
    tiles::stream::write_chunks_streaming(
        path,
        2,
        &options,
        load,
        (false, Policy::Auto),
        &identity(),
        out,
    )
}

#[test]
fn a_glb_with_compressed_geometry_is_not_streamed() {
    let dir = tempfile::tempdir().unwrap();
    let (mut doc, bin) = encode::gltf(&Scene::of(&shared_mesh("teapot")));
    doc["extensionsUsed"] = json!(["EXT_meshopt_compression"]);
    let path = dir.path().join("meshopt.glb");
    std::fs::write(&path, encode::glb(&doc, &bin)).unwrap();
    let r = cut_into(&path, &dir.path().join("out"), &LoadOptions::default());
    assert!(
        matches!(&r, Ok(Streaming::NotStreamed(why)) if why.contains("compressed")),
        "{r:?}"
    );
    assert!(!dir.path().join("out").exists());
}

/// `bytes` with the little-endian `u32` at `offset` replaced by `v`.
fn with_u32(bytes: &[u8], offset: usize, v: u32) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[offset..offset + 4].copy_from_slice(&v.to_le_bytes());
    b
}

#[test]
fn a_damaged_glb_is_refused_with_the_loads_error_and_leaves_no_files() {
    let dir = tempfile::tempdir().unwrap();
    let (doc, bin) = encode::gltf_zoo();
    let good = encode::glb(&doc, &bin);
    let json_len = u32::from_le_bytes(good[12..16].try_into().unwrap()) as usize;
    let bin_start = 20 + json_len + 8;
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut d = doc.clone();
        f(&mut d);
        encode::glb(&d, &bin)
    };
    let mut bad: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), Vec::new()),
        ("magic only".into(), good[..3].to_vec()),
        ("not glb".into(), b"{\"asset\": {}}".to_vec()),
        ("header".into(), good[..10].to_vec()),
        ("version".into(), with_u32(&good, 4, 1)),
        ("length below header".into(), with_u32(&good, 8, 8)),
        (
            "length past the end".into(),
            with_u32(&good, 8, good.len() as u32 + 4),
        ),
        ("mid json".into(), good[..40].to_vec()),
        ("chunk past the end".into(), with_u32(&good, 12, 1 << 30)),
        (
            "first chunk not json".into(),
            with_u32(&good, 16, 0x1234_5678),
        ),
        ("bad json".into(), {
            let mut b = good.clone();
            b[20] = b'#';
            b
        }),
        ("mid bin".into(), {
            let cut = bin_start + bin.len() / 2;
            with_u32(&good[..cut], 8, cut as u32)
        }),
        (
            "bin shorter than its buffer".into(),
            edit(&|d| {
                d["buffers"][0]["byteLength"] = json!(bin.len() + 64);
            }),
        ),
        ("index out of range".into(), {
            // The zoo's u8 indices (accessor 4): their first index set to 200 > 119.
            let view = doc["accessors"][4]["bufferView"].as_u64().unwrap() as usize;
            let at = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap() as usize;
            let mut b = good.clone();
            b[bin_start + at] = 200;
            b
        }),
        ("non-finite position".into(), {
            let mut b = good.clone();
            b[bin_start..bin_start + 4].copy_from_slice(&f32::NAN.to_le_bytes());
            b
        }),
        (
            "accessor past its view".into(),
            edit(&|d| {
                d["accessors"][0]["count"] = json!(100_000);
            }),
        ),
        (
            "bad index type".into(),
            edit(&|d| {
                d["accessors"][2]["componentType"] = json!(5126);
            }),
        ),
        (
            "missing accessor".into(),
            edit(&|d| {
                d["meshes"][1]["primitives"][1]["indices"] = json!(99);
            }),
        ),
        (
            "node cycle".into(),
            edit(&|d| {
                d["nodes"][6]["children"] = json!([0]);
            }),
        ),
        (
            "unknown mode".into(),
            edit(&|d| {
                d["meshes"][2]["primitives"][1]["mode"] = json!(9);
            }),
        ),
        (
            "sparse".into(),
            edit(&|d| {
                d["accessors"][1]["sparse"] = json!({ "count": 1 });
                d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(1);
            }),
        ),
        (
            "required instancing".into(),
            edit(&|d| {
                d["extensionsRequired"] = json!(["EXT_mesh_gpu_instancing"]);
            }),
        ),
        (
            "no triangles".into(),
            edit(&|d| {
                for m in d["meshes"].as_array_mut().unwrap() {
                    for p in m["primitives"].as_array_mut().unwrap() {
                        p["mode"] = json!(1);
                    }
                }
            }),
        ),
    ];
    // A .gltf whose .bin is missing.
    let (zdoc, _) = encode::gltf_zoo();
    bad.push((
        "missing bin".into(),
        encode::gltf_text(&encode::with_uri(zdoc, "gone.bin")),
    ));
    let default = LoadOptions::default();
    let few_triangles = LoadOptions {
        max_triangles: 1000,
        ..Default::default()
    };
    let few_vertices = LoadOptions {
        max_vertices: 700,
        ..Default::default()
    };
    let mut cases: Vec<(String, Vec<u8>, LoadOptions)> =
        bad.into_iter().map(|(w, b)| (w, b, default)).collect();
    cases.push(("triangle limit".into(), good.clone(), few_triangles));
    cases.push(("vertex limit".into(), good.clone(), few_vertices));
    for (i, (what, bytes, load)) in cases.iter().enumerate() {
        let ext = if what == "missing bin" { "gltf" } else { "glb" };
        let path = dir.path().join(format!("bad{i}.{ext}"));
        std::fs::write(&path, bytes).unwrap();
        let expected = obscura::mesh::load(&path, load)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        let out = dir.path().join(format!("out{i}"));
        let r = cut_into(&path, &out, load);
        assert!(
            matches!(&r, Err(TileError::Load(m)) if *m == expected),
            "{what}: {r:?}, expected {expected}"
        );
        assert!(
            !out.exists() || std::fs::read_dir(&out).unwrap().count() == 0,
            "{what}: files left in {}",
            out.display()
        );
    }
}
