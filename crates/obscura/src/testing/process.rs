//! Running a command-line binary from a test, and reading back what it printed and wrote.

use std::path::Path;
use std::process::{Command, Output};

/// Runs `exe` with `args` and waits for it. A binary that another test thread has just
/// copied can be "busy" for a moment (that thread's child may still hold the copy's write
/// descriptor between its fork and its exec): such runs are retried.
pub fn run(exe: &Path, args: &[&str]) -> Output {
    for _ in 0..100 {
        match Command::new(exe).args(args).output() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                std::thread::sleep(std::time::Duration::from_millis(20))
            }
            run => return run.unwrap_or_else(|e| panic!("cannot run {}: {e}", exe.display())),
        }
    }
    panic!("{} stayed busy", exe.display())
}

/// `p` as an argument (test paths are UTF-8).
pub fn path_str(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// What the run printed on stdout.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// What the run printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The names of the entries of `dir`, sorted.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
