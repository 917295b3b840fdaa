//! numpy arrays → the library's [`Mesh`]: shapes, dtypes and indices checked once, at the
//! boundary, with messages that name the array, the row and the value.
//!
//! Arrays are read in place (no numpy-side copy for any supported dtype or memory order):
//! a C-contiguous array as one slice, any other layout (Fortran order, strided views) through
//! its strides. The one copy is the conversion into the mesh the library bakes (f64 positions,
//! u32 indices), made with the GIL held so that no Python thread can change the arrays while
//! they are read.

use numpy::{Element, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use obscura::mesh::Mesh;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The shape of an array as Python writes it, e.g. `(10, 3)`.
fn shape_text(a: &Bound<'_, PyUntypedArray>) -> String {
    let s: Vec<String> = a.shape().iter().map(|d| d.to_string()).collect();
    if s.len() == 1 {
        format!("({},)", s[0])
    } else {
        format!("({})", s.join(", "))
    }
}

/// `obj` as a numpy array with `ndim` dimensions and `cols` columns (`None`: at least 3), or a
/// ValueError naming it `name`.
fn checked_array<'a, 'py>(
    obj: &'a Bound<'py, PyAny>,
    name: &str,
    cols: Option<usize>,
    what: &str,
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let a = obj.cast::<PyUntypedArray>().map_err(|_| {
        PyValueError::new_err(format!(
            "{name} must be a numpy array, got {}",
            obj.get_type().name().map_or("?".into(), |n| n.to_string())
        ))
    })?;
    let ok = a.ndim() == 2
        && match cols {
            Some(c) => a.shape()[1] == c,
            None => a.shape()[1] >= 3,
        };
    if !ok {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {what}, got {}",
            shape_text(a)
        )));
    }
    Ok(a)
}

/// Reads the rows of a 2-D array of `T` (any layout) into `out`, converted by `f`.
fn rows<T: Element + Copy, R>(
    a: &Bound<'_, PyArray2<T>>,
    mut f: impl FnMut(usize, &[T]) -> PyResult<R>,
) -> PyResult<Vec<R>> {
    let ro = a.readonly();
    let cols = a.shape()[1];
    let mut out = Vec::with_capacity(a.shape()[0]);
    // `as_slice` also accepts Fortran order, whose slice is column-major: C order only.
    let c_order = a.is_c_contiguous().then(|| ro.as_slice().ok()).flatten();
    if let Some(flat) = c_order {
        for (i, row) in flat.chunks_exact(cols.max(1)).enumerate() {
            out.push(f(i, row)?);
        }
    } else {
        let view = ro.as_array();
        let mut row = Vec::with_capacity(cols);
        for (i, r) in view.rows().into_iter().enumerate() {
            row.clear();
            row.extend(r.iter().copied());
            out.push(f(i, &row)?);
        }
    }
    Ok(out)
}

/// The rows of a float array (float32 or float64) of `cols` columns, as f64, every value
/// finite.
fn float_rows<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; N]>> {
    let what = format!("(n, {N})");
    let a = checked_array(obj, name, Some(N), &what)?;
    let row = |i: usize, r: &[f64]| -> PyResult<[f64; N]> {
        if r.iter().all(|c| c.is_finite()) {
            Ok(std::array::from_fn(|k| r[k]))
        } else {
            Err(PyValueError::new_err(format!(
                "{name}[{i}] is not finite: {r:?}"
            )))
        }
    };
    if let Ok(a32) = a.cast::<PyArray2<f32>>() {
        rows(a32, |i, r| {
            let r: [f64; N] = std::array::from_fn(|k| r[k] as f64);
            row(i, &r)
        })
    } else if let Ok(a64) = a.cast::<PyArray2<f64>>() {
        rows(a64, |i, r| row(i, r))
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must be float32 or float64, got {}",
            a.dtype()
        )))
    }
}

/// Vertex positions: an `(n, 3)` float32 or float64 array, every coordinate finite.
pub fn positions(obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    float_rows::<3>(obj, "vertices")
}

/// Texture coordinates: a `(k, 2)` float32 or float64 array, every value finite.
pub fn uvs(obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    float_rows::<2>(obj, "uvs")
}

