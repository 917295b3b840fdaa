//! The PLY reader's tests: files built in code in all three encodings for each rule of the
//! module docs, malformed files naming their line or byte, a real mesh round-tripped, and
//! fuzzing.

use super::*;
use crate::mesh::{load_bytes, Format};
use crate::testing::encode::{ply_raw, PlyFormat, PlyValue as V};
use crate::testing::UNIT_SQUARE as SQUARE;
use proptest::prelude::*;

const FORMATS: [&str; 3] = ["ascii", "binary_little_endian", "binary_big_endian"];

/// A PLY file: `ply`, the format line (`format` is its name), `header` (element and property
/// lines), `end_header`, then `records` (one per element record, in file order) in that
/// encoding.
fn ply(format: &str, header: &str, records: &[Vec<V>]) -> Vec<u8> {
    let format = PlyFormat::ALL
        .into_iter()
        .find(|f| f.name() == format)
        .unwrap_or_else(|| panic!("no PLY format {format}"));
    ply_raw(format, header, records)
}

fn load(bytes: &[u8]) -> Result<Mesh, LoadError> {
    parse(bytes, Path::new("t.ply"), &LoadOptions::default())
}

fn load_err(bytes: &[u8]) -> (LoadErrorKind, Option<Location>) {
    let e = load(bytes).expect_err("the file should be rejected");
    assert_eq!(e.path, Path::new("t.ply"));
    (e.kind, e.location)
}

fn vf(p: [f32; 3]) -> Vec<V> {
    p.iter().map(|&c| V::F32(c)).collect()
}

fn face_i32(idx: &[i32]) -> Vec<V> {
    let mut r = vec![V::U8(idx.len() as u8)];
    r.extend(idx.iter().map(|&i| V::I32(i)));
    r
}

const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";
const FACE: &str = "property list uchar int vertex_indices\n";

/// A unit square (4 vertices, one quad) plus a triangle on it, in `format`.
fn square(format: &str) -> Vec<u8> {
    ply(
        format,
        &format!("element vertex 4\n{XYZ}element face 2\n{FACE}"),
        &[
            vf([0.0, 0.0, 0.0]),
            vf([1.0, 0.0, 0.0]),
            vf([1.0, 1.0, 0.0]),
            vf([0.0, 1.0, 0.0]),
            face_i32(&[0, 1, 2, 3]),
            face_i32(&[3, 2, 1]),
        ],
    )
}

#[test]
fn reads_the_same_mesh_in_all_three_formats() {
    for format in FORMATS {
        let m = load(&square(format)).unwrap();
        assert_eq!(m.positions, SQUARE, "{format}");
        assert_eq!(
            m.triangles,
            vec![[0, 1, 2], [0, 2, 3], [3, 2, 1]],
            "{format}"
        );
        assert_eq!(m.face_count(), 2);
        assert_eq!(m.face(0), &[0, 1, 2, 3]);
        assert_eq!(m.info.format, format!("ply ({format})"));
        assert_eq!(m.info.dropped_degenerate_triangles, 0);
    }
}

