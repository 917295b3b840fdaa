//! Stanford PLY reader: the header, then every element's records, in ascii or binary.
//!
//! Implements version 1.0 of the format as described by Greg Turk, "The PLY Polygon File Format"
//! (1994), and the `tristrips` element written by the Stanford scanning tools.
//!
//! Written by hand rather than with a crate (`ply-rs`) because this reader must never panic or
//! allocate from a count it has not checked: every count is checked against the bytes the file
//! actually holds before anything is allocated from it, and every error names the header line,
//! the byte offset or the element at fault.
//!
//! ply-rs-bw was measured as the alternative: several times slower, and fuzzing found an
//! unbounded allocation in it; it passes out-of-range indices and NaN through
//! (docs/measured-choices.md).
//!
//! Accepted:
//! - `format ascii 1.0`, `format binary_little_endian 1.0`, `format binary_big_endian 1.0`;
//!   `comment` and `obj_info` lines; LF or CRLF header lines;
//! - any elements in any order, each with scalar properties of types `char uchar short ushort int
//!   uint float double` (or `int8 uint8 int16 uint16 int32 uint32 float32 float64`) and
//!   `list <count type> <item type>` properties. Elements and properties we do not use are skipped,
//!   their size computed from their declared types;
//! - `vertex` with `x y z` of any scalar type among other properties;
//! - `face` with a `vertex_indices` (or `vertex_index`) list of any integer types; n-gons are
//!   fan-triangulated by [`Mesh::push_polygon`];
//! - `tristrips` with a `vertex_indices` list: strips separated by `-1`, triangle `k` of a strip
//!   taken as `(a, b, c)` for even `k` and `(b, a, c)` for odd `k`, so that all keep the strip's
//!   winding. Each one becomes a 3-gon face; the degenerate ones that join strips are dropped and
//!   counted in [`LoadInfo::dropped_degenerate_triangles`](super::LoadInfo).
//!
//! Ascii records are one per line (blank lines are skipped); extra or missing values on a line
//! are errors. Bytes after the last element are ignored.
//!
//! One file per stage: `header` (the header, the types of properties and what each element
//! is for, the counts checked against the data), `values` (property values read from ascii
//! tokens or binary numbers), and here the records read into the [`Mesh`].

mod header;
pub(crate) mod stream;
#[cfg(test)]
pub(super) mod tests;
mod values;

use super::{LoadError, LoadErrorKind, LoadOptions, Location, Mesh};
pub(crate) use header::Role;
use header::{check_counts, header_error, parse_header, Encoding, Header, PropertyType, Scalar};
use std::path::Path;
use values::{Ascii, Binary, InMemory, Values};

/// Parses PLY bytes. See the module docs for what is accepted.
///
/// Errors: [`LoadErrorKind::Empty`] for no bytes, [`LoadErrorKind::WrongFormat`] without the `ply`
/// magic line, [`LoadErrorKind::Syntax`] (with the header line) for a bad header or (with the
/// line or byte) a bad value, [`LoadErrorKind::Truncated`] when the data is shorter than the header
/// announces, [`LoadErrorKind::TooLarge`] past `options`, and, per face or strip (as
/// `Location::Element`), [`LoadErrorKind::IndexOutOfRange`] and [`LoadErrorKind::FaceTooSmall`].
/// A file without faces parses; [`super::load_bytes`] then reports it as having none.
pub fn parse(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    read(bytes, path, options, None).map(|(mesh, _)| mesh)
}

/// [`parse`], and the values of the vertex property `name`, one per vertex in file order, as
/// stored (NaN included); `None` when the vertex element has no property of that name. This
/// is how per-vertex results are read back from a PLY (our outputs' `ao`).
///
/// Errors: those of [`parse`], and [`LoadErrorKind::Other`] (`"<name> is not a float"`, no
/// location) when the property is not a scalar `float` (`float32`).
pub(crate) fn parse_with_vertex_property(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
    name: &str,
) -> Result<(Mesh, Option<Vec<f32>>), LoadError> {
    read(bytes, path, options, Some(name))
}

