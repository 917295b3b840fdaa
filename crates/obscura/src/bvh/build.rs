//! BVH construction, stage 1: a binary tree by top-down binned SAH (Wald 2007), written straight
//! into a flat depth-first array (stage 2, [`super::collapse`], makes it 4-wide).
//!
//! Each node bins its triangles' centroids into [`BuildOptions::bins`] equal slabs along each
//! axis of the centroid bounds, evaluates the surface area heuristic at every bin boundary
//! (cost = traversal + Σ area(child)/area(node) · blocks(child), a block being the
//! [`super::BLOCK`] triangles one intersection test handles at once), and splits at the
//! cheapest, or makes a leaf when that is cheaper and the node is small enough. Nodes whose
//! centroids all coincide, and nodes deeper than [`MEDIAN_DEPTH`], split at the median instead,
//! which bounds the depth (and the traversal stack) by `MEDIAN_DEPTH + log2(n)`.
//!
//! The build is deterministic (same input, same tree, for any number of threads): the two
//! children of a node with more than [`PARALLEL`] triangles are built at once on the rayon pool,
//! each into its own array, which is then appended in depth-first order (sequential, the build
//! was a tenth of a 64-ray bake of a 100k-triangle mesh: docs/measured-choices.md).

use super::Node;

/// Nodes with more triangles than this build their two children in parallel.
pub const PARALLEL: usize = 4096;

/// Past this depth, nodes split at the median, so no tree is deeper than `MEDIAN_DEPTH + 32`.
pub const MEDIAN_DEPTH: usize = 64;

/// Depth bound of every tree this module builds (sizes the traversal stacks).
pub const MAX_DEPTH: usize = MEDIAN_DEPTH + 33;

/// Knobs of the build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildOptions {
    /// Most triangles in a leaf (the heuristic may stop splitting earlier, never later).
    pub max_leaf: usize,
    /// Centroid bins per axis.
    pub bins: usize,
    /// Cost of one node visit relative to one test of a block of [`super::BLOCK`] triangles.
    pub traversal_cost: f32,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            max_leaf: 4,
            bins: 16,
            traversal_cost: 1.0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Aabb {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    fn grow(&mut self, b: &Aabb) {
        for a in 0..3 {
            self.lo[a] = self.lo[a].min(b.lo[a]);
            self.hi[a] = self.hi[a].max(b.hi[a]);
        }
    }

    fn grow_point(&mut self, p: [f32; 3]) {
        for (a, &v) in p.iter().enumerate() {
            self.lo[a] = self.lo[a].min(v);
            self.hi[a] = self.hi[a].max(v);
        }
    }

    /// Half the surface area (the constant factor cancels in the heuristic); 0 when empty.
    fn half_area(&self) -> f32 {
        let d = [
            self.hi[0] - self.lo[0],
            self.hi[1] - self.lo[1],
            self.hi[2] - self.lo[2],
        ];
        if d.iter().any(|&x| x.is_nan() || x < 0.0) {
            return 0.0;
        }
        d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
    }
}

/// Per-triangle data the build works on.
struct Prim {
    bounds: Aabb,
    centroid: [f32; 3],
}

/// The binary tree the build makes: 32-byte [`Node`]s in depth-first order (see the module docs
/// of [`crate::bvh`] for the layout) and `order[k]`, the input triangle in slot `k`.
#[derive(Clone, Debug, Default)]
pub struct BinaryTree {
    pub nodes: Vec<Node>,
    pub order: Vec<u32>,
}

/// Builds the binary tree of triangles given by their corners (any frame; the ray-traced mode
/// uses the normalized frame). Triangles with non-finite corners are kept, in boxes of their
/// finite corners (empty if none), and can never be hit.
///
/// Every triangle ends up in exactly one leaf; leaf boxes are padded by a few ulps so that
/// rounding in the slab test cannot miss a triangle the triangle test would hit (flat,
/// axis-aligned boxes included).
pub fn binary(corners: &[[[f32; 3]; 3]], options: &BuildOptions) -> BinaryTree {
    let max_leaf = options.max_leaf.max(1);
    let bins = options.bins.clamp(2, 256);
    let prims: Vec<Prim> = corners
        .iter()
        .map(|c| {
            let mut bounds = Aabb::EMPTY;
            for &p in c {
                bounds.grow_point(p);
            }
            let centroid = std::array::from_fn(|a| {
                let m = 0.5 * (bounds.lo[a] + bounds.hi[a]);
                if m.is_finite() {
                    m
                } else {
                    0.0
                }
            });
            Prim { bounds, centroid }
        })
        .collect();
    let n = prims.len();
    let mut index: Vec<u32> = (0..n as u32).collect();
    let mut builder = Builder {
        prims: &prims,
        nodes: Vec::with_capacity(2 * n / max_leaf.min(2) + 1),
        max_leaf,
        bins,
        traversal_cost: options.traversal_cost.max(0.0),
    };
    if n > 0 {
        builder.node(&mut index, 0, 0);
    }
    BinaryTree {
        nodes: builder.nodes,
        order: index,
    }
}

