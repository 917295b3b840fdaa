//! A Wavefront OBJ read from disk line by line, never whole: for callers that keep only part of
//! a mesh larger than memory (the chunking pre-pass, `crate::tiles::stream`).
//!
//! The same per-line parser as a load ([`super::parse`]: [`super::statement`],
//! [`super::vertex`], [`super::corner`], ...), in two passes over a buffered reader so that
//! neither holds the file: [`ObjStream::read_vertices`] reads the `v` statements (the
//! positions, bit for bit those of a load), [`ObjStream::read_faces`] the `f` statements,
//! resolved as a load resolves them (negative indices against the vertices read so far,
//! forward references against the file's vertex count) and handed to the sink as the polygons
//! a load pushes. Texture coordinates are not read (the chunks do not hold them).
//!
//! A file a load refuses is refused with the same error when it has one fault. With several,
//! the first reported may differ: pass 1 checks the `v` statements before pass 2 checks any
//! `f` statement, and a forward reference is checked on its line rather than after the file.

use super::{corner, face_size, in_range, statement, triangle_limit, vertex};
use crate::mesh::ply::Sink;
use crate::mesh::{LoadError, LoadErrorKind, LoadOptions, Location};
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// An OBJ file opened for streaming.
pub(crate) struct ObjStream {
    path: PathBuf,
    options: LoadOptions,
}

impl ObjStream {
    /// Opens `path` (checks that it can be read).
    pub(crate) fn open(path: &Path, options: &LoadOptions) -> Result<ObjStream, LoadError> {
        File::open(path).map_err(|e| io_error(path, e))?;
        Ok(ObjStream {
            path: path.to_path_buf(),
            options: *options,
        })
    }

    /// Pass 1: each `v` statement's position to `sink.vertex(k, p)`, `k` in file order.
    /// Returns the vertex count. Errors as a load's for a bad `v` statement, too many vertices
    /// or a file without any statement ([`LoadErrorKind::Empty`]).
    pub(crate) fn read_vertices(&self, sink: &mut impl Sink) -> Result<usize, LoadError> {
        let mut read = 0usize;
        let mut saw_statement = false;
        self.lines(|line_no, raw| {
            let Some((keyword, mut tokens)) = statement(raw) else {
                return Ok(());
            };
            saw_statement = true;
            if keyword == b"v" {
                let p =
                    vertex(&mut tokens, read, &self.options).map_err(|k| self.error(line_no, k))?;
                sink.vertex(read, p);
                read += 1;
            }
            Ok(())
        })?;
        if !saw_statement {
            return Err(LoadError::new(&self.path, None, LoadErrorKind::Empty));
        }
        Ok(read)
    }

    /// Pass 2: each `f` statement, resolved against the `vertices` that pass 1 counted, to
    /// `sink.polygon` as a load pushes it (the sink fan-triangulates it and drops degenerate
    /// triangles). Errors as a load's for a bad corner, a face of fewer than three corners, an
    /// index out of range and too many triangles (by `sink.triangle_count()`).
    pub(crate) fn read_faces(
        &self,
        vertices: usize,
        sink: &mut impl Sink,
    ) -> Result<(), LoadError> {
        let mut read = 0usize;
        let mut corners: Vec<i64> = Vec::new();
        let mut poly: Vec<u32> = Vec::new();
        self.lines(|line_no, raw| {
            let Some((keyword, tokens)) = statement(raw) else {
                return Ok(());
            };
            match keyword {
                b"v" => read += 1,
                b"f" | b"fo" => {
                    let error = |k| self.error(line_no, k);
                    // The checks in a load's order: every corner, the size, the range.
                    corners.clear();
                    for tok in tokens {
                        // Texture coordinates are not kept: no `vt` counted.
                        corners.push(corner(tok, read, 0).map_err(error)?.0);
                    }
                    face_size(corners.len()).map_err(error)?;
                    poly.clear();
                    for &c in &corners {
                        poly.push(in_range(c, vertices).map_err(error)?);
                    }
                    triangle_limit(sink.triangle_count(), poly.len(), &self.options)
                        .map_err(error)?;
                    sink.polygon(&poly);
                }
                _ => {}
            }
            Ok(())
        })
    }

    /// Calls `f(line number, line without its '\n')` for each line of the file, in order.
    fn lines(
        &self,
        mut f: impl FnMut(usize, &[u8]) -> Result<(), LoadError>,
    ) -> Result<(), LoadError> {
        let file = File::open(&self.path).map_err(|e| io_error(&self.path, e))?;
        let mut reader = BufReader::with_capacity(1 << 20, file);
        let mut line = Vec::new();
        let mut line_no = 0usize;
        loop {
            line.clear();
            let got = reader
                .read_until(b'\n', &mut line)
                .map_err(|e| io_error(&self.path, e))?;
            if got == 0 {
                return Ok(());
            }
            line_no += 1;
            let raw = line.strip_suffix(b"\n").unwrap_or(&line);
            f(line_no, raw)?;
        }
    }

    fn error(&self, line: usize, kind: LoadErrorKind) -> LoadError {
        LoadError::new(&self.path, Some(Location::Line(line)), kind)
    }
}

fn io_error(path: &Path, e: std::io::Error) -> LoadError {
    LoadError::new(path, None, LoadErrorKind::Io(e.to_string()))
}
