//! `bake --vertex-fit least-squares`, `compare --surface` and `bake --texture-format`
//! through the real binary (the fit's known answers are the library's unit tests in
//! `bake/fit.rs`).

use obscura::testing::{files_in, path_str as s, run, shared_mesh_path as shared, stderr, stdout};
use std::path::Path;
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

#[test]
fn least_squares_reports_its_fit_keeps_the_nan_pattern_and_ignores_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let mesh = shared("suzanne");
    let base = ["bake", s(&mesh), "--rays", "16", "--quiet"];
    let o = obscura(&[&base[..], &["--raw", s(&d("s.f32"))]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    for threads in ["1", "2"] {
        let raw = d(&format!("l{threads}.f32"));
        let o = obscura(
            &[
                &base[..],
                &[
                    "--vertex-fit",
                    "least-squares",
                    "--samples-per-area",
                    "3000",
                    "--threads",
                    threads,
                    "--raw",
                    s(&raw),
                    "--report",
                    s(&d("r.json")),
                ],
            ]
            .concat(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let read = |n: &str| obscura::output::read_raw(&d(n)).unwrap();
    let (sample, one, two) = (read("s.f32"), read("l1.f32"), read("l2.f32"));
    assert_eq!(obscura::testing::bits(&one), obscura::testing::bits(&two));
    assert_eq!(one.len(), sample.len());
    for (a, b) in one.iter().zip(&sample) {
        assert_eq!(a.is_nan(), b.is_nan());
        assert!(a.is_nan() || (0.0..=1.0).contains(a));
    }
    assert_ne!(
        obscura::testing::bits(&one),
        obscura::testing::bits(&sample)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d("r.json")).unwrap()).unwrap();
    let fit = &report["vertex_fit"];
    assert_eq!(fit["fit"], "least-squares");
    assert_eq!(fit["samples_per_area"], 3000.0);
    assert!(fit["samples"].as_u64().unwrap() >= report["triangles"].as_u64().unwrap());
    assert!(fit["cg_iterations"].as_u64().unwrap() > 0);
    assert!(fit["cg_relative_residual"].as_f64().unwrap() <= 1e-7);
    assert_eq!(fit["cg_converged"], true);
    // A plain bake's report has no such key.
    let o = obscura(&[&base[..], &["--report", s(&d("p.json"))]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!std::fs::read_to_string(d("p.json"))
        .unwrap()
        .contains("vertex_fit"));
}

#[test]
fn compare_surface_judges_every_field_at_the_same_points() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let mesh = shared("suzanne");
    let o = obscura(&[
        "bake",
        s(&mesh),
        "--rays",
        "16",
        "--quiet",
        "--raw",
        s(&d("s.f32")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // An all-open field: its error is the reference's distance from 1.
    let n = obscura::output::read_raw(&d("s.f32")).unwrap().len();
    obscura::output::write_atomic(&d("one.f32"), |w| {
        obscura::output::write_raw(w, &vec![1.0; n])
    })
    .unwrap();
    let (field, one) = (d("s.f32"), d("one.f32"));
    let args = [
        "compare",
        "--surface",
        s(&mesh),
        s(&field),
        s(&one),
        "--points",
        "400",
        "--rays",
        "64",
        "--json",
    ];
    let o = obscura(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let fields = j["fields"].as_array().unwrap();
    assert_eq!(fields.len(), 2);
    let m = |k: usize, key: &str| fields[k]["metrics"][key].as_f64().unwrap();
    assert_eq!(m(0, "compared"), 400.0);
    // Suzanne is not open everywhere: all-open is too light on average, and worse than AO.
    assert!(m(1, "mean_signed_error") > 0.05, "{j}");
    assert!(m(0, "rmse") < m(1, "rmse"), "{j}");
    // The same seed gives the same numbers.
    assert_eq!(stdout(&obscura(&args)), stdout(&o));
    // A field of the wrong length, or a missing file: exit 2 naming it.
    std::fs::write(d("short.f32"), [0u8; 8]).unwrap();
    let o = obscura(&["compare", "--surface", s(&mesh), s(&d("short.f32"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("short.f32"), "{}", stderr(&o));
}

#[test]
fn texture_formats_round_trip_and_the_glb_keeps_its_8_bit_png() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let mesh = shared("spot");
    let bake = |format: &str, glb: &str| {
        let o = obscura(&[
            "bake",
            s(&mesh),
            "--rays",
            "8",
            "--texture",
            "32",
            "--texture-format",
            format,
            "-o",
            s(&d(glb)),
            "--quiet",
        ]);
        assert!(o.status.success(), "{format}: {}", stderr(&o));
    };
    bake("png8", "a.glb");
    bake("png16", "b.glb");
    bake("exr", "c.glb");
    assert_eq!(
        files_in(dir.path()),
        ["a.glb", "a_ao.png", "b.glb", "b_ao.png", "c.glb", "c_ao.exr"]
    );
    // The glTF outputs embed the same 8-bit PNG whatever the file's format.
    let glb = |n: &str| std::fs::read(d(n)).unwrap();
    assert_eq!(glb("a.glb"), glb("b.glb"));
    assert_eq!(glb("a.glb"), glb("c.glb"));
    // 16-bit PNG, read with the png crate: gray, 16 bits, within 8-bit rounding of png8's.
    let decode = |n: &str| {
        let mut r = png::Decoder::new(std::fs::File::open(d(n)).unwrap())
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info.bit_depth, info.color_type, buf)
    };
    let (depth8, _, eight) = decode("a_ao.png");
    let (depth16, color, sixteen) = decode("b_ao.png");
    assert_eq!(
        (depth8, depth16, color),
        (
            png::BitDepth::Eight,
            png::BitDepth::Sixteen,
            png::ColorType::Grayscale
        )
    );
    let sixteen: Vec<f32> = sixteen
        .chunks_exact(2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]) as f32 / 65535.0)
        .collect();
    assert_eq!(sixteen.len(), eight.len());
    for (a, &b) in sixteen.iter().zip(&eight) {
        assert!((a - b as f32 / 255.0).abs() <= 0.5 / 255.0 + 1e-6);
    }
    // EXR, read with the exr crate: the float values, within 16-bit rounding of png16's, and
    // not all on the 8-bit grid (it keeps more than the PNG).
    let exr = obscura::texture::Texture::decode_exr(&glb("c_ao.exr")).unwrap();
    assert_eq!((exr.width(), exr.height()), (32, 32));
    for (a, b) in exr.values().iter().zip(&sixteen) {
        assert!((a - b).abs() <= 0.5 / 65535.0 + 1e-6, "{a} vs {b}");
    }
    assert!(exr
        .values()
        .iter()
        .any(|v| ((v * 255.0).round() - v * 255.0).abs() > 1e-3));
}

#[test]
fn bad_texture_format_combinations_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let mesh = shared("spot");
    let (png, exr, ply) = (d("t.png"), d("t.exr"), d("m.ply"));
    let cases: [&[&str]; 4] = [
        // An EXR under a PNG name, and a PNG under an EXR name.
        &[
            "--texture",
            "32",
            "--texture-format",
            "exr",
            "--texture-out",
            s(&png),
        ],
        &[
            "--texture",
            "32",
            "--texture-format",
            "png16",
            "--texture-out",
            s(&exr),
        ],
        // A format without a texture, samples without the fit.
        &["--texture-format", "exr", "-o", s(&ply)],
        &["--samples-per-area", "100", "-o", s(&ply)],
    ];
    for extra in cases {
        let o = obscura(&[&["bake", s(&mesh), "--quiet"][..], extra].concat());
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(!stderr(&o).is_empty());
    }
    assert!(files_in(dir.path()).is_empty());
}
