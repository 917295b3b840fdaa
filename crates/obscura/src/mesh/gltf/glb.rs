//! The GLB container: its 12-byte header and its walk of chunks, and the loader's reading of
//! it into a JSON chunk and an optional BIN chunk.
//!
//! Implements the binary glTF layout of the Khronos glTF 2.0 specification (§4.4): the header
//! (magic `glTF`, version, total length, §4.4.2) and the chunks (length, type, data, §4.4.3).
//! The loader is lenient where the specification allows it or writers commonly err (unknown
//! chunk types skipped, bytes after the announced length ignored); the strict checks of the
//! files we write (`output::gltf::validate`) run over the same walk of [`chunks`].

use super::error;
use crate::mesh::{LoadError, LoadErrorKind, Location};
use std::path::Path;

/// The first four bytes of every GLB file.
pub(crate) const MAGIC: &[u8; 4] = b"glTF";
/// Chunk type of the JSON chunk (`JSON` in ASCII, little-endian).
pub(crate) const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type of the binary buffer chunk (`BIN\0`).
pub(crate) const CHUNK_BIN: u32 = 0x004E_4942;

/// The little-endian `u32` at `offset`, if the bytes hold one there.
pub(crate) fn read_u32(bytes: &[u8], offset: usize) -> Option<u32> {
    let b = bytes.get(offset..offset.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The header's version and announced total length; `None` when the file is shorter than the
/// 12-byte header. The magic is the caller's to check.
pub(crate) fn header(bytes: &[u8]) -> Option<(u32, u32)> {
    Some((read_u32(bytes, 4)?, read_u32(bytes, 8)?))
}

/// One chunk: its type and its data.
pub(crate) struct Chunk<'a> {
    pub(crate) kind: u32,
    pub(crate) data: &'a [u8],
}

/// Why the walk of chunks stopped early: at the chunk header starting at this offset, the
/// header itself or the data it announces runs past the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ChunkError {
    HeaderTruncated(usize),
    DataTruncated(usize),
}

/// The chunks of `container` (a GLB file, or its first `length` bytes) from byte 12 to its end,
/// in order; the walk ends after the first [`ChunkError`].
pub(crate) fn chunks(container: &[u8]) -> Chunks<'_> {
    Chunks {
        bytes: container,
        offset: 12,
        failed: false,
    }
}

/// See [`chunks`].
pub(crate) struct Chunks<'a> {
    bytes: &'a [u8],
    offset: usize,
    failed: bool,
}

impl<'a> Iterator for Chunks<'a> {
    type Item = Result<Chunk<'a>, ChunkError>;

