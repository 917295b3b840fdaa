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
use std::io::Read;
use std::path::{Path, PathBuf};

/// Buffer bytes, loaded on first use (a file's image buffers are never read).
pub(super) struct Buffers<'a> {
    path: &'a Path,
    defs: &'a [Buffer],
    bin: Option<&'a [u8]>,
    loaded: Vec<Option<Cow<'a, [u8]>>>,
}

impl<'a> Buffers<'a> {
    /// The buffers `defs` of the file at `path` (which names it in errors and whose folder
    /// holds external buffers), `bin` its GLB's BIN chunk.
    pub(super) fn new(path: &'a Path, defs: &'a [Buffer], bin: Option<&'a [u8]>) -> Self {
        Buffers {
            path,
            defs,
            bin,
            loaded: defs.iter().map(|_| None).collect(),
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
        let mut loaded: Vec<Option<Cow<'a, [u8]>>> =
            loaded.into_iter().map(|b| b.map(Cow::Owned)).collect();
        loaded.resize_with(defs.len(), || None);
        loaded.truncate(defs.len());
        Buffers {
            path,
            defs,
            bin,
            loaded,
        }
    }

    /// Buffer `b`'s bytes, exactly `byteLength` of them.
    pub(super) fn get(&mut self, b: usize) -> Result<&[u8], LoadError> {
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
        if matches!(self.loaded.get(b), Some(None)) {
            let mut data: Cow<'a, [u8]> = match (&def.uri, self.bin) {
                (None, Some(bin)) if b == 0 => Cow::Borrowed(bin),
                (None, _) => {
                    return Err(syntax(
                        path,
                        at("buffer", b),
                        format!("buffer {b} has no uri and is not the GLB's BIN chunk"),
                    ))
                }
                (Some(uri), _) if has_prefix_ignore_case(uri, "data:") => {
                    Cow::Owned(decode_data_uri(uri).map_err(|k| error(path, at("buffer", b), k))?)
                }
                (Some(uri), _) => Cow::Owned(
                    read_external(path, uri, def.byte_length)
                        .map_err(|k| error(path, at("buffer", b), k))?,
                ),
            };
            let Ok(length) = usize::try_from(def.byte_length) else {
                return Err(error(path, at("buffer", b), LoadErrorKind::Truncated));
            };
            if data.len() < length {
                return Err(error(path, at("buffer", b), LoadErrorKind::Truncated));
            }
            match &mut data {
                Cow::Borrowed(d) => *d = &d[..length],
                Cow::Owned(d) => d.truncate(length),
            }
            if let Some(slot) = self.loaded.get_mut(b) {
                *slot = Some(data);
            }
        }
        match self.loaded.get(b) {
            Some(Some(data)) => Ok(data),
            _ => {
                debug_assert!(false, "buffer cache out of step with the buffer list");
                Err(error(path, at("buffer", b), LoadErrorKind::Truncated))
            }
        }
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

// ---------------------------------------------------------------------------------------------
// Accessors and primitives.
