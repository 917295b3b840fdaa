//! The PLY header: `ply`, `format`, `element` and `property` lines up to `end_header`, the
//! scalar and list property types, what each element is for (positions, faces, triangle
//! strips or nothing), and every element count checked against the data bytes and the limits
//! before anything is allocated from it.
//!
//! Implements the header of version 1.0 of the format (Greg Turk, "The PLY Polygon File
//! Format", 1994), with the type aliases of later writers (`int8` … `float64`).

use crate::mesh::{LoadError, LoadErrorKind, LoadOptions, Location};
use std::collections::HashSet;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

impl Encoding {
    pub(super) fn name(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::BinaryLe => "binary_little_endian",
            Encoding::BinaryBe => "binary_big_endian",
        }
    }
}

/// A PLY scalar type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &[u8]) -> Option<Scalar> {
        Some(match name {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// Size in bytes in a binary file.
    pub(super) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    pub(super) fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum PropertyType {
    Scalar(Scalar),
    /// A list: a `count`, then that many `item`s. `count` is an integer type (checked).
    List {
        count: Scalar,
        item: Scalar,
    },
}

#[derive(Clone, Debug)]
pub(super) struct Property {
    pub(super) name: Vec<u8>,
    pub(super) ty: PropertyType,
}

#[derive(Clone, Debug)]
pub(super) struct Element {
    pub(super) name: Vec<u8>,
    pub(super) count: u64,
    pub(super) properties: Vec<Property>,
    /// 1-based header line of the `element` statement.
    pub(super) line: usize,
}

impl Element {
    /// The fewest bytes one record can take: binary, every scalar and every list count (lists
    /// may be empty); ascii, one character and one separator per value.
    pub(super) fn min_record_size(&self, encoding: Encoding) -> u64 {
        self.properties
            .iter()
            .map(|p| match (encoding, p.ty) {
                (Encoding::Ascii, _) => 2,
                (_, PropertyType::Scalar(s)) => s.size() as u64,
                (_, PropertyType::List { count, .. }) => count.size() as u64,
            })
            .sum()
    }
}

#[derive(Debug)]
pub(super) struct Header {
    pub(super) encoding: Encoding,
    pub(super) elements: Vec<Element>,
    /// Offset of the first data byte (just after the `end_header` line).
    pub(super) data_start: usize,
    /// Number of header lines, `ply` and `end_header` included.
    pub(super) lines: usize,
}

/// What we do with an element's records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Role {
    /// Positions; the indices of the `x`, `y`, `z` properties.
    Vertex([usize; 3]),
    /// Polygons; the index of the `vertex_indices` list.
    Face(usize),
    /// Triangle strips; the index of the `vertex_indices` list.
    Strips(usize),
    Skip,
}

impl Role {
    pub(super) fn of(el: &Element) -> Result<Role, String> {
        let find = |names: &[&[u8]]| {
            el.properties
                .iter()
                .position(|p| names.contains(&p.name.as_slice()))
        };
        let index_list = |what: &str| -> Result<usize, String> {
            let i = find(&[b"vertex_indices", b"vertex_index"])
                .ok_or_else(|| format!("element {what} has no vertex_indices list"))?;
            match el.properties.get(i).map(|p| p.ty) {
                Some(PropertyType::List { item, .. }) if item.is_integer() => Ok(i),
                _ => Err(format!(
                    "{what} vertex_indices must be a list of an integer type"
                )),
            }
        };
        match el.name.as_slice() {
            b"vertex" => {
                let mut xyz = [0usize; 3];
                for (slot, name) in xyz.iter_mut().zip([b"x".as_slice(), b"y", b"z"]) {
                    let i = find(&[name]).ok_or_else(|| {
                        format!(
                            "element vertex has no property {}",
                            String::from_utf8_lossy(name)
                        )
                    })?;
                    if !matches!(
                        el.properties.get(i).map(|p| p.ty),
                        Some(PropertyType::Scalar(_))
                    ) {
                        return Err(format!(
                            "vertex property {} must be a scalar",
                            String::from_utf8_lossy(name)
                        ));
                    }
                    *slot = i;
                }
                Ok(Role::Vertex(xyz))
            }
            b"face" => index_list("face").map(Role::Face),
            b"tristrips" => index_list("tristrips").map(Role::Strips),
            _ => Ok(Role::Skip),
        }
    }
}

pub(super) fn header_error(path: &Path, line: usize, message: String) -> LoadError {
    LoadError::new(
        path,
        Some(Location::Line(line)),
        LoadErrorKind::Syntax(message),
    )
}

/// Reads the header up to and including `end_header`.
pub(super) fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, LoadError> {
    if bytes.is_empty() {
        return Err(LoadError::new(path, None, LoadErrorKind::Empty));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    // Names seen, to reject duplicates without a quadratic scan of a long hostile header.
    let mut names: HashSet<Vec<u8>> = HashSet::new();
    let mut pos = 0usize;
    let mut line_no = 0usize;
    while pos < bytes.len() {
        let rest = bytes.get(pos..).unwrap_or(&[]);
        let (raw, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(n) => (rest.get(..n).unwrap_or(&[]), pos + n + 1),
            None => (rest, bytes.len()),
        };
        pos = next;
        line_no += 1;
        let mut tokens = raw
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        let first = tokens.next();
        if line_no == 1 {
            if first != Some(b"ply".as_slice()) || tokens.next().is_some() {
                return Err(LoadError::new(
                    path,
                    Some(Location::Line(1)),
                    LoadErrorKind::WrongFormat("the file does not start with a `ply` line".into()),
                ));
            }
            continue;
        }
        let err = |m: String| header_error(path, line_no, m);
        let Some(keyword) = first else {
            continue;
        };
        let args: Vec<&[u8]> = tokens.collect();
        let lossy = |t: &[u8]| String::from_utf8_lossy(t).into_owned();
        match keyword {
            b"comment" | b"obj_info" => {}
            b"format" => {
                if encoding.is_some() {
                    return Err(err("a second format line".into()));
                }
                let [name, version] = args.as_slice() else {
                    return Err(err("expected `format <encoding> 1.0`".into()));
                };
                encoding = Some(match *name {
                    b"ascii" => Encoding::Ascii,
                    b"binary_little_endian" => Encoding::BinaryLe,
                    b"binary_big_endian" => Encoding::BinaryBe,
                    other => return Err(err(format!("unknown PLY format {:?}", lossy(other)))),
                });
                if !matches!(*version, b"1.0" | b"1") {
                    return Err(err(format!(
                        "unsupported PLY version {:?} (only 1.0 is read)",
                        lossy(version)
                    )));
                }
            }
            b"element" => {
                let [name, count] = args.as_slice() else {
                    return Err(err("expected `element <name> <count>`".into()));
                };
                let count = std::str::from_utf8(count)
                    .ok()
                    .and_then(|c| c.parse::<u64>().ok())
                    .ok_or_else(|| err(format!("bad element count {:?}", lossy(count))))?;
                if !names.insert(name.to_vec()) {
                    return Err(err(format!("a second element {:?}", lossy(name))));
                }
                elements.push(Element {
                    name: name.to_vec(),
                    count,
                    properties: Vec::new(),
                    line: line_no,
                });
            }
            b"property" => {
                let scalar = |t: &[u8]| {
                    Scalar::from_name(t)
                        .ok_or_else(|| err(format!("unknown property type {:?}", lossy(t))))
                };
                let (ty, name) = match args.as_slice() {
                    [b"list", count, item, name] => {
                        let count = scalar(count)?;
                        if !count.is_integer() {
                            return Err(err("a list count must have an integer type".into()));
                        }
                        (
                            PropertyType::List {
                                count,
                                item: scalar(item)?,
                            },
                            name,
                        )
                    }
                    [ty, name] if *ty != b"list" => (PropertyType::Scalar(scalar(ty)?), name),
                    _ => {
                        return Err(err("expected `property <type> <name>` or \
                             `property list <count type> <item type> <name>`"
                            .into()))
                    }
                };
                let Some(el) = elements.last_mut() else {
                    return Err(err("a property before any element".into()));
                };
                el.properties.push(Property {
                    name: name.to_vec(),
                    ty,
                });
            }
            b"end_header" => {
                if !args.is_empty() {
                    return Err(err("unexpected text after end_header".into()));
                }
                let encoding = encoding.ok_or_else(|| err("no format line".into()))?;
                return Ok(Header {
                    encoding,
                    elements,
                    data_start: pos,
                    lines: line_no,
                });
            }
            other => {
                return Err(err(format!(
                    "unknown header statement {:?}",
                    String::from_utf8_lossy(other)
                )))
            }
        }
    }
    Err(header_error(
        path,
        line_no,
        "the header has no end_header line".into(),
    ))
}

/// Checks every element count against the data bytes and the limits, before anything is
/// allocated from them.
pub(super) fn check_counts(
    header: &Header,
    roles: &[Role],
    data_len: usize,
    path: &Path,
    options: &LoadOptions,
) -> Result<(), LoadError> {
    // Ascii: the last value of the file needs no separator after it.
    let slack = u128::from(header.encoding == Encoding::Ascii);
    let mut needed: u128 = 0;
    for (el, role) in header.elements.iter().zip(roles) {
        let at = Some(Location::Line(el.line));
        needed += u128::from(el.count) * u128::from(el.min_record_size(header.encoding));
        if needed > data_len as u128 + slack {
            return Err(LoadError::new(path, at, LoadErrorKind::Truncated));
        }
        let too_large = |what, limit: usize| {
            LoadError::new(
                path,
                at.clone(),
                LoadErrorKind::TooLarge {
                    what,
                    count: el.count,
                    limit: limit as u64,
                },
            )
        };
        match role {
            Role::Vertex(_) => {
                // Indices are u32: more vertices could not all be referenced.
                let limit = options.max_vertices.min(u32::MAX as usize);
                if el.count > limit as u64 {
                    return Err(too_large("vertices", limit));
                }
            }
            // Every face yields at least one triangle: more faces than triangles cannot fit.
            Role::Face(_) if el.count > options.max_triangles as u64 => {
                return Err(too_large("faces", options.max_triangles));
            }
            _ => {}
        }
    }
    Ok(())
}
