//! Wavefront OBJ reader: `v` and `f` statements, everything else ignored.
//!
//! Written by hand rather than with `tobj` because we need exactly the file's vertex order (tobj
//! re-indexes per material and model unless told otherwise), errors with line numbers, and
//! tolerance of bytes that are not UTF-8 anywhere outside `v`/`f` statements.
//!
//! Accepted: `f` corners as `i`, `i/t`, `i//n`, `i/t/n`; negative indices (relative to the vertices
//! read so far); n-gons (fan-triangulated from the first corner); CRLF line ends; `#` comments;
//! an optional `w` and vertex colours after `x y z`. Positive indices may refer to vertices that
//! appear later in the file (some exporters do this); they are checked once the file is read.

use super::{LoadError, LoadErrorKind, LoadOptions, Location, Mesh};
use std::path::Path;

/// Parses OBJ bytes. See the module docs for what is accepted.
pub fn parse(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    let err =
        |line: usize, kind: LoadErrorKind| LoadError::new(path, Some(Location::Line(line)), kind);
    let mut positions: Vec<[f64; 3]> = Vec::new();
    // Faces as (line, first corner index into `corners`); corners are resolved 0-based indices
    // that may still be out of range (checked at the end for forward references).
    let mut corners: Vec<i64> = Vec::new();
    let mut faces: Vec<(usize, usize)> = Vec::new();
    let mut saw_statement = false;

    for (line_no, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_no + 1;
        let line = strip_comment(raw);
        let mut tokens = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        let Some(keyword) = tokens.next() else {
            continue;
        };
        saw_statement = true;
        match keyword {
            b"v" => {
                let mut p = [0.0f64; 3];
                for (axis, c) in p.iter_mut().enumerate() {
                    let tok = tokens.next().ok_or_else(|| {
                        err(
                            line_no,
                            LoadErrorKind::Syntax(format!(
                                "vertex has {axis} coordinates, expected at least 3"
                            )),
                        )
                    })?;
                    *c = parse_f64(tok).ok_or_else(|| {
                        err(
                            line_no,
                            LoadErrorKind::Syntax(format!(
                                "cannot parse coordinate {:?}",
                                String::from_utf8_lossy(tok)
                            )),
                        )
                    })?;
                    if !c.is_finite() {
                        return Err(err(line_no, LoadErrorKind::NonFinite));
                    }
                }
                if positions.len() >= options.max_vertices {
                    return Err(err(
                        line_no,
                        LoadErrorKind::TooLarge {
                            what: "vertices",
                            count: positions.len() as u64 + 1,
                            limit: options.max_vertices as u64,
                        },
                    ));
                }
                positions.push(p);
            }
            b"f" | b"fo" => {
                let start = corners.len();
                for tok in tokens {
                    let index_part = tok.split(|&b| b == b'/').next().unwrap_or(tok);
                    let idx = parse_i64(index_part).ok_or_else(|| {
                        err(
                            line_no,
                            LoadErrorKind::Syntax(format!(
                                "cannot parse face corner {:?}",
                                String::from_utf8_lossy(tok)
                            )),
                        )
                    })?;
                    let resolved = match idx {
                        0 => {
                            return Err(err(
                                line_no,
                                LoadErrorKind::IndexOutOfRange {
                                    index: 0,
                                    vertices: positions.len(),
                                },
                            ))
                        }
                        i if i > 0 => i - 1,
                        i => {
                            let r = positions.len() as i64 + i;
                            if r < 0 {
                                return Err(err(
                                    line_no,
                                    LoadErrorKind::IndexOutOfRange {
                                        index: i,
                                        vertices: positions.len(),
                                    },
                                ));
                            }
                            r
                        }
                    };
                    corners.push(resolved);
                }
                let n = corners.len() - start;
                if n < 3 {
                    return Err(err(line_no, LoadErrorKind::FaceTooSmall(n)));
                }
                faces.push((line_no, start));
            }
            _ => {}
        }
    }

    if !saw_statement {
        return Err(LoadError::new(path, None, LoadErrorKind::Empty));
    }
    let mut mesh = Mesh {
        positions,
        polygon_starts: vec![0],
        ..Mesh::default()
    };
    mesh.info.format = "obj".into();
    let nv = mesh.positions.len();
    let mut poly: Vec<u32> = Vec::new();
    for (k, &(line_no, start)) in faces.iter().enumerate() {
        let end = faces.get(k + 1).map_or(corners.len(), |f| f.1);
        poly.clear();
        for &c in &corners[start..end] {
            if c as usize >= nv {
                return Err(err(
                    line_no,
                    LoadErrorKind::IndexOutOfRange {
                        index: c + 1,
                        vertices: nv,
                    },
                ));
            }
            poly.push(c as u32);
        }
        if mesh.triangles.len() + poly.len() - 2 > options.max_triangles {
            return Err(err(
                line_no,
                LoadErrorKind::TooLarge {
                    what: "triangles",
                    count: (mesh.triangles.len() + poly.len() - 2) as u64,
                    limit: options.max_triangles as u64,
                },
            ));
        }
        mesh.push_polygon(&poly);
    }
    Ok(mesh)
}