#[test]
fn load_bytes_dispatches_ply() {
    let m = load_bytes(
        &square("ascii"),
        Format::Ply,
        Path::new("t.ply"),
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(m.triangles.len(), 3);
}

#[test]
fn double_coordinates_among_other_properties_including_lists() {
    // x, y, z as doubles at positions 1, 3 and 5, around a uchar, a float and a float list.
    let header = "element vertex 3\nproperty uchar red\nproperty double x\nproperty float nx\n\
                  property double y\nproperty list uchar float extra\nproperty double z\n\
                  element face 1\nproperty list uchar int vertex_indices\n";
    let p = [
        [0.1, -2.5e-7, 3.0],
        [1.0 / 3.0, 7.0, -0.2],
        [12345.678901234, 0.0, 1e-300],
    ];
    let rec = |p: [f64; 3], n: u8| {
        let mut r = vec![
            V::U8(200),
            V::F64(p[0]),
            V::F32(-1.5),
            V::F64(p[1]),
            V::U8(n),
        ];
        r.extend((0..n).map(|i| V::F32(i as f32)));
        r.push(V::F64(p[2]));
        r
    };
    for format in FORMATS {
        let bytes = ply(
            format,
            header,
            &[
                rec(p[0], 0),
                rec(p[1], 2),
                rec(p[2], 5),
                face_i32(&[0, 1, 2]),
            ],
        );
        let m = load(&bytes).unwrap();
        // Rust prints the shortest round-tripping decimal, so ascii is exact too.
        assert_eq!(m.positions, p, "{format}");
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
    }
}

#[test]
fn integer_coordinates_are_accepted() {
    let bytes = ply(
        "binary_little_endian",
        "element vertex 3\nproperty short x\nproperty uchar y\nproperty int z\n\
         element face 1\nproperty list uchar int vertex_indices\n",
        &[
            vec![V::I16(-3), V::U8(250), V::I32(-70000)],
            vec![V::I16(1), V::U8(0), V::I32(0)],
            vec![V::I16(0), V::U8(1), V::I32(0)],
            face_i32(&[0, 1, 2]),
        ],
    );
    let m = load(&bytes).unwrap();
    assert_eq!(m.positions[0], [-3.0, 250.0, -70000.0]);
}

#[test]
fn unknown_elements_before_between_and_after_are_skipped() {
    let header = format!(
        "element material 2\nproperty list int uchar name\nproperty double shininess\n\
         property list ushort double weights\n\
         element nothing 1000000\n\
         element vertex 3\n{XYZ}\
         element camera 1\nproperty float fov\nproperty list char short ids\n\
         element face 1\nproperty float quality\nproperty list uchar uint vertex_indices\n\
         property list uchar float texcoord\n\
         element edge 2\nproperty int vertex1\nproperty int vertex2\nproperty uchar red\n"
    );
    let records = vec![
        vec![
            V::I32(3),
            V::U8(1),
            V::U8(2),
            V::U8(3),
            V::F64(0.5),
            V::U16(0),
        ],
        vec![V::I32(0), V::F64(0.5), V::U16(2), V::F64(1.0), V::F64(2.0)],
        vf([0.0, 0.0, 0.0]),
        vf([1.0, 0.0, 0.0]),
        vf([0.0, 1.0, 0.0]),
        vec![V::F32(60.0), V::I8(2), V::I16(-7), V::I16(9)],
        vec![
            V::F32(0.9),
            V::U8(3),
            V::U32(2),
            V::U32(1),
            V::U32(0),
            V::U8(6),
            V::F32(0.0),
            V::F32(0.0),
            V::F32(1.0),
            V::F32(0.0),
            V::F32(0.0),
            V::F32(1.0),
        ],
        vec![V::I32(0), V::I32(1), V::U8(5)],
        vec![V::I32(1), V::I32(2), V::U8(5)],
    ];
    for format in FORMATS {
        let m = load(&ply(format, &header, &records)).unwrap();
        assert_eq!(
            m.positions,
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        );
        assert_eq!(m.triangles, vec![[2, 1, 0]], "{format}");
    }
}

#[test]
fn face_lists_of_every_integer_type() {
    let types = [
        ("char", V::I8 as fn(i8) -> V),
        ("uchar", |x| V::U8(x as u8)),
        ("short", |x| V::I16(x.into())),
        ("ushort", |x| V::U16(x as u16)),
        ("int", |x| V::I32(x.into())),
        ("uint", |x| V::U32(x as u32)),
        ("int8", V::I8),
        ("uint8", |x| V::U8(x as u8)),
        ("int16", |x| V::I16(x.into())),
        ("uint16", |x| V::U16(x as u16)),
        ("int32", |x| V::I32(x.into())),
        ("uint32", |x| V::U32(x as u32)),
    ];
    for format in FORMATS {
        for (count_name, count) in types {
            for (item_name, item) in types {
                let header = format!(
                    "element vertex 4\n{XYZ}element face 1\n\
                     property list {count_name} {item_name} vertex_indices\n"
                );
                let mut face = vec![count(4)];
                face.extend([0, 1, 2, 3].map(item));
                let records: Vec<Vec<V>> = SQUARE
                    .iter()
                    .map(|p| vf(p.map(|c| c as f32)))
                    .chain([face])
                    .collect();
                let m = load(&ply(format, &header, &records)).unwrap();
                assert_eq!(
                    m.triangles,
                    vec![[0, 1, 2], [0, 2, 3]],
                    "{format} {count_name} {item_name}"
                );
            }
        }
    }
}

#[test]
fn float_coordinate_aliases_are_accepted() {
    let header = "element vertex 3\nproperty float32 x\nproperty float32 y\nproperty float64 z\n\
                  element face 1\nproperty list uint8 int32 vertex_index\n";
    let rec = |x: f32, y: f32, z: f64| vec![V::F32(x), V::F32(y), V::F64(z)];
    for format in FORMATS {
        let m = load(&ply(
            format,
            header,
            &[
                rec(0.0, 0.0, 0.0),
                rec(1.0, 0.0, 0.0),
                rec(0.0, 1.0, 0.5),
                face_i32(&[0, 1, 2]),
            ],
        ))
        .unwrap();
        assert_eq!(m.positions[2], [0.0, 1.0, 0.5]);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
    }
}

#[test]
fn faces_may_come_before_vertices() {
    for format in FORMATS {
        let bytes = ply(
            format,
            &format!("element face 1\n{FACE}element vertex 3\n{XYZ}"),
            &[
                face_i32(&[0, 1, 2]),
                vf([0.0, 0.0, 0.0]),
                vf([1.0, 0.0, 0.0]),
                vf([0.0, 1.0, 0.0]),
            ],
        );
        let m = load(&bytes).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
    }
}

#[test]
fn crlf_header_comments_obj_info_and_blank_ascii_lines() {
    let text = "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info a b c\r\n\
                element vertex 3\r\nproperty float x\r\nproperty float y\r\n\
                property float z\r\nelement face 1\r\nproperty list uchar int vertex_indices\r\n\
                end_header\r\n0 0 0\r\n\r\n1 0 0\r\n  0 1 0  \r\n3 0 1 2\r\n";
    let m = load(text.as_bytes()).unwrap();
    assert_eq!(m.positions[2], [0.0, 1.0, 0.0]);
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
}

#[test]
fn crlf_header_before_binary_data() {
    let mut bytes = square("binary_little_endian");
    let text = String::from_utf8_lossy(&bytes[..bytes.len() - 64 - 22]).replace('\n', "\r\n");
    let data = bytes.split_off(bytes.len() - 64 - 22);
    let mut crlf = text.into_bytes();
    crlf.extend(data);
    let m = load(&crlf).unwrap();
    assert_eq!(m.positions, SQUARE);
    assert_eq!(m.triangles.len(), 3);
}

#[test]
fn degenerate_face_triangles_are_dropped_and_counted() {
    let bytes = ply(
        "ascii",
        &format!("element vertex 4\n{XYZ}element face 2\n{FACE}"),
        &[
            vf([0.0, 0.0, 0.0]),
            vf([1.0, 0.0, 0.0]),
            vf([1.0, 1.0, 0.0]),
            vf([0.0, 1.0, 0.0]),
            face_i32(&[0, 1, 1, 2]),
            face_i32(&[2, 3, 0]),
        ],
    );
    let m = load(&bytes).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [2, 3, 0]]);
    assert_eq!(m.info.dropped_degenerate_triangles, 1);
    assert_eq!(m.face_count(), 2);
}

