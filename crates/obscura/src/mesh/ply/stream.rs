//! A binary PLY read from disk record by record, never whole: for callers that keep only part
//! of a mesh larger than memory (the chunking pre-pass, `crate::tiles::stream`).
//!
//! The same reader as a load ([`super::read_elements`], the same header checks and errors),
//! over a file read in 1 MiB blocks; elements a caller does not want are skipped (a block of
//! fixed-size records by a seek). Ascii PLY is not streamed: [`PlyStream::open`] says so and
//! the caller loads the file.

use super::header::{check_counts, header_error, parse_header, Element, Encoding, Header};
use super::header::{PropertyType, Scalar};
use super::values::Values;
use super::{read_elements, Role, Sink};
use crate::mesh::{LoadError, LoadErrorKind, LoadOptions, Location};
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
        let mut r = Stream {
            file,
            buf: vec![0; BLOCK],
            start: 0,
            end: 0,
            offset: self.header.data_start as u64,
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

/// Binary values from a file, read in blocks.
struct Stream<'a> {
    file: File,
    buf: Vec<u8>,
    /// `buf[start..end]` is what is read and not yet taken.
    start: usize,
    end: usize,
    /// The file offset of `buf[start]`.
    offset: u64,
    record_start: u64,
    big_endian: bool,
    path: &'a Path,
}

impl Stream<'_> {
    /// At least `n` (≤ [`BLOCK`]) bytes in the buffer, or [`LoadErrorKind::Truncated`].
    fn fill(&mut self, n: usize) -> Result<(), LoadError> {
        if self.end - self.start >= n {
            return Ok(());
        }
        self.buf.copy_within(self.start..self.end, 0);
        self.end -= self.start;
        self.start = 0;
        while self.end < n {
            let got = self
                .file
                .read(&mut self.buf[self.end..])
                .map_err(|e| self.error(LoadErrorKind::Io(e.to_string())))?;
            if got == 0 {
                return Err(self.error(LoadErrorKind::Truncated));
            }
            self.end += got;
        }
        Ok(())
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], LoadError> {
        self.fill(N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(&self.buf[self.start..self.start + N]);
        self.start += N;
        self.offset += N as u64;
        if self.big_endian {
            a.reverse();
        }
        Ok(a)
    }

    /// Moves `n` bytes on (by a seek past the buffer).
    fn advance(&mut self, n: u64) -> Result<(), LoadError> {
        let here = (self.end - self.start) as u64;
        if n <= here {
            self.start += n as usize;
            self.offset += n;
            return Ok(());
        }
        let file_len = self
            .file
            .metadata()
            .map_err(|e| self.error(LoadErrorKind::Io(e.to_string())))?
            .len();
        if self.offset.saturating_add(n) > file_len {
            return Err(self.error(LoadErrorKind::Truncated));
        }
        self.offset += n;
        self.start = 0;
        self.end = 0;
        self.file
            .seek(SeekFrom::Start(self.offset))
            .map_err(|e| self.error(LoadErrorKind::Io(e.to_string())))?;
        Ok(())
    }
}

impl Values for Stream<'_> {
    fn begin_record(&mut self) -> Result<(), LoadError> {
        self.record_start = self.offset;
        Ok(())
    }

    fn end_record(&mut self) -> Result<(), LoadError> {
        Ok(())
    }

    fn float(&mut self, t: Scalar) -> Result<f64, LoadError> {
        Ok(match t {
            Scalar::F32 => f64::from(f32::from_bits(u32::from_le_bytes(self.take()?))),
            Scalar::F64 => f64::from_bits(u64::from_le_bytes(self.take()?)),
            _ => self.int(t)? as f64,
        })
    }

    fn int(&mut self, t: Scalar) -> Result<i64, LoadError> {
        Ok(match t {
            Scalar::I8 => i64::from(self.take::<1>()?[0] as i8),
            Scalar::U8 => i64::from(self.take::<1>()?[0]),
            Scalar::I16 => i64::from(i16::from_le_bytes(self.take()?)),
            Scalar::U16 => i64::from(u16::from_le_bytes(self.take()?)),
            Scalar::I32 => i64::from(i32::from_le_bytes(self.take()?)),
            Scalar::U32 => i64::from(u32::from_le_bytes(self.take()?)),
            Scalar::F32 | Scalar::F64 => {
                // The header check makes every list count and index an integer type.
                debug_assert!(false, "int() of a float type");
                self.float(t)? as i64
            }
        })
    }

    fn skip(&mut self, t: Scalar, n: u64) -> Result<(), LoadError> {
        self.advance(n.saturating_mul(t.size() as u64))
    }

    /// A block of fixed-size records by one seek; records with lists one by one.
    fn skip_element(&mut self, el: &Element) -> Result<(), LoadError> {
        let fixed: Option<u64> = el
            .properties
            .iter()
            .map(|p| match p.ty {
                PropertyType::Scalar(s) => Some(s.size() as u64),
                PropertyType::List { .. } => None,
            })
            .sum();
        match fixed {
            Some(size) => self.advance(size.saturating_mul(el.count)),
            None => {
                for _ in 0..el.count {
                    self.begin_record()?;
                    for prop in &el.properties {
                        self.skip_property(prop.ty)?;
                    }
                }
                Ok(())
            }
        }
    }

    fn record_location(&self) -> Location {
        Location::Byte(self.record_start)
    }

    fn error(&self, kind: LoadErrorKind) -> LoadError {
        LoadError::new(self.path, Some(Location::Byte(self.offset)), kind)
    }
}
