//! Solvers: per-vertex accessibility from surface elements.
//!
//! - [`Method::Brute`]: every receiver against every emitter (optionally within a range).
//! - [`Method::Octree`]: the paper's method; the same sum, with the octree skipping exactly the
//!   emitters that contribute nothing (beyond the range, or behind the receiver's tangent plane).
//!
//! Occlusion of receiver i = Σ_{j≠i} F(i, j) (eq. 1, see [`form_factor`]); accessibility =
//! max(0, 1 − occlusion). With several passes (Bunnell's correction for over-shadowing), pass k
//! weights each emitter by its accessibility from pass k − 1.
//!
//! Every receiver is computed independently in a fixed order, so results are bit-identical for
//! any number of threads.

pub mod form_factor;
pub mod kernel;
pub mod simd;

use crate::element::Elements;
use crate::mesh::Mesh;
use crate::octree::aggregate::Aggregates;
use crate::octree::traverse::{Culling, ReceiverGroup, TraversalStats};
use crate::octree::Octree;
use rayon::prelude::*;
use std::borrow::Cow;
use std::fmt;
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Which algorithm computes the sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// All pairs.
    Brute,
    /// The paper's octree with range and hemisphere tests.
    Octree,
    /// The octree with a representative disk in every node, used instead of opening the node
    /// when it is small as seen from the receivers (see [`BakeOptions::theta`]): O(n log n)
    /// at unlimited range, approximate.
    Hierarchy,
    /// Ray-traced: the fraction of cosine-weighted rays that hit nothing within the range
    /// ([`crate::rays`]); visibility-correct, with sampling noise.
    Rays,
    /// Point-based: per receiver, the triangle hierarchy drawn into a 256-direction buffer
    /// ([`crate::pointbased`]); visibility-correct, far geometry as disks (see
    /// [`BakeOptions::splat`]).
    #[serde(rename = "point-based")]
    PointBased,
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "brute" => Ok(Method::Brute),
            "octree" => Ok(Method::Octree),
            "hierarchy" => Ok(Method::Hierarchy),
            "rays" => Ok(Method::Rays),
            "point-based" | "pointbased" | "point" => Ok(Method::PointBased),
            _ => Err(format!(
                "unknown method {s:?} (expected octree, brute, hierarchy, rays or point-based)"
            )),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::Brute => "brute",
            Method::Octree => "octree",
            Method::Hierarchy => "hierarchy",
            Method::Rays => "rays",
            Method::PointBased => "point-based",
        })
    }
}

/// The occlusion range: emitters farther than this from a receiver do not count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// No cutoff.
    Infinite,
    /// A fraction of the scene length L (the paper's default is 1/12).
    Relative(f64),
    /// A distance in the mesh's units.
    Absolute(f64),
}

impl Range {
    /// The paper's range: L/12.
    pub const PAPER: Range = Range::Relative(1.0 / 12.0);

    /// The cutoff distance in mesh units for a scene of length `scene_length`, or `None`.
    pub fn distance(&self, scene_length: f64) -> Option<f64> {
        match *self {
            Range::Infinite => None,
            Range::Relative(f) => Some(f * scene_length),
            Range::Absolute(d) => Some(d),
        }
    }
}

impl FromStr for Range {
    type Err = String;
    /// `inf` (or `none`), `L/12`, `0.0833L`, or a plain distance such as `2.5`.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        let bad = || {
            format!("bad range {s:?}: expected inf, L/<n> (e.g. L/12), <x>L (e.g. 0.1L) or a positive distance")
        };
        let positive = |v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad())
            }
        };
        let lower = t.to_ascii_lowercase();
        if lower == "inf" || lower == "infinite" || lower == "none" {
            return Ok(Range::Infinite);
        }
        if let Some(rest) = t.strip_prefix("L/").or_else(|| t.strip_prefix("l/")) {
            let n: f64 = rest.trim().parse().map_err(|_| bad())?;
            return Ok(Range::Relative(1.0 / positive(n)?));
        }
        if let Some(rest) = t.strip_suffix('L').or_else(|| t.strip_suffix('l')) {
            let f: f64 = rest.trim().parse().map_err(|_| bad())?;
            return Ok(Range::Relative(positive(f)?));
        }
        let d: f64 = t.parse().map_err(|_| bad())?;
        Ok(Range::Absolute(positive(d)?))
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Range::Infinite => f.write_str("inf"),
            Range::Relative(x) => {
                let inv = 1.0 / x;
                if (inv - inv.round()).abs() < 1e-9 {
                    write!(f, "L/{}", inv.round())
                } else {
                    write!(f, "{x}L")
                }
            }
            Range::Absolute(d) => write!(f, "{d}"),
        }
    }
}

