//! Why an evaluation stopped, and the exit code that deserves (the user CLI's convention).

use std::fmt;

/// An evaluation's error: its message, and whether the input or the work failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Failure {
    /// Bad input or usage (a mesh that does not load, a missing reference): exit code 2.
    Input(String),
    /// Something failed while working (an output that cannot be written): exit code 1.
    Runtime(String),
}

impl Failure {
    /// A [`Failure::Input`].
    pub fn input(message: impl Into<String>) -> Failure {
        Failure::Input(message.into())
    }

    /// A [`Failure::Runtime`].
    pub fn runtime(message: impl Into<String>) -> Failure {
        Failure::Runtime(message.into())
    }

    /// 2 for bad input or usage, 1 for a failure while working.
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Input(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (Failure::Input(m) | Failure::Runtime(m)) = self;
        f.write_str(m)
    }
}

impl std::error::Error for Failure {}