/// Nine vertices on a line (positions do not matter to the strip order).
fn strips(format: &str, lists: &[&[i32]]) -> Vec<u8> {
    let mut records: Vec<Vec<V>> = (0..9)
        .map(|i| vf([i as f32, (i % 2) as f32, 0.0]))
        .collect();
    for l in lists {
        let mut r = vec![V::I32(l.len() as i32)];
        r.extend(l.iter().map(|&i| V::I32(i)));
        records.push(r);
    }
    ply(
        format,
        &format!(
            "element vertex 9\n{XYZ}element tristrips {}\n\
             property list int int vertex_indices\n",
            lists.len()
        ),
        &records,
    )
}

#[test]
fn tristrips_alternate_winding_and_restart_at_minus_one() {
    // Strip 0 1 2 3: (0,1,2), then odd (1,2,3) -> (2,1,3).
    // Strip 4 5 6 6 7 8: (4,5,6); (5,6,6) and (6,6,7) are degenerate joins; odd k = 3:
    // (6,7,8) -> (7,6,8).
    for format in FORMATS {
        let m = load(&strips(format, &[&[0, 1, 2, 3, -1, 4, 5, 6, 6, 7, 8]])).unwrap();
        assert_eq!(
            m.triangles,
            vec![[0, 1, 2], [2, 1, 3], [4, 5, 6], [7, 6, 8]],
            "{format}"
        );
        assert_eq!(m.info.dropped_degenerate_triangles, 2);
        // Each kept strip triangle is a 3-gon face, so output can write it.
        assert_eq!(m.face_count(), 4);
        assert_eq!(m.face(1), &[2, 1, 3]);
    }
}

