//! The ray-traced mode: per-vertex accessibility by Monte Carlo (quasi-Monte Carlo) ray casting,
//! the ground-truth definition of the reference (`data/reference/README.md`).
//!
//! Value of a vertex with position `p` and normal `n` = the fraction of its rays that hit no
//! triangle (either side) within the range, the rays starting at `p + 1e-4·L·n` with
//! cosine-weighted directions about `n` (`crate::sampling`). Vertices with no element (unused, or a
//! summed normal of exactly zero) are NaN, as everywhere in obscura.
//!
//! - `trace`: one vertex: the fully-open test, then its rays through the `crate::bvh`.
//! - [`bake_rays_at`] with `bent`: the same rays and each receiver's bent normal (the mean of
//!   its unoccluded directions); given receivers with inverted normals, the thickness (see
//!   [`crate::bake::bake_with_bent_normals`], [`crate::bake::bake_thickness`]).
//!
//! Everything runs in the normalized frame of [`Elements`] (positions `(p − c)/L`), so the offset
//! and the range are scale-free. Each receiver is computed independently, with its own sample
//! shift from a hash of the seed and its position and normal (`sampling::receiver_key`):
//! results are bit-identical for any number of threads and any tiling, and a receiver's value
//! does not depend on its index, so a reordered mesh bakes to the same values at the same points.
//!
//! With [`RayOptions::tolerance`], each receiver traces rounds of
//! [`TOLERANCE_ROUND_RAYS`] rays until its error estimate allows the tolerance (see
//! `trace::Tracer::receive` and `docs/tolerance.md`).
//!
//! ```
//! use obscura::{mesh::Mesh, rays::{bake_rays, RayOptions}};
//! // A unit square: nothing occludes anything, every vertex is fully open.
//! let mesh = Mesh::from_polygons(
//!     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     [[0u32, 1, 2, 3]],
//! );
//! let (values, stats) = bake_rays(&mesh, &RayOptions::default(), &|_, _| {});
//! assert!(values.iter().all(|&a| a == 1.0));
//! assert_eq!(stats.rays_traced, 4 * 64);
//! ```

pub(crate) mod trace;

pub use crate::bvh::packet::PacketCounts;
#[cfg(any(test, feature = "internals"))]
pub use crate::sampling::Sampler;

use crate::bvh::near::{Ball, Near};
use crate::bvh::{BuildOptions, Bvh};
use crate::element::{Baked, Elements, Job};
use crate::sampling::OFFSET;
// The per-vertex entry point (the benchmarks', the evaluation's and the tests').
#[cfg(any(test, feature = "internals"))]
use crate::{mesh::Mesh, progress::Progress};
use std::time::Instant;
pub(crate) use trace::unit_or;
use trace::Tracer;

/// What decides a ray bake's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayOptions {
    /// Rays per vertex (default 64; 0 is taken as 1). Any count works; powers of two stratify
    /// best.
    pub rays: u32,
    /// Hits count only within this distance, in mesh units; `None` = no cutoff. A range that is
    /// not a positive number counts no hit (every value is 1).
    pub range: Option<f64>,
    /// Seed of the per-receiver sample shifts.
    pub seed: u64,
    /// The point set the directions come from.
    pub sampler: crate::sampling::Sampler,
    /// Error-bounded baking: `Some(E)` traces each receiver in rounds of
    /// [`TOLERANCE_ROUND_RAYS`] rays (the sampler's set shifted anew per round, see
    /// `trace::Tracer::receive`; `rays` is then not used) until the plain Monte Carlo
    /// standard error of its estimate, from the binomial variance of its hits so far, is at
    /// most E, or 4096 rays are traced. A receiver whose first round is all open or all
    /// occluded stops there. `None`: `rays` rays each.
    pub tolerance: Option<f64>,
}

/// Rays per round of a bake with [`RayOptions::tolerance`].
pub const TOLERANCE_ROUND_RAYS: u32 = 32;

impl Default for RayOptions {
    fn default() -> Self {
        RayOptions {
            rays: 64,
            range: None,
            seed: crate::sampling::DEFAULT_SEED,
            sampler: crate::sampling::Sampler::Hammersley,
            tolerance: None,
        }
    }
}

/// Counts and timings of a ray bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RayStats {
    /// Rays cast (a vertex proved open casts only its probe rays).
    pub rays_traced: u64,
    /// Vertices the fully-open test proved open (value exactly 1, the rest of their rays not
    /// cast); 0 when the test did not run (see [`bake_rays`]).
    pub vertices_skipped_open: u64,
    /// Receivers traced (those with a normal) and the most rays one of them traced: with
    /// `rays_traced`, the rays per receiver.
    pub receivers_traced: u64,
    pub max_rays_per_receiver: u32,
    /// Nodes of the 4-wide BVH.
    pub bvh_nodes: usize,
    /// What the packets of rays did: nodes visited, ray–box and ray–triangle tests (of the
    /// rays still active; divide by `rays_traced` for per-ray figures). Independent of the CPU.
    #[serde(flatten)]
    pub packets: PacketCounts,
    pub build_seconds: f64,
    pub trace_seconds: f64,
}

impl RayStats {
    /// The stats of two bakes of receivers of one mesh (chunks, levels): counts and times
    /// summed, the larger maximum, the BVH's size.
    pub fn merged(a: Option<RayStats>, b: Option<RayStats>) -> Option<RayStats> {
        let (Some(a), Some(b)) = (a, b) else {
            return a.or(b);
        };
        let mut packets = a.packets;
        packets += b.packets;
        Some(RayStats {
            rays_traced: a.rays_traced + b.rays_traced,
            vertices_skipped_open: a.vertices_skipped_open + b.vertices_skipped_open,
            receivers_traced: a.receivers_traced + b.receivers_traced,
            max_rays_per_receiver: a.max_rays_per_receiver.max(b.max_rays_per_receiver),
            bvh_nodes: a.bvh_nodes.max(b.bvh_nodes),
            packets,
            build_seconds: a.build_seconds + b.build_seconds,
            trace_seconds: a.trace_seconds + b.trace_seconds,
        })
    }
}

