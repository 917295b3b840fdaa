//! `bake --texture` with a generated UV atlas (`--atlas`), and transfer bakes (`--from`),
//! through the real binary.

use obscura::mesh::{self, LoadOptions};
use obscura::output::{self, gltf};
use obscura::testing::{files_in, path_str as s, run, shared_mesh_path as shared, stderr};
use obscura::texture::Texture;
use std::path::Path;
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

fn load(path: &Path) -> mesh::Mesh {
    mesh::load(path, &LoadOptions::default()).unwrap()
}

/// The teapot has no UVs: `--texture` lays out an atlas, the GLB carries it and validates,
/// the PNG is not blank, and it agrees with the per-vertex AO at the vertices.
#[test]
fn a_mesh_without_uvs_bakes_to_a_valid_textured_glb_over_a_new_atlas() {
    let dir = tempfile::tempdir().unwrap();
    let (glb, raw, report) = (
        dir.path().join("t.glb"),
        dir.path().join("t.f32"),
        dir.path().join("r.json"),
    );
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "-o",
        s(&glb),
        "--raw",
        s(&raw),
        "--report",
        s(&report),
        "--texture",
        "256",
        "--dilate",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("atlas:"), "{}", stderr(&o));
    assert_eq!(
        files_in(dir.path()),
        ["r.json", "t.f32", "t.glb", "t_ao.png"]
    );
    let bytes = std::fs::read(&glb).unwrap();
    gltf::validate(&bytes).unwrap_or_else(|e| panic!("{e:#?}"));

    // --raw keeps the input's vertices; the GLB has them first, then copies at seams.
    let n = load(&shared("teapot")).positions.len();
    let values = output::read_raw(&raw).unwrap();
    assert_eq!(values.len(), n);
    let written = output::read_values(&glb).unwrap();
    assert!(written.len() > n, "seams copy vertices");
    let open = |v: f32| if v.is_nan() { 1.0 } else { v };
    assert!(written[..n]
        .iter()
        .zip(&values)
        .all(|(&a, &b)| a == open(b)));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["vertices"], n);
    assert_eq!(
        r["atlas"]["uv_vertices"].as_u64().unwrap() as usize,
        written.len()
    );

    // The texture at each vertex's UV (bilinear) against that vertex's AO: both are the
    // default bake at the same point, up to ray noise and the filter's reach.
    let png = std::fs::read(dir.path().join("t_ao.png")).unwrap();
    let texture = Texture::decode_png(&png).unwrap();
    let (lo, hi) = texture
        .values()
        .iter()
        .fold((1.0f32, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(lo < 0.5 && hi > 0.95, "blank texture? {lo}..{hi}");
    let baked = load(&glb);
    let uvs = baked.corner_uvs.as_ref().expect("TEXCOORD_0");
    let (mut err, mut control, mut count) = (0.0f64, 0.0f64, 0usize);
    // The GLB's vertex v (a copy at a seam included) carries its vertex's AO: written[v].
    for (&v, uv) in baked.polygons.iter().zip(uvs) {
        let at = texture.sample_bilinear(*uv) as f64;
        let own = written[v as usize];
        let other = written[(v as usize * 7919 + 13) % written.len()];
        err += (at - own as f64).abs();
        control += (at - other as f64).abs();
        count += 1;
    }
    let (err, control) = (err / count as f64, control / count as f64);
    assert!(err < 0.04, "mean |texture − vertex AO| = {err}");
    assert!(
        err * 3.0 < control,
        "{err} vs unrelated vertices' {control}"
    );
}

#[test]
fn atlas_keep_refuses_a_mesh_without_uvs_and_new_replaces_existing_ones() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.glb");
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "-o",
        s(&out),
        "--texture",
        "64",
        "--atlas",
        "keep",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("teapot.obj") && e.contains("--atlas"), "{e}");
    assert!(files_in(dir.path()).is_empty());

    // spot has UVs: auto keeps them (no atlas in the report), new makes one.
    let report = dir.path().join("r.json");
    for (mode, atlas) in [("auto", false), ("new", true)] {
        let o = obscura(&[
            "bake",
            s(&shared("spot")),
            "--texture-out",
            s(&dir.path().join("a.png")),
            "--texture",
            "64",
            "--atlas",
            mode,
            "--report",
            s(&report),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        assert_eq!(r.get("atlas").is_some(), atlas, "{mode}");
    }
}

/// OBJ keeps the input's vertices and adds `vt`; PLY splits them at seams, the input's first.
#[test]
fn an_atlas_is_written_to_obj_as_vt_and_to_ply_as_u_v() {
    let dir = tempfile::tempdir().unwrap();
    let n = load(&shared("teapot")).positions.len();
    for name in ["t.obj", "t.ply"] {
        let out = dir.path().join(name);
        let raw = dir.path().join("t.f32");
        let o = obscura(&[
            "bake",
            s(&shared("teapot")),
            "-o",
            s(&out),
            "--raw",
            s(&raw),
            "--texture",
            "64",
            "--dilate",
            "1",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let values = output::read_raw(&raw).unwrap();
        let written = output::read_values(&out).unwrap();
        let text = std::fs::read(&out).unwrap();
        if name.ends_with("obj") {
            let back = load(&out);
            assert_eq!(back.positions.len(), n);
            assert!(back.corner_uvs.is_some());
            assert!(String::from_utf8_lossy(&text).contains("\nvt "));
        } else {
            assert!(written.len() > n);
            let header = String::from_utf8_lossy(&text[..600]).into_owned();
            assert!(
                header.contains("property float u\nproperty float v\n"),
                "{header}"
            );
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&written[..n]), bits(&values));
        }
    }
}

/// LOW = the teapot decimated by the library (written here, not committed): its per-vertex
/// transfer from the teapot is the teapot's own bake at the kept vertices, bit for bit, and a
/// texture transfer writes a valid GLB over a new atlas.
#[test]
fn a_decimated_mesh_gets_its_high_polys_ao_by_transfer() {
    let dir = tempfile::tempdir().unwrap();
    let high = load(&shared("teapot"));
    let low = obscura::mesh::simplify::decimate(&high, 0.2);
    let low_path = dir.path().join("low.obj");
    output::write_mesh_file(&low_path, &low, &vec![1.0; low.positions.len()]).unwrap();
    let (high_raw, low_raw, report) = (
        dir.path().join("high.f32"),
        dir.path().join("low.f32"),
        dir.path().join("r.json"),
    );
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "--raw",
        s(&high_raw),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = obscura(&[
        "bake",
        s(&low_path),
        "--from",
        s(&shared("teapot")),
        "--raw",
        s(&low_raw),
        "--report",
        s(&report),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("transfer from"), "{}", stderr(&o));
    let direct = output::read_raw(&high_raw).unwrap();
    let got = output::read_raw(&low_raw).unwrap();
    assert_eq!(got.len(), low.positions.len());
    // Each LOW vertex is evaluated as the HIGH vertex it sits on (the ray tracer's sum may
    // differ in the last bit with the batch it is traced in; see tests/library/transfer.rs).
    for (k, p) in low.positions.iter().enumerate() {
        assert!(
            (0..high.positions.len())
                .any(|j| high.positions[j] == *p && (direct[j] - got[k]).abs() <= 1e-6),
            "vertex {k}"
        );
    }
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["transfer"]["cage_spec"], "auto");
    assert_eq!(
        r["transfer"]["vertices"]["on_high_vertices"]
            .as_u64()
            .unwrap() as usize,
        low.positions.len()
    );

    let glb = dir.path().join("low.glb");
    let o = obscura(&[
        "bake",
        s(&low_path),
        "--from",
        s(&shared("teapot")),
        "--cage",
        "0.05",
        "-o",
        s(&glb),
        "--texture",
        "128",
        "--report",
        s(&report),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    gltf::validate(&std::fs::read(&glb).unwrap()).unwrap_or_else(|e| panic!("{e:#?}"));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let texels = &r["transfer"]["texels"];
    assert!(texels["hits"].as_u64().unwrap() > 1000, "{texels}");
    assert_eq!(r["transfer"]["cage"], 0.05);
}

#[test]
fn transfer_flags_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("t.f32");
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "--cage",
        "0.1",
        "--raw",
        s(&raw),
    ]);
    assert_eq!(o.status.code(), Some(2), "--cage needs --from");
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "--from",
        s(&shared("cow")),
        "--cage=-1",
        "--raw",
        s(&raw),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--cage"), "{}", stderr(&o));
    let missing = dir.path().join("missing.obj");
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "--from",
        s(&missing),
        "--raw",
        s(&raw),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing.obj"), "{}", stderr(&o));
    assert!(files_in(dir.path()).is_empty());
}
