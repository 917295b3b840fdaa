//! Baking: picks the method from [`BakeOptions`] and runs it — the disk sums of
//! `crate::solver`, the ray tracer of `crate::rays` or the micro-buffers of
//! `crate::pointbased` — on a mesh's vertices or on free receiver points (texels).
//!
//! This is the crate's main entry point ([`bake`], [`bake_with_progress`]); everything below it
//! (elements, structures, methods) depends only on what is below it in turn.

mod bent;
pub mod compare;
pub(crate) mod options;
pub mod transfer;

pub use crate::element::{why_no_elements, Baked, Job};
pub use crate::pointbased::DEFAULT_SPLAT;
pub use crate::sampling::Sampler;
pub use crate::solver::{EmitterSide, Grouping, Kernel, PassCombine};
pub use bent::{
    bake_thickness, bake_with_bent_normals, BentNormals, BentStats, Thickness, ThicknessStats,
};
pub mod fit;
pub mod sparse;
pub mod surface;
pub use fit::{FitOptions, FitStats, VertexFit};
pub use options::{
    BakeOptions, DiskKnobs, Method, MethodOptions, Preset, Range, TracerOptions, DEFAULT_THETA,
};

use crate::element::Elements;
use crate::mesh::Mesh;
use crate::octree::traverse::TraversalStats;
use crate::progress::Progress;
use crate::solver::{self, DiskStats};
use std::borrow::Cow;

/// Why a bake could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BakeError {
    /// No vertex has a surface element: every triangle has zero area, or at every vertex the
    /// triangles' normals cancel; [`crate::element::why_no_elements`] says which.
    #[error("the mesh has no surface elements")]
    NoElements,
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The monitor asked to stop ([`crate::progress::Monitor::cancelled`]).
    #[error("cancelled")]
    Cancelled,
}

/// Timings and counts of a bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct BakeStats {
    pub elements: usize,
    /// The cutoff in mesh units, or `None` for no cutoff.
    pub range: Option<f64>,
    pub scene_length: f64,
    #[serde(flatten)]
    pub traversal: TraversalStats,
    pub build_seconds: f64,
    pub solve_seconds: f64,
    /// Rays only: rays traced and vertices proven open without tracing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rays: Option<crate::rays::RayStats>,
    /// Point-based only: nodes visited, culled and drawn, triangles drawn.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_based: Option<crate::pointbased::PointStats>,
}

/// Per-vertex accessibility (input order and count; NaN where a vertex has no element) and stats.
#[derive(Clone, Debug)]
pub struct BakeResult {
    pub accessibility: Vec<f32>,
    pub stats: BakeStats,
}

impl BakeStats {
    /// The stats of a bake of `elements` with cutoff `range` (mesh units), before solving.
    fn of(elements: &Elements, range: Option<f64>) -> BakeStats {
        BakeStats {
            elements: elements.len(),
            range,
            scene_length: elements.scale,
            ..BakeStats::default()
        }
    }

    fn with_disk(mut self, d: DiskStats) -> BakeStats {
        self.traversal = d.traversal;
        self.build_seconds = d.build_seconds;
        self.solve_seconds = d.solve_seconds;
        self
    }

    fn with_rays(mut self, r: crate::rays::RayStats) -> BakeStats {
        (self.build_seconds, self.solve_seconds) = (r.build_seconds, r.trace_seconds);
        self.rays = Some(r);
        self
    }

    fn with_points(mut self, p: crate::pointbased::PointStats) -> BakeStats {
        (self.build_seconds, self.solve_seconds) = (p.build_seconds, p.solve_seconds);
        self.point_based = Some(p);
        self
    }
}

/// Bakes a mesh (see [`bake_with_progress`]).
pub fn bake(mesh: &Mesh, options: &BakeOptions) -> Result<BakeResult, BakeError> {
    bake_with_progress(mesh, options, &|_, _| {})
}

/// Builds the elements of `mesh` and bakes its vertices with the chosen method. Runs on the
/// current rayon pool; `progress(done, total)` is called from worker threads.
pub fn bake_with_progress(
    mesh: &Mesh,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    bake_vertices(mesh, options, false, progress).map(|b| BakeResult {
        accessibility: b.values,
        stats: b.stats,
    })
}

