//! Keyword arguments → [`BakeOptions`], as `obscura bake`'s flags become them: the preset's
//! choices (the library's default preset when none is named), overridden by an explicit
//! method, rays and passes.

use obscura::bake::{BakeOptions, Method, Preset, Range};
use obscura::mesh::orientation::Policy;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyString;

/// The options every bake function takes, extracted from a dict built by the Python layer
/// (`obscura._options`), which always passes every key.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct Knobs<'py> {
    preset: Option<String>,
    method: Option<String>,
    range: Option<Bound<'py, PyAny>>,
    rays: Option<i64>,
    passes: Option<i64>,
    threads: Option<i64>,
    flip_normals: bool,
    orientation: Option<String>,
}

/// What a bake runs with: the options, the preset they came from, the thread count (`None`:
/// all cores) and the orientation handling.
pub struct Plan {
    pub options: BakeOptions,
    pub preset: Preset,
    pub threads: Option<usize>,
    pub flip_normals: bool,
    pub orientation: Policy,
}

/// A positive integer option in `1..=max`.
fn count(name: &str, v: Option<i64>, max: i64) -> PyResult<Option<u32>> {
    match v {
        None => Ok(None),
        Some(n) if (1..=max).contains(&n) => Ok(Some(n as u32)),
        Some(n) => Err(PyValueError::new_err(format!(
            "{name} must be between 1 and {max}, got {n}"
        ))),
    }
}

/// A named option (`method`, `preset`) parsed as the CLI parses it; the parser's message is the
/// ValueError's.
fn parsed<T: std::str::FromStr<Err = String>>(v: Option<&str>) -> PyResult<Option<T>> {
    v.map(str::parse).transpose().map_err(PyValueError::new_err)
}

/// `range`: `None` (the library's default, L/12), a string as `--range` takes it (`"inf"`,
/// `"L/12"`, `"0.1L"`, `"2.5"`) or a number (a distance in mesh units; `math.inf` for none).
fn range(v: Option<&Bound<'_, PyAny>>) -> PyResult<Range> {
    let Some(v) = v else {
        return Ok(BakeOptions::default().range);
    };
    if v.is_instance_of::<PyString>() {
        return v
            .extract::<String>()?
            .parse()
            .map_err(PyValueError::new_err);
    }
    match v.extract::<f64>() {
        Ok(d) if d == f64::INFINITY => Ok(Range::Infinite),
        Ok(d) if d.is_finite() && d > 0.0 => Ok(Range::Absolute(d)),
        Ok(d) => Err(PyValueError::new_err(format!(
            "range must be a positive distance, got {d}"
        ))),
        Err(_) => Err(PyValueError::new_err(
            "range must be a string such as \"L/12\" or \"inf\", or a distance",
        )),
    }
}

impl Knobs<'_> {
    /// The options, validated against what the methods need (a bad value is a ValueError).
    pub fn plan(&self) -> PyResult<Plan> {
        let method: Option<Method> = parsed(self.method.as_deref())?;
        let named: Option<Preset> = parsed(self.preset.as_deref())?;
        // As the CLI: the library's resolution of the preset and method choices.
        let preset = named.unwrap_or(Preset::implied_by(method));
        let range = range(self.range.as_ref())?;
        let mut options = BakeOptions::for_choice(named, method, range);
        // The CLI's limits (`--rays 1..=65536`, `--passes 1..=16`, `--threads 1..=1024`).
        options.rays = count("rays", self.rays, 65536)?.unwrap_or(options.rays);
        options.passes = count("passes", self.passes, 16)?.unwrap_or(options.passes);
        let threads = count("threads", self.threads, 1024)?.map(|n| n as usize);
        options
            .validate()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let orientation = match self.orientation.as_deref() {
            None => Policy::default(),
            Some("warn") => Policy::Warn,
            Some("auto") => Policy::Auto,
            Some("keep") => Policy::Keep,
            Some(o) => {
                return Err(PyValueError::new_err(format!(
                    "unknown orientation {o:?} (expected warn, auto or keep)"
                )))
            }
        };
        Ok(Plan {
            options,
            preset,
            threads,
            flip_normals: self.flip_normals,
            orientation,
        })
    }
}
