//! A binary PLY read from disk record by record, never whole: for callers that keep only part
//! of a mesh larger than memory (the chunking pre-pass, `crate::tiles::stream`).
//!
//! The same reader as a load ([`super::read_elements`], the same header checks and errors),
//! over a file read in 1 MiB blocks; elements a caller does not want are skipped (a block of
//! fixed-size records by a seek). Ascii PLY is not streamed: [`PlyStream::open`] says so and
//! the caller loads the file.

use super::header::{check_counts, header_error, parse_header, Encoding, Header};
use super::values::{Binary, Bytes};
use super::{read_elements, Role, Sink};
use crate::mesh::{LoadError, LoadErrorKind, LoadOptions};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// The longest header read (a header is a few hundred bytes; a longer one is refused).
const MAX_HEADER: u64 = 1 << 20;
const BLOCK: usize = 1 << 20;

/// A binary PLY file opened for streaming: its header, checked as a load checks it.
pub(crate) struct PlyStream {
    path: PathBuf,
    header: Header,
    roles: Vec<Role>,
    vertices: usize,
    options: LoadOptions,
}

impl PlyStream {
    /// Opens `path` and checks its header. `Ok(None)` for an ascii PLY (not streamed).
    pub(crate) fn open(path: &Path, options: &LoadOptions) -> Result<Option<PlyStream>, LoadError> {
        let io = |e: std::io::Error| LoadError::new(path, None, LoadErrorKind::Io(e.to_string()));
        let mut file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let mut head = Vec::new();
        (&mut file)
            .take(MAX_HEADER)
            .read_to_end(&mut head)
            .map_err(io)?;
        let header = parse_header(&head, path)?;
        if header.encoding == Encoding::Ascii {
            return Ok(None);
        }
        let roles = header
            .elements
            .iter()
            .map(|el| Role::of(el).map_err(|m| header_error(path, el.line, m)))
            .collect::<Result<Vec<_>, _>>()?;
        let data_len = len.saturating_sub(header.data_start as u64);
        check_counts(&header, &roles, data_len as usize, path, options)?;
        let vertices = header
            .elements
            .iter()
            .zip(&roles)
            .find(|(_, r)| matches!(r, Role::Vertex(_)))
            .map_or(0, |(el, _)| el.count as usize);
        Ok(Some(PlyStream {
            path: path.to_path_buf(),
            header,
            roles,
            vertices,
            options: *options,
        }))
    }

    /// Vertices in the file.
    pub(crate) fn vertex_count(&self) -> usize {
        self.vertices
    }

    /// The encoding, as a load's [`crate::mesh::LoadInfo::format`] names it.
    pub(crate) fn format(&self) -> String {
        format!("ply ({})", self.header.encoding.name())
    }

    /// Reads the file's records into `sink` (skipping the elements it does not want), from
    /// the start of the data.
    pub(crate) fn read(&self, sink: &mut impl Sink) -> Result<(), LoadError> {
        let path = self.path.as_path();
        let io = |e: std::io::Error| LoadError::new(path, None, LoadErrorKind::Io(e.to_string()));
        let mut file = File::open(path).map_err(io)?;
        file.seek(SeekFrom::Start(self.header.data_start as u64))
            .map_err(io)?;
        let mut r = Binary {
            bytes: Blocks {
                file,
                buf: vec![0; BLOCK],
                start: 0,
                end: 0,
                offset: self.header.data_start as u64,
            },
            record_start: self.header.data_start as u64,
            big_endian: self.header.encoding == Encoding::BinaryBe,
            path,
        };
        read_elements(
            &mut r,
            &self.header,
            &self.roles,
            sink,
            self.vertices,
            path,
            &self.options,
            &mut None,
        )
    }
}

/// A file read in blocks: the bytes of [`Binary`] values streamed.
struct Blocks {
    file: File,
    buf: Vec<u8>,
    /// `buf[start..end]` is what is read and not yet taken.
    start: usize,
    end: usize,
    /// The file offset of `buf[start]`.
    offset: u64,
}

fn io_error(e: std::io::Error) -> LoadErrorKind {
    LoadErrorKind::Io(e.to_string())
}

impl Blocks {
    /// At least `n` (≤ [`BLOCK`]) bytes in the buffer, or [`LoadErrorKind::Truncated`]: what
    /// is left moves to the front and the file is read after it (once a block).
    #[cold]
    fn fill(&mut self, n: usize) -> Result<(), LoadErrorKind> {
        self.buf.copy_within(self.start..self.end, 0);
        self.end -= self.start;
        self.start = 0;
        while self.end < n {
            let got = self
                .file
                .read(&mut self.buf[self.end..])
                .map_err(io_error)?;
            if got == 0 {
                return Err(LoadErrorKind::Truncated);
            }
            self.end += got;
        }
        Ok(())
    }
}

impl Bytes for Blocks {
    #[inline]
    fn offset(&self) -> u64 {
        self.offset
    }

    #[inline]
    fn read(&mut self, out: &mut [u8]) -> Result<(), LoadErrorKind> {
        if self.end - self.start < out.len() {
            self.fill(out.len())?;
        }
        out.copy_from_slice(&self.buf[self.start..self.start + out.len()]);
        self.start += out.len();
        self.offset += out.len() as u64;
        Ok(())
    }

    /// Within the buffer, or by a seek past it.
    fn advance(&mut self, n: u64) -> Result<(), LoadErrorKind> {
        let here = (self.end - self.start) as u64;
        if n <= here {
            self.start += n as usize;
            self.offset += n;
            return Ok(());
        }
        let file_len = self.file.metadata().map_err(io_error)?.len();
        if self.offset.saturating_add(n) > file_len {
            return Err(LoadErrorKind::Truncated);
        }
        self.file
            .seek(SeekFrom::Start(self.offset + n))
            .map_err(io_error)?;
        self.offset += n;
        self.start = 0;
        self.end = 0;
        Ok(())
    }
}
