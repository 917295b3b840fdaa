//! Brute force: each group of receivers against every emitter (the reference for the octree).

use super::{accumulate, GroupSums};
use crate::octree::traverse::TraversalStats;

/// Brute force: each group of receivers against all emitters, in chunks, with squared cutoff
/// `range2`.
pub(super) fn solve_brute(sums: GroupSums<'_>, range2: f32) -> TraversalStats {
    const CHUNK: usize = 256;
    let (kernel, receivers, emitters) = (sums.kernel, sums.receivers, sums.emitters);
    let n = emitters.elements.len();
    let spans: Vec<(u32, u32)> = (0..n)
        .step_by(CHUNK)
        .map(|s| (s as u32, (s + CHUNK).min(n) as u32))
        .collect();
    sums.run(
        || (),
        |_, group, out, bent| {
            accumulate(
                kernel, receivers, group, emitters, &spans, range2, out, bent,
            );
            TraversalStats::default()
        },
    );
    TraversalStats {
        pairs_evaluated: receivers.len() as u64 * n as u64,
        ..TraversalStats::default()
    }
}
