//! Brute force: each group of receivers against every emitter (the reference for the octree).

use super::{accumulate, bent_by_groups, kernel, split_by_groups, Kernel};
use crate::element::Elements;
use crate::octree::traverse::TraversalStats;
use rayon::prelude::*;

/// Brute force: each group of receivers against all emitters, in chunks.
#[allow(clippy::too_many_arguments)]
pub(super) fn solve_brute(
    receivers: &Elements,
    groups: &[(usize, usize)],
    emitters: kernel::Emitters<'_>,
    range2: f32,
    kernel: Kernel,
    out: &mut [f64],
    bent: Option<&mut [[f64; 3]]>,
    tick: &(dyn Fn(usize, usize) -> bool + Sync),
) -> TraversalStats {
    const CHUNK: usize = 256;
    let n = emitters.elements.len();
    let spans: Vec<(u32, u32)> = (0..n)
        .step_by(CHUNK)
        .map(|s| (s as u32, (s + CHUNK).min(n) as u32))
        .collect();
    let slices = split_by_groups(out, groups);
    let bent_slices = bent_by_groups(bent, groups);
    groups
        .par_iter()
        .zip(slices.into_par_iter())
        .zip(bent_slices.into_par_iter())
        .for_each(|((&(first, end), out), bent)| {
            // `tick(first, first)` only asks whether to go on.
            if !tick(first, first) {
                return;
            }
            accumulate(kernel, receivers, first..end, emitters, &spans, range2, out);
            if let Some(bent) = bent {
                kernel::accumulate_bent_scalar(
                    receivers,
                    first..end,
                    emitters,
                    &spans,
                    range2,
                    bent,
                );
            }
            tick(first, end);
        });
    TraversalStats {
        pairs_evaluated: receivers.len() as u64 * n as u64,
        ..TraversalStats::default()
    }
}
