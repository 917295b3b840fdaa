//! Tiles: the merged parts of N tile tasks are bit-identical to one bake, for every method
//! and preset, on every shared mesh, with N = 2 and 7 (and N = 1, one tile that is the whole
//! mesh, on the meshes of up to ~10 k vertices); mismatched parts are refused.

use obscura::bake::{BakeOptions, Method, Preset, Range};
use obscura::mesh::Mesh;
use obscura::testing::{shared_mesh, SHARED_MESHES};
use obscura::tiles::{self, Identity, Part, TileError, TileId, TileTask};

pub(crate) fn identity() -> Identity {
    Identity {
        input_hash: "test-input".into(),
        context: String::new(),
    }
}

/// [`tiles::bake_tile`] of tile `tile`, without progress.
fn bake_tile(
    mesh: &Mesh,
    tile: TileId,
    options: &BakeOptions,
    identity: &Identity,
) -> Result<Part, TileError> {
    let task = TileTask {
        tile,
        options,
        identity,
        progress: &|_, _| {},
    };
    tiles::bake_tile(mesh, task)
}

/// Bakes every tile of `n`, round-trips each part through its bytes, and merges them.
fn tiled(mesh: &Mesh, options: &BakeOptions, n: usize) -> (Vec<f32>, Vec<Part>) {
    let parts: Vec<Part> = (0..n)
        .map(|index| {
            let tile = TileId { index, count: n };
            let p = bake_tile(mesh, tile, options, &identity()).unwrap();
            let back = Part::from_bytes(&p.to_bytes(), "part".as_ref()).unwrap();
            assert_eq!(back.vertices, p.vertices);
            assert_eq!(bits(&back.values), bits(&p.values));
            back
        })
        .collect();
    // Any order of the parts.
    let mut reversed = parts.clone();
    reversed.reverse();
    let merged = tiles::merge(&reversed, Some("test-input")).unwrap();
    assert_eq!(merged.options, *options);
    (merged.result.accessibility, parts)
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Asserts bit-identity of merged tiles with the whole bake on `meshes`.
fn check(options: BakeOptions, meshes: &[&str]) {
    for name in meshes {
        let mesh = shared_mesh(name);
        let whole = obscura::bake(&mesh, &options).unwrap().accessibility;
        // One tile repeats the whole bake through the tile path, and 2 tiles cut once: on the
        // small meshes, where they cost least; the large ones take 7 tiles only (the most cuts
        // and halos).
        let counts: &[usize] = if SMALL.contains(name) {
            &[1, 2, 7]
        } else {
            &[7]
        };
        for &n in counts {
            let (merged, parts) = tiled(&mesh, &options, n);
            let differ = whole
                .iter()
                .zip(&merged)
                .filter(|(a, b)| a.to_bits() != b.to_bits())
                .count();
            assert_eq!(
                differ,
                0,
                "{name}, {} {} range {}, {n} tiles: {differ} of {} vertices differ",
                options.method,
                options.knobs().passes,
                options.range,
                whole.len()
            );
            if n == 7
                && options.range == Range::PAPER
                && tiles::halo::scope(&options, mesh.scene_length()) != tiles::halo::Scope::Whole
            {
                // At L/12 the halo is smaller than the mesh for every tile (the point of it).
                for p in &parts {
                    assert!(
                        p.header.stats.loaded_triangles < mesh.triangles.len(),
                        "{name}: tile {} loaded every triangle",
                        p.header.tile
                    );
                }
            }
        }
    }
}

/// The meshes on which the all-pairs and the costlier methods run (up to ~10 k vertices).
const SMALL: [&str; 6] = ["teapot", "spot", "fandisk", "rocker-arm", "suzanne", "cow"];

fn paper(range: Range) -> BakeOptions {
    BakeOptions::from_preset(Preset::Paper, range)
}

#[test]
fn octree_tiles_are_bit_identical() {
    check(paper(Range::PAPER), &SHARED_MESHES);
    check(paper(Range::Infinite), &SHARED_MESHES);
}

#[test]
fn brute_force_tiles_are_bit_identical() {
    check(paper(Range::PAPER).with_method(Method::Brute), &SMALL);
    check(
        paper(Range::Infinite).with_method(Method::Brute),
        &["suzanne", "cow"],
    );
}

#[test]
fn hierarchy_tiles_are_bit_identical() {
    check(
        paper(Range::PAPER).with_method(Method::Hierarchy),
        &SHARED_MESHES,
    );
    let two = paper(Range::Infinite).with_method(Method::Hierarchy);
    two.knobs().passes = 2;
    two.knobs().emitter_side = obscura::bake::EmitterSide::Back;
    check(two, &SHARED_MESHES);
}

#[test]
fn ray_tiles_with_a_halo_are_bit_identical() {
    check(
        BakeOptions::from_preset(Preset::Balanced, Range::PAPER),
        &SHARED_MESHES,
    );
    check(
        BakeOptions::from_preset(Preset::Balanced, Range::Relative(0.3)),
        &SMALL,
    );
    check(
        BakeOptions::from_preset(Preset::Balanced, Range::Infinite),
        &SHARED_MESHES,
    );
}

#[test]
fn ray_tiles_with_a_tolerance_are_bit_identical() {
    // Each receiver's rounds follow its position and normal, which a tile computes in the
    // whole mesh's frame; the options (the tolerance among them) travel in the parts.
    for range in [Range::PAPER, Range::Infinite] {
        let o = BakeOptions::from_preset(Preset::Default, range).with_tracer(|t| {
            t.tolerance = Some(0.02);
        });
        check(o, &["teapot", "suzanne", "cow"]);
    }
    check(
        BakeOptions::from_preset(Preset::Default, Range::PAPER),
        &SMALL,
    );
}

#[test]
fn point_based_tiles_are_bit_identical() {
    check(
        paper(Range::PAPER).with_method(Method::PointBased),
        &SHARED_MESHES,
    );
    check(
        paper(Range::Infinite).with_method(Method::PointBased),
        &SMALL,
    );
}

#[test]
fn every_preset_tiles_bit_identically() {
    for preset in [
        Preset::Fast,
        Preset::Paper,
        Preset::Balanced,
        Preset::Accurate,
    ] {
        for range in [Range::PAPER, Range::Infinite] {
            check(BakeOptions::from_preset(preset, range), &["teapot", "cow"]);
        }
    }
    // The fast preset at `inf` (two passes, back faces) on every mesh.
    check(
        BakeOptions::from_preset(Preset::Fast, Range::Infinite),
        &SHARED_MESHES,
    );
}

#[test]
fn mismatched_parts_are_refused() {
    let mesh = shared_mesh("suzanne");
    let options = paper(Range::PAPER);
    let (_, parts) = tiled(&mesh, &options, 3);
    let merge = |p: &[Part]| tiles::merge(p, None).map(|_| ()).unwrap_err();
    let mismatch = |e: TileError, what: &str| match e {
        TileError::Mismatch(m) => assert!(m.contains(what), "{m:?} should say {what:?}"),
        e => panic!("{e:?}"),
    };
    // A missing tile, a tile given twice.
    mismatch(merge(&parts[..2]), "missing");
    mismatch(
        merge(&[parts[0].clone(), parts[0].clone(), parts[1].clone()]),
        "twice",
    );
    // Another input, other options, another tile count.
    let mut other = parts.clone();
    other[1].header.identity.input_hash = "another".into();
    mismatch(merge(&other), "input");
    let rays = BakeOptions::from_preset(Preset::Balanced, Range::PAPER);
    let p = bake_tile(&mesh, TileId { index: 1, count: 3 }, &rays, &identity()).unwrap();
    mismatch(merge(&[parts[0].clone(), p, parts[2].clone()]), "options");
    let (_, two) = tiled(&mesh, &options, 2);
    mismatch(merge(&[parts[0].clone(), two[1].clone()]), "tile count");
    // The merge's input is not the parts'.
    mismatch(
        tiles::merge(&parts, Some("another")).unwrap_err(),
        "another input",
    );
    // Damaged bytes.
    let bytes = parts[0].to_bytes();
    for cut in [0, 10, 20, bytes.len() - 1] {
        assert!(matches!(
            Part::from_bytes(&bytes[..cut], "p".as_ref()),
            Err(TileError::BadFile { .. })
        ));
    }
    // Bad tile numbers.
    for bad in ["3/3", "1", "a/2", "0/0"] {
        assert!(bad.parse::<TileId>().is_err(), "{bad}");
    }
    assert_eq!(
        "2/3".parse::<TileId>().unwrap(),
        TileId { index: 2, count: 3 }
    );
}

#[test]
fn chunks_bake_to_the_same_parts_as_the_whole_mesh() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["teapot", "stanford-bunny"] {
        let mesh = shared_mesh(name);
        let options = BakeOptions::from_preset(Preset::Balanced, Range::PAPER);
        let whole = obscura::bake(&mesh, &options).unwrap().accessibility;
        let paths =
            tiles::chunk::write_chunks(&mesh, 7, &options, &identity(), dir.path()).unwrap();
        let parts: Vec<Part> = paths
            .iter()
            .map(|p| tiles::chunk::bake_chunk_file(p, &|_, _| {}).unwrap())
            .collect();
        let merged = tiles::merge(&parts, Some("test-input")).unwrap();
        assert_eq!(bits(&merged.result.accessibility), bits(&whole), "{name}");
    }
    // Methods that load everything get no chunks.
    let e = tiles::chunk::write_chunks(
        &shared_mesh("cow"),
        2,
        &paper(Range::PAPER),
        &identity(),
        dir.path(),
    );
    assert!(matches!(e, Err(TileError::NeedsWholeMesh(_))));
    // A damaged chunk is refused, not baked.
    let path = dir.path().join("tile-0-of-7.chunk");
    let bytes = std::fs::read(&path).unwrap();
    for cut in [5, 40, bytes.len() - 3] {
        let r = tiles::chunk::Chunk::from_bytes(&bytes[..cut], &path);
        assert!(matches!(r, Err(TileError::BadFile { .. })), "cut at {cut}");
    }
}

