//! The hostile-input corpus: malformed and unusual-but-valid mesh files, built
//! here in code, each run through the real `obscura bake` binary with its expected outcome.
//!
//! Malformed files must exit with code 2 and exactly one stderr line that names the file and the
//! problem, and must leave nothing behind in the folder. Valid files must exit 0 with one raw
//! value per input vertex, each in [0, 1], or NaN exactly at the vertices that have no element;
//! files that encode the reference scene in another format, scale or syntax must give the
//! reference's values.
//!
//! Every run is limited to 8 GiB of address space (`ulimit -v`), so a loader that believed a
//! lying header (2³¹ vertices ≈ 48 GiB of positions) fails here instead of passing on a machine
//! that overcommits memory.

use obscura::testing::encode::{self, PlyFormat, PlyValue, Scene};
use serde_json::{json, Value};
use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// Cases that cannot pass until the CLI changes (each with the change it needs, in the report of
/// the session that added it). The runner asserts that every case listed here still fails and
/// every other case passes, so a fix is noticed and the list cannot silently go stale.
const AWAITING_CLI_CHANGES: &[&str] = &[];

/// Address-space limit for each run, in KiB (8 GiB).
const ADDRESS_SPACE_KIB: u64 = 8 << 20;

/// What a case must do.
#[derive(Clone, Debug)]
enum Expect {
    /// Exit 2; one stderr line holding the input path and `needle`.
    Malformed { needle: String },
    /// Exit 0 with `vertices` raw values, NaN exactly at `nan_at`, each other value in [0, 1].
    Valid {
        vertices: usize,
        nan_at: Vec<usize>,
        /// The values other than those at `nan_at`, in order, must equal that case's values
        /// within `tolerance` (so a file with unused vertices compares with one without).
        same_as: Option<(&'static str, f32)>,
        /// A substring some stderr line must hold (a warning).
        stderr: Option<&'static str>,
    },
}

/// One corpus file: a folder holding `files` (paths relative to the case folder), of which
/// `input` is given to `obscura bake`, with `args` after the outputs.
#[derive(Clone, Debug)]
struct Case {
    name: &'static str,
    input: String,
    files: Vec<(String, Vec<u8>)>,
    /// Symbolic links to create: (link, target), relative to the case folder.
    symlinks: Vec<(String, String)>,
    args: Vec<String>,
    expect: Expect,
}

impl Case {
    /// A single input file in `in/`.
    fn new(name: &'static str, file: &str, bytes: Vec<u8>, expect: Expect) -> Case {
        Case {
            name,
            input: format!("in/{file}"),
            files: vec![(format!("in/{file}"), bytes)],
            symlinks: Vec::new(),
            args: Vec::new(),
            expect,
        }
    }

    fn with_file(mut self, path: &str, bytes: Vec<u8>) -> Case {
        self.files.push((path.to_string(), bytes));
        self
    }

