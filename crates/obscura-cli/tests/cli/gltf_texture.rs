//! `obscura bake -o *.glb|*.gltf`, `--texture`, and `obscura render --texture`, through the
//! real binary.

use obscura::output::gltf;
use obscura::testing::{files_in, path_str as s, run, shared_mesh_path as shared, stderr};
use std::path::Path;
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

#[test]
fn per_vertex_glb_and_gltf_are_valid_and_carry_the_raw_values() {
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("t.f32");
    for name in ["t.glb", "t.gltf"] {
        let out = dir.path().join(name);
        let o = obscura(&[
            "bake",
            s(&shared("teapot")),
            "-o",
            s(&out),
            "--raw",
            s(&raw),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(&out).unwrap();
        gltf::validate(&bytes).unwrap_or_else(|e| panic!("{name}: {e:#?}"));
        let values = obscura::output::read_raw(&raw).unwrap();
        // The teapot has no UVs: exactly its vertices, in order.
        assert_eq!(obscura::output::read_values(&out).unwrap(), values);
    }
    assert_eq!(files_in(dir.path()), ["t.f32", "t.glb", "t.gltf"]);
}

#[test]
fn texture_bake_writes_a_png_beside_the_glb_and_embeds_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spot.glb");
    let report = dir.path().join("r.json");
    let o = obscura(&[
        "bake",
        s(&shared("spot")),
        "-o",
        s(&out),
        "--texture",
        "64",
        "--dilate",
        "4",
        "--report",
        s(&report),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_in(dir.path()), ["r.json", "spot.glb", "spot_ao.png"]);
    let bytes = std::fs::read(&out).unwrap();
    gltf::validate(&bytes).unwrap_or_else(|e| panic!("{e:#?}"));
    let png = std::fs::read(dir.path().join("spot_ao.png")).unwrap();
    // The PNG is 64 × 64 8-bit gray, and the GLB holds the same bytes.
    let decoder = png::Decoder::new(&png[..]);
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (64, 64));
    assert_eq!(info.color_type, png::ColorType::Grayscale);
    assert!(bytes.windows(png.len()).any(|w| w == png.as_slice()));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["texture"]["width"], 64);
    assert_eq!(r["texture"]["dilate"], 4);
    assert!(r["texture"]["counts"]["texels_inside"].as_u64().unwrap() > 1000);
}

#[test]
fn texture_out_names_the_png_and_works_with_any_mesh_output() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("ao.png");
    let o = obscura(&[
        "bake",
        s(&shared("spot")),
        "--texture",
        "32",
        "--texture-out",
        s(&png),
        "-o",
        s(&dir.path().join("spot.ply")),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_in(dir.path()), ["ao.png", "spot.ply"]);
}

#[test]
fn texture_without_uvs_is_a_clear_usage_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let o = obscura(&[
        "bake",
        s(&shared("teapot")),
        "-o",
        s(&dir.path().join("t.glb")),
        "--texture",
        "64",
        // Without it a mesh without UVs gets a new atlas (tests/cli/atlas_transfer.rs).
        "--atlas",
        "keep",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--texture needs texture coordinates (OBJ vt / glTF TEXCOORD_0)"),
        "{}",
        stderr(&o)
    );
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn texture_flag_misuse_is_exit_2_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let spot = shared("spot");
    let ply = dir.path().join("x.ply");
    let jpg = dir.path().join("x.jpg");
    let png = dir.path().join("x.png");
    for args in [
        // Nowhere to write the PNG.
        vec!["bake", s(&spot), "--texture", "64"],
        // Flags that need --texture.
        vec!["bake", s(&spot), "-o", s(&ply), "--dilate", "3"],
        vec!["bake", s(&spot), "-o", s(&ply), "--texture-out", s(&jpg)],
        // Not a PNG name, a size out of range.
        vec![
            "bake",
            s(&spot),
            "--texture",
            "64",
            "--texture-out",
            s(&jpg),
        ],
        vec!["bake", s(&spot), "-o", s(&ply), "--texture", "4"],
        // The PNG on top of another output.
        vec![
            "bake",
            s(&spot),
            "--texture",
            "64",
            "--texture-out",
            s(&png),
            "--raw",
            s(&png),
        ],
    ] {
        let o = obscura(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn render_shades_with_the_texture_or_the_glb_values() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("spot.glb");
    let o = obscura(&[
        "bake",
        s(&shared("spot")),
        "-o",
        s(&glb),
        "--texture",
        "64",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let textured = dir.path().join("textured.png");
    let per_vertex = dir.path().join("vertex.png");
    let png = dir.path().join("spot_ao.png");
    let args: [&[&str]; 2] = [
        &[
            "render",
            s(&glb),
            "--texture",
            s(&png),
            "-o",
            s(&textured),
            "--width",
            "64",
            "--height",
            "48",
        ],
        &[
            "render",
            s(&glb),
            "-o",
            s(&per_vertex),
            "--width",
            "64",
            "--height",
            "48",
        ],
    ];
    for a in args {
        let o = obscura(a);
        assert!(o.status.success(), "{a:?}: {}", stderr(&o));
    }
    for p in [&textured, &per_vertex] {
        let bytes = std::fs::read(p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
    // A texture on a mesh without UVs is refused.
    let o = obscura(&[
        "render",
        s(&shared("teapot")),
        "--texture",
        s(&png),
        "-o",
        s(&dir.path().join("no.png")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `--texel-step`: the default map interpolates texels and says so in the report and the
/// summary; `--texel-step 1` traces every texel; a step that is not 1 or a power of two in
/// 2..=64 is refused with exit code 2 before anything is written.
#[test]
fn texel_step_chooses_between_coarse_to_fine_and_every_texel() {
    let dir = tempfile::tempdir().unwrap();
    let spot = shared("spot");
    let interpolated = |extra: &[&str]| {
        let (out, rep) = (dir.path().join("s.ply"), dir.path().join("s.json"));
        let mut args = vec!["bake", s(&spot), "-o", s(&out), "--texture", "256"];
        args.extend_from_slice(&["--report", s(&rep)]);
        args.extend_from_slice(extra);
        let o = obscura(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
        let n = r["texture"]["counts"]["texels_interpolated"]
            .as_u64()
            .unwrap();
        (n, stderr(&o))
    };
    let (n, err) = interpolated(&[]);
    assert!(n > 0, "{err}");
    assert!(err.contains(&format!("{n} interpolated")), "{err}");
    let (n, err) = interpolated(&["--texel-step", "1"]);
    assert_eq!(n, 0);
    assert!(!err.contains("interpolated"), "{err}");
    for bad in ["3", "0", "128", "x"] {
        let out = dir.path().join("bad.ply");
        let o = obscura(&[
            "bake",
            s(&spot),
            "-o",
            s(&out),
            "--texture",
            "64",
            "--texel-step",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--texel-step"), "{}", stderr(&o));
        assert!(!out.exists());
    }
}
