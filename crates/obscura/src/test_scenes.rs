//! Small scenes with known shapes that the unit tests of several modules share (compiled for
//! tests only).

use crate::mesh::Mesh;

/// An `n × n` grid of quads at height `z` over `[-1, 1]²`, facing +z.
pub fn plane(n: u32, z: f64) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let s = 2.0 / n as f64;
            positions.push([i as f64 * s - 1.0, j as f64 * s - 1.0, z]);
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let quads: Vec<[u32; 4]> = (0..n)
        .flat_map(|j| (0..n).map(move |i| [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]))
        .collect();
    Mesh::from_polygons(positions, quads)
}

/// Adds a receiver: a tiny triangle in z = 0 with its first vertex at the origin, facing +z;
/// returns that vertex.
pub fn receiver(mesh: &mut Mesh) -> u32 {
    let base = mesh.positions.len() as u32;
    mesh.positions
        .extend([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0]]);
    mesh.push_polygon(&[base, base + 1, base + 2]);
    base
}

/// A 16 × 16 ground grid with 60 random small triangles floating over part of it (fixed
/// seed).
pub fn random_scene() -> Mesh {
    let mut mesh = plane(16, 0.0);
    let mut s = 12345u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..60 {
        let c = [rnd() * 1.2 - 1.0, rnd() * 1.2 - 1.0, 0.05 + 0.3 * rnd()];
        let base = mesh.positions.len() as u32;
        for _ in 0..3 {
            let p = [0, 1, 2].map(|a| c[a] + (rnd() - 0.5) * 0.3);
            mesh.positions.push(p);
        }
        mesh.push_polygon(&[base, base + 1, base + 2]);
    }
    mesh
}

/// Seven vertices: 0 sits on two opposite copies of a triangle (zero normal sum, no element),
/// 3 is used by no triangle, 4–6 form an open triangle. Per-vertex outputs must be NaN at 0
/// and 3 and keep this order.
pub fn nan_pattern() -> Mesh {
    Mesh::from_polygons(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [5.0, 5.0, 5.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [3.0, 0.0, 0.0],
        ],
        [[0u32, 1, 2], [0, 2, 1], [4, 6, 5]],
    )
}

/// `f` run on a fresh rayon pool of `threads` workers.
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

/// The bits of each value (NaN-safe equality).
pub fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