    fn next(&mut self) -> Option<Self::Item> {
        let offset = self.offset;
        if self.failed || offset >= self.bytes.len() {
            return None;
        }
        let bytes = self.bytes;
        match chunk_at(offset, bytes.len(), |o| read_u32(bytes, o)) {
            Ok(header) => {
                self.offset = header.data.end;
                Some(Ok(Chunk {
                    kind: header.kind,
                    data: &bytes[header.data],
                }))
            }
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}

/// A chunk's header: its type and where its data lies.
pub(crate) struct ChunkHeader {
    pub(crate) kind: u32,
    pub(crate) data: std::ops::Range<usize>,
}

/// The chunk whose header starts at `offset` of a container of `len` bytes, read by `u32_at`
/// (`None` past the end): the one walk of [`chunks`] and [`split_ranges`].
fn chunk_at(
    offset: usize,
    len: usize,
    mut u32_at: impl FnMut(usize) -> Option<u32>,
) -> Result<ChunkHeader, ChunkError> {
    let (Some(length), Some(kind)) = (u32_at(offset), u32_at(offset + 4)) else {
        return Err(ChunkError::HeaderTruncated(offset));
    };
    let start = offset + 8;
    match start.checked_add(length as usize) {
        Some(end) if end <= len => Ok(ChunkHeader {
            kind,
            data: start..end,
        }),
        _ => Err(ChunkError::DataTruncated(offset)),
    }
}

/// Splits a GLB file into its JSON chunk and its BIN chunk (if any). Chunks of unknown types
/// are skipped, as the specification requires; the first BIN chunk after the JSON is used.
pub(super) fn split<'a>(
    bytes: &'a [u8],
    path: &Path,
) -> Result<(&'a [u8], Option<&'a [u8]>), LoadError> {
    let prefix = &bytes[..bytes.len().min(4)];
    let (json, bin) = split_ranges(bytes.len() as u64, prefix, |o| read_u32(bytes, o), path)?;
    let slice = |r: std::ops::Range<u64>| &bytes[r.start as usize..r.end as usize];
    Ok((slice(json), bin.map(slice)))
}

/// [`split`] over a container of `len` bytes that is not in memory (a file read by the
/// caller): `prefix` is its first four bytes (fewer if it is shorter), `u32_at(offset)` the
/// little-endian `u32` at `offset` (`None` past the end). Answers where the JSON and BIN chunks'
/// data lie, with [`split`]'s checks and errors; only the 12-byte header and the 8-byte chunk
/// headers are read.
pub(crate) fn split_ranges(
    len: u64,
    prefix: &[u8],
    mut u32_at: impl FnMut(usize) -> Option<u32>,
    path: &Path,
) -> Result<ChunkRanges, LoadError> {
    let at = |offset: usize| Some(Location::Byte(offset as u64));
    if len == 0 {
        return Err(error(path, None, LoadErrorKind::Empty));
    }
    if !prefix.starts_with(MAGIC) {
        if MAGIC.starts_with(prefix) {
            return Err(error(path, at(0), LoadErrorKind::Truncated));
        }
        return Err(error(
            path,
            at(0),
            LoadErrorKind::WrongFormat(
                "the file does not start with the GLB magic \"glTF\"".into(),
            ),
        ));
    }
    let (Some(version), Some(length)) = (u32_at(4), u32_at(8)) else {
        return Err(error(path, at(4), LoadErrorKind::Truncated));
    };
    if version != 2 {
        return Err(error(
            path,
            at(4),
            LoadErrorKind::WrongFormat(format!("GLB version {version}; only version 2 is read")),
        ));
    }
    let length = length as usize;
    if length < 12 {
        return Err(error(
            path,
            at(8),
            LoadErrorKind::WrongFormat(format!("GLB length {length} is smaller than its header")),
        ));
    }
    // Bytes after the announced length are not part of the container; fewer bytes are.
    if length as u64 > len {
        return Err(error(path, at(8), LoadErrorKind::Truncated));
    }
    let within = |o: usize| o.checked_add(4).is_some_and(|end| end <= length);

    let mut json = None;
    let mut bin = None;
    let mut offset = 12;
    while offset < length {
        let chunk = chunk_at(offset, length, |o| if within(o) { u32_at(o) } else { None })
            .map_err(|_| error(path, at(offset), LoadErrorKind::Truncated))?;
        match (json.is_some(), chunk.kind) {
            (false, CHUNK_JSON) => json = Some(chunk.data.clone()),
            (false, _) => {
                return Err(error(
                    path,
                    at(offset),
                    LoadErrorKind::WrongFormat("the first GLB chunk is not JSON".into()),
                ))
            }
            (true, CHUNK_BIN) if bin.is_none() => bin = Some(chunk.data.clone()),
            (true, _) => {}
        }
        offset = chunk.data.end;
    }
    let range = |r: std::ops::Range<usize>| r.start as u64..r.end as u64;
    match json {
        Some(json) => Ok((range(json), bin.map(range))),
        None => Err(error(path, at(12), LoadErrorKind::Truncated)),
    }
}

/// Where a GLB's JSON chunk's data lies, and its BIN chunk's if it has one (byte ranges of
/// the file).
pub(crate) type ChunkRanges = (std::ops::Range<u64>, Option<std::ops::Range<u64>>);