/// How receivers share octree traversals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Grouping {
    /// One traversal per receiver, as in the paper (counts comparable to it).
    PerReceiver,
    /// The receivers of one octree leaf share one traversal (fewer node tests; the kernel then
    /// evaluates every receiver of the leaf against every accepted emitter).
    PerLeaf,
    /// The receivers of the largest subtrees with at most this many elements share one
    /// traversal (the default, 128, fills many SIMD blocks per traversal).
    PerNode(u32),
}

/// Which side of an emitter disk casts shadow (the emitter cosine of eq. 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EmitterSide {
    /// cosθE = max(0, n_e·(p_r − p_e)): only an emitter's front face shadows (eq. 1 as written).
    Front,
    /// cosθE = max(0, n_e·(p_e − p_r)): only the back face shadows (Bunnell's shader code). From
    /// outside a closed mesh lines of sight cross front and back faces in pairs, so each occluder
    /// counts once; a single-sided sheet facing the receiver casts nothing.
    Back,
    /// cosθE = |n_e·(p_r − p_e)|/r: both faces shadow.
    Both,
}

impl FromStr for EmitterSide {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "front" => Ok(EmitterSide::Front),
            "back" => Ok(EmitterSide::Back),
            "both" | "abs" => Ok(EmitterSide::Both),
            _ => Err(format!(
                "unknown emitter side {s:?} (expected front, back or both)"
            )),
        }
    }
}

impl fmt::Display for EmitterSide {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            EmitterSide::Front => "front",
            EmitterSide::Back => "back",
            EmitterSide::Both => "both",
        })
    }
}

/// What a multi-pass bake returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PassCombine {
    /// The last pass's accessibility.
    Last,
    /// The mean of the last two passes (Bunnell: pass 1 over-shadows, pass 2 under-shadows).
    MeanOfLastTwo,
}

impl Grouping {
    /// The measured default for a method: subtrees of up to 128 receivers for the exact
    /// octree (nefertiti at L/12: 0.026 s against 0.039 s with 32), 256 for the hierarchy,
    /// whose opening test is then made once for more receivers (5x faster than 32 at inf).
    pub fn default_for(method: Method) -> Grouping {
        Grouping::PerNode(if method == Method::Hierarchy {
            256
        } else {
            128
        })
    }
}

/// Everything that decides a bake's result and cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeOptions {
    pub method: Method,
    pub range: Range,
    /// Octree leaf capacity (the paper uses 10).
    pub leaf_size: usize,
    /// The paper's hemisphere test (eq. 2); it never changes results, only time.
    pub hemisphere_test: bool,
    pub grouping: Grouping,
    /// Number of passes (1 = the paper; ≥ 2 = Bunnell's multi-pass correction).
    pub passes: u32,
    /// With ≥ 2 passes: what the result is.
    pub combine: PassCombine,
    /// Which face of an emitter shadows.
    pub emitter_side: EmitterSide,
    /// Hierarchy only: the opening angle. A node whose box diagonal is below `theta` × its
    /// distance from the receivers is replaced by its representative disk (0 = exact).
    pub theta: f32,
    /// Rays only: rays per vertex.
    pub rays: u32,
    /// Point-based only: a node of the triangle hierarchy whose box diagonal is below `splat`
    /// × its distance from the receiver is drawn as one disk (0 = every triangle exactly).
    pub splat: f32,
    /// The form-factor kernel: the SIMD one (default) or the scalar oracle (for benchmarks
    /// and checks; results are bit-identical).
    pub kernel: Kernel,
}

/// Which implementation of the group kernel runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// The best SIMD level of this CPU, chosen at run time ([`crate::cpu::Level::best`]).
    Simd,
    /// [`kernel::accumulate_scalar`], the oracle.
    Scalar,
}

