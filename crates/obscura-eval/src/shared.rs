//! Where the evaluations find the test data: the meshes and the ray-traced reference in the
//! repository's `data/`, relative to the working directory (run from the repository root).

use crate::failure::Failure;
use obscura::mesh::{self, LoadOptions, Mesh};
use std::path::{Path, PathBuf};

/// The shared meshes, in the reference's names and order: the tests' list
/// (`obscura::testing::SHARED_MESHES`), compiled from its file, since the library's `testing`
/// module is not part of this crate's normal build.
#[path = "../../obscura/src/testing/meshes.rs"]
mod meshes;
pub use meshes::SHARED_MESHES as MESHES;

/// The meshes a command was given, or shared meshes `default` ([`mesh_path`]) when none.
pub fn meshes_or(given: &[PathBuf], default: &[&str]) -> Vec<PathBuf> {
    if given.is_empty() {
        default.iter().map(|n| mesh_path(n)).collect()
    } else {
        given.to_vec()
    }
}

/// A mesh's name in the tables: its file name without the extension.
pub fn mesh_name(path: &Path) -> String {
    path.file_stem()
        .map_or("?".into(), |s| s.to_string_lossy().into_owned())
}

/// `data/meshes/<name>.obj` relative to the working directory.
pub fn mesh_path(name: &str) -> PathBuf {
    PathBuf::from(format!("data/meshes/{name}.obj"))
}

/// `data/reference`, relative to the working directory.
pub fn reference_dir() -> PathBuf {
    PathBuf::from("data/reference")
}

/// The mesh at `path`, loaded with the default options; errors are bad input.
pub fn load_mesh(path: &Path) -> Result<Mesh, Failure> {
    mesh::load(path, &LoadOptions::default()).map_err(|e| Failure::input(e.to_string()))
}

/// The `.obj` files of folder `dir`, sorted by path; an unreadable or empty folder is bad input.
pub fn obj_files(dir: &Path) -> Result<Vec<PathBuf>, Failure> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Failure::input(format!("{}: {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "obj"))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(Failure::input(format!(
            "no .obj meshes in {}",
            dir.display()
        )));
    }
    Ok(paths)
}

/// The mesh at `path` ([`load_mesh`]) with its name in the tables ([`mesh_name`]).
pub fn load_named(path: &Path) -> Result<(String, Mesh), Failure> {
    Ok((mesh_name(path), load_mesh(path)?))
}

/// Shared mesh `name` ([`mesh_path`]), loaded.
pub fn load_shared_mesh(name: &str) -> Result<Mesh, Failure> {
    load_mesh(&mesh_path(name))
}

/// The reference values of shared mesh `name` at range `tag` (`inf` or `r12`).
pub fn load_reference(name: &str, tag: &str) -> Result<Vec<f32>, Failure> {
    let path = reference_dir().join(format!("{name}.{tag}.f32"));
    obscura::output::read_raw(&path).map_err(|e| Failure::input(format!("{}: {e}", path.display())))
}

/// A pool of `threads` workers (`None`: as many as rayon picks, i.e. all cores unless
/// `RAYON_NUM_THREADS` says otherwise) to run an evaluation in.
pub fn thread_pool(threads: Option<u32>) -> Result<rayon::ThreadPool, Failure> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.map_or(0, |n| n as usize))
        .build()
        .map_err(|e| Failure::runtime(format!("cannot start threads: {e}")))
}