/// Vertices per parallel task (the progress callback fires once per task).
const CHUNK: usize = 32;

/// Per-vertex accessibility of `mesh` by ray casting (input order and count; NaN where a vertex
/// has no element) and stats. Runs on the current rayon pool; `progress(done, total)` counts
/// vertices with an element and is called from worker threads. Deterministic: the same mesh and
/// options give the same bits on any number of threads.
///
/// The fully-open test (`trace`) runs with a finite range and at least 512 rays per vertex,
/// where it was measured to save time; it never changes a value.
#[cfg(any(test, feature = "internals"))]
pub fn bake_rays(mesh: &Mesh, opts: &RayOptions, progress: Progress<'_>) -> (Vec<f32>, RayStats) {
    bake_rays_with(mesh, opts, OpenTest::Auto, progress)
}

/// When to try the fully-open test ([`trace`]). It never changes results (tests check), only
/// time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(not(test), allow(dead_code))] // `bake_rays` only uses `Auto`
pub(crate) enum OpenTest {
    Off,
    /// With a finite range and at least [`OPEN_TEST_MIN_RAYS`] rays: where it was measured to
    /// pay (see the constant).
    Auto,
    Always,
}

/// Fewest rays per vertex for which [`OpenTest::Auto`] tries the open test.
///
/// Since rays go in packets ([`crate::bvh::packet`]) the rays of an open vertex are so cheap
/// that the proof costs more than it saves below 512 rays, and with no range at every count
/// (measured: docs/measured-choices.md).
pub(crate) const OPEN_TEST_MIN_RAYS: u32 = 512;

/// [`bake_rays`], with the fully-open test chosen.
#[cfg(any(test, feature = "internals"))]
pub(crate) fn bake_rays_with(
    mesh: &Mesh,
    opts: &RayOptions,
    open_test: OpenTest,
    progress: Progress<'_>,
) -> (Vec<f32>, RayStats) {
    Elements::per_vertex(mesh, progress, |job| trace::<false>(job, opts, open_test, None)).into_pair()
}

/// The accessibility of arbitrary receivers (e.g. texel surface points from
/// [`Elements::receivers_at`]) in the normalized frame of `job.frame` (the mesh's elements), in
/// receiver order; a receiver with a zero normal sees nothing (1). A receiver's rays come
/// from a hash of the seed and its position and normal (not its index). The fully-open test
/// runs as in [`bake_rays`] (never with a tolerance).
///
/// With `bent`, also each receiver's bent normal (`trace::Tracer::bent_vertex`: the unit
/// cosine-weighted mean of its unoccluded ray directions, the receiver's normal where every
/// ray is occluded; a zero bent normal for a zero normal), from the same rays: the
/// accessibility is bit-identical to a bake without. Deterministic for any thread count.
pub fn bake_rays_at(job: Job<'_>, opts: &RayOptions, bent: bool) -> Baked<RayStats> {
    bake_rays_at_with(job, opts, bent, None)
}

/// [`bake_rays_at`] with the BVH of `job`'s mesh in `bvh` once built (built there on first
/// use): for a caller that bakes receivers of one mesh in several calls (a coarse-to-fine
/// texture bake's levels). The values are [`bake_rays_at`]'s; the build time is reported by
/// the call that builds it.
pub(crate) fn bake_rays_at_with(
    job: Job<'_>,
    opts: &RayOptions,
    bent: bool,
    bvh: Option<&std::sync::OnceLock<Bvh>>,
) -> Baked<RayStats> {
    if bent {
        trace::<true>(job, opts, OpenTest::Auto, bvh)
    } else {
        trace::<false>(job, opts, OpenTest::Auto, bvh)
    }
}

/// How receivers share the descent from the root ([`crate::bvh::near`]): runs of `group`
/// consecutive receivers (within a chunk) share one near set, that of the ball about their ray
/// origins with its radius raised by `reach` mean edge lengths. It changes no value, only the
/// work (tests compare bit for bit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Shared {
    pub group: usize,
    pub reach: f32,
}

/// The shared descent of the ray bakes: off (`None`: every packet from the root). Measured on
/// the shared meshes, every grouping tried did more work than packets from the root: a ray
/// tests every near triangle, whose number grows with the ball's area, while the box tests it
/// spares grow only with the number of tree levels inside the ball (docs/shared-descent.md).
/// Kept, and tested bit for bit, so that the measurement can be rerun
/// (`measure_shared_descent`).
pub(crate) const SHARED: Option<Shared> = None;

/// What one chunk of receivers traced, and its direction buffer.
#[derive(Default)]
struct TraceChunk {
    rays: u64,
    receivers: u64,
    max_rays: u32,
    skipped: u64,
    packets: PacketCounts,
    dirs: Vec<[f32; 3]>,
    /// The current group's end (receiver index) and near set, with [`Shared`].
    group: Option<(usize, Near)>,
}

impl TraceChunk {
    fn merge(mut a: TraceChunk, b: TraceChunk) -> TraceChunk {
        a.rays += b.rays;
        a.receivers += b.receivers;
        a.max_rays = a.max_rays.max(b.max_rays);
        a.skipped += b.skipped;
        a.packets += b.packets;
        a
    }
}

/// The receivers' rays; with `BENT`, their bent normals too (else an empty vector).
fn trace<const BENT: bool>(
    job: Job<'_>,
    opts: &RayOptions,
    open_test: OpenTest,
    cache: Option<&std::sync::OnceLock<Bvh>>,
) -> Baked<RayStats> {
    trace_shared::<BENT>(job, opts, open_test, cache, SHARED)
}

