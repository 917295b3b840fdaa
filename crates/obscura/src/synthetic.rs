//! Large synthetic meshes generated in code, for scaling benchmarks (cost against n).
//!
//! [`terrain`] is a height field over the unit square with bumps at several scales (so AO varies
//! at every scale, like a scanned surface), triangulated as a regular grid: about `vertices`
//! vertices and twice as many triangles, built in O(n) without randomness (deterministic).

use crate::mesh::Mesh;

/// A bumpy terrain with about `vertices` vertices (at least 4) on a √n × √n grid.
pub fn terrain(vertices: usize) -> Mesh {
    let k = ((vertices.max(4) as f64).sqrt().round() as usize).max(2);
    let mut positions = Vec::with_capacity(k * k);
    for i in 0..k {
        for j in 0..k {
            let (u, v) = (j as f64 / (k - 1) as f64, i as f64 / (k - 1) as f64);
            positions.push([u, height(u, v), v]);
        }
    }
    let id = |i: usize, j: usize| (i * k + j) as u32;
    let mut mesh = Mesh {
        positions,
        polygon_starts: vec![0],
        ..Mesh::default()
    };
    mesh.polygons.reserve(6 * (k - 1) * (k - 1));
    mesh.triangles.reserve(2 * (k - 1) * (k - 1));
    for i in 0..k - 1 {
        for j in 0..k - 1 {
            // Wound so that normals point up (+y).
            mesh.push_polygon(&[id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            mesh.push_polygon(&[id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    mesh.info.format = "synthetic terrain".into();
    mesh
}

/// Sum of sinusoidal bumps at three scales (amplitudes 0.08, 0.02, 0.004).
fn height(u: f64, v: f64) -> f64 {
    use std::f64::consts::TAU;
    0.08 * (TAU * 2.0 * u).sin() * (TAU * 1.5 * v).cos()
        + 0.02 * (TAU * 9.0 * u + 1.0).sin() * (TAU * 7.0 * v).sin()
        + 0.004 * (TAU * 31.0 * (u + v)).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terrain_has_the_requested_size_and_upward_normals() {
        let m = terrain(10_000);
        assert_eq!(m.positions.len(), 10_000);
        assert_eq!(m.triangles.len(), 2 * 99 * 99);
        m.validate().unwrap();
        let e = crate::element::Elements::from_mesh(&m);
        assert_eq!(e.len(), 10_000);
        assert!(e.ny.iter().all(|&n| n > 0.2));
    }
}
