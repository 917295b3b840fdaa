//! Library errors → Python exceptions, with the CLI's messages: a file that cannot be read is
//! an OSError, a malformed one a `MeshError` (a ValueError), bad arguments a ValueError, a
//! cancelled bake a KeyboardInterrupt.

use obscura::bake::BakeError;
use obscura::job::JobError;
use obscura::mesh::{LoadError, LoadErrorKind};
use obscura::texture::TextureError;
use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyKeyboardInterrupt, PyOSError, PyRuntimeError,
    PyValueError,
};
use pyo3::PyErr;

pyo3::create_exception!(
    obscura,
    MeshError,
    PyValueError,
    "A mesh file that was read but is malformed (syntax, truncated data, out-of-range \
     indices, no faces …); the message names the file and where in it."
);

/// A loader's error: OSError (FileNotFoundError when the file does not exist) when the file
/// could not be read, MeshError when its contents are bad.
pub fn load(e: LoadError) -> PyErr {
    if e.path.is_dir() {
        return PyIsADirectoryError::new_err(e.to_string());
    }
    match &e.kind {
        LoadErrorKind::Io(_) if !e.path.exists() => PyFileNotFoundError::new_err(e.to_string()),
        LoadErrorKind::Io(_) => PyOSError::new_err(e.to_string()),
        _ => MeshError::new_err(e.to_string()),
    }
}

/// A bake's error; `input` names what was baked (a path, or "arrays").
pub fn bake(e: BakeError, input: &str) -> PyErr {
    match e {
        BakeError::NoElements => PyValueError::new_err(format!("{input}: {e}")),
        BakeError::InvalidOption(_) => PyValueError::new_err(e.to_string()),
        BakeError::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
    }
}

/// A job's error: a bad request or input a ValueError (an unreadable file as [`load`] says),
/// a cancelled bake a KeyboardInterrupt, a failure while working a RuntimeError.
pub fn job(e: JobError) -> PyErr {
    match e {
        JobError::Load(e) => load(e),
        JobError::Cancelled => PyKeyboardInterrupt::new_err(e.to_string()),
        JobError::Runtime(_) => PyRuntimeError::new_err(e.to_string()),
        JobError::Request(_) | JobError::Input(_) => PyValueError::new_err(e.to_string()),
    }
}

/// A texture bake's error.
pub fn texture(e: TextureError, input: &str) -> PyErr {
    match e {
        TextureError::Bake(b) => bake(b, input),
        e => PyValueError::new_err(format!("{input}: {e}")),
    }
}

/// An error reading a values file (raw .f32, or our .ply/.obj): OSError when it cannot be
/// read, ValueError when its contents are bad.
pub fn values(e: std::io::Error, path: &std::path::Path) -> PyErr {
    let message = format!("{}: {e}", path.display());
    match e.kind() {
        // These messages name the file already.
        std::io::ErrorKind::InvalidData => MeshError::new_err(e.to_string()),
        std::io::ErrorKind::UnexpectedEof => MeshError::new_err(message),
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}