#[test]
fn tristrips_short_strips_and_several_records() {
    // A strip of two vertices yields nothing; a trailing -1 is harmless; a second record
    // starts a new strip (parity resets).
    let m = load(&strips(
        "binary_big_endian",
        &[&[0, 1, -1, 2, 3, 4, 5, -1], &[5, 6, 7, 8]],
    ))
    .unwrap();
    assert_eq!(
        m.triangles,
        vec![[2, 3, 4], [4, 3, 5], [5, 6, 7], [7, 6, 8]]
    );
    assert_eq!(m.info.dropped_degenerate_triangles, 0);
}

#[test]
fn tristrips_and_faces_together() {
    let mut records: Vec<Vec<V>> = (0..4)
        .map(|i| vf([i as f32, (i / 2) as f32, 0.0]))
        .collect();
    records.push(face_i32(&[0, 1, 2]));
    records.push(vec![V::I32(3), V::I32(1), V::I32(2), V::I32(3)]);
    let bytes = ply(
        "ascii",
        &format!(
            "element vertex 4\n{XYZ}element face 1\n{FACE}element tristrips 1\n\
             property list int int vertex_indices\n"
        ),
        &records,
    );
    let m = load(&bytes).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [1, 2, 3]]);
}

#[test]
fn rejects_files_that_are_not_ply() {
    assert_eq!(load_err(b"").0, LoadErrorKind::Empty);
    for bad in [
        &b"plx\nformat ascii 1.0\n"[..],
        b"solid x\n",
        b"ply format ascii\n",
        b"\0\0\0",
    ] {
        let (kind, loc) = load_err(bad);
        assert!(matches!(kind, LoadErrorKind::WrongFormat(_)), "{kind:?}");
        assert_eq!(loc, Some(Location::Line(1)));
    }
}

fn assert_syntax_at(text: &str, line: usize) {
    let (kind, loc) = load_err(text.as_bytes());
    assert!(
        matches!(kind, LoadErrorKind::Syntax(_)),
        "{text:?}: {kind:?}"
    );
    assert_eq!(loc, Some(Location::Line(line)), "{text:?}");
}