/// The statement part of a line: without `#...` and without a trailing `\r`.
fn strip_comment(line: &[u8]) -> &[u8] {
    let line = match line.iter().position(|&b| b == b'#') {
        Some(p) => &line[..p],
        None => line,
    };
    line.strip_suffix(b"\r").unwrap_or(line)
}

fn parse_f64(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

fn parse_i64(tok: &[u8]) -> Option<i64> {
    std::str::from_utf8(tok).ok()?.parse::<i64>().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &[u8]) -> Result<Mesh, LoadError> {
        parse(text, Path::new("t.obj"), &LoadOptions::default())
    }

    #[test]
    fn reads_all_corner_forms_and_negative_indices() {
        let m = load(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2/5 3//7\nf -4/1/1 -2/2/2 -1/3/3\n")
            .unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.face_count(), 2);
    }

    #[test]
    fn fans_ngons_from_first_vertex() {
        let m = load(b"v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\n").unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        assert_eq!(m.face(0), &[0, 1, 2, 3, 4]);
    }

    #[test]
    fn crlf_and_non_utf8_comments() {
        let m = load(b"# caf\xe9 \xff\xfe\r\nv 0 0 0\r\nv 1 0 0\r\nv 0 1 0 # x\xff\r\nf 1 2 3\r\n")
            .unwrap();
        assert_eq!(m.triangles.len(), 1);
    }

    #[test]
    fn rejects_index_zero_and_too_negative() {
        let e = load(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").unwrap_err();
        assert_eq!(e.location, Some(Location::Line(4)));
        assert!(matches!(
            e.kind,
            LoadErrorKind::IndexOutOfRange { index: 0, .. }
        ));
        let e = load(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n").unwrap_err();
        assert!(matches!(
            e.kind,
            LoadErrorKind::IndexOutOfRange { index: -4, .. }
        ));
        let e = load(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap_err();
        assert!(matches!(
            e.kind,
            LoadErrorKind::IndexOutOfRange {
                index: 9,
                vertices: 3
            }
        ));
    }

    #[test]
    fn rejects_bad_coordinates_and_small_faces() {
        assert!(matches!(
            load(b"v 0 nan 0\n").unwrap_err().kind,
            LoadErrorKind::NonFinite
        ));
        assert!(matches!(
            load(b"v 0 inf 0\n").unwrap_err().kind,
            LoadErrorKind::NonFinite
        ));
        assert!(matches!(
            load(b"v 0 x 0\n").unwrap_err().kind,
            LoadErrorKind::Syntax(_)
        ));
        assert!(matches!(
            load(b"v 0 0\n").unwrap_err().kind,
            LoadErrorKind::Syntax(_)
        ));
        let e = load(b"v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::FaceTooSmall(2));
        assert_eq!(e.location, Some(Location::Line(3)));
        assert_eq!(load(b"").unwrap_err().kind, LoadErrorKind::Empty);
        assert_eq!(
            load(b"# only a comment\n\n").unwrap_err().kind,
            LoadErrorKind::Empty
        );
    }

    #[test]
    fn forward_references_are_allowed() {
        let m = load(b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn degenerate_triangles_are_dropped_and_counted() {
        let m = load(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\n").unwrap();
        assert_eq!(m.triangles.len(), 1);
        assert_eq!(m.info.dropped_degenerate_triangles, 1);
        assert_eq!(m.face_count(), 2);
    }

    #[test]
    fn vertex_limit_is_enforced() {
        let opts = LoadOptions {
            max_vertices: 2,
            ..LoadOptions::default()
        };
        let e = parse(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            Path::new("t.obj"),
            &opts,
        )
        .unwrap_err();
        assert!(matches!(e.kind, LoadErrorKind::TooLarge { .. }));
    }
}