/// Runs the chosen kernel.
#[inline]
fn accumulate(
    kernel: Kernel,
    receivers: &Elements,
    range: std::ops::Range<usize>,
    emitters: kernel::Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    match kernel {
        Kernel::Simd => simd::accumulate(receivers, range, emitters, spans, range2, out),
        Kernel::Scalar => kernel::accumulate_scalar(receivers, range, emitters, spans, range2, out),
    }
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            method: Method::Octree,
            range: Range::PAPER,
            leaf_size: 10,
            hemisphere_test: true,
            grouping: Grouping::default_for(Method::Octree),
            passes: 1,
            combine: PassCombine::MeanOfLastTwo,
            emitter_side: EmitterSide::Front,
            theta: 0.4,
            kernel: Kernel::Simd,
            rays: 64,
            splat: crate::pointbased::DEFAULT_SPLAT,
        }
    }
}

/// Why a bake could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BakeError {
    #[error("the mesh has no surface elements (every triangle is degenerate)")]
    NoElements,
    #[error("invalid option: {0}")]
    InvalidOption(String),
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

/// Progress callback: `(done, total)` in receiver evaluations; called from worker threads.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Bakes a mesh (see [`bake_with_progress`]).
pub fn bake(mesh: &Mesh, options: &BakeOptions) -> Result<BakeResult, BakeError> {
    bake_with_progress(mesh, options, &|_, _| {})
}

/// Builds the elements of `mesh` and bakes them. Runs on the current rayon pool.
pub fn bake_with_progress(
    mesh: &Mesh,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    let elements = Elements::from_mesh(mesh);
    match options.method {
        // They need the triangles, not only the elements: the vertices are their receivers.
        Method::Rays | Method::PointBased => {
            let (values, stats) =
                bake_receivers_on_mesh(mesh, &elements, &elements, options, progress)?;
            Ok(BakeResult {
                accessibility: elements.scatter(&values),
                stats,
            })
        }
        _ => bake_owned(elements, options, progress),
    }
}

/// Bakes prepared elements; values come back in input-vertex order.
pub fn bake_elements(
    elements: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    let prepared = Prepared::new(Cow::Borrowed(elements), options)?;
    solve_prepared(prepared, options, progress)
}

/// The vertex bake on prepared elements.
fn solve_prepared(
    prepared: Prepared<'_>,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    let set = prepared.set();
    let t = Instant::now();
    let groups = prepared.element_groups();
    let total = set.len() as u64 * options.passes as u64;
    let done = AtomicU64::new(0);
    let tick = |n: usize| {
        let d = done.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
        progress(d, total);
    };
    let mut stats = prepared.stats;
    let history = prepared.element_passes(options.passes, &groups, &mut stats.traversal, &tick);
    let access = combine(&history, options);
    stats.solve_seconds = t.elapsed().as_secs_f64();
    Ok(BakeResult {
        accessibility: set.scatter(&access),
        stats,
    })
}

/// As [`bake_elements`], consuming the elements so the octree can reorder them in place.
fn bake_owned(
    elements: Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    let prepared = Prepared::new(Cow::Owned(elements), options)?;
    solve_prepared(prepared, options, progress)
}

