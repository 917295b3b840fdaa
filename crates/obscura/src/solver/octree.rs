//! The octree sums: each receiver group gathers its emitter spans once (range and hemisphere
//! tests on node boxes, Wassenius §3), then runs the kernel; with a hierarchy, nodes that look
//! small from the group are gathered as representative disks instead.

use super::{accumulate, kernel, GroupSums};
use crate::element::Elements;
use crate::octree::aggregate::Aggregates;
use crate::octree::traverse::{Culling, ReceiverGroup, TraversalStats};
use crate::octree::Octree;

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
pub(super) fn solve_octree(
    tree: &Octree,
    sums: GroupSums<'_>,
    hierarchy: Option<Hierarchy<'_>>,
    culling: Culling,
) -> TraversalStats {
    let (kernel, receivers, emitters) = (sums.kernel, sums.receivers, sums.emitters);
    sums.run(Scratch::default, |scratch, range, out, mut bent| {
        let mut stats = TraversalStats::default();
        let group = ReceiverGroup::new(receivers, range.start, range.end);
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
                let (range, range2) = (range.clone(), culling.range2);
                accumulate(
                    kernel,
                    receivers,
                    range,
                    disks,
                    &all,
                    range2,
                    out,
                    bent.as_deref_mut(),
                );
            }
        }
        let range2 = culling.range2;
        accumulate(
            kernel,
            receivers,
            range,
            emitters,
            &scratch.spans,
            range2,
            out,
            bent,
        );
        stats
    })
}
