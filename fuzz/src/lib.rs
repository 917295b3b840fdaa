//! What the fuzz targets share: the loader limits, the checks every load result must pass, the
//! folder glTF inputs are "read from", and the bake cross-check (octree against brute force).
//!
//! The contract being fuzzed is obscura's (see `crates/obscura/src/mesh/mod.rs`): a loader of
//! untrusted bytes returns a `Mesh` that passes `Mesh::validate`, or a `LoadError` that names the
//! file on one line; it never panics, never allocates from an unchecked count, and never reads
//! a file outside the input's folder. The bake of any loaded mesh gives values in [0, 1], or NaN
//! exactly at the vertices without an element, and the octree gives brute force's values.

use obscura::element::Elements;
use obscura::mesh::{self, Format, LoadError, LoadOptions, Mesh};
use obscura::bake::{self, BakeOptions, EmitterSide, Grouping, Method, PassCombine, Range};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The corpus encoders (reference scene in every format), shared with the CLI's corpus test.
pub use obscura::testing::encode;

/// Limits for the loader targets: far above what a fuzz input (≤ 64 KiB) can hold honestly, so
/// only amplification (a glTF mesh instanced many times) reaches them.
pub fn loader_options() -> LoadOptions {
    LoadOptions {
        max_vertices: 1 << 16,
        max_triangles: 1 << 17,
    }
}

/// Limits for the bake target: small, so that brute force stays fast (≤ 2000² pairs).
pub fn bake_options() -> LoadOptions {
    LoadOptions {
        max_vertices: 2000,
        max_triangles: 8000,
    }
}

/// A private folder for this process holding `buffer.bin` and `sub/buffer.bin` (the reference
/// scene's glTF buffer), so that JSON inputs naming an external buffer reach the file-reading
/// code. Inputs are "at" `folder/input.<ext>`.
pub fn input_folder() -> &'static Path {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(|| {
        let dir = std::env::temp_dir()
            .join(format!("obscura-fuzz-{}", std::process::id()))
            .join("in");
        let (_, bin) = encode::gltf(&encode::reference());
        std::fs::create_dir_all(dir.join("sub")).expect("cannot create the fuzz input folder");
        std::fs::write(dir.join("buffer.bin"), &bin).expect("cannot write buffer.bin");
        std::fs::write(dir.join("sub/buffer.bin"), &bin).expect("cannot write sub/buffer.bin");
        // A real file just outside the folder, so that `../secret.bin` is refused for leaving
        // the folder, not for being missing.
        std::fs::write(dir.join("../secret.bin"), b"outside").expect("cannot write secret.bin");
        dir
    })
}

/// The path an input of `format` is given as.
pub fn input_path(format: Format) -> PathBuf {
    input_folder().join(match format {
        Format::Obj => "input.obj",
        Format::Ply => "input.ply",
        Format::Stl => "input.stl",
        Format::Gltf => "input.gltf",
        Format::Glb => "input.glb",
    })
}

/// Loads `data` as `format` and checks the result: a valid mesh with elements that validate,
/// or an error naming the path on one line.
pub fn load_and_check(data: &[u8], format: Format, options: &LoadOptions) -> Option<Mesh> {
    let path = input_path(format);
    match mesh::load_bytes(data, format, &path, options) {
        Ok(m) => {
            check_mesh(&m, options);
            Some(m)
        }
        Err(e) => {
            check_error(&e, &path);
            None
        }
    }
}

/// The invariants of a loaded mesh.
pub fn check_mesh(m: &Mesh, options: &LoadOptions) {
    if let Err(e) = m.validate() {
        panic!("loaded mesh is invalid: {e}");
    }
    assert!(!m.triangles.is_empty(), "a mesh without triangles loaded");
    assert!(
        m.positions.len() <= options.max_vertices,
        "vertex limit ignored"
    );
    assert!(
        m.triangles.len() <= options.max_triangles,
        "triangle limit ignored"
    );
    let corners: usize = (0..m.face_count()).map(|k| m.face(k).len()).sum();
    assert_eq!(corners, m.polygons.len());
    let e = Elements::from_mesh(m);
    if let Err(msg) = e.validate() {
        panic!("elements of a loaded mesh are invalid: {msg}");
    }
    assert_eq!(e.vertex_count, m.positions.len());
}

/// The error contract: names the input, fits on one line.
pub fn check_error(e: &LoadError, path: &Path) {
    assert_eq!(e.path, path, "error names another file");
    let text = e.to_string();
    assert!(
        text.starts_with(&*path.to_string_lossy()),
        "error does not start with the path: {text}"
    );
    assert!(
        !text.contains('\n') && !text.contains('\r'),
        "error is not one line: {text:?}"
    );
}

