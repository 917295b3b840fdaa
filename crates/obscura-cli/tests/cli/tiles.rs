//! `obscura bake --tile K/N --part`, `obscura merge` and `obscura tile` through the binary:
//! merged outputs equal a single bake's, mismatched parts are refused, and a chunk task runs
//! under a memory limit that a whole-mesh bake cannot.

use obscura::testing::encode;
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

/// Writes `mesh` as a binary PLY (our output's layout, float positions) at `path`.
fn write_binary_ply(mesh: &obscura::mesh::Mesh, path: &Path) {
    let nan = vec![f32::NAN; mesh.positions.len()];
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    obscura::output::write_ply(&mut w, mesh, &nan).unwrap();
    std::io::Write::flush(&mut w).unwrap();
}

#[test]
fn default_flag_chunk_parts_join_default_flag_tile_parts() {
    // `tile` and `bake` resolve the same flags alike (one declaration): with none, both bake
    // rays 128 spiral at L/12 with --orientation auto, which the streamed cut decides on the
    // whole mesh, so chunk parts and `bake --tile` parts of one input join, and the merge
    // writes what one bake writes. An inside-out sphere is flipped by both.
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).display().to_string();
    let inward = dir.path().join("inward.ply");
    write_binary_ply(&obscura::testing::uv_sphere(1.0, 12, 24, true), &inward);
    let teapot_ply = dir.path().join("teapot.ply");
    write_binary_ply(&obscura::testing::shared_mesh("teapot"), &teapot_ply);
    let teapot_obj = shared_mesh_path("teapot");
    let inward_glb = dir.path().join("inward.glb");
    let (doc, bin) = encode::gltf(&encode::Scene::of(&obscura::testing::uv_sphere(
        1.0, 12, 24, true,
    )));
    std::fs::write(&inward_glb, encode::glb(&doc, &bin)).unwrap();
    let inputs = [&inward, &teapot_ply, &teapot_obj, &inward_glb];
    for (i, input) in inputs.into_iter().enumerate() {
        let input = s(input).to_string();
        let chunks = d(&format!("chunks{i}"));
        let cut = ok(obscura(&["tile", &input, "--tiles", "3", "-o", &chunks]));
        let said = stderr(&cut);
        // A binary PLY, an OBJ and a GLB all stream.
        assert!(said.contains("(streamed)"), "{said}");
        if i == 0 || i == 3 {
            assert!(said.contains("flipped"), "{said}");
        }
        let chunk = |k: u32| format!("{chunks}/tile-{k}-of-3.chunk");
        let (c0, p1, c2) = (d("c0"), d("p1"), d("c2"));
        ok(obscura(&["bake", &chunk(0), "--part", &c0, "-q"]));
        ok(obscura(&[
            "bake", &input, "--tile", "1/3", "--part", &p1, "-q",
        ]));
        ok(obscura(&["bake", &chunk(2), "--part", &c2, "-q"]));
        let (m_raw, m_ply) = (d("m.f32"), d("m.ply"));
        ok(obscura(&[
            "merge", &input, &c2, &p1, &c0, "--raw", &m_raw, "-o", &m_ply, "-q",
        ]));
        let (one_raw, one_ply) = (d("one.f32"), d("one.ply"));
        ok(obscura(&[
            "bake", &input, "--raw", &one_raw, "-o", &one_ply, "-q",
        ]));
        let read = |p: &str| std::fs::read(p).unwrap();
        assert!(read(&one_raw) == read(&m_raw), "{input}: values differ");
        assert!(read(&one_ply) == read(&m_ply), "{input}: meshes differ");
        // A GLB of a non-glTF input: one node and mesh, as bake writes it. (Of a glTF input,
        // bake keeps the input's document and merge does not.)
        if i == 3 {
            continue;
        }
        let (m_glb, one_glb) = (d("m.glb"), d("one.glb"));
        ok(obscura(&[
            "merge", &input, &c0, &p1, &c2, "-o", &m_glb, "-q",
        ]));
        ok(obscura(&["bake", &input, "-o", &one_glb, "-q"]));
        assert!(read(&one_glb) == read(&m_glb), "{input}: GLBs differ");
    }
}

