//! `obscura bake --tile K/N --part`, `obscura merge` and `obscura tile` through the binary:
//! merged outputs equal a single bake's, mismatched parts are refused, and a chunk task runs
//! under a memory limit that a whole-mesh bake cannot.

use obscura::testing::{path_str as s, run, shared_mesh_path, stderr};
use std::path::Path;
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// Runs the binary with owned arguments.
fn obscura_owned(args: &[String]) -> Output {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    obscura(&a)
}

#[test]
fn merged_tile_parts_write_what_one_bake_writes() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).display().to_string();
    let teapot = s(&shared_mesh_path("teapot")).to_string();
    for flags in [
        &["--preset", "paper"][..],
        &["--preset", "balanced", "--rays", "16"][..],
    ] {
        let flags: Vec<String> = flags.iter().map(|f| f.to_string()).collect();
        let mut single = vec!["bake".into(), teapot.clone(), "--raw".into(), d("one.f32")];
        single.extend(["-o".into(), d("one.ply"), "-q".into()]);
        single.extend(flags.iter().cloned());
        ok(obscura_owned(&single));
        let mut merge = vec!["merge".to_string(), teapot.clone()];
        for k in (0..3).rev() {
            let part = d(&format!("{k}.part"));
            let mut args = vec![
                "bake".into(),
                teapot.clone(),
                "--tile".into(),
                format!("{k}/3"),
            ];
            args.extend(["--part".into(), part.clone(), "-q".into()]);
            args.extend(flags.iter().cloned());
            ok(obscura_owned(&args));
            merge.push(part);
        }
        merge.extend(["--raw".into(), d("m.f32"), "-o".into(), d("m.ply")]);
        merge.extend(["--report".into(), d("r.json")]);
        ok(obscura_owned(&merge));
        let read = |n: &str| std::fs::read(d(n)).unwrap();
        assert_eq!(read("one.f32"), read("m.f32"), "{flags:?}");
        assert_eq!(read("one.ply"), read("m.ply"), "{flags:?}");
        let report: serde_json::Value = serde_json::from_slice(&read("r.json")).unwrap();
        assert_eq!(report["vertices"], 3644);
        assert_eq!(report["elements"].as_u64().unwrap(), 3644);
    }
}

#[test]
fn parts_that_do_not_belong_together_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let cow = shared_mesh_path("cow");
    let part = |k: u32, n: u32, name: &str, extra: &[&str]| {
        let tile = format!("{k}/{n}");
        let mut args = vec!["bake", s(&cow), "--tile", &tile, "--part", name, "-q"];
        args.extend_from_slice(extra);
        ok(obscura(&args));
    };
    let (p0, p1, q1) = (d("p0"), d("p1"), d("q1"));
    part(0, 2, s(&p0), &[]);
    part(1, 2, s(&p1), &[]);
    part(1, 2, s(&q1), &["--range", "inf"]);
    let x = d("x.f32");
    let merge = |args: &[&str]| {
        let mut a = vec!["merge"];
        a.extend_from_slice(args);
        a.extend(["--raw", s(&x)]);
        obscura(&a)
    };
    let refused = |o: Output, what: &str| {
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(what),
            "{} should say {what:?}",
            stderr(&o)
        );
        assert!(!d("x.f32").exists(), "nothing is written");
    };
    refused(merge(&[s(&cow), s(&p0), s(&q1)]), "options");
    refused(merge(&[s(&cow), s(&p0)]), "missing");
    refused(
        merge(&[s(&shared_mesh_path("spot")), s(&p0), s(&p1)]),
        "another input",
    );
    std::fs::write(d("junk"), b"not a part").unwrap();
    refused(
        merge(&[s(&cow), s(&p0), s(&d("junk"))]),
        "not an obscura part file",
    );
    ok(merge(&[s(&cow), s(&p1), s(&p0)]));
    // Bad tile flags.
    let o = obscura(&["bake", s(&cow), "--tile", "2/2", "--part", s(&d("z"))]);
    assert_eq!(o.status.code(), Some(2));
    let o = obscura(&["bake", s(&cow), "--tile", "0/2"]);
    assert_eq!(o.status.code(), Some(2));
    let o = obscura(&[
        "bake",
        s(&cow),
        "--tile",
        "0/2",
        "--part",
        s(&d("z")),
        "-o",
        s(&d("o.ply")),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// The address-space limit a chunk task runs under, and that a whole-mesh bake of the same
/// mesh exceeds.
const LIMIT_KB: u64 = 600 * 1024;

#[test]
fn a_chunk_task_runs_within_a_memory_limit_that_a_whole_bake_exceeds() {
    // 3 M vertices (6 M triangles): a whole bake with rays needs ~1 GB; a chunk of 1/16 of it
    // a tenth of that.
    let dir = tempfile::tempdir().unwrap();
    let chunks = dir.path().join("chunks");
    let input = "terrain:3000000";
    let flags = ["--preset", "balanced", "--rays", "1"];
    let mut cut = vec!["tile", input, "--tiles", "16", "-o", s(&chunks), "-q"];
    cut.extend_from_slice(&flags);
    ok(obscura(&cut));
    let exe = env!("CARGO_BIN_EXE_obscura");
    let limited = |args: &str| {
        std::process::Command::new("bash")
            .arg("-c")
            .arg(format!("ulimit -v {LIMIT_KB} && exec {exe} {args}"))
            .output()
            .unwrap()
    };
    let whole = limited(&format!(
        "bake {input} {} --threads 2 --raw {}/w.f32 -q",
        flags.join(" "),
        dir.path().display()
    ));
    assert!(
        !whole.status.success(),
        "the whole bake fit in {LIMIT_KB} KB: raise the mesh size"
    );
    for k in [0, 7] {
        let part = dir.path().join(format!("{k}.part"));
        let chunk = chunks.join(format!("tile-{k}-of-16.chunk"));
        let o = limited(&format!(
            "bake {} --part {} --threads 2 -q",
            chunk.display(),
            part.display()
        ));
        assert!(
            o.status.success(),
            "chunk {k} under {LIMIT_KB} KB: {}",
            stderr(&o)
        );
        let p = obscura::tiles::Part::read(&part).unwrap();
        assert!(
            p.header.vertex_count > 2_900_000,
            "{}",
            p.header.vertex_count
        );
        assert!(p.values.iter().filter(|v| !v.is_nan()).count() > 100_000);
    }
}