/// The bake target: byte 0 picks the format, bytes 1 and 2 the options, the rest is the file.
pub fn bake_check(data: &[u8]) {
    let [select, o1, o2, file @ ..] = data else {
        return;
    };
    let format = match select % 5 {
        0 => Format::Obj,
        1 => Format::Ply,
        2 => Format::Stl,
        3 => Format::Glb,
        _ => Format::Gltf,
    };
    let load = bake_options();
    let Some(mesh) = load_and_check(file, format, &load) else {
        return;
    };
    let options = BakeOptions {
        method: Method::Octree,
        range: match o1 & 3 {
            0 => Range::Infinite,
            1 => Range::PAPER,
            2 => Range::Relative(0.3),
            _ => Range::Absolute(0.5),
        },
        leaf_size: 1 + ((o1 >> 2) & 7) as usize,
        hemisphere_test: o1 & 0x20 == 0,
        grouping: if o1 & 0x40 == 0 {
            Grouping::PerLeaf
        } else {
            Grouping::PerReceiver
        },
        passes: if o2 & 4 == 0 { 1 } else { 2 },
        combine: if o2 & 8 == 0 {
            PassCombine::MeanOfLastTwo
        } else {
            PassCombine::Last
        },
        emitter_side: match o2 & 3 {
            1 => EmitterSide::Back,
            2 => EmitterSide::Both,
            _ => EmitterSide::Front,
        },
        ..BakeOptions::default()
    };
    let octree = bake::bake(&mesh, &options);
    point_based_check(&mesh, &options, o2, octree.is_ok());
    let brute = bake::bake(
        &mesh,
        &BakeOptions {
            method: Method::Brute,
            ..options
        },
    );
    let (octree, brute) = match (octree, brute) {
        (Ok(a), Ok(b)) => (a.accessibility, b.accessibility),
        (Err(a), Err(b)) => {
            assert_eq!(a, b, "octree and brute fail differently");
            return;
        }
        (a, b) => panic!(
            "octree and brute disagree on success: {:?} vs {:?}",
            a.map(|_| ()),
            b.map(|_| ())
        ),
    };
    assert_conventions(&mesh, "octree", &octree);
    assert_conventions(&mesh, "brute", &brute);
    for (k, (&a, &b)) in octree.iter().zip(&brute).enumerate() {
        if a.is_nan() {
            continue;
        }
        assert!(
            (a - b).abs() <= 1e-4,
            "vertex {k}: octree {a} vs brute {b} ({options:?})"
        );
    }
}

/// Per-vertex values follow the conventions: one per input vertex, NaN exactly where a vertex
/// has no element, in [0, 1] elsewhere.
fn assert_conventions(mesh: &obscura::mesh::Mesh, label: &str, values: &[f32]) {
    let elements = Elements::from_mesh(mesh);
    let mut has_element = vec![false; mesh.positions.len()];
    for &v in &elements.vertex {
        has_element[v as usize] = true;
    }
    assert_eq!(values.len(), mesh.positions.len(), "{label}");
    for (k, &a) in values.iter().enumerate() {
        assert_eq!(a.is_nan(), !has_element[k], "{label} value {k} is {a}");
        assert!(
            a.is_nan() || (0.0..=1.0).contains(&a),
            "{label} value {k} is {a}"
        );
    }
}

/// The point-based method on the same mesh and range, its splat angle from `o2`'s high bits:
/// it must not panic, fail exactly when the octree did (`octree_ok`), and follow the
/// conventions.
fn point_based_check(mesh: &obscura::mesh::Mesh, options: &BakeOptions, o2: &u8, octree_ok: bool) {
    let o = BakeOptions {
        method: Method::PointBased,
        splat: [0.0, 0.05, 0.1, 0.4][(o2 >> 4) as usize & 3],
        ..*options
    };
    match bake::bake(mesh, &o) {
        Ok(r) if octree_ok => assert_conventions(mesh, "point-based", &r.accessibility),
        Err(_) if !octree_ok => {}
        r => panic!(
            "point-based and octree disagree on success: {:?} vs octree ok = {octree_ok}",
            r.map(|_| ())
        ),
    }
}

/// One worker thread for the solver: the machine is shared, and results do not depend on it.
pub fn single_thread() {
    static ONCE: OnceLock<()> = OnceLock::new();
    ONCE.get_or_init(|| {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build_global();
    });
}
