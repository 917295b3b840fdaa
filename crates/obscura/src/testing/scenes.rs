//! Small scenes with known shapes, built in code: planes and squares, spheres, disks, random
//! scenes and soups, the NaN pattern of per-vertex outputs, and the helpers that tests of
//! several modules share (a seeded generator, a fixed thread count, NaN-safe bit equality).

use crate::mesh::Mesh;
use std::f64::consts::PI;

/// The corners of the unit square `[0, 1]²` in z = 0, counter-clockwise seen from +z.
pub const UNIT_SQUARE: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
];

/// The unit square as one quad, facing +z.
pub fn unit_square() -> Mesh {
    Mesh::from_polygons(UNIT_SQUARE.to_vec(), [[0u32, 1, 2, 3]])
}

/// The unit square as two triangles sharing the diagonal 0–2, facing +z.
pub fn unit_square_triangles() -> Mesh {
    Mesh::from_polygons(UNIT_SQUARE.to_vec(), [[0u32, 1, 2], [0, 2, 3]])
}

/// [`unit_square`] with texture coordinates equal to its (x, y), v flipped (so y up is v
/// down): the square fills the texture exactly.
pub fn unit_square_with_uvs() -> Mesh {
    let mut m = unit_square();
    m.corner_uvs = Some(vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
    m
}

/// An `n × n` grid of quads at height `z` over `[-1, 1]²`, facing +z; vertices row by row
/// (x fastest).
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

/// `mesh` with every coordinate multiplied by `factor`.
pub fn scaled(mesh: &Mesh, factor: f64) -> Mesh {
    let mut m = mesh.clone();
    m.positions
        .iter_mut()
        .for_each(|p| *p = p.map(|c| c * factor));
    m
}

/// `a` followed by `b`'s vertices and faces (as triangles).
pub fn merge(a: &Mesh, b: &Mesh) -> Mesh {
    let mut m = a.clone();
    let base = m.positions.len() as u32;
    m.positions.extend_from_slice(&b.positions);
    for t in &b.triangles {
        m.push_polygon(&t.map(|i| i + base));
    }
    m
}

/// A UV sphere of radius `r` around the origin: `rings` bands of `segments` triangles pairs
/// between the poles; `inward` reverses the winding so that the normals point to the centre.
pub fn uv_sphere(r: f64, rings: usize, segments: usize, inward: bool) -> Mesh {
    let mut positions = vec![[0.0, 0.0, r]];
    for i in 1..rings {
        let theta = PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = 2.0 * PI * j as f64 / segments as f64;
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

/// A disk of radius `r` at height `h` over the origin, facing +z: a fan of `segments`
/// triangles around the centre, subdivided into `rings` rings (1: the plain fan; more, so that
/// hierarchies over it have depth).
pub fn disk(r: f64, h: f64, segments: u32, rings: u32) -> Mesh {
    let mut positions = vec![[0.0, 0.0, h]];
    for q in 1..=rings {
        let rq = r * q as f64 / rings as f64;
        for k in 0..segments {
            let a = 2.0 * PI * k as f64 / segments as f64;
            positions.push([rq * a.cos(), rq * a.sin(), h]);
        }
    }
    let at = |q: u32, k: u32| 1 + (q - 1) * segments + k % segments;
    let mut tris: Vec<[u32; 3]> = Vec::new();
    for k in 0..segments {
        tris.push([0, at(1, k), at(1, k + 1)]);
        for q in 1..rings {
            tris.push([at(q, k), at(q + 1, k), at(q + 1, k + 1)]);
            tris.push([at(q, k), at(q + 1, k + 1), at(q, k + 1)]);
        }
    }
    Mesh::from_polygons(positions, tris)
}

/// A seeded 64-bit linear congruential generator (Knuth's MMIX constants), for reproducible
/// random scenes: the same seed gives the same scene on every machine.
#[derive(Clone, Debug)]
pub struct Lcg(pub u64);

impl Lcg {
    /// The next value, uniform in [0, 1) (the top 53 bits of the next state).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A 16 × 16 ground grid ([`plane`]) with 60 random small triangles floating over part of it
/// (fixed seed).
pub fn random_scene() -> Mesh {
    let mut mesh = plane(16, 0.0);
    let mut rng = Lcg(12345);
    let mut rnd = || rng.next_f64();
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

/// A random soup of `triangles` small triangles in the unit cube, about half of them with a
/// second triangle sharing vertices with the previous one, so that normals are sums over
/// several triangles (deterministic from `seed`).
pub fn random_soup(triangles: usize, seed: u64) -> Mesh {
    let mut rng = Lcg(seed);
    // The seed is mixed by one step before the first value.
    rng.next_f64();
    let mut rnd = || rng.next_f64();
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
        if t > 0 && rnd() < 0.5 {
            tris.push([b, b - 1, b + 1]);
        }
    }
    Mesh::from_polygons(positions, tris)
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