/// Half the surface area of a node's box (0 when empty).
pub(crate) fn half_area(n: &Node) -> f32 {
    Aabb { lo: n.lo, hi: n.hi }.half_area()
}

struct Builder<'a> {
    prims: &'a [Prim],
    nodes: Vec<Node>,
    max_leaf: usize,
    bins: usize,
    traversal_cost: f32,
}

impl<'a> Builder<'a> {
    /// Builds the subtree of `index` (whose first slot is `offset` in the final triangle order)
    /// and returns its node index.
    fn node(&mut self, index: &mut [u32], offset: usize, depth: usize) -> usize {
        let me = self.nodes.len();
        let mut bounds = Aabb::EMPTY;
        let mut cbounds = Aabb::EMPTY;
        for &k in index.iter() {
            let p = &self.prims[k as usize];
            bounds.grow(&p.bounds);
            cbounds.grow_point(p.centroid);
        }
        self.nodes.push(Node {
            lo: bounds.lo,
            first: offset as u32,
            hi: bounds.hi,
            count: index.len() as u32,
        });
        let count = index.len();
        if count <= 1 {
            self.pad_leaf(me);
            return me;
        }
        let split = if depth >= MEDIAN_DEPTH {
            None
        } else {
            self.sah_split(index, &bounds, &cbounds)
        };
        let mid = match split {
            Some(Split {
                leaf_cheaper: true, ..
            }) if count <= self.max_leaf => {
                self.pad_leaf(me);
                return me;
            }
            Some(Split { axis, bin, .. }) => {
                let scale = self.bin_scale(&cbounds, axis);
                let lo = cbounds.lo[axis];
                let mut mid = 0;
                for i in 0..count {
                    let c = self.prims[index[i] as usize].centroid[axis];
                    if self.bin_of(c, lo, scale) < bin {
                        index.swap(i, mid);
                        mid += 1;
                    }
                }
                if mid == 0 || mid == count {
                    self.median(index, &cbounds)
                } else {
                    mid
                }
            }
            None => self.median(index, &cbounds),
        };
        let (left, right) = index.split_at_mut(mid);
        let (l, r) = if count > PARALLEL {
            let (mut lb, mut rb) = (self.child(), self.child());
            rayon::join(
                || lb.node(left, offset, depth + 1),
                || rb.node(right, offset + mid, depth + 1),
            );
            (self.append(lb.nodes), self.append(rb.nodes))
        } else {
            let l = self.node(left, offset, depth + 1);
            (l, self.node(right, offset + mid, depth + 1))
        };
        debug_assert_eq!(l, me + 1);
        // The children's boxes (padded at the leaves) make the parent's.
        let (lc, rc) = (self.nodes[l], self.nodes[r]);
        let node = &mut self.nodes[me];
        for a in 0..3 {
            node.lo[a] = lc.lo[a].min(rc.lo[a]);
            node.hi[a] = lc.hi[a].max(rc.hi[a]);
        }
        node.first = r as u32;
        node.count = 0;
        me
    }