#[test]
fn a_tile_of_a_file_joins_tiles_of_the_same_mesh_in_memory() {
    let path = obscura::testing::shared_mesh_path("cow");
    let options = BakeOptions::from_preset(Preset::Balanced, Range::PAPER);
    let policy = obscura::mesh::orientation::Policy::Warn;
    let identity = Identity::of_file(&path, false, policy).unwrap();
    let mut mesh = shared_mesh("cow");
    obscura::mesh::orientation::orient(&mut mesh, false, policy);
    let load = obscura::mesh::LoadOptions::default();
    let from_file = tiles::bake_file_tile(
        &path,
        TileId { index: 0, count: 2 },
        &options,
        &load,
        (false, policy),
        &|_, _| {},
    )
    .unwrap();
    let in_memory = bake_tile(&mesh, TileId { index: 1, count: 2 }, &options, &identity).unwrap();
    let merged = tiles::merge(&[from_file, in_memory], Some(&identity.input_hash)).unwrap();
    let whole = obscura::bake(&mesh, &options).unwrap().accessibility;
    assert_eq!(bits(&merged.result.accessibility), bits(&whole));
    // A missing file is an error that names it.
    let e = tiles::bake_file_tile(
        "nope.obj".as_ref(),
        TileId { index: 0, count: 2 },
        &options,
        &load,
        (false, policy),
        &|_, _| {},
    );
    assert!(matches!(e, Err(TileError::Io { .. })));
}

