//! `--bent-normals` and `--thickness`: raw sizes, NaN where the AO is NaN, the attributes in
//! `-o`, the report, and bad paths.

use obscura::testing::{path_str as s, run, shared_mesh_path, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

/// A folded quad (two triangles at a right angle) and a vertex no face uses (index 4).
fn folded_with_unused(dir: &Path) -> PathBuf {
    let p = dir.join("fold.obj");
    std::fs::write(
        &p,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 0 1\nv 5 5 5\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    p
}

fn floats(path: &Path) -> Vec<f32> {
    obscura::output::read_raw(path).unwrap()
}

#[test]
fn bent_normals_and_thickness_are_raw_floats_per_input_vertex_with_nan_where_the_ao_is() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = folded_with_unused(dir.path());
    for method in ["rays", "point-based", "octree"] {
        let (ao, bent, thick) = (
            dir.path().join("ao.f32"),
            dir.path().join("bent.f32"),
            dir.path().join("thick.f32"),
        );
        let o = obscura(&[
            "bake",
            s(&mesh),
            "--method",
            method,
            "--range",
            "inf",
            "--raw",
            s(&ao),
            "--bent-normals",
            s(&bent),
            "--thickness",
            s(&thick),
            "--quiet",
        ]);
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        let (ao, bent, thick) = (floats(&ao), floats(&bent), floats(&thick));
        assert_eq!(ao.len(), 5, "{method}");
        assert_eq!(bent.len(), 3 * 5, "{method}");
        assert_eq!(thick.len(), 5, "{method}");
        for k in 0..5 {
            let b = &bent[3 * k..3 * k + 3];
            assert_eq!(ao[k].is_nan(), b.iter().all(|c| c.is_nan()), "{method} {k}");
            assert_eq!(ao[k].is_nan(), thick[k].is_nan(), "{method} {k}");
            if !ao[k].is_nan() {
                let len = b.iter().map(|c| c * c).sum::<f32>().sqrt();
                assert!((len - 1.0).abs() < 1e-5, "{method} {k}: {b:?}");
                assert!((0.0..=1.0).contains(&thick[k]));
            }
        }
        assert!(ao[4].is_nan());
    }
}

#[test]
fn bent_normals_go_into_ply_and_glb_outputs_and_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let teapot = shared_mesh_path("teapot");
    let (ply, glb, bent, thick, rep) = (
        dir.path().join("t.ply"),
        dir.path().join("t.glb"),
        dir.path().join("b.f32"),
        dir.path().join("th.f32"),
        dir.path().join("r.json"),
    );
    let o = obscura(&[
        "bake",
        s(&teapot),
        "-o",
        s(&ply),
        "--bent-normals",
        s(&bent),
        "--thickness",
        s(&thick),
        "--report",
        s(&rep),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bent_values = floats(&bent);
    assert_eq!(bent_values.len(), 3 * 3644);
    let bytes = std::fs::read(&ply).unwrap();
    let header = String::from_utf8_lossy(&bytes[..600]).into_owned();
    assert!(
        header.contains(
            "property float ao\nproperty float bnx\nproperty float bny\nproperty float bnz\n"
        ),
        "{header}"
    );
    // The AO still reads back from the PLY, and the PLY's last vertex record ends with that
    // vertex's bent normal.
    assert_eq!(obscura::output::read_values(&ply).unwrap().len(), 3644);
    let body = header.find("end_header\n").unwrap() + "end_header\n".len();
    let record = 12 + 3 + 4 + 12;
    let last = &bytes[body + 3643 * record + 19..body + 3644 * record];
    let got: Vec<f32> = last
        .chunks(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(got, bent_values[3 * 3643..]);
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert_eq!(report["bent_normals"]["method"], "rays", "{report}");
    assert_eq!(report["bent_normals"]["samples_per_vertex"], report["rays"]);
    assert_eq!(report["bent_normals"]["rays_traced"], report["rays_traced"]);
    assert_eq!(report["thickness"]["method"], "rays");
    assert!(report["thickness"]["rays_traced"].as_u64().unwrap() > 0);
    assert_eq!(report["thickness"]["rays"], report["rays"]);

    let o = obscura(&[
        "bake",
        s(&teapot),
        "-o",
        s(&glb),
        "--bent-normals",
        s(&bent),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let glb_bytes = std::fs::read(&glb).unwrap();
    obscura::output::gltf::validate(&glb_bytes).unwrap();
    let json_len = u32::from_le_bytes(glb_bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&glb_bytes[20..20 + json_len]).unwrap();
    let a = doc["meshes"][0]["primitives"][0]["attributes"]["_BENT_NORMAL"]
        .as_u64()
        .expect("a _BENT_NORMAL attribute");
    let accessor = &doc["accessors"][a as usize];
    assert_eq!(accessor["type"], "VEC3");
    assert_eq!(accessor["componentType"], 5126);
    assert!(accessor["count"].as_u64().unwrap() >= 3644);
}

#[test]
fn the_ao_is_the_same_with_and_without_bent_normals() {
    let dir = tempfile::tempdir().unwrap();
    let teapot = shared_mesh_path("teapot");
    let (a, b, bent) = (
        dir.path().join("a.f32"),
        dir.path().join("b.f32"),
        dir.path().join("bent.f32"),
    );
    for method in ["rays", "octree"] {
        let plain = obscura(&[
            "bake",
            s(&teapot),
            "--method",
            method,
            "--raw",
            s(&a),
            "--quiet",
        ]);
        let with = obscura(&[
            "bake",
            s(&teapot),
            "--method",
            method,
            "--raw",
            s(&b),
            "--bent-normals",
            s(&bent),
            "--quiet",
        ]);
        assert!(plain.status.success() && with.status.success());
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{method}"
        );
    }
}

#[test]
fn bad_bent_normal_and_thickness_paths_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = folded_with_unused(dir.path());
    let raw = dir.path().join("ao.f32");
    for flag in ["--bent-normals", "--thickness"] {
        let missing = dir.path().join("no/such/dir/x.f32");
        let o = obscura(&["bake", s(&mesh), "--raw", s(&raw), flag, s(&missing)]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(stderr(&o).contains("x.f32"), "{flag}: {}", stderr(&o));
        assert!(!raw.exists(), "{flag}: half-written output");
        // The same path as another output.
        let o = obscura(&["bake", s(&mesh), "--raw", s(&raw), flag, s(&raw)]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(!raw.exists());
    }
}

#[test]
fn bent_normal_and_thickness_textures_are_pngs_over_the_uv_layout() {
    let dir = tempfile::tempdir().unwrap();
    let spot = shared_mesh_path("spot");
    let (ao, bent, thick) = (
        dir.path().join("ao.png"),
        dir.path().join("bent.png"),
        dir.path().join("thick.png"),
    );
    for space in ["tangent", "object"] {
        let o = obscura(&[
            "bake",
            s(&spot),
            "--rays",
            "16",
            "--texture",
            "64",
            "--texture-out",
            s(&ao),
            "--bent-normals-texture",
            s(&bent),
            "--bent-normals-space",
            space,
            "--thickness-texture",
            s(&thick),
            "--quiet",
        ]);
        assert!(o.status.success(), "{space}: {}", stderr(&o));
        let decode = |p: &Path| {
            let d = png::Decoder::new(std::io::Cursor::new(std::fs::read(p).unwrap()));
            let mut r = d.read_info().unwrap();
            let mut buf = vec![0; r.output_buffer_size()];
            let info = r.next_frame(&mut buf).unwrap();
            (info.width, info.height, info.color_type, buf)
        };
        let (w, h, color, rgb) = decode(&bent);
        assert_eq!((w, h, color), (64, 64, png::ColorType::Rgb), "{space}");
        let (w, h, color, _) = decode(&thick);
        assert_eq!(
            (w, h, color),
            (64, 64, png::ColorType::Grayscale),
            "{space}"
        );
        // Every texel decodes to a unit vector (8-bit rounding: within 2%), and in tangent
        // space the normal component dominates (bent normals lean less than 90°).
        let mut blue = 0u64;
        for px in rgb.chunks(3) {
            let v: Vec<f32> = px.iter().map(|&c| c as f32 / 255.0 * 2.0 - 1.0).collect();
            let len = v.iter().map(|c| c * c).sum::<f32>().sqrt();
            assert!((len - 1.0).abs() < 0.03, "{space}: {px:?}");
            blue += px[2] as u64;
        }
        if space == "tangent" {
            assert!(blue / (64 * 64) > 220, "{space}: mean blue {}", blue / 4096);
        }
    }
    // Without --texture the texture flags are refused (usage, exit 2).
    let o = obscura(&["bake", s(&spot), "--bent-normals-texture", s(&bent)]);
    assert_eq!(o.status.code(), Some(2));
    let o = obscura(&[
        "bake",
        s(&spot),
        "--texture",
        "64",
        "--texture-out",
        s(&ao),
        "--thickness-texture",
        s(&dir.path().join("t.jpg")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("t.jpg"), "{}", stderr(&o));
}
