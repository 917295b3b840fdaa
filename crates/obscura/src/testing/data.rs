//! The test data: the eight meshes in `meshes/<name>.obj` and their ray-traced reference
//! values in `reference/<name>.<range>.f32` (`inf` or `r12`), in the repository's `data/`
//! folder (its README names each file's source and licence).
//!
//! Tests that need it fail with a message saying where it was looked for: a silently skipped
//! accuracy test would hide a regression.

use crate::mesh::{self, LoadOptions, Mesh};
use std::path::{Path, PathBuf};

pub use super::meshes::SHARED_MESHES;

/// The repository root (this crate is `<repository>/crates/obscura`).
pub fn repository_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("the crate sits two folders below the repository")
        .to_path_buf()
}

/// Where the test data is expected, `<repository>/data`; not checked (see [`shared_data`]).
pub fn shared_data_path() -> PathBuf {
    repository_root().join("data")
}

/// The test data folder. Panics, saying where it looked, when it or its `meshes` or
/// `reference` folder is missing.
pub fn shared_data() -> PathBuf {
    let p = shared_data_path();
    assert!(
        p.join("meshes").is_dir() && p.join("reference").is_dir(),
        "test data not found at {}: the tests need its meshes/ and reference/ folders \
         (data/ in the repository, see data/README.md)",
        p.display()
    );
    p
}

/// The path of shared mesh `name` (e.g. `"teapot"` for `meshes/teapot.obj`); panics when the
/// file is missing.
pub fn shared_mesh_path(name: &str) -> PathBuf {
    let p = shared_data().join("meshes").join(format!("{name}.obj"));
    assert!(p.is_file(), "shared test mesh missing: {}", p.display());
    p
}

/// Shared mesh `name`, loaded with the default options.
pub fn shared_mesh(name: &str) -> Mesh {
    let path = shared_mesh_path(name);
    mesh::load(&path, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("cannot load shared mesh {}: {e}", path.display()))
}

/// The folder of the reference values.
pub fn reference_dir() -> PathBuf {
    shared_data().join("reference")
}

/// The path of the reference values of shared mesh `name` at range `range` (`"inf"` or
/// `"r12"`).
pub fn reference_path(name: &str, range: &str) -> PathBuf {
    reference_dir().join(format!("{name}.{range}.f32"))
}

/// The reference values of shared mesh `name` at range `range` (`"inf"` or `"r12"`), one per
/// vertex of the mesh.
pub fn reference(name: &str, range: &str) -> Vec<f32> {
    let path = reference_path(name, range);
    crate::output::read_raw(&path)
        .unwrap_or_else(|e| panic!("cannot read reference {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shared_mesh_has_both_references() {
        for name in SHARED_MESHES {
            assert!(shared_mesh_path(name).is_file());
            for range in ["inf", "r12"] {
                assert!(reference_path(name, range).is_file(), "{name} {range}");
            }
        }
    }
}
