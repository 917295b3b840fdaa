//! `obscura._obscura`: the extension module under the Python package `obscura`
//! (python/obscura/__init__.py holds the documented API and the duck typing of mesh objects).
//!
//! A thin layer, as polars' and pydantic-core's bindings are: it converts arguments
//! ([`arrays`], [`options`]), runs the library's bake with the GIL released ([`run`]) and maps
//! errors to Python exceptions ([`errors`]). Everything a bake does is the library's, called
//! exactly as `obscura bake` calls it, so the values are bit-identical to the CLI's `--raw`.

mod arrays;
mod errors;
mod options;
mod run;
mod tiles;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use obscura::bake::{bake_with_progress, BakeOptions, Preset};
use obscura::mesh::notice::{self, Oriented, Spelling};
use obscura::mesh::{self, Mesh};
use obscura::report::Report;
use obscura::texture::{TextureMap, TextureOptions};
use options::{Knobs, Plan};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::time::Instant;

/// Values, the report as JSON (when asked for) and the warnings the CLI would print.
type Baked<'py> = (Bound<'py, PyArray1<f32>>, Option<String>, Vec<String>);

/// Orients `mesh` as `plan` says and returns the notices the CLI prints on stderr, with the
/// options spelled as this package's keyword arguments.
fn orient(mesh: &mut Mesh, plan: &Plan, input: &str) -> (Oriented, Vec<String>) {
    let (oriented, notices) = notice::orient(mesh, plan.flip_normals, plan.orientation);
    let warnings = notices
        .iter()
        .map(|n| n.message(input, &Spelling::PYTHON))
        .collect();
    (oriented, warnings)
}

/// Bakes `mesh` (read from `input` in `load_seconds`) as `obscura bake` does.
fn bake_mesh<'py>(
    py: Python<'py>,
    mut mesh: Mesh,
    input: &str,
    knobs: &Knobs<'_>,
    progress: Option<&Bound<'py, PyAny>>,
    want_report: bool,
    load_seconds: f64,
) -> PyResult<Baked<'py>> {
    let t_total = Instant::now();
    let plan = knobs.plan()?;
    let (oriented, warnings) = orient(&mut mesh, &plan, input);
    let options = plan.options;
    // The solve's own memory, as the CLI reports it (resetting the process's peak counter,
    // so only when a report is asked for).
    let solve_memory = want_report
        .then(obscura::report::memory::PhaseMemory::begin)
        .flatten();
    let (result, threads) = run::run(py, plan.threads, progress, |watch| {
        bake_with_progress(&mesh, &options, watch).map(|r| (r, rayon::current_num_threads()))
    })?
    .map_err(|e| errors::bake(e, input))?;
    let report = want_report.then(|| {
        let mut report = Report::new(input, &mesh, &options, &result);
        report.threads = threads;
        report.seconds.load = load_seconds;
        report.seconds.total = load_seconds + t_total.elapsed().as_secs_f64();
        report.preset = plan.preset.to_string();
        report.orientation = Some(oriented.analysis);
        report.flipped = oriented.flipped;
        let solve_usage = solve_memory.as_ref().and_then(|m| m.usage());
        report.peak_rss_bytes = solve_memory
            .as_ref()
            .map_or_else(obscura::report::memory::peak_rss_bytes, |m| {
                m.process_peak()
            });
        report.solve_peak_rss_bytes = solve_usage.map(|u| u.peak);
        report.solve_added_rss_bytes = solve_usage.map(|u| u.added);
        report.to_json()
    });
    Ok((
        PyArray1::from_vec(py, result.accessibility),
        report,
        warnings,
    ))
}

/// Bakes `(n, 3)` vertices and `(m, k)` faces; see `obscura.bake`.
#[pyfunction]
#[pyo3(signature = (vertices, faces, options, progress=None, report=false))]
fn bake_arrays<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    options: Knobs<'py>,
    progress: Option<Bound<'py, PyAny>>,
    report: bool,
) -> PyResult<Baked<'py>> {
    let mesh = arrays::mesh(vertices, faces)?;
    bake_mesh(py, mesh, "arrays", &options, progress.as_ref(), report, 0.0)
}