/// [`trace`] with the shared descent chosen.
fn trace_shared<const BENT: bool>(
    job: Job<'_>,
    opts: &RayOptions,
    open_test: OpenTest,
    cache: Option<&std::sync::OnceLock<Bvh>>,
    shared: Option<Shared>,
) -> Baked<RayStats> {
    let Job { mesh, frame, .. } = job;
    // With a tolerance the first round stops an open receiver: no proof is tried.
    let tolerance = opts.tolerance;
    let open_test = match open_test {
        _ if tolerance.is_some() => false,
        OpenTest::Off => false,
        OpenTest::Always => true,
        OpenTest::Auto => opts.range.is_some() && opts.rays >= OPEN_TEST_MIN_RAYS,
    };
    let mut stats = RayStats::default();

    let t = Instant::now();
    let build = || Bvh::build(&frame.normalized_triangles(mesh), &BuildOptions::default());
    let built;
    let bvh = match cache {
        Some(cache) => cache.get_or_init(build),
        None => {
            built = build();
            &built
        }
    };
    stats.build_seconds = t.elapsed().as_secs_f64();
    stats.bvh_nodes = bvh.nodes.len();

    let tmax = frame.normalized_range(opts.range);
    let per_round = if tolerance.is_some() {
        TOLERANCE_ROUND_RAYS
    } else {
        opts.rays
    };
    let set = crate::sampling::HammersleySet::of(opts.sampler, per_round);
    let tracer = Tracer {
        bvh,
        set: &set,
        seed: opts.seed,
        tmax,
        open_test,
        tolerance,
    };

    let t = Instant::now();
    let chunk_len = shared.map_or(CHUNK, |sh| CHUNK.max(sh.group));
    let edge = if shared.is_some() { mean_edge(bvh) } else { 0.0 };
    let receivers = job.receivers;
    let (values, bent, chunk) = crate::element::per_receiver::<TraceChunk, BENT>(
        job,
        chunk_len,
        |s, k, e| {
            let TraceChunk {
                group,
                dirs,
                packets,
                ..
            } = s;
            if let Some(sh) = shared {
                if group.as_ref().is_none_or(|g| k >= g.0) {
                    let end = (k + sh.group.max(1))
                        .min((k / chunk_len + 1) * chunk_len)
                        .min(receivers.len());
                    let near = bvh.near(group_ball(receivers, k..end, sh.reach * edge));
                    packets.groups += 1;
                    packets.group_nodes += near.nodes_visited;
                    packets.group_triangles += near.len() as u64;
                    *group = Some((end, near));
                }
            }
            let near = group.as_ref().map(|g| &g.1);
            let (r, b) = if BENT {
                tracer.bent_vertex(e.position, e.normal, near, dirs, packets)
            } else {
                let r = tracer.vertex(e.position, e.normal, near, dirs, packets);
                (r, [0.0; 3])
            };
            s.rays += r.rays_traced as u64;
            s.receivers += 1;
            s.max_rays = s.max_rays.max(r.rays_traced);
            s.skipped += r.proved_open as u64;
            (r.accessibility, b)
        },
        TraceChunk::merge,
    );
    let (rays_traced, skipped, packets) = (chunk.rays, chunk.skipped, chunk.packets);
    stats.trace_seconds = t.elapsed().as_secs_f64();
    stats.rays_traced = rays_traced;
    stats.receivers_traced = chunk.receivers;
    stats.max_rays_per_receiver = chunk.max_rays;
    stats.vertices_skipped_open = skipped;
    stats.packets = packets;
    Baked {
        values,
        bent,
        stats,
    }
}

/// The mean edge length of the tree's triangles (normalized frame).
fn mean_edge(bvh: &Bvh) -> f32 {
    let (mut sum, mut n) = (0.0f64, 0u64);
    for (b, block) in bvh.blocks.iter().enumerate() {
        for k in 0..crate::bvh::BLOCK {
            if bvh.order.get(crate::bvh::BLOCK * b + k) == Some(&crate::bvh::EMPTY) {
                continue;
            }
            let t = block.lane(k);
            let len = |e: [f32; 3]| (e.map(|c| c as f64 * c as f64).iter().sum::<f64>()).sqrt();
            let e3 = [0, 1, 2].map(|a| t.e2[a] - t.e1[a]);
            sum += len(t.e1) + len(t.e2) + len(e3);
            n += 3;
        }
    }
    if n == 0 {
        0.0
    } else {
        (sum / n as f64) as f32
    }
}

/// The ball about the ray origins of `receivers` in `range` (those with a normal), its radius
/// raised by `reach`: the box's centre, and the farthest origin's distance from it.
fn group_ball(receivers: &Elements, range: std::ops::Range<usize>, reach: f32) -> Ball {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let origins: Vec<[f64; 3]> = range
        .map(|k| receivers.get(k))
        .filter(|e| e.normal != [0.0; 3])
        .map(|e| std::array::from_fn(|a| (e.position[a] + OFFSET * e.normal[a]) as f64))
        .collect();
    for o in &origins {
        for a in 0..3 {
            lo[a] = lo[a].min(o[a]);
            hi[a] = hi[a].max(o[a]);
        }
    }
    let center: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
    let r2 = origins
        .iter()
        .map(|o| (0..3).map(|a| (o[a] - center[a]).powi(2)).sum::<f64>())
        .fold(0.0f64, f64::max);
    let radius = r2.sqrt() + reach as f64;
    if origins.is_empty() {
        return Ball {
            center: [0.0; 3],
            r2: 0.0,
        };
    }
    Ball {
        center,
        r2: radius * radius,
    }
}