fn read(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
    property: Option<&str>,
) -> Result<(Mesh, Option<Vec<f32>>), LoadError> {
    let header = parse_header(bytes, path)?;
    let data = bytes.get(header.data_start..).unwrap_or(&[]);
    let roles = header
        .elements
        .iter()
        .map(|el| Role::of(el).map_err(|m| header_error(path, el.line, m)))
        .collect::<Result<Vec<_>, _>>()?;
    check_counts(&header, &roles, data.len(), path, options)?;

    let vertex_element = header
        .elements
        .iter()
        .zip(&roles)
        .find(|(_, r)| matches!(r, Role::Vertex { .. }))
        .map(|(el, _)| el);
    let nv = vertex_element.map_or(0, |el| el.count as usize);
    // The requested property: its index among the vertex properties, and its values.
    let mut extra = match (property, vertex_element) {
        (Some(name), Some(el)) => {
            match el.properties.iter().position(|p| p.name == name.as_bytes()) {
                Some(i) if el.properties[i].ty == PropertyType::Scalar(Scalar::F32) => {
                    Some((i, Vec::with_capacity(nv)))
                }
                Some(_) => {
                    return Err(LoadError::new(
                        path,
                        None,
                        LoadErrorKind::Other(format!("{name} is not a float")),
                    ))
                }
                None => None,
            }
        }
        _ => None,
    };
    let mut mesh = Mesh {
        // Bounded by `check_counts`: the file holds at least one byte per vertex and the count
        // is within `options.max_vertices`.
        positions: vec![[0.0; 3]; nv],
        polygon_starts: vec![0],
        ..Mesh::default()
    };
    mesh.info.format = format!("ply ({})", header.encoding.name());
    match header.encoding {
        Encoding::Ascii => {
            let mut r = Ascii {
                rest: data,
                line: &[],
                line_no: header.lines,
                path,
            };
            read_elements(
                &mut r, &header, &roles, &mut mesh, nv, path, options, &mut extra,
            )?;
        }
        Encoding::BinaryLe | Encoding::BinaryBe => {
            let mut r = Binary {
                bytes: InMemory {
                    data,
                    pos: 0,
                    base: header.data_start,
                },
                record_start: header.data_start as u64,
                big_endian: header.encoding == Encoding::BinaryBe,
                path,
            };
            read_elements(
                &mut r, &header, &roles, &mut mesh, nv, path, options, &mut extra,
            )?;
        }
    }
    Ok((mesh, extra.map(|(_, values)| values)))
}

/// Where the records read go: the [`Mesh`] of a load, or a caller that streams them
/// ([`stream::PlyStream`], `crate::mesh::gltf::stream`) and keeps only what it needs.
pub(crate) trait Sink {
    /// Whether the records of an element of this role are wanted (the others are skipped).
    fn wants(&self, _role: Role) -> bool {
        true
    }
    /// The position of vertex `k` (vertices come in order; a sink that does not hold a slot
    /// for `k` yet appends it).
    fn vertex(&mut self, k: usize, p: [f64; 3]);
    /// `n` more vertices are coming (a hint, for a sink that appends them).
    fn reserve_vertices(&mut self, _n: usize) {}
    /// A face of at least three in-range indices, as [`Mesh::push_polygon`] takes it.
    fn polygon(&mut self, poly: &[u32]);
    /// A degenerate strip (or glTF) triangle, dropped and counted.
    fn dropped(&mut self);
    /// The triangles kept so far (for the limit).
    fn triangle_count(&self) -> usize;
}

impl Sink for Mesh {
    fn vertex(&mut self, k: usize, p: [f64; 3]) {
        if let Some(slot) = self.positions.get_mut(k) {
            *slot = p;
        } else if k == self.positions.len() {
            self.positions.push(p);
        }
    }
    fn reserve_vertices(&mut self, n: usize) {
        self.positions.reserve(n);
    }
    fn polygon(&mut self, poly: &[u32]) {
        self.push_polygon(poly);
    }
    fn dropped(&mut self) {
        self.info.dropped_degenerate_triangles += 1;
    }
    fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
}