/// Loads and bakes a mesh file; see `obscura.bake_file`.
#[pyfunction]
#[pyo3(signature = (path, options, progress=None, report=false))]
fn bake_path<'py>(
    py: Python<'py>,
    path: PathBuf,
    options: Knobs<'py>,
    progress: Option<Bound<'py, PyAny>>,
    report: bool,
) -> PyResult<Baked<'py>> {
    let t = Instant::now();
    let mesh = read(py, &path)?;
    let input = path.display().to_string();
    let load_seconds = t.elapsed().as_secs_f64();
    bake_mesh(
        py,
        mesh,
        &input,
        &options,
        progress.as_ref(),
        report,
        load_seconds,
    )
}

/// Reads a mesh file through the library's loaders, with the GIL released.
fn read(py: Python<'_>, path: &std::path::Path) -> PyResult<Mesh> {
    py.detach(|| mesh::load(path, &mesh::LoadOptions::default()))
        .map_err(errors::load)
}

/// Vertex positions and triangles.
type Arrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<u32>>);

/// Loads a mesh file: `(vertices (n, 3) float64, triangles (m, 3) uint32)`; see `obscura.load`.
#[pyfunction]
fn load<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Arrays<'py>> {
    let mesh = read(py, &path)?;
    let n = mesh.positions.len();
    let m = mesh.triangles.len();
    let vertices = PyArray1::from_vec(py, mesh.positions.into_flattened()).reshape([n, 3])?;
    let faces = PyArray1::from_vec(py, mesh.triangles.into_flattened()).reshape([m, 3])?;
    Ok((vertices, faces))
}

/// Bakes a `size` × `size` texture over per-corner UVs (of the `(k, 1)` face rows `subset`
/// only, every face occluding, when given); see `obscura.bake_texture`.
#[pyfunction]
#[pyo3(signature = (
    vertices, faces, uvs, face_uvs, size, dilate, options,
    progress=None, subset=None, wrap="repeat", overlap="mean", texel_step=None, texel_agree=None
))]
#[allow(clippy::too_many_arguments)]
fn bake_texture_arrays<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    uvs: &Bound<'py, PyAny>,
    face_uvs: &Bound<'py, PyAny>,
    size: i64,
    dilate: Option<i64>,
    options: Knobs<'py>,
    progress: Option<Bound<'py, PyAny>>,
    subset: Option<Bound<'py, PyAny>>,
    wrap: &str,
    overlap: &str,
    texel_step: Option<i64>,
    texel_agree: Option<f32>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    use obscura::texture::{Overlap, UvLayout, Wrap};
    // The command line's names and defaults (`--wrap`, `--overlap`).
    let wrap = match wrap {
        "repeat" => Wrap::Repeat,
        "mirror" => Wrap::MirroredRepeat,
        "clamp" => Wrap::ClampToEdge,
        w => {
            return Err(PyValueError::new_err(format!(
                "wrap must be 'repeat', 'mirror' or 'clamp', got {w:?}"
            )))
        }
    };
    let overlap: Overlap = overlap.parse().map_err(PyValueError::new_err)?;
    let mut mesh = arrays::mesh(vertices, faces)?;
    arrays::add_uvs(&mut mesh, uvs, face_uvs)?;
    let subset = subset
        .map(|s| arrays::indices(&s, "subset", mesh.face_count(), "faces", Some(1)))
        .transpose()?
        .map(|(faces, _)| faces);
    let plan = options.plan()?;
    let side = u32::try_from(size)
        .map_err(|_| PyValueError::new_err(format!("size must be positive, got {size}")))?;
    let dilate = match dilate {
        None => TextureOptions::default().dilate,
        Some(d) => u32::try_from(d)
            .ok()
            .filter(|&d| d <= 1024)
            .ok_or_else(|| PyValueError::new_err(format!("dilate must be 0..=1024, got {d}")))?,
    };
    let texture_options = TextureOptions {
        width: side,
        height: side,
        dilate,
        layout: UvLayout {
            wrap: [wrap; 2],
            overlap,
        },
        refine: obscura::texture::Refine::of_settings(
            texel_step
                .map(|n| {
                    u32::try_from(n).map_err(|_| {
                        PyValueError::new_err(format!("texel_step must be positive, got {n}"))
                    })
                })
                .transpose()?,
            texel_agree,
        ),
    };
    let (_, warnings) = orient(&mut mesh, &plan, "arrays");
    warn(py, &warnings)?;
    let bake = run::run(py, plan.threads, progress.as_ref(), |watch| match &subset {
        None => obscura::texture::bake_texture(&mesh, &plan.options, &texture_options, watch),
        Some(faces) => obscura::texture::bake_texture_of_faces(
            &mesh,
            faces,
            &plan.options,
            &texture_options,
            TextureMap::Ao,
            watch,
        ),
    })?
    .map_err(|e| errors::texture(e, "arrays"))?;
    let notes: Vec<String> = bake
        .warnings
        .iter()
        .map(|w| format!("arrays: {w}"))
        .collect();
    warn(py, &notes)?;
    let values = bake.texture().values().to_vec();
    PyArray1::from_vec(py, values).reshape([side as usize, side as usize])
}