/// Writes `mesh` as a binary PLY (float positions, our output's layout) and returns its path.
fn binary_ply(mesh: &Mesh, dir: &std::path::Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(format!("{name}.ply"));
    let nan = vec![f32::NAN; mesh.positions.len()];
    let mut bytes = Vec::new();
    obscura::output::write_ply(&mut bytes, mesh, &nan).unwrap();
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn chunks_streamed_from_a_binary_ply_are_the_chunks_cut_in_memory() {
    use obscura::mesh::orientation::Policy;
    let dir = tempfile::tempdir().unwrap();
    let inward = obscura::testing::uv_sphere(1.0, 12, 24, true);
    let bunny = binary_ply(&shared_mesh("stanford-bunny"), dir.path(), "bunny");
    let sphere = binary_ply(&inward, dir.path(), "inward");
    // Big-endian doubles with an extra property, as a triangle list.
    use obscura::testing::encode::{self, PlyFormat, Scene};
    let be = dir.path().join("inward-be.ply");
    let scene = Scene::of(&inward);
    std::fs::write(&be, encode::ply(&scene, PlyFormat::BinaryBe, true, false)).unwrap();
    let options = BakeOptions::for_choice(None, None, Range::PAPER);
    let load = obscura::mesh::LoadOptions::default();
    let cases = [
        (&bunny, 1, false, Policy::Auto),
        (&bunny, 2, false, Policy::Auto),
        (&bunny, 7, true, Policy::Warn),
        (&sphere, 3, false, Policy::Auto),
        (&sphere, 3, true, Policy::Auto),
        (&sphere, 2, false, Policy::Warn),
        (&sphere, 2, false, Policy::Keep),
        (&be, 4, false, Policy::Auto),
    ];
    for (i, &(path, n, flip, policy)) in cases.iter().enumerate() {
        streamed_is_cut(path, n, (flip, policy), &dir.path().join(format!("{i}")));
    }
    // The inside-out sphere was flipped under auto and not under warn.
    assert!(
        obscura::mesh::orientation::analyze(&inward).verdict
            == obscura::mesh::orientation::Verdict::Inward
    );
    // Inputs that do not stream: the caller loads them.
    let ascii = dir.path().join("ascii.ply");
    std::fs::write(&ascii, encode::ply(&scene, PlyFormat::Ascii, false, true)).unwrap();
    let stl = dir.path().join("inward.stl");
    std::fs::write(&stl, encode::stl_binary(&scene, "")).unwrap();
    for input in [ascii.as_path(), stl.as_path()] {
        let r = tiles::stream::write_chunks_streaming(
            input,
            2,
            &options,
            &load,
            (false, Policy::Auto),
            &identity(),
            &dir.path().join("none"),
        );
        assert!(
            matches!(r, Ok(tiles::stream::Streaming::NotStreamed(_))),
            "{}",
            input.display()
        );
    }
    // A damaged file is a load error naming it, and leaves no scratch files.
    let bytes = std::fs::read(&bunny).unwrap();
    let broken = dir.path().join("broken.ply");
    std::fs::write(&broken, &bytes[..bytes.len() - 7]).unwrap();
    let out = dir.path().join("broken-chunks");
    let r = tiles::stream::write_chunks_streaming(
        &broken,
        2,
        &options,
        &load,
        (false, Policy::Auto),
        &identity(),
        &out,
    );
    assert!(
        matches!(&r, Err(TileError::Load(m)) if m.contains("broken.ply")),
        "{r:?}"
    );
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 0);
}

