//! Part files: the values one tile task computed, with what decides whether they join others.
//!
//! Layout (little-endian): the 16 bytes `OBSCURA-PART-v1\n`, a u32 byte length and that many
//! bytes of JSON ([`PartHeader`]), then `count` u32 vertex indices (ascending) and `count` f32
//! values (NaN for a vertex without an element), nothing after. Readers check every length
//! against the bytes there before allocating.

use super::identity::{Identity, OptionsRecord};
use super::{TileError, TileId};
use serde::{Deserialize, Serialize};
use std::path::Path;

const MAGIC: &[u8; 16] = b"OBSCURA-PART-v1\n";

/// The header of a part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartHeader {
    pub identity: Identity,
    pub options: OptionsRecord,
    pub tile: TileId,
    /// Vertices of the whole input (the length of the merged result).
    pub vertex_count: usize,
    /// Vertices in this part.
    pub count: usize,
    pub stats: PartStats,
}

/// What a tile task did (summed by the merge into the report's counts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PartStats {
    /// Receivers of the tile with an element (the values that are not NaN).
    pub elements: usize,
    /// Triangles and vertices the task loaded (the tile and its halo; everything for the
    /// methods that need the whole mesh).
    pub loaded_triangles: usize,
    pub loaded_vertices: usize,
    /// The cutoff in mesh units (`None`: none) and the scene length L.
    pub range: Option<f64>,
    pub scene_length: f64,
    pub pairs_evaluated: u64,
    pub nodes_visited: u64,
    pub nodes_culled_range: u64,
    pub nodes_culled_hemisphere: u64,
    pub nodes_aggregated: u64,
    pub rays_traced: u64,
    pub vertices_skipped_open: u64,
    /// Rays: the most rays a receiver of the tile traced (absent for the other methods and in
    /// files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_rays_per_receiver: Option<u32>,
    pub build_seconds: f64,
    pub solve_seconds: f64,
}

/// One tile's values.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub header: PartHeader,
    /// Input vertex indices, ascending.
    pub vertices: Vec<u32>,
    /// One value per entry of `vertices`.
    pub values: Vec<f32>,
}

impl Part {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(4096 + 8 * self.vertices.len());
        write_header(&mut out, MAGIC, &self.header).expect("a Vec takes every write");
        for v in &self.vertices {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in &self.values {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// Parses a part's bytes; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Part, TileError> {
        let bad = TileError::bad_file(path);
        let (header, body): (PartHeader, _) = read_header(bytes, MAGIC, "part", &bad)?;
        let n = header.count;
        if body.len() as u64 != 8 * n as u64 {
            return Err(bad(format!(
                "{} bytes of values for {n} vertices (expected {})",
                body.len(),
                8 * n as u64
            )));
        }
        let (ids, vals) = body.split_at(4 * n);
        let vertices: Vec<u32> = ids
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let values = vals
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        if header.tile.count == 0 || header.tile.index >= header.tile.count {
            return Err(bad(format!("bad tile {}", header.tile)));
        }
        if vertices.windows(2).any(|w| w[0] >= w[1])
            || vertices
                .last()
                .is_some_and(|&v| v as usize >= header.vertex_count)
        {
            return Err(bad(
                "vertex indices are not ascending within the vertex count".into(),
            ));
        }
        Ok(Part {
            header,
            vertices,
            values,
        })
    }

    /// Reads a part file.
    pub fn read(path: &Path) -> Result<Part, TileError> {
        let bytes = std::fs::read(path).map_err(TileError::io(path))?;
        Part::from_bytes(&bytes, path)
    }

    /// Writes a part file atomically (never half-written).
    pub fn write(&self, path: &Path) -> Result<(), TileError> {
        let bytes = self.to_bytes();
        crate::output::write_atomic(path, |w| std::io::Write::write_all(w, &bytes))
            .map_err(TileError::io(path))
    }
}

/// Writes the head of a part or chunk file (the layouts in the module docs): `magic`, the
/// JSON of `header` and before it its length as a little-endian u32.
pub(super) fn write_header(
    w: &mut impl std::io::Write,
    magic: &[u8; 16],
    header: &impl Serialize,
) -> std::io::Result<()> {
    let json = serde_json::to_vec(header).expect("a header always serializes");
    w.write_all(magic)?;
    w.write_all(&(json.len() as u32).to_le_bytes())?;
    w.write_all(&json)
}

/// The header of a part or chunk file written by [`write_header`] and the bytes after it;
/// errors through `bad`, naming the file a `kind` file when the magic is not `magic`.
pub(super) fn read_header<'b, H: serde::de::DeserializeOwned>(
    bytes: &'b [u8],
    magic: &[u8; 16],
    kind: &str,
    bad: &impl Fn(String) -> TileError,
) -> Result<(H, &'b [u8]), TileError> {
    let rest = bytes
        .strip_prefix(magic.as_slice())
        .ok_or_else(|| bad(format!("not an obscura {kind} file (bad magic)")))?;
    let (len, rest) = take_u32(rest).ok_or_else(|| bad("truncated header".into()))?;
    if rest.len() < len as usize {
        return Err(bad("truncated header".into()));
    }
    let (json, body) = rest.split_at(len as usize);
    let header = serde_json::from_slice(json).map_err(|e| bad(format!("bad header: {e}")))?;
    Ok((header, body))
}

/// A little-endian u32 and the rest.
fn take_u32(b: &[u8]) -> Option<(u32, &[u8])> {
    let (head, rest) = b.split_first_chunk::<4>()?;
    Some((u32::from_le_bytes(*head), rest))
}