/// Emits `warnings` as Python `UserWarning`s.
fn warn(py: Python<'_>, warnings: &[String]) -> PyResult<()> {
    let module = py.import("warnings")?;
    for w in warnings {
        module.call_method1(
            "warn",
            (
                w.as_str(),
                py.get_type::<pyo3::exceptions::PyUserWarning>(),
                3,
            ),
        )?;
    }
    Ok(())
}

/// Per-vertex values from an array or a file (raw .f32, our .ply/.obj/.glb output).
fn values_of(v: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f32>> {
    if let Ok(path) = v.extract::<PathBuf>() {
        return obscura::output::read_values(&path).map_err(|e| errors::values(e, &path));
    }
    arrays::values(v, name)
}

/// The CLI's `compare --json` metrics, as JSON; see `obscura.compare`.
#[pyfunction]
fn compare_values(truth: &Bound<'_, PyAny>, candidate: &Bound<'_, PyAny>) -> PyResult<String> {
    let t = values_of(truth, "truth")?;
    let c = values_of(candidate, "candidate")?;
    let metrics = obscura::bake::compare::compare(&t, &c)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    serde_json_string(&metrics)
}

fn serde_json_string(v: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The library's defaults, for the Python layer's docs and `None` arguments.
#[pyfunction]
fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let preset = Preset::default();
    let options = BakeOptions::from_preset(preset, BakeOptions::default().range);
    let d = PyDict::new(py);
    d.set_item("preset", preset.name())?;
    d.set_item("range", options.range.to_string())?;
    d.set_item("method", options.method.to_string())?;
    d.set_item("rays", options.rays)?;
    d.set_item("passes", options.passes)?;
    d.set_item("dilate", TextureOptions::default().dilate)?;
    d.set_item(
        "presets",
        Preset::ALL.iter().map(|p| p.name()).collect::<Vec<_>>(),
    )?;
    Ok(d)
}

#[pymodule]
fn _obscura(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(bake_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(bake_path, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(bake_texture_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(compare_values, m)?)?;
    m.add_function(wrap_pyfunction!(defaults, m)?)?;
    m.add_function(wrap_pyfunction!(tiles::bake_tile_part, m)?)?;
    m.add_function(wrap_pyfunction!(tiles::merge_parts, m)?)?;
    m.add("MeshError", m.py().get_type::<errors::MeshError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
