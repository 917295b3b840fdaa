//! Buffers: where each buffer's bytes come from and the checks on them — the GLB's BIN
//! chunk, base64 `data:` URIs, and relative file references confined to the input's folder —
//! loaded on first use and cut to `byteLength`.
//!
//! Implements, of the Khronos glTF 2.0 specification: buffers (§3.6.1) and URIs (§2.8), with
//! `data:` URIs as RFC 2397 defines them and base64 as RFC 4648 §4 (and, leniently, §5's
//! URL-safe alphabet) defines it, decoded by the `base64` crate. The strict form of the data
//! URIs we write is checked by `output::gltf::validate` with [`decode_base64_canonical`].

use super::document::Buffer;
use super::{at, error, syntax};
use crate::mesh::{LoadError, LoadErrorKind};
use base64::alphabet;
use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine as _;
use std::borrow::Cow;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Buffer bytes, loaded on first use (a file's image buffers are never read).
pub(super) struct Buffers<'a> {
    path: &'a Path,
    defs: &'a [Buffer],
    bin: Bin<'a>,
    loaded: Vec<Option<Data<'a>>>,
    /// Whether buffers in files (the BIN chunk, external files) stay there, read a range at a
    /// time ([`Buffers::range`]) instead of whole.
    in_files: bool,
    /// The last range read from a file.
    scratch: Vec<u8>,
    /// How many bytes of a buffer the accessor readers ask [`Buffers::range`] for at a time
    /// (a slice when the bytes are in memory, a read when they are in a file).
    pub(super) block: u64,
}

/// [`Buffers::block`]: 1 MiB.
const BLOCK: u64 = 1 << 20;

/// A GLB's BIN chunk: in memory, or where it lies in the input file.
enum Bin<'a> {
    None,
    Bytes(&'a [u8]),
    File(std::ops::Range<u64>),
}

/// A loaded buffer: its bytes, or (in files mode) the file and the range of it that holds
/// them.
enum Data<'a> {
    Bytes(Cow<'a, [u8]>),
    File {
        file: std::fs::File,
        /// Names the file in errors.
        name: PathBuf,
        start: u64,
        len: u64,
    },
}

impl<'a> Buffers<'a> {
    /// The buffers `defs` of the file at `path` (which names it in errors and whose folder
    /// holds external buffers), `bin` its GLB's BIN chunk.
    pub(super) fn new(path: &'a Path, defs: &'a [Buffer], bin: Option<&'a [u8]>) -> Self {
        Buffers {
            path,
            defs,
            bin: bin.map_or(Bin::None, Bin::Bytes),
            loaded: defs.iter().map(|_| None).collect(),
            in_files: false,
            scratch: Vec::new(),
            block: BLOCK,
        }
    }

    /// [`Buffers::new`] for a reader that never holds a whole buffer that is in a file: the
    /// BIN chunk stays where it is in the input (`bin`, a range of the file at `path`), and so
    /// do external buffer files; [`Buffers::range`] reads a piece at a time. `data:` URIs are
    /// decoded into memory (they are in the JSON text already).
    pub(super) fn in_files(
        path: &'a Path,
        defs: &'a [Buffer],
        bin: Option<std::ops::Range<u64>>,
    ) -> Self {
        Buffers {
            bin: bin.map_or(Bin::None, Bin::File),
            in_files: true,
            ..Buffers::new(path, defs, None)
        }
    }

    /// [`Buffers::new`], with the bytes of some buffers given already (`loaded[b]`, exactly
    /// `byteLength` of them; `None`: loaded on first use as [`Buffers::new`] loads them).
    pub(super) fn preloaded(
        path: &'a Path,
        defs: &'a [Buffer],
        bin: Option<&'a [u8]>,
        loaded: Vec<Option<Vec<u8>>>,
    ) -> Self {
        let mut loaded: Vec<Option<Data<'a>>> = loaded
            .into_iter()
            .map(|b| b.map(|b| Data::Bytes(Cow::Owned(b))))
            .collect();
        loaded.resize_with(defs.len(), || None);
        loaded.truncate(defs.len());
        Buffers {
            loaded,
            ..Buffers::new(path, defs, bin)
        }
    }