    /// A builder for a subtree built apart (its node indices start at 0).
    fn child(&self) -> Builder<'a> {
        Builder {
            prims: self.prims,
            nodes: Vec::new(),
            max_leaf: self.max_leaf,
            bins: self.bins,
            traversal_cost: self.traversal_cost,
        }
    }

    /// Appends a subtree built apart; returns the index of its root. Its interior nodes'
    /// links (the second child's index) move with it; leaves' triangle slots are global.
    fn append(&mut self, nodes: Vec<Node>) -> usize {
        let base = self.nodes.len();
        self.nodes.extend(nodes.into_iter().map(|mut n| {
            if n.count == 0 {
                n.first += base as u32;
            }
            n
        }));
        base
    }

    /// Sorts the median element into place along the widest centroid axis; returns `n / 2`.
    fn median(&self, index: &mut [u32], cbounds: &Aabb) -> usize {
        let axis = widest_axis(cbounds);
        let mid = index.len() / 2;
        let prims = self.prims;
        index.select_nth_unstable_by(mid, |&a, &b| {
            let ca = prims[a as usize].centroid[axis];
            let cb = prims[b as usize].centroid[axis];
            ca.total_cmp(&cb).then(a.cmp(&b))
        });
        mid
    }

    fn bin_scale(&self, cbounds: &Aabb, axis: usize) -> f32 {
        let extent = cbounds.hi[axis] - cbounds.lo[axis];
        if extent > 0.0 {
            self.bins as f32 / extent
        } else {
            0.0
        }
    }

    fn bin_of(&self, c: f32, lo: f32, scale: f32) -> usize {
        // `as` saturates (NaN → 0), so this never indexes out of range.
        (((c - lo) * scale) as usize).min(self.bins - 1)
    }

    /// The cheapest SAH split over all axes and bin boundaries, and whether a leaf would be
    /// cheaper still; `None` when the centroids cannot be binned (all coincide).
    fn sah_split(&self, index: &[u32], bounds: &Aabb, cbounds: &Aabb) -> Option<Split> {
        let count = index.len();
        let parent_area = bounds.half_area();
        let mut best: Option<(f32, usize, usize)> = None;
        let mut bin_box = vec![Aabb::EMPTY; self.bins];
        let mut bin_count = vec![0u32; self.bins];
        let mut right_area = vec![0.0f32; self.bins];
        for axis in 0..3 {
            let scale = self.bin_scale(cbounds, axis);
            if scale == 0.0 || !scale.is_finite() {
                continue;
            }
            bin_box.fill(Aabb::EMPTY);
            bin_count.fill(0);
            let lo = cbounds.lo[axis];
            for &k in index {
                let p = &self.prims[k as usize];
                let b = self.bin_of(p.centroid[axis], lo, scale);
                bin_box[b].grow(&p.bounds);
                bin_count[b] += 1;
            }
            // right_area[b] = area of bins b.. ; swept from the right.
            let mut acc = Aabb::EMPTY;
            for b in (1..self.bins).rev() {
                acc.grow(&bin_box[b]);
                right_area[b] = acc.half_area();
            }
            let mut acc = Aabb::EMPTY;
            let mut left_n = 0u32;
            for b in 1..self.bins {
                acc.grow(&bin_box[b - 1]);
                left_n += bin_count[b - 1];
                let right_n = count as u32 - left_n;
                if left_n == 0 || right_n == 0 {
                    continue;
                }
                let cost = acc.half_area() * blocks(left_n) + right_area[b] * blocks(right_n);
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b));
                }
            }
        }
        let (cost, axis, bin) = best?;
        let split_cost = if parent_area > 0.0 {
            self.traversal_cost + cost / parent_area
        } else {
            self.traversal_cost + blocks(count as u32)
        };
        Some(Split {
            axis,
            bin,
            leaf_cheaper: blocks(count as u32) <= split_cost,
        })
    }

    /// Pads a leaf's box outward by a few ulps of its coordinates.
    fn pad_leaf(&mut self, i: usize) {
        let node = &mut self.nodes[i];
        for a in 0..3 {
            let m = node.lo[a].abs().max(node.hi[a].abs());
            if !m.is_finite() {
                continue; // an empty box (non-finite corners only) stays empty
            }
            let pad = 8.0 * f32::EPSILON * m + f32::MIN_POSITIVE;
            node.lo[a] -= pad;
            node.hi[a] += pad;
        }
    }
}

/// A split plane: centroids in bins `..bin` of `axis` go left.
struct Split {
    axis: usize,
    bin: usize,
    leaf_cheaper: bool,
}

/// Intersection tests a leaf of `n` triangles costs.
fn blocks(n: u32) -> f32 {
    n.div_ceil(super::BLOCK as u32) as f32
}

fn widest_axis(b: &Aabb) -> usize {
    let d = [b.hi[0] - b.lo[0], b.hi[1] - b.lo[1], b.hi[2] - b.lo[2]];
    if d[0] >= d[1] && d[0] >= d[2] {
        0
    } else if d[1] >= d[2] {
        1
    } else {
        2
    }
}