/// [`bake_receivers`] for every method: the ray-traced and point-based ones trace or draw the
/// mesh's triangles from each receiver ([`crate::rays::bake_rays_at`],
/// [`crate::pointbased::bake_point_based_at`]; one pass, as for vertices), the others go to
/// [`bake_receivers`].
pub fn bake_receivers_on_mesh(
    mesh: &Mesh,
    elements: &Elements,
    receivers: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<(Vec<f32>, BakeStats), BakeError> {
    if !matches!(options.method, Method::Rays | Method::PointBased) {
        return bake_receivers(elements, receivers, options, progress);
    }
    if elements.is_empty() {
        return Err(BakeError::NoElements);
    }
    let range = cutoff(options.range, elements.scale)?;
    let mut stats = BakeStats {
        elements: elements.len(),
        range,
        scene_length: elements.scale,
        ..BakeStats::default()
    };
    let values = if options.method == Method::Rays {
        if options.rays == 0 {
            return Err(BakeError::InvalidOption("rays must be at least 1".into()));
        }
        let o = crate::rays::RayOptions {
            rays: options.rays,
            range,
            ..crate::rays::RayOptions::default()
        };
        let (v, rs) = crate::rays::bake_rays_at(mesh, elements, receivers, &o, progress);
        (stats.build_seconds, stats.solve_seconds) = (rs.build_seconds, rs.trace_seconds);
        stats.rays = Some(rs);
        v
    } else {
        if !(options.splat >= 0.0 && options.splat.is_finite()) {
            return Err(BakeError::InvalidOption(
                "splat must be a finite number ≥ 0".into(),
            ));
        }
        let o = crate::pointbased::PointOptions {
            range,
            splat: options.splat,
            ..crate::pointbased::PointOptions::default()
        };
        let (v, ps) =
            crate::pointbased::bake_point_based_at(mesh, elements, receivers, &o, progress);
        (stats.build_seconds, stats.solve_seconds) = (ps.build_seconds, ps.solve_seconds);
        stats.point_based = Some(ps);
        v
    };
    Ok((values, stats))
}

/// Bakes arbitrary receiver points (e.g. texels) against the elements of a mesh.
///
/// `receivers` must be in the same normalized frame as `elements` (use
/// [`Elements::receivers_at`]); their `area` is ignored. With several passes, the elements
/// themselves are baked for passes 1..N−1 and pass N weights each emitter by its accessibility
/// from pass N−1, exactly as for vertices. Returns one value per receiver, in their order.
pub fn bake_receivers(
    elements: &Elements,
    receivers: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<(Vec<f32>, BakeStats), BakeError> {
    let prepared = Prepared::new(Cow::Borrowed(elements), options)?;
    let t = Instant::now();
    let mut stats = prepared.stats;
    let total =
        (prepared.set().len() as u64) * (options.passes as u64 - 1) + receivers.len() as u64;
    let done = AtomicU64::new(0);
    let tick = |n: usize| {
        let d = done.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
        progress(d, total);
    };
    // Passes 1..N−1 on the elements give the emitter weights of the last passes.
    let groups = prepared.element_groups();
    let history = prepared.element_passes(options.passes - 1, &groups, &mut stats.traversal, &tick);
    // Receivers in Morton order, in groups of 32 neighbours that share a traversal.
    let codes = crate::octree::build::morton_codes(receivers);
    let mut order: Vec<u32> = (0..receivers.len() as u32).collect();
    order.sort_unstable_by_key(|&k| (codes[k as usize], k));
    let sorted = receivers.permuted(&order);
    let rgroups: Vec<(usize, usize)> = (0..sorted.len())
        .step_by(32)
        .map(|a| (a, (a + 32).min(sorted.len())))
        .collect();
    let set = prepared.set();
    let weights_after = |pass: usize| -> Vec<f32> {
        match pass {
            0 => set.area.clone(),
            p => set
                .area
                .iter()
                .zip(&history[p - 1])
                .map(|(a, w)| a * w)
                .collect(),
        }
    };
    let last = history.len();
    let mut finals: Vec<Vec<f32>> = Vec::new();
    let passes_needed = if options.passes >= 2 && options.combine == PassCombine::MeanOfLastTwo {
        vec![last - 1, last]
    } else {
        vec![last]
    };
    for p in passes_needed {
        let mut occ = vec![0.0f64; sorted.len()];
        stats.traversal +=
            prepared.occlusion(&sorted, &rgroups, &weights_after(p), &mut occ, &tick);
        finals.push(occ.iter().map(|&o| (1.0 - o).max(0.0) as f32).collect());
    }
    let mut sorted_access = finals.pop().unwrap_or_default();
    if let Some(prev) = finals.pop() {
        for (a, p) in sorted_access.iter_mut().zip(prev) {
            *a = 0.5 * (*a + p);
        }
    }
    let mut out = vec![0.0f32; receivers.len()];
    for (k, &r) in order.iter().enumerate() {
        out[r as usize] = sorted_access[k];
    }
    stats.solve_seconds = t.elapsed().as_secs_f64();
    Ok((out, stats))
}

/// The cutoff distance in mesh units for a scene of length `scene_length`, checked positive
/// and finite (`None` for no cutoff).
fn cutoff(range: Range, scene_length: f64) -> Result<Option<f64>, BakeError> {
    match range.distance(scene_length) {
        Some(r) if !(r > 0.0 && r.is_finite()) => Err(BakeError::InvalidOption(format!(
            "range {r} must be a positive distance"
        ))),
        r => Ok(r),
    }
}

/// The result of a multi-pass history (see [`PassCombine`]).
fn combine(history: &[Vec<f32>], options: &BakeOptions) -> Vec<f32> {
    let n = history.len();
    let last = history[n - 1].clone();
    if n >= 2 && options.combine == PassCombine::MeanOfLastTwo {
        last.iter()
            .zip(&history[n - 2])
            .map(|(a, b)| 0.5 * (a + b))
            .collect()
    } else {
        last
    }
}

/// Validated options, the octree (if any) and the emitter sets, ready to solve.
struct Prepared<'a> {
    /// The input elements, kept only for brute force (the octree holds its own reordered copy).
    elements: Cow<'a, Elements>,
    tree: Option<Octree>,
    /// Emitters with reversed normals (back-face and two-sided conventions).
    reversed: Option<Elements>,
    options: BakeOptions,
    culling: Culling,
    stats: BakeStats,
}

impl<'a> Prepared<'a> {
    fn new(elements: Cow<'a, Elements>, options: &BakeOptions) -> Result<Prepared<'a>, BakeError> {
        if options.leaf_size == 0 {
            return Err(BakeError::InvalidOption(
                "leaf size must be at least 1".into(),
            ));
        }
        if options.passes == 0 {
            return Err(BakeError::InvalidOption("passes must be at least 1".into()));
        }
        if !(options.theta >= 0.0 && options.theta.is_finite()) {
            return Err(BakeError::InvalidOption(
                "theta must be a finite number ≥ 0".into(),
            ));
        }
        if elements.is_empty() {
            return Err(BakeError::NoElements);
        }
        let scene_length = elements.scale;
        let range = cutoff(options.range, scene_length)?;
        // The cutoff in the normalized frame (positions divided by L).
        let range2 = range.map_or(f32::INFINITY, |r| ((r / scene_length) as f32).powi(2));
        let t = Instant::now();
        if matches!(options.method, Method::Rays | Method::PointBased) {
            return Err(BakeError::InvalidOption(format!(
                "the {} method needs the mesh's triangles: use bake() or bake_with_progress()",
                options.method
            )));
        }
        let element_count = elements.len();
        // Owned elements are reordered into the octree in place; borrowed ones are copied.
        let (elements, tree) = match (options.method, elements) {
            (Method::Brute, e) => (e, None),
            (_, Cow::Owned(e)) => (
                Cow::Owned(Elements::default()),
                Some(Octree::build_owned(e, options.leaf_size)),
            ),
            (_, Cow::Borrowed(e)) => (Cow::Borrowed(e), Some(Octree::build(e, options.leaf_size))),
        };
        let build_seconds = t.elapsed().as_secs_f64();
        let set: &Elements = tree.as_ref().map_or(&elements, |t| &t.elements);
        let reversed = match options.emitter_side {
            EmitterSide::Front => None,
            EmitterSide::Back | EmitterSide::Both => Some(set.with_reversed_normals()),
        };
        Ok(Prepared {
            elements,
            tree,
            reversed,
            options: *options,
            culling: Culling {
                range2,
                hemisphere_test: options.hemisphere_test,
            },
            stats: BakeStats {
                elements: element_count,
                range,
                scene_length,
                build_seconds,
                ..BakeStats::default()
            },
        })
    }

    /// The emitters in solve order (the octree's Morton order, or input order for brute).
    fn set(&self) -> &Elements {
        self.tree.as_ref().map_or(&self.elements, |t| &t.elements)
    }

    /// Receiver groups when the elements themselves are the receivers.
    fn element_groups(&self) -> Vec<(usize, usize)> {
        let n = self.set().len();
        match (&self.tree, self.options.grouping) {
            (Some(tree), Grouping::PerLeaf) => tree
                .leaves()
                .map(|i| {
                    let r = tree.nodes[i].elements();
                    (r.start, r.end)
                })
                .collect(),
            (Some(_), Grouping::PerReceiver) => (0..n).map(|k| (k, k + 1)).collect(),
            (Some(tree), Grouping::PerNode(max)) => {
                let mut groups = Vec::new();
                let mut i = 0;
                while i < tree.nodes.len() {
                    let node = &tree.nodes[i];
                    if node.count <= max.max(1) || node.is_leaf() {
                        groups.push((node.first as usize, (node.first + node.count) as usize));
                        i = node.skip as usize;
                    } else {
                        i += 1;
                    }
                }
                groups
            }
            (None, _) => (0..n).step_by(64).map(|a| (a, (a + 64).min(n))).collect(),
        }
    }

    /// `passes` passes over the elements; the accessibility after each, in solve order.
    fn element_passes(
        &self,
        passes: u32,
        groups: &[(usize, usize)],
        stats: &mut TraversalStats,
        tick: &(dyn Fn(usize) + Sync),
    ) -> Vec<Vec<f32>> {
        let set = self.set();
        let mut history: Vec<Vec<f32>> = Vec::new();
        // The first pass weights emitters by their areas as they are: borrowed, so a one-pass
        // bake holds no copy (4 bytes per element off the solve's peak).
        let mut weighted_area: Cow<'_, [f32]> = Cow::Borrowed(&set.area);
        for pass in 0..passes {
            let mut occlusion = vec![0.0f64; set.len()];
            *stats += self.occlusion(set, groups, &weighted_area, &mut occlusion, tick);
            let access: Vec<f32> = occlusion
                .iter()
                .map(|&o| (1.0 - o).max(0.0) as f32)
                .collect();
            drop(occlusion);
            if pass + 1 < passes {
                let w = weighted_area.to_mut();
                for (w, (&a, &acc)) in w.iter_mut().zip(set.area.iter().zip(&access)) {
                    *w = a * acc;
                }
            }
            history.push(access);
        }
        history
    }

    /// Occlusion of `receivers` (partitioned into `groups` of neighbours, in order) from all
    /// emitters with the given weighted areas, added into `out`.
    fn occlusion(
        &self,
        receivers: &Elements,
        groups: &[(usize, usize)],
        weighted_area: &[f32],
        out: &mut [f64],
        tick: &(dyn Fn(usize) + Sync),
    ) -> TraversalStats {
        let set = self.set();
        let sides: Vec<(&Elements, bool)> = match (self.options.emitter_side, &self.reversed) {
            (EmitterSide::Back, Some(r)) => vec![(r, true)],
            (EmitterSide::Both, Some(r)) => vec![(set, false), (r, true)],
            _ => vec![(set, false)],
        };
        let aggregates = match (&self.tree, self.options.method) {
            (Some(tree), Method::Hierarchy) => {
                let weights: Vec<f32> = weighted_area
                    .iter()
                    .zip(&set.area)
                    .map(|(&w, &a)| if a > 0.0 { w / a } else { 1.0 })
                    .collect();
                Some(Aggregates::build(tree, Some(&weights)))
            }
            _ => None,
        };
        let mut stats = TraversalStats::default();
        for (side, reversed) in sides {
            let emitters = kernel::Emitters {
                elements: side,
                weighted_area,
            };
            let flipped = aggregates
                .as_ref()
                .filter(|_| reversed)
                .map(|a| a.reversed());
            let hierarchy = flipped
                .as_ref()
                .or(aggregates.as_ref())
                .map(|aggregates| Hierarchy {
                    aggregates,
                    theta: self.options.theta,
                });
            stats += match &self.tree {
                Some(tree) => solve_octree(
                    tree,
                    receivers,
                    groups,
                    emitters,
                    hierarchy,
                    self.culling,
                    self.options.kernel,
                    out,
                    tick,
                ),
                None => solve_brute(
                    receivers,
                    groups,
                    emitters,
                    self.culling.range2,
                    self.options.kernel,
                    out,
                    tick,
                ),
            };
        }
        stats
    }
}

/// Splits `out` into one disjoint slice per group (groups partition `0..out.len()` in order).
fn split_by_groups<'o>(out: &'o mut [f64], groups: &[(usize, usize)]) -> Vec<&'o mut [f64]> {
    let mut slices = Vec::with_capacity(groups.len());
    let mut rest = out;
    for &(first, end) in groups {
        debug_assert!(end >= first);
        let (head, tail) = rest.split_at_mut(end - first);
        slices.push(head);
        rest = tail;
    }
    slices
}