    /// Buffer `b`'s bytes, exactly `byteLength` of them (read whole from its file if it is
    /// kept in one).
    pub(super) fn get(&mut self, b: usize) -> Result<&[u8], LoadError> {
        self.load(b)?;
        let path = self.path;
        let slot = self.loaded.get_mut(b).and_then(Option::as_mut);
        if let Some(Data::File { len, .. }) = slot {
            let len = *len;
            self.range(b, 0, len)?;
            let whole = std::mem::take(&mut self.scratch);
            self.loaded[b] = Some(Data::Bytes(Cow::Owned(whole)));
        }
        match self.loaded.get(b) {
            Some(Some(Data::Bytes(data))) => Ok(data),
            _ => {
                debug_assert!(false, "buffer cache out of step with the buffer list");
                Err(error(path, at("buffer", b), LoadErrorKind::Truncated))
            }
        }
    }

    /// Buffer `b`'s length: its `byteLength`, once its bytes are found to be there.
    pub(super) fn len(&mut self, b: usize) -> Result<u64, LoadError> {
        self.load(b)?;
        Ok(match self.loaded.get(b) {
            Some(Some(Data::Bytes(data))) => data.len() as u64,
            Some(Some(Data::File { len, .. })) => *len,
            _ => 0,
        })
    }

    /// `len` bytes of buffer `b` from `start` (a range inside its length: checked by the
    /// caller, refused as truncated otherwise); read from the file when it is kept in one.
    pub(super) fn range(&mut self, b: usize, start: u64, len: u64) -> Result<&[u8], LoadError> {
        self.load(b)?;
        let path = self.path;
        let truncated = || error(path, at("buffer", b), LoadErrorKind::Truncated);
        let end = start.checked_add(len).ok_or_else(truncated)?;
        match self.loaded.get(b) {
            Some(Some(Data::Bytes(data))) => usize::try_from(end)
                .ok()
                .and_then(|end| data.get(start as usize..end))
                .ok_or_else(truncated),
            Some(Some(Data::File {
                file,
                name,
                start: base,
                len: whole,
            })) => {
                if end > *whole {
                    return Err(truncated());
                }
                let n = usize::try_from(len).map_err(|_| truncated())?;
                self.scratch.resize(n, 0);
                let io = |e: std::io::Error| {
                    if e.kind() == std::io::ErrorKind::UnexpectedEof {
                        truncated()
                    } else {
                        let kind = LoadErrorKind::Io(format!("{}: {e}", name.display()));
                        error(path, at("buffer", b), kind)
                    }
                };
                let mut reader = file;
                reader.seek(SeekFrom::Start(base + start)).map_err(io)?;
                reader.read_exact(&mut self.scratch).map_err(io)?;
                Ok(&self.scratch)
            }
            _ => Err(truncated()),
        }
    }

    /// Finds buffer `b`'s bytes (on first use) and checks that there are `byteLength` of them.
    fn load(&mut self, b: usize) -> Result<(), LoadError> {
        let path = self.path;
        let Some(def) = self.defs.get(b) else {
            return Err(syntax(
                path,
                at("buffer", b),
                format!(
                    "buffer {b} does not exist (the file has {} buffers)",
                    self.defs.len()
                ),
            ));
        };
        if !matches!(self.loaded.get(b), Some(None)) {
            return Ok(());
        }
        let here = |k| error(path, at("buffer", b), k);
        let data = match (&def.uri, &self.bin) {
            (None, Bin::Bytes(bin)) if b == 0 => Data::Bytes(Cow::Borrowed(bin)),
            (None, Bin::File(range)) if b == 0 => Data::File {
                file: std::fs::File::open(path)
                    .map_err(|e| here(LoadErrorKind::Io(e.to_string())))?,
                name: path.to_path_buf(),
                start: range.start,
                len: range.end - range.start,
            },
            (None, _) => {
                return Err(syntax(
                    path,
                    at("buffer", b),
                    format!("buffer {b} has no uri and is not the GLB's BIN chunk"),
                ))
            }
            (Some(uri), _) if has_prefix_ignore_case(uri, "data:") => {
                Data::Bytes(Cow::Owned(decode_data_uri(uri).map_err(here)?))
            }
            (Some(uri), _) if self.in_files => {
                let (file, name, len) = open_external(path, uri, def.byte_length).map_err(here)?;
                Data::File {
                    file,
                    name,
                    start: 0,
                    len,
                }
            }
            (Some(uri), _) => Data::Bytes(Cow::Owned(
                read_external(path, uri, def.byte_length).map_err(here)?,
            )),
        };
        let Ok(length) = usize::try_from(def.byte_length) else {
            return Err(here(LoadErrorKind::Truncated));
        };
        // Exactly `byteLength` bytes: fewer are a truncated buffer, more are not its own.
        let data = match data {
            Data::Bytes(d) if d.len() < length => return Err(here(LoadErrorKind::Truncated)),
            Data::Bytes(Cow::Borrowed(d)) => Data::Bytes(Cow::Borrowed(&d[..length])),
            Data::Bytes(Cow::Owned(mut d)) => {
                d.truncate(length);
                Data::Bytes(Cow::Owned(d))
            }
            Data::File { len, .. } if len < def.byte_length => {
                return Err(here(LoadErrorKind::Truncated))
            }
            Data::File {
                file, name, start, ..
            } => Data::File {
                file,
                name,
                start,
                len: def.byte_length,
            },
        };
        if let Some(slot) = self.loaded.get_mut(b) {
            *slot = Some(data);
        }
        Ok(())
    }
}

