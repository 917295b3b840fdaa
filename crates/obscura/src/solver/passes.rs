//! The pass engine: one or more passes of the chosen sum over the receivers (Bunnell's
//! multi-pass correction: pass k weights each emitter by its accessibility from pass k − 1),
//! combined as the options say.

use super::estimate::{units, Work};
use super::{
    brute, kernel, octree, DiskOptions, DiskStats, EmitterSide, GroupSums, Grouping, PassCombine,
    Sum,
};
use crate::element::Elements;
use crate::octree::aggregate::Aggregates;
use crate::octree::traverse::{Culling, TraversalStats};
use crate::octree::Octree;
use crate::progress::Progress;
use std::borrow::Cow;
use std::time::Instant;

/// The accessibility of every element as a receiver, scattered to input-vertex order (NaN where
/// a vertex has no element; see [`Elements::scatter`]), and stats. Owned elements are reordered
/// into the octree in place (no copy). Runs on the current rayon pool; `progress(done, total)`
/// counts the work of all passes: with a finite range under the octree, the estimated pairs
/// of the receivers done (`Work`), else receiver evaluations.
pub fn solve(
    elements: Cow<'_, Elements>,
    options: &DiskOptions,
    progress: Progress<'_>,
) -> (Vec<f32>, DiskStats) {
    let (access, _, stats) = solve_with(elements, options, false, progress);
    (access, stats)
}

/// [`solve`], and every element's bent normal after Bunnell (GPU Gems 2 ch. 14): `n − Σ F·d̂`
/// over the emitters of the last pass (each form factor `F` with that pass's emitter weights,
/// `d̂` the unit direction to the emitter), normalized; the normal itself where the sum leaves
/// no length. Approximate as the disk sums are (no visibility: hidden emitters pull too), and
/// the unoccluded hemisphere's own mean is `⅔·n`, not `n`. Both in input-vertex order (NaN
/// where a vertex has no element). The accessibility is bit-identical to [`solve`]'s: the
/// bent sums run beside the AO kernel ([`kernel::BentSum`]).
pub fn solve_bent(
    elements: Cow<'_, Elements>,
    options: &DiskOptions,
    progress: Progress<'_>,
) -> (Vec<f32>, Vec<[f32; 3]>, DiskStats) {
    solve_with(elements, options, true, progress)
}

/// [`solve`]; with `bent`, the bent normals too (else an empty vector).
fn solve_with(
    elements: Cow<'_, Elements>,
    options: &DiskOptions,
    bent: bool,
    progress: Progress<'_>,
) -> (Vec<f32>, Vec<[f32; 3]>, DiskStats) {
    let prepared = Prepared::new(elements, options);
    let set = prepared.set();
    let t = Instant::now();
    let groups = prepared.element_groups();
    let total = prepared.work(set) * options.passes as u64;
    let tally = crate::progress::Tally::new(progress, total);
    let tick = |n: usize| tally.tick(n);
    let mut stats = prepared.stats;
    let mut sums = if bent {
        vec![[0.0f64; 3]; set.len()]
    } else {
        Vec::new()
    };
    let history = prepared.element_passes(
        options.passes,
        &groups,
        &mut stats.traversal,
        bent.then_some(sums.as_mut_slice()),
        &tick,
    );
    let access = combine(&history, options);
    let normals: Vec<[f32; 3]> = sums
        .iter()
        .enumerate()
        .map(|(k, &s)| bent_normal(set.get(k).normal, s))
        .collect();
    stats.solve_seconds = t.elapsed().as_secs_f64();
    let normals = if bent {
        set.scatter3(&normals)
    } else {
        Vec::new()
    };
    (set.scatter(&access), normals, stats)
}

