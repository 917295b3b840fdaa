//! Vertex normals by obscura's convention (see the README): the normalized sum of the
//! unnormalized face normals `cross(b − a, c − a)` of the triangles `(a, b, c)` that use a
//! vertex, in file winding, so that larger faces weigh more.
//!
//! Used where a smooth normal per vertex is drawn or written: shading (`render`), texel
//! normals (`texture`) and the `NORMAL` attribute of glTF outputs (`output`). The surface
//! elements ([`crate::element`]) compute the same sum in their normalized frame.

use super::triangle_corners;
use crate::math::{cross, normalize, sub};

/// Unit vertex normals of `triangles` over `positions`, one per position: zero for a vertex
/// that no triangle uses, or whose sum is zero or too large to normalize. Triangles with an
/// index out of range are skipped.
pub(crate) fn vertex_normals(positions: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<[f64; 3]> {
    let mut sum = vec![[0.0f64; 3]; positions.len()];
    for t in triangles {
        let Some([a, b, c]) = triangle_corners(positions, t) else {
            continue;
        };
        let n = cross(sub(b, a), sub(c, a));
        for &v in t {
            let s = &mut sum[v as usize];
            for k in 0..3 {
                s[k] += n[k];
            }
        }
    }
    sum.into_iter()
        .map(|n| normalize(n).unwrap_or([0.0; 3]))
        .collect()
}

/// The point at barycentric weights `w` of triangle `t` (corners `t[0..3]` of `positions`)
/// and its shading normal: the same mix of the `normals` of [`vertex_normals`], a corner
/// without one (zero) taking the face normal, and the face normal where the mix is zero. The
/// normal is not normalized (the receivers of [`crate::element::Elements::receivers_at`]
/// are; a zero normal, on a degenerate triangle, sees nothing). Texels
/// ([`crate::texture`]) and surface samples ([`crate::bake::surface`]) are placed with it.
pub(crate) fn surface_point(
    positions: &[[f64; 3]],
    normals: &[[f64; 3]],
    t: [u32; 3],
    w: [f64; 3],
) -> ([f64; 3], [f64; 3]) {
    let p = t.map(|v| positions[v as usize]);
    let point = std::array::from_fn(|a| w[0] * p[0][a] + w[1] * p[1][a] + w[2] * p[2][a]);
    let face = cross(sub(p[1], p[0]), sub(p[2], p[0]));
    let n = t.map(|v| {
        let n = normals[v as usize];
        if n == [0.0; 3] {
            face
        } else {
            n
        }
    });
    let mut normal: [f64; 3] =
        std::array::from_fn(|a| w[0] * n[0][a] + w[1] * n[1][a] + w[2] * n[2][a]);
    if crate::math::length(normal) == 0.0 {
        normal = face;
    }
    (point, normal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_are_the_normalized_sum_of_unnormalized_face_normals() {
        // Two triangles at a right angle sharing the edge 0–1; vertex 4 is used by none.
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 0.0, 1.0],
            [5.0, 5.0, 5.0],
        ];
        let n = vertex_normals(&positions, &[[0, 1, 2], [1, 0, 3]]);
        // cross sums at 0 and 1: (0, 0, 2) + (0, 1, 0).
        let s = 1.0 / 5f64.sqrt();
        assert_eq!(n[0], [0.0, s, 2.0 * s]);
        assert_eq!(n[1], n[0]);
        assert_eq!(n[2], [0.0, 0.0, 1.0]);
        assert_eq!(n[3], [0.0, 1.0, 0.0]);
        assert_eq!(n[4], [0.0; 3]);
    }
}
