//! Writes the seed corpora of the fuzz targets: small valid files of every format, made from the
//! corpus test's reference scene and from the first faces of the shared `suzanne.obj`.
//!
//! Usage: `cargo run --manifest-path fuzz/Cargo.toml --example seed -- OUT_DIR [MESHES_DIR]`
//! writes `OUT_DIR/{obj,ply,stl,gltf,bake}/seed-*`. `MESHES_DIR` defaults to
//! `data/meshes` of the repository; without it the suzanne seeds are skipped
//! (with a note), the reference-scene seeds are always written. Nothing here is committed:
//! `fuzz/corpus` is ignored by git.

use obscura::mesh::{self, LoadOptions};
use obscura_fuzz::encode::{self, PlyFormat, Scene};
use serde_json::json;
use std::path::PathBuf;

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next().map(PathBuf::from) else {
        eprintln!("usage: seed OUT_DIR [MESHES_DIR]");
        std::process::exit(2);
    };
    let meshes = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| obscura::testing::shared_data_path().join("meshes"));

    let mut scenes = vec![("reference", encode::reference())];
    let suzanne = meshes.join("suzanne.obj");
    match mesh::load(&suzanne, &LoadOptions::default()) {
        Ok(m) => {
            for n in [8usize, 40, 150] {
                scenes.push((
                    match n {
                        8 => "suzanne8",
                        40 => "suzanne40",
                        _ => "suzanne150",
                    },
                    first_triangles(&m, n),
                ));
            }
        }
        Err(e) => eprintln!("seed: note: no suzanne seeds ({e})"),
    }

    let mut count = 0;
    let mut put = |target: &str, name: &str, bytes: &[u8]| {
        let dir = out.join(target);
        std::fs::create_dir_all(&dir).expect("cannot create the corpus folder");
        std::fs::write(dir.join(format!("seed-{name}")), bytes).expect("cannot write a seed");
        count += 1;
    };

    for (name, s) in &scenes {
        let obj = encode::obj(s);
        put("obj", &format!("{name}.obj"), &obj);
        put(
            "obj",
            &format!("{name}-crlf.obj"),
            &encode::obj_with(s, "\r\n", ""),
        );
        let plys = [
            ("ascii", encode::ply(s, PlyFormat::Ascii, false, false)),
            ("le", encode::ply(s, PlyFormat::BinaryLe, false, true)),
            ("be", encode::ply(s, PlyFormat::BinaryBe, false, false)),
            ("double", encode::ply(s, PlyFormat::BinaryLe, true, true)),
        ];
        for (kind, bytes) in &plys {
            put("ply", &format!("{name}-{kind}.ply"), bytes);
        }
        let stl_binary = encode::stl_binary(s, "binary seed");
        put("stl", &format!("{name}-binary.stl"), &stl_binary);
        put(
            "stl",
            &format!("{name}-solid-header.stl"),
            &encode::stl_binary(s, "solid seed"),
        );
        put("stl", &format!("{name}-ascii.stl"), &encode::stl_ascii(s));
        let (doc, bin) = encode::gltf(s);
        let glb = encode::glb(&doc, &bin);
        put("gltf", &format!("{name}.glb"), &glb);
        let embedded = encode::gltf_text(&encode::with_uri(doc.clone(), &encode::data_uri(&bin)));
        put("gltf", &format!("{name}-data-uri.gltf"), &embedded);

        // The bake target: [format, options, options] + file. Formats: 0 obj, 1 ply, 2 stl,
        // 3 glb, 4 gltf (see obscura_fuzz::bake_check).
        let files: [(u8, &[u8]); 5] = [
            (0, &obj),
            (1, &plys[1].1),
            (2, &stl_binary),
            (3, &glb),
            (4, &embedded),
        ];
        for (i, (format, bytes)) in files.iter().enumerate() {
            // A spread of option bytes: range, leaf size, hemisphere test, grouping, passes,
            // emitter side.
            let options = [[0x00, 0x00], [0x05, 0x01], [0x2a, 0x06], [0x5f, 0x0e]];
            let [o1, o2] = options[i % options.len()];
            let mut seed = vec![*format, o1, o2];
            seed.extend_from_slice(bytes);
            put("bake", &format!("{name}-{i}"), &seed);
        }
    }

    // glTF shapes the scene encoder does not make: an external buffer (the fuzz target's folder
    // holds the reference scene's buffer as `buffer.bin` and `sub/buffer.bin`), strips and
    // fans, a strided view, quantized positions, sparse accessors, and a node hierarchy with
    // transforms.
    let r = encode::reference();
    let (doc, bin) = encode::gltf(&r);
    for uri in ["buffer.bin", "sub/buffer.bin", "sub%2Fbuffer.bin"] {
        let d = encode::with_uri(doc.clone(), uri);
        put(
            "gltf",
            &format!("external-{}.gltf", uri.replace(['/', '%'], "_")),
            &encode::gltf_text(&d),
        );
    }
    let embedded = encode::with_uri(doc.clone(), &encode::data_uri(&bin));
    for mode in [5, 6] {
        let mut d = embedded.clone();
        d["meshes"][0]["primitives"][0]["mode"] = json!(mode);
        put("gltf", &format!("mode{mode}.gltf"), &encode::gltf_text(&d));
    }
    let mut d = embedded.clone();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    d["nodes"] = json!([
        { "children": [1, 2], "translation": [1.0, 2.0, 3.0] },
        { "mesh": 0, "rotation": [0.0, h, 0.0, h], "scale": [1.0, -1.0, 2.0] },
        { "mesh": 0, "matrix": [2,0,0,0, 0,2,0,0, 0,0,2,0, 5,0,0,1] }
    ]);
    put("gltf", "hierarchy.gltf", &encode::gltf_text(&d));
    let mut d = embedded.clone();
    d["accessors"][0]["count"] = json!(r.positions.len() / 2);
    d["bufferViews"][0]["byteStride"] = json!(24);
    d["meshes"][0]["primitives"][0]
        .as_object_mut()
        .map(|p| p.remove("indices"));
    put("gltf", "strided-no-indices.gltf", &encode::gltf_text(&d));
    // Sparse positions over their view (the first vertex's put right), and sparse indices
    // over zeros (no bufferView), each in views of their own after the scene's.
    let mut d = embedded.clone();
    let mut bin = bin.clone();
    let mut view = |bin: &mut Vec<u8>, bytes: &[u8]| {
        bin.resize(bin.len().next_multiple_of(4), 0);
        let views = d["bufferViews"].as_array_mut().expect("views");
        views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() }));
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let first: Vec<u8> = r.positions[0]
        .iter()
        .flat_map(|&c| (c as f32).to_le_bytes())
        .collect();
    let (i0, v0) = (view(&mut bin, &[0]), view(&mut bin, &first));
    let corners: Vec<u8> = r
        .triangles
        .iter()
        .flatten()
        .flat_map(|&i| (i as u16).to_le_bytes())
        .collect();
    let every: Vec<u8> = (0..r.triangles.len() as u16 * 3)
        .flat_map(u16::to_le_bytes)
        .collect();
    let (i1, v1) = (view(&mut bin, &every), view(&mut bin, &corners));
    d["accessors"][0]["sparse"] = json!({ "count": 1,
        "indices": { "bufferView": i0, "componentType": 5121 }, "values": { "bufferView": v0 } });
    let n = r.triangles.len() * 3;
    let indices = d["accessors"].as_array().expect("accessors").len();
    d["accessors"]
        .as_array_mut()
        .expect("accessors")
        .push(json!({
        "componentType": 5123, "type": "SCALAR", "count": n,
        "sparse": { "count": n, "indices": { "bufferView": i1, "componentType": 5123 },
                    "values": { "bufferView": v1 } } }));
    d["meshes"][0]["primitives"][0]["indices"] = json!(indices);
    d["buffers"][0] = json!({ "byteLength": bin.len(), "uri": encode::data_uri(&bin) });
    put("gltf", "sparse.gltf", &encode::gltf_text(&d));
    let quantized = quantized_gltf(&r);
    put("gltf", "quantized.gltf", &quantized);
    put(
        "bake",
        "quantized",
        &[[4u8, 0, 0].as_slice(), &quantized].concat(),
    );

    // OBJ and PLY syntax the encoders do not make.
    put(
        "obj",
        "corners.obj",
        b"v 0 0 0\nv 1 0 0 1\nv 1 1 0 0.5 0.5 0.5\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
          f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -2//1 -1//1\nf 1/1 3/1 4/1\n# comment\n",
    );
    put(
        "ply",
        "tristrips.ply",
        b"ply\nformat ascii 1.0\ncomment strips\nelement vertex 5\nproperty float x\n\
          property float y\nproperty float z\nelement tristrips 1\n\
          property list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n2 1 0\n\
          7 0 1 2 3 -1 3 4\n",
    );
    put(
        "stl",
        "uppercase.stl",
        b"SOLID x\nFACET NORMAL 0 0 1\nOUTER LOOP\nVERTEX 0 0 0\nVERTEX 1 0 0\nVERTEX 0 1 0\n\
          ENDLOOP\nENDFACET\nENDSOLID x\n",
    );
    eprintln!("seed: wrote {count} seeds under {}", out.display());
}

