//! Where results go: lines of Markdown on stdout, and the `--json` file of each evaluation.

use crate::failure::Failure;
use std::io::Write;
use std::path::Path;

/// Writes a line to stdout; a closed pipe (e.g. `| head`) is not an error.
pub fn out(line: &str) -> Result<(), Failure> {
    let mut stdout = std::io::stdout().lock();
    let written = writeln!(stdout, "{line}").and_then(|()| stdout.flush());
    match written {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(Failure::runtime(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}

/// Starts a Markdown table: a blank line, the `header` row and the `align` row.
pub fn table_head(header: &str, align: &str) -> Result<(), Failure> {
    out("")?;
    out(header)?;
    out(align)
}

/// Writes `bytes` to `path` atomically (replacing what was there).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    obscura::output::write_atomic(path, |w| w.write_all(bytes))
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))
}

/// Writes `value` as pretty JSON to `path` (atomically), or nothing when `path` is `None`: the
/// `--json` of every evaluation.
pub fn write_json(path: Option<&Path>, value: &impl serde::Serialize) -> Result<(), Failure> {
    let Some(path) = path else { return Ok(()) };
    let text = serde_json::to_string_pretty(value).map_err(|e| Failure::runtime(e.to_string()))?;
    write_file(path, text.as_bytes())
}