/// [`solve`] for some of the receivers only: the value of every element whose input vertex is
/// `wanted`, bit-identical to its value in [`solve`] (NaN for the other vertices, or their
/// value where they share a receiver group with a wanted one).
///
/// The octree (or brute-force order), the receiver groups and passes 1..N−1 are those of
/// [`solve`] over every element: pass N's emitter weights need the earlier passes of every
/// emitter in range, so only the last pass is limited, to the groups that hold a wanted
/// receiver. A group is computed whole (its traversal depends on all of its receivers), from a
/// copy of its receivers: each group's sums depend only on the group and the emitters, never on
/// the other groups (the property that makes [`solve`] independent of the thread count).
pub fn solve_subset(
    elements: Cow<'_, Elements>,
    options: &DiskOptions,
    wanted: &[bool],
    progress: Progress<'_>,
) -> (Vec<f32>, DiskStats) {
    let prepared = Prepared::new(elements, options);
    let set = prepared.set();
    debug_assert_eq!(wanted.len(), set.vertex_count);
    let t = Instant::now();
    let groups = prepared.element_groups();
    let chosen: Vec<(usize, usize)> = groups
        .iter()
        .copied()
        .filter(|&(a, b)| set.vertex[a..b].iter().any(|&v| wanted[v as usize]))
        .collect();
    let order: Vec<u32> = chosen
        .iter()
        .flat_map(|&(a, b)| a as u32..b as u32)
        .collect();
    let receivers = set.permuted(&order);
    let total = prepared.work(set) * (options.passes as u64 - 1) + prepared.work(&receivers);
    let tally = crate::progress::Tally::new(progress, total);
    let tick = |n: usize| tally.tick(n);
    let mut stats = prepared.stats;
    let history = prepared.earlier_passes(&groups, &mut stats.traversal, &tick);
    // The last pass's weights, computed as `element_passes` computes them.
    let weights: Cow<'_, [f32]> = match history.last() {
        None => Cow::Borrowed(&set.area),
        Some(prev) => Cow::Owned(
            set.area
                .iter()
                .zip(prev)
                .map(|(&a, &acc)| a * acc)
                .collect(),
        ),
    };
    let mut sub_groups = Vec::with_capacity(chosen.len());
    let mut first = 0;
    for &(a, b) in &chosen {
        sub_groups.push((first, first + (b - a)));
        first += b - a;
    }
    let mut occlusion = vec![0.0f64; receivers.len()];
    stats.traversal += prepared.occlusion(
        &receivers,
        &sub_groups,
        &weights,
        &mut occlusion,
        None,
        &tick,
    );
    let mut access: Vec<f32> = occlusion
        .iter()
        .map(|&o| (1.0 - o).max(0.0) as f32)
        .collect();
    if let (Some(prev), true) = (
        history.last(),
        options.combine == PassCombine::MeanOfLastTwo,
    ) {
        // `combine`'s mean, last pass first.
        for (a, &k) in access.iter_mut().zip(&order) {
            *a = 0.5 * (*a + prev[k as usize]);
        }
    }
    stats.solve_seconds = t.elapsed().as_secs_f64();
    (receivers.scatter(&access), stats)
}

/// The accessibility of arbitrary receiver points (e.g. texels) from the elements of a mesh.
///
/// `receivers` must be in the same normalized frame as `elements` (use
/// [`Elements::receivers_at`]); their `area` is ignored. With several passes, the elements
/// themselves are baked for passes 1..N−1 and pass N weights each emitter by its accessibility
/// from pass N−1, exactly as for vertices. Returns one value per receiver, in their order.
pub fn solve_receivers(
    elements: &Elements,
    receivers: &Elements,
    options: &DiskOptions,
    progress: Progress<'_>,
) -> (Vec<f32>, DiskStats) {
    let (values, _, stats) = receivers_with(elements, receivers, options, false, progress);
    (values, stats)
}

/// [`solve_receivers`], and each receiver's bent normal as [`solve_bent`] computes it (over
/// the last pass's emitters), in receiver order.
pub fn solve_receivers_bent(
    elements: &Elements,
    receivers: &Elements,
    options: &DiskOptions,
    progress: Progress<'_>,
) -> (Vec<f32>, Vec<[f32; 3]>, DiskStats) {
    receivers_with(elements, receivers, options, true, progress)
}

