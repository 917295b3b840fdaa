//! Disk sums: per-element accessibility from surface elements, the paper's family of methods.
//!
//! - [`Sum::Brute`]: every receiver against every emitter (optionally within a range).
//! - [`Sum::Octree`]: the paper's method (Wassenius, "Accelerated Ambient Occlusion Using
//!   Spatial Subdivision Structures", §3); the same sum, with the octree skipping exactly the
//!   emitters that contribute nothing (beyond the range, or behind the receiver's tangent plane).
//! - [`Sum::Hierarchy`]: the octree with a representative disk per node, used instead of opening
//!   a node that is small as seen from the receivers (O(n log n) at unlimited range,
//!   approximate).
//!
//! Occlusion of receiver i = Σ_{j≠i} F(i, j) (eq. 1, see [`form_factor`]); accessibility =
//! max(0, 1 − occlusion). With several passes (Bunnell's correction for over-shadowing, GPU
//! Gems 2 ch. 14), pass k weights each emitter by its accessibility from pass k − 1.
//!
//! Stages, a file each: [`form_factor`] (eq. 1, the scalar oracle), [`kernel`] (a block of
//! receivers against spans of emitters, scalar), [`simd`] (the same kernel in SIMD lanes,
//! bit-identical), `passes` (the pass engine), `brute` and `octree` (the two ways of finding
//! each group's emitters).
//!
//! Every receiver is computed independently in a fixed order, so results are bit-identical for
//! any number of threads. The options come validated from [`bake`](mod@crate::bake), which picks this
//! module for the disk methods.

mod brute;
mod estimate;
pub mod form_factor;
pub mod kernel;
mod octree;
mod passes;
pub mod simd;

use crate::element::Elements;
use crate::octree::traverse::TraversalStats;
use std::fmt;
use std::str::FromStr;

pub use passes::{solve, solve_bent, solve_receivers, solve_receivers_bent, solve_subset};

/// Which disk sum runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sum {
    /// All pairs.
    Brute,
    /// The paper's octree with range and hemisphere tests.
    Octree,
    /// The octree with representative disks (see [`DiskOptions::theta`]).
    Hierarchy,
}

/// How receivers share octree traversals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum EmitterSide {
    /// cosθE = max(0, n_e·(p_r − p_e)): only an emitter's front face shadows (eq. 1 as written).
    Front,
    /// cosθE = max(0, n_e·(p_e − p_r)): only the back face shadows (Bunnell's shader code). From
    /// outside a closed mesh lines of sight cross front and back faces in pairs, so each occluder
    /// counts once; a single-sided sheet facing the receiver casts nothing.
    Back,
    /// cosθE = |n_e·(p_r − p_e)|/r: both faces shadow.
    #[cfg_attr(feature = "clap", value(alias = "abs"))]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PassCombine {
    /// The last pass's accessibility.
    Last,
    /// The mean of the last two passes (Bunnell: pass 1 over-shadows, pass 2 under-shadows).
    #[cfg_attr(feature = "clap", value(name = "mean"))]
    MeanOfLastTwo,
}

/// Which implementation of the group kernel runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// The best SIMD level of this CPU, chosen at run time (`crate::cpu::Level::best`).
    Simd,
    /// `kernel::accumulate_scalar` of `kernel::Occlusion`, the oracle.
    Scalar,
}

/// Runs the chosen kernel into `out` and, with `bent`, the bent-normal sums
/// ([`kernel::BentSum`]) over the same receivers and spans into it.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn accumulate(
    kernel: Kernel,
    receivers: &Elements,
    range: std::ops::Range<usize>,
    emitters: kernel::Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
    bent: Option<&mut [[f64; 3]]>,
) {
    if let Some(bent) = bent {
        use kernel::{accumulate_scalar, BentSum};
        accumulate_scalar::<BentSum>(receivers, range.clone(), emitters, spans, range2, bent);
    }
    match kernel {
        Kernel::Simd => simd::accumulate(receivers, range, emitters, spans, range2, out),
        Kernel::Scalar => kernel::accumulate_scalar::<kernel::Occlusion>(
            receivers, range, emitters, spans, range2, out,
        ),
    }
}