/// [`bake_rays`] with each vertex's rays shifted by point-based's hash of (seed, vertex
/// index) ([`crate::sampling::vertex_shift`]) instead of its position: what point-based at
/// splat 0 is compared with. One thread, no open test.
#[cfg(test)]
pub(crate) fn bake_rays_seeded_by_index(mesh: &Mesh, opts: &RayOptions) -> Vec<f32> {
    let elements = Elements::from_mesh(mesh);
    let bvh = Bvh::build(
        &elements.normalized_triangles(mesh),
        &BuildOptions::default(),
    );
    let set = crate::sampling::HammersleySet::of(opts.sampler, opts.rays);
    let tracer = Tracer {
        bvh: &bvh,
        set: &set,
        seed: opts.seed,
        tmax: elements.normalized_range(opts.range),
        open_test: false,
        tolerance: None,
    };
    let (mut dirs, mut counts) = (Vec::new(), PacketCounts::default());
    let values: Vec<f32> = (0..elements.len())
        .map(|k| {
            let e = elements.get(k);
            let shift = crate::sampling::vertex_shift(opts.seed, elements.vertex[k]);
            let lanes = crate::bvh::packet::Portable;
            let w =
                tracer.walk::<_, false>(
                lanes, shift, e.position, e.normal, None, &mut dirs, &mut counts,
            );
            w.result.accessibility
        })
        .collect();
    elements.scatter(&values)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{bits, disk, nan_pattern, on_threads, plane, random_scene, receiver};
    use std::collections::HashMap;

    /// A bake with the open test always tried (it never changes results; the tests that lock
    /// this in are below), so that every scene exercises it.
    fn bake(mesh: &Mesh, rays: u32, range: Option<f64>) -> (Vec<f32>, RayStats) {
        let opts = RayOptions {
            rays,
            range,
            ..RayOptions::default()
        };
        bake_rays_with(mesh, &opts, OpenTest::Always, &|_, _| {})
    }

    /// An icosphere of radius 1 (`levels` subdivisions); `inward` reverses the winding so that
    /// the vertex normals point to the centre.
    fn icosphere(levels: u32, inward: bool) -> Mesh {
        let t = (1.0 + 5f64.sqrt()) / 2.0;
        let mut pos: Vec<[f64; 3]> = vec![
            [-1.0, t, 0.0],
            [1.0, t, 0.0],
            [-1.0, -t, 0.0],
            [1.0, -t, 0.0],
            [0.0, -1.0, t],
            [0.0, 1.0, t],
            [0.0, -1.0, -t],
            [0.0, 1.0, -t],
            [t, 0.0, -1.0],
            [t, 0.0, 1.0],
            [-t, 0.0, -1.0],
            [-t, 0.0, 1.0],
        ];
        let mut faces: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for _ in 0..levels {
            let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
            let mut next = Vec::new();
            for f in &faces {
                let mut m = [0u32; 3];
                for k in 0..3 {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    m[k] = *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                        let (p, q) = (pos[a as usize], pos[b as usize]);
                        pos.push([0, 1, 2].map(|i| 0.5 * (p[i] + q[i])));
                        pos.len() as u32 - 1
                    });
                }
                next.extend([
                    [f[0], m[0], m[2]],
                    [f[1], m[1], m[0]],
                    [f[2], m[2], m[1]],
                    m,
                ]);
            }
            faces = next;
        }
        for p in &mut pos {
            let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            *p = p.map(|c| c / l);
        }
        if inward {
            for f in &mut faces {
                f.swap(1, 2);
            }
        }
        Mesh::from_polygons(pos, faces)
    }

    #[test]
    fn open_plane_is_exactly_one() {
        let mesh = plane(8, 0.0);
        for range in [None, Some(0.3)] {
            let (v, stats) = bake(&mesh, 64, range);
            assert!(v.iter().all(|&a| a == 1.0), "{range:?}: {v:?}");
            assert_eq!(stats.vertices_skipped_open, 81);
            assert_eq!(stats.rays_traced, 81 * 4); // the probe rays only
        }
        // Without the open test every ray is traced, and still none hits.
        let opts = RayOptions::default();
        let (v, stats) = bake_rays_with(&mesh, &opts, OpenTest::Off, &|_, _| {});
        assert!(v.iter().all(|&a| a == 1.0));
        assert_eq!(stats.rays_traced, 81 * 64);
    }

    #[test]
    fn open_test_runs_by_default_only_with_a_range_and_many_rays() {
        let mesh = plane(4, 0.0);
        let run = |rays, range| {
            let opts = RayOptions {
                rays,
                range,
                ..RayOptions::default()
            };
            bake_rays(&mesh, &opts, &|_, _| {}).1.vertices_skipped_open
        };
        assert_eq!(run(OPEN_TEST_MIN_RAYS, Some(0.5)), 25);
        assert_eq!(run(OPEN_TEST_MIN_RAYS - 1, Some(0.5)), 0);
        assert_eq!(run(OPEN_TEST_MIN_RAYS, None), 0);
    }

    #[test]
    fn inside_of_a_closed_sphere_is_zero() {
        let mesh = icosphere(2, true);
        for range in [None, Some(2.5)] {
            let (v, stats) = bake(&mesh, 64, range);
            assert_eq!(v.len(), 162);
            assert!(v.iter().all(|&a| a == 0.0), "{range:?}: {v:?}");
            assert_eq!(stats.vertices_skipped_open, 0);
        }
    }

    #[test]
    fn outside_of_a_sphere_is_open_and_proved_open() {
        // Convex: every vertex has the whole mesh below its tangent plane.
        let (v, stats) = bake(&icosphere(2, false), 64, None);
        assert!(v.iter().all(|&a| a == 1.0));
        assert_eq!(stats.vertices_skipped_open, 162);
    }

    #[test]
    fn facing_disk_blocks_its_analytic_fraction() {
        // On-axis disk of radius R at height h blocks R²/(h² + R²) of the cosine hemisphere.
        for (r, h) in [(1.0, 1.0), (0.5, 1.5), (2.0, 0.7)] {
            let mut mesh = disk(r, h, 512, 1);
            let v0 = receiver(&mut mesh);
            let (v, _) = bake(&mesh, 4096, None);
            // The ray origin is 1e-4·L above the receiver.
            let he = h - 1e-4 * mesh.scene_length();
            // The 512-gon's area is (1 − 2.5e-5) of the circle's: far below the tolerance.
            let want = 1.0 - r * r / (he * he + r * r);
            let got = v[v0 as usize] as f64;
            assert!((got - want).abs() < 4e-3, "R {r}, h {h}: {got} vs {want}");
        }
    }

    #[test]
    fn range_cutoff_counts_only_hits_within_range() {
        // A wide square at height 1 over a receiver; the origin sits 1e-4·L higher.
        let mut mesh = Mesh::from_polygons(
            vec![
                [-10.0, -10.0, 1.0],
                [10.0, -10.0, 1.0],
                [10.0, 10.0, 1.0],
                [-10.0, 10.0, 1.0],
            ],
            [[0u32, 1, 2, 3]],
        );
        let v0 = receiver(&mut mesh) as usize;
        let he = 1.0 - 1e-4 * mesh.scene_length();
        // Just beyond: nothing counts (proved open without a ray).
        let (v, stats) = bake(&mesh, 1024, Some(0.99 * he));
        assert_eq!(v[v0], 1.0);
        assert!(stats.vertices_skipped_open >= 3);
        // Just inside, and well inside: the rays with cos θ ≥ h/R hit, a cosine-weighted
        // fraction 1 − (h/R)².
        for r in [1.01 * he, 2.0 * he] {
            let (v, _) = bake(&mesh, 4096, Some(r));
            let want = (he / r).powi(2);
            let got = v[v0] as f64;
            assert!(
                got < 1.0 && (got - want).abs() < 3e-3,
                "R {r}: {got} vs {want}"
            );
        }
        // No cutoff: only rays leaving past the square's edge escape, between those past its
        // circumscribed disk (radius √200) and its inscribed one (radius 10).
        let (v, _) = bake(&mesh, 4096, None);
        let (lo, hi) = (he * he / (he * he + 200.0), he * he / (he * he + 100.0));
        let got = v[v0] as f64;
        assert!(
            lo - 2e-3 <= got && got <= hi + 2e-3,
            "{got} not in [{lo}, {hi}]"
        );
    }

    #[test]
    fn open_test_never_changes_results() {
        let mesh = random_scene();
        for range in [None, Some(0.2), Some(0.05)] {
            let opts = RayOptions {
                rays: 32,
                range,
                seed: 9,
                ..RayOptions::default()
            };
            let (with, stats) = bake_rays_with(&mesh, &opts, OpenTest::Always, &|_, _| {});
            let (without, _) = bake_rays_with(&mesh, &opts, OpenTest::Off, &|_, _| {});
            assert_eq!(bits(&with), bits(&without), "{range:?}");
            // Not vacuous: some vertices are skipped and some are occluded.
            if range.is_some() {
                assert!(stats.vertices_skipped_open > 20, "{range:?}: {stats:?}");
            }
            assert!(with.iter().any(|&a| a < 1.0));
        }
    }

    #[test]
    fn bent_normals_of_the_simd_lanes_equal_the_portable_ones_bit_for_bit() {
        use crate::bvh::packet::{self, PacketCounts};
        let mesh = random_scene();
        let elements = Elements::from_mesh(&mesh);
        let bvh = Bvh::build(
            &elements.normalized_triangles(&mesh),
            &BuildOptions::default(),
        );
        for (rays, tmax, sampler, open_test, tolerance) in [
            (64, f32::INFINITY, Sampler::Hammersley, false, None),
            (37, 0.2, Sampler::Spiral, true, None),
            (512, 0.1, Sampler::Hammersley, true, None),
            (32, 0.2, Sampler::Spiral, false, Some(0.02)),
        ] {
            let set = crate::sampling::HammersleySet::of(sampler, rays);
            let tracer = Tracer {
                bvh: &bvh,
                set: &set,
                seed: 3,
                tmax,
                open_test,
                tolerance,
            };
            let (mut occluded, mut open, mut compared) = (0, 0, 0);
            for k in 0..elements.len() {
                let e = elements.get(k);
                let v = elements.vertex[k];
                let mut dirs = Vec::new();
                let mut c = PacketCounts::default();
                let (p, n) = (e.position, e.normal);
                let want = trace::bent(
                    tracer.receive::<_, true>(packet::Portable, p, n, None, &mut dirs, &mut c),
                    n,
                );
                // The AO is the AO-only walk's.
                let ao = tracer.receive::<_, false>(packet::Portable, p, n, None, &mut dirs, &mut c);
                assert_eq!(want.0, ao.0);
                occluded += (want.0.accessibility < 1.0) as u32;
                open += want.0.proved_open as u32;
                let same = |got: (trace::VertexResult, [f32; 3])| {
                    assert_eq!(got.0, want.0, "vertex {v}");
                    assert_eq!(
                        got.1.map(f32::to_bits),
                        want.1.map(f32::to_bits),
                        "vertex {v}"
                    );
                };
                #[cfg(target_arch = "x86_64")]
                {
                    if let Some(l) = crate::cpu::Avx2::detect() {
                        same(trace::bent(
                            tracer.receive::<_, true>(l, p, n, None, &mut dirs, &mut c),
                            n,
                        ));
                        compared += 1;
                    }
                    if let Some(l) = crate::cpu::Avx512::detect() {
                        same(trace::bent(
                            tracer.receive::<_, true>(l, p, n, None, &mut dirs, &mut c),
                            n,
                        ));
                        compared += 1;
                    }
                }
                // The dispatching entry equals one of them.
                same(tracer.bent_vertex(p, n, None, &mut dirs, &mut c));
            }
            assert!(occluded > 10, "{rays}: only {occluded} occluded vertices");
            assert!(
                !open_test || tmax == f32::INFINITY || open > 0,
                "{rays}: none proved open"
            );
            #[cfg(target_arch = "x86_64")]
            assert!(compared > 0 || !crate::cpu::Level::Avx2Fma.is_available());
            let _ = compared;
        }
    }

    #[test]
    fn open_test_never_changes_bent_normals() {
        let mesh = random_scene();
        let elements = Elements::from_mesh(&mesh);
        let opts = RayOptions {
            rays: 32,
            range: Some(0.2),
            seed: 9,
            ..RayOptions::default()
        };
        let run = |t| {
            let b = trace::<true>(Job::new(&mesh, &elements, &elements, &|_, _| {}), &opts, t, None);
            (b.values, b.bent, b.stats)
        };
        let (a, ba, stats) = run(OpenTest::Always);
        let (b, bb, _) = run(OpenTest::Off);
        assert_eq!(bits(&a), bits(&b));
        let flat = |v: &[[f32; 3]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        assert_eq!(flat(&ba), flat(&bb));
        assert!(stats.vertices_skipped_open > 20);
    }

    /// A bake of `mesh` with tolerance `e` (spiral sampler) and its stats.
    fn bake_within(mesh: &Mesh, e: f64, range: Option<f64>) -> (Vec<f32>, RayStats) {
        let opts = RayOptions {
            range,
            sampler: Sampler::Spiral,
            tolerance: Some(e),
            ..RayOptions::default()
        };
        bake_rays(mesh, &opts, &|_, _| {})
    }

    #[test]
    fn with_a_tolerance_open_and_closed_receivers_stop_after_one_round() {
        let round = TOLERANCE_ROUND_RAYS as u64;
        // Open: a plane at any range (no open test with a tolerance: the round decides).
        let (v, stats) = bake_within(&plane(8, 0.0), 0.001, Some(0.3));
        assert!(v.iter().all(|&a| a == 1.0));
        assert_eq!(stats.rays_traced, 81 * round);
        assert_eq!(stats.vertices_skipped_open, 0);
        assert_eq!(
            (stats.receivers_traced, stats.max_rays_per_receiver),
            (81, 32)
        );
        // Closed: the inside of a sphere.
        let (v, stats) = bake_within(&icosphere(2, true), 0.001, None);
        assert!(v.iter().all(|&a| a == 0.0));
        assert_eq!(stats.rays_traced, 162 * round);
    }

    #[test]
    fn a_tighter_tolerance_traces_more_rays_and_errs_less() {
        let mesh = random_scene();
        let range = Some(0.3);
        let converged = bake(&mesh, 4096, range).0;
        let rmse = |v: &[f32]| {
            let (s, n) = v
                .iter()
                .zip(&converged)
                .filter(|(a, _)| !a.is_nan())
                .fold((0.0, 0), |(s, n), (a, b)| {
                    (s + ((a - b) as f64).powi(2), n + 1)
                });
            (s / n as f64).sqrt()
        };
        let mut last: Option<(f64, RayStats)> = None;
        for e in [0.05, 0.02, 0.01] {
            let (v, stats) = bake_within(&mesh, e, range);
            let err = rmse(&v);
            // The bound the option promises, on a scene with many partly occluded vertices.
            assert!(err <= e, "E {e}: rmse {err}");
            assert!(
                stats.max_rays_per_receiver > TOLERANCE_ROUND_RAYS,
                "E {e}: {stats:?}"
            );
            assert!(stats.max_rays_per_receiver <= trace::MAX_ROUNDS * TOLERANCE_ROUND_RAYS);
            assert_eq!(stats.rays_traced % TOLERANCE_ROUND_RAYS as u64, 0);
            if let Some((e0, s0)) = last {
                assert!(stats.rays_traced > s0.rays_traced, "E {e} vs {e0}");
            }
            last = Some((err, stats));
        }
        // The stopping rule at work: a receiver at a half-open point needs about
        // (1/4)·(9/8)/E² ≈ 2800 rays at E = 0.01 (9/8: the spiral's weights).
        let (_, s) = last.unwrap();
        assert!(s.max_rays_per_receiver >= 1024, "{s:?}");
    }

    #[test]
    fn with_a_tolerance_results_do_not_depend_on_thread_count() {
        let mesh = random_scene();
        let run = |threads| on_threads(threads, || bake_within(&mesh, 0.02, Some(0.3)));
        let (one, s1) = run(1);
        let (two, s2) = run(2);
        assert_eq!(bits(&one), bits(&two));
        assert_eq!(s1.rays_traced, s2.rays_traced);
        assert_eq!(s1.max_rays_per_receiver, s2.max_rays_per_receiver);
        assert_eq!(bits(&one), bits(&run(3).0));
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let mesh = random_scene();
        let opts = RayOptions {
            rays: 16,
            range: Some(0.3),
            seed: 4,
            ..RayOptions::default()
        };
        let run = |threads| on_threads(threads, || bake_rays(&mesh, &opts, &|_, _| {}).0);
        let one = run(1);
        assert_eq!(bits(&one), bits(&run(2)));
        assert_eq!(bits(&one), bits(&run(3)));
    }

    /// A receiver at distance 5 from a wall of height 5 and half-width 200 (the receiver's
    /// ray origin sits 1e-4·L higher) and the known answer for an infinitely wide wall,
    /// `1 − ½(1 − 1/√(1 + (H/d)²))` (the part of the wall beyond ±200 blocks under 1e-3).
    fn wall() -> (Mesh, usize, f64) {
        let mut mesh = Mesh::from_polygons(
            vec![
                [5.0, -200.0, 0.0],
                [5.0, 200.0, 0.0],
                [5.0, 200.0, 5.0],
                [5.0, -200.0, 5.0],
            ],
            [[0u32, 1, 2, 3]],
        );
        let v0 = receiver(&mut mesh) as usize;
        let h = 5.0 - 1e-4 * mesh.scene_length();
        let open = 1.0 - 0.5 * (1.0 - 1.0 / (1.0 + (h / 5.0f64).powi(2)).sqrt());
        (mesh, v0, open)
    }

    #[test]
    fn point_beside_a_wall_is_open_by_the_known_fraction() {
        let (mesh, v0, want) = wall();
        let (v, _) = bake(&mesh, 4096, None);
        let got = v[v0] as f64;
        assert!((got - want).abs() < 2e-3, "{got} vs {want}");
    }

    #[test]
    fn seed_changes_samples_but_not_their_distribution() {
        let (mesh, v0, want) = wall();
        let run = |seed| {
            let opts = RayOptions {
                rays: 256,
                range: None,
                seed,
                ..RayOptions::default()
            };
            bake_rays(&mesh, &opts, &|_, _| {}).0[v0] as f64
        };
        let (a, b) = (run(1), run(2));
        assert_ne!(a, b);
        assert!(
            (a - want).abs() < 0.02 && (b - want).abs() < 0.02,
            "{a}, {b} vs {want}"
        );
    }

    #[test]
    fn vertices_without_element_are_nan_and_order_is_kept() {
        let mesh = nan_pattern();
        let (v, _) = bake(&mesh, 8, None);
        assert_eq!(v.len(), 7);
        assert!(v[0].is_nan() && v[3].is_nan());
        assert!(v[4..].iter().all(|&a| a == 1.0), "{v:?}");
    }

    #[test]
    fn progress_reaches_the_total() {
        use std::sync::atomic::{AtomicU64, Ordering};
        let mesh = plane(10, 0.0);
        let last = AtomicU64::new(0);
        let (_, _) = bake_rays(&mesh, &RayOptions::default(), &|done, total| {
            assert!(done <= total && total == 121);
            last.fetch_max(done, Ordering::Relaxed);
        });
        assert_eq!(last.load(Ordering::Relaxed), 121);
    }

    #[test]
    fn scale_does_not_change_results() {
        let mesh = random_scene();
        let opts = RayOptions {
            rays: 16,
            range: Some(0.2),
            seed: 3,
            ..RayOptions::default()
        };
        let (a, _) = bake_rays(&mesh, &opts, &|_, _| {});
        for s in [1e-20, 1e20] {
            let scaled = crate::testing::scaled(&mesh, s);
            let o = RayOptions {
                range: Some(0.2 * s),
                ..opts
            };
            let (b, _) = bake_rays(&scaled, &o, &|_, _| {});
            let differ = a
                .iter()
                .zip(&b)
                .filter(|(x, y)| (**x - **y).abs() > 0.1)
                .count();
            // Rounding of the frame may flip a grazing ray or two, nothing more.
            assert!(differ == 0, "{differ} vertices differ at scale {s}");
        }
    }
}

