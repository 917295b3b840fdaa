//! The README's and `--help`'s example commands, run as written: every `obscura …`
//! line of the README's `sh` blocks and every example line of each `--help`, in order, from a
//! scratch copy of the repository root (an empty folder holding only a link to the repository's
//! `data/`), where each must exit 0 and write only into `out/`. The README's install line must name the package of
//! the `obscura` binary.

use obscura::testing::{shared_data, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::Command;

fn exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_obscura"))
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn readme() -> String {
    std::fs::read_to_string(repo_root().join("README.md")).expect("README.md at the root")
}

/// A command line without its trailing `# comment`, if it is an example to run: `obscura …`
/// or `mkdir -p …`. Refuses shell syntax the test does not interpret.
fn example(line: &str) -> Option<String> {
    let line = line.trim();
    let command = line.split("  #").next().unwrap_or("").trim();
    let runnable = command.starts_with("obscura ") || command.starts_with("mkdir -p ");
    if !runnable {
        return None;
    }
    for c in ['|', '"', '\'', '*', '$', '>', '<', '&', ';', '`', '\\'] {
        assert!(
            !command.contains(c),
            "example {command:?} uses shell syntax ({c}); keep examples plain"
        );
    }
    Some(command.to_string())
}

/// The runnable lines of the README's ```sh blocks, in order.
fn readme_examples() -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in readme().lines() {
        let t = line.trim_start();
        if t.starts_with("```") {
            in_sh = !in_sh && t.trim_start_matches('`').trim() == "sh";
            continue;
        }
        if in_sh {
            out.extend(example(line));
        }
    }
    out
}

/// The example lines of `obscura [SUBCOMMAND] --help`, for every subcommand.
fn help_examples() -> Vec<String> {
    let mut out = Vec::new();
    for sub in [
        None,
        Some("bake"),
        Some("compare"),
        Some("render"),
        Some("demo"),
        Some("paper"),
    ] {
        let mut args: Vec<&str> = sub.into_iter().collect();
        args.push("--help");
        let o = obscura::testing::run(exe(), &args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        // clap wraps long lines, which would cut an example in two.
        for line in stdout(&o).lines().filter(|l| example(l).is_some()) {
            assert!(
                line.len() <= 90,
                "{args:?}: example longer than 90 columns: {line}"
            );
        }
        out.extend(stdout(&o).lines().filter_map(example));
    }
    out
}

/// Runs `commands` in order from a scratch repository root; returns the folder it ran in.
fn run_all(commands: &[String]) -> tempfile::TempDir {
    let scratch = tempfile::tempdir().unwrap();
    let root = scratch.path().join("obscura");
    std::fs::create_dir(&root).unwrap();
    // The examples name `data/…`, relative to the repository root.
    let data = std::fs::canonicalize(shared_data()).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&data, root.join("data")).unwrap();
    for command in commands {
        let words: Vec<&str> = command.split_whitespace().collect();
        if let ["mkdir", "-p", dirs @ ..] = &words[..] {
            for d in dirs {
                std::fs::create_dir_all(root.join(d)).unwrap();
            }
            continue;
        }
        let o = Command::new(exe())
            .args(&words[1..])
            .current_dir(&root)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "`{command}` failed ({:?}): {}",
            o.status.code(),
            stderr(&o)
        );
    }
    let left: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        left.iter().all(|n| n == "out" || n == "data"),
        "examples wrote outside out/: {left:?}"
    );
    scratch
}

#[test]
fn every_readme_example_runs_as_written_from_the_repository_root() {
    let examples = readme_examples();
    assert!(
        examples.len() >= 8,
        "the README's examples were not found: {examples:?}"
    );
    let scratch = run_all(&examples);
    // The quick start's outputs exist.
    let out = scratch.path().join("obscura/out");
    for f in [
        "teapot-ao.ply",
        "teapot.png",
        "spot-ao.glb",
        "spot-ao_ao.png",
        "demo.png",
    ] {
        assert!(out.join(f).is_file(), "{f} was not written");
    }
}

#[test]
fn every_help_example_runs_as_written_from_the_repository_root() {
    let examples = help_examples();
    assert!(
        examples.len() >= 5,
        "the --help examples were not found: {examples:?}"
    );
    run_all(&examples);
}

#[test]
fn the_readme_installs_the_package_that_has_the_obscura_binary_right_after_the_two_commands() {
    let text = readme();
    let install = "cargo install --path crates/obscura-cli";
    let at = text.find(install).expect("no install line in the README");
    let two = text
        .find("cargo test --workspace")
        .expect("no test command in the README");
    assert!(two < at, "the install line comes before the two commands");
    assert!(
        text[two..at].lines().count() <= 3,
        "the install line is not right after the two commands"
    );
    let manifest =
        std::fs::read_to_string(repo_root().join("crates/obscura-cli/Cargo.toml")).unwrap();
    assert!(
        manifest.contains("[[bin]]\nname = \"obscura\""),
        "crates/obscura-cli does not build the obscura binary"
    );
}

/// The default method is marked in one place (the "Choosing a method" table), so that changing
/// the default is one edit; and the README stays short enough to read (< ~250 lines).
#[test]
fn the_readme_marks_the_default_once_and_stays_short() {
    let text = readme();
    assert_eq!(
        text.matches("(default)").count(),
        1,
        "mark the default row once"
    );
    let row = text.lines().find(|l| l.contains("(default)")).unwrap();
    assert!(
        row.starts_with("| `--preset") || row.starts_with("| `--method"),
        "the default mark is not on a method row: {row}"
    );
    assert!(
        text.lines().count() <= 250,
        "the README grew past 250 lines"
    );
}
