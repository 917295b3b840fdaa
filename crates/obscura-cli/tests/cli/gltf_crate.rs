//! Our glTF output, read back with the `gltf` crate (an independent reader): per-vertex AO as
//! `_AO` and `COLOR_0`, and an occlusion texture referenced by the material.

use obscura::testing::{path_str as s, run, shared_mesh_path as mesh, stderr};
use std::path::Path;

/// The GLB at `path` parsed by the `gltf` crate, and its binary chunk. (Read without the
/// crate's `import` feature, which would compile the `image` crate and its codecs into the
/// tests for one PNG, decoded here with `png`.)
fn parse(path: &Path) -> (gltf::Gltf, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let mut g = gltf::Gltf::from_slice(&bytes).expect("the gltf crate rejects our GLB");
    let blob = g.blob.take().expect("a GLB binary chunk");
    (g, blob)
}

fn obscura(args: &[&str]) {
    let o = run(Path::new(env!("CARGO_BIN_EXE_obscura")), args);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn per_vertex_glb_loads_in_the_gltf_crate_with_our_ao() {
    let dir = tempfile::tempdir().unwrap();
    let (glb, raw) = (dir.path().join("t.glb"), dir.path().join("t.f32"));
    obscura(&[
        "bake",
        s(&mesh("teapot")),
        "-o",
        s(&glb),
        "--raw",
        s(&raw),
        "--quiet",
    ]);
    let ao = obscura::output::read_raw(&raw).unwrap();
    let (doc, blob) = parse(&glb);
    let mut positions = 0;
    for m in doc.meshes() {
        for p in m.primitives() {
            let reader = p.reader(|b| match b.source() {
                gltf::buffer::Source::Bin => Some(&blob[..]),
                gltf::buffer::Source::Uri(_) => None,
            });
            positions += reader.read_positions().unwrap().count();
            let colors: Vec<[f32; 4]> = reader
                .read_colors(0)
                .expect("COLOR_0")
                .into_rgba_f32()
                .collect();
            let ao_attr = p
                .attributes()
                .find(|(s, _)| matches!(s, gltf::Semantic::Extras(n) if n == "AO"))
                .expect("_AO attribute");
            assert_eq!(ao_attr.1.count(), colors.len());
            // The teapot has no UV seams: glTF vertices are ours, in order.
            for (k, c) in colors.iter().enumerate() {
                assert!(
                    (c[0] - ao[k]).abs() <= 0.5 / 255.0 + 1e-6,
                    "vertex {k}: {} vs {}",
                    c[0],
                    ao[k]
                );
            }
        }
    }
    assert_eq!(positions, ao.len());
}

#[test]
fn texture_glb_references_an_occlusion_texture_the_gltf_crate_can_decode() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("spot.glb");
    obscura(&[
        "bake",
        s(&mesh("spot")),
        "-o",
        s(&glb),
        "--texture",
        "64",
        "--quiet",
    ]);
    let (doc, blob) = parse(&glb);
    let material = doc.materials().next().expect("a material");
    let occlusion = material.occlusion_texture().expect("occlusionTexture");
    let gltf::image::Source::View { view, mime_type } = occlusion.texture().source().source()
    else {
        panic!("the occlusion image is not in the GLB's binary chunk");
    };
    assert_eq!(mime_type, "image/png");
    let png = &blob[view.offset()..view.offset() + view.length()];
    let reader = png::Decoder::new(std::io::Cursor::new(png))
        .read_info()
        .expect("the occlusion texture is not a PNG");
    assert_eq!((reader.info().width, reader.info().height), (64, 64));
}
