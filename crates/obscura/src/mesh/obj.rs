//! Wavefront OBJ reader: `v`, `vt` and `f` statements, everything else ignored.
//!
//! Written by hand rather than with `tobj` because we need exactly the file's vertex order (tobj
//! re-indexes per material and model unless told otherwise), errors with line numbers, and
//! tolerance of bytes that are not UTF-8 anywhere outside `v`/`f` statements.
//!
//! Accepted: `f` corners as `i`, `i/t`, `i//n`, `i/t/n`; negative indices (relative to the vertices
//! read so far); n-gons (fan-triangulated from the first corner); CRLF line ends; `#` comments;
//! an optional `w` and vertex colours after `x y z`. Positive indices may refer to vertices that
//! appear later in the file (some exporters do this); they are checked once the file is read.
//!
//! Texture coordinates: `vt u [v [w]]` (v defaults to 0) and the `t` of `i/t` and `i/t/n`
//! corners (negative `t` counts back from the `vt` read so far) become [`Mesh::corner_uvs`],
//! with `v` flipped to glTF's downward convention. They are optional data: a face without `t`,
//! a `t` naming no `vt`, or a `vt` that does not parse leaves `corner_uvs` `None` instead of
//! failing the load.

use super::{LoadError, LoadErrorKind, LoadOptions, Location, Mesh};
use std::path::Path;

pub(crate) mod stream;

/// Parses OBJ bytes. See the module docs for what is accepted.
pub fn parse(bytes: &[u8], path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    let err =
        |line: usize, kind: LoadErrorKind| LoadError::new(path, Some(Location::Line(line)), kind);
    let mut positions: Vec<[f64; 3]> = Vec::new();
    // Faces as (line, first corner index into `corners`); corners are resolved 0-based indices
    // that may still be out of range (checked at the end for forward references).
    let mut corners: Vec<i64> = Vec::new();
    let mut faces: Vec<(usize, usize)> = Vec::new();
    // Texture coordinates as read (NaN for a `vt` that does not parse) and, per corner, its
    // resolved 0-based `vt` index (`None`: no usable `t`).
    let mut texcoords: Vec<[f32; 2]> = Vec::new();
    let mut corner_texcoords: Vec<Option<i64>> = Vec::new();
    let mut saw_statement = false;

    for (line_no, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_no + 1;
        let Some((keyword, mut tokens)) = statement(raw) else {
            continue;
        };
        saw_statement = true;
        match keyword {
            b"v" => {
                let p =
                    vertex(&mut tokens, positions.len(), options).map_err(|k| err(line_no, k))?;
                positions.push(p);
            }
            b"vt" => {
                let mut coordinate = |default: f64| match tokens.next() {
                    None => default,
                    Some(t) => parse_f64(t).unwrap_or(f64::NAN),
                };
                let u = coordinate(f64::NAN);
                let v = coordinate(0.0);
                texcoords.push([u as f32, (1.0 - v) as f32]);
            }
            b"f" | b"fo" => {
                let start = corners.len();
                for tok in tokens {
                    let (index, t) = corner(tok, positions.len(), texcoords.len())
                        .map_err(|k| err(line_no, k))?;
                    corners.push(index);
                    corner_texcoords.push(t);
                }
                face_size(corners.len() - start).map_err(|k| err(line_no, k))?;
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
            poly.push(in_range(c, nv).map_err(|k| err(line_no, k))?);
        }
        triangle_limit(mesh.triangles.len(), poly.len(), options).map_err(|k| err(line_no, k))?;
        mesh.push_polygon(&poly);
    }
    debug_assert_eq!(corner_texcoords.len(), mesh.polygons.len());
    mesh.corner_uvs = corner_texcoords
        .iter()
        .map(|t| {
            let uv = *texcoords.get(usize::try_from((*t)?).ok()?)?;
            uv.iter().all(|c| c.is_finite()).then_some(uv)
        })
        .collect::<Option<Vec<_>>>()
        .filter(|uvs| !uvs.is_empty());
    Ok(mesh)
}

// The per-line parser, shared by [`parse`] and the streaming reader ([`stream`]) so that both
// read a file the same way: the same values, the same indices, the same errors.

/// The tokens of a statement after its keyword.
pub(crate) struct Tokens<'a>(std::slice::Split<'a, u8, fn(&u8) -> bool>);

impl<'a> Iterator for Tokens<'a> {
    type Item = &'a [u8];
    fn next(&mut self) -> Option<&'a [u8]> {
        self.0.by_ref().find(|t| !t.is_empty())
    }
}

/// A line's statement (`raw` without its `\n`): its keyword and the tokens after it, without
/// the `#...` comment and a trailing `\r`; `None` for a blank or comment-only line.
pub(crate) fn statement(raw: &[u8]) -> Option<(&[u8], Tokens<'_>)> {
    let mut tokens = Tokens(strip_comment(raw).split(u8::is_ascii_whitespace as fn(&u8) -> bool));
    let keyword = tokens.next()?;
    Some((keyword, tokens))
}