#[test]
fn rejects_bad_header_lines_with_their_line() {
    assert_syntax_at("ply\nformat utf16 1.0\nend_header\n", 2);
    assert_syntax_at("ply\nformat ascii 2.0\nend_header\n", 2);
    assert_syntax_at("ply\nformat ascii\nend_header\n", 2);
    assert_syntax_at("ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n", 3);
    assert_syntax_at("ply\nend_header\n", 2);
    assert_syntax_at("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n", 3);
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement vertex 99999999999999999999\n",
        3,
    );
    assert_syntax_at("ply\nformat ascii 1.0\nelement vertex\nend_header\n", 3);
    assert_syntax_at("ply\nformat ascii 1.0\nproperty float x\nend_header\n", 3);
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty quad x\nend_header\n",
        4,
    );
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float\nend_header\n",
        4,
    );
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement face 0\nproperty list float int vertex_indices\n",
        4,
    );
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int\nend_header\n",
        4,
    );
    assert_syntax_at("ply\nformat ascii 1.0\nelements vertex 3\nend_header\n", 3);
    assert_syntax_at("ply\nformat ascii 1.0\nend_header now\n", 3);
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement vertex 0\nelement vertex 0\nend_header\n",
        4,
    );
}

#[test]
fn rejects_a_header_without_end_header() {
    assert_syntax_at("ply\nformat ascii 1.0\nelement vertex 3\n", 3);
    assert_syntax_at("ply", 1);
}

#[test]
fn rejects_elements_we_need_without_their_properties() {
    // The error names the element's header line.
    assert_syntax_at(
        "ply\nformat ascii 1.0\ncomment\nelement vertex 1\nproperty float x\n\
         property float y\nend_header\n0 0\n",
        4,
    );
    assert_syntax_at(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\n\
         property float y\nproperty float z\nend_header\n",
        3,
    );
    assert_syntax_at(
        &format!("ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}element face 0\nproperty list uchar int corners\nend_header\n"),
        7,
    );
    assert_syntax_at(
        &format!("ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}element face 0\nproperty list uchar float vertex_indices\nend_header\n"),
        7,
    );
    assert_syntax_at(
        &format!("ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}element face 0\nproperty int vertex_indices\nend_header\n"),
        7,
    );
}

#[test]
fn rejects_counts_the_file_cannot_hold_before_allocating() {
    for format in FORMATS {
        // Four billion vertices of 12 bytes in a file of a few hundred bytes.
        let bytes = ply(
            format,
            &format!("element vertex 4000000000\n{XYZ}element face 1\n{FACE}"),
            &[vf([0.0; 3]), face_i32(&[0, 0, 0])],
        );
        let (kind, loc) = load_err(&bytes);
        assert_eq!(kind, LoadErrorKind::Truncated, "{format}");
        assert_eq!(loc, Some(Location::Line(3)));
        // A huge count on a later element, and on one we skip.
        for el in ["face 18446744073709551615", "junk 1000000000"] {
            let header = format!("element vertex 3\n{XYZ}element {el}\n{FACE}");
            let verts = [vf([0.0; 3]), vf([1.0, 0.0, 0.0]), vf([0.0, 1.0, 0.0])];
            let (kind, loc) = load_err(&ply(format, &header, &verts));
            assert_eq!(kind, LoadErrorKind::Truncated, "{format} {el}");
            assert_eq!(loc, Some(Location::Line(7)));
        }
    }
}

#[test]
fn enforces_vertex_and_triangle_limits() {
    let bytes = square("binary_little_endian");
    let opts = |v, t| LoadOptions {
        max_vertices: v,
        max_triangles: t,
    };
    let e = parse(&bytes, Path::new("t.ply"), &opts(3, 100)).unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::TooLarge {
            what: "vertices",
            count: 4,
            limit: 3
        }
    );
    assert_eq!(e.location, Some(Location::Line(3)));
    let e = parse(&bytes, Path::new("t.ply"), &opts(100, 1)).unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::TooLarge {
            what: "faces",
            count: 2,
            limit: 1
        }
    );
    // Two faces but three triangles: the quad and the triangle do not both fit in 2.
    let e = parse(&bytes, Path::new("t.ply"), &opts(100, 2)).unwrap_err();
    assert_eq!(
        e.kind,
        LoadErrorKind::TooLarge {
            what: "triangles",
            count: 3,
            limit: 2
        }
    );
    assert_eq!(e.location, Some(Location::Element("face", 1)));
    assert!(parse(&bytes, Path::new("t.ply"), &opts(4, 3)).is_ok());
    // Strip triangles count too.
    let e = parse(
        &strips("ascii", &[&[0, 1, 2, 3, 4]]),
        Path::new("t.ply"),
        &opts(100, 2),
    )
    .unwrap_err();
    assert!(matches!(
        e.kind,
        LoadErrorKind::TooLarge {
            what: "triangles",
            ..
        }
    ));
}

