//! A bounding volume hierarchy over triangles, for the ray-traced mode ([`crate::rays`]).
//!
//! - [`build`]: a binary tree by binned surface-area-heuristic build (Wald, "On fast
//!   Construction of SAH-based Bounding Volume Hierarchies", 2007) into a flat depth-first array;
//! - [`collapse`]: that tree made 4-wide (Embree's BVH4), the form every query reads;
//! - [`traverse`]: any-hit (occlusion) queries with a cutoff distance, four child boxes slab-tested
//!   at once (Kay & Kajiya), Möller–Trumbore triangles ("Fast, Minimum Storage Ray/Triangle
//!   Intersection", 1997), two-sided; and the *hemisphere test*: whether any triangle reaches
//!   into a ball cut by a half-space and a cone (used to prove a vertex fully open);
//! - [`nearest`]: closest-hit and closest-triangle queries with the caller's exact tests (for
//!   transfer baking);
//! - [`validate`]: the structural invariants, checked in tests and debug builds.
//!
//! Layout of the wide tree: [`WideNode`]s in depth-first order, the root first; each holds the
//! boxes of up to four children as structure of arrays, and per child either the index of its
//! node (`count == 0`) or a leaf's range of triangle blocks `child..child + count`; unused slots
//! have an empty box (`lo = +∞`, `hi = −∞`, which no ray enters) and `child == EMPTY`.
//! Triangles are stored in leaf order, [`BLOCK`] to a [`TriangleBlock`] (structure of arrays, so
//! one test handles four), in the form the intersection test reads (`v0`, `e1 = v1 − v0`,
//! `e2 = v2 − v0`); [`Bvh::order`] maps each lane back to its input index.
//!
//! Our own rather than obvhs's CWBVH: measured on the same rays, ours traced faster on every
//! mesh and range tried, with the same hit counts (docs/measured-choices.md).
//!
//! The tree answers only boolean queries, and each ray/triangle test is evaluated the same way
//! whatever the tree looks like, so the answers do not depend on the shape of the tree (tests
//! compare them with brute force over all triangles, bit for bit).

pub(crate) mod build;
pub(crate) mod collapse;
pub(crate) mod near;
pub(crate) mod nearest;
pub(crate) mod packet;
pub(crate) mod traverse;
mod validate;

pub use build::BuildOptions;
pub use traverse::{Hemisphere, Ray};

/// A node of the binary tree (32 bytes): its box and either a leaf's triangle range or, for an
/// interior node `i`, its second child (the first is `i + 1`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Node {
    pub lo: [f32; 3],
    /// Leaf: first triangle. Interior: index of the second child.
    pub first: u32,
    pub hi: [f32; 3],
    /// Leaf: number of triangles (≥ 1). Interior: 0.
    pub count: u32,
}

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }

    /// The leaf's triangle slots (empty for an interior node).
    pub fn triangles(&self) -> std::ops::Range<usize> {
        if self.is_leaf() {
            self.first as usize..(self.first + self.count) as usize
        } else {
            0..0
        }
    }
}

/// A triangle as the intersection test reads it: one corner and the two edges from it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Triangle {
    pub v0: [f32; 3],
    pub e1: [f32; 3],
    pub e2: [f32; 3],
}

impl Triangle {
    /// The triangle `(a, b, c)`.
    pub fn new(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Triangle {
        Triangle {
            v0: a,
            e1: [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            e2: [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        }
    }

    /// The three corners as the test sees them (`v0`, `v0 + e1`, `v0 + e2`, rounded).
    pub fn corners(&self) -> [[f32; 3]; 3] {
        let add = |e: [f32; 3]| [self.v0[0] + e[0], self.v0[1] + e[1], self.v0[2] + e[2]];
        [self.v0, add(self.e1), add(self.e2)]
    }
}

/// Children per wide node.
pub const WIDTH: usize = 4;

/// The `child` of an unused slot.
pub const EMPTY: u32 = u32::MAX;

/// A node of the 4-wide tree (128 bytes, two cache lines): its children's boxes and links.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideNode {
    /// `bounds[2a][j]` and `bounds[2a + 1][j]`: low and high side of child `j` along axis `a`.
    pub bounds: [[f32; WIDTH]; 6],
    /// Child `j`: its node index (interior), its first triangle slot (leaf), or [`EMPTY`].
    pub child: [u32; WIDTH],
    /// Child `j`: 0 for an interior node or an unused slot, else the leaf's triangle count.
    pub count: [u32; WIDTH],
}

impl WideNode {
    /// A node with four unused slots.
    pub const EMPTY_NODE: WideNode = WideNode {
        bounds: [
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
        ],
        child: [EMPTY; WIDTH],
        count: [0; WIDTH],
    };

    /// Box of child `j` as `(lo, hi)`.
    pub fn child_box(&self, j: usize) -> ([f32; 3], [f32; 3]) {
        let b = &self.bounds;
        ([b[0][j], b[2][j], b[4][j]], [b[1][j], b[3][j], b[5][j]])
    }

    /// Whether slot `j` is used.
    pub fn is_used(&self, j: usize) -> bool {
        self.child[j] != EMPTY
    }

    /// Whether slot `j` is a leaf.
    pub fn is_leaf(&self, j: usize) -> bool {
        self.count[j] > 0
    }
}

/// Triangles per block: one intersection test handles a block at once.
pub const BLOCK: usize = 4;

/// [`BLOCK`] triangles as structure of arrays (`v0[axis][lane]`), the form a leaf stores.
/// Unused lanes are all zeros: a degenerate triangle no ray hits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct TriangleBlock {
    pub v0: [[f32; BLOCK]; 3],
    pub e1: [[f32; BLOCK]; 3],
    pub e2: [[f32; BLOCK]; 3],
}

impl TriangleBlock {
    /// A block of unused lanes.
    pub const ZERO: TriangleBlock = TriangleBlock {
        v0: [[0.0; BLOCK]; 3],
        e1: [[0.0; BLOCK]; 3],
        e2: [[0.0; BLOCK]; 3],
    };