/// Integer rows of `T`, back to back, each index checked to be in `0..limit`.
fn index_rows_of<T: Element + Copy + Into<i128>>(
    a: &Bound<'_, PyArray2<T>>,
    name: &str,
    limit: usize,
    of: &str,
) -> PyResult<Vec<u32>> {
    let mut flat = Vec::with_capacity(a.len());
    rows(a, |i, r| {
        for &v in r {
            let v: i128 = v.into();
            if v < 0 || v >= limit as i128 {
                return Err(PyValueError::new_err(format!(
                    "{name}[{i}] has index {v}, out of range for {limit} {of}"
                )));
            }
            flat.push(v as u32);
        }
        Ok(())
    })?;
    Ok(flat)
}

/// Polygons: an `(m, k)` integer array (any integer dtype, k ≥ 3; `(m, 3)` for triangles),
/// every index in `0..limit`; returned back to back with k. `cols` forces k.
pub fn indices(
    obj: &Bound<'_, PyAny>,
    name: &str,
    limit: usize,
    of: &str,
    cols: Option<usize>,
) -> PyResult<(Vec<u32>, usize)> {
    let what = match cols {
        Some(c) => format!("(m, {c})"),
        None => "(m, 3) (or (m, k) with k ≥ 3 for polygons)".to_string(),
    };
    let a = checked_array(obj, name, cols, &what)?;
    let k = a.shape()[1];
    macro_rules! try_types {
        ($($t:ty),*) => {
            $(if let Ok(a) = a.cast::<PyArray2<$t>>() {
                return Ok((index_rows_of(a, name, limit, of)?, k));
            })*
        };
    }
    try_types!(u32, i64, i32, u64, u16, i16, u8, i8);
    Err(PyValueError::new_err(format!(
        "{name} must be an integer array, got {}",
        a.dtype()
    )))
}

/// A mesh from `(n, 3)` vertices and `(m, k)` faces (fan-triangulated like a file's
/// polygons; triangles with a repeated index are dropped and counted, as by the loaders).
pub fn mesh(vertices: &Bound<'_, PyAny>, faces: &Bound<'_, PyAny>) -> PyResult<Mesh> {
    let positions = positions(vertices)?;
    let (flat, k) = indices(faces, "faces", positions.len(), "vertices", None)?;
    let mut mesh = Mesh::from_polygons(positions, flat.chunks_exact(k));
    mesh.info.format = "arrays".to_string();
    Ok(mesh)
}

/// Adds per-corner texture coordinates to `mesh` (built by [`mesh`]): `face_uvs[f][c]`
/// indexes `uvs` for corner c of face f, so `face_uvs` has the shape of the faces. `uvs`
/// follow OBJ's, Blender's and trimesh's convention (v upwards); they are stored in the
/// library's (v downwards, row 0 of the image at the top) as the OBJ loader stores `vt`.
pub fn add_uvs(
    mesh: &mut Mesh,
    uvs: &Bound<'_, PyAny>,
    face_uvs: &Bound<'_, PyAny>,
) -> PyResult<()> {
    let uvs = self::uvs(uvs)?;
    let faces = mesh.face_count();
    let k = if faces == 0 { 3 } else { mesh.face(0).len() };
    let (corners, _) = indices(face_uvs, "face_uvs", uvs.len(), "uvs", Some(k))?;
    if corners.len() != mesh.polygons.len() {
        return Err(PyValueError::new_err(format!(
            "face_uvs has {} rows for {faces} faces",
            corners.len() / k
        )));
    }
    mesh.corner_uvs = Some(
        corners
            .iter()
            .map(|&t| {
                let [u, v] = uvs[t as usize];
                [u as f32, (1.0 - v) as f32]
            })
            .collect(),
    );
    Ok(())
}

/// A 1-D array of per-vertex values (float32 or float64) as f32.
pub fn values(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f32>> {
    let bad = || PyValueError::new_err(format!("{name} must be a 1-D float32 or float64 array"));
    let a = obj.cast::<PyUntypedArray>().map_err(|_| bad())?;
    if a.ndim() != 1 {
        return Err(bad());
    }
    if let Ok(a) = a.cast::<numpy::PyArray1<f32>>() {
        Ok(a.readonly().as_array().to_vec())
    } else if let Ok(a) = a.cast::<numpy::PyArray1<f64>>() {
        Ok(a.readonly().as_array().iter().map(|&v| v as f32).collect())
    } else {
        Err(bad())
    }
}
