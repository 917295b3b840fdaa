//! PLY property values: ascii tokens (one record per line) or binary numbers (little- or
//! big-endian), behind one trait, each error carrying the line or byte where it happened.
//!
//! Implements the data section of version 1.0 of the format (Greg Turk, "The PLY Polygon File
//! Format", 1994).

use super::header::{Element, PropertyType, Scalar};
use crate::mesh::{LoadError, LoadErrorKind, Location};
use std::path::Path;

/// A source of property values: ascii tokens or binary numbers. Errors carry the reader's
/// location (line or byte).
pub(super) trait Values {
    /// Moves to the next record (ascii: the next non-blank line).
    fn begin_record(&mut self) -> Result<(), LoadError>;
    /// Checks the record has no values left (ascii).
    fn end_record(&mut self) -> Result<(), LoadError>;
    /// Reads one value of type `t` as a float.
    fn float(&mut self, t: Scalar) -> Result<f64, LoadError>;
    /// Reads one value of integer type `t`.
    fn int(&mut self, t: Scalar) -> Result<i64, LoadError>;
    /// Skips `n` values of type `t`.
    fn skip(&mut self, t: Scalar, n: u64) -> Result<(), LoadError>;
    /// Where the current record starts.
    fn record_location(&self) -> Location;
    /// An error at the reader's current position.
    fn error(&self, kind: LoadErrorKind) -> LoadError;

    /// Reads a list count: an integer that must not be negative.
    fn list_len(&mut self, t: Scalar) -> Result<u64, LoadError> {
        let n = self.int(t)?;
        u64::try_from(n)
            .map_err(|_| self.error(LoadErrorKind::Syntax(format!("negative list length {n}"))))
    }

    /// Skips every record of `el`.
    fn skip_element(&mut self, el: &Element) -> Result<(), LoadError> {
        for _ in 0..el.count {
            self.begin_record()?;
            for prop in &el.properties {
                self.skip_property(prop.ty)?;
            }
            self.end_record()?;
        }
        Ok(())
    }

    /// Skips one property value (a scalar or a whole list).
    fn skip_property(&mut self, ty: PropertyType) -> Result<(), LoadError> {
        match ty {
            PropertyType::Scalar(s) => self.skip(s, 1),
            PropertyType::List { count, item } => {
                let n = self.list_len(count)?;
                self.skip(item, n)
            }
        }
    }
}

/// Where binary values are read from: the file's bytes in memory ([`InMemory`]), or the file
/// itself read in blocks (`super::stream`). Errors leave the position where it was.
pub(super) trait Bytes {
    /// The file offset of the next byte.
    fn offset(&self) -> u64;
    /// Fills `out` with the next bytes and moves past them ([`LoadErrorKind::Truncated`] at
    /// the end of the file).
    fn read(&mut self, out: &mut [u8]) -> Result<(), LoadErrorKind>;
    /// Moves `n` bytes on ([`LoadErrorKind::Truncated`] past the end of the file).
    fn advance(&mut self, n: u64) -> Result<(), LoadErrorKind>;
}

/// The data section of a file read whole.
pub(super) struct InMemory<'a> {
    pub(super) data: &'a [u8],
    pub(super) pos: usize,
    /// File offset of `data[0]`, for error locations.
    pub(super) base: usize,
}

impl Bytes for InMemory<'_> {
    #[inline]
    fn offset(&self) -> u64 {
        (self.base + self.pos) as u64
    }

    #[inline]
    fn read(&mut self, out: &mut [u8]) -> Result<(), LoadErrorKind> {
        let s = self
            .data
            .get(self.pos..self.pos.saturating_add(out.len()))
            .ok_or(LoadErrorKind::Truncated)?;
        out.copy_from_slice(s);
        self.pos += out.len();
        Ok(())
    }

    fn advance(&mut self, n: u64) -> Result<(), LoadErrorKind> {
        if n > (self.data.len() - self.pos) as u64 {
            return Err(LoadErrorKind::Truncated);
        }
        self.pos += n as usize;
        Ok(())
    }
}

/// Binary values, little- or big-endian, from either source of [`Bytes`].
pub(super) struct Binary<'a, B> {
    pub(super) bytes: B,
    /// File offset of the current record.
    pub(super) record_start: u64,
    pub(super) big_endian: bool,
    pub(super) path: &'a Path,
}

impl<B: Bytes> Binary<'_, B> {
    /// Moves `n` bytes on.
    fn advance(&mut self, n: u64) -> Result<(), LoadError> {
        self.bytes.advance(n).map_err(|k| self.error(k))
    }

    /// The next `N` bytes in little-endian order (reversed when the file is big-endian).
    #[inline]
    fn take<const N: usize>(&mut self) -> Result<[u8; N], LoadError> {
        let mut b = [0u8; N];
        self.bytes.read(&mut b).map_err(|k| self.error(k))?;
        if self.big_endian {
            b.reverse();
        }
        Ok(b)
    }
}

