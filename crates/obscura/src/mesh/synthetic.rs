//! Large synthetic meshes generated in code, for scaling benchmarks (cost against n).
//!
//! [`spheres`] is a lattice of 8 × 8 × 8 UV spheres (radius 1, centres 3 apart): a scene of
//! many objects, where the paper's L/12 range reaches a receiver's own sphere and its
//! neighbours'. [`terrain`] is a height field over the unit square with bumps at several scales (so AO varies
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

/// 512 UV spheres with about `vertices` vertices in all (outward winding, closed).
pub fn spheres(vertices: usize) -> Mesh {
    const K: usize = 8;
    let per = (vertices / (K * K * K)).max(8);
    // A UV sphere with r rings and 2r segments has 2r(r − 1) + 2 vertices.
    let rings = (((per as f64) / 2.0).sqrt().round() as usize).max(3);
    let segs = 2 * rings;
    let mut mesh = Mesh {
        polygon_starts: vec![0],
        ..Mesh::default()
    };
    for c in 0..K * K * K {
        let centre = [
            (c % K) as f64 * 3.0,
            (c / K % K) as f64 * 3.0,
            (c / (K * K)) as f64 * 3.0,
        ];
        let base = mesh.positions.len() as u32;
        mesh.positions.push([centre[0], centre[1], centre[2] + 1.0]);
        for i in 1..rings {
            let t = std::f64::consts::PI * i as f64 / rings as f64;
            for j in 0..segs {
                let p = std::f64::consts::TAU * j as f64 / segs as f64;
                mesh.positions.push([
                    centre[0] + t.sin() * p.cos(),
                    centre[1] + t.sin() * p.sin(),
                    centre[2] + t.cos(),
                ]);
            }
        }
        mesh.positions.push([centre[0], centre[1], centre[2] - 1.0]);
        let south = mesh.positions.len() as u32 - 1;
        let ring = |i: usize, j: usize| base + (1 + (i - 1) * segs + j % segs) as u32;
        for j in 0..segs {
            mesh.push_polygon(&[base, ring(1, j), ring(1, j + 1)]);
            mesh.push_polygon(&[south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segs {
                mesh.push_polygon(&[
                    ring(i, j),
                    ring(i + 1, j),
                    ring(i + 1, j + 1),
                    ring(i, j + 1),
                ]);
            }
        }
    }
    mesh.info.format = "synthetic spheres".into();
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
    fn spheres_are_closed_outward_and_about_the_requested_size() {
        let m = spheres(100_000);
        let n = m.positions.len();
        assert!((80_000..=120_000).contains(&n), "{n}");
        m.validate().unwrap();
        let o = crate::mesh::orientation::analyze(&m);
        assert_eq!(o.verdict, crate::mesh::orientation::Verdict::Outward);
        assert_eq!(o.boundary_edge_fraction, 0.0);
    }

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
