//! BVH construction, stage 2: the binary tree collapsed into a 4-wide one (the BVH4 of Embree:
//! Wald et al., "Embree: A Kernel Framework for Efficient CPU Ray Tracing", 2014, §3; Ernst &
//! Greiner, "Multi Bounding Volume Hierarchies", 2008).
//!
//! Each wide node takes the children of one binary node and, while it has fewer than four and
//! one of them is interior, replaces the interior child with the largest surface area by its two
//! children (the child most likely to be entered). Leaves are not split further. The output is
//! depth-first: a node's children follow it, subtree by subtree, in slot order.

use super::build::{half_area, BinaryTree};
use super::{WideNode, EMPTY, WIDTH};

/// Stores one binary leaf's triangle slots `(first, count)`; returns what the wide leaf records,
/// `(child, count)`. Called once per leaf, in depth-first order.
pub type LeafStore<'a> = dyn FnMut(u32, u32) -> (u32, u32) + 'a;

/// The 4-wide tree of `tree` (no nodes for an empty tree). A binary root that is a leaf becomes
/// a wide root with that single leaf.
pub fn collapse(tree: &BinaryTree, leaf: &mut LeafStore<'_>) -> Vec<WideNode> {
    collapse_with_sources(tree, leaf).0
}

/// [`collapse`], and for every wide node the binary node each slot stands for ([`EMPTY`] for
/// an unused slot), for structures that keep per-node data of the binary tree (the
/// point-based mode's aggregates).
pub fn collapse_with_sources(
    tree: &BinaryTree,
    leaf: &mut LeafStore<'_>,
) -> (Vec<WideNode>, Vec<[u32; WIDTH]>) {
    let mut out = Vec::with_capacity(tree.nodes.len() / 2 + 1);
    let mut sources = Vec::with_capacity(tree.nodes.len() / 2 + 1);
    if !tree.nodes.is_empty() {
        emit(tree, 0, leaf, &mut out, &mut sources);
    }
    (out, sources)
}

/// Writes the wide node standing for binary node `b` (and its subtrees); returns its index.
fn emit(
    tree: &BinaryTree,
    b: usize,
    leaf: &mut LeafStore<'_>,
    out: &mut Vec<WideNode>,
    sources: &mut Vec<[u32; WIDTH]>,
) -> u32 {
    let nodes = &tree.nodes;
    let mut slots: Vec<usize> = if nodes[b].is_leaf() {
        vec![b]
    } else {
        vec![b + 1, nodes[b].first as usize]
    };
    while slots.len() < WIDTH {
        let widest = slots
            .iter()
            .enumerate()
            .filter(|(_, &c)| !nodes[c].is_leaf())
            .fold(None::<(usize, f32)>, |best, (k, &c)| {
                let area = half_area(&nodes[c]);
                match best {
                    Some((_, a)) if a >= area => best,
                    _ => Some((k, area)),
                }
            });
        let Some((k, _)) = widest else { break };
        let c = slots[k];
        slots[k] = c + 1;
        slots.insert(k + 1, nodes[c].first as usize);
    }
    let me = out.len();
    out.push(WideNode::EMPTY_NODE);
    sources.push([EMPTY; WIDTH]);
    for (j, &c) in slots.iter().enumerate() {
        let child = &nodes[c];
        let (index, count) = if child.is_leaf() {
            leaf(child.first, child.count)
        } else {
            (emit(tree, c, leaf, out, sources), 0)
        };
        let node = &mut out[me];
        for a in 0..3 {
            node.bounds[2 * a][j] = child.lo[a];
            node.bounds[2 * a + 1][j] = child.hi[a];
        }
        node.child[j] = index;
        node.count[j] = count;
        sources[me][j] = c as u32;
    }
    debug_assert!(out[me].child[slots.len()..].iter().all(|&c| c == EMPTY));
    me as u32
}
