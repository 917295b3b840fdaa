//! Midpoint subdivision: every triangle split into four at its edge midpoints (one new vertex
//! per edge, shared by the triangles on both sides). Used to bring a mesh's element count near
//! a paper's (the Utah teapot of Wassenius' tables has 19,200 elements).
//!
//! The result's vertices are the originals, in order, followed by the edge midpoints; its faces
//! are triangles. Positions do not move (no smoothing), so the surface is unchanged.

use super::Mesh;
use std::collections::HashMap;

/// `mesh` subdivided `levels` times.
pub fn subdivide(mesh: &Mesh, levels: u32) -> Mesh {
    let mut m = mesh.clone();
    for _ in 0..levels {
        m = once(&m);
    }
    m
}

fn once(mesh: &Mesh) -> Mesh {
    let mut positions = mesh.positions.clone();
    let mut midpoint: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 2);
    let mut mid = |a: u32, b: u32, positions: &mut Vec<[f64; 3]>| {
        *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (positions[a as usize], positions[b as usize]);
            positions.push([
                0.5 * (p[0] + q[0]),
                0.5 * (p[1] + q[1]),
                0.5 * (p[2] + q[2]),
            ]);
            positions.len() as u32 - 1
        })
    };
    let mut tris = Vec::with_capacity(mesh.triangles.len() * 4);
    for &[a, b, c] in &mesh.triangles {
        let ab = mid(a, b, &mut positions);
        let bc = mid(b, c, &mut positions);
        let ca = mid(c, a, &mut positions);
        tris.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    let mut out = Mesh::from_polygons(positions, tris);
    out.info = mesh.info.clone();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_level_quadruples_triangles_and_shares_midpoints() {
        let m = crate::testing::unit_square_triangles();
        let s = subdivide(&m, 1);
        assert_eq!(s.triangles.len(), 8);
        // 4 corners + 5 edges (the diagonal is shared).
        assert_eq!(s.positions.len(), 9);
        assert_eq!(&s.positions[..4], &m.positions[..]);
        s.validate().unwrap();
        // Area is preserved: elements' total area equals the square's.
        let e = crate::element::Elements::from_mesh(&s);
        let total: f32 = e.area.iter().sum::<f32>() * (e.scale * e.scale) as f32;
        assert!((total - 1.0).abs() < 1e-5);
        assert_eq!(subdivide(&m, 2).triangles.len(), 32);
    }
}
