//! Chunk files: a tile and its halo cut out of a large mesh once (`obscura tile`), so that each
//! tile task reads only its chunk and holds only it in memory.
//!
//! Layout (little-endian): the 16 bytes `OBSCURA-CHUNK-1\n`, a u32 byte length and that many
//! bytes of JSON ([`ChunkHeader`]), then per local vertex its position (3 × f64), its input
//! index (u32) and whether it is a receiver of the tile (u8), then the triangles (3 × u32 local
//! indices, in the whole mesh's order), nothing after. Every count is checked against the
//! file's size before anything is allocated from it.
//!
//! Chunks exist only for options whose tile tasks load a halo ([`super::halo::scope`]): for the
//! others each chunk would be a copy of the whole mesh.

use super::halo::{self, Scope, TileMesh};
use super::identity::{Identity, OptionsRecord};
use super::part::{read_header, write_header, Part};
use super::{plan, TileError, TileId};
use crate::bake::BakeOptions;
use crate::element::Frame;
use crate::mesh::Mesh;
use crate::progress::Progress;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 16] = b"OBSCURA-CHUNK-1\n";

/// The header of a chunk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChunkHeader {
    pub identity: Identity,
    pub options: OptionsRecord,
    pub tile: TileId,
    /// Vertices of the whole input.
    pub vertex_count: usize,
    /// The whole mesh's frame, as f64 bits (centre x, y, z and half the diagonal).
    pub frame_bits: [u64; 4],
    /// Local vertices and triangles in the chunk.
    pub vertices: usize,
    pub triangles: usize,
}

/// The file name of chunk `tile`: `tile-K-of-N.chunk`.
pub fn chunk_name(tile: TileId) -> String {
    format!("tile-{}-of-{}.chunk", tile.index, tile.count)
}

/// Cuts `mesh` into `n` chunks in `dir` (created if missing), each written atomically; returns
/// their paths in tile order. Refused ([`TileError::NeedsWholeMesh`]) for options whose tasks
/// load the whole mesh.
pub fn write_chunks(
    mesh: &Mesh,
    n: usize,
    options: &BakeOptions,
    identity: &Identity,
    dir: &Path,
) -> Result<Vec<PathBuf>, TileError> {
    TileId { index: 0, count: n }.check()?;
    options.validate()?;
    let Scope::Halo(reach) = halo::scope(options, mesh.scene_length()) else {
        return Err(needs_whole_mesh(options));
    };
    std::fs::create_dir_all(dir).map_err(TileError::io(dir))?;
    let assignment = plan::assign(&mesh.positions, n);
    let mut paths = Vec::with_capacity(n);
    for index in 0..n {
        let tile = TileId { index, count: n };
        let tm = halo::extract(mesh, &assignment, index, Some(reach));
        let path = dir.join(chunk_name(tile));
        crate::output::write_atomic(&path, |w| write_chunk(w, &tm, tile, options, identity))
            .map_err(TileError::io(&path))?;
        paths.push(path);
    }
    Ok(paths)
}

/// The refusal of chunks for options whose tasks load the whole mesh.
pub(super) fn needs_whole_mesh(options: &BakeOptions) -> TileError {
    TileError::NeedsWholeMesh(format!(
        "--method {} at range {} loads the whole mesh in every tile (see the docs: only rays \
         at a finite range have a smaller halo), so chunks would each copy it; bake tiles from \
         the input with `obscura bake INPUT --tile K/N` instead",
        options.kind(),
        options.range
    ))
}

/// Writes one chunk (the layout in the module docs).
pub(super) fn write_chunk(
    w: &mut impl Write,
    tm: &TileMesh,
    tile: TileId,
    options: &BakeOptions,
    identity: &Identity,
) -> std::io::Result<()> {
    let f = tm.frame;
    let header = ChunkHeader {
        identity: identity.clone(),
        options: OptionsRecord::of(options),
        tile,
        vertex_count: tm.vertex_count,
        frame_bits: [
            f.center[0].to_bits(),
            f.center[1].to_bits(),
            f.center[2].to_bits(),
            f.half.to_bits(),
        ],
        vertices: tm.global.len(),
        triangles: tm.mesh.triangles.len(),
    };
    write_header(w, MAGIC, &header)?;
    for ((p, &g), &r) in tm.mesh.positions.iter().zip(&tm.global).zip(&tm.receiver) {
        for c in p {
            w.write_all(&c.to_le_bytes())?;
        }
        w.write_all(&g.to_le_bytes())?;
        w.write_all(&[r as u8])?;
    }
    for t in &tm.mesh.triangles {
        for v in t {
            w.write_all(&v.to_le_bytes())?;
        }
    }
    Ok(())
}