/// The first `n` triangles of `m` and the vertices they use, renumbered in first-use order.
fn first_triangles(m: &mesh::Mesh, n: usize) -> Scene {
    let mut new_of = vec![u32::MAX; m.positions.len()];
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for t in m.triangles.iter().take(n) {
        triangles.push(t.map(|v| {
            if new_of[v as usize] == u32::MAX {
                new_of[v as usize] = positions.len() as u32;
                positions.push(m.positions[v as usize]);
            }
            new_of[v as usize]
        }));
    }
    Scene {
        positions,
        triangles,
    }
}

/// The scene with positions as normalized `UNSIGNED_SHORT` (KHR_mesh_quantization) and indices
/// as `UNSIGNED_SHORT`, in a data URI.
fn quantized_gltf(s: &Scene) -> Vec<u8> {
    let mut bin = Vec::new();
    for p in &s.positions {
        for &c in p {
            bin.extend_from_slice(&((c / 4.0 * 65535.0) as u16).to_le_bytes());
        }
        bin.extend_from_slice(&[0, 0]); // pad each element to 8 bytes (4-byte aligned)
    }
    let positions_len = bin.len();
    for t in &s.triangles {
        for &i in t {
            bin.extend_from_slice(&(i as u16).to_le_bytes());
        }
    }
    let doc = json!({
        "asset": { "version": "2.0" },
        "extensionsUsed": ["KHR_mesh_quantization"],
        "meshes": [ { "primitives": [ { "attributes": { "POSITION": 0 }, "indices": 1 } ] } ],
        "accessors": [
            { "bufferView": 0, "componentType": 5123, "normalized": true,
              "count": s.positions.len(), "type": "VEC3" },
            { "bufferView": 1, "componentType": 5123, "count": s.triangles.len() * 3, "type": "SCALAR" }
        ],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": positions_len, "byteStride": 8 },
            { "buffer": 0, "byteOffset": positions_len, "byteLength": bin.len() - positions_len }
        ],
        "buffers": [ { "byteLength": bin.len(), "uri": encode::data_uri(&bin) } ]
    });
    encode::gltf_text(&doc)
}
