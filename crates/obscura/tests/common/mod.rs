//! Helpers shared by the integration tests: the shared data folder and small known scenes.
#![allow(dead_code)]

use obscura::mesh::{self, LoadOptions, Mesh};
use std::path::PathBuf;

/// `../shared/data` beside the repository. Tests that need it fail loudly when it is missing:
/// a silently skipped accuracy test would hide a regression.
pub fn shared_data() -> PathBuf {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    assert!(
        p.join("meshes").is_dir() && p.join("reference").is_dir(),
        "shared test data not found at {} (expected ../shared/data beside the repository)",
        p.display()
    );
    p
}

/// Loads a shared mesh by name, e.g. `"teapot"`.
pub fn shared_mesh(name: &str) -> Mesh {
    let path = shared_data().join("meshes").join(format!("{name}.obj"));
    mesh::load(&path, &LoadOptions::default())
        .unwrap_or_else(|e| panic!("cannot load shared mesh {name}: {e}"))
}

/// Reads a reference AO file, e.g. `("teapot", "r12")`.
pub fn reference(name: &str, range: &str) -> Vec<f32> {
    let path = shared_data()
        .join("reference")
        .join(format!("{name}.{range}.f32"));
    obscura::output::read_raw(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// A UV sphere of radius `r` with `rings` × `segments` quads; `inward` reverses the winding so
/// normals point to the centre.
pub fn uv_sphere(r: f64, rings: usize, segments: usize, inward: bool) -> Mesh {
    let mut positions = vec![[0.0, 0.0, r]];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / segments as f64;
            positions.push([
                r * theta.sin() * phi.cos(),
                r * theta.sin() * phi.sin(),
                r * theta.cos(),
            ]);
        }
    }
    positions.push([0.0, 0.0, -r]);
    let south = positions.len() as u32 - 1;
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let mut tris: Vec<[u32; 3]> = Vec::new();
    for j in 0..segments {
        tris.push([0, ring(1, j), ring(1, j + 1)]);
        tris.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            tris.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            tris.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    if inward {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    Mesh::from_polygons(positions, tris)
}

/// A flat n×n grid in z = 0 facing +z.
pub fn grid(n: usize, size: f64) -> Mesh {
    let mut positions = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            positions.push([size * j as f64 / n as f64, size * i as f64 / n as f64, 0.0]);
        }
    }
    let id = |i: usize, j: usize| (i * (n + 1) + j) as u32;
    let mut quads = Vec::new();
    for i in 0..n {
        for j in 0..n {
            quads.push([id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)]);
        }
    }
    Mesh::from_polygons(positions, quads)
}

/// A random soup of small triangles in the unit cube (deterministic from `seed`).
pub fn random_soup(triangles: usize, seed: u64) -> Mesh {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64) / ((1u64 << 53) as f64)
    };
    let mut positions = Vec::new();
    let mut tris = Vec::new();
    for t in 0..triangles {
        let c = [rnd(), rnd(), rnd()];
        for _ in 0..3 {
            positions.push([
                c[0] + 0.1 * (rnd() - 0.5),
                c[1] + 0.1 * (rnd() - 0.5),
                c[2] + 0.1 * (rnd() - 0.5),
            ]);
        }
        let b = 3 * t as u32;
        tris.push([b, b + 1, b + 2]);
        // Share some vertices between neighbours so normals are sums over several triangles.
        if t > 0 && rnd() < 0.5 {
            tris.push([b, b - 1, b + 1]);
        }
    }
    Mesh::from_polygons(positions, tris)
}
