//! STL reader (ascii and binary): facets in, exactly coincident corners welded into shared
//! vertices.
//!
//! Implements the format of 3D Systems' "StereoLithography Interface Specification" (1988/1989):
//! binary is an 80-byte header, a little-endian `u32` facet count and 50-byte facet records
//! (normal, three corners as `f32`, a `u16` attribute); ascii is `solid` … `facet normal` …
//! `outer loop`, three `vertex x y z`, `endloop`, `endfacet` … `endsolid`.
//!
//! Written by hand rather than with a crate (`stl_io`) because this reader must never panic or
//! allocate from a count it has not checked: the binary count must match the file size before
//! anything is allocated from it.
//!
//! Binary or ascii? Many binary files also begin with the word `solid`, so the file is binary when
//! its length is exactly `84 + 50 · count`, ascii otherwise if it begins with `solid`.
//!
//! STL has no shared vertices, and the AO method needs them (a vertex's element gathers the area
//! and normal of all its triangles), so corners with bitwise equal positions (after turning `-0.0`
//! into `0.0`) become one vertex, numbered in first-seen order; nothing else is merged.
//! [`LoadInfo::welded_vertices`](super::LoadInfo) counts the corners merged. Each facet becomes a
//! 3-gon face. The file's normals are ignored: later stages compute them from the winding.

use super::{LoadError, LoadErrorKind, LoadOptions, Location, Mesh};
use std::collections::HashMap;
use std::path::Path;

/// Bytes before the first binary facet: the 80-byte header and the `u32` count.
const BINARY_HEADER: usize = 84;
/// Bytes of one binary facet: normal, three corners (12 `f32`s) and a `u16` attribute.
const BINARY_RECORD: usize = 50;

/// Parses STL bytes, binary or ascii. See the module docs for how the two are told apart.
///
/// Errors: [`LoadErrorKind::Empty`] for no bytes (or only whitespace); for binary,
/// [`LoadErrorKind::Truncated`] when the file is shorter than its count announces and
/// [`LoadErrorKind::WrongFormat`] when it is longer, or neither binary nor ascii;
/// [`LoadErrorKind::Syntax`] with the line for malformed ascii, [`LoadErrorKind::FaceTooSmall`]
/// for a facet with fewer than 3 corners (more is a syntax error); [`LoadErrorKind::NonFinite`];
/// [`LoadErrorKind::TooLarge`] past `options`.
pub fn parse(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(LoadError::new(path, None, LoadErrorKind::Empty));
    }
    let count = bytes
        .get(80..84)
        .and_then(|b| <[u8; 4]>::try_from(b).ok())
        .map(u32::from_le_bytes);
    let binary_fits = count.is_some_and(|n| {
        BINARY_HEADER as u64 + BINARY_RECORD as u64 * n as u64 == bytes.len() as u64
    });
    if binary_fits {
        return parse_binary(bytes, path, options);
    }
    let starts_solid = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .and_then(|i| bytes.get(i..i + 5))
        .is_some_and(|w| w.eq_ignore_ascii_case(b"solid"));
    if starts_solid {
        let ascii = parse_ascii(bytes, path, options);
        // A file with NUL bytes is not text: it is a binary file with a `solid` header whose
        // size does not match its count, and that is the more useful error.
        if ascii.is_err() && count.is_some() && bytes.contains(&0) {
            return parse_binary(bytes, path, options);
        }
        return ascii;
    }
    if count.is_none() {
        return Err(LoadError::new(
            path,
            None,
            LoadErrorKind::WrongFormat(format!(
                "{} bytes is too short for binary STL, and it does not begin with `solid`",
                bytes.len()
            )),
        ));
    }
    parse_binary(bytes, path, options)
}

/// Builds the welded mesh corner by corner.
struct Welder {
    mesh: Mesh,
    index: HashMap<[u64; 3], u32>,
    corners: usize,
    max_vertices: usize,
    max_triangles: usize,
}