/// The vertex bake of [`bake_with_progress`] and, with `bent`, [`bake_with_bent_normals`]:
/// values and bent normals in input order and count (NaN where a vertex has no element).
fn bake_vertices(
    mesh: &Mesh,
    options: &BakeOptions,
    bent: bool,
    progress: Progress<'_>,
) -> Result<Baked<BakeStats>, BakeError> {
    let elements = Elements::from_mesh(mesh);
    let range = checked(&elements, options)?;
    let out = match options.kind().sum() {
        // They need the triangles, not only the elements: the vertices are their receivers.
        None => {
            let job = Job::new(mesh, &elements, &elements, progress);
            elements.scatter_baked(visibility(job, options, range, bent, None))
        }
        Some(sum) => {
            let stats = BakeStats::of(&elements, range);
            let disk = options.disk(sum, range);
            let (values, bent, d) = if bent {
                solver::solve_bent(Cow::Owned(elements), &disk, progress)
            } else {
                let (values, d) = solver::solve(Cow::Owned(elements), &disk, progress);
                (values, Vec::new(), d)
            };
            Baked {
                values,
                bent,
                stats: stats.with_disk(d),
            }
        }
    };
    finished(progress)?;
    Ok(out)
}

/// [`bake_with_progress`] for the vertices that are `wanted` only (one flag per input vertex):
/// their values are bit-identical to a whole bake's, the other vertices are NaN (or, for the
/// disk methods, their whole-bake value where they share a receiver group with a wanted one;
/// see `solver::solve_subset`). The structures are built over the whole mesh. For tiles
/// ([`crate::tiles`]).
pub fn bake_subset(
    mesh: &Mesh,
    options: &BakeOptions,
    wanted: &[bool],
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    if wanted.len() != mesh.positions.len() {
        return Err(BakeError::InvalidOption(format!(
            "{} flags for {} vertices",
            wanted.len(),
            mesh.positions.len()
        )));
    }
    let elements = Elements::from_mesh(mesh);
    let range = checked(&elements, options)?;
    let (accessibility, stats) = match options.kind().sum() {
        None => {
            let order: Vec<u32> = (0..elements.len() as u32)
                .filter(|&k| wanted[elements.vertex[k as usize] as usize])
                .collect();
            let receivers = elements.permuted(&order);
            let b = visibility(
                Job::new(mesh, &elements, &receivers, progress),
                options,
                range,
                false,
                None,
            );
            (receivers.scatter(&b.values), b.stats)
        }
        Some(sum) => {
            let stats = BakeStats::of(&elements, range);
            let (values, d) = solver::solve_subset(
                Cow::Owned(elements),
                &options.disk(sum, range),
                wanted,
                progress,
            );
            (values, stats.with_disk(d))
        }
    };
    finished(progress)?;
    Ok(BakeResult {
        accessibility,
        stats,
    })
}

/// Bakes prepared elements with a disk method; values come back in input-vertex order.
pub fn bake_elements(
    elements: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    let sum = disk_sum(options)?;
    let range = checked(elements, options)?;
    let (accessibility, d) =
        solver::solve(Cow::Borrowed(elements), &options.disk(sum, range), progress);
    finished(progress)?;
    Ok(BakeResult {
        accessibility,
        stats: BakeStats::of(elements, range).with_disk(d),
    })
}

/// What a bake of receivers computes ([`bake_receivers_on_mesh`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The accessibility, by the bake's method.
    Ao,
    /// The accessibility and each receiver's bent normal (unit, in the mesh's frame), by the
    /// bake's method as for vertices ([`bake_with_bent_normals`]).
    BentNormals,
    /// The thickness ([`bake_thickness`]): ray traced whatever the method.
    Thickness,
}

/// [`bake_receivers`] for every method and quantity, the receivers in the frame of
/// `job.frame` (the mesh's elements) and the values in receiver order: the ray-traced and
/// point-based methods trace or draw the mesh's triangles from each receiver
/// (`crate::rays::bake_rays_at`, `crate::pointbased::bake_point_based_at`; one pass, as
/// for vertices), the others sum the disks as [`bake_receivers`] does. The bent normals are
/// empty unless asked for. For texels, least-squares samples, transfer points and tiles.
pub fn bake_receivers_on_mesh(
    job: Job<'_>,
    options: &BakeOptions,
    quantity: Quantity,
) -> Result<Baked<BakeStats>, BakeError> {
    bake_receivers_on_mesh_with(job, options, quantity, None)
}

