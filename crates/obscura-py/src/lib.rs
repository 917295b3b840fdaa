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
use obscura::bake::{BakeOptions, Preset};
use obscura::job;
use obscura::mesh::{self, Mesh};
use obscura::texture::{TextureMap, TextureOptions};
use options::Knobs;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Values, the report as JSON (when asked for) and the warnings the CLI would print.
type Baked<'py> = (Bound<'py, PyArray1<f32>>, Option<String>, Vec<String>);

/// The job's warnings as this package words them (options spelled as keyword arguments).
fn messages(warnings: &[job::Warning]) -> Vec<String> {
    warnings
        .iter()
        .map(|w| w.message(&job::Spelling::PYTHON))
        .collect()
}

/// Bakes `input` as `obscura bake` does: the job's plan and run, with the GIL released.
fn bake_input<'py>(
    py: Python<'py>,
    input: job::Input,
    knobs: &Knobs<'_>,
    progress: Option<&Bound<'py, PyAny>>,
    want_report: bool,
) -> PyResult<Baked<'py>> {
    let plan = knobs.plan(input, want_report)?;
    let outcome = run::run(py, progress, |watch| job::run(plan, watch))?.map_err(errors::job)?;
    let report = want_report.then(|| outcome.report.to_json());
    Ok((
        PyArray1::from_vec(py, outcome.values),
        report,
        messages(&outcome.warnings),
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
    let mesh = Box::new(arrays::mesh(vertices, faces)?);
    let input = job::Input::Mesh {
        mesh,
        name: "arrays".into(),
    };
    bake_input(py, input, &options, progress.as_ref(), report)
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
    bake_input(
        py,
        job::Input::Path(path),
        &options,
        progress.as_ref(),
        report,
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

/// The texture options of `bake_texture`'s arguments, with the command line's names and
/// defaults (`--wrap`, `--overlap`, `--dilate`, `--texel-step`, `--texel-agree`).
fn texture_options(
    size: i64,
    dilate: Option<i64>,
    wrap: &str,
    overlap: &str,
    texel_step: Option<i64>,
    texel_agree: Option<f32>,
) -> PyResult<TextureOptions> {
    use obscura::texture::{Overlap, UvLayout, Wrap};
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
    let side = u32::try_from(size)
        .map_err(|_| PyValueError::new_err(format!("size must be positive, got {size}")))?;
    let dilate = match dilate {
        None => TextureOptions::default().dilate,
        Some(d) => u32::try_from(d)
            .ok()
            .filter(|&d| d <= 1024)
            .ok_or_else(|| PyValueError::new_err(format!("dilate must be 0..=1024, got {d}")))?,
    };
    let texel_step = texel_step
        .map(|n| {
            u32::try_from(n)
                .map_err(|_| PyValueError::new_err(format!("texel_step must be positive, got {n}")))
        })
        .transpose()?;
    Ok(TextureOptions {
        width: side,
        height: side,
        dilate,
        layout: UvLayout {
            wrap: [wrap; 2],
            overlap,
        },
        refine: obscura::texture::Refine::of_settings(texel_step, texel_agree),
    })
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
    let texture_options = texture_options(size, dilate, wrap, overlap, texel_step, texel_agree)?;
    let side = texture_options.width;
    let mut mesh = arrays::mesh(vertices, faces)?;
    arrays::add_uvs(&mut mesh, uvs, face_uvs)?;
    let face_count = mesh.face_count();
    let subset = subset
        .map(|s| arrays::indices(&s, "subset", face_count, "faces", Some(1)))
        .transpose()?
        .map(|(faces, _)| faces);
    let input = job::Input::Mesh {
        mesh: Box::new(mesh),
        name: "arrays".into(),
    };
    let plan = options.plan(input, false)?;
    // Read (it is in memory) and oriented by the job; the map is the texture stage's.
    let loaded = plan.load().map_err(errors::job)?;
    warn(py, &messages(loaded.warnings()))?;
    let (mesh, options) = (&loaded.mesh, loaded.plan().options());
    let bake = run::run(py, progress.as_ref(), |watch| {
        loaded.pool().install(|| match &subset {
            None => obscura::texture::bake_texture(mesh, options, &texture_options, watch),
            Some(faces) => obscura::texture::bake_texture_of_faces(
                mesh,
                faces,
                options,
                &texture_options,
                TextureMap::Ao,
                watch,
            ),
        })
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
    d.set_item("rays", options.tracer.rays)?;
    d.set_item("passes", options.knobs().passes)?;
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