#[test]
fn tile_says_why_an_input_is_loaded_rather_than_streamed() {
    let dir = tempfile::tempdir().unwrap();
    let scene = encode::Scene::of(&obscura::testing::uv_sphere(1.0, 6, 12, false));
    let (mut doc, bin) = encode::gltf(&scene);
    doc["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    let glb = dir.path().join("draco.glb");
    std::fs::write(&glb, encode::glb(&doc, &bin)).unwrap();
    let stl = dir.path().join("sphere.stl");
    std::fs::write(&stl, encode::stl_binary(&scene, "")).unwrap();
    for (input, why) in [(&glb, "compressed"), (&stl, "an STL is not streamed")] {
        let out = dir.path().join("chunks");
        let said = stderr(&ok(obscura(&[
            "tile",
            s(input),
            "--tiles",
            "2",
            "-o",
            s(&out),
        ])));
        assert!(
            said.contains(why) && said.contains("loaded into memory") && said.contains("(loaded)"),
            "{said}"
        );
    }
}

/// Cuts a generated terrain of `vertices` vertices, written to a binary PLY or (`ext` "glb")
/// a GLB as `bake -o` writes one, into 16 chunks under an address-space limit of `limit_kb`,
/// which a whole-mesh bake of it and an in-memory cut of the same terrain (`terrain:N`, which
/// does not stream) exceed, then bakes one chunk under the same limit (on one thread: each
/// thread's malloc arena reserves address space).
fn streamed_cut_under_a_memory_limit(vertices: usize, limit_kb: u64, ext: &str) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(format!("terrain.{ext}"));
    let terrain = obscura::mesh::synthetic::terrain(vertices);
    match ext {
        "ply" => write_binary_ply(&terrain, &input),
        _ => {
            let values = vec![0.5f32; terrain.positions.len()];
            obscura::output::gltf::write_file(&input, &terrain, &values, &Default::default())
                .unwrap()
        }
    }
    drop(terrain);
    let chunks = dir.path().join("chunks");
    let exe = env!("CARGO_BIN_EXE_obscura");
    let limited = |args: &str| {
        std::process::Command::new("bash")
            .arg("-c")
            .arg(format!("ulimit -v {limit_kb} && exec {exe} {args}"))
            .output()
            .unwrap()
    };
    let whole = limited(&format!(
        "bake {} --rays 1 --threads 2 --raw {}/w.f32 -q",
        input.display(),
        dir.path().display()
    ));
    assert!(
        !whole.status.success(),
        "the whole bake fit in {limit_kb} KB: raise the mesh size"
    );
    let in_memory = limited(&format!(
        "tile terrain:{vertices} --tiles 16 --rays 1 -o {}/m -q",
        dir.path().display()
    ));
    assert!(
        !in_memory.status.success(),
        "the in-memory cut fit in {limit_kb} KB: lower the limit"
    );
    let cut = limited(&format!(
        "tile {} --tiles 16 --rays 1 -o {}",
        input.display(),
        chunks.display()
    ));
    assert!(
        cut.status.success(),
        "the streamed cut under {limit_kb} KB: {}",
        stderr(&cut)
    );
    assert!(stderr(&cut).contains("(streamed)"), "{}", stderr(&cut));
    let part = dir.path().join("5.part");
    let o = limited(&format!(
        "bake {}/tile-5-of-16.chunk --part {} --threads 1 -q",
        chunks.display(),
        part.display()
    ));
    assert!(
        o.status.success(),
        "chunk 5 under {limit_kb} KB: {}",
        stderr(&o)
    );
    let p = obscura::tiles::Part::read(&part).unwrap();
    assert!(p.header.vertex_count >= vertices * 99 / 100);
    let n = p.values.iter().filter(|v| !v.is_nan()).count();
    assert!(n > vertices / 20, "{n} values");
}

#[test]
fn the_streamed_cut_of_a_binary_ply_runs_within_a_memory_limit_that_a_whole_bake_exceeds() {
    // Measured peak RSS (docs/measured-choices.md): the streamed cut about half the limit, the
    // in-memory cut and a whole bake (--rays 1) above it.
    streamed_cut_under_a_memory_limit(3_000_000, 300 * 1024, "ply");
}

#[test]
fn the_streamed_cut_of_a_glb_runs_within_a_memory_limit_that_a_whole_bake_exceeds() {
    // The same terrain as a GLB (positions, normals, _AO, 32-bit indices: 180 MB).
    streamed_cut_under_a_memory_limit(3_000_000, 300 * 1024, "glb");
}

/// `terrain:20000000` (several minutes on the 2-core test machine, ~4 GB of temporary disk):
/// `cargo test -p obscura-cli --test cli twenty_million -- --ignored`.
#[test]
#[ignore]
fn twenty_million_vertices_are_cut_within_a_memory_limit_that_a_whole_bake_exceeds() {
    streamed_cut_under_a_memory_limit(20_000_000, 1500 * 1024, "ply");
}