/// [`bake_receivers_on_mesh`] for a caller that bakes receivers of one mesh in several calls:
/// the ray tracer's BVH of the mesh is built into `bvh` on first use and reused after
/// (`crate::rays::bake_rays_at_with`). The values are [`bake_receivers_on_mesh`]'s.
pub(crate) fn bake_receivers_on_mesh_with(
    job: Job<'_>,
    options: &BakeOptions,
    quantity: Quantity,
    bvh: Option<&std::sync::OnceLock<crate::bvh::Bvh>>,
) -> Result<Baked<BakeStats>, BakeError> {
    let bent = match quantity {
        Quantity::Thickness => return bent::thickness(job, options),
        Quantity::Ao => false,
        Quantity::BentNormals => true,
    };
    let range = checked(job.frame, options)?;
    let out = match options.kind().sum() {
        None => visibility(job, options, range, bent, bvh),
        Some(sum) => {
            let disk = options.disk(sum, range);
            let (values, bent, d) = if bent {
                solver::solve_receivers_bent(job.frame, job.receivers, &disk, job.progress)
            } else {
                let (v, d) = solver::solve_receivers(job.frame, job.receivers, &disk, job.progress);
                (v, Vec::new(), d)
            };
            let stats = BakeStats::of(job.frame, range).with_disk(d);
            Baked {
                values,
                bent,
                stats,
            }
        }
    };
    finished(job.progress)?;
    Ok(out)
}

/// Receivers per call of [`bake_receivers`] for the callers with many (a texture's texels, a
/// least-squares fit's samples): bounds the working memory (≈ 100 bytes a receiver). Fixed, so
/// results do not depend on anything but the inputs.
pub(crate) const RECEIVER_CHUNK: usize = 1 << 22;