/// A `v` statement's position (its first three coordinates, finite), the vertex after the
/// `read` so far, refused past `options.max_vertices`.
pub(crate) fn vertex(
    tokens: &mut Tokens<'_>,
    read: usize,
    options: &LoadOptions,
) -> Result<[f64; 3], LoadErrorKind> {
    let mut p = [0.0f64; 3];
    for (axis, c) in p.iter_mut().enumerate() {
        let tok = tokens.next().ok_or_else(|| {
            LoadErrorKind::Syntax(format!(
                "vertex has {axis} coordinates, expected at least 3"
            ))
        })?;
        *c = parse_f64(tok).ok_or_else(|| {
            LoadErrorKind::Syntax(format!(
                "cannot parse coordinate {:?}",
                String::from_utf8_lossy(tok)
            ))
        })?;
        if !c.is_finite() {
            return Err(LoadErrorKind::NonFinite);
        }
    }
    if read >= options.max_vertices {
        return Err(LoadErrorKind::TooLarge {
            what: "vertices",
            count: read as u64 + 1,
            limit: options.max_vertices as u64,
        });
    }
    Ok(p)
}

/// One corner of an `f` statement: its vertex as a 0-based index (a negative one counts back
/// from the `vertices` read so far; a positive one may still be out of range, a forward
/// reference checked by [`in_range`] once every vertex is read) and its `vt` (see
/// [`resolve_texcoord`]; `texcoords` read so far).
pub(crate) fn corner(
    tok: &[u8],
    vertices: usize,
    texcoords: usize,
) -> Result<(i64, Option<i64>), LoadErrorKind> {
    let mut parts = tok.split(|&b| b == b'/');
    let index_part = parts.next().unwrap_or(tok);
    let t = parts
        .next()
        .and_then(parse_i64)
        .and_then(|t| resolve_texcoord(t, texcoords));
    let idx = parse_i64(index_part).ok_or_else(|| {
        LoadErrorKind::Syntax(format!(
            "cannot parse face corner {:?}",
            String::from_utf8_lossy(tok)
        ))
    })?;
    let out_of_range = |index| LoadErrorKind::IndexOutOfRange { index, vertices };
    let resolved = match idx {
        0 => return Err(out_of_range(0)),
        i if i > 0 => i - 1,
        i => {
            let r = vertices as i64 + i;
            if r < 0 {
                return Err(out_of_range(i));
            }
            r
        }
    };
    Ok((resolved, t))
}

/// A face of `n` corners has at least three.
pub(crate) fn face_size(n: usize) -> Result<(), LoadErrorKind> {
    if n < 3 {
        return Err(LoadErrorKind::FaceTooSmall(n));
    }
    Ok(())
}

/// A resolved corner ([`corner`]) as an index into the file's `nv` vertices.
pub(crate) fn in_range(c: i64, nv: usize) -> Result<u32, LoadErrorKind> {
    if c as usize >= nv {
        return Err(LoadErrorKind::IndexOutOfRange {
            index: c + 1,
            vertices: nv,
        });
    }
    Ok(c as u32)
}

/// A polygon of `corners` corners after `kept` triangles stays within `options.max_triangles`.
pub(crate) fn triangle_limit(
    kept: usize,
    corners: usize,
    options: &LoadOptions,
) -> Result<(), LoadErrorKind> {
    let count = kept + corners - 2;
    if count > options.max_triangles {
        return Err(LoadErrorKind::TooLarge {
            what: "triangles",
            count: count as u64,
            limit: options.max_triangles as u64,
        });
    }
    Ok(())
}

/// A `vt` reference as a 0-based index: positive from the start, negative back from the
/// `vt_so_far` read so far (possibly out of range, checked at the end); `None` for 0.
fn resolve_texcoord(t: i64, vt_so_far: usize) -> Option<i64> {
    match t {
        0 => None,
        t if t > 0 => Some(t - 1),
        t => Some(vt_so_far as i64 + t).filter(|&r| r >= 0),
    }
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
    fn texture_coordinates_follow_the_corners_with_v_flipped() {
        let m = load(
            b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0.25\n\
              f 1/1 2/2 3/3\nf 1/1/1 3/3/1 4/4/1\n",
        )
        .unwrap();
        assert_eq!(
            m.corner_uvs,
            Some(vec![
                [0.0, 1.0],
                [1.0, 1.0],
                [1.0, 0.0],
                [0.0, 1.0],
                [1.0, 0.0],
                [0.25, 1.0]
            ])
        );
        m.validate().unwrap();
    }

    #[test]
    fn negative_texture_indices_count_back_from_the_vt_read_so_far() {
        let m =
            load(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 0.5 0\nf 1/-2 2/-1 3/-1\nvt 0.75 0.5\n")
                .unwrap();
        assert_eq!(m.corner_uvs, Some(vec![[0.0, 1.0], [0.5, 1.0], [0.5, 1.0]]));
    }

    #[test]
    fn a_seam_vertex_keeps_one_uv_per_corner() {
        // Vertex 1 is used with vt 2 in the first face and vt 3 in the second.
        let m = load(
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0.5 0.5\n\
              f 1/1 2/2 3/3\nf 2/4 4/4 3/3\n",
        )
        .unwrap();
        let uvs = m.corner_uvs.unwrap();
        assert_eq!(m.polygons[1], 1);
        assert_eq!(uvs[1], [1.0, 1.0]);
        assert_eq!(m.polygons[3], 1);
        assert_eq!(uvs[3], [0.5, 0.5]);
    }

    #[test]
    fn missing_or_bad_texture_coordinates_give_none_not_an_error() {
        for text in [
            &b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"[..],
            // One face without t.
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\n",
            // A t past the vt list, t = 0, a t too negative, an unparsable t and vt.
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/5\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/0\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/-2\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/x\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 nan\nvt q\nf 1/1 2/1 3/2\n",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt\nf 1/1 2/1 3/1\n",
        ] {
            let m = load(text).unwrap();
            assert_eq!(m.corner_uvs, None, "{}", String::from_utf8_lossy(text));
            assert_eq!(m.triangles.len(), m.face_count());
        }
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