impl Welder {
    fn new(format: &str, options: &LoadOptions) -> Welder {
        let mut mesh = Mesh {
            polygon_starts: vec![0],
            ..Mesh::default()
        };
        mesh.info.format = format.into();
        Welder {
            mesh,
            index: HashMap::new(),
            corners: 0,
            max_vertices: options.max_vertices.min(u32::MAX as usize),
            max_triangles: options.max_triangles,
        }
    }

    /// The vertex at `p` (finite), new or welded.
    fn vertex(&mut self, p: [f64; 3]) -> Result<u32, LoadErrorKind> {
        debug_assert!(p.iter().all(|c| c.is_finite()));
        // `+ 0.0` turns -0.0 into 0.0 and leaves every other value as it is.
        let key = p.map(|c| (c + 0.0).to_bits());
        self.corners += 1;
        if let Some(&i) = self.index.get(&key) {
            return Ok(i);
        }
        let n = self.mesh.positions.len();
        if n >= self.max_vertices {
            return Err(LoadErrorKind::TooLarge {
                what: "vertices",
                count: n as u64 + 1,
                limit: self.max_vertices as u64,
            });
        }
        self.mesh.positions.push(p.map(|c| c + 0.0));
        self.index.insert(key, n as u32);
        Ok(n as u32)
    }

    fn facet(&mut self, corners: [[f64; 3]; 3]) -> Result<(), LoadErrorKind> {
        if self.mesh.triangles.len() >= self.max_triangles {
            return Err(LoadErrorKind::TooLarge {
                what: "triangles",
                count: self.mesh.triangles.len() as u64 + 1,
                limit: self.max_triangles as u64,
            });
        }
        let mut t = [0u32; 3];
        for (slot, p) in t.iter_mut().zip(corners) {
            *slot = self.vertex(p)?;
        }
        self.mesh.push_polygon(&t);
        Ok(())
    }

    fn finish(mut self) -> Mesh {
        self.mesh.info.welded_vertices = self.corners - self.mesh.positions.len();
        self.mesh
    }
}

fn parse_binary(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    let err = |at: u64, kind| LoadError::new(path, Some(Location::Byte(at)), kind);
    let count = bytes
        .get(80..84)
        .and_then(|b| <[u8; 4]>::try_from(b).ok())
        .map(u32::from_le_bytes)
        .ok_or_else(|| err(bytes.len() as u64, LoadErrorKind::Truncated))?;
    let needed = BINARY_HEADER as u64 + BINARY_RECORD as u64 * u64::from(count);
    let len = bytes.len() as u64;
    if needed > len {
        // Point at the first facet that is not complete.
        let complete = (len - BINARY_HEADER as u64) / BINARY_RECORD as u64;
        return Err(err(
            BINARY_HEADER as u64 + complete * BINARY_RECORD as u64,
            LoadErrorKind::Truncated,
        ));
    }
    if needed < len {
        return Err(err(
            needed,
            LoadErrorKind::WrongFormat(format!(
                "binary STL with {count} facets should be {needed} bytes, the file has {len}"
            )),
        ));
    }
    if count as u64 > options.max_triangles as u64 {
        return Err(err(
            80,
            LoadErrorKind::TooLarge {
                what: "triangles",
                count: count.into(),
                limit: options.max_triangles as u64,
            },
        ));
    }
    let mut w = Welder::new("stl (binary)", options);
    // The count is now bounded by the file size.
    w.index.reserve(count as usize);
    let records = bytes.get(BINARY_HEADER..).unwrap_or(&[]);
    for (k, rec) in records.chunks_exact(BINARY_RECORD).enumerate() {
        let at = (BINARY_HEADER + k * BINARY_RECORD) as u64;
        let mut corners = [[0.0f64; 3]; 3];
        // Skip the normal (bytes 0..12); corners are bytes 12..48.
        let coords = rec.get(12..48).unwrap_or(&[]);
        for (i, c) in coords.chunks_exact(4).enumerate() {
            let v = f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            if !v.is_finite() {
                return Err(err(at + 12 + 4 * i as u64, LoadErrorKind::NonFinite));
            }
            if let Some(slot) = corners.get_mut(i / 3).and_then(|p| p.get_mut(i % 3)) {
                *slot = v;
            }
        }
        w.facet(corners).map_err(|kind| err(at, kind))?;
    }
    Ok(w.finish())
}

