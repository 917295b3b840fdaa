//! Tiles: one bake split into independent tasks whose joined results are bit-identical to a
//! single bake, for a machine too small for the mesh or for many machines (Dask, Ray, a job
//! queue).
//!
//! A driver needs three calls, each a pure function of files and options:
//! 1. [`plan::assign`] (or nothing: every task recomputes it) — the deterministic split of the
//!    vertices into `n` tiles, balanced by vertex count;
//! 2. [`bake_file_tile`] (tile `k` of `n` of a file), [`bake_tile`] (of a mesh in memory) or [`chunk::bake_chunk_file`] (from a
//!    chunk file written by [`chunk::write_chunks`], so that the task reads only its tile and
//!    halo) — a [`Part`]: the tile's vertex indices and values, the options and the input's
//!    hash, as bytes ([`Part::to_bytes`]) or a file ([`Part::write`]);
//! 3. [`merge`](mod@merge) — the parts (any order) into the per-vertex result, refusing parts that do not
//!    belong together.
//!
//! Chunks of a binary PLY larger than memory are cut without loading it by [`stream`].
//!
//! What a task loads is in [`halo`]: the ray tracer at a finite range loads its tile and the
//! triangles within range of it; every other method loads the whole mesh (and says why there).
//! Tiles are numbered from 0: `k/n` with `0 ≤ k < n`.

pub mod bake;
pub mod chunk;
pub mod halo;
pub mod identity;
pub mod merge;
pub mod part;
pub mod plan;
pub mod stream;

pub use bake::{bake_file_tile, bake_tile, bake_tile_mesh, TileTask};
pub use identity::{context, hash_bytes, hash_file, Identity, OptionsRecord};
pub use merge::{merge, Merged};
pub use part::{Part, PartHeader, PartStats};

use crate::bake::BakeError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Tile `index` of `count` (from 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TileId {
    pub index: usize,
    pub count: usize,
}

impl TileId {
    /// An error unless `index < count`.
    pub fn check(self) -> Result<(), TileError> {
        if self.count == 0 || self.index >= self.count {
            return Err(TileError::BadTile(format!(
                "tile {self}: expected K/N with 0 ≤ K < N (tiles count from 0)"
            )));
        }
        Ok(())
    }
}

impl fmt::Display for TileId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for TileId {
    type Err = TileError;
    /// `K/N`, e.g. `0/8` … `7/8`.
    fn from_str(s: &str) -> Result<TileId, TileError> {
        let bad = || {
            TileError::BadTile(format!(
                "bad tile {s:?}: expected K/N, e.g. 0/8 (tiles count from 0)"
            ))
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let t = TileId {
            index: k.trim().parse().map_err(|_| bad())?,
            count: n.trim().parse().map_err(|_| bad())?,
        };
        t.check()?;
        Ok(t)
    }
}

/// Why a tile task or a merge could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TileError {
    #[error("{0}")]
    BadTile(String),
    #[error(transparent)]
    Bake(#[from] BakeError),
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// The input could not be loaded (the message names the file).
    #[error("{0}")]
    Load(String),
    /// A part or chunk file that is not one (or is damaged).
    #[error("{}: {why}", path.display())]
    BadFile { path: PathBuf, why: String },
    /// Parts or chunks that do not belong together.
    #[error("{0}")]
    Mismatch(String),
    /// The options' method loads the whole mesh in every tile (see [`halo`]), so chunk files
    /// would each be a copy of it.
    #[error("{0}")]
    NeedsWholeMesh(String),
}

impl TileError {
    /// The error of an I/O failure on `path`: for `map_err`.
    pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> TileError + '_ {
        move |e| TileError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    /// The error of a damaged or foreign part or chunk file `path`, saying why.
    pub(crate) fn bad_file(path: &Path) -> impl Fn(String) -> TileError + '_ {
        move |why| TileError::BadFile {
            path: path.to_path_buf(),
            why,
        }
    }
}
