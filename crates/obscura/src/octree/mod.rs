//! The element octree of Wassenius (section 3): elements sorted in Morton order, a flat
//! pre-order array of nodes, each with the tight bounds of its elements.
//!
//! - `build`: Morton codes → sorted elements → nodes (leaf capacity, default 10 as in the
//!   paper; chains of single-child nodes collapsed).
//! - `traverse`: the range test and the hemisphere test (eq. 2) on node boxes, gathering the
//!   emitter spans a receiver group must evaluate.
//! - `validate`: the structural invariants, checked in tests and debug builds.
//!
//! Layout: node `i`'s subtree is `i..node.skip`; its first child, if any, is `i + 1`, and a child's
//! next sibling is the child's `skip`. Traversal needs no stack: on a cull or a leaf, jump to
//! `skip`; otherwise step to `i + 1`. Because elements are in Morton order and nodes in pre-order,
//! every node's elements are the contiguous range `first..first + count`, and consecutive leaves
//! hold consecutive ranges, so accepted leaves merge into long emitter spans.

pub(crate) mod aggregate;
pub(crate) mod build;
#[cfg(test)]
mod tests;
pub(crate) mod traverse;
mod validate;

#[cfg(any(test, feature = "internals"))]
pub use traverse::TraversalStats;

use crate::element::Elements;

/// One octree node (40 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Node {
    /// Tight bounds of the node's elements (normalized frame).
    pub lo: [f32; 3],
    pub hi: [f32; 3],
    /// The node's elements are `first..first + count` in the octree's element order.
    pub first: u32,
    pub count: u32,
    /// One past the last node of this node's subtree.
    pub skip: u32,
    /// Number of children (0 for a leaf).
    pub children: u32,
}

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.children == 0
    }

    pub fn elements(&self) -> std::ops::Range<usize> {
        self.first as usize..(self.first + self.count) as usize
    }
}

/// An octree over surface elements. `elements` are the input elements reordered in Morton order
/// (their `vertex` array still maps each back to its input vertex).
#[derive(Clone, Debug)]
pub struct Octree {
    pub nodes: Vec<Node>,
    pub elements: Elements,
    pub leaf_size: usize,
}

impl Octree {
    /// Indices of the leaves, in pre-order (so their element ranges are consecutive).
    pub fn leaves(&self) -> impl Iterator<Item = usize> + '_ {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.is_leaf())
            .map(|(i, _)| i)
    }
}
