//! Test and debug builds only: a copy of every glTF file the writers produce, for the Khronos
//! validator.
//!
//! When the environment variable `OBSCURA_GLTF_SINK` names a folder, [`record`] writes each
//! file [`super::encode`] and [`super::encode_preserving_with`] return into it, named by a hash of its bytes (so the same
//! file is kept once). `.ci/gltf-validate.sh` sets it, runs the tests, and runs the validator
//! on the folder. Compiled only with `cfg(test)`, the `testing` feature or debug assertions
//! (the profiles `cargo test` builds the CLI binary with); release builds have none of it.

use super::Container;
use std::hash::{DefaultHasher, Hash, Hasher};

/// Writes `bytes` into `$OBSCURA_GLTF_SINK` when it is set; errors are ignored (this is a
/// test aid, never a reason for a write to fail).
pub(super) fn record(bytes: &[u8], container: Container) {
    let Some(dir) = std::env::var_os("OBSCURA_GLTF_SINK") else {
        return;
    };
    let mut hasher = DefaultHasher::new();
    bytes.hash(&mut hasher);
    let extension = match container {
        Container::Glb => "glb",
        Container::Embedded => "gltf",
    };
    let dir = std::path::PathBuf::from(dir);
    let _ = std::fs::create_dir_all(&dir);
    let name = format!("{:016x}.{extension}", hasher.finish());
    let _ = std::fs::write(dir.join(name), bytes);
}
