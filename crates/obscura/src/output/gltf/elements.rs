//! Element-level data of the rebuilt glTF file's accessors: normals made unit length, skin
//! weights renormalized as the Khronos validator sums them, `min`/`max` recomputed after a
//! change (glTF 2.0 §3.6.2.5, §3.7.3.3), and how an accessor is used, which decides its buffer
//! view. Shared by the preserving writer (`preserve`), its laid-out primitives (`relaid`) and
//! the check of what they write (`validate`).

use super::component_size;
use crate::mesh::gltf::accessors::{component_count, read_component};
use serde_json::{json, Value};

/// How an accessor is used, which decides its buffer view's target and layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Usage {
    Vertex,
    Index,
    /// Skin and animation data: copied as it is, in a view without a target.
    Other,
    /// A primitive's `NORMAL`: a vertex attribute whose normals are made unit length
    /// (`Rebuild::normal_accessor`).
    Normal,
}

const FLOAT: u64 = 5126;

/// How far from 1 the length of a float `NORMAL` may be, in what the writers make and what
/// `validate` accepts (the Khronos validator's tolerance is wider, 0.00674).
pub(super) const UNIT_TOLERANCE: f64 = 5e-4;

/// Rescales each float `VEC3` of `bytes` whose length is off 1 by more than
/// [`UNIT_TOLERANCE`] to unit length; returns how many were. Zero, non-finite and unit
/// normals are left as they are.
pub(super) fn unit_normals(bytes: &mut [u8]) -> usize {
    let mut fixed = 0;
    for e in bytes.chunks_exact_mut(12) {
        let n: [f64; 3] = std::array::from_fn(|c| f64::from(f32_at(e, c)));
        let len = n.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !(len.is_finite() && len > 0.0) || (len - 1.0).abs() <= UNIT_TOLERANCE {
            continue;
        }
        for (c, x) in n.iter().enumerate() {
            e[4 * c..4 * c + 4].copy_from_slice(&((x / len) as f32).to_le_bytes());
        }
        fixed += 1;
    }
    fixed
}

/// Component `c` of a run of little-endian floats.
pub(super) fn f32_at(bytes: &[u8], c: usize) -> f32 {
    f32::from_le_bytes([
        bytes[4 * c],
        bytes[4 * c + 1],
        bytes[4 * c + 2],
        bytes[4 * c + 3],
    ])
}

/// Whether one vertex's weights (`w[set][component]`) sum to 1 as the Khronos validator
/// (gltf-validator 2.0.0-dev.3.10, ACCESSOR_WEIGHTS_NON_NORMALIZED) decides it: the non-zero
/// weights added in `f32`, component by component and within a component set by set, and the
/// sum within 2e-7 per non-zero weight of 1. `None` when a weight is negative or not finite
/// (an error of the input that renormalizing cannot mend).
pub(super) fn weights_normalized(w: &[[f32; 4]]) -> Option<bool> {
    let (mut sum, mut tolerance) = (0.0f32, 0.0f64);
    for c in 0..4 {
        for set in w {
            let x = set[c];
            if !x.is_finite() || x < 0.0 {
                return None;
            }
            if x != 0.0 {
                sum += x;
                tolerance += 2e-7;
            }
        }
    }
    Some((f64::from(sum) - 1.0).abs() <= tolerance)
}

