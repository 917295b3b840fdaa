//! The point-based mode: visibility-correct ambient occlusion from a hierarchy of the mesh's
//! triangles, drawn per receiver into a tiny hemisphere buffer (Christensen, "Point-Based
//! Approximate Color Bleeding", Pixar Technical Memo 08-01, 2008; the micro-buffer of
//! Christensen's point-based occlusion in RenderMan).
//!
//! The disk sums of the paper and of Bunnell add every emitter's form factor, so surfaces
//! hidden behind nearer ones count too and deep folds over-shadow. Here each receiver instead
//! owns a buffer of 256 equal-weight cosine-distributed directions (`buffer`) and marks the
//! ones some surface within the range covers; accessibility = uncovered / 256. What it draws
//! comes from a walk of the hierarchy (`traverse`): nodes that look small are drawn as one
//! disk of their projected area (`tree`), near geometry as its exact triangles, and nodes
//! hidden behind covered directions, below the tangent plane or beyond the range are skipped.
//!
//! - `tree`: the binary BVH over triangles with an aggregate (area, centroid, area vector,
//!   second moment of normals) per node, collapsed 4-wide for the walk;
//! - `buffer`: the micro-buffer (the ray mode's 256 directions in 16 chunks of 16 lanes) and
//!   its exact triangle and disk coverage tests;
//! - `traverse`: one receiver's walk.
//!
//! [`bake_point_based`] bakes the vertices; [`bake_point_based_at`] any receiver points (texels).
//!
//! Conventions as in [`crate::rays`]: the definition of the reference (`data/reference`),
//! rays from `p + 1e-4·L·n`, triangles two-sided, NaN for vertices without an element, every
//! receiver independent (its directions from a hash of seed and input vertex), so results are
//! bit-identical for any number of threads. With `splat = 0` the result is the ray mode's at
//! 256 rays (same seed) up to rounding at triangle edges.
//!
//! ```
//! use obscura::{mesh::Mesh, pointbased::{bake_point_based, PointOptions}};
//! // A unit square: nothing occludes anything, every vertex is fully open.
//! let mesh = Mesh::from_polygons(
//!     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     [[0u32, 1, 2, 3]],
//! );
//! let (values, _) = bake_point_based(&mesh, &PointOptions::default(), &|_, _| {});
//! assert!(values.iter().all(|&a| a == 1.0));
//! ```

pub(crate) mod buffer;
pub(crate) mod traverse;
pub(crate) mod tree;

pub use traverse::WalkCounts;

use crate::element::{Baked, Job};
// The per-vertex entry point (the benchmarks', the evaluation's and the tests').
use crate::sampling::vertex_shift;
#[cfg(any(test, feature = "internals"))]
use crate::{element::Elements, mesh::Mesh, progress::Progress};
use buffer::{MicroBuffer, Pattern, SAMPLES};
use std::time::Instant;
use traverse::{Walk, OFFSET};
use tree::Tree;

/// What decides a point-based bake's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointOptions {
    /// Hits count only within this distance, in mesh units; `None` = no cutoff. A range that
    /// is not a positive number counts no hit (every value is 1).
    pub range: Option<f64>,
    /// A node whose box diagonal is below `splat` × its distance from the receiver is drawn as
    /// one disk; 0 draws every triangle exactly (the ray mode at 256 rays).
    pub splat: f32,
    /// Seed of the per-vertex direction shifts (the ray mode's default: same directions).
    pub seed: u64,
}

/// Default of `PointOptions::splat`.
pub const DEFAULT_SPLAT: f32 = 0.1;

impl Default for PointOptions {
    fn default() -> Self {
        PointOptions {
            range: None,
            splat: DEFAULT_SPLAT,
            seed: crate::sampling::DEFAULT_SEED,
        }
    }
}