/// The knobs of the disk sums, listed once for every struct that carries them
/// ([`DiskOptions`], [`crate::bake::BakeOptions`], [`crate::tiles::OptionsRecord`]), so that
/// a knob added here is in all three, in the same place:
///
/// - `disk_knobs! { #[attrs] pub struct Name { fields before } { fields after } }` declares
///   the struct with the knobs (as `pub` fields) between the two groups of fields;
/// - `disk_knobs!(Name { fields } knobs of source)` is a literal of `Name` with `fields` and
///   the knobs copied from `source` (a value of any struct declared with them).
macro_rules! disk_knobs {
    // The list itself, handed to the arm `@$then` after `$args`.
    (@list $then:ident $args:tt) => {
        $crate::solver::disk_knobs! { @$then $args
            /// Octree leaf capacity (≥ 1; the paper uses 10).
            leaf_size: usize,
            /// The paper's hemisphere test (eq. 2); it never changes results, only time.
            hemisphere_test: bool,
            /// How receivers share octree traversals.
            grouping: $crate::solver::Grouping,
            /// Number of passes (≥ 1; 1 = the paper; ≥ 2 = Bunnell's multi-pass correction).
            passes: u32,
            /// With ≥ 2 passes: what the result is.
            combine: $crate::solver::PassCombine,
            /// Which face of an emitter shadows.
            emitter_side: $crate::solver::EmitterSide,
        }
    };
    (@declare {
        $(#[$meta:meta])* $vis:vis struct $name:ident { $($before:tt)* } { $($after:tt)* }
    } $($(#[$doc:meta])* $knob:ident: $ty:ty,)*) => {
        $(#[$meta])*
        $vis struct $name {
            $($before)*
            $($(#[$doc])* pub $knob: $ty,)*
            $($after)*
        }
    };
    (@literal { $name:ident { $($fields:tt)* } $source:expr } $($(#[$doc:meta])* $knob:ident: $ty:ty,)*) => {
        $name { $($fields)* $($knob: $source.$knob,)* }
    };
    ($(#[$meta:meta])* $vis:vis struct $name:ident { $($before:tt)* } { $($after:tt)* }) => {
        $crate::solver::disk_knobs! {
            @list declare { $(#[$meta])* $vis struct $name { $($before)* } { $($after)* } }
        }
    };
    ($name:ident { $($fields:tt)* } knobs of $source:expr) => {
        $crate::solver::disk_knobs! { @list literal { $name { $($fields)* } $source } }
    };
}
pub(crate) use disk_knobs;

disk_knobs! {
    /// Everything that decides a disk sum's result and cost (validated by [`bake`](mod@crate::bake)).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct DiskOptions {
        pub sum: Sum,
        /// The cutoff in mesh units (positive and finite), or `None` for no cutoff.
        pub range: Option<f64>,
    } {
        /// Hierarchy only: the opening angle (finite, ≥ 0; 0 = exact).
        pub theta: f32,
        pub kernel: Kernel,
    }
}

/// Counts and timings of a disk sum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiskStats {
    pub traversal: TraversalStats,
    pub build_seconds: f64,
    pub solve_seconds: f64,
}

/// Splits `out` into one disjoint slice per group (groups partition `0..out.len()` in order).
pub(crate) fn split_by_groups<'o, T>(
    out: &'o mut [T],
    groups: &[(usize, usize)],
) -> Vec<&'o mut [T]> {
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

/// One sum over receiver groups (by brute force or through the octree): the receivers and
/// their groups, the emitters, the kernel, where the sums go (`out`, and `bent` where bent
/// normals are asked for) and the progress tick, told each finished group `(first, end)`
/// (`tick(first, first)` only asks whether to go on).
pub(crate) struct GroupSums<'a> {
    pub(crate) receivers: &'a Elements,
    pub(crate) groups: &'a [(usize, usize)],
    pub(crate) emitters: kernel::Emitters<'a>,
    pub(crate) kernel: Kernel,
    pub(crate) out: &'a mut [f64],
    pub(crate) bent: Option<&'a mut [[f64; 3]]>,
    pub(crate) tick: &'a (dyn Fn(usize, usize) -> bool + Sync),
}

impl GroupSums<'_> {
    /// Runs `each(scratch, receivers, out, bent)` on every receiver group in parallel, with a
    /// per-thread scratch from `init` and the group's slices of the sums; progress is ticked
    /// per group, and a cancelled run skips the groups not yet begun. The sum of the groups'
    /// counts.
    fn run<T: Send>(
        self,
        init: impl Fn() -> T + Sync + Send,
        each: impl Fn(
                &mut T,
                std::ops::Range<usize>,
                &mut [f64],
                Option<&mut [[f64; 3]]>,
            ) -> TraversalStats
            + Sync
            + Send,
    ) -> TraversalStats {
        use rayon::prelude::*;
        let tick = self.tick;
        self.groups
            .par_iter()
            .zip(group_slices(self.out, self.bent, self.groups))
            .map_init(init, |scratch, (&(first, end), (out, bent))| {
                // `tick(first, first)` only asks whether to go on.
                if !tick(first, first) {
                    return TraversalStats::default();
                }
                let stats = each(scratch, first..end, out, bent);
                tick(first, end);
                stats
            })
            .reduce(TraversalStats::default, |mut a, b| {
                a += b;
                a
            })
    }
}

/// A group's part of the occlusion sums and, where asked for, of the bent-normal sums.
pub(crate) type GroupSlices<'o> = (&'o mut [f64], Option<&'o mut [[f64; 3]]>);

/// Each group's slices of the occlusion sums and, where asked for, of the bent-normal sums
/// (`None` for every group without them), split as [`split_by_groups`] splits.
pub(crate) fn group_slices<'o>(
    out: &'o mut [f64],
    bent: Option<&'o mut [[f64; 3]]>,
    groups: &[(usize, usize)],
) -> Vec<GroupSlices<'o>> {
    let bent: Vec<Option<&mut [[f64; 3]]>> = match bent {
        Some(b) => split_by_groups(b, groups).into_iter().map(Some).collect(),
        None => groups.iter().map(|_| None).collect(),
    };
    split_by_groups(out, groups).into_iter().zip(bent).collect()
}
