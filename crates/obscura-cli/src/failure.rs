//! What every command returns and prints through: an error with its exit code (2 = bad input
//! or usage, 1 = failure while working), a line on stdout that a closed pipe does not fail,
//! and the extension test of output paths. A leaf: it imports nothing of the binary.

/// An error with the exit code it deserves.
#[derive(Debug)]
pub struct Failure {
    pub code: u8,
    pub message: String,
}

/// The paper reproduction's errors keep their exit codes.
impl From<obscura_eval::Failure> for Failure {
    fn from(f: obscura_eval::Failure) -> Failure {
        Failure {
            code: f.exit_code(),
            message: f.to_string(),
        }
    }
}

impl Failure {
    /// Bad input or bad usage: exit code 2.
    pub fn input(message: impl Into<String>) -> Failure {
        Failure {
            code: 2,
            message: message.into(),
        }
    }

    /// Something failed while working (e.g. the output cannot be written): exit code 1.
    pub fn runtime(message: impl Into<String>) -> Failure {
        Failure {
            code: 1,
            message: message.into(),
        }
    }
}

/// Writes a line to stdout; a closed pipe (e.g. `| head`) is not an error.
pub fn out(line: &str) -> Result<(), Failure> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match writeln!(stdout, "{line}").and_then(|_| stdout.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Failure::runtime(format!("cannot write to stdout: {e}"))),
    }
}

/// Whether `path`'s extension is `ext`, ignoring ASCII case (`.PNG` is `png`).
pub fn has_extension(path: &std::path::Path, ext: &str) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}