/// Cuts `path` into `n` chunks in memory (after a load) and streamed, in folders under
/// `dir`, and checks that the streamed cut is the same: the same counts, the same orientation
/// decision, byte-identical chunk files, and no temporary files left.
pub(crate) fn streamed_is_cut(
    path: &std::path::Path,
    n: usize,
    (flip, policy): (bool, obscura::mesh::orientation::Policy),
    dir: &std::path::Path,
) {
    let case = format!("{} n={n} flip={flip} {policy:?}", path.display());
    let options = BakeOptions::for_choice(None, None, Range::PAPER);
    let load = obscura::mesh::LoadOptions::default();
    let (a, b) = (dir.join("memory"), dir.join("streamed"));
    let id = Identity::of_file(path, flip, policy).unwrap();
    let mut mesh = obscura::mesh::load(path, &load).unwrap();
    let oriented = obscura::mesh::orientation::orient(&mut mesh, flip, policy);
    let cut = tiles::chunk::write_chunks(&mesh, n, &options, &id, &a).unwrap();
    let streamed =
        tiles::stream::write_chunks_streaming(path, n, &options, &load, (flip, policy), &id, &b)
            .unwrap()
            .done()
            .unwrap_or_else(|| panic!("{case}: not streamed"));
    assert_eq!(streamed.vertices, mesh.positions.len(), "{case}");
    assert_eq!(streamed.triangles, mesh.triangles.len(), "{case}");
    assert_eq!(
        streamed.dropped_degenerate_triangles, mesh.info.dropped_degenerate_triangles,
        "{case}"
    );
    assert_eq!(streamed.format, mesh.info.format, "{case}");
    assert_eq!(
        streamed.oriented.auto_flipped, oriented.auto_flipped,
        "{case}"
    );
    assert_eq!(
        streamed.oriented.warn_inside_out, oriented.warn_inside_out,
        "{case}"
    );
    assert_eq!(
        streamed.oriented.analysis.verdict, oriented.analysis.verdict,
        "{case}"
    );
    assert_eq!(
        streamed.oriented.analysis.relative_volume.to_bits(),
        oriented.analysis.relative_volume.to_bits(),
        "{case}"
    );
    assert_eq!(streamed.paths.len(), cut.len(), "{case}");
    for (x, y) in cut.iter().zip(&streamed.paths) {
        assert_eq!(x.file_name(), y.file_name());
        let (x, y) = (std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
        assert!(x == y, "{case}: {} differs", y.len());
    }
    // Only the chunks are left (the temporary per-tile files are gone).
    assert_eq!(std::fs::read_dir(&b).unwrap().count(), n, "{case}");
}

/// An OBJ of a wavy `rows` × `cols` grid of quads written row by row, each row's faces right
/// after its vertices with negative indices (and some `i/t`, `i/t/n` and `i//n` corners), and
/// a forward reference, a pentagon, a degenerate face, a `w`, `vt`/`vn`/`g`/`s` statements,
/// comments (one not UTF-8) and CRLF line ends.
fn tricky_obj(rows: usize, cols: usize) -> Vec<u8> {
    let mut t = String::from("# a grid\r\nf 1 ");
    t += &format!("{} 2\r\n", cols + 2); // Before any vertex.
    t += "vt 0 0\nvt 1 0.5\nvn 0 0 1\ng grid\ns 1\n";
    let w = cols + 1;
    for r in 0..=rows {
        for c in 0..=cols {
            let (x, y) = (c as f64 * 0.37, r as f64 * 0.29);
            let z = (x * 1.3).sin() * (y * 0.7).cos() / 3.0;
            let extra = if (r + c) % 5 == 0 { " 1.0" } else { "" };
            t += &format!("v {x} {y} {z}{extra}\r\n");
        }
        if r == 0 {
            continue;
        }
        let so_far = ((r + 1) * w) as i64;
        let neg = |rr: usize, c: usize| (rr * w + c) as i64 - so_far;
        for c in 0..cols {
            let q = [neg(r - 1, c), neg(r - 1, c + 1), neg(r, c + 1), neg(r, c)];
            t += &match c % 4 {
                0 => format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]),
                1 => format!("f {}/1 {}/2 {}/1 {}/2 # quad\n", q[0], q[1], q[2], q[3]),
                2 => format!("f {}/1/1 {}/2/1 {}/-1/1 {}/-2/1\n", q[0], q[1], q[2], q[3]),
                _ => format!("fo {}//1 {}//1 {}//1 {}//1\n", q[0], q[1], q[2], q[3]),
            };
        }
    }
    // A pentagon over the last two rows, in positive indices, and a degenerate face.
    let p = |r: usize, c: usize| r * w + c + 1;
    t += &format!(
        "f {} {} {} {} {}\n",
        p(rows - 1, 0),
        p(rows - 1, 1),
        p(rows - 1, 2),
        p(rows, 2),
        p(rows, 0)
    );
    t += "f 3 3 4\n";
    let mut bytes = t.into_bytes();
    bytes.extend_from_slice(b"# caf\xe9\r\n");
    bytes
}