impl<B: Bytes> Values for Binary<'_, B> {
    fn begin_record(&mut self) -> Result<(), LoadError> {
        self.record_start = self.bytes.offset();
        Ok(())
    }

    fn end_record(&mut self) -> Result<(), LoadError> {
        Ok(())
    }

    fn float(&mut self, t: Scalar) -> Result<f64, LoadError> {
        Ok(match t {
            Scalar::F32 => f64::from(f32::from_le_bytes(self.take()?)),
            Scalar::F64 => f64::from_le_bytes(self.take()?),
            _ => self.int(t)? as f64,
        })
    }

    fn int(&mut self, t: Scalar) -> Result<i64, LoadError> {
        Ok(match t {
            Scalar::I8 => i64::from(i8::from_le_bytes(self.take()?)),
            Scalar::U8 => i64::from(u8::from_le_bytes(self.take()?)),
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

    /// A block of fixed-size records in one step (for a file, one seek); records with lists
    /// one by one.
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
        LoadError::new(self.path, Some(Location::Byte(self.bytes.offset())), kind)
    }
}

/// Ascii values: whitespace-separated tokens, one record per line.
pub(super) struct Ascii<'a> {
    /// The bytes after the current line.
    pub(super) rest: &'a [u8],
    /// What is left of the current line.
    pub(super) line: &'a [u8],
    /// 1-based number of the current line in the file.
    pub(super) line_no: usize,
    pub(super) path: &'a Path,
}

impl<'a> Ascii<'a> {
    fn token(&mut self) -> Result<&'a [u8], LoadError> {
        let line = self.line;
        let start = line
            .iter()
            .position(|b| !b.is_ascii_whitespace())
            .ok_or_else(|| {
                self.error(LoadErrorKind::Syntax(
                    "fewer values on the line than the header declares".into(),
                ))
            })?;
        let rest = line.get(start..).unwrap_or(&[]);
        let end = rest
            .iter()
            .position(|b| b.is_ascii_whitespace())
            .unwrap_or(rest.len());
        let (tok, after) = rest.split_at(end);
        self.line = after;
        Ok(tok)
    }

    /// The next token as a `V`; the error names the token and the PLY type `t`.
    fn value<V: std::str::FromStr>(&mut self, t: Scalar) -> Result<V, LoadError> {
        let tok = self.token()?;
        std::str::from_utf8(tok)
            .ok()
            .and_then(|s| s.parse::<V>().ok())
            .ok_or_else(|| {
                self.error(LoadErrorKind::Syntax(format!(
                    "cannot parse {:?} as a {t:?} value",
                    String::from_utf8_lossy(tok)
                )))
            })
    }
}

impl Values for Ascii<'_> {
    fn begin_record(&mut self) -> Result<(), LoadError> {
        loop {
            if self.rest.is_empty() {
                return Err(LoadError::new(
                    self.path,
                    Some(Location::Line(self.line_no + 1)),
                    LoadErrorKind::Truncated,
                ));
            }
            let (line, rest) = match self.rest.iter().position(|&b| b == b'\n') {
                Some(n) => self.rest.split_at(n + 1),
                None => (self.rest, &[][..]),
            };
            self.rest = rest;
            self.line = line;
            self.line_no += 1;
            if line.iter().any(|b| !b.is_ascii_whitespace()) {
                return Ok(());
            }
        }
    }

    fn end_record(&mut self) -> Result<(), LoadError> {
        if self.line.iter().any(|b| !b.is_ascii_whitespace()) {
            return Err(self.error(LoadErrorKind::Syntax(
                "more values on the line than the header declares".into(),
            )));
        }
        Ok(())
    }

    fn float(&mut self, t: Scalar) -> Result<f64, LoadError> {
        self.value::<f64>(t)
    }

    fn int(&mut self, t: Scalar) -> Result<i64, LoadError> {
        self.value::<i64>(t)
    }

    fn skip(&mut self, _t: Scalar, n: u64) -> Result<(), LoadError> {
        // Each iteration consumes a token or fails, so a huge `n` ends at the line's end.
        for _ in 0..n {
            self.token()?;
        }
        Ok(())
    }

    fn record_location(&self) -> Location {
        Location::Line(self.line_no)
    }

    fn error(&self, kind: LoadErrorKind) -> LoadError {
        LoadError::new(self.path, Some(Location::Line(self.line_no)), kind)
    }
}
