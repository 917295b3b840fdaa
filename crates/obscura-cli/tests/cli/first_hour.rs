//! What a new user met in their first hour, one test per defect: a blank texture
//! reported as success, outputs checked only after the work, messages that did not name the
//! file, a method-blind summary and report, and render's defaults.

use obscura::testing::{files_in, path_str as s, run, shared_mesh_path, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Exit code 2, one message naming `file` and containing `needle`.
fn refused(o: &Output, file: &str, needle: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(file), "the message does not name {file}: {e}");
    assert!(
        e.contains(needle),
        "the message does not say {needle:?}: {e}"
    );
}

/// Two triangles with texture coordinates.
const QUAD_WITH_UVS: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

#[test]
fn a_texture_bake_that_would_write_no_texel_is_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // Every corner at the same UV: the layout has no area, so no texel can be baked (however
    // UVs outside [0, 1] are treated).
    let text = format!("{QUAD_WITH_UVS}vt 0.5 0.5\nf 1/1 2/1 3/1 4/1\n");
    let input = write(dir.path(), "flat-uvs.obj", text.as_bytes());
    let out = dir.path().join("out.glb");
    let o = obscura(&["bake", s(&input), "-o", s(&out), "--texture", "64"]);
    refused(&o, "flat-uvs.obj", "no texel");
    assert!(stderr(&o).contains("zero area"), "{}", stderr(&o));
    assert_eq!(
        files_in(dir.path()),
        vec!["flat-uvs.obj"],
        "something was written"
    );
}

#[test]
fn every_output_folder_is_checked_before_the_mesh_is_loaded() {
    let dir = tempfile::tempdir().unwrap();
    // A broken input: had it been loaded first, its error would be the one reported.
    let broken = write(dir.path(), "broken.obj", b"v 0 0 0\nf 1 2 9\n");
    let missing = dir.path().join("nodir/x.ply");
    let o = obscura(&[
        "bake",
        s(&broken),
        "-o",
        s(&missing),
        "--preset",
        "accurate",
    ]);
    refused(&o, "nodir", "does not exist");
    assert!(!stderr(&o).contains("line 2"), "the input was read first");
    let raw = dir.path().join("nodir/x.f32");
    let o = obscura(&["bake", s(&broken), "--raw", s(&raw)]);
    refused(&o, "nodir", "does not exist");
    let report = dir.path().join("nodir/r.json");
    let o = obscura(&["bake", s(&broken), "--report", s(&report)]);
    refused(&o, "nodir", "does not exist");
    // A folder given as the output, with or without the trailing separator.
    let slash = format!("{}/", dir.path().display());
    for out in [s(dir.path()), slash.as_str()] {
        let o = obscura(&["bake", s(&broken), "-o", out]);
        refused(&o, out.trim_end_matches('/'), "is a folder");
        assert!(!stderr(&o).contains("extension"), "{}", stderr(&o));
    }
    // The same path twice, and the input as an output.
    let a = dir.path().join("a.ply");
    let o = obscura(&["bake", s(&broken), "-o", s(&a), "--raw", s(&a)]);
    refused(&o, "a.ply", "given for two outputs");
    let o = obscura(&["bake", s(&broken), "-o", s(&broken)]);
    refused(&o, "broken.obj", "overwrite the input");
    assert_eq!(files_in(dir.path()), vec!["broken.obj"]);
}

#[test]
fn compare_names_a_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let there = write(dir.path(), "there.f32", &1f32.to_le_bytes());
    let missing = dir.path().join("nothere.f32");
    let o = obscura(&["compare", s(&missing), s(&there)]);
    refused(&o, "nothere.f32", "cannot read");
    let o = obscura(&["compare", s(&there), s(&missing)]);
    refused(&o, "nothere.f32", "cannot read");
}

