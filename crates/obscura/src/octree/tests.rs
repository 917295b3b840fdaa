//! Tests of the octree's traversal through its internals: the emitter spans and aggregated
//! nodes it gathers for a receiver group, against the form factors they must not miss or count
//! twice.

use super::traverse::{Culling, ReceiverGroup, TraversalStats};
use super::Octree;
use crate::element::{Element, Elements};
use crate::solver::form_factor::form_factor;
use proptest::prelude::*;

/// For every receiver group, the accepted leaves and aggregated nodes never cover an element
/// twice (no emitter counted twice) and everything not covered was culled.
#[test]
fn hierarchy_never_opens_an_element_twice() {
    let e = Elements::from_mesh(&crate::testing::shared_mesh("suzanne"));
    let tree = Octree::build(&e, 4);
    for theta in [0.2f32, 0.5, 1.0] {
        for leaf in tree.leaves() {
            let r = tree.nodes[leaf].elements();
            let g = ReceiverGroup::new(&tree.elements, r.start, r.end);
            let (mut spans, mut nodes, mut stats) =
                (Vec::new(), Vec::new(), TraversalStats::default());
            let culling = Culling {
                range2: f32::INFINITY,
                hemisphere_test: false,
            };
            tree.gather_hierarchy(&g, culling, theta, &mut spans, &mut nodes, &mut stats);
            let mut cover = vec![0u8; tree.elements.len()];
            for &(a, b) in &spans {
                for k in a..b {
                    cover[k as usize] += 1;
                }
            }
            for &n in &nodes {
                for k in tree.nodes[n as usize].elements() {
                    cover[k] += 1;
                }
            }
            // Without culling tests every element is covered exactly once.
            assert!(cover.iter().all(|&c| c == 1), "theta {theta} leaf {leaf}");
        }
    }
}

fn unit(v: [f32; 3]) -> Option<[f32; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (l > 1e-3).then(|| [v[0] / l, v[1] / l, v[2] / l])
}

fn elements_strategy() -> impl Strategy<Value = Elements> {
    prop::collection::vec(
        (
            prop::array::uniform3(-0.5f32..0.5),
            prop::array::uniform3(-1.0f32..1.0),
            0.0f32..1e-3,
        ),
        2..300,
    )
    .prop_map(|v| {
        let mut e = Elements {
            scale: 1.0,
            ..Elements::default()
        };
        let mut k = 0u32;
        for (p, n, a) in v {
            if let Some(n) = unit(n) {
                e.push(
                    Element {
                        position: p,
                        normal: n,
                        area: a,
                    },
                    k,
                );
                k += 1;
            }
        }
        e.vertex_count = k as usize;
        e
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every emitter with a non-zero form factor lies in a span the traversal returns.
    #[test]
    fn culling_never_drops_a_contributing_emitter(
        e in elements_strategy(),
        range in prop_oneof![Just(f32::INFINITY), 0.05f32..1.0],
        leaf in 1usize..12,
        group_size in 1usize..8,
    ) {
        prop_assume!(e.len() >= 2);
        let tree = Octree::build(&e, leaf);
        let s = &tree.elements;
        let culling = Culling { range2: range * range, hemisphere_test: true };
        let mut spans = Vec::new();
        let mut first = 0;
        while first < s.len() {
            let end = (first + group_size).min(s.len());
            let g = ReceiverGroup::new(s, first, end);
            let mut stats = TraversalStats::default();
            tree.gather_spans(&g, culling, &mut spans, &mut stats);
            for r in first..end {
                for k in 0..s.len() {
                    if form_factor(&s.get(r), &s.get(k), culling.range2) > 0.0 {
                        let covered = spans.iter().any(|&(a, b)| (a as usize..b as usize).contains(&k));
                        prop_assert!(covered, "receiver {} emitter {} culled", r, k);
                    }
                }
            }
            first = end;
        }
    }
}