#[test]
fn truncated_binary_data_names_the_byte() {
    for format in ["binary_little_endian", "binary_big_endian"] {
        let full = square(format);
        // Cut into the last int of the last face: the read starts 4 bytes before the end.
        let cut = &full[..full.len() - 2];
        let (kind, loc) = load_err(cut);
        assert_eq!(kind, LoadErrorKind::Truncated, "{format}");
        assert_eq!(loc, Some(Location::Byte(full.len() as u64 - 4)));
        // Cut inside the vertex data: the up-front size check names the vertex element.
        let header_len = full.len() - 4 * 12 - (1 + 16) - (1 + 12);
        let (kind, loc) = load_err(&full[..header_len + 3 * 12 + 4]);
        assert_eq!(kind, LoadErrorKind::Truncated);
        assert_eq!(loc, Some(Location::Line(3)));
    }
}

#[test]
fn truncated_ascii_data_names_the_line() {
    let full = square("ascii");
    let text = String::from_utf8(full).unwrap();
    // Nine header lines, four vertex lines, two face lines. Drop the last face (line 15):
    // the reader runs out looking for it.
    let cut = text.trim_end().rsplit_once('\n').unwrap().0.to_string() + "\n";
    let (kind, loc) = load_err(cut.as_bytes());
    assert_eq!(kind, LoadErrorKind::Truncated);
    assert_eq!(loc, Some(Location::Line(15)));
}

#[test]
fn rejects_out_of_range_indices_naming_the_face() {
    for format in FORMATS {
        for (bad, index) in [(4, 4i64), (-1, -1), (i32::MAX, i32::MAX as i64)] {
            let bytes = ply(
                format,
                &format!("element vertex 4\n{XYZ}element face 2\n{FACE}"),
                &[
                    vf([0.0; 3]),
                    vf([1.0, 0.0, 0.0]),
                    vf([0.0, 1.0, 0.0]),
                    vf([1.0, 1.0, 0.0]),
                    face_i32(&[0, 1, 2]),
                    face_i32(&[1, bad, 2]),
                ],
            );
            let (kind, loc) = load_err(&bytes);
            assert_eq!(
                kind,
                LoadErrorKind::IndexOutOfRange { index, vertices: 4 },
                "{format}"
            );
            assert_eq!(loc, Some(Location::Element("face", 1)));
        }
    }
    // In strips, -1 is a restart but other negatives are errors.
    let (kind, loc) = load_err(&strips("ascii", &[&[0, 1, 2], &[0, 1, -2]]));
    assert_eq!(
        kind,
        LoadErrorKind::IndexOutOfRange {
            index: -2,
            vertices: 9
        }
    );
    assert_eq!(loc, Some(Location::Element("tristrips", 1)));
    let (_, loc) = load_err(&strips("binary_little_endian", &[&[0, 1, 9]]));
    assert_eq!(loc, Some(Location::Element("tristrips", 0)));
}

#[test]
fn rejects_faces_with_fewer_than_three_vertices() {
    for format in FORMATS {
        for n in [0usize, 1, 2] {
            let idx: Vec<i32> = (0..n as i32).collect();
            let bytes = ply(
                format,
                &format!("element vertex 3\n{XYZ}element face 2\n{FACE}"),
                &[
                    vf([0.0; 3]),
                    vf([1.0, 0.0, 0.0]),
                    vf([0.0, 1.0, 0.0]),
                    face_i32(&[0, 1, 2]),
                    face_i32(&idx),
                ],
            );
            let (kind, loc) = load_err(&bytes);
            assert_eq!(kind, LoadErrorKind::FaceTooSmall(n), "{format}");
            assert_eq!(loc, Some(Location::Element("face", 1)));
        }
    }
}