#[test]
fn a_folder_as_input_is_called_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("meshes.obj");
    std::fs::create_dir(&folder).unwrap();
    let out = dir.path().join("o.png");
    for args in [
        vec!["bake", s(&folder), "--raw", s(&dir.path().join("x.f32"))],
        vec!["render", s(&folder), "-o", s(&out)],
    ] {
        let o = obscura(&args);
        refused(&o, "meshes.obj", "is a folder");
    }
    let plain = dir.path().join("plain");
    std::fs::create_dir(&plain).unwrap();
    let o = obscura(&["bake", s(&plain), "--raw", s(&dir.path().join("x.f32"))]);
    refused(&o, "plain", "is a folder");
    assert!(!stderr(&o).contains("extension"), "{}", stderr(&o));
}

#[test]
fn render_refuses_an_output_it_would_not_write_as_named() {
    let dir = tempfile::tempdir().unwrap();
    let teapot = shared_mesh_path("teapot");
    for name in ["x.jpg", "x.JPEG", "x"] {
        let out = dir.path().join(name);
        let o = obscura(&["render", s(&teapot), "--shading", "diffuse", "-o", s(&out)]);
        refused(&o, name, "PNG");
    }
    let o = obscura(&[
        "render",
        s(&teapot),
        "--shading",
        "diffuse",
        "-o",
        s(&dir.path().join("nodir/x.png")),
    ]);
    refused(&o, "nodir", "does not exist");
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn render_names_the_ao_file_whose_count_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let ao = write(dir.path(), "short.f32", &[0u8; 4 * 7]);
    let out = dir.path().join("t.png");
    let o = obscura(&[
        "render",
        s(&shared_mesh_path("teapot")),
        "--ao",
        s(&ao),
        "-o",
        s(&out),
    ]);
    refused(&o, "short.f32", "7 AO values");
    assert!(stderr(&o).contains("3644 vertices"), "{}", stderr(&o));
}

#[test]
fn back_to_back_triangles_are_said_to_cancel_not_to_be_degenerate() {
    let dir = tempfile::tempdir().unwrap();
    let input = write(
        dir.path(),
        "back-to-back.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n",
    );
    let o = obscura(&["bake", s(&input), "--raw", s(&dir.path().join("a.f32"))]);
    refused(&o, "back-to-back.obj", "normals cancel");
    assert!(!stderr(&o).contains("degenerate"), "{}", stderr(&o));
    // A truly degenerate mesh still says so.
    let flat = write(
        dir.path(),
        "collinear.obj",
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
    );
    let o = obscura(&["bake", s(&flat), "--raw", s(&dir.path().join("a.f32"))]);
    refused(&o, "collinear.obj", "degenerate");
}

/// Bakes the teapot with `extra`, a report and a raw file; returns (stderr, report JSON text).
fn bake_with_report(dir: &Path, extra: &[&str]) -> (String, String) {
    let (raw, rep) = (dir.join("t.f32"), dir.join("t.json"));
    let teapot = shared_mesh_path("teapot");
    let mut args = vec!["bake", s(&teapot), "--raw", s(&raw), "--report", s(&rep)];
    args.extend_from_slice(extra);
    let o = obscura(&args);
    assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
    (stderr(&o), std::fs::read_to_string(&rep).unwrap())
}