#[cfg(test)]
mod shared_mesh_tests {
    use super::*;
    use crate::testing::{shared_mesh, SHARED_MESHES};

    fn check_open_test(names: &[&str]) {
        for name in names {
            let m = shared_mesh(name);
            let l = m.scene_length();
            for range in [None, Some(l / 12.0)] {
                let opts = RayOptions {
                    rays: 64,
                    range,
                    seed: 1,
                    ..RayOptions::default()
                };
                let (with, stats) = bake_rays_with(&m, &opts, OpenTest::Always, &|_, _| {});
                let (without, _) = bake_rays_with(&m, &opts, OpenTest::Off, &|_, _| {});
                let differ = with
                    .iter()
                    .zip(&without)
                    .filter(|(a, b)| a.to_bits() != b.to_bits())
                    .count();
                assert_eq!(
                    differ, 0,
                    "{name} {range:?}: {differ} vertices differ ({stats:?})"
                );
            }
        }
    }

    #[test]
    fn open_test_never_changes_results_on_small_shared_meshes() {
        check_open_test(&["suzanne", "teapot"]);
    }

    #[test]
    #[ignore = "slow: every shared mesh without the open test (~30 s)"]
    fn open_test_never_changes_results_on_every_shared_mesh() {
        check_open_test(&SHARED_MESHES);
    }
}