#[test]
fn rejects_non_finite_coordinates() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for format in ["binary_little_endian", "binary_big_endian"] {
            let bytes = ply(
                format,
                &format!("element vertex 3\n{XYZ}element face 1\n{FACE}"),
                &[
                    vf([0.0; 3]),
                    vf([1.0, bad, 0.0]),
                    vf([0.0, 1.0, 0.0]),
                    face_i32(&[0, 1, 2]),
                ],
            );
            let header_len = bytes.len() - 3 * 12 - 13;
            let (kind, loc) = load_err(&bytes);
            assert_eq!(kind, LoadErrorKind::NonFinite);
            // The vertex's record starts after the first 12 bytes.
            assert_eq!(loc, Some(Location::Byte(header_len as u64 + 12)));
        }
    }
    for bad in ["nan", "inf", "-infinity", "1e999"] {
        let text = format!("ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}end_header\n0 {bad} 0\n");
        let (kind, loc) = load_err(text.as_bytes());
        assert_eq!(kind, LoadErrorKind::NonFinite, "{bad}");
        assert_eq!(loc, Some(Location::Line(8)));
    }
    // A NaN in a property we skip is not our business.
    let bytes = ply(
        "binary_little_endian",
        &format!("element vertex 3\n{XYZ}property float confidence\nelement face 1\n{FACE}"),
        &[
            vec![V::F32(0.0), V::F32(0.0), V::F32(0.0), V::F32(f32::NAN)],
            vec![V::F32(1.0), V::F32(0.0), V::F32(0.0), V::F32(f32::NAN)],
            vec![V::F32(0.0), V::F32(1.0), V::F32(0.0), V::F32(f32::NAN)],
            face_i32(&[0, 1, 2]),
        ],
    );
    assert!(load(&bytes).is_ok());
}

