//! The halo of a tile: what a tile task must load for its receivers' values to be those of a
//! bake of the whole mesh, and the sub-mesh ([`TileMesh`]) that holds it.
//!
//! Only the ray tracer at a finite range is given a reduced halo. Its value at a receiver is
//! whether each ray hits some triangle within the range, a test made triangle by triangle on
//! the same f32 corners in the same frame, so the triangles beyond the range of every
//! receiver of the tile cannot change it, whatever shape the BVH over the others has (checked
//! bit for bit on the shared meshes by `tests/tiles.rs`). The halo is every triangle whose
//! bounding box meets the tile's box grown by the range plus [`MARGIN`]·L (the rays start
//! 1e-4·L off the surface; the rest covers rounding), and every triangle of a receiver.
//!
//! Every other method loads the whole mesh in every tile, because its value at a receiver
//! depends on more than the emitters in range:
//! - the disk sums (octree, brute force, hierarchy) add their emitters in the order and in the
//!   groups of a structure built over *all* elements (the octree's Morton order and node
//!   boxes, brute force's input-order blocks), and float addition is not associative; with
//!   several passes a receiver also needs its emitters' earlier passes, which need theirs.
//!   A tile task builds the whole structure and computes only the receiver groups that hold
//!   one of its vertices (`solver::solve_subset`), so the last pass's work is divided.
//! - point-based draws far parts of its triangle hierarchy as disks; which nodes exist depends
//!   on every triangle.
//! - at an unlimited range everything is in range.

use crate::bake::{BakeOptions, Method};
use crate::element::Frame;
use crate::mesh::Mesh;

/// The halo's extra reach beyond the range, as a fraction of the scene length L.
pub const MARGIN: f64 = 1e-3;

/// What a tile task of a method loads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scope {
    /// The whole mesh.
    Whole,
    /// The triangles within this distance (mesh units) of the tile's box.
    Halo(f64),
}

/// The scope of tile tasks with these options on a scene of length `scene_length`.
pub fn scope(options: &BakeOptions, scene_length: f64) -> Scope {
    match (options.kind(), options.range.distance(scene_length)) {
        (Method::Rays, Some(r)) if r.is_finite() && r > 0.0 => {
            Scope::Halo(r + MARGIN * scene_length)
        }
        _ => Scope::Whole,
    }
}

/// A tile with its halo, as its own small mesh in the whole mesh's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TileMesh {
    /// The whole mesh's frame (its bounds give the scene length L).
    pub frame: Frame,
    /// Vertices of the whole mesh.
    pub vertex_count: usize,
    /// The loaded vertices (ascending input index) and triangles (in the whole mesh's order),
    /// indexed locally.
    pub mesh: Mesh,
    /// Input index of each local vertex.
    pub global: Vec<u32>,
    /// Whether each local vertex is one of the tile's receivers.
    pub receiver: Vec<bool>,
}

impl TileMesh {
    /// A tile mesh of `vertex_count` vertices in the whole mesh: its local `(positions,
    /// triangles)`, with the input index and the receiver flag of each local vertex.
    pub fn new(
        frame: Frame,
        vertex_count: usize,
        (positions, triangles): (Vec<[f64; 3]>, Vec<[u32; 3]>),
        global: Vec<u32>,
        receiver: Vec<bool>,
    ) -> TileMesh {
        TileMesh {
            frame,
            vertex_count,
            mesh: Mesh {
                positions,
                triangles,
                ..Mesh::default()
            },
            global,
            receiver,
        }
    }
}

/// The vertices of tile `k` (`tile` from [`super::plan::assign`]) and the triangles within
/// `reach` of their box (`None`: every triangle), in the whole mesh's frame.
pub fn extract(mesh: &Mesh, tile: &[u32], k: usize, reach: Option<f64>) -> TileMesh {
    let (lo, hi) = mesh.bounds();
    let frame = Frame::of_bounds(lo, hi, !mesh.positions.is_empty());
    let n = mesh.positions.len();
    let mine = |v: u32| tile[v as usize] as usize == k;
    let grown = super::plan::tile_bounds(&mesh.positions, tile, k).map(|(lo, hi)| {
        let r = reach.unwrap_or(f64::INFINITY);
        (lo.map(|x| x - r), hi.map(|x| x + r))
    });
    let near = |t: &[u32; 3]| match (reach, grown) {
        (None, _) => true,
        (_, None) => false,
        (Some(_), Some((glo, ghi))) => (0..3).all(|a| {
            let c = t.map(|v| mesh.positions[v as usize][a]);
            let (tlo, thi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
            thi >= glo[a] && tlo <= ghi[a]
        }),
    };
    let triangles: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .filter(|t| t.iter().any(|&v| mine(v)) || near(t))
        .copied()
        .collect();
    let mut used = vec![false; n];
    for t in &triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut local = vec![u32::MAX; n];
    let mut global = Vec::new();
    for v in 0..n as u32 {
        if mine(v) || used[v as usize] {
            local[v as usize] = global.len() as u32;
            global.push(v);
        }
    }
    let triangles = triangles
        .into_iter()
        .map(|t| t.map(|v| local[v as usize]))
        .collect();
    let positions = global.iter().map(|&v| mesh.positions[v as usize]).collect();
    let receiver = global.iter().map(|&v| mine(v)).collect();
    TileMesh::new(frame, n, (positions, triangles), global, receiver)
}