/// Brute force: each group of receivers against all emitters, in chunks.
#[allow(clippy::too_many_arguments)]
fn solve_brute(
    receivers: &Elements,
    groups: &[(usize, usize)],
    emitters: kernel::Emitters<'_>,
    range2: f32,
    kernel: Kernel,
    out: &mut [f64],
    tick: &(dyn Fn(usize) + Sync),
) -> TraversalStats {
    const CHUNK: usize = 256;
    let n = emitters.elements.len();
    let spans: Vec<(u32, u32)> = (0..n)
        .step_by(CHUNK)
        .map(|s| (s as u32, (s + CHUNK).min(n) as u32))
        .collect();
    let slices = split_by_groups(out, groups);
    groups
        .par_iter()
        .zip(slices.into_par_iter())
        .for_each(|(&(first, end), out)| {
            accumulate(kernel, receivers, first..end, emitters, &spans, range2, out);
            tick(end - first);
        });
    TraversalStats {
        pairs_evaluated: receivers.len() as u64 * n as u64,
        ..TraversalStats::default()
    }
}

/// The hierarchy's extra inputs: node aggregates and the opening angle.
#[derive(Clone, Copy)]
struct Hierarchy<'a> {
    aggregates: &'a Aggregates,
    theta: f32,
}

/// Per-thread scratch: emitter spans, accepted aggregates and their gathered disks.
#[derive(Default)]
struct Scratch {
    spans: Vec<(u32, u32)>,
    nodes: Vec<u32>,
    disks: Elements,
    disk_weighted_area: Vec<f32>,
}