#[test]
fn chunks_streamed_from_an_obj_are_the_chunks_cut_in_memory() {
    use obscura::mesh::orientation::Policy;
    let dir = tempfile::tempdir().unwrap();
    let teapot = obscura::testing::shared_mesh_path("teapot");
    let bunny = obscura::testing::shared_mesh_path("stanford-bunny");
    let grid = dir.path().join("grid.obj");
    std::fs::write(&grid, tricky_obj(14, 17)).unwrap();
    // The inside-out sphere as an OBJ, every face by negative indices after the vertices.
    let inward = obscura::testing::uv_sphere(1.0, 12, 24, true);
    let mut text = String::new();
    for p in &inward.positions {
        text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    let nv = inward.positions.len() as i64;
    for t in &inward.triangles {
        let [a, b, c] = t.map(|v| v as i64 - nv);
        text += &format!("f {a} {b} {c}\n");
    }
    let sphere = dir.path().join("inward.obj");
    std::fs::write(&sphere, text).unwrap();
    let mut k = 0;
    for path in [&teapot, &bunny] {
        for n in [1, 2, 7] {
            streamed_is_cut(
                path,
                n,
                (false, Policy::Auto),
                &dir.path().join(format!("{k}")),
            );
            k += 1;
        }
    }
    let more = [
        (&grid, 1, false, Policy::Auto),
        (&grid, 2, false, Policy::Auto),
        (&grid, 7, true, Policy::Warn),
        (&bunny, 3, true, Policy::Keep),
        (&sphere, 3, false, Policy::Auto),
        (&sphere, 2, false, Policy::Warn),
    ];
    for (path, n, flip, policy) in more {
        streamed_is_cut(path, n, (flip, policy), &dir.path().join(format!("{k}")));
        k += 1;
    }
    let grid_mesh = obscura::mesh::load(&grid, &Default::default()).unwrap();
    assert_eq!(grid_mesh.info.dropped_degenerate_triangles, 1);
    assert_eq!(grid_mesh.face_count(), 14 * 17 + 3);
    assert_eq!(
        grid_mesh.triangles.len(),
        2 * 14 * 17 + 1 + 3,
        "quads and the pentagon fanned"
    );
    assert!(
        obscura::mesh::orientation::analyze(&inward).verdict
            == obscura::mesh::orientation::Verdict::Inward
    );

    // An OBJ with one fault is refused with the load's error, and leaves no scratch files.
    let options = BakeOptions::for_choice(None, None, Range::PAPER);
    let load = obscura::mesh::LoadOptions::default();
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (i, text) in [
        format!("{tri}v 0 x 0\nf 1 2 3\n"),
        format!("{tri}v 0 0\nf 1 2 3\n"),
        format!("{tri}v 0 inf 0\nf 1 2 3\n"),
        format!("{tri}f 1 2 3\nf 1 2 9\n"),
        format!("{tri}f 1 2 3\nf 0 1 2\n"),
        format!("{tri}f 1 2 3\nf -1 -2 -4\n"),
        format!("{tri}f 1 2 3\nf 1 2/x 3\nf 1 2\n"),
        format!("{tri}f 1 2 q\n"),
        format!("{tri}f 1 1 2\n"),
        tri.to_string(),
        "# nothing\n".to_string(),
    ]
    .iter()
    .enumerate()
    {
        let bad = dir.path().join(format!("bad{i}.obj"));
        std::fs::write(&bad, text).unwrap();
        let expected = obscura::mesh::load(&bad, &load).unwrap_err().to_string();
        let out = dir.path().join(format!("bad{i}"));
        let r = tiles::stream::write_chunks_streaming(
            &bad,
            2,
            &options,
            &load,
            (false, Policy::Auto),
            &identity(),
            &out,
        );
        assert!(
            matches!(&r, Err(TileError::Load(m)) if *m == expected),
            "{text:?}: {r:?}, expected {expected}"
        );
        assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 0);
    }
    // The vertex limit, as a load's.
    let few = obscura::mesh::LoadOptions {
        max_vertices: 100,
        ..Default::default()
    };
    let expected = obscura::mesh::load(&teapot, &few).unwrap_err().to_string();
    let r = tiles::stream::write_chunks_streaming(
        &teapot,
        2,
        &options,
        &few,
        (false, Policy::Auto),
        &identity(),
        &dir.path().join("few"),
    );
    assert!(
        matches!(&r, Err(TileError::Load(m)) if *m == expected),
        "{r:?}"
    );
}