/// [`solve_receivers`]; with `bent`, the bent normals too (else an empty vector).
fn receivers_with(
    elements: &Elements,
    receivers: &Elements,
    options: &DiskOptions,
    bent: bool,
    progress: Progress<'_>,
) -> (Vec<f32>, Vec<[f32; 3]>, DiskStats) {
    let prepared = Prepared::new(Cow::Borrowed(elements), options);
    let t = Instant::now();
    let mut stats = prepared.stats;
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
    // The last pass over the receivers, and the one before it for a mean of the last two.
    let mean_of_two = options.passes >= 2 && options.combine == PassCombine::MeanOfLastTwo;
    let total = prepared.work(set) * (options.passes as u64 - 1)
        + prepared.work(&sorted) * (1 + mean_of_two as u64);
    let tally = crate::progress::Tally::new(progress, total);
    let tick = |n: usize| tally.tick(n);
    // Passes 1..N−1 on the elements give the emitter weights of the last passes.
    let groups = prepared.element_groups();
    let history = prepared.earlier_passes(&groups, &mut stats.traversal, &tick);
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
    let passes_needed = if mean_of_two {
        vec![last - 1, last]
    } else {
        vec![last]
    };
    let mut sums = if bent {
        vec![[0.0f64; 3]; sorted.len()]
    } else {
        Vec::new()
    };
    for p in passes_needed {
        let mut occ = vec![0.0f64; sorted.len()];
        let last_bent = (bent && p == last).then_some(sums.as_mut_slice());
        stats.traversal += prepared.occlusion(
            &sorted,
            &rgroups,
            &weights_after(p),
            &mut occ,
            last_bent,
            &tick,
        );
        finals.push(occ.iter().map(|&o| (1.0 - o).max(0.0) as f32).collect());
    }
    let mut bent_out = if bent {
        vec![[0.0f32; 3]; receivers.len()]
    } else {
        Vec::new()
    };
    for (k, &s) in sums.iter().enumerate() {
        bent_out[order[k] as usize] = bent_normal(sorted.get(k).normal, s);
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
    (out, bent_out, stats)
}

/// Bunnell's bent normal from a receiver's normal `n` and its sum `s = Σ F·d̂`: `n − s`,
/// normalized; `n` itself where that has no length (a receiver with a zero normal keeps it).
fn bent_normal(n: [f32; 3], s: [f64; 3]) -> [f32; 3] {
    crate::rays::unit_or(std::array::from_fn(|a| n[a] as f64 - s[a]), n)
}

/// The result of a multi-pass history (see [`PassCombine`]).
fn combine(history: &[Vec<f32>], options: &DiskOptions) -> Vec<f32> {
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

/// The options, the octree (if any) and the emitter sets, ready to solve.
struct Prepared<'a> {
    /// The input elements, kept only for brute force (the octree holds its own reordered copy).
    elements: Cow<'a, Elements>,
    tree: Option<Octree>,
    /// Emitters with reversed normals (back-face and two-sided conventions).
    reversed: Option<Elements>,
    options: DiskOptions,
    culling: Culling,
    /// The estimated pairs of a receiver, for progress (octree sums with a finite range).
    estimate: Option<Work>,
    stats: DiskStats,
}

impl<'a> Prepared<'a> {
    /// Builds the octree (unless brute force) and the reversed emitters the options need.
    /// Owned elements are reordered into the octree in place; borrowed ones are copied.
    fn new(elements: Cow<'a, Elements>, options: &DiskOptions) -> Prepared<'a> {
        debug_assert!(options.leaf_size >= 1 && options.passes >= 1 && !elements.is_empty());
        let scene_length = elements.scale;
        // The cutoff in the normalized frame (positions divided by L).
        let range2 = options
            .range
            .map_or(f32::INFINITY, |r| ((r / scene_length) as f32).powi(2));
        let t = Instant::now();
        let (elements, tree) = match (options.sum, elements) {
            (Sum::Brute, e) => (e, None),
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
        let estimate = tree.as_ref().and_then(|t| Work::new(&t.elements, range2));
        Prepared {
            elements,
            tree,
            reversed,
            estimate,
            options: *options,
            culling: Culling {
                range2,
                hemisphere_test: options.hemisphere_test,
            },
            stats: DiskStats {
                build_seconds,
                ..DiskStats::default()
            },
        }
    }

    /// The emitters in solve order (the octree's Morton order, or input order for brute).
    fn set(&self) -> &Elements {
        self.tree.as_ref().map_or(&self.elements, |t| &t.elements)
    }

    /// The work of one pass over `receivers` in progress units: their estimated pairs (or
    /// their count) for each emitter side the options sum over.
    fn work(&self, receivers: &Elements) -> u64 {
        let sides = 1 + (self.options.emitter_side == EmitterSide::Both) as u64;
        units(self.estimate.as_ref(), receivers, 0, receivers.len()) * sides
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

    /// Passes 1..N−1 of every element (no bent sums): what the last pass, limited to some
    /// receivers, weighs its emitters by.
    fn earlier_passes(
        &self,
        groups: &[(usize, usize)],
        stats: &mut TraversalStats,
        tick: &(dyn Fn(usize) -> bool + Sync),
    ) -> Vec<Vec<f32>> {
        self.element_passes(self.options.passes - 1, groups, stats, None, tick)
    }

    /// `passes` passes over the elements; the accessibility after each, in solve order.
    fn element_passes(
        &self,
        passes: u32,
        groups: &[(usize, usize)],
        stats: &mut TraversalStats,
        mut bent: Option<&mut [[f64; 3]]>,
        tick: &(dyn Fn(usize) -> bool + Sync),
    ) -> Vec<Vec<f32>> {
        let set = self.set();
        let mut history: Vec<Vec<f32>> = Vec::new();
        // The first pass weights emitters by their areas as they are: borrowed, so a one-pass
        // bake holds no copy (4 bytes per element off the solve's peak).
        let mut weighted_area: Cow<'_, [f32]> = Cow::Borrowed(&set.area);
        for pass in 0..passes {
            let mut occlusion = vec![0.0f64; set.len()];
            // The bent-normal sums of the last pass only (its emitter weights).
            let last_bent = if pass + 1 == passes {
                bent.take()
            } else {
                None
            };
            *stats += self.occlusion(set, groups, &weighted_area, &mut occlusion, last_bent, tick);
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
        mut bent: Option<&mut [[f64; 3]]>,
        tick: &(dyn Fn(usize) -> bool + Sync),
    ) -> TraversalStats {
        let set = self.set();
        let sides: Vec<(&Elements, bool)> = match (self.options.emitter_side, &self.reversed) {
            (EmitterSide::Back, Some(r)) => vec![(r, true)],
            (EmitterSide::Both, Some(r)) => vec![(set, false), (r, true)],
            _ => vec![(set, false)],
        };
        let aggregates = match (&self.tree, self.options.sum) {
            (Some(tree), Sum::Hierarchy) => {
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
        // A finished group reports its work in progress units.
        let ranged = |first: usize, end: usize| {
            tick(units(self.estimate.as_ref(), receivers, first, end) as usize)
        };
        for (side, reversed) in sides {
            let emitters = kernel::Emitters {
                elements: side,
                weighted_area,
            };
            let flipped = aggregates
                .as_ref()
                .filter(|_| reversed)
                .map(|a| a.reversed());
            let hierarchy =
                flipped
                    .as_ref()
                    .or(aggregates.as_ref())
                    .map(|aggregates| octree::Hierarchy {
                        aggregates,
                        theta: self.options.theta,
                    });
            let sums = GroupSums {
                receivers,
                groups,
                emitters,
                kernel: self.options.kernel,
                out,
                bent: bent.as_deref_mut(),
                tick: &ranged,
            };
            stats += match &self.tree {
                Some(tree) => octree::solve_octree(tree, sums, hierarchy, self.culling),
                None => brute::solve_brute(sums, self.culling.range2),
            };
        }
        stats
    }
}
