//! The command-line contract, run through the real binary.

use obscura::testing::{files_in, path_str as s, reference_dir, run, shared_mesh_path, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

fn teapot() -> PathBuf {
    shared_mesh_path("teapot")
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn bake_writes_every_output_and_a_report_with_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    let (ply, obj, raw, rep) = (
        dir.path().join("o.ply"),
        dir.path().join("o.obj"),
        dir.path().join("o.f32"),
        dir.path().join("r.json"),
    );
    let o = obscura(&[
        "bake",
        s(&teapot()),
        "-o",
        s(&ply),
        "--raw",
        s(&raw),
        "--report",
        s(&rep),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        o.stderr.is_empty(),
        "--quiet printed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let values = obscura::output::read_raw(&raw).unwrap();
    assert_eq!(values.len(), 3644);
    assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
    assert_eq!(obscura::output::read_values(&ply).unwrap(), values);
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    for key in [
        "vertices",
        "elements",
        "triangles",
        "method",
        "range",
        "scene_length",
        "leaf_size",
        "hemisphere_test",
        "threads",
        "pairs_evaluated",
        "nodes_visited",
        "nodes_culled_range",
        "nodes_culled_hemisphere",
        "seconds",
    ] {
        assert!(report.get(key).is_some(), "report lacks {key}");
    }
    for key in ["load", "build", "solve", "write", "total"] {
        assert!(
            report["seconds"][key].is_number(),
            "report lacks seconds.{key}"
        );
    }
    assert_eq!(report["vertices"], 3644);
    // No method flags: the default preset, rays (128, spiral).
    assert_eq!(report["method"], "rays");
    assert_eq!(report["preset"], "default");
    assert_eq!(report["rays"], 128);
    assert_eq!(report["ray_counts"]["sampler"], "spiral");
    assert_eq!(report["rays_traced"].as_u64().unwrap() % 128, 0);
    let l = report["scene_length"].as_f64().unwrap();
    assert!((report["range"].as_f64().unwrap() - l / 12.0).abs() < 1e-9);

    // --method octree alone: the settings it always had (`fast`).
    let o = obscura(&[
        "bake",
        s(&teapot()),
        "-o",
        s(&obj),
        "--method",
        "octree",
        "--range",
        "inf",
        "--report",
        s(&rep),
        "--quiet",
    ]);
    assert!(o.status.success());
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert!(report["range"].is_null());
    assert_eq!(report["preset"], "fast");
    // fast at unlimited range: the measured best disk settings.
    assert_eq!(
        (report["passes"].as_u64(), report["emitter_side"].as_str()),
        (Some(2), Some("back"))
    );
    assert_eq!(obscura::output::read_values(&obj).unwrap().len(), 3644);
}

#[test]
fn brute_and_octree_agree_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.f32"), dir.path().join("b.f32"));
    for (method, out) in [("brute", &a), ("octree", &b)] {
        let o = obscura(&[
            "bake",
            s(&teapot()),
            "--method",
            method,
            "--raw",
            s(out),
            "--threads",
            "2",
            "--quiet",
        ]);
        assert!(o.status.success());
    }
    let o = obscura(&["compare", s(&a), s(&b), "--json"]);
    assert!(o.status.success());
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(c["max_abs_error"].as_f64().unwrap() <= 1e-5, "{c}");
}

#[test]
fn bad_input_exits_2_with_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(PathBuf, &str)> = vec![
        (
            write(
                dir.path(),
                "bad-index.obj",
                b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
            ),
            "line 4",
        ),
        (write(dir.path(), "empty.obj", b""), "empty"),
        (write(dir.path(), "nan.obj", b"v 0 0 nan\n"), "NaN"),
        (write(dir.path(), "mesh.xyz", b"v 0 0 0\n"), "extension"),
        (
            write(
                dir.path(),
                "flat.obj",
                b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
            ),
            "no surface elements",
        ),
        (dir.path().join("missing.obj"), "cannot read"),
    ];
    for (input, needle) in cases {
        let before = files_in(dir.path());
        let out = dir.path().join("out.ply");
        let raw = dir.path().join("out.f32");
        let o = obscura(&["bake", s(&input), "-o", s(&out), "--raw", s(&raw)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", input.display());
        assert_eq!(
            err.lines().count(),
            1,
            "{}: expected one line, got {err}",
            input.display()
        );
        assert!(
            err.contains(needle),
            "{}: {err:?} lacks {needle:?}",
            input.display()
        );
        assert!(
            err.contains(input.file_name().unwrap().to_str().unwrap()),
            "error does not name the file: {err}"
        );
        assert_eq!(
            files_in(dir.path()),
            before,
            "{} left files behind",
            input.display()
        );
    }
}

#[test]
fn refuses_to_overwrite_the_input_and_unknown_output_formats() {
    let dir = tempfile::tempdir().unwrap();
    let input = write(dir.path(), "m.obj", &std::fs::read(teapot()).unwrap());
    let original = std::fs::read(&input).unwrap();
    for args in [
        vec!["bake", s(&input), "-o", s(&input)],
        vec!["bake", s(&input), "--raw", s(&input)],
        vec!["bake", s(&input), "-o", "out.stl"],
        vec!["bake", s(&input), "--range", "L/0"],
        vec!["bake", s(&input), "--method", "magic"],
    ] {
        let o = obscura(&args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert_eq!(std::fs::read(&input).unwrap(), original);
    assert_eq!(files_in(dir.path()), vec!["m.obj".to_string()]);
}

#[test]
fn help_explains_the_contract_flags() {
    let o = obscura(&["bake", "--help"]);
    let h = String::from_utf8_lossy(&o.stdout);
    for f in [
        "--method",
        "--range",
        "--raw",
        "--report",
        "--threads",
        "--quiet",
        "--leaf-size",
        "--no-hemisphere-test",
        "--tolerance",
        "-o",
    ] {
        assert!(h.contains(f), "bake --help lacks {f}");
    }
    assert!(h.contains("L/12"), "the default range is not documented");
}

/// The evaluation tools live in `obscura-eval`; the user's binary lists what users need, and
/// `paper` (which calls into that crate) among them.
#[test]
fn bench_is_not_a_user_command_and_paper_is() {
    let o = obscura(&["--help"]);
    let h = String::from_utf8_lossy(&o.stdout);
    for c in ["bake", "compare", "demo", "render", "paper"] {
        assert!(h.contains(&format!("  {c} ")), "--help lacks {c}:\n{h}");
    }
    assert!(!h.contains("bench"), "--help still lists bench:\n{h}");
    for args in [&["bench"][..], &["bench", "--accuracy"]] {
        assert_eq!(obscura(args).status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn a_closed_stdout_pipe_is_not_an_error() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("a.f32");
    assert!(
        obscura(&["bake", s(&teapot()), "--raw", s(&raw), "--quiet"])
            .status
            .success()
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_obscura"))
        .args(["compare", s(&raw), s(&raw)])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before anything is written
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A closed sphere written inside-out, as text.
fn inside_out_sphere_obj() -> String {
    let (rings, segs) = (12usize, 24usize);
    let mut text = String::from("v 0 0 1\n");
    for i in 1..rings {
        let t = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segs {
            let p = 2.0 * std::f64::consts::PI * j as f64 / segs as f64;
            text += &format!(
                "v {} {} {}\n",
                t.sin() * p.cos(),
                t.sin() * p.sin(),
                t.cos()
            );
        }
    }
    text += "v 0 0 -1\n";
    let south = 1 + (rings - 1) * segs + 1;
    let ring = |i: usize, j: usize| 2 + (i - 1) * segs + j % segs;
    // Outward winding would be (0, ring(1,j), ring(1,j+1)); write every face reversed.
    for j in 0..segs {
        text += &format!("f 1 {} {}\n", ring(1, j + 1), ring(1, j));
        text += &format!(
            "f {south} {} {}\n",
            ring(rings - 1, j),
            ring(rings - 1, j + 1)
        );
    }
    for i in 1..rings - 1 {
        for j in 0..segs {
            text += &format!(
                "f {} {} {} {}\n",
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j + 1),
                ring(i + 1, j)
            );
        }
    }
    text
}

/// `--orientation auto` is the default: an inside-out closed sphere bakes open and
/// the flip is said on stderr; `warn` and `keep` still bake it as given.
#[test]
fn an_inside_out_sphere_is_flipped_by_default_and_warn_and_keep_stay_selectable() {
    let dir = tempfile::tempdir().unwrap();
    let input = write(
        dir.path(),
        "inside-out.obj",
        inside_out_sphere_obj().as_bytes(),
    );
    let raw = dir.path().join("a.f32");
    let bake = |extra: &[&str]| {
        let mut args = vec!["bake", s(&input), "--range", "inf", "--preset", "paper"];
        args.extend_from_slice(&["--raw", s(&raw)]);
        args.extend_from_slice(extra);
        let o = obscura(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        (stderr(&o), obscura::output::read_raw(&raw).unwrap())
    };
    // The default flips it and says so.
    let (said, open) = bake(&[]);
    assert!(
        said.contains("wound inside-out") && said.contains("flipped its normals"),
        "the default flip was not announced: {said}"
    );
    assert!(
        open.iter().all(|&a| a == 1.0),
        "by default a convex sphere wound inside-out bakes as seen from outside"
    );
    // `warn` bakes it as given (dark) and suggests the fix; `keep` does so silently.
    let (said, dark) = bake(&["--orientation", "warn"]);
    assert!(
        said.contains("--flip-normals"),
        "no orientation warning: {said}"
    );
    assert!(
        dark.iter().all(|&a| a < 0.1),
        "--orientation warn bakes the inside-out sphere dark, as given"
    );
    let (said, dark) = bake(&["--orientation", "keep"]);
    assert!(!said.contains("wound inside-out"), "keep said: {said}");
    assert!(dark.iter().all(|&a| a < 0.1));
    for flag in [
        &["--orientation", "auto", "--quiet"][..],
        &["--flip-normals", "--quiet"][..],
    ] {
        let (said, open) = bake(flag);
        assert!(said.is_empty(), "{flag:?} --quiet printed {said}");
        assert!(
            open.iter().all(|&a| a == 1.0),
            "{flag:?}: a convex sphere seen from outside is open"
        );
    }
}

/// `obscura paper --quick` end to end: the tables have the four configurations, every figure
/// decodes as a PNG of the expected size, and the folder has its README.
#[test]
fn paper_quick_writes_tables_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    let o = obscura(&[
        "paper",
        "--quick",
        "-o",
        s(&out),
        "--teapot",
        s(&teapot()),
        "--reference",
        s(&reference_dir()),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Progress: a line per configuration, so a long run is never silent.
    let said = String::from_utf8_lossy(&o.stderr);
    for k in 1..=6 {
        assert!(said.contains(&format!("[{k}/6]")), "no step {k}: {said}");
    }
    assert!(said.contains("figures"), "{said}");
    let md = std::fs::read_to_string(out.join("tables.md")).unwrap();
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| teapot")).collect();
    assert_eq!(rows.len(), 4, "{md}");
    assert!(
        rows[0].contains("531.21") && rows[3].contains("7.832"),
        "paper numbers missing: {md}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("tables.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 4);
    for r in json["rows"].as_array().unwrap() {
        assert!(r["max_abs_vs_brute"].as_f64().unwrap() <= 1e-5);
    }
    for f in [
        "diffuse",
        "ao-inf",
        "ao-L12",
        "ao-diffuse",
        "error-inf",
        "error-r12",
    ] {
        let bytes = std::fs::read(out.join(format!("teapot-{f}.png"))).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let reader = decoder.read_info().unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), (240, 180), "{f}");
    }
    assert!(std::fs::read_to_string(out.join("README.md"))
        .unwrap()
        .contains("tables.md"));
}

/// Same input and options → the same bytes, across runs and thread counts, for every output.
#[test]
fn outputs_are_bit_identical_across_runs_and_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs: Vec<(Vec<u8>, Vec<u8>)> = Vec::new();
    for (run, threads) in [(0, "1"), (1, "2"), (2, "2"), (3, "3")] {
        let (ply, raw) = (
            dir.path().join(format!("{run}.ply")),
            dir.path().join(format!("{run}.f32")),
        );
        for method in ["octree", "rays", "point-based"] {
            let o = obscura(&[
                "bake",
                s(&teapot()),
                "-o",
                s(&ply),
                "--raw",
                s(&raw),
                "--threads",
                threads,
                "--method",
                method,
                "--range",
                "inf",
                "--quiet",
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            outputs.push((std::fs::read(&ply).unwrap(), std::fs::read(&raw).unwrap()));
        }
    }
    for (k, o) in outputs.iter().enumerate() {
        assert!(
            *o == outputs[k % 3],
            "output {k} differs from the first run of its method"
        );
    }
}

#[test]
fn point_based_reports_its_counts_and_rejects_a_bad_splat() {
    let dir = tempfile::tempdir().unwrap();
    let (raw, rep) = (dir.path().join("a.f32"), dir.path().join("r.json"));
    let o = obscura(&[
        "bake",
        s(&teapot()),
        "--method",
        "point-based",
        "--raw",
        s(&raw),
        "--report",
        s(&rep),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert_eq!(r["method"], "point-based");
    let pb = &r["point_based"];
    for key in [
        "nodes_visited",
        "splats",
        "triangles",
        "nodes_culled_covered",
        "samples",
    ] {
        assert!(pb[key].as_u64().is_some(), "{key} missing: {pb}");
    }
    assert_eq!(pb["samples"], 256);
    assert_eq!(std::fs::read(&raw).unwrap().len(), 3644 * 4);
    let bad = dir.path().join("bad.f32");
    for splat in ["-1", "nan", "inf"] {
        let flag = format!("--splat={splat}");
        let o = obscura(&[
            "bake",
            s(&teapot()),
            "--method",
            "point-based",
            &flag,
            "--raw",
            s(&bad),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(2), "--splat {splat}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("splat"), "{err}");
        assert!(!bad.exists());
    }
}

#[test]
fn tolerance_reports_its_bound_and_rays_per_receiver_and_rejects_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let (raw, rep) = (dir.path().join("a.f32"), dir.path().join("r.json"));
    let mesh = teapot();
    let report = |extra: &[&str]| {
        let mut args = vec!["bake", s(&mesh), "--raw", s(&raw), "--report", s(&rep)];
        args.extend_from_slice(extra);
        args.push("--quiet");
        let o = obscura(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&std::fs::read(&rep).unwrap()).unwrap()
    };
    // Without: no `tolerance` key, 128 rays for every vertex.
    let r = report(&[]);
    assert!(r.get("tolerance").is_none(), "{r}");
    assert_eq!(r["rays_per_receiver"]["mean"], 128.0);
    assert_eq!(r["rays_per_receiver"]["max"], 128);
    // With: the bound, and rounds of 32 rays.
    let r = report(&["--tolerance", "0.02"]);
    assert_eq!(r["tolerance"], 0.02);
    let (mean, max) = (
        r["rays_per_receiver"]["mean"].as_f64().unwrap(),
        r["rays_per_receiver"]["max"].as_u64().unwrap(),
    );
    assert!(32.0 < mean && mean < max as f64, "{mean} {max}");
    assert_eq!(max % 32, 0);
    assert_eq!(r["rays_traced"].as_u64().unwrap() % 32, 0);
    // Another method's report has neither key.
    let r = report(&["--preset", "paper"]);
    assert!(r.get("tolerance").is_none() && r.get("rays_per_receiver").is_none());
    let bad = dir.path().join("bad.f32");
    for e in ["0", "-0.01", "nan", "inf", "x"] {
        let flag = format!("--tolerance={e}");
        let o = obscura(&["bake", s(&mesh), &flag, "--raw", s(&bad), "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "--tolerance {e}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("tolerance"));
        assert!(!bad.exists());
    }
}

#[test]
#[cfg(target_os = "linux")]
fn bake_reports_the_solves_own_memory_beside_the_process_peak() {
    let dir = tempfile::tempdir().unwrap();
    let rep = dir.path().join("r.json");
    let o = obscura(&[
        "bake",
        "synthetic:200000",
        "--range",
        "L/12",
        "--report",
        s(&rep),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    let bytes = |key: &str| {
        report[key]
            .as_u64()
            .unwrap_or_else(|| panic!("report lacks {key}"))
    };
    let (process, peak, added) = (
        bytes("peak_rss_bytes"),
        bytes("solve_peak_rss_bytes"),
        bytes("solve_added_rss_bytes"),
    );
    let elements = bytes("elements");
    assert!(
        peak <= process,
        "solve peak {peak} above the process peak {process}"
    );
    assert!(added < peak, "{added} ≥ {peak}");
    // The elements alone (8 arrays of 4 bytes) are resident throughout the solve.
    assert!(
        added >= 32 * elements,
        "{added} bytes for {elements} elements"
    );
}

/// `--preset accurate` is the RMSE of 256 rays by the faster method for the range: point-based
/// at a finite range, rays at `inf` (README, `obscura-eval visibility`).
#[test]
fn preset_accurate_picks_the_method_by_range() {
    let dir = tempfile::tempdir().unwrap();
    let rep = dir.path().join("r.json");
    for (range, method) in [("L/12", "point-based"), ("inf", "rays")] {
        let o = obscura(&[
            "bake",
            s(&teapot()),
            "--preset",
            "accurate",
            "--range",
            range,
            "--report",
            s(&rep),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
        assert_eq!(r["method"], method, "{range}");
        assert_eq!(r["preset"], "accurate");
    }
}

/// Flags the chosen method does not use are named on stderr (not refused), and only then.
#[test]
fn flags_a_method_ignores_are_noted() {
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("a.f32");
    let input = teapot();
    let run = |extra: &[&str]| {
        let mut args = vec!["bake", s(&input), "--raw", s(&raw)];
        args.extend_from_slice(extra);
        let o = obscura(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = run(&["--method", "point-based", "--passes", "2", "--rays", "64"]);
    assert!(
        err.contains("--passes has no effect with --method point-based"),
        "{err}"
    );
    assert!(err.contains("--rays has no effect"), "{err}");
    let err = run(&["--splat", "0.2"]);
    assert!(
        err.contains("--splat has no effect with --method rays"),
        "{err}"
    );
    let err = run(&["--method", "octree", "--sampler", "spiral"]);
    assert!(
        err.contains("--sampler has no effect with --method octree"),
        "{err}"
    );
    let err = run(&["--method", "rays", "--rays", "16"]);
    assert!(!err.contains("no effect"), "{err}");
    let err = run(&["--method", "point-based", "--passes", "2", "--quiet"]);
    assert!(err.is_empty(), "{err}");
}

#[test]
fn a_bake_with_no_output_is_refused_before_the_mesh_is_read() {
    // A real mesh: refused with exit 2 and a message naming the outputs to give.
    let o = obscura(&["bake", s(&teapot())]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("no output requested"), "{e}");
    assert!(
        e.contains("-o FILE") && e.contains("--raw") && e.contains("--report"),
        "{e}"
    );
    // A path that does not exist gives the same refusal, not a load error: the check comes
    // before any reading (and so before any baking).
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.obj");
    let o = obscura(&["bake", s(&missing), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no output requested"), "{}", stderr(&o));
    assert!(files_in(dir.path()).is_empty());
}
