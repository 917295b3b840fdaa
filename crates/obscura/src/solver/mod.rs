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
use crate::octree::traverse::{Culling, ReceiverGroup, TraversalStats};
use crate::octree::Octree;
use rayon::prelude::*;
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
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "brute" => Ok(Method::Brute),
            "octree" => Ok(Method::Octree),
            _ => Err(format!("unknown method {s:?} (expected octree or brute)")),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::Brute => "brute",
            Method::Octree => "octree",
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
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            method: Method::Octree,
            range: Range::PAPER,
            leaf_size: 10,
            hemisphere_test: true,
            grouping: Grouping::PerLeaf,
            passes: 1,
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
    bake_elements(&elements, options, progress)
}

/// Bakes prepared elements; values come back in input-vertex order.
pub fn bake_elements(
    elements: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<BakeResult, BakeError> {
    if options.leaf_size == 0 {
        return Err(BakeError::InvalidOption(
            "leaf size must be at least 1".into(),
        ));
    }
    if options.passes == 0 {
        return Err(BakeError::InvalidOption("passes must be at least 1".into()));
    }
    if elements.is_empty() {
        return Err(BakeError::NoElements);
    }
    let scene_length = elements.scale;
    let range = options.range.distance(scene_length);
    if let Some(r) = range {
        if !(r > 0.0 && r.is_finite()) {
            return Err(BakeError::InvalidOption(format!(
                "range {r} must be a positive distance"
            )));
        }
    }
    // The cutoff in the normalized frame (positions divided by L).
    let range2 = range.map_or(f32::INFINITY, |r| ((r / scene_length) as f32).powi(2));
    let culling = Culling {
        range2,
        hemisphere_test: options.hemisphere_test,
    };

    let mut stats = BakeStats {
        elements: elements.len(),
        range,
        scene_length,
        ..BakeStats::default()
    };
    let t = Instant::now();
    let tree = match options.method {
        Method::Octree => Some(Octree::build(elements, options.leaf_size)),
        Method::Brute => None,
    };
    stats.build_seconds = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let set = tree.as_ref().map_or(elements, |t| &t.elements);
    let total = set.len() as u64 * options.passes as u64;
    let done = AtomicU64::new(0);
    let mut weighted_area = set.area.clone();
    let mut access = vec![0.0f32; set.len()];
    for pass in 0..options.passes {
        let emitters = kernel::Emitters {
            elements: set,
            weighted_area: &weighted_area,
        };
        let tick = |n: usize| {
            let d = done.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
            progress(d, total);
        };
        let (occlusion, pass_stats) = match &tree {
            Some(tree) => solve_octree(tree, emitters, culling, options.grouping, &tick),
            None => solve_brute(set, emitters, range2, &tick),
        };
        if pass == 0 {
            stats.traversal = pass_stats;
        } else {
            stats.traversal += pass_stats;
        }
        access = occlusion
            .iter()
            .map(|&o| (1.0 - o).max(0.0) as f32)
            .collect();
        if pass + 1 < options.passes {
            for (w, (&a, &acc)) in weighted_area.iter_mut().zip(set.area.iter().zip(&access)) {
                *w = a * acc;
            }
        }
    }
    stats.solve_seconds = t.elapsed().as_secs_f64();
    Ok(BakeResult {
        accessibility: set.scatter(&access),
        stats,
    })
}

/// Brute force: blocks of receivers against all emitters, in chunks.
fn solve_brute(
    set: &Elements,
    emitters: kernel::Emitters<'_>,
    range2: f32,
    tick: &(dyn Fn(usize) + Sync),
) -> (Vec<f64>, TraversalStats) {
    const BLOCK: usize = 16;
    const CHUNK: usize = 256;
    let n = set.len();
    let spans: Vec<(u32, u32)> = (0..n)
        .step_by(CHUNK)
        .map(|s| (s as u32, (s + CHUNK).min(n) as u32))
        .collect();
    let mut occlusion = vec![0.0f64; n];
    occlusion
        .par_chunks_mut(BLOCK)
        .enumerate()
        .for_each(|(b, out)| {
            let first = b * BLOCK;
            kernel::accumulate_scalar(set, first..first + out.len(), emitters, &spans, range2, out);
            tick(out.len());
        });
    let stats = TraversalStats {
        pairs_evaluated: n as u64 * n as u64,
        ..TraversalStats::default()
    };
    (occlusion, stats)
}

/// The octree: each receiver group gathers its emitter spans once, then runs the kernel.
fn solve_octree(
    tree: &Octree,
    emitters: kernel::Emitters<'_>,
    culling: Culling,
    grouping: Grouping,
    tick: &(dyn Fn(usize) + Sync),
) -> (Vec<f64>, TraversalStats) {
    let set = &tree.elements;
    let n = set.len();
    let groups: Vec<(usize, usize)> = match grouping {
        Grouping::PerLeaf => tree
            .leaves()
            .map(|i| {
                let r = tree.nodes[i].elements();
                (r.start, r.end)
            })
            .collect(),
        Grouping::PerReceiver => (0..n).map(|k| (k, k + 1)).collect(),
    };
    // Split the output into one disjoint slice per group (groups partition 0..n in order).
    let mut occlusion = vec![0.0f64; n];
    let mut slices: Vec<&mut [f64]> = Vec::with_capacity(groups.len());
    let mut rest: &mut [f64] = &mut occlusion;
    for &(first, end) in &groups {
        let (head, tail) = rest.split_at_mut(end - first);
        slices.push(head);
        rest = tail;
    }
    let stats = groups
        .par_iter()
        .zip(slices.into_par_iter())
        .map_init(Vec::new, |spans, (&(first, end), out)| {
            let mut stats = TraversalStats::default();
            let group = ReceiverGroup::new(set, first, end);
            tree.gather_spans(&group, culling, spans, &mut stats);
            kernel::accumulate_scalar(set, first..end, emitters, spans, culling.range2, out);
            tick(end - first);
            stats
        })
        .reduce(TraversalStats::default, |mut a, b| {
            a += b;
            a
        });
    (occlusion, stats)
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