/// The octree: each receiver group gathers its emitter spans once, then runs the kernel.
/// With a hierarchy, accepted node aggregates are gathered into a small disk list and run
/// through the same kernel.
#[allow(clippy::too_many_arguments)]
fn solve_octree(
    tree: &Octree,
    receivers: &Elements,
    groups: &[(usize, usize)],
    emitters: kernel::Emitters<'_>,
    hierarchy: Option<Hierarchy<'_>>,
    culling: Culling,
    kernel: Kernel,
    out: &mut [f64],
    tick: &(dyn Fn(usize) + Sync),
) -> TraversalStats {
    let slices = split_by_groups(out, groups);
    groups
        .par_iter()
        .zip(slices.into_par_iter())
        .map_init(Scratch::default, |scratch, (&(first, end), out)| {
            let mut stats = TraversalStats::default();
            let group = ReceiverGroup::new(receivers, first, end);
            match hierarchy {
                None => tree.gather_spans(&group, culling, &mut scratch.spans, &mut stats),
                Some(h) => {
                    tree.gather_hierarchy(
                        &group,
                        culling,
                        h.theta,
                        &mut scratch.spans,
                        &mut scratch.nodes,
                        &mut stats,
                    );
                    h.aggregates.gather(
                        &scratch.nodes,
                        &mut scratch.disks,
                        &mut scratch.disk_weighted_area,
                    );
                    let disks = kernel::Emitters {
                        elements: &scratch.disks,
                        weighted_area: &scratch.disk_weighted_area,
                    };
                    let all = [(0u32, scratch.nodes.len() as u32)];
                    accumulate(
                        kernel,
                        receivers,
                        first..end,
                        disks,
                        &all,
                        culling.range2,
                        out,
                    );
                }
            }
            accumulate(
                kernel,
                receivers,
                first..end,
                emitters,
                &scratch.spans,
                culling.range2,
                out,
            );
            tick(end - first);
            stats
        })
        .reduce(TraversalStats::default, |mut a, b| {
            a += b;
            a
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_parses_every_documented_form() {
        assert_eq!("inf".parse::<Range>().unwrap(), Range::Infinite);
        assert_eq!(
            "L/12".parse::<Range>().unwrap(),
            Range::Relative(1.0 / 12.0)
        );
        assert_eq!("0.25L".parse::<Range>().unwrap(), Range::Relative(0.25));
        assert_eq!("2.5".parse::<Range>().unwrap(), Range::Absolute(2.5));
        for bad in ["", "L/0", "L/-3", "-1", "0", "abc", "L/x", "nanL"] {
            assert!(bad.parse::<Range>().is_err(), "{bad:?} parsed");
        }
        assert_eq!(Range::PAPER.to_string(), "L/12");
        assert_eq!(Range::Relative(0.3).to_string(), "0.3L");
        assert_eq!(Range::Relative(0.1).distance(5.0), Some(0.5));
    }
}
