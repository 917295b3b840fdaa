//! Tile tasks for distributed drivers (`obscura.distributed`): bake tile K of N of a file into
//! a part (bytes a task can return to its scheduler), and merge parts into the per-vertex
//! values. Both are the library's `obscura::tiles`, whose merged result is bit-identical to one
//! bake of the whole file with the same options; the parts are the same bytes as `obscura bake
//! --tile K/N --part FILE` writes, so CLI and Python tasks can be mixed.

use crate::errors;
use crate::options::Knobs;
use crate::run;
use numpy::PyArray1;
use obscura::tiles::{self, Part, TileError, TileId};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::{Path, PathBuf};

/// A tile task's or a merge's error: an unreadable file is an OSError, a malformed mesh a
/// MeshError, parts that do not belong together or bad tile numbers a ValueError.
fn tile_error(e: TileError, input: &str) -> PyErr {
    match e {
        TileError::Io { .. } => PyOSError::new_err(e.to_string()),
        TileError::Load(m) => errors::MeshError::new_err(m),
        TileError::Bake(b) => errors::bake(b, input),
        e => PyValueError::new_err(e.to_string()),
    }
}

/// Tile `index` of `count` of the mesh file at `path`, baked with `options` (the keyword options
/// of `obscura.bake`), as part bytes; see `obscura.distributed.bake_tile`.
#[pyfunction]
pub fn bake_tile_part<'py>(
    py: Python<'py>,
    path: PathBuf,
    index: usize,
    count: usize,
    options: Knobs<'py>,
) -> PyResult<Bound<'py, PyBytes>> {
    let plan = options.plan(obscura::job::Input::Path(path.clone()), false)?;
    let tile = TileId { index, count };
    let input = path.display().to_string();
    tile.check().map_err(|e| tile_error(e, &input))?;
    if !path.exists() {
        return Err(PyFileNotFoundError::new_err(format!(
            "{input}: No such file or directory"
        )));
    }
    let o = plan.request().orientation;
    let pool = plan.thread_pool().map_err(errors::job)?;
    let part = run::run(py, None, |watch| {
        pool.install(|| {
            tiles::bake_file_tile(
                &path,
                tile,
                plan.options(),
                &plan.request().load,
                (o.flip_normals, o.policy),
                watch,
            )
        })
    })?
    .map_err(|e| tile_error(e, &input))?;
    Ok(PyBytes::new(py, &part.to_bytes()))
}

/// The per-vertex values of the parts of one bake (any order), checked to be the parts of the
/// file at `path` when it is given; see `obscura.distributed.merge`.
#[pyfunction]
#[pyo3(signature = (parts, path=None))]
pub fn merge_parts<'py>(
    py: Python<'py>,
    parts: Vec<Vec<u8>>,
    path: Option<PathBuf>,
) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let parsed = parts
        .iter()
        .enumerate()
        .map(|(i, b)| Part::from_bytes(b, Path::new(&format!("part {i}"))))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| tile_error(e, "parts"))?;
    let hash = match &path {
        Some(p) => Some(
            tiles::hash_file(p).map_err(|e| PyOSError::new_err(format!("{}: {e}", p.display())))?,
        ),
        None => None,
    };
    let merged = py
        .detach(|| tiles::merge(&parsed, hash.as_deref()))
        .map_err(|e| tile_error(e, "parts"))?;
    Ok(PyArray1::from_vec(py, merged.result.accessibility))
}
