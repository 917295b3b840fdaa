//! `obscura bake A B … --out-dir DIR`: every input baked as a single bake would, a manifest
//! that makes re-runs skip what is up to date, one bad file reported while the others go on.

use obscura::testing::{path_str as s, run, shared_mesh_path, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

/// A folder with cow.obj, suzanne.obj and a broken.obj.
fn inputs(dir: &Path) -> PathBuf {
    let d = dir.join("in");
    std::fs::create_dir_all(&d).unwrap();
    for name in ["cow", "suzanne"] {
        std::fs::copy(shared_mesh_path(name), d.join(format!("{name}.obj"))).unwrap();
    }
    std::fs::write(d.join("broken.obj"), "v 0 0 0\nf 1 2 three\n").unwrap();
    d
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap()
}

fn status(m: &serde_json::Value, input: &Path) -> String {
    m["inputs"][s(input)]["status"]
        .as_str()
        .unwrap_or("absent")
        .to_string()
}

#[test]
fn a_batch_bakes_each_input_like_a_single_bake_and_reports_the_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let input = inputs(dir.path());
    let out = dir.path().join("out");
    let o = obscura(&[
        "bake",
        s(&input),
        "--out-dir",
        s(&out),
        "--format",
        "f32",
        "-q",
    ]);
    // One bad input: the others are baked, the exit code says bad input.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("broken.obj"), "{}", stderr(&o));
    let m = manifest(&out);
    assert_eq!(status(&m, &input.join("cow.obj")), "ok");
    assert_eq!(status(&m, &input.join("suzanne.obj")), "ok");
    assert_eq!(status(&m, &input.join("broken.obj")), "failed");
    assert!(m["inputs"][s(&input.join("broken.obj"))]["error"]
        .as_str()
        .unwrap()
        .contains("broken.obj"));
    assert_eq!(
        m["inputs"][s(&input.join("cow.obj"))]["sha256"]
            .as_str()
            .unwrap(),
        obscura::tiles::hash_file(&input.join("cow.obj")).unwrap()
    );
    // Each output is what a single bake writes.
    for name in ["cow", "suzanne"] {
        let single = dir.path().join(format!("{name}.f32"));
        let o = obscura(&[
            "bake",
            s(&input.join(format!("{name}.obj"))),
            "--raw",
            s(&single),
            "-q",
        ]);
        assert!(o.status.success());
        assert_eq!(
            std::fs::read(&single).unwrap(),
            std::fs::read(out.join(format!("{name}.f32"))).unwrap(),
            "{name}"
        );
        assert!(out.join(format!("{name}.report.json")).exists());
    }
}

#[test]
fn a_batch_resumes_skipping_inputs_whose_hash_and_options_match() {
    let dir = tempfile::tempdir().unwrap();
    let input = inputs(dir.path());
    std::fs::remove_file(input.join("broken.obj")).unwrap();
    let out = dir.path().join("out");
    let bake = |extra: &[&str]| {
        let mut args = vec!["bake", s(&input), "--out-dir", s(&out)];
        args.extend_from_slice(extra);
        let o = obscura(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let up_to_date = |log: &str, name: &str| {
        log.lines()
            .any(|l| l.contains(&format!("{name}.obj")) && l.contains("up to date"))
    };
    let first = bake(&[]);
    assert!(!up_to_date(&first, "cow") && !up_to_date(&first, "suzanne"));
    let cow_ply = out.join("cow.ply");
    let written = std::fs::metadata(&cow_ply).unwrap().modified().unwrap();
    // Nothing changed: both skipped, the outputs untouched.
    let again = bake(&[]);
    assert!(
        up_to_date(&again, "cow") && up_to_date(&again, "suzanne"),
        "{again}"
    );
    assert_eq!(
        std::fs::metadata(&cow_ply).unwrap().modified().unwrap(),
        written
    );
    // A changed input is baked again, the other is not.
    let mut text = std::fs::read(input.join("suzanne.obj")).unwrap();
    text.extend_from_slice(b"\n# edited\n");
    std::fs::write(input.join("suzanne.obj"), text).unwrap();
    let edited = bake(&[]);
    assert!(
        up_to_date(&edited, "cow") && !up_to_date(&edited, "suzanne"),
        "{edited}"
    );
    // A deleted output is baked again.
    std::fs::remove_file(&cow_ply).unwrap();
    let deleted = bake(&[]);
    assert!(
        !up_to_date(&deleted, "cow") && cow_ply.exists(),
        "{deleted}"
    );
    // Other options: everything again; --force too.
    let other = bake(&["--range", "inf"]);
    assert!(
        !up_to_date(&other, "cow") && !up_to_date(&other, "suzanne"),
        "{other}"
    );
    let forced = bake(&["--range", "inf", "--force"]);
    assert!(
        !up_to_date(&forced, "cow") && !up_to_date(&forced, "suzanne"),
        "{forced}"
    );
    let m = manifest(&out);
    assert_eq!(
        m["inputs"][s(&input.join("cow.obj"))]["options"]["bake"]["range"],
        "inf"
    );
}

#[test]
fn globs_files_and_parallel_jobs_give_the_same_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let input = inputs(dir.path());
    std::fs::remove_file(input.join("broken.obj")).unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let pattern = format!("{}/*.obj", input.display());
    let o = obscura(&[
        "bake",
        &pattern,
        "--out-dir",
        s(&a),
        "--format",
        "f32",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cow = input.join("cow.obj");
    let suzanne = input.join("suzanne.obj");
    let o = obscura(&[
        "bake",
        s(&cow),
        s(&suzanne),
        "--out-dir",
        s(&b),
        "--format",
        "f32",
        "--jobs",
        "2",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["cow.f32", "suzanne.f32"] {
        assert_eq!(
            std::fs::read(a.join(name)).unwrap(),
            std::fs::read(b.join(name)).unwrap()
        );
    }
    // Two inputs that would write one output: refused before anything is baked.
    let twin = dir.path().join("twin");
    std::fs::create_dir_all(&twin).unwrap();
    std::fs::copy(&cow, twin.join("cow.obj")).unwrap();
    let c = dir.path().join("c");
    let o = obscura(&[
        "bake",
        s(&cow),
        s(&twin.join("cow.obj")),
        "--out-dir",
        s(&c),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("would both write"), "{}", stderr(&o));
    assert!(!c.join("cow.ply").exists());
    // A pattern that matches nothing, and several inputs without --out-dir.
    let o = obscura(&[
        "bake",
        &format!("{}/*.stl", input.display()),
        "--out-dir",
        s(&c),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = obscura(&["bake", s(&cow), s(&suzanne)]);
    assert_eq!(o.status.code(), Some(2));
}