    fn with_args(mut self, args: &[&str]) -> Case {
        self.args.extend(args.iter().map(|s| s.to_string()));
        self
    }
}

fn bad(needle: impl Into<String>) -> Expect {
    Expect::Malformed {
        needle: needle.into(),
    }
}

/// Valid, with the reference scene's values.
fn like_reference() -> Expect {
    Expect::Valid {
        vertices: encode::reference().positions.len(),
        nan_at: Vec::new(),
        same_as: Some(("reference.obj", 1e-6)),
        stderr: None,
    }
}

fn valid(vertices: usize) -> Expect {
    Expect::Valid {
        vertices,
        nan_at: Vec::new(),
        same_as: None,
        stderr: None,
    }
}

// ---------------------------------------------------------------------------------------------
// The cases.

fn three_vertices_obj(face: &str) -> Vec<u8> {
    format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{face}\n").into_bytes()
}

fn obj_cases() -> Vec<Case> {
    let r = encode::reference();
    let over_limit = Case::new(
        "obj_over_max_elements",
        "big.obj",
        encode::obj(&r),
        bad("line 12: 11 vertices is more than the limit of 10"),
    )
    .with_args(&["--max-elements", "10"]);
    vec![
        Case::new(
            "obj_empty",
            "empty.obj",
            Vec::new(),
            bad("the file is empty"),
        ),
        Case::new(
            "obj_only_comments_and_blank_lines",
            "comments.obj",
            b"# nothing here\n\n   \n# still nothing\n".to_vec(),
            bad("the file is empty"),
        ),
        Case::new(
            "obj_without_faces",
            "points.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\n".to_vec(),
            bad("no faces"),
        ),
        Case::new(
            "obj_index_zero",
            "zero.obj",
            three_vertices_obj("f 0 1 2"),
            bad("line 4: vertex index 0 is out of range"),
        ),
        Case::new(
            "obj_index_too_negative",
            "negative.obj",
            three_vertices_obj("f -1 -2 -4"),
            bad("line 4: vertex index -4 is out of range"),
        ),
        Case::new(
            "obj_index_past_the_end",
            "past.obj",
            three_vertices_obj("f 1 2 9"),
            bad("line 4: vertex index 9 is out of range"),
        ),
        Case::new(
            "obj_index_past_u32",
            "past_u32.obj",
            three_vertices_obj("f 1 2 4294967298"),
            bad("vertex index 4294967298 is out of range"),
        ),
        Case::new(
            "obj_face_with_two_vertices",
            "two.obj",
            three_vertices_obj("f 1 2"),
            bad("line 4: a face needs at least 3 vertices, this one has 2"),
        ),
        Case::new(
            "obj_face_without_vertices",
            "bare_f.obj",
            three_vertices_obj("f"),
            bad("this one has 0"),
        ),
        Case::new(
            "obj_nan_coordinate",
            "nan.obj",
            b"v 0 0 0\nv 1 NaN 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            bad("line 2: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "obj_infinite_coordinate",
            "inf.obj",
            b"v 0 0 0\nv 1 0 -inf\nv 0 1 0\nf 1 2 3\n".to_vec(),
            bad("line 2: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "obj_coordinate_overflowing_to_infinity",
            "overflow.obj",
            b"v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            bad("line 2: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "obj_unparsable_coordinate",
            "garbage.obj",
            b"v 0 0 0\nv 1 0,5 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
            bad("line 2: cannot parse coordinate \"0,5\""),
        ),
        Case::new(
            "obj_vertex_with_two_coordinates",
            "short_v.obj",
            b"v 0 0\n".to_vec(),
            bad("line 1: vertex has 2 coordinates, expected at least 3"),
        ),
        Case::new(
            "obj_unparsable_face_corner",
            "corner.obj",
            three_vertices_obj("f 1 x/1 3"),
            bad("cannot parse face corner \"x/1\""),
        ),
        Case::new(
            "obj_only_degenerate_faces",
            "degenerate.obj",
            three_vertices_obj("f 1 1 2\nf 3 3 3"),
            bad("no faces with three distinct vertices"),
        ),
        Case::new(
            "obj_only_zero_area_faces",
            "collinear.obj",
            b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n".to_vec(),
            bad("no surface elements"),
        ),
        Case::new(
            "ply_inside_obj",
            "really_ply.obj",
            encode::ply(&r, PlyFormat::Ascii, false, true),
            bad("no faces"),
        ),
        over_limit,
    ]
}

fn ply_vertex_header(n: &str) -> String {
    format!("element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n")
}

const PLY_FACE: &str = "property list uchar int vertex_indices\n";

fn tri_records(face: &[i32]) -> Vec<Vec<PlyValue>> {
    let mut recs: Vec<Vec<PlyValue>> = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        .iter()
        .map(|p| p.iter().map(|&c| PlyValue::F32(c)).collect())
        .collect();
    let mut f = vec![PlyValue::U8(face.len() as u8)];
    f.extend(face.iter().map(|&i| PlyValue::I32(i)));
    recs.push(f);
    recs
}

fn tri_ply(format: PlyFormat, face: &[i32]) -> Vec<u8> {
    encode::ply_raw(
        format,
        &format!("{}element face 1\n{PLY_FACE}", ply_vertex_header("3")),
        &tri_records(face),
    )
}

/// A 200-byte file: a header that claims `vertices` vertices and `faces` faces, padded with a
/// comment, and no data at all.
fn lying_ply(vertices: &str, faces: &str) -> Vec<u8> {
    let head = format!(
        "ply\ncomment pad\nformat binary_little_endian 1.0\n{}element face {faces}\n{PLY_FACE}",
        ply_vertex_header(vertices)
    );
    let pad = 200usize.saturating_sub(head.len() + "end_header\n".len());
    let s = head.replacen(
        "comment pad\n",
        &format!("comment pad{}\n", "d".repeat(pad)),
        1,
    ) + "end_header\n";
    assert_eq!(s.len(), 200, "the lying header should be 200 bytes");
    s.into_bytes()
}

fn ply_cases() -> Vec<Case> {
    let r = encode::reference();
    let good = encode::ply(&r, PlyFormat::BinaryLe, false, true);
    let mut truncated = good.clone();
    truncated.truncate(good.len() - 7);
    let mut nan = tri_ply(PlyFormat::BinaryLe, &[0, 1, 2]);
    let data = nan.len() - (1 + 3 * 4) - 3 * 12;
    nan[data + 16..data + 20].copy_from_slice(&f32::NAN.to_le_bytes());
    let header_only = |text: &str| text.as_bytes().to_vec();
    vec![
        Case::new("ply_empty", "empty.ply", Vec::new(), bad("the file is empty")),
        Case::new(
            "ply_without_faces",
            "points.ply",
            encode::ply_raw(
                PlyFormat::Ascii,
                &format!("{}element face 0\n{PLY_FACE}", ply_vertex_header("3")),
                &tri_records(&[])[..3],
            ),
            bad("no faces"),
        ),
        Case::new(
            "ply_index_out_of_range",
            "index.ply",
            tri_ply(PlyFormat::BinaryLe, &[0, 1, 3]),
            bad("face 0: vertex index 3 is out of range"),
        ),
        Case::new(
            "ply_negative_index",
            "negative.ply",
            tri_ply(PlyFormat::Ascii, &[0, -1, 2]),
            bad("face 0: vertex index -1 is out of range"),
        ),
        Case::new(
            "ply_face_with_two_vertices",
            "two.ply",
            tri_ply(PlyFormat::BinaryBe, &[0, 1]),
            bad("face 0: a face needs at least 3 vertices, this one has 2"),
        ),
        Case::new(
            "ply_nan_coordinate_binary",
            "nan.ply",
            nan,
            bad("a coordinate is NaN or infinite"),
        ),
        Case::new(
            "ply_infinite_coordinate_ascii",
            "inf.ply",
            header_only(
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                 property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                 end_header\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n",
            ),
            bad("line 11: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "ply_unparsable_coordinate_ascii",
            "garbage.ply",
            header_only(
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                 property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                 end_header\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n",
            ),
            bad("line 11: cannot parse \"zero\""),
        ),
        Case::new(
            "ply_ascii_record_with_extra_values",
            "extra.ply",
            header_only(
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                 property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                 end_header\n0 0 0\n1 0 0 5\n0 1 0\n3 0 1 2\n",
            ),
            bad("line 11: more values on the line than the header declares"),
        ),
        Case::new(
            "ply_truncated_binary",
            "truncated.ply",
            truncated,
            bad("the file ends before the data its header announces"),
        ),
        Case::new(
            "ply_header_claims_2_pow_31_vertices",
            "lying_vertices.ply",
            lying_ply("2147483648", "1"),
            bad("line 4: the file ends before the data its header announces"),
        ),
        Case::new(
            "ply_header_claims_2_pow_32_faces",
            "lying_faces.ply",
            lying_ply("0", "4294967295"),
            bad("the file ends before the data its header announces"),
        ),
        Case::new(
            "ply_header_count_past_u64",
            "count_overflow.ply",
            lying_ply("99999999999999999999", "1"),
            bad("line 4: bad element count \"99999999999999999999\""),
        ),
        Case::new(
            "ply_binary_list_longer_than_the_file",
            "long_list.ply",
            {
                let mut b = tri_ply(PlyFormat::BinaryLe, &[0, 1, 2]);
                let at = b.len() - 13;
                b[at] = 255; // the list now claims 255 indices; 3 follow
                b
            },
            bad("the file ends before the data its header announces"),
        ),
        Case::new(
            "ply_unknown_format",
            "middle_endian.ply",
            header_only("ply\nformat binary_middle_endian 1.0\nend_header\n"),
            bad("line 2: unknown PLY format \"binary_middle_endian\""),
        ),
        Case::new(
            "ply_unsupported_version",
            "version.ply",
            header_only("ply\nformat ascii 2.0\nend_header\n"),
            bad("unsupported PLY version \"2.0\""),
        ),
        Case::new(
            "ply_missing_end_header",
            "no_end.ply",
            header_only(&format!(
                "ply\nformat ascii 1.0\n{}element face 1\n{PLY_FACE}",
                ply_vertex_header("1")
            )),
            bad("the header has no end_header line"),
        ),
        Case::new(
            "ply_unknown_property_type",
            "type.ply",
            header_only("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n"),
            bad("line 4: unknown property type \"float128\""),
        ),
        Case::new(
            "ply_vertex_without_z",
            "no_z.ply",
            header_only(
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                 end_header\n0 0\n",
            ),
            bad("element vertex has no property z"),
        ),
        Case::new(
            "obj_text_inside_ply",
            "really_obj.ply",
            encode::obj(&r),
            bad("line 1: not a valid file of this format: the file does not start with a `ply` line"),
        ),
        Case::new(
            "ply_over_max_elements",
            "big.ply",
            good,
            bad(format!(
                "{} vertices is more than the limit of 10",
                r.positions.len()
            )),
        )
        .with_args(&["--max-elements", "10"]),
    ]
}

fn stl_cases() -> Vec<Case> {
    let r = encode::reference();
    let good = encode::stl_binary(&r, "binary corpus");
    let mut truncated = good.clone();
    truncated.truncate(good.len() - 20);
    let mut lying = good[..200].to_vec();
    lying[80..84].copy_from_slice(&(1u32 << 31).to_le_bytes());
    let mut nan = good.clone();
    nan[84 + 12 + 4..84 + 12 + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let mut too_long = good.clone();
    too_long.extend_from_slice(&[0u8; 10]);
    let triangle = |corners: &str| {
        format!("solid t\nfacet normal 0 0 1\nouter loop\n{corners}endloop\nendfacet\nendsolid t\n")
            .into_bytes()
    };
    let ply_bytes = encode::ply(&r, PlyFormat::Ascii, false, true);
    vec![
        Case::new(
            "stl_empty",
            "empty.stl",
            Vec::new(),
            bad("the file is empty"),
        ),
        Case::new(
            "stl_binary_without_facets",
            "zero.stl",
            encode::stl_binary(
                &Scene {
                    positions: vec![],
                    triangles: vec![],
                },
                "no facets",
            ),
            bad("no faces"),
        ),
        Case::new(
            "stl_ascii_without_facets",
            "zero_ascii.stl",
            b"solid nothing\nendsolid nothing\n".to_vec(),
            bad("no faces"),
        ),
        Case::new(
            "stl_truncated_binary",
            "truncated.stl",
            truncated,
            bad("the file ends before the data its header announces"),
        ),
        Case::new(
            "stl_header_claims_2_pow_31_facets",
            "lying.stl",
            lying,
            bad("byte 184: the file ends before the data its header announces"),
        ),
        Case::new(
            "stl_binary_longer_than_its_count",
            "long.stl",
            too_long,
            bad(format!(
                "binary STL with {t} facets should be {} bytes, the file has {}",
                84 + 50 * r.triangles.len(),
                84 + 50 * r.triangles.len() + 10,
                t = r.triangles.len()
            )),
        ),
        Case::new(
            "stl_binary_infinite_coordinate",
            "inf.stl",
            nan,
            bad("byte 100: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "stl_too_short_for_binary_and_not_solid",
            "short.stl",
            b"hello".to_vec(),
            bad("too short for binary STL"),
        ),
        Case::new(
            "stl_ascii_nan_coordinate",
            "nan_ascii.stl",
            triangle("vertex 0 0 0\nvertex 1 nan 0\nvertex 0 1 0\n"),
            bad("line 5: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "stl_ascii_unparsable_coordinate",
            "garbage.stl",
            triangle("vertex 0 0 0\nvertex 1 O 0\nvertex 0 1 0\n"),
            bad("line 5: cannot parse \"O\" as a number"),
        ),
        Case::new(
            "stl_ascii_facet_with_two_vertices",
            "two.stl",
            triangle("vertex 0 0 0\nvertex 1 0 0\n"),
            bad("line 6: a face needs at least 3 vertices, this one has 2"),
        ),
        Case::new(
            "stl_ascii_facet_with_four_vertices",
            "four.stl",
            triangle("vertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\n"),
            bad("line 7: a facet with more than 3 vertices"),
        ),
        Case::new(
            "stl_ascii_without_endsolid",
            "unfinished.stl",
            b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                .to_vec(),
            bad("the file ends before the data its header announces"),
        ),
        Case::new(
            "stl_only_degenerate_facets",
            "degenerate.stl",
            triangle("vertex 1 1 1\nvertex 1 1 1\nvertex 0 1 0\n"),
            bad("no faces with three distinct vertices"),
        ),
        Case::new(
            "ply_inside_stl",
            "really_ply.stl",
            ply_bytes,
            bad("the file ends before the data its header announces"),
        ),
        Case::new(
            "stl_over_max_elements",
            "big.stl",
            good,
            bad("more than the limit of 10"),
        )
        .with_args(&["--max-elements", "10"]),
    ]
}

fn gltf_cases() -> Vec<Case> {
    let r = encode::reference();
    let (doc, bin) = encode::gltf(&r);
    let nv = r.positions.len();
    let embedded = encode::with_uri(doc.clone(), &encode::data_uri(&bin));
    let text = |d: &Value| encode::gltf_text(d);
    let edit = |f: &dyn Fn(&mut Value)| {
        let mut d = embedded.clone();
        f(&mut d);
        encode::gltf_text(&d)
    };
    let external = |uri: &str| encode::gltf_text(&encode::with_uri(doc.clone(), uri));
    let glb = encode::glb(&doc, &bin);
    let mut glb_truncated = glb.clone();
    glb_truncated.truncate(glb.len() - 100);
    let mut glb_chunk_past_end = glb.clone();
    glb_chunk_past_end[12..16].copy_from_slice(&100_000u32.to_le_bytes());
    let mut nan_bin = bin.clone();
    nan_bin[4..8].copy_from_slice(&f32::NAN.to_le_bytes());
    let secret = b"not a buffer of this file".repeat(100);
    let absolute = std::env::temp_dir().join("obscura-corpus-absolute.bin");
    vec![
        Case::new(
            "gltf_empty",
            "empty.gltf",
            Vec::new(),
            bad("the file is empty"),
        ),
        Case::new(
            "glb_empty",
            "empty.glb",
            Vec::new(),
            bad("the file is empty"),
        ),
        Case::new(
            "gltf_bad_json",
            "bad.gltf",
            b"{ \"asset\": { \"version\": \"2.0\" }, \"meshes\": [ \n".to_vec(),
            bad("invalid glTF JSON"),
        ),
        Case::new(
            "gltf_json_of_wrong_shape",
            "shape.gltf",
            br#"{ "asset": { "version": "2.0" }, "meshes": 7 }"#.to_vec(),
            bad("invalid glTF JSON"),
        ),
        Case::new(
            "gltf_version_1",
            "old.gltf",
            br#"{ "asset": { "version": "1.0" }, "meshes": {} }"#.to_vec(),
            bad("only glTF 2.x is read"),
        ),
        Case::new(
            "gltf_without_meshes",
            "nothing.gltf",
            br#"{ "asset": { "version": "2.0" } }"#.to_vec(),
            bad("no faces"),
        ),
        Case::new(
            "gltf_accessor_out_of_range",
            "accessor.gltf",
            edit(&|d| d["meshes"][0]["primitives"][0]["indices"] = json!(7)),
            bad("accessor 7: accessor 7 does not exist (the file has 2 accessors)"),
        ),
        Case::new(
            "gltf_accessor_past_its_buffer_view",
            "accessor_span.gltf",
            edit(&|d| d["accessors"][0]["count"] = json!(nv + 1)),
            bad(format!(
                "accessor 0: accessor 0 ({} elements of 12 bytes, stride 12, offset 0) runs past \
                 the end of bufferView 0 ({} bytes)",
                nv + 1,
                12 * nv
            )),
        ),
        Case::new(
            "gltf_accessor_count_overflowing",
            "accessor_huge.gltf",
            edit(&|d| d["accessors"][1]["count"] = json!(u64::MAX)),
            bad("runs past the end of bufferView 1"),
        ),
        Case::new(
            "gltf_buffer_view_past_its_buffer",
            "view.gltf",
            edit(&|d| d["bufferViews"][1]["byteLength"] = json!(100_000)),
            bad(format!(
                "bufferView 1: bufferView 1 (offset {}, length 100000) runs past the end of \
                 buffer 0 ({} bytes)",
                12 * nv,
                bin.len()
            )),
        ),
        Case::new(
            "gltf_buffer_shorter_than_its_byte_length",
            "short_buffer.gltf",
            edit(&|d| d["buffers"][0]["byteLength"] = json!(100_000)),
            bad("buffer 0: the file ends before the data its header announces"),
        ),
        Case::new(
            "gltf_index_out_of_range",
            "index.gltf",
            {
                let mut b = bin.clone();
                let at = b.len() - 4;
                b[at..].copy_from_slice(&99u32.to_le_bytes());
                text(&encode::with_uri(doc.clone(), &encode::data_uri(&b)))
            },
            bad("accessor 1: vertex index 99 is out of range"),
        ),
        Case::new(
            "gltf_nan_position",
            "nan.gltf",
            text(&encode::with_uri(doc.clone(), &encode::data_uri(&nan_bin))),
            bad("accessor 0: a coordinate is NaN or infinite"),
        ),
        Case::new(
            "gltf_invalid_base64",
            "base64.gltf",
            external("data:application/octet-stream;base64,@@@@"),
            bad("a data URI holds invalid base64"),
        ),
        Case::new(
            "gltf_missing_buffer_file",
            "missing.gltf",
            external("missing.bin"),
            bad("buffer 0: cannot read: buffer file"),
        ),
        Case::new(
            "gltf_buffer_uri_absolute",
            "absolute.gltf",
            external(absolute.to_str().expect("utf-8 temp dir")),
            bad("points outside the input's folder"),
        ),
        Case::new(
            "gltf_buffer_uri_dot_dot",
            "dotdot.gltf",
            external("../secret.bin"),
            bad("buffer URI \"../secret.bin\" points outside the input's folder"),
        )
        .with_file("secret.bin", secret.clone()),
        Case::new(
            "gltf_buffer_uri_dot_dot_inside_a_subfolder",
            "dotdot2.gltf",
            external("sub/../../secret.bin"),
            bad("points outside the input's folder"),
        )
        .with_file("secret.bin", secret.clone())
        .with_file("in/sub/keep", b"x".to_vec()),
        Case::new(
            "gltf_buffer_uri_percent_encoded_dot_dot",
            "percent.gltf",
            external("%2e%2e/secret.bin"),
            bad("points outside the input's folder"),
        )
        .with_file("secret.bin", secret.clone()),
        Case::new(
            "gltf_buffer_uri_with_a_newline",
            "newline.gltf",
            external("two\nlines.bin"),
            bad("buffer URI \"two\\nlines.bin\" contains a control character"),
        ),
        Case::new(
            "gltf_buffer_uri_file_scheme",
            "scheme.gltf",
            external("file:///etc/hostname"),
            bad("points outside the input's folder"),
        ),
        {
            let mut c = Case::new(
                "gltf_buffer_symlink_leading_outside",
                "symlink.gltf",
                external("link.bin"),
                bad("buffer URI \"link.bin\" points outside the input's folder"),
            )
            .with_file("secret.bin", bin.clone());
            c.symlinks
                .push(("in/link.bin".into(), "../secret.bin".into()));
            c
        },
        Case::new(
            "glb_truncated",
            "truncated.glb",
            glb_truncated,
            bad("byte 8: the file ends before the data its header announces"),
        ),
        Case::new(
            "glb_chunk_longer_than_the_file",
            "chunk.glb",
            glb_chunk_past_end,
            bad("byte 12: the file ends before the data its header announces"),
        ),
        Case::new(
            "glb_bad_magic",
            "magic.glb",
            b"glTf\x02\0\0\0\x0c\0\0\0".to_vec(),
            bad("does not start with the GLB magic"),
        ),
        Case::new(
            "glb_version_1",
            "v1.glb",
            {
                let mut g = glb.clone();
                g[4] = 1;
                g
            },
            bad("GLB version 1; only version 2 is read"),
        ),
        Case::new(
            "gltf_over_max_elements",
            "big.gltf",
            text(&embedded),
            bad(format!(
                "{} vertices is more than the limit of 10",
                r.positions.len()
            )),
        )
        .with_args(&["--max-elements", "10"]),
    ]
}

fn other_cases() -> Vec<Case> {
    let r = encode::reference();
    let mut missing = Case::new(
        "input_missing",
        "absent.obj",
        Vec::new(),
        bad("cannot read"),
    );
    missing.files.clear();
    let mut directory = Case::new(
        "input_is_a_folder",
        "folder.obj",
        Vec::new(),
        bad("is a folder, not a mesh file"),
    );
    directory.files = vec![("in/folder.obj/keep".into(), b"x".to_vec())];
    vec![
        Case::new(
            "unknown_extension",
            "mesh.xyz",
            encode::obj(&r),
            bad("unknown file extension (expected .obj, .ply, .stl, .gltf or .glb)"),
        ),
        Case::new(
            "no_extension",
            "mesh",
            encode::obj(&r),
            bad("unknown file extension"),
        ),
        missing,
        directory,
    ]
}

fn valid_cases() -> Vec<Case> {
    let r = encode::reference();
    let n = r.positions.len();
    let (doc, bin) = encode::gltf(&r);

    // OBJ with every corner form and relative indices: face k uses `i`, `i/t`, `i//n` or
    // `i/t/n`, alternating positive and negative indices.
    let mut corners = String::from("vt 0 0\nvn 0 0 1\n");
    for p in &r.positions {
        corners += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for (k, t) in r.triangles.iter().enumerate() {
        corners += "f";
        for &v in t {
            let i = if k % 2 == 0 {
                (v + 1) as i64
            } else {
                v as i64 - n as i64
            };
            corners += &match k % 4 {
                0 => format!(" {i}"),
                1 => format!(" {i}/1"),
                2 => format!(" {i}//1"),
                _ => format!(" {i}/1/1"),
            };
        }
        corners += "\n";
    }

    // Unused vertices interleaved (inside the bounding box, so L and the centre are unchanged).
    let unused_every = 5;
    let mut with_unused = Scene {
        positions: Vec::new(),
        triangles: Vec::new(),
    };
    let mut new_index = Vec::new();
    let mut nan_at = Vec::new();
    for (k, p) in r.positions.iter().enumerate() {
        if k % unused_every == 0 {
            nan_at.push(with_unused.positions.len());
            with_unused.positions.push([2.0, 2.0, 0.5]);
        }
        new_index.push(with_unused.positions.len() as u32);
        with_unused.positions.push(*p);
    }
    with_unused.triangles = r
        .triangles
        .iter()
        .map(|t| t.map(|v| new_index[v as usize]))
        .collect();

    // Duplicate triangles: every face twice. Normals keep their direction but element areas
    // double, so the values change; only the contract is checked.
    let mut duplicated = r.clone();
    duplicated.triangles.extend(r.triangles.clone());

    // Back-to-back: a separate square flap, each triangle followed by its reverse (a, c, b): the
    // flap's vertices have an exactly zero normal sum and so no element (NaN). The flap lies
    // inside the scene's bounding box, so every other value is the reference's.
    let mut back_to_back = r.clone();
    let f = back_to_back.positions.len() as u32;
    back_to_back.positions.extend([
        [0.5, 3.5, 1.0],
        [1.0, 3.5, 1.0],
        [1.0, 3.5, 1.5],
        [0.5, 3.5, 1.5],
    ]);
    for t in [[f, f + 1, f + 2], [f, f + 2, f + 3]] {
        back_to_back.triangles.push(t);
        back_to_back.triangles.push([t[0], t[2], t[1]]);
    }

    // Degenerate triangles (repeated indices) between the good ones: dropped with a warning.
    let mut degenerate = String::from_utf8(encode::obj(&r)).expect("ascii");
    degenerate += "f 1 1 2\nf 3 4 3\nf 5 5 5\nf 7 8 7 8\n";

    let mut non_utf8 = b"# caf\xe9 cr\xe8me \xff\xfe\x00\x80\n".to_vec();
    non_utf8.extend(encode::obj(&r));
    non_utf8.extend(b"# trailing \xc3\x28 bytes\n");

    let (ngon_positions, ngon) = encode::ngon(1000);
    let mut ngon_obj = String::new();
    for p in &ngon_positions {
        ngon_obj += &format!("v {:.17e} {:.17e} {}\n", p[0], p[1], p[2]);
    }
    ngon_obj += "f";
    for i in &ngon {
        ngon_obj += &format!(" {}", i + 1);
    }
    ngon_obj += "\n";

    let mut obj_extras = String::from("o thing\ng group\nusemtl m\ns 1\n");
    for p in &r.positions {
        obj_extras += &format!("v {} {} {} 1.0 0.5 0.5 0.5\n", p[0], p[1], p[2]);
    }
    for t in &r.triangles {
        obj_extras += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }

    let crlf_ply = String::from_utf8(encode::ply(&r, PlyFormat::Ascii, false, false))
        .expect("ascii")
        .replace('\n', "\r\n")
        .into_bytes();

    vec![
        Case::new(
            "reference.obj",
            "reference.obj",
            encode::obj(&r),
            Expect::Valid {
                vertices: n,
                nan_at: Vec::new(),
                same_as: None,
                stderr: None,
            },
        ),
        Case::new(
            "crlf_obj",
            "crlf.obj",
            encode::obj_with(&r, "\r\n", ""),
            like_reference(),
        ),
        Case::new("crlf_ascii_ply", "crlf.ply", crlf_ply, like_reference()),
        Case::new(
            "non_utf8_comments_obj",
            "latin1.obj",
            non_utf8,
            like_reference(),
        ),
        Case::new(
            "non_utf8_comments_ply",
            "latin1.ply",
            {
                let b = encode::ply(&r, PlyFormat::BinaryLe, false, true);
                let mut out = b"ply\ncomment caf\xe9 \xff\xfe\n".to_vec();
                out.extend_from_slice(&b[4..]);
                out
            },
            like_reference(),
        ),
        Case::new(
            "scale_1e30_obj",
            "huge.obj",
            encode::obj_with(&r, "\n", "e30"),
            Expect::Valid {
                vertices: n,
                nan_at: Vec::new(),
                same_as: Some(("reference.obj", 1e-5)),
                stderr: None,
            },
        ),
        Case::new(
            "scale_1e-30_obj",
            "tiny.obj",
            encode::obj_with(&r, "\n", "e-30"),
            Expect::Valid {
                vertices: n,
                nan_at: Vec::new(),
                same_as: Some(("reference.obj", 1e-5)),
                stderr: None,
            },
        ),
        Case::new(
            "polygon_with_1000_vertices",
            "ngon.obj",
            ngon_obj.into_bytes(),
            valid(1000),
        ),
        Case::new(
            "duplicate_triangles",
            "duplicates.obj",
            encode::obj(&duplicated),
            valid(n),
        ),
        Case::new(
            "back_to_back_triangles",
            "back_to_back.obj",
            encode::obj(&back_to_back),
            Expect::Valid {
                vertices: n + 4,
                nan_at: (n..n + 4).collect(),
                same_as: Some(("reference.obj", 1e-6)),
                stderr: None,
            },
        ),
        Case::new(
            "degenerate_triangles_among_good_ones",
            "degenerate.obj",
            degenerate.into_bytes(),
            Expect::Valid {
                vertices: n,
                nan_at: Vec::new(),
                same_as: Some(("reference.obj", 1e-6)),
                stderr: Some("degenerate"),
            },
        ),
        Case::new(
            "unused_vertices",
            "unused.obj",
            encode::obj(&with_unused),
            Expect::Valid {
                vertices: with_unused.positions.len(),
                nan_at,
                same_as: Some(("reference.obj", 1e-6)),
                stderr: None,
            },
        ),
        Case::new(
            "obj_negative_indices_and_all_corner_forms",
            "corners.obj",
            corners.into_bytes(),
            like_reference(),
        ),
        Case::new(
            "obj_groups_materials_and_vertex_colours",
            "extras.obj",
            obj_extras.into_bytes(),
            like_reference(),
        ),
        Case::new(
            "ascii_ply",
            "ascii.ply",
            encode::ply(&r, PlyFormat::Ascii, false, false),
            like_reference(),
        ),
        Case::new(
            "binary_little_endian_ply",
            "le.ply",
            encode::ply(&r, PlyFormat::BinaryLe, false, false),
            like_reference(),
        ),
        Case::new(
            "big_endian_ply",
            "be.ply",
            encode::ply(&r, PlyFormat::BinaryBe, false, false),
            like_reference(),
        ),
        Case::new(
            "double_precision_ply",
            "double.ply",
            encode::ply(&r, PlyFormat::BinaryLe, true, false),
            like_reference(),
        ),
        Case::new(
            "big_endian_double_precision_ply",
            "be_double.ply",
            encode::ply(&r, PlyFormat::BinaryBe, true, true),
            like_reference(),
        ),
        Case::new(
            "binary_stl_whose_header_starts_with_solid",
            "solid_header.stl",
            encode::stl_binary(&r, "solid corpus (but binary)"),
            like_reference(),
        ),
        Case::new(
            "ascii_stl",
            "ascii.stl",
            encode::stl_ascii(&r),
            like_reference(),
        ),
        Case::new(
            "gltf_with_data_uri",
            "embedded.gltf",
            encode::gltf_text(&encode::with_uri(doc.clone(), &encode::data_uri(&bin))),
            like_reference(),
        ),
        Case::new(
            "gltf_with_external_buffer",
            "external.gltf",
            encode::gltf_text(&encode::with_uri(doc.clone(), "data%20files/mesh.bin")),
            like_reference(),
        )
        .with_file("in/data files/mesh.bin", bin.clone()),
        Case::new("glb", "mesh.glb", encode::glb(&doc, &bin), like_reference()),
        Case::new(
            "uppercase_extension",
            "LOUD.OBJ",
            encode::obj(&r),
            like_reference(),
        ),
    ]
}

// ---------------------------------------------------------------------------------------------
// The runner.

/// What a run left: the raw values of a valid case.
struct Run {
    values: Vec<f32>,
}

/// Every file under `dir`, as paths relative to it ('/'-separated), folders excluded.
fn files_under(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).expect("readable case folder") {
            let entry = entry.expect("readable entry");
            let path = entry.path();
            let ty = entry.file_type().expect("file type");
            if ty.is_dir() {
                stack.push(path);
            } else {
                let rel = path.strip_prefix(dir).expect("under dir");
                out.insert(rel.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out
}

/// Runs one case in `root/<name>`; `Err` says how it broke its contract.
fn run_case(root: &Path, case: &Case) -> Result<Run, String> {
    let dir = root.join(case.name);
    std::fs::create_dir_all(dir.join("in")).map_err(|e| e.to_string())?;
    for (rel, bytes) in &case.files {
        let p = dir.join(rel);
        std::fs::create_dir_all(p.parent().expect("has a folder")).map_err(|e| e.to_string())?;
        std::fs::write(&p, bytes).map_err(|e| e.to_string())?;
    }
    for (link, target) in &case.symlinks {
        #[cfg(unix)]
        std::os::unix::fs::symlink(target, dir.join(link)).map_err(|e| e.to_string())?;
        #[cfg(not(unix))]
        let _ = (link, target);
    }
    if case.name == "gltf_buffer_uri_absolute" {
        // The absolute URI names a real buffer, so only its absoluteness can refuse it.
        let (_, bin) = encode::gltf(&encode::reference());
        std::fs::write(
            std::env::temp_dir().join("obscura-corpus-absolute.bin"),
            bin,
        )
        .map_err(|e| e.to_string())?;
    }
    let before = files_under(&dir);

    let input = dir.join(&case.input);
    let (out_ply, out_raw, out_json) = (
        dir.join("in/out.ply"),
        dir.join("in/out.f32"),
        dir.join("in/out.json"),
    );
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg(format!(
            "ulimit -v {ADDRESS_SPACE_KIB} && exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_obscura"))
        .arg("bake")
        .arg(&input)
        .arg("-o")
        .arg(&out_ply)
        .arg("--raw")
        .arg(&out_raw)
        .arg("--report")
        .arg(&out_json)
        .args(&case.args)
        .current_dir(&dir);
    if matches!(case.expect, Expect::Valid { .. }) {
        // Infinite range: on a small scene the default L/12 would leave almost every vertex
        // fully open, and comparisons between encodings would prove little. The paper's disk
        // sum, whose values depend only on the elements: with the default rays, geometry that
        // has no elements (back-to-back triangles) still occludes, and a vertex's rays come
        // from its index, which unused vertices shift.
        cmd.args(["--range", "inf"]);
        if !case.args.iter().any(|a| a == "--method" || a == "--preset") {
            cmd.args(["--method", "octree"]);
        }
    }
    let output = cmd.output().map_err(|e| format!("cannot run: {e}"))?;
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let code = output.status.code();
    if stderr.contains("panicked") || code == Some(101) {
        return Err(format!("panicked (exit {code:?}): {stderr}"));
    }
    let after = files_under(&dir);

    match &case.expect {
        Expect::Malformed { needle } => {
            if code != Some(2) {
                return Err(format!("exit {code:?}, expected 2; stderr: {stderr}"));
            }
            let lines: Vec<&str> = stderr.lines().collect();
            if lines.len() != 1 {
                return Err(format!(
                    "{} stderr lines, expected 1: {stderr:?}",
                    lines.len()
                ));
            }
            let line = lines[0];
            let name = input.to_string_lossy();
            if !line.contains(name.as_ref()) {
                return Err(format!("stderr does not name the file {name}: {line}"));
            }
            if !line.contains(needle) {
                return Err(format!("stderr lacks {needle:?}: {line}"));
            }
            if after != before {
                let extra: Vec<_> = after.difference(&before).collect();
                return Err(format!("left files behind: {extra:?}"));
            }
            Ok(Run { values: Vec::new() })
        }
        Expect::Valid {
            vertices,
            nan_at,
            stderr: warning,
            ..
        } => {
            if code != Some(0) {
                return Err(format!("exit {code:?}, expected 0; stderr: {stderr}"));
            }
            if let Some(w) = warning {
                if !stderr.lines().any(|l| l.contains(w)) {
                    return Err(format!("no stderr line mentions {w:?}: {stderr}"));
                }
            }
            let mut expected_files = before.clone();
            expected_files.extend(["in/out.ply", "in/out.f32", "in/out.json"].map(String::from));
            if after != expected_files {
                return Err(format!(
                    "files after the run: {after:?}, expected {expected_files:?}"
                ));
            }
            let values = obscura::output::read_raw(&out_raw).map_err(|e| e.to_string())?;
            if values.len() != *vertices {
                return Err(format!("{} raw values, expected {vertices}", values.len()));
            }
            let nan: BTreeSet<usize> = nan_at.iter().copied().collect();
            for (k, v) in values.iter().enumerate() {
                if nan.contains(&k) != v.is_nan() {
                    return Err(format!(
                        "value {k} is {v}; NaN expected: {}",
                        nan.contains(&k)
                    ));
                }
                if !v.is_nan() && !(0.0..=1.0).contains(v) {
                    return Err(format!("value {k} is {v}, outside [0, 1]"));
                }
            }
            let from_ply = obscura::output::read_values(&out_ply).map_err(|e| e.to_string())?;
            if from_ply.len() != values.len()
                || from_ply
                    .iter()
                    .zip(&values)
                    .any(|(a, b)| a.to_bits() != b.to_bits())
            {
                return Err("the PLY output's values differ from the raw output".into());
            }
            let report: Value =
                serde_json::from_slice(&std::fs::read(&out_json).map_err(|e| e.to_string())?)
                    .map_err(|e| format!("report is not JSON: {e}"))?;
            if report["vertices"] != json!(vertices) {
                return Err(format!(
                    "report vertices {} != {vertices}",
                    report["vertices"]
                ));
            }
            Ok(Run { values })
        }
    }
}

/// Runs `cases` (and the reference scene, which valid cases compare against), and checks the
/// expected-to-fail list. Panics with every broken case listed.
fn run_all(cases: &[Case]) {
    let root = tempfile::tempdir().expect("temp dir");
    let mut results: Vec<(&Case, Result<Run, String>)> = cases
        .iter()
        .map(|c| (c, run_case(root.path(), c)))
        .collect();

    // Cross-format comparisons.
    let reference = valid_cases()
        .into_iter()
        .find(|c| c.name == "reference.obj")
        .expect("the reference case exists");
    let reference_values = match results.iter().find(|(c, _)| c.name == "reference.obj") {
        Some((_, Ok(run))) => Some(run.values.clone()),
        Some((_, Err(_))) => None,
        None => run_case(root.path(), &reference).ok().map(|r| r.values),
    };
    for (case, result) in &mut results {
        let Expect::Valid {
            same_as: Some((other, tolerance)),
            nan_at,
            ..
        } = &case.expect
        else {
            continue;
        };
        assert_eq!(
            *other, "reference.obj",
            "only the reference is compared against"
        );
        let Ok(run) = result else { continue };
        let Some(want) = &reference_values else {
            *result = Err("the reference case failed, nothing to compare with".into());
            continue;
        };
        let kept: Vec<(usize, f32)> = run
            .values
            .iter()
            .copied()
            .enumerate()
            .filter(|(k, _)| !nan_at.contains(k))
            .collect();
        if want.len() != kept.len() {
            *result = Err(format!(
                "{} values to compare, the reference has {}",
                kept.len(),
                want.len()
            ));
            continue;
        }
        let worst = kept
            .iter()
            .zip(want)
            .map(|(&(k, a), b)| (k, (a - b).abs()))
            .fold(
                (0, 0.0f32),
                |m, x| if x.1 > m.1 || x.1.is_nan() { x } else { m },
            );
        if worst.1 > *tolerance || worst.1.is_nan() {
            *result = Err(format!(
                "differs from the reference by {} at vertex {} (tolerance {tolerance})",
                worst.1, worst.0
            ));
        }
    }

    let mut problems = Vec::new();
    for (case, result) in &results {
        let awaited = AWAITING_CLI_CHANGES.contains(&case.name);
        match (result, awaited) {
            (Err(e), false) => problems.push(format!("{}: {e}", case.name)),
            (Ok(_), true) => problems.push(format!(
                "{}: passes now; remove it from AWAITING_CLI_CHANGES",
                case.name
            )),
            _ => {}
        }
    }
    assert!(
        problems.is_empty(),
        "{} of {} corpus cases broke their contract:\n{}",
        problems.len(),
        results.len(),
        problems.join("\n")
    );
}

fn all_cases() -> Vec<Case> {
    let mut v = Vec::new();
    v.extend(obj_cases());
    v.extend(ply_cases());
    v.extend(stl_cases());
    v.extend(gltf_cases());
    v.extend(other_cases());
    v.extend(valid_cases());
    v
}

#[test]
fn corpus_has_at_least_40_malformed_and_15_valid_files_with_distinct_names() {
    let cases = all_cases();
    let malformed = cases
        .iter()
        .filter(|c| matches!(c.expect, Expect::Malformed { .. }))
        .count();
    let valid = cases.len() - malformed;
    assert!(malformed >= 40, "{malformed} malformed cases");
    assert!(valid >= 15, "{valid} valid cases");
    let names: BTreeSet<_> = cases.iter().map(|c| c.name).collect();
    assert_eq!(names.len(), cases.len(), "case names must be distinct");
    for awaited in AWAITING_CLI_CHANGES {
        assert!(
            names.contains(awaited),
            "unknown case {awaited} in AWAITING_CLI_CHANGES"
        );
    }
}

#[test]
fn malformed_obj_files_exit_2_with_one_line_naming_file_and_problem() {
    run_all(&obj_cases());
}

#[test]
fn malformed_ply_files_exit_2_with_one_line_naming_file_and_problem() {
    run_all(&ply_cases());
}

#[test]
fn malformed_stl_files_exit_2_with_one_line_naming_file_and_problem() {
    run_all(&stl_cases());
}

#[test]
fn malformed_gltf_and_glb_files_exit_2_with_one_line_naming_file_and_problem() {
    run_all(&gltf_cases());
}

#[test]
fn unknown_extensions_and_unreadable_inputs_exit_2() {
    run_all(&other_cases());
}

#[test]
fn unusual_but_valid_files_bake_with_one_value_per_vertex() {
    run_all(&valid_cases());
}

#[test]
fn the_reference_scene_is_partly_occluded_so_comparisons_can_fail() {
    // Guards the comparisons above: if every value were 1, any two encodings would agree.
    let root = tempfile::tempdir().expect("temp dir");
    let case = valid_cases()
        .into_iter()
        .find(|c| c.name == "reference.obj")
        .expect("the reference case exists");
    let run = run_case(root.path(), &case).expect("the reference bakes");
    let lo = run.values.iter().cloned().fold(f32::INFINITY, f32::min);
    let hi = run.values.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    assert!(lo < 0.8, "most occluded vertex {lo}");
    assert!(hi > 0.9, "most open vertex {hi}");
}

#[test]
fn a_lone_planar_polygon_is_fully_open() {
    // Known answer for the 1000-gon: coplanar emitters cast no shadow on each other.
    let root = tempfile::tempdir().expect("temp dir");
    let case = valid_cases()
        .into_iter()
        .find(|c| c.name == "polygon_with_1000_vertices")
        .expect("the n-gon case exists");
    let run = run_case(root.path(), &case).expect("the n-gon bakes");
    let worst = run
        .values
        .iter()
        .map(|v| (1.0 - v).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst < 1e-5,
        "a planar polygon should be open everywhere, worst {worst}"
    );
}