#[test]
fn rejects_malformed_ascii_values_with_their_line() {
    let head =
        format!("ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}element face 1\n{FACE}end_header\n");
    let cases = [
        (&b"0 0 0\n1 0 0 7\n0 1 0\n3 0 1 2\n"[..], 11), // an extra value
        (&b"0 0 0\n1 0\n0 1 0\n3 0 1 2\n"[..], 11),     // a missing value
        (&b"0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n"[..], 11),   // not a number
        (&b"0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n"[..], 13), // a fractional index
        (&b"0 0 0\n1 0 0\n0 1 0\n3 0 1\n"[..], 13),     // fewer indices than the count
        (&b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2 0\n"[..], 13), // more indices than the count
        (&b"0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n"[..], 13),  // a negative count
        (&b"0 0 0\n1 0 0\n0 1 0\n\xff 0 1 2\n"[..], 13), // not UTF-8
    ];
    for (body, line) in cases {
        let text = [head.as_bytes(), body].concat();
        let body = String::from_utf8_lossy(body);
        let (kind, loc) = load_err(&text);
        assert!(
            matches!(kind, LoadErrorKind::Syntax(_)),
            "{body:?}: {kind:?}"
        );
        assert_eq!(loc, Some(Location::Line(line)), "{body:?}");
    }
}

#[test]
fn rejects_negative_binary_list_counts() {
    let bytes = ply(
        "binary_little_endian",
        &format!("element vertex 3\n{XYZ}element face 1\nproperty list int int vertex_indices\n"),
        &[
            vf([0.0; 3]),
            vf([1.0, 0.0, 0.0]),
            vf([0.0, 1.0, 0.0]),
            vec![V::I32(-3)],
        ],
    );
    let (kind, _) = load_err(&bytes);
    assert!(matches!(kind, LoadErrorKind::Syntax(_)), "{kind:?}");
}

#[test]
fn a_file_without_faces_parses_and_load_bytes_reports_no_faces() {
    let bytes = ply(
        "ascii",
        &format!("element vertex 1\n{XYZ}"),
        &[vf([0.0; 3])],
    );
    assert_eq!(load(&bytes).unwrap().positions.len(), 1);
    let e = load_bytes(
        &bytes,
        Format::Ply,
        Path::new("t.ply"),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.kind, LoadErrorKind::NoFaces);
}

/// Our own output writer's files (little-endian floats with colour and `ao` properties)
/// are read back in `output`'s tests.
#[test]
fn teapot_round_trips_through_big_endian_double_ply() {
    let path = crate::testing::shared_mesh_path("teapot");
    let bytes = std::fs::read(&path).unwrap();
    let obj = crate::mesh::obj::parse(&bytes, &path, &LoadOptions::default()).unwrap();
    assert_eq!(obj.positions.len(), 3644);

    // Big-endian doubles: exact.
    let mut records: Vec<Vec<V>> = obj
        .positions
        .iter()
        .map(|p| p.iter().map(|&c| V::F64(c)).collect())
        .collect();
    for k in 0..obj.face_count() {
        let f = obj.face(k);
        let mut r = vec![V::U16(f.len() as u16)];
        r.extend(f.iter().map(|&i| V::U32(i)));
        records.push(r);
    }
    let header = format!(
        "element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
         element face {}\nproperty list ushort uint vertex_indices\n",
        obj.positions.len(),
        obj.face_count()
    );
    let m = load(&ply("binary_big_endian", &header, &records)).unwrap();
    assert_eq!(m.positions, obj.positions);
    assert_eq!(m.triangles, obj.triangles);
}

#[test]
fn a_float_vertex_property_is_read_as_stored_in_every_format() {
    let header = format!(
        "element vertex 3\n{XYZ}property float ao\nproperty uchar red\n\
                          element face 1\n{FACE}"
    );
    let ao = [0.25f32, f32::NAN, 1.0];
    for format in FORMATS {
        let mut records: Vec<Vec<V>> = (0..3)
            .map(|k| {
                let mut r = vf([k as f32, (k % 2) as f32, 0.0]);
                r.extend([V::F32(ao[k]), V::U8(7)]);
                r
            })
            .collect();
        records.push(face_i32(&[0, 1, 2]));
        let bytes = ply(format, &header, &records);
        let opts = LoadOptions::default();
        let (m, values) =
            parse_with_vertex_property(&bytes, Path::new("t.ply"), &opts, "ao").unwrap();
        assert_eq!(m, load(&bytes).unwrap(), "{format}");
        let values = values.expect("the ao property");
        assert_eq!(values.len(), 3);
        assert_eq!((values[0], values[2]), (0.25, 1.0), "{format}");
        assert!(values[1].is_nan(), "{format}");
        let (_, none) =
            parse_with_vertex_property(&bytes, Path::new("t.ply"), &opts, "alpha").unwrap();
        assert_eq!(none, None);
        let e = parse_with_vertex_property(&bytes, Path::new("t.ply"), &opts, "red").unwrap_err();
        assert_eq!(e.kind, LoadErrorKind::Other("red is not a float".into()));
        assert_eq!(e.to_string(), "t.ply: red is not a float");
    }
}

/// Valid files with what only PLY has (an n-gon face in every encoding, triangle strips), for
/// the loaders' shared "mutated valid files never panic" property (`mesh/tests.rs`).
pub(in crate::mesh) fn seeds() -> Vec<Vec<u8>> {
    let mut v: Vec<Vec<u8>> = FORMATS.iter().map(|f| square(f)).collect();
    v.push(strips(
        "binary_little_endian",
        &[&[0, 1, 2, 3, -1, 4, 5, 6, 6, 7, 8]],
    ));
    v.push(strips("ascii", &[&[0, 1, 2, 3, -1, 4, 5, 6, 6, 7, 8]]));
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_bytes_never_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..400),
        prefix in 0usize..3,
    ) {
        let head: &[u8] = [&b""[..], b"ply\n", b"ply\nformat binary_little_endian 1.0\n"][prefix];
        let input = [head, &bytes].concat();
        if let Ok(m) = load(&input) {
            prop_assert!(m.validate().is_ok());
        }
    }
}