/// Whether `s` starts with the ASCII `prefix`, ignoring ASCII case.
pub(crate) fn has_prefix_ignore_case(s: &str, prefix: &str) -> bool {
    s.len() >= prefix.len() && s.as_bytes()[..prefix.len()].eq_ignore_ascii_case(prefix.as_bytes())
}

/// A `data:` URI's header (media type and parameters, before the first `,`) and its data; the
/// `data:` prefix is the caller's to check. `None` without a `,`.
pub(crate) fn split_data_uri(uri: &str) -> Option<(&str, &str)> {
    uri.get("data:".len()..)?.split_once(',')
}

/// Decodes a buffer's `data:[<media type>];base64,<data>` URI (the caller checked the
/// `data:` prefix, in any case).
fn decode_data_uri(uri: &str) -> Result<Vec<u8>, LoadErrorKind> {
    let Some((header, data)) = split_data_uri(uri) else {
        return Err(LoadErrorKind::Syntax(
            "a data URI has no ',' before its data".into(),
        ));
    };
    let mut params = header.split(';');
    let media_type = params.next().unwrap_or_default().trim();
    if !(media_type.is_empty()
        || media_type.eq_ignore_ascii_case("application/octet-stream")
        || media_type.eq_ignore_ascii_case("application/gltf-buffer"))
    {
        return Err(LoadErrorKind::Other(format!(
            "a buffer's data URI has media type {media_type:?}, not application/octet-stream \
             or application/gltf-buffer"
        )));
    }
    if !params.any(|p| p.trim().eq_ignore_ascii_case("base64")) {
        return Err(LoadErrorKind::Other(
            "only base64 data URIs are supported for buffers".into(),
        ));
    }
    decode_base64(data.as_bytes())
        .ok_or_else(|| LoadErrorKind::Syntax("a data URI holds invalid base64".into()))
}

/// Base64 without padding, bits after the last whole byte ignored: what [`decode_base64`]
/// hands the crate once it has removed the padding and mapped URL-safe symbols.
const UNPADDED: GeneralPurpose = GeneralPurpose::new(
    &alphabet::STANDARD,
    GeneralPurposeConfig::new()
        .with_decode_padding_mode(DecodePaddingMode::RequireNone)
        .with_decode_allow_trailing_bits(true),
);

/// Canonical base64: padding to a multiple of 4 required, bits after the last whole byte
/// ignored (as our own decoder always did).
const CANONICAL: GeneralPurpose = GeneralPurpose::new(
    &alphabet::STANDARD,
    GeneralPurposeConfig::new()
        .with_decode_padding_mode(DecodePaddingMode::RequireCanonical)
        .with_decode_allow_trailing_bits(true),
);

/// Standard (and URL-safe) base64, with or without `=` padding; `None` if malformed.
///
/// Accepts exactly what obscura's own decoder did before it used the `base64` crate: up to two
/// trailing `=` of any count (so `TWFu==` is `Man`), the symbols of both alphabets, even mixed
/// (`-` = `+` = 62, `_` = `/` = 63), and no other byte; a length of 4k + 1 symbols is refused.
/// The crate's engines take one alphabet and a fixed padding rule, hence the two steps.
pub(super) fn decode_base64(text: &[u8]) -> Option<Vec<u8>> {
    let mut text = text;
    for _ in 0..2 {
        text = text.strip_suffix(b"=").unwrap_or(text);
    }
    let text: Cow<'_, [u8]> = if text.iter().any(|&c| c == b'-' || c == b'_') {
        let standard = |c: &u8| match c {
            b'-' => b'+',
            b'_' => b'/',
            &c => c,
        };
        Cow::Owned(text.iter().map(standard).collect())
    } else {
        Cow::Borrowed(text)
    };
    UNPADDED.decode(text).ok()
}