    /// Lane `k` as a triangle.
    pub fn lane(&self, k: usize) -> Triangle {
        Triangle {
            v0: [self.v0[0][k], self.v0[1][k], self.v0[2][k]],
            e1: [self.e1[0][k], self.e1[1][k], self.e1[2][k]],
            e2: [self.e2[0][k], self.e2[1][k], self.e2[2][k]],
        }
    }

    /// Per-axis bounds of the four lanes' corners (`(lo[axis][lane], hi[axis][lane])`), as the
    /// triangle test sees them (`v0 + e1`, `v0 + e2` rounded). Unused lanes give a point at 0.
    pub fn lane_bounds(&self) -> ([[f32; BLOCK]; 3], [[f32; BLOCK]; 3]) {
        let mut lo = [[0.0f32; BLOCK]; 3];
        let mut hi = [[0.0f32; BLOCK]; 3];
        for a in 0..3 {
            for k in 0..BLOCK {
                let (p, q, r) = (
                    self.v0[a][k],
                    self.v0[a][k] + self.e1[a][k],
                    self.v0[a][k] + self.e2[a][k],
                );
                lo[a][k] = p.min(q).min(r);
                hi[a][k] = p.max(q).max(r);
            }
        }
        (lo, hi)
    }

    /// Puts `t` into lane `k`.
    pub fn set_lane(&mut self, k: usize, t: &Triangle) {
        for a in 0..3 {
            self.v0[a][k] = t.v0[a];
            self.e1[a][k] = t.e1[a];
            self.e2[a][k] = t.e2[a];
        }
    }
}

/// A 4-wide BVH over triangles. Empty (no nodes) when built from no triangles.
///
/// A leaf child `j` of a node holds blocks `child[j]..child[j] + count[j]`; lane `k` of block
/// `b` is triangle slot `BLOCK·b + k`, whose input index is `order[slot]` ([`EMPTY`] for an
/// unused lane).
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub nodes: Vec<WideNode>,
    pub blocks: Vec<TriangleBlock>,
    pub order: Vec<u32>,
}

impl Bvh {
    /// Builds the BVH of triangles given by their corners: the binary tree ([`build::binary`]),
    /// collapsed ([`collapse::collapse`]), each leaf's triangles packed into blocks. See
    /// [`build::binary`] for what happens to degenerate and non-finite triangles.
    pub fn build(corners: &[[[f32; 3]; 3]], options: &BuildOptions) -> Bvh {
        let binary = build::binary(corners, options);
        let mut blocks = Vec::with_capacity(corners.len() / BLOCK + 1);
        let mut order = Vec::with_capacity(corners.len() + BLOCK);
        let nodes = collapse::collapse(&binary, &mut |first, count| {
            let start = blocks.len() as u32;
            let slots = &binary.order[first as usize..(first + count) as usize];
            for chunk in slots.chunks(BLOCK) {
                let mut block = TriangleBlock::ZERO;
                for (k, &t) in chunk.iter().enumerate() {
                    let [a, b, c] = corners[t as usize];
                    block.set_lane(k, &Triangle::new(a, b, c));
                }
                blocks.push(block);
                order.extend_from_slice(chunk);
                order.extend(std::iter::repeat_n(EMPTY, BLOCK - chunk.len()));
            }
            (start, blocks.len() as u32 - start)
        });
        let bvh = Bvh {
            nodes,
            blocks,
            order,
        };
        debug_assert!(bvh.validate().is_ok(), "{:?}", bvh.validate());
        bvh
    }

    /// The triangles with their slots (unused lanes left out).
    #[cfg(test)]
    pub fn triangles(&self) -> impl Iterator<Item = (usize, Triangle)> + '_ {
        self.blocks.iter().enumerate().flat_map(move |(b, block)| {
            (0..BLOCK).filter_map(move |k| {
                let slot = BLOCK * b + k;
                (self.order.get(slot) != Some(&EMPTY)).then(|| (slot, block.lane(k)))
            })
        })
    }

    #[cfg(test)]
    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.order.iter().filter(|&&k| k != EMPTY).count()
    }

    #[cfg(test)]
    /// Depth of the deepest wide node (the root has depth 0); `None` for an empty tree.
    /// Assumes a valid tree.
    pub fn depth(&self) -> Option<usize> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, d)) = stack.pop() {
            deepest = deepest.max(d);
            let node = self.nodes.get(i)?;
            for j in 0..WIDTH {
                if node.is_used(j) && !node.is_leaf(j) {
                    stack.push((node.child[j] as usize, d + 1));
                }
            }
        }
        Some(deepest)
    }
}

/// Inserts `item` into the first `len` entries of `next`, kept in descending order of their
/// key (pushed onto a stack in that order, the nearest child is popped first): the child order
/// of every traversal of the tree.
#[inline(always)]
fn insert_far_first<K: PartialOrd + Copy, T: Copy>(
    next: &mut [(K, T); WIDTH],
    len: &mut usize,
    item: (K, T),
) {
    let mut k = *len;
    while k > 0 && next[k - 1].0 < item.0 {
        next[k] = next[k - 1];
        k -= 1;
    }
    next[k] = item;
    *len += 1;
}
