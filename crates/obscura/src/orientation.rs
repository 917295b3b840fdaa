//! Orientation: does a mesh's winding make its normals point out of the model?
//!
//! AO is computed on the side the normals point to, so a mesh wound inside-out bakes as if seen
//! from inside (nearly black). The evidence used is the signed volume Σ (a · (b × c)) / 6 over
//! the triangles, which is positive for an outward-wound closed surface and does not depend on
//! the origin for a closed one. It is trusted only when the surface is (nearly) closed and
//! consistently wound: at most 5% boundary edges, at most 1% edges used twice in the same
//! direction, and a vector area (Σ of the triangles' area vectors: zero for a closed surface,
//! the projected area for a sheet) at most 5% of the total area — a large open sheet has few
//! boundary edges but a large vector area. Otherwise the verdict is [`Verdict::Unclear`] and nothing is changed automatically.

use crate::mesh::Mesh;
use std::collections::HashMap;

/// What the evidence says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Outward,
    Inward,
    Unclear,
}

/// The evidence behind a verdict.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Orientation {
    pub verdict: Verdict,
    /// Signed volume divided by the bounding-box volume scale L³ (dimensionless).
    pub relative_volume: f64,
    /// Fraction of edges used by one triangle only.
    pub boundary_edge_fraction: f64,
    /// Fraction of edges used twice in the same direction (inconsistent winding).
    pub inconsistent_edge_fraction: f64,
    /// |Σ area vectors| / Σ areas: 0 for a closed surface, near 1 for a flat sheet.
    pub openness: f64,
}

/// Inspects the winding of `mesh` (see the module docs for the rule).
pub fn analyze(mesh: &Mesh) -> Orientation {
    let (lo, hi) = mesh.bounds();
    let l = crate::element::diagonal_length(lo, hi);
    let c = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ];
    let inv = if l > 0.0 && l.is_finite() {
        1.0 / l
    } else {
        1.0
    };
    let p = |i: u32| {
        let q = mesh.positions[i as usize];
        [
            (q[0] - c[0]) * inv,
            (q[1] - c[1]) * inv,
            (q[2] - c[2]) * inv,
        ]
    };
    let mut volume = 0.0f64;
    // Σ cross products: zero for a closed surface; about the projected area for a sheet.
    let mut vector_area = [0.0f64; 3];
    let mut total_area = 0.0f64;
    // Undirected edge → (uses a→b with a<b, uses b→a).
    let mut edges: HashMap<(u32, u32), (u32, u32)> =
        HashMap::with_capacity(mesh.triangles.len() * 2);
    for t in &mesh.triangles {
        let (a, b, cc) = (p(t[0]), p(t[1]), p(t[2]));
        let cr = crate::element::cross(b, cc);
        volume += (a[0] * cr[0] + a[1] * cr[1] + a[2] * cr[2]) / 6.0;
        let n = crate::element::cross(crate::element::sub(b, a), crate::element::sub(cc, a));
        for k in 0..3 {
            vector_area[k] += n[k];
        }
        total_area += crate::element::norm(n);
        for (u, v) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let e = edges.entry((u.min(v), u.max(v))).or_insert((0, 0));
            if u < v {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
        }
    }
    let total = edges.len().max(1) as f64;
    let boundary = edges.values().filter(|(f, b)| f + b == 1).count() as f64 / total;
    let inconsistent = edges.values().filter(|(f, b)| *f >= 2 || *b >= 2).count() as f64 / total;
    // An open surface's volume depends on the origin (by the vector area); a sliver of volume
    // is no evidence either way.
    let openness = crate::element::norm(vector_area) / total_area.max(f64::MIN_POSITIVE);
    let verdict =
        if boundary > 0.05 || inconsistent > 0.01 || openness > 0.05 || volume.abs() < 1e-6 {
            Verdict::Unclear
        } else if volume > 0.0 {
            Verdict::Outward
        } else {
            Verdict::Inward
        };
    Orientation {
        verdict,
        relative_volume: volume,
        boundary_edge_fraction: boundary,
        inconsistent_edge_fraction: inconsistent,
        openness,
    }
}

/// Reverses the winding of every face and triangle (so every normal flips).
pub fn flip(mesh: &mut Mesh) {
    for t in &mut mesh.triangles {
        t.swap(1, 2);
    }
    for k in 0..mesh.face_count() {
        let (a, b) = (
            mesh.polygon_starts[k] as usize,
            mesh.polygon_starts[k + 1] as usize,
        );
        // Keep the first corner first (the fan's apex) and reverse the rest.
        mesh.polygons[a + 1..b].reverse();
        if let Some(uvs) = mesh.corner_uvs.as_mut().and_then(|u| u.get_mut(a + 1..b)) {
            uvs.reverse(); // the UVs stay with their corners
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(inward: bool) -> Mesh {
        let p = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let mut quads = vec![
            [0u32, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        if inward {
            for q in &mut quads {
                q.reverse();
            }
        }
        Mesh::from_polygons(p, quads)
    }

    #[test]
    fn a_closed_cube_is_outward_and_its_reverse_inward() {
        let out = analyze(&cube(false));
        assert_eq!(out.verdict, Verdict::Outward);
        assert_eq!(out.boundary_edge_fraction, 0.0);
        assert!((out.relative_volume - 1.0 / 3f64.powf(1.5)).abs() < 1e-9);
        assert_eq!(analyze(&cube(true)).verdict, Verdict::Inward);
    }

    #[test]
    fn flipping_reverses_the_verdict_and_keeps_faces() {
        let mut m = cube(true);
        let faces = m.face_count();
        flip(&mut m);
        assert_eq!(analyze(&m).verdict, Verdict::Outward);
        assert_eq!(m.face_count(), faces);
        m.validate().unwrap();
    }

    #[test]
    fn a_large_open_terrain_is_unclear_despite_few_boundary_edges() {
        let o = analyze(&crate::synthetic::terrain(40_000));
        assert!(o.boundary_edge_fraction < 0.05);
        assert!(o.openness > 0.5, "{}", o.openness);
        assert_eq!(o.verdict, Verdict::Unclear);
    }

    #[test]
    fn flipping_keeps_each_texture_coordinate_with_its_corner() {
        let mut m = cube(false);
        // UV of a corner = a code of its vertex, so the pairing is easy to check.
        m.corner_uvs = Some(m.polygons.iter().map(|&v| [v as f32, 0.5]).collect());
        flip(&mut m);
        m.validate().unwrap();
        for (&v, uv) in m.polygons.iter().zip(m.corner_uvs.as_ref().unwrap()) {
            assert_eq!(uv[0], v as f32);
        }
    }

    #[test]
    fn an_open_sheet_is_unclear() {
        let m = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            [[0u32, 1, 2, 3]],
        );
        assert_eq!(analyze(&m).verdict, Verdict::Unclear);
    }
}