/// Renormalizes, vertex by vertex, the float `VEC4` weights of `sets` (one buffer per
/// `WEIGHTS_n`, `count` elements each) whose sum is not 1 ([`weights_normalized`]): each
/// weight divided by their sum (in `f64`), and, should rounding to `f32` leave the sum off
/// still, the difference added to the largest weight. Returns how many vertices changed;
/// vertices that sum to 1 already, or that have a negative, non-finite or no non-zero weight,
/// are left as they are.
pub(super) fn normalize_weights(sets: &mut [&mut Vec<u8>], count: usize) -> usize {
    let mut fixed = 0;
    for k in 0..count {
        let w: Vec<[f32; 4]> = sets
            .iter()
            .map(|b| std::array::from_fn(|c| f32_at(&b[16 * k..16 * k + 16], c)))
            .collect();
        if weights_normalized(&w) != Some(false) {
            continue;
        }
        let total: f64 = w.iter().flatten().map(|&x| f64::from(x)).sum();
        if total.is_nan() || total <= 0.0 {
            continue;
        }
        let mut out: Vec<[f32; 4]> = w
            .iter()
            .map(|set| set.map(|x| (f64::from(x) / total) as f32))
            .collect();
        if weights_normalized(&out) == Some(false) {
            let sum: f64 = out.iter().flatten().map(|&x| f64::from(x)).sum();
            let (mut s, mut c) = (0, 0);
            for (i, set) in out.iter().enumerate() {
                for (j, &x) in set.iter().enumerate() {
                    if x > out[s][c] {
                        (s, c) = (i, j);
                    }
                }
            }
            out[s][c] = (f64::from(out[s][c]) + 1.0 - sum) as f32;
        }
        for (b, set) in sets.iter_mut().zip(&out) {
            for (c, x) in set.iter().enumerate() {
                b[16 * k + 4 * c..16 * k + 4 * c + 4].copy_from_slice(&x.to_le_bytes());
            }
        }
        fixed += 1;
    }
    fixed
}

/// Recomputes accessor `a`'s `min` and `max` (where it has them) from its float elements
/// `bytes` of `components` components, after their values were changed.
pub(super) fn refresh_bounds(a: &mut Value, bytes: &[u8], components: usize) {
    let size = 4 * components;
    let mut lo = vec![f32::INFINITY; components];
    let mut hi = vec![f32::NEG_INFINITY; components];
    for e in bytes.chunks_exact(size) {
        for c in 0..components {
            let x = f32_at(e, c);
            lo[c] = lo[c].min(x);
            hi[c] = hi[c].max(x);
        }
    }
    let Some(map) = a.as_object_mut() else {
        return;
    };
    if map.contains_key("min") {
        map.insert("min".into(), json!(lo));
    }
    if map.contains_key("max") {
        map.insert("max".into(), json!(hi));
    }
}

/// Whether accessor `a` is float of `kind`.
pub(super) fn is_float(a: &Value, kind: &str) -> bool {
    a.get("componentType").and_then(Value::as_u64) == Some(FLOAT)
        && a.get("type").and_then(Value::as_str) == Some(kind)
}

/// Recomputes accessor `a`'s `min` and `max` (where it has them) from its elements `bytes`,
/// of any component type (integers as their stored values).
pub(super) fn refresh_any_bounds(a: &mut Value, bytes: &[u8]) {
    if a.get("min").is_none() && a.get("max").is_none() {
        return;
    }
    let ct = a.get("componentType").and_then(Value::as_u64).unwrap_or(0);
    let kind = a.get("type").and_then(Value::as_str).unwrap_or_default();
    let (Some(size), Some(components)) = (component_size(ct), component_count(kind)) else {
        return;
    };
    if ct == FLOAT {
        return refresh_bounds(a, bytes, components);
    }
    let mut lo = vec![f64::INFINITY; components];
    let mut hi = vec![f64::NEG_INFINITY; components];
    for e in bytes.chunks_exact(size * components) {
        for c in 0..components {
            let x = read_component(&e[c * size..], ct as u32, false);
            lo[c] = lo[c].min(x);
            hi[c] = hi[c].max(x);
        }
    }
    let ints = |v: Vec<f64>| json!(v.into_iter().map(|x| x as i64).collect::<Vec<_>>());
    if a.get("min").is_some() {
        a["min"] = ints(lo);
    }
    if a.get("max").is_some() {
        a["max"] = ints(hi);
    }
}