/// Strict standard base64 (RFC 4648 §4): the length a multiple of 4, `=` only as the canonical
/// padding, the standard alphabet only; `None` otherwise.
pub(crate) fn decode_base64_canonical(text: &[u8]) -> Option<Vec<u8>> {
    CANONICAL.decode(text).ok()
}

/// Resolves a relative buffer URI against the input's folder, refusing anything that could
/// name a file outside it. The textual checks run on both the raw and the percent-decoded
/// form; the canonical-path check then catches symbolic links that lead out.
fn resolve_uri(input: &Path, uri: &str) -> Result<PathBuf, LoadErrorKind> {
    let unsafe_uri = || LoadErrorKind::UnsafeUri(uri.to_string());
    // A query or fragment is not part of the path.
    let raw = uri.split(['?', '#']).next().unwrap_or_default();
    let looks_unsafe = |s: &str| {
        s.starts_with('/')
            || s.contains('\\')
            || s.contains(':') // schemes (http:, file:), drive letters, NTFS streams
            || s.contains('\0')
            || s.split('/').any(|segment| segment == "..")
    };
    if looks_unsafe(raw) {
        return Err(unsafe_uri());
    }
    let decoded = percent_decode(raw)?;
    if looks_unsafe(&decoded) {
        return Err(unsafe_uri());
    }
    // No URI holds control characters (RFC 3986), and a newline in the file name would break
    // the one-line error that names it (fuzz input gltf/crash-0f421266).
    if decoded.chars().any(char::is_control) {
        return Err(LoadErrorKind::Syntax(format!(
            "buffer URI {uri:?} contains a control character"
        )));
    }
    if decoded.split('/').all(|s| s.is_empty() || s == ".") {
        return Err(LoadErrorKind::Syntax(format!(
            "buffer URI {uri:?} names no file"
        )));
    }
    let folder = match input.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut file = folder.clone();
    for segment in decoded.split('/').filter(|s| !s.is_empty() && *s != ".") {
        file.push(segment);
    }
    let canonical_folder = folder
        .canonicalize()
        .map_err(|e| LoadErrorKind::Io(format!("{}: {e}", folder.display())))?;
    let canonical_file = file
        .canonicalize()
        .map_err(|e| LoadErrorKind::Io(format!("buffer file {}: {e}", file.display())))?;
    if !canonical_file.starts_with(&canonical_folder) {
        return Err(unsafe_uri());
    }
    Ok(canonical_file)
}

fn percent_decode(s: &str) -> Result<String, LoadErrorKind> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while let Some(&b) = bytes.get(i) {
        if b == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            match hex {
                Some(v) => out.push(v),
                None => {
                    return Err(LoadErrorKind::Syntax(format!(
                        "buffer URI {s:?} has a malformed %-escape"
                    )))
                }
            }
            i += 3;
        } else {
            out.push(b);
            i += 1;
        }
    }
    String::from_utf8(out)
        .map_err(|_| LoadErrorKind::Syntax(format!("buffer URI {s:?} is not UTF-8 once decoded")))
}

/// Reads at most `byte_length` bytes of an external buffer file (the length check is the
/// caller's). Never reads more than that, whatever the file's size.
pub(super) fn read_external(
    input: &Path,
    uri: &str,
    byte_length: u64,
) -> Result<Vec<u8>, LoadErrorKind> {
    let file = resolve_uri(input, uri)?;
    let io = |e: std::io::Error| LoadErrorKind::Io(format!("buffer file {}: {e}", file.display()));
    let handle = std::fs::File::open(&file).map_err(io)?;
    let mut data = Vec::new();
    handle
        .take(byte_length)
        .read_to_end(&mut data)
        .map_err(io)?;
    Ok(data)
}

/// [`read_external`] without reading: the opened file, its resolved path and how many of the
/// `byte_length` bytes it holds (the length check is the caller's), for [`Buffers::range`].
fn open_external(
    input: &Path,
    uri: &str,
    byte_length: u64,
) -> Result<(std::fs::File, PathBuf, u64), LoadErrorKind> {
    let file = resolve_uri(input, uri)?;
    let io = |e: std::io::Error| LoadErrorKind::Io(format!("buffer file {}: {e}", file.display()));
    let handle = std::fs::File::open(&file).map_err(io)?;
    let len = handle.metadata().map_err(io)?.len().min(byte_length);
    Ok((handle, file, len))
}

// ---------------------------------------------------------------------------------------------
// Accessors and primitives.