/// Reads every element's records into `sink` (`nv` vertices), and the values of the vertex
/// property `extra.0` (a scalar float) into `extra.1`.
#[allow(clippy::too_many_arguments)]
fn read_elements<R: Values, S: Sink>(
    r: &mut R,
    header: &Header,
    roles: &[Role],
    mesh: &mut S,
    nv: usize,
    path: &Path,
    options: &LoadOptions,
    extra: &mut Option<(usize, Vec<f32>)>,
) -> Result<(), LoadError> {
    let mut poly: Vec<u32> = Vec::new();
    for (el, &role) in header.elements.iter().zip(roles) {
        if el.properties.is_empty() {
            // Records without properties occupy no bytes: nothing to read, however many.
            continue;
        }
        if !mesh.wants(role) {
            r.skip_element(el)?;
            continue;
        }
        for k in 0..el.count {
            let k = k as usize;
            r.begin_record()?;
            match role {
                Role::Vertex(xyz) => {
                    let mut p = [0.0f64; 3];
                    for (i, prop) in el.properties.iter().enumerate() {
                        match (xyz.iter().position(|&a| a == i), prop.ty) {
                            (None, PropertyType::Scalar(s))
                                if extra.as_ref().is_some_and(|e| e.0 == i) =>
                            {
                                let v = r.float(s)? as f32;
                                if let Some((_, values)) = extra.as_mut() {
                                    values.push(v);
                                }
                            }
                            (Some(axis), PropertyType::Scalar(s)) => {
                                let v = r.float(s)?;
                                if let Some((_, values)) = extra.as_mut().filter(|e| e.0 == i) {
                                    values.push(v as f32);
                                }
                                if !v.is_finite() {
                                    return Err(LoadError::new(
                                        path,
                                        Some(r.record_location()),
                                        LoadErrorKind::NonFinite,
                                    ));
                                }
                                if let Some(c) = p.get_mut(axis) {
                                    *c = v;
                                }
                            }
                            (_, ty) => r.skip_property(ty)?,
                        }
                    }
                    mesh.vertex(k, p);
                }
                Role::Face(list) | Role::Strips(list) => {
                    let what = if matches!(role, Role::Face(_)) {
                        "face"
                    } else {
                        "tristrips"
                    };
                    let at = || Some(Location::Element(what, k));
                    poly.clear();
                    for (i, prop) in el.properties.iter().enumerate() {
                        match prop.ty {
                            PropertyType::List { count, item } if i == list => {
                                let n = r.list_len(count)?;
                                for _ in 0..n {
                                    let v = r.int(item)?;
                                    if v == -1 && what == "tristrips" {
                                        poly.push(u32::MAX);
                                    } else if v < 0 || v as u64 >= nv as u64 {
                                        return Err(LoadError::new(
                                            path,
                                            at(),
                                            LoadErrorKind::IndexOutOfRange {
                                                index: v,
                                                vertices: nv,
                                            },
                                        ));
                                    } else {
                                        poly.push(v as u32);
                                    }
                                }
                            }
                            ty => r.skip_property(ty)?,
                        }
                    }
                    let too_many = |count: usize| {
                        LoadError::new(
                            path,
                            at(),
                            LoadErrorKind::TooLarge {
                                what: "triangles",
                                count: count as u64,
                                limit: options.max_triangles as u64,
                            },
                        )
                    };
                    if what == "face" {
                        if poly.len() < 3 {
                            return Err(LoadError::new(
                                path,
                                at(),
                                LoadErrorKind::FaceTooSmall(poly.len()),
                            ));
                        }
                        let count = mesh.triangle_count() + poly.len() - 2;
                        if count > options.max_triangles {
                            return Err(too_many(count));
                        }
                        mesh.polygon(&poly);
                    } else {
                        push_strips(mesh, &poly, options.max_triangles).map_err(too_many)?;
                    }
                }
                Role::Skip => {
                    for prop in &el.properties {
                        r.skip_property(prop.ty)?;
                    }
                }
            }
            r.end_record()?;
        }
    }
    Ok(())
}

/// Appends the triangles of `strips` (vertex indices, `u32::MAX` = restart) as 3-gon faces.
/// Triangle `k` of a strip `(a, b, c)` is `(a, b, c)` for even `k`, `(b, a, c)` for odd `k`;
/// degenerate ones are counted, not kept. Fails with the triangle count past `max_triangles`.
fn push_strips(mesh: &mut impl Sink, strips: &[u32], max_triangles: usize) -> Result<(), usize> {
    for strip in strips.split(|&i| i == u32::MAX) {
        for (k, w) in strip.windows(3).enumerate() {
            let &[a, b, c] = w else {
                continue;
            };
            let t = if k % 2 == 0 { [a, b, c] } else { [b, a, c] };
            if a == b || b == c || a == c {
                mesh.dropped();
            } else {
                if mesh.triangle_count() + 1 > max_triangles {
                    return Err(mesh.triangle_count() + 1);
                }
                mesh.polygon(&t);
            }
        }
    }
    Ok(())
}