/// A chunk read back: the tile mesh and what it was cut for.
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    pub header: ChunkHeader,
    pub tile_mesh: TileMesh,
}

impl Chunk {
    /// Reads and checks a chunk file.
    pub fn read(path: &Path) -> Result<Chunk, TileError> {
        let bytes = std::fs::read(path).map_err(TileError::io(path))?;
        Chunk::from_bytes(&bytes, path)
    }

    /// Parses a chunk's bytes; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Chunk, TileError> {
        let bad = TileError::bad_file(path);
        let (header, body): (ChunkHeader, _) = read_header(bytes, MAGIC, "chunk", &bad)?;
        let (nv, nt) = (header.vertices as u64, header.triangles as u64);
        let expected = nv
            .checked_mul(29)
            .zip(nt.checked_mul(12))
            .and_then(|(a, b)| a.checked_add(b));
        if expected != Some(body.len() as u64) {
            return Err(bad(format!(
                "{} bytes for {nv} vertices and {nt} triangles",
                body.len()
            )));
        }
        header.tile.check().map_err(|e| bad(e.to_string()))?;
        let (vb, tb) = body.split_at(29 * nv as usize);
        let mut positions = Vec::with_capacity(nv as usize);
        let mut global = Vec::with_capacity(nv as usize);
        let mut receiver = Vec::with_capacity(nv as usize);
        let f64_at = |b: &[u8], i: usize| f64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        for r in vb.chunks_exact(29) {
            positions.push([f64_at(r, 0), f64_at(r, 8), f64_at(r, 16)]);
            let g = u32::from_le_bytes(r[24..28].try_into().unwrap());
            if g as usize >= header.vertex_count || global.last().is_some_and(|&l| l >= g) {
                return Err(bad(
                    "vertex indices are not ascending within the vertex count".into(),
                ));
            }
            global.push(g);
            receiver.push(r[28] != 0);
        }
        let mut triangles = Vec::with_capacity(nt as usize);
        for t in tb.chunks_exact(12) {
            let v = |i: usize| u32::from_le_bytes(t[i..i + 4].try_into().unwrap());
            let t = [v(0), v(4), v(8)];
            if t.iter().any(|&v| v as u64 >= nv) {
                return Err(bad(format!("a triangle refers to vertex {t:?} of {nv}")));
            }
            triangles.push(t);
        }
        let fb = header.frame_bits.map(f64::from_bits);
        let frame = Frame {
            center: [fb[0], fb[1], fb[2]],
            half: fb[3],
        };
        let tile_mesh = TileMesh::new(
            frame,
            header.vertex_count,
            (positions, triangles),
            global,
            receiver,
        );
        Ok(Chunk { header, tile_mesh })
    }

    /// The options the chunk was cut for.
    pub fn options(&self) -> Result<BakeOptions, TileError> {
        self.header
            .options
            .options()
            .map_err(|e| TileError::Mismatch(e.to_string()))
    }

    /// Bakes the chunk with the options it was cut for: the tile's [`Part`].
    pub fn bake(&self, progress: Progress<'_>) -> Result<Part, TileError> {
        let options = self.options()?;
        super::bake_tile_mesh(
            &self.tile_mesh,
            super::TileTask {
                tile: self.header.tile,
                options: &options,
                identity: &self.header.identity,
                progress,
            },
        )
    }
}

/// Bakes a chunk file with the options it was cut for: the tile's [`Part`].
pub fn bake_chunk_file(path: &Path, progress: Progress<'_>) -> Result<Part, TileError> {
    Chunk::read(path)?.bake(progress)
}