#[test]
fn the_summary_and_report_say_what_each_method_did_and_what_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let (raw, rep) = (dir.path().join("t.f32"), dir.path().join("t.json"));
    let written = format!("wrote {}, {}", raw.display(), rep.display());
    // Rays: rays traced, no pairs.
    let (said, text) = bake_with_report(dir.path(), &["--method", "rays", "--rays", "8"]);
    let summary = said.lines().find(|l| l.contains("mean AO")).unwrap();
    assert!(summary.contains("rays traced"), "{summary}");
    assert!(!summary.contains("pairs"), "{summary}");
    assert!(said.trim_end().ends_with(&written), "{said}");
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    let unused: Vec<&str> = r["unused_keys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_str().unwrap())
        .collect();
    for key in [
        "leaf_size",
        "hemisphere_test",
        "emitter_side",
        "pairs_evaluated",
    ] {
        assert!(
            unused.contains(&key),
            "{key} not listed as unused: {unused:?}"
        );
        // The contract keeps the key, with its type.
        assert!(r.get(key).is_some(), "{key} dropped");
    }
    assert!(r["leaf_size"].is_u64() && r["hemisphere_test"].is_boolean());
    assert_eq!(r["written"], serde_json::json!([s(&raw), s(&rep)]));
    assert!(r["ray_counts"]["rays_traced"].as_u64().unwrap() > 0);
    // Point-based: the splat as typed, nodes and what was drawn.
    let (said, text) = bake_with_report(dir.path(), &["--method", "point-based", "--splat", "0.1"]);
    assert!(text.contains("\"splat\": 0.1,"), "{text}");
    assert!(said.contains("disks and"), "{said}");
    let (_, text) = bake_with_report(dir.path(), &["--method", "point-based", "--splat", "0.15"]);
    assert!(text.contains("\"splat\": 0.15,"), "{text}");
    // The octree: pairs and nodes, every key used.
    let (said, text) = bake_with_report(dir.path(), &["--method", "octree"]);
    assert!(
        said.contains(" pairs, ") && said.contains("nodes visited"),
        "{said}"
    );
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(r["unused_keys"], serde_json::json!([]));
    assert!(r["seconds"]["write"].as_f64().unwrap() > 0.0);
    // Only a report: nothing was written before it, so no write time.
    let rep = dir.path().join("only.json");
    let o = obscura(&["bake", s(&shared_mesh_path("teapot")), "--report", s(&rep)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert_eq!(r["seconds"]["write"].as_f64(), Some(0.0));
    assert_eq!(r["written"], serde_json::json!([s(&rep)]));
}

/// The picture's mean gray level.
fn mean_gray(png: &Path) -> f64 {
    let image = obscura::texture::Texture::read_png(png).unwrap();
    image.values().iter().map(|&v| v as f64).sum::<f64>() / image.values().len() as f64
}

#[test]
fn render_picks_the_up_axis_takes_named_views_and_a_contrast_curve() {
    let dir = tempfile::tempdir().unwrap();
    let nefertiti = shared_mesh_path("nefertiti");
    let out = dir.path().join("n.png");
    let render = |extra: &[&str]| {
        let mut args = vec!["render", s(&nefertiti), "--shading", "diffuse"];
        args.extend_from_slice(&["--width", "64", "--height", "48", "-o", s(&out)]);
        args.extend_from_slice(extra);
        let o = obscura(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        (stderr(&o), std::fs::read(&out).unwrap())
    };
    let (said, auto) = render(&[]);
    assert!(said.contains("drawn z-up"), "{said}");
    let (said, z) = render(&["--up", "z"]);
    assert!(
        !said.contains("drawn"),
        "an explicit --up was announced: {said}"
    );
    assert_eq!(
        auto, z,
        "nefertiti (a bust standing on z) was not drawn z-up"
    );
    let (_, y) = render(&["--up", "y"]);
    assert_ne!(auto, y);
    let (_, front) = render(&["--view", "front"]);
    let (_, same) = render(&["--azimuth", "0", "--elevation", "0"]);
    assert_eq!(front, same, "--view front is azimuth 0, elevation 0");
    assert_ne!(front, auto);
    let o = obscura(&["render", s(&nefertiti), "--elevation", "100", "-o", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // --gamma darkens the AO in the picture only.
    let teapot = shared_mesh_path("teapot");
    let (baked, raw) = (dir.path().join("t.ply"), dir.path().join("t.f32"));
    let o = obscura(&[
        "bake",
        s(&teapot),
        "-o",
        s(&baked),
        "--raw",
        s(&raw),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = std::fs::read(&raw).unwrap();
    let (plain, dark) = (dir.path().join("plain.png"), dir.path().join("dark.png"));
    for (png, gamma) in [(&plain, "1"), (&dark, "3")] {
        let o = obscura(&["render", s(&baked), "--gamma", gamma, "-o", s(png)]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(
        mean_gray(&dark) < mean_gray(&plain) - 0.01,
        "gamma 3 did not darken: {} vs {}",
        mean_gray(&dark),
        mean_gray(&plain)
    );
    assert_eq!(std::fs::read(&raw).unwrap(), before);
    let o = obscura(&["render", s(&baked), "--gamma", "0", "-o", s(&dark)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
