//! Small 3-vector helpers on `[T; 3]` (f32 or f64), shared by every layer: the elements, the
//! orientation check, the structures, the methods, the texture baker and the renderer.
//!
//! Each is written out component by component in a fixed order (`dot` = x·x' + y·y' + z·z'),
//! so a caller gets the same bits whichever module it is in; no fused multiply-add.

use std::ops::{Add, Mul, Sub};

/// The component types the helpers work on: `f32` and `f64`.
pub trait Scalar: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {}
impl Scalar for f32 {}
impl Scalar for f64 {}

/// A 3-vector of f64.
pub type V3 = [f64; 3];

#[cfg(feature = "render")] // the pictures' geometry only
#[inline(always)]
pub fn add<T: Scalar>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub fn sub<T: Scalar>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
pub fn scale<T: Scalar>(a: [T; 3], s: T) -> [T; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
pub fn dot<T: Scalar>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
pub fn cross<T: Scalar>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean length, `√(a·a)`.
#[inline(always)]
pub fn length(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or `None` when `a` is zero or not finite.
#[inline]
pub fn normalize(a: V3) -> Option<V3> {
    let l = length(a);
    if l > 0.0 && l.is_finite() {
        Some(scale(a, 1.0 / l))
    } else {
        None
    }
}

#[cfg(feature = "render")] // the pictures' geometry only
#[inline]
pub fn is_finite(a: V3) -> bool {
    a.iter().all(|c| c.is_finite())
}

/// Length of the diagonal of the box `lo..hi`, without overflow for huge coordinates.
pub fn diagonal_length(lo: V3, hi: V3) -> f64 {
    let d = sub(hi, lo);
    let m = d[0].abs().max(d[1].abs()).max(d[2].abs());
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * ((d[0] / m).powi(2) + (d[1] / m).powi(2) + (d[2] / m).powi(2)).sqrt()
}

/// Squared distance between two boxes (0 if they overlap; a point is the box `p..p`).
#[inline(always)]
pub fn box_distance2(alo: [f32; 3], ahi: [f32; 3], blo: [f32; 3], bhi: [f32; 3]) -> f32 {
    let mut d2 = 0.0;
    for a in 0..3 {
        let gap = (blo[a] - ahi[a]).max(alo[a] - bhi[a]).max(0.0);
        d2 += gap * gap;
    }
    d2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_have_known_values() {
        let (a, b) = ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
        assert_eq!(add(a, b), [5.0, 7.0, 9.0]);
        assert_eq!(sub(b, a), [3.0, 3.0, 3.0]);
        assert_eq!(scale(a, 2.0), [2.0, 4.0, 6.0]);
        assert_eq!(dot(a, b), 32.0);
        assert_eq!(cross([1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(length([3.0, 4.0, 0.0]), 5.0);
        assert_eq!(normalize([0.0, 0.0, 2.0]), Some([0.0, 0.0, 1.0]));
        assert_eq!(normalize([0.0; 3]), None);
        assert_eq!(
            diagonal_length([0.0; 3], [1e300, 1e300, 0.0]),
            1e300 * 2f64.sqrt()
        );
        assert!(!is_finite([0.0, f64::NAN, 0.0]));
    }
}