/// Bakes arbitrary receiver points (e.g. texels) against the elements of a mesh with a disk
/// method.
///
/// `receivers` must be in the same normalized frame as `elements` (use
/// `Elements::receivers_at`); their `area` is ignored. With several passes, the elements
/// themselves are baked for passes 1..N−1 and pass N weights each emitter by its accessibility
/// from pass N−1, exactly as for vertices. Returns one value per receiver, in their order.
pub fn bake_receivers(
    elements: &Elements,
    receivers: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<(Vec<f32>, BakeStats), BakeError> {
    let sum = disk_sum(options)?;
    let range = checked(elements, options)?;
    let (values, d) =
        solver::solve_receivers(elements, receivers, &options.disk(sum, range), progress);
    finished(progress)?;
    Ok((values, BakeStats::of(elements, range).with_disk(d)))
}

/// An error if the monitor cancelled the work (whose results may then be partial).
fn finished(progress: Progress<'_>) -> Result<(), BakeError> {
    if progress.cancelled() {
        Err(BakeError::Cancelled)
    } else {
        Ok(())
    }
}

/// The disk sum of a disk method; an error for the methods that need the mesh's triangles.
fn disk_sum(options: &BakeOptions) -> Result<solver::Sum, BakeError> {
    options.kind().sum().ok_or_else(|| {
        BakeError::InvalidOption(format!(
            "the {} method needs the mesh's triangles: use bake() or bake_with_progress()",
            options.kind()
        ))
    })
}

/// Validates the options against the elements; returns the cutoff in mesh units, checked
/// positive and finite (`None` for no cutoff).
fn checked(elements: &Elements, options: &BakeOptions) -> Result<Option<f64>, BakeError> {
    options.validate()?;
    if elements.is_empty() {
        return Err(BakeError::NoElements);
    }
    match options.range.distance(elements.scale) {
        Some(r) if !(r > 0.0 && r.is_finite()) => Err(BakeError::InvalidOption(format!(
            "range {r} must be a positive distance"
        ))),
        r => Ok(r),
    }
}

/// Rays or point-based for `job`'s receivers, in receiver order; with `bent`, their bent
/// normals too.
fn visibility(
    job: Job<'_>,
    options: &BakeOptions,
    range: Option<f64>,
    bent: bool,
    bvh: Option<&std::sync::OnceLock<crate::bvh::Bvh>>,
) -> Baked<BakeStats> {
    let stats = BakeStats::of(job.frame, range);
    if options.kind() == Method::Rays {
        crate::rays::bake_rays_at_with(job, &ray_options(options, range), bent, bvh)
            .map_stats(|r| stats.with_rays(r))
    } else {
        let o = crate::pointbased::PointOptions {
            range,
            splat: options.splat(),
            ..crate::pointbased::PointOptions::default()
        };
        crate::pointbased::bake_point_based_at(job, &o, bent).map_stats(|p| stats.with_points(p))
    }
}

/// The ray tracer's options of a bake with cutoff `range` (mesh units).
fn ray_options(options: &BakeOptions, range: Option<f64>) -> crate::rays::RayOptions {
    crate::rays::RayOptions {
        rays: options.tracer.rays,
        range,
        sampler: options.tracer.sampler,
        tolerance: options.tracer.tolerance,
        ..crate::rays::RayOptions::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Monitor;
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

    /// Cancels at its first progress report, and counts the reports.
    #[derive(Default)]
    struct CancelEarly {
        cancelled: AtomicBool,
        reports: AtomicU64,
    }

    impl Monitor for CancelEarly {
        fn progress(&self, _: u64, _: u64) {
            self.reports.fetch_add(1, Ordering::Relaxed);
            self.cancelled.store(true, Ordering::Relaxed);
        }
        fn cancelled(&self) -> bool {
            self.cancelled.load(Ordering::Relaxed)
        }
    }

    /// Records the largest `done` reported and every `total`.
    #[derive(Default)]
    struct Totals {
        most: AtomicU64,
        totals: std::sync::Mutex<Vec<u64>>,
    }

    impl Monitor for Totals {
        fn progress(&self, done: u64, total: u64) {
            self.most.fetch_max(done, Ordering::Relaxed);
            self.totals.lock().unwrap().push(total);
        }
    }

    impl Totals {
        /// The one total reported, which the work must have reached exactly.
        fn check(&self, what: &str) {
            let totals = self.totals.lock().unwrap();
            assert!(!totals.is_empty(), "{what}: no progress");
            assert!(
                totals.iter().all(|&t| t == totals[0]),
                "{what}: totals vary"
            );
            assert_eq!(self.most.load(Ordering::Relaxed), totals[0], "{what}");
        }
    }

    #[test]
    fn every_disk_bake_reports_its_work_to_exactly_its_total() {
        // Estimated pairs under the octree at a finite range, receivers otherwise; over two
        // passes averaged (the receivers' last two passes), both emitter sides (each a sum of
        // its own), vertex subsets and texel-like receivers.
        let mesh = crate::mesh::synthetic::spheres(6_000);
        let elements = Elements::from_mesh(&mesh);
        let receivers =
            elements.permuted(&(0..elements.len() as u32).step_by(3).collect::<Vec<_>>());
        let wanted: Vec<bool> = (0..mesh.positions.len()).map(|v| v % 5 == 0).collect();
        for method in [Method::Brute, Method::Octree, Method::Hierarchy] {
            for range in [Range::Infinite, Range::Relative(1.0 / 12.0)] {
                for (passes, side) in [(1, EmitterSide::Front), (2, EmitterSide::Both)] {
                    let mut options = BakeOptions::default().with_method(method);
                    options.range = range;
                    options.knobs().passes = passes;
                    options.knobs().combine = PassCombine::MeanOfLastTwo;
                    options.knobs().emitter_side = side;
                    let what = format!("{method} {range:?} {passes} passes {side:?}");
                    let m = Totals::default();
                    bake_with_progress(&mesh, &options, &m).unwrap();
                    m.check(&format!("{what}: vertices"));
                    let m = Totals::default();
                    bake_subset(&mesh, &options, &wanted, &m).unwrap();
                    m.check(&format!("{what}: subset"));
                    let m = Totals::default();
                    bake_receivers(&elements, &receivers, &options, &m).unwrap();
                    m.check(&format!("{what}: receivers"));
                }
            }
        }
    }

    #[test]
    fn a_cancelled_bake_stops_early_and_says_so_for_every_method() {
        // Large enough that every method has many chunks of work.
        let mesh = crate::mesh::synthetic::spheres(20_000);
        for method in [
            Method::Brute,
            Method::Octree,
            Method::Hierarchy,
            Method::Rays,
            Method::PointBased,
        ] {
            let options = BakeOptions::default().with_method(method);
            let monitor = CancelEarly::default();
            let r = crate::testing::on_threads(1, || bake_with_progress(&mesh, &options, &monitor));
            assert_eq!(r.unwrap_err(), BakeError::Cancelled, "{method}");
            // One thread: the first chunk reported and every later one was skipped.
            let reports = monitor.reports.load(Ordering::Relaxed);
            assert!(
                reports <= 2,
                "{method}: {reports} progress reports after cancelling"
            );
        }
        // A closure never cancels.
        let r = bake_with_progress(
            &crate::testing::plane(4, 0.0),
            &BakeOptions::default(),
            &|_, _| {},
        );
        assert!(r.is_ok());
    }
}