/// Counts and timings of a point-based bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PointStats {
    #[serde(flatten)]
    pub counts: WalkCounts,
    /// Nodes of the hierarchy.
    pub tree_nodes: usize,
    /// Directions per receiver.
    pub samples: usize,
    pub build_seconds: f64,
    pub solve_seconds: f64,
}

/// Receivers per parallel task (the progress callback fires once per task).
const CHUNK: usize = 64;

/// Per-vertex accessibility of `mesh` by point-based occlusion (input order and count; NaN
/// where a vertex has no element) and stats. Runs on the current rayon pool; `progress(done,
/// total)` counts vertices with an element. Deterministic for any number of threads.
#[cfg(any(test, feature = "internals"))]
pub fn bake_point_based(
    mesh: &Mesh,
    opts: &PointOptions,
    progress: Progress<'_>,
) -> (Vec<f32>, PointStats) {
    Elements::per_vertex(mesh, progress, |job| bake_point_based_at(job, opts, false)).into_pair()
}

/// The accessibility of arbitrary receivers (e.g. texel surface points from
/// [`Elements::receivers_at`]) in the normalized frame of `job.frame` (the mesh's elements),
/// in receiver order; a receiver with a zero normal sees nothing (1). Receiver `k`'s
/// directions come from a hash of (seed, `receivers.vertex[k]`).
///
/// With `bent`, also each receiver's bent normal: the unit mean of the micro-buffer's
/// directions weighted by how uncovered each is
/// (`MicroBuffer::open_direction_sum`), the
/// receiver's normal where every direction is covered. The accessibility is bit-identical to
/// a bake without.
pub fn bake_point_based_at(job: Job<'_>, opts: &PointOptions, bent: bool) -> Baked<PointStats> {
    if bent {
        solve_with::<true, true>(job, opts)
    } else {
        solve_with::<false, true>(job, opts)
    }
}

/// [`bake_point_based_at`], with coverage culling chosen (`CULL`; tests turn it off to check
/// that it changes nothing); with `BENT` also the bent normals (else an empty vector).
fn solve_with<const BENT: bool, const CULL: bool>(
    job: Job<'_>,
    opts: &PointOptions,
) -> Baked<PointStats> {
    let Job {
        mesh,
        frame,
        receivers,
        ..
    } = job;
    let mut stats = PointStats {
        samples: SAMPLES,
        ..PointStats::default()
    };
    let t = Instant::now();
    let tree = Tree::build(&frame.normalized_triangles(mesh));
    stats.build_seconds = t.elapsed().as_secs_f64();
    stats.tree_nodes = tree.nodes.len();
    let tmax = frame.normalized_range(opts.range);
    let splat = if opts.splat.is_finite() {
        opts.splat.max(0.0)
    } else {
        0.0
    };
    let walk = Walk {
        tree: &tree,
        tmax,
        splat,
        cull_covered: CULL,
    };
    let pattern = Pattern::new();

    let t = Instant::now();
    let (values, bent, counts) = crate::element::per_receiver::<WalkCounts, BENT>(
        job,
        CHUNK,
        |counts, k, e| {
            let mut buf = MicroBuffer::new(
                &pattern,
                e.normal,
                vertex_shift(opts.seed, receivers.vertex[k]),
            );
            if tmax > 0.0 {
                let origin: [f32; 3] =
                    std::array::from_fn(|a| e.position[a] + OFFSET * e.normal[a]);
                walk.run(origin, e.normal, &mut buf, counts);
            }
            let value =
                ((SAMPLES as f64 - buf.occlusion() as f64) / SAMPLES as f64).clamp(0.0, 1.0) as f32;
            let bent = if BENT {
                crate::rays::unit_or(buf.open_direction_sum(), e.normal)
            } else {
                [0.0; 3]
            };
            (value, bent)
        },
        |mut a, b| {
            a.add(&b);
            a
        },
    );
    stats.solve_seconds = t.elapsed().as_secs_f64();
    stats.counts = counts;
    Baked {
        values,
        bent,
        stats,
    }
}

#[cfg(test)]
mod tests;
