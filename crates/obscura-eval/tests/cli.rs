//! `obscura-eval` through the real binary: every evaluation is a subcommand with its own flags,
//! so two evaluations cannot be asked for at once, and the fast ones run end to end.

use obscura::testing::{path_str as s, reference_dir, run, shared_mesh_path, stderr, stdout};
use std::path::Path;
use std::process::Output;

const SUBCOMMANDS: [&str; 6] = [
    "bench",
    "accuracy",
    "visibility",
    "theta-sweep",
    "paper",
    "rays-accuracy",
];

fn eval(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura-eval")), args)
}

#[test]
fn every_subcommand_has_help() {
    let top = stdout(&eval(&["--help"]));
    for sub in SUBCOMMANDS {
        assert!(top.contains(sub), "obscura-eval --help lacks {sub}:\n{top}");
        let o = eval(&[sub, "--help"]);
        assert!(o.status.success(), "{sub} --help: {}", stderr(&o));
        let help = stdout(&o);
        assert!(
            help.contains(&format!("Usage: obscura-eval {sub}")),
            "{sub}:\n{help}"
        );
    }
}

/// The old `obscura bench` took `--accuracy --visibility` and silently ran one of them.
#[test]
fn two_evaluations_at_once_are_refused_with_exit_code_2() {
    for args in [
        &["accuracy", "--visibility"][..],
        &["bench", "--accuracy"],
        &["bench", "--theta-sweep"],
        &["visibility", "--scaling", "1000"],
        &["theta-sweep", "--brute"],
        &["accuracy", "visibility"],
    ] {
        let o = eval(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{args:?} printed {}", stdout(&o));
    }
    let o = eval(&[]);
    assert_eq!(o.status.code(), Some(2), "no subcommand");
}

/// `obscura-eval bench MESH --runs 1`: the kernel, methods and threads tables, and the same
/// rows in the JSON.
#[test]
fn bench_on_the_teapot_prints_every_table_and_writes_its_json() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("bench.json");
    let teapot = shared_mesh_path("teapot");
    let o = eval(&[
        "bench",
        s(&teapot),
        "--runs",
        "1",
        "--threads",
        "2",
        "--json",
        s(&json),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for heading in ["## Kernel", "## Methods", "## Threads"] {
        assert!(text.contains(heading), "no {heading}:\n{text}");
    }
    assert!(!text.contains("## Scaling"), "scaling without --scaling");
    // inf: octree ×2, hierarchy; L/12: brute, octree ×2, hierarchy.
    let rows = text.lines().filter(|l| l.starts_with("| teapot | 3644 |"));
    assert_eq!(rows.count(), 2 + 7, "{text}");
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(report["methods"].as_array().unwrap().len(), 7);
    assert_eq!(report["threads_scaling"].as_array().unwrap().len(), 2);
    assert_eq!(report["threads"], 2);
    // The octree equals brute force at the same cutoff.
    let octree_l12 = text
        .lines()
        .filter(|l| l.starts_with("| teapot | 3644 | octree | L/12 |"));
    assert_eq!(octree_l12.clone().count(), 2, "{text}");
    for line in octree_l12 {
        let diff: f64 = line
            .trim_end_matches(" |")
            .rsplit("| ")
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(diff <= 1e-5, "{line}");
    }
}

/// `--scaling` bakes with the `obscura` binary beside `obscura-eval`; without one it says so
/// before any timing starts, and exits 1.
#[test]
fn scaling_without_the_obscura_binary_beside_it_fails_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let alone = dir.path().join("obscura-eval");
    std::fs::copy(env!("CARGO_BIN_EXE_obscura-eval"), &alone).unwrap();
    let teapot = shared_mesh_path("teapot");
    let o = run(&alone, &["bench", s(&teapot), "--scaling", "1000"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "it timed before failing");
    let err = stderr(&o);
    assert!(err.contains("cargo build --release"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// `obscura-eval rays-accuracy DIR REFERENCE`: one line per range and ray count, within the
/// issue's bar on suzanne (RMSE ≤ 0.0054 at 256 rays); an empty folder is bad input.
#[test]
fn rays_accuracy_runs_on_a_folder_and_refuses_an_empty_one() {
    let dir = tempfile::tempdir().unwrap();
    let reference = reference_dir();
    let o = eval(&["rays-accuracy", s(dir.path()), s(&reference)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no .obj meshes"), "{}", stderr(&o));

    std::fs::copy(shared_mesh_path("suzanne"), dir.path().join("suzanne.obj")).unwrap();
    let o = eval(&["rays-accuracy", s(dir.path()), s(&reference)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.starts_with("suzanne"))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    for r in rows.iter().filter(|r| r[2] == "256") {
        let rmse: f64 = r[3].parse().unwrap();
        assert!(rmse <= 0.0054, "{r:?}");
    }
}
