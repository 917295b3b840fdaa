//! What every loader promises, checked on all of them at once: a valid file broken in a few
//! places loads to a mesh that passes [`Mesh::validate`] or fails with a [`LoadError`] naming
//! the file, and never panics. (Each format's own tests, and its fuzz target, feed it
//! arbitrary bytes after that format's magic.)

use super::*;
use crate::testing::encode::{self, PlyFormat, Scene};
use crate::testing::unit_square_triangles;
use proptest::prelude::*;
use proptest::sample::Index;
use std::sync::OnceLock;

/// A format, a file name with its extension, and valid files of that format.
type Seeds = (Format, &'static str, Vec<Vec<u8>>);

/// [`seeds`], built once for all cases.
static SEEDS: OnceLock<Vec<Seeds>> = OnceLock::new();

/// Valid files of every format, small so that a few edits reach the headers, counts and
/// indices as often as the coordinates: the unit square in every encoding, plus what only
/// one format has (OBJ's corner forms and negative indices, PLY's n-gons and strips).
fn seeds() -> Vec<Seeds> {
    let square = Scene::of(&unit_square_triangles());
    let (doc, bin) = encode::gltf(&square);
    let mut ply: Vec<Vec<u8>> = PlyFormat::ALL
        .into_iter()
        .map(|f| encode::ply(&square, f, false, false))
        .collect();
    ply.push(encode::ply(&square, PlyFormat::BinaryLe, true, true));
    ply.extend(super::ply::tests::seeds());
    vec![
        (
            Format::Obj,
            "t.obj",
            vec![
                encode::obj(&square),
                encode::obj_with(&square, "\r\n", "e-3"),
                b"# corners\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 1\nvn 0 0 1\n\
                  f 1/1/1 2/2/1 3//1 4\nf -4/-2 -2/-1 -1\n"
                    .to_vec(),
            ],
        ),
        (Format::Ply, "t.ply", ply),
        (
            Format::Stl,
            "t.stl",
            vec![
                encode::stl_binary(&square, "binary"),
                encode::stl_binary(&square, "solid s"),
                encode::stl_ascii(&square),
            ],
        ),
        (
            Format::Gltf,
            "t.gltf",
            vec![encode::gltf_text(&encode::with_uri(
                doc.clone(),
                &encode::data_uri(&bin),
            ))],
        ),
        (Format::Glb, "t.glb", vec![encode::glb(&doc, &bin)]),
    ]
}

/// Loads `bytes` as `format` from a folder that does not exist (so a glTF buffer URI that an
/// edit made up reads no file) with the fuzz targets' limits.
fn check(format: Format, name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    let path = Path::new("/nonexistent-obscura-test").join(name);
    let limits = LoadOptions {
        max_vertices: 1 << 16,
        max_triangles: 1 << 17,
    };
    match load_bytes(bytes, format, &path, &limits) {
        Ok(m) => prop_assert!(m.validate().is_ok(), "{format:?}: {:?}", m.validate()),
        Err(e) => prop_assert_eq!(e.path, path),
    }
    Ok(())
}

#[test]
fn every_seed_is_valid() {
    for (format, name, files) in seeds() {
        for (k, bytes) in files.iter().enumerate() {
            let path = Path::new("/nonexistent-obscura-test").join(name);
            let m = load_bytes(bytes, format, &path, &LoadOptions::default())
                .unwrap_or_else(|e| panic!("{format:?} seed {k}: {e}"));
            assert!(!m.triangles.is_empty(), "{format:?} seed {k}");
        }
    }
}

/// How a seed is broken.
#[derive(Clone, Copy, Debug)]
enum Mutation {
    /// Bytes overwritten: half of them with digits, which make plausible and huge counts.
    Bytes,
    /// Digits changed into other digits or a minus sign: numbers stay numbers, so a text file
    /// still parses and its values reach the checks behind the syntax.
    Digits,
    Both,
}

proptest! {
    // The format is drawn first: about 820 cases a format, of which about 270 change digits
    // only and 550 overwrite bytes; each format's own copy of this test had 256 of each kind
    // at most (PLY, STL and GLB bytes, glTF JSON digits).
    #![proptest_config(ProptestConfig::with_cases(4096))]

    /// A seed broken in a few places, and a third of the time cut short.
    #[test]
    fn mutated_valid_files_never_panic(
        format in 0usize..5,
        seed in any::<Index>(),
        mutation in prop_oneof![Just(Mutation::Bytes), Just(Mutation::Digits), Just(Mutation::Both)],
        edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
        digits in proptest::collection::vec((any::<usize>(), 0u8..12), 1..6),
        cut in any::<usize>(),
    ) {
        let (format, name, files) = &SEEDS.get_or_init(seeds)[format];
        let mut bytes = files[seed.index(files.len())].clone();
        if !matches!(mutation, Mutation::Digits) {
            for (at, b) in edits {
                let i = at % bytes.len();
                bytes[i] = if b % 2 == 0 { b'0' + b % 10 } else { b };
            }
        }
        let places: Vec<usize> = (0..bytes.len()).filter(|&k| bytes[k].is_ascii_digit()).collect();
        if !matches!(mutation, Mutation::Bytes) && !places.is_empty() {
            for (at, v) in digits {
                bytes[places[at % places.len()]] = match v {
                    10 => b'-',
                    11 => b'9',
                    d => b'0' + d,
                };
            }
        }
        if cut % 3 == 0 {
            bytes.truncate(cut % (bytes.len() + 1));
        }
        check(*format, name, &bytes)?;
    }
}