#[cfg(test)]
mod shared_descent_tests {
    use super::*;
    use crate::testing::{bits, on_threads, random_scene, shared_mesh};

    /// A per-vertex bake with the shared descent chosen: values (and bent normals with
    /// `BENT`) in input-vertex order, and stats.
    fn bake_shared<const BENT: bool>(
        mesh: &Mesh,
        opts: &RayOptions,
        open_test: OpenTest,
        shared: Option<Shared>,
    ) -> Baked<RayStats> {
        Elements::per_vertex(mesh, &|_, _| {}, |job| {
            trace_shared::<BENT>(job, opts, open_test, None, shared)
        })
    }

    /// Values, bent normals and rays traced of the bake with each grouping against the bake
    /// without, bit for bit; the near sets must not be vacuous.
    fn check(mesh: &Mesh, name: &str, rays: u32, range: Option<f64>, open_test: OpenTest) {
        let opts = RayOptions {
            rays,
            range,
            sampler: Sampler::Spiral,
            ..RayOptions::default()
        };
        let want = bake_shared::<true>(mesh, &opts, open_test, None);
        let flat = |v: &[[f32; 3]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        for (threads, group, reach) in [(1, 1, 0.0), (2, 4, 1.0), (1, 8, 3.0), (2, 32, 2.0)] {
            let sh = Some(Shared { group, reach });
            let got = on_threads(threads, || bake_shared::<true>(mesh, &opts, open_test, sh));
            let what = format!("{name} {range:?} group {group} reach {reach} threads {threads}");
            assert_eq!(bits(&got.values), bits(&want.values), "{what}");
            assert_eq!(flat(&got.bent), flat(&want.bent), "{what}");
            assert_eq!(got.stats.rays_traced, want.stats.rays_traced, "{what}");
            let (g, w) = (got.stats, want.stats);
            assert_eq!(g.vertices_skipped_open, w.vertices_skipped_open, "{what}");
            if reach > 0.0 {
                assert!(g.packets.group_triangles > 0, "{what}: no near triangles");
                assert!(g.packets.near_skipped > 0, "{what}: nothing skipped");
            }
            // The AO-only walk gives the same values.
            let ao = on_threads(threads, || bake_shared::<false>(mesh, &opts, open_test, sh));
            assert_eq!(bits(&ao.values), bits(&want.values), "{what}, AO only");
        }
    }

    #[test]
    fn shared_descent_never_changes_results_on_a_random_scene() {
        let mesh = random_scene();
        for range in [None, Some(0.2), Some(0.05)] {
            check(&mesh, "random", 64, range, OpenTest::Off);
            check(&mesh, "random", 37, range, OpenTest::Always);
        }
    }

    #[test]
    fn shared_descent_gives_a_facing_disk_its_analytic_fraction() {
        // An on-axis disk of radius R at height h blocks R²/(h² + R²) of the cosine hemisphere.
        let (r, h) = (1.0, 1.0);
        let mut mesh = crate::testing::disk(r, h, 512, 1);
        let v0 = crate::testing::receiver(&mut mesh) as usize;
        let opts = RayOptions {
            rays: 4096,
            ..RayOptions::default()
        };
        let sh = Some(Shared {
            group: 8,
            reach: 2.0,
        });
        let got = bake_shared::<false>(&mesh, &opts, OpenTest::Off, sh);
        let want = bake_shared::<false>(&mesh, &opts, OpenTest::Off, None);
        assert_eq!(bits(&got.values), bits(&want.values));
        let he = h - 1e-4 * mesh.scene_length();
        let fraction = 1.0 - r * r / (he * he + r * r);
        assert!((got.values[v0] as f64 - fraction).abs() < 4e-3);
        assert!(got.stats.packets.near_triangles > 0);
    }

    #[test]
    fn shared_descent_never_changes_results_on_small_shared_meshes() {
        for name in ["suzanne", "teapot", "cow"] {
            let mesh = shared_mesh(name);
            let l = mesh.scene_length();
            for range in [None, Some(l / 12.0)] {
                check(&mesh, name, 128, range, OpenTest::Auto);
            }
        }
    }

    /// The larger meshes in Morton order (in their own order a group's ball spans much of the
    /// mesh, and the bake with groups is many times slower).
    #[test]
    #[ignore = "slow: the larger shared meshes (~2.5 min in release)"]
    fn shared_descent_never_changes_results_on_large_shared_meshes() {
        for name in ["nefertiti", "stanford-bunny", "rocker-arm", "spot", "fandisk"] {
            let mesh = morton_ordered(&shared_mesh(name));
            let l = mesh.scene_length();
            for range in [None, Some(l / 12.0)] {
                check(&mesh, name, 128, range, OpenTest::Auto);
            }
        }
    }

    /// `mesh` with its vertices in Morton order of their positions (so that consecutive
    /// receivers lie close together); the same faces.
    fn morton_ordered(mesh: &Mesh) -> Mesh {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &mesh.positions {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let code = |p: &[f64; 3]| {
            let mut c = 0u64;
            let q: [u64; 3] = std::array::from_fn(|a| {
                ((p[a] - lo[a]) / (hi[a] - lo[a]).max(1e-300) * 1048575.0) as u64
            });
            for bit in (0..20).rev() {
                for qa in q {
                    c = c << 1 | (qa >> bit & 1);
                }
            }
            c
        };
        let mut order: Vec<usize> = (0..mesh.positions.len()).collect();
        order.sort_by_key(|&i| code(&mesh.positions[i]));
        let mut new_index = vec![0u32; order.len()];
        for (n, &i) in order.iter().enumerate() {
            new_index[i] = n as u32;
        }
        let positions = order.iter().map(|&i| mesh.positions[i]).collect();
        let starts = &mesh.polygon_starts;
        let polygons: Vec<Vec<u32>> = starts
            .windows(2)
            .map(|w| {
                mesh.polygons[w[0] as usize..w[1] as usize]
                    .iter()
                    .map(|&v| new_index[v as usize])
                    .collect()
            })
            .collect();
        Mesh::from_polygons(positions, polygons)
    }

    /// Counts per ray and interleaved timings of the bake with and without the shared descent
    /// (`OBSCURA_MEASURE_MESHES`: comma-separated shared meshes; `OBSCURA_MEASURE_SHARED`:
    /// comma-separated `group:reach`; `OBSCURA_MEASURE_REPS`), printed: the numbers behind the
    /// choice of [`SHARED`] (docs/shared-descent.md).
    #[test]
    #[ignore = "a measurement, not a test: run in release with --nocapture"]
    fn measure_shared_descent() {
        let var = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.to_string());
        let meshes = var("OBSCURA_MEASURE_MESHES", "teapot,cow");
        let configs: Vec<Option<Shared>> = std::iter::once(None)
            .chain(var("OBSCURA_MEASURE_SHARED", "8:2").split(',').map(|c| {
                let (g, r) = c.split_once(':').expect("group:reach");
                Some(Shared {
                    group: g.parse().expect("group"),
                    reach: r.parse().expect("reach"),
                })
            }))
            .collect();
        let reps: usize = var("OBSCURA_MEASURE_REPS", "3").parse().expect("reps");
        let morton = std::env::var("OBSCURA_MEASURE_MORTON").is_ok();
        for name in meshes.split(',') {
            let mesh = shared_mesh(name);
            let mesh = if morton { morton_ordered(&mesh) } else { mesh };
            let l = mesh.scene_length();
            for (rname, range) in [("inf", None), ("L/12", Some(l / 12.0))] {
                let opts = RayOptions {
                    rays: 128,
                    range,
                    sampler: Sampler::Spiral,
                    ..RayOptions::default()
                };
                let mut secs = vec![0.0f64; configs.len()];
                let mut base: Option<Vec<u32>> = None;
                let mut stats = vec![RayStats::default(); configs.len()];
                for _ in 0..reps {
                    for (c, &sh) in configs.iter().enumerate() {
                        let b = bake_shared::<false>(&mesh, &opts, OpenTest::Auto, sh);
                        secs[c] += b.stats.trace_seconds;
                        let v = bits(&b.values);
                        assert_eq!(*base.get_or_insert_with(|| v.clone()), v, "{name} {sh:?}");
                        stats[c] = b.stats;
                    }
                }
                for (c, sh) in configs.iter().enumerate() {
                    let s = &stats[c];
                    let p = &s.packets;
                    let per = |x: u64| x as f64 / s.rays_traced as f64;
                    let boxes = p.ray_boxes + 4 * p.single_nodes + p.near_checks;
                    let tris = p.ray_triangles + p.single_triangles + p.near_triangles;
                    println!(
                        "{name:15} {rname:5} {:>6} boxes/ray {:6.2} tris/ray {:6.2} \
                         (near {:5.2}, checks {:4.2}) nodes/ray {:5.3} near set {:6.1} \
                         group nodes {:6.1} beyond range {:5.2} time ratio {:5.3}",
                        sh.map_or("root".to_string(), |s| format!("{}:{}", s.group, s.reach)),
                        per(boxes),
                        per(tris),
                        per(p.near_triangles),
                        per(p.near_checks),
                        per(p.nodes + p.single_nodes),
                        p.group_triangles as f64 / p.groups.max(1) as f64,
                        p.group_nodes as f64 / p.groups.max(1) as f64,
                        per(p.beyond_range),
                        secs[c] / secs[0],
                    );
                }
            }
        }
    }
}
