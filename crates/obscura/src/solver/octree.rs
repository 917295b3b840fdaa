//! The octree sums: each receiver group gathers its emitter spans once (range and hemisphere
//! tests on node boxes, Wassenius §3), then runs the kernel; with a hierarchy, nodes that look
//! small from the group are gathered as representative disks instead.

use super::{accumulate, bent_by_groups, kernel, split_by_groups, Kernel};
use crate::element::Elements;
use crate::octree::aggregate::Aggregates;
use crate::octree::traverse::{Culling, ReceiverGroup, TraversalStats};
use crate::octree::Octree;
use rayon::prelude::*;

/// The hierarchy's extra inputs: node aggregates and the opening angle.
#[derive(Clone, Copy)]
pub(super) struct Hierarchy<'a> {
    pub(super) aggregates: &'a Aggregates,
    pub(super) theta: f32,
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
pub(super) fn solve_octree(
    tree: &Octree,
    receivers: &Elements,
    groups: &[(usize, usize)],
    emitters: kernel::Emitters<'_>,
    hierarchy: Option<Hierarchy<'_>>,
    culling: Culling,
    kernel: Kernel,
    out: &mut [f64],
    bent: Option<&mut [[f64; 3]]>,
    tick: &(dyn Fn(usize, usize) -> bool + Sync),
) -> TraversalStats {
    let slices = split_by_groups(out, groups);
    let bent_slices = bent_by_groups(bent, groups);
    groups
        .par_iter()
        .zip(slices.into_par_iter())
        .zip(bent_slices.into_par_iter())
        .map_init(
            Scratch::default,
            |scratch, ((&(first, end), out), mut bent)| {
                let mut stats = TraversalStats::default();
                // `tick(first, first)` only asks whether to go on.
                if !tick(first, first) {
                    return stats;
                }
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
                        if let Some(bent) = bent.as_deref_mut() {
                            kernel::accumulate_bent_scalar(
                                receivers,
                                first..end,
                                disks,
                                &all,
                                culling.range2,
                                bent,
                            );
                        }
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
                if let Some(bent) = bent {
                    kernel::accumulate_bent_scalar(
                        receivers,
                        first..end,
                        emitters,
                        &scratch.spans,
                        culling.range2,
                        bent,
                    );
                }
                tick(first, end);
                stats
            },
        )
        .reduce(TraversalStats::default, |mut a, b| {
            a += b;
            a
        })
}