/// Reads three numbers (`what` names them in the error message).
fn numbers<'a>(
    tokens: &mut impl Iterator<Item = &'a [u8]>,
    what: &str,
) -> Result<[f64; 3], String> {
    let mut p = [0.0f64; 3];
    for c in p.iter_mut() {
        let tok = tokens
            .next()
            .ok_or_else(|| format!("{what} needs three numbers"))?;
        *c = std::str::from_utf8(tok)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .ok_or_else(|| {
                format!(
                    "cannot parse {:?} as a number",
                    String::from_utf8_lossy(tok)
                )
            })?;
    }
    Ok(p)
}

/// Where the ascii parser is in the facet grammar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Before `solid` or after `endsolid`.
    Outside,
    /// Inside a solid, between facets.
    Solid,
    /// After `facet normal`, before `outer loop`.
    Facet,
    /// Inside `outer loop`, with this many corners read.
    Loop(usize),
    /// After `endloop`, before `endfacet`.
    EndLoop,
}

fn parse_ascii(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    let mut w = Welder::new("stl (ascii)", options);
    let mut state = State::Outside;
    let mut corners = [[0.0f64; 3]; 3];
    let mut line_no = 0usize;
    for raw in bytes.split(|&b| b == b'\n') {
        line_no += 1;
        let err = |kind: LoadErrorKind| LoadError::new(path, Some(Location::Line(line_no)), kind);
        let syntax = |m: String| err(LoadErrorKind::Syntax(m));
        let mut tokens = raw
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        let Some(keyword) = tokens.next() else {
            continue;
        };
        let is = |word: &str| keyword.eq_ignore_ascii_case(word.as_bytes());
        let expected = |want: &str| {
            syntax(format!(
                "expected {want}, found {:?}",
                String::from_utf8_lossy(keyword)
            ))
        };
        match state {
            // `solid` and `endsolid` may be followed by a name: the rest of the line.
            State::Outside if is("solid") => state = State::Solid,
            State::Outside => return Err(expected("`solid`")),
            State::Solid if is("endsolid") => state = State::Outside,
            State::Solid if is("facet") => {
                let normal = tokens.next();
                if !normal.is_some_and(|t| t.eq_ignore_ascii_case(b"normal")) {
                    return Err(syntax("expected `facet normal nx ny nz`".into()));
                }
                // Parsed for the syntax, then ignored (we compute normals from the winding).
                numbers(&mut tokens, "facet normal").map_err(syntax)?;
                state = State::Facet;
            }
            State::Solid => return Err(expected("`facet` or `endsolid`")),
            State::Facet if is("outer") => {
                if !tokens
                    .next()
                    .is_some_and(|t| t.eq_ignore_ascii_case(b"loop"))
                {
                    return Err(syntax("expected `outer loop`".into()));
                }
                state = State::Loop(0);
            }
            State::Facet => return Err(expected("`outer loop`")),
            State::Loop(n) if is("vertex") => {
                let p = numbers(&mut tokens, "vertex").map_err(syntax)?;
                if !p.iter().all(|c| c.is_finite()) {
                    return Err(err(LoadErrorKind::NonFinite));
                }
                let Some(slot) = corners.get_mut(n) else {
                    return Err(syntax("a facet with more than 3 vertices".into()));
                };
                *slot = p;
                state = State::Loop(n + 1);
            }
            State::Loop(n) if is("endloop") => {
                if n < 3 {
                    return Err(err(LoadErrorKind::FaceTooSmall(n)));
                }
                state = State::EndLoop;
            }
            State::Loop(_) => return Err(expected("`vertex` or `endloop`")),
            State::EndLoop if is("endfacet") => {
                w.facet(corners).map_err(err)?;
                state = State::Solid;
            }
            State::EndLoop => return Err(expected("`endfacet`")),
        }
        let names_follow =
            matches!(state, State::Solid | State::Outside) && (is("solid") || is("endsolid"));
        if !names_follow && tokens.next().is_some() {
            return Err(syntax(format!(
                "unexpected text after {:?}",
                String::from_utf8_lossy(keyword)
            )));
        }
    }
    if state != State::Outside {
        return Err(LoadError::new(
            path,
            Some(Location::Line(line_no)),
            LoadErrorKind::Truncated,
        ));
    }
    Ok(w.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{load_bytes, Format};
    use proptest::prelude::*;
    use std::collections::HashSet;

    type Facet = [[f32; 3]; 3];

    /// A binary STL: `header` (padded to 80 bytes), the count, then each facet with a zero
    /// normal and attribute.
    fn binary(header: &[u8], facets: &[Facet]) -> Vec<u8> {
        let mut out = header.to_vec();
        out.resize(80, b' ');
        out.extend_from_slice(&(facets.len() as u32).to_le_bytes());
        for f in facets {
            out.extend_from_slice(&[0u8; 12]);
            for c in f.iter().flatten() {
                out.extend_from_slice(&c.to_le_bytes());
            }
            out.extend_from_slice(&[0u8; 2]);
        }
        out
    }

    fn ascii(facets: &[Facet]) -> String {
        let mut s = String::from("solid test part\n");
        for f in facets {
            s += "  facet normal 0 0 1\n    outer loop\n";
            for c in f {
                // As f64: the shortest decimal that reads back to exactly the f32's value.
                let c = c.map(f64::from);
                s += &format!("      vertex {} {} {}\n", c[0], c[1], c[2]);
            }
            s += "    endloop\n  endfacet\n";
        }
        s + "endsolid test part\n"
    }

    /// A unit square as two facets sharing the diagonal 0-2.
    const SQUARE: [Facet; 2] = [
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
        [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
    ];

    fn load(bytes: &[u8]) -> Result<Mesh, LoadError> {
        parse(bytes, Path::new("t.stl"), &LoadOptions::default())
    }

    fn load_err(bytes: &[u8]) -> (LoadErrorKind, Option<Location>) {
        let e = load(bytes).expect_err("the file should be rejected");
        assert_eq!(e.path, Path::new("t.stl"));
        (e.kind, e.location)
    }

    fn assert_square(m: &Mesh) {
        assert_eq!(m.positions, crate::testing::UNIT_SQUARE);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.face_count(), 2);
        assert_eq!(m.info.welded_vertices, 2);
    }

    #[test]
    fn binary_facets_are_welded_in_first_seen_order() {
        let m = load(&binary(b"exported by hand", &SQUARE)).unwrap();
        assert_square(&m);
        assert_eq!(m.info.format, "stl (binary)");
    }

    #[test]
    fn binary_whose_header_starts_with_solid_is_read_as_binary() {
        let m = load(&binary(b"solid square", &SQUARE)).unwrap();
        assert_square(&m);
        assert_eq!(m.info.format, "stl (binary)");
    }

    #[test]
    fn ascii_facets_are_welded_in_first_seen_order() {
        let m = load(ascii(&SQUARE).as_bytes()).unwrap();
        assert_square(&m);
        assert_eq!(m.info.format, "stl (ascii)");
    }

    #[test]
    fn ascii_with_crlf_upper_case_tabs_and_several_solids() {
        let text = "\r\n SOLID a\r\nfacet normal 0 0 1\r\n\touter loop\r\nvertex 0 0 0\r\n\
                    vertex 1 0 0\r\nvertex 1 1 0\r\nendloop\r\nendfacet\r\nENDSOLID a\r\n\
                    solid\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\n\
                    vertex 0 1 0\nendloop\nendfacet\nendsolid\n";
        assert_square(&load(text.as_bytes()).unwrap());
    }

    #[test]
    fn ascii_keeps_full_precision_and_an_empty_solid_parses() {
        let text = "solid\nfacet normal 0 0 0\nouter loop\nvertex 0.1 0 0\nvertex 1 0 1e-300\n\
                    vertex 0 0.30000000000000004 0\nendloop\nendfacet\nendsolid\n";
        let m = load(text.as_bytes()).unwrap();
        assert_eq!(m.positions[0], [0.1, 0.0, 0.0]);
        assert_eq!(m.positions[1], [1.0, 0.0, 1e-300]);
        assert_eq!(m.positions[2], [0.0, 0.30000000000000004, 0.0]);
        let m = load(b"solid empty\nendsolid empty\n").unwrap();
        assert!(m.triangles.is_empty());
        let e = load_bytes(
            b"solid empty\nendsolid empty\n",
            Format::Stl,
            Path::new("t.stl"),
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::NoFaces);
    }

    #[test]
    fn negative_zero_welds_with_zero_and_near_misses_do_not() {
        let facets = [
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [
                [-0.0, 0.0, -0.0],
                [0.0, 1.0, 0.0],
                [1.0, 0.0, f32::from_bits(1)],
            ],
        ];
        let m = load(&binary(b"", &facets)).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.info.welded_vertices, 2);
        // -0.0 is stored as 0.0.
        assert!(m
            .positions
            .iter()
            .flatten()
            .all(|c| c.to_bits() != (-0.0f64).to_bits()));
    }

    #[test]
    fn facets_degenerate_after_welding_are_kept_as_faces_and_counted() {
        let facets = [
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        ];
        for bytes in [binary(b"", &facets), ascii(&facets).into_bytes()] {
            let m = load(&bytes).unwrap();
            assert_eq!(m.triangles, vec![[0, 1, 2]]);
            assert_eq!(m.face_count(), 2);
            assert_eq!(m.info.dropped_degenerate_triangles, 1);
            assert_eq!(m.info.welded_vertices, 3);
        }
    }

    #[test]
    fn load_bytes_dispatches_stl() {
        let m = load_bytes(
            &binary(b"", &SQUARE),
            Format::Stl,
            Path::new("t.stl"),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.triangles.len(), 2);
    }

    #[test]
    fn rejects_empty_and_unrecognisable_files() {
        assert_eq!(load_err(b"").0, LoadErrorKind::Empty);
        assert_eq!(load_err(b" \n\t\r\n").0, LoadErrorKind::Empty);
        let (kind, _) = load_err(b"ply\nformat ascii 1.0\n");
        assert!(matches!(kind, LoadErrorKind::WrongFormat(_)), "{kind:?}");
    }

    #[test]
    fn binary_count_larger_than_the_file_is_truncated_at_the_first_incomplete_facet() {
        let mut bytes = binary(b"", &SQUARE);
        bytes[80..84].copy_from_slice(&3u32.to_le_bytes());
        let (kind, loc) = load_err(&bytes);
        assert_eq!(kind, LoadErrorKind::Truncated);
        assert_eq!(loc, Some(Location::Byte(84 + 100)));
        // A lying count of four billion facets: rejected before allocating.
        bytes[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(load_err(&bytes).0, LoadErrorKind::Truncated);
        // The same with a `solid` header: the NUL bytes show it is binary.
        let mut bytes = binary(b"solid x", &SQUARE);
        bytes.truncate(bytes.len() - 10);
        let (kind, loc) = load_err(&bytes);
        assert_eq!(kind, LoadErrorKind::Truncated);
        assert_eq!(loc, Some(Location::Byte(84 + 50)));
    }

    #[test]
    fn binary_longer_than_its_count_is_the_wrong_format() {
        let mut bytes = binary(b"", &SQUARE);
        bytes.extend_from_slice(&[0; 7]);
        let (kind, loc) = load_err(&bytes);
        assert!(matches!(kind, LoadErrorKind::WrongFormat(_)), "{kind:?}");
        assert_eq!(loc, Some(Location::Byte(84 + 100)));
    }

    #[test]
    fn binary_non_finite_coordinates_name_their_byte() {
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut facets = SQUARE;
            facets[1][2][1] = bad;
            let (kind, loc) = load_err(&binary(b"", &facets));
            assert_eq!(kind, LoadErrorKind::NonFinite);
            // Facet 1, past its normal, corner 2, y.
            assert_eq!(loc, Some(Location::Byte(84 + 50 + 12 + 2 * 12 + 4)));
        }
        // NaN normals are ignored.
        let mut bytes = binary(b"", &SQUARE);
        bytes[84..88].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(load(&bytes).is_ok());
    }

    fn assert_ascii_error(text: &str, want: LoadErrorKind, line: usize) {
        let (kind, loc) = load_err(text.as_bytes());
        match want {
            LoadErrorKind::Syntax(_) => {
                assert!(
                    matches!(kind, LoadErrorKind::Syntax(_)),
                    "{text:?}: {kind:?}"
                )
            }
            want => assert_eq!(kind, want, "{text:?}"),
        }
        assert_eq!(loc, Some(Location::Line(line)), "{text:?}");
    }

    #[test]
    fn rejects_malformed_ascii_with_its_line() {
        let syntax = || LoadErrorKind::Syntax(String::new());
        let facet = |body: &str| format!("solid s\nfacet normal 0 0 1\nouter loop\n{body}");
        let v3 = "vertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n";
        // Two corners, then four.
        assert_ascii_error(
            &facet("vertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n"),
            LoadErrorKind::FaceTooSmall(2),
            6,
        );
        assert_ascii_error(&facet(&format!("{v3}vertex 1 1 1\nendloop\n")), syntax(), 7);
        assert_ascii_error(&facet("vertex 0 0\n"), syntax(), 4);
        assert_ascii_error(&facet("vertex 0 zero 0\n"), syntax(), 4);
        assert_ascii_error(&facet("vertex 0 0 0 0\n"), syntax(), 4);
        assert_ascii_error(&facet("vertex 0 nan 0\n"), LoadErrorKind::NonFinite, 4);
        assert_ascii_error(&facet("vertex 0 0 -inf\n"), LoadErrorKind::NonFinite, 4);
        assert_ascii_error(&facet(&format!("{v3}endfacet\n")), syntax(), 7);
        assert_ascii_error(&facet(&format!("{v3}endloop\nendsolid\n")), syntax(), 8);
        assert_ascii_error("solid s\nfacet 0 0 1\n", syntax(), 2);
        assert_ascii_error("solid s\nfacet normal 0 0\n", syntax(), 2);
        assert_ascii_error("solid s\nfacet normal 0 0 1\nvertex 0 0 0\n", syntax(), 3);
        assert_ascii_error("solid s\nfacet normal 0 0 1\nouter\n", syntax(), 3);
        assert_ascii_error("solid s\nvertex 0 0 0\n", syntax(), 2);
        assert_ascii_error("solid s\nendsolid s\nfacet normal 0 0 1\n", syntax(), 3);
        assert_ascii_error("solid s\nendsolid s\né\n", syntax(), 3);
        // Ends inside a solid: the line after the last, where more was expected.
        assert_ascii_error(&facet(v3), LoadErrorKind::Truncated, 7);
        assert_ascii_error(
            &facet(&format!("{v3}endloop\nendfacet\n")),
            LoadErrorKind::Truncated,
            9,
        );
    }

    #[test]
    fn enforces_vertex_and_triangle_limits() {
        let opts = |v, t| LoadOptions {
            max_vertices: v,
            max_triangles: t,
        };
        for bytes in [binary(b"", &SQUARE), ascii(&SQUARE).into_bytes()] {
            let e = parse(&bytes, Path::new("t.stl"), &opts(3, 10)).unwrap_err();
            assert_eq!(
                e.kind,
                LoadErrorKind::TooLarge {
                    what: "vertices",
                    count: 4,
                    limit: 3
                }
            );
            let e = parse(&bytes, Path::new("t.stl"), &opts(10, 1)).unwrap_err();
            assert!(
                matches!(
                    e.kind,
                    LoadErrorKind::TooLarge {
                        what: "triangles",
                        count: 2,
                        limit: 1
                    }
                ),
                "{:?}",
                e.kind
            );
            // Four welded vertices fit a limit of four, though the file has six corners.
            assert!(parse(&bytes, Path::new("t.stl"), &opts(4, 2)).is_ok());
        }
        let e = parse(&binary(b"", &SQUARE), Path::new("t.stl"), &opts(10, 1)).unwrap_err();
        assert_eq!(e.location, Some(Location::Byte(80)));
    }

    #[test]
    fn teapot_round_trips_through_binary_and_ascii_stl() {
        let path = crate::testing::shared_mesh_path("teapot");
        let bytes = std::fs::read(&path).unwrap();
        let obj = crate::mesh::obj::parse(&bytes, &path, &LoadOptions::default()).unwrap();
        assert_eq!(obj.triangles.len(), 6320);
        let facets: Vec<Facet> = obj
            .triangles
            .iter()
            .map(|t| t.map(|i| obj.positions[i as usize].map(|c| c as f32)))
            .collect();
        // Independent expectations: distinct f32 corner positions (+0 and -0 alike), and the
        // triangles whose three corners stay distinct.
        let key = |p: [f32; 3]| p.map(|c| (c + 0.0).to_bits());
        let distinct: HashSet<[u32; 3]> = facets.iter().flatten().map(|&p| key(p)).collect();
        let kept = facets
            .iter()
            .filter(|f| key(f[0]) != key(f[1]) && key(f[1]) != key(f[2]) && key(f[0]) != key(f[2]))
            .count();
        // The teapot's parts touch but no triangle collapses: all survive welding.
        assert_eq!(kept, obj.triangles.len());
        let text = ascii(&facets);
        for bytes in [binary(b"solid teapot", &facets), text.into_bytes()] {
            let m = load(&bytes).unwrap();
            assert_eq!(m.face_count(), facets.len());
            assert_eq!(m.positions.len(), distinct.len());
            assert_eq!(m.info.welded_vertices, 3 * facets.len() - distinct.len());
            assert_eq!(m.triangles.len(), kept);
            assert_eq!(m.info.dropped_degenerate_triangles, facets.len() - kept);
            // Every triangle's corners are where the facet put them.
            for (t, f) in m.triangles.iter().zip(facets.iter().filter(|f| {
                key(f[0]) != key(f[1]) && key(f[1]) != key(f[2]) && key(f[0]) != key(f[2])
            })) {
                for (&i, c) in t.iter().zip(f) {
                    assert_eq!(m.positions[i as usize], c.map(|x| x as f64));
                }
            }
        }
        println!(
            "teapot: {} triangles, {} distinct positions, {} kept",
            facets.len(),
            distinct.len(),
            kept
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn arbitrary_bytes_never_panic(
            bytes in proptest::collection::vec(any::<u8>(), 0..400),
            solid in any::<bool>(),
        ) {
            let input = if solid { [&b"solid "[..], &bytes].concat() } else { bytes };
            if let Ok(m) = load(&input) {
                prop_assert!(m.validate().is_ok());
            }
        }

        #[test]
        fn arbitrary_facet_counts_never_panic(
            count in any::<u32>(),
            len in 84usize..400,
        ) {
            let mut bytes = vec![0u8; len];
            bytes[80..84].copy_from_slice(&count.to_le_bytes());
            if let Ok(m) = load(&bytes) {
                prop_assert!(m.validate().is_ok());
            }
        }
    }
}
