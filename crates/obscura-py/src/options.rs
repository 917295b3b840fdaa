//! Keyword arguments → the library's job plan (`obscura::job::Plan`), as `obscura bake`'s
//! flags become one: the names parsed here, every rule and limit the job's.

use crate::errors;
use obscura::bake::Range;
use obscura::job::{self, BakeRequest, Choices, Input, Orientation, Plan};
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

/// A count the job checks against its limits (`obscura::job::LIMITS`); one that does not even
/// fit is refused here with the job's message.
fn count(name: &str, v: Option<i64>) -> PyResult<Option<u32>> {
    match v {
        None => Ok(None),
        Some(n) => u32::try_from(n)
            .map(Some)
            .map_err(|_| errors::job(job::out_of_range(name, n))),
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
        return Ok(Choices::default().range);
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
    /// The job's plan of baking `input` with these options (a value the job refuses is a
    /// ValueError with its message).
    pub fn plan(&self, input: Input, report: bool) -> PyResult<Plan> {
        let choices = Choices {
            method: parsed(self.method.as_deref())?,
            preset: parsed(self.preset.as_deref())?,
            range: range(self.range.as_ref())?,
            rays: count("rays", self.rays)?,
            passes: count("passes", self.passes)?,
            ..Choices::default()
        };
        let policy = match self.orientation.as_deref() {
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
        let mut request = BakeRequest::new(input);
        request.choices = choices;
        request.orientation = Orientation {
            flip_normals: self.flip_normals,
            policy,
        };
        request.threads = count("threads", self.threads)?.map(|n| n as usize);
        request.measure_memory = report;
        Plan::try_from(request).map_err(errors::job)
    }
}
