//! Octree construction: Morton-sort the elements, then split the sorted range by successive
//! 3-bit digits of the codes (each digit is one octree level).
//!
//! Sorting first makes every node a contiguous range and lets a node's children be found by
//! binary search on the digit, so the build is O(n log n) with no per-node allocation. The cell
//! of a node is the octree cube of the paper; the node stores the tighter bounds of its actual
//! elements, which makes both culling tests stronger and is still exact (an element inside the
//! tight box is inside the cube).

use super::{Node, Octree};
use crate::element::Elements;

/// Bits per axis of a Morton code: 21 × 3 = 63 bits, so at most 21 levels below the root.
pub const MORTON_BITS: u32 = 21;

impl Octree {
    /// Builds the octree of `elements` with at most `leaf_size` elements per leaf (a leaf at the
    /// deepest level may hold more: elements closer than 2⁻²¹ of the scene, e.g. duplicates).
    pub fn build(elements: &Elements, leaf_size: usize) -> Octree {
        let (order, sorted_codes) = morton_order(elements);
        Octree::from_sorted(elements.permuted(&order), &sorted_codes, leaf_size)
    }

    /// As [`build`](Self::build), reordering `elements` in place (one array at a time), so the
    /// build never holds two copies of the elements: the memory-lean path for large meshes.
    pub fn build_owned(mut elements: Elements, leaf_size: usize) -> Octree {
        let (order, sorted_codes) = morton_order(&elements);
        elements.permute_in_place(&order);
        drop(order);
        Octree::from_sorted(elements, &sorted_codes, leaf_size)
    }

    fn from_sorted(elements: Elements, sorted_codes: &[u64], leaf_size: usize) -> Octree {
        let leaf_size = leaf_size.max(1);
        let n = elements.len();
        let mut tree = Octree {
            nodes: Vec::with_capacity(2 * n / leaf_size.max(1) + 1),
            elements,
            leaf_size,
        };
        if n > 0 {
            tree.build_node(sorted_codes, 0, n, 0);
        }
        debug_assert!(tree.validate().is_ok(), "{:?}", tree.validate());
        tree
    }

    fn build_node(&mut self, codes: &[u64], first: usize, end: usize, mut level: u32) -> usize {
        let count = end - first;
        // Collapse levels on which all elements fall in the same child.
        while count > self.leaf_size
            && level < MORTON_BITS
            && digit(codes[first], level) == digit(codes[end - 1], level)
        {
            level += 1;
        }
        let index = self.nodes.len();
        self.nodes.push(Node {
            lo: [f32::INFINITY; 3],
            hi: [f32::NEG_INFINITY; 3],
            first: first as u32,
            count: count as u32,
            skip: 0,
            children: 0,
        });
        if count <= self.leaf_size || level >= MORTON_BITS {
            let (lo, hi) = self.element_bounds(first, end);
            let node = &mut self.nodes[index];
            node.lo = lo;
            node.hi = hi;
        } else {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            let mut start = first;
            let mut children = 0;
            while start < end {
                let d = digit(codes[start], level);
                let stop = start + codes[start..end].partition_point(|&c| digit(c, level) <= d);
                let child = self.build_node(codes, start, stop, level + 1);
                for a in 0..3 {
                    lo[a] = lo[a].min(self.nodes[child].lo[a]);
                    hi[a] = hi[a].max(self.nodes[child].hi[a]);
                }
                children += 1;
                start = stop;
            }
            let node = &mut self.nodes[index];
            node.lo = lo;
            node.hi = hi;
            node.children = children;
        }
        self.nodes[index].skip = self.nodes.len() as u32;
        index
    }

    fn element_bounds(&self, first: usize, end: usize) -> ([f32; 3], [f32; 3]) {
        let e = &self.elements;
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for k in first..end {
            let p = [e.x[k], e.y[k], e.z[k]];
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        (lo, hi)
    }
}

/// The Morton order of the elements (ties keep input order, so the build is deterministic) and
/// the codes in that order.
fn morton_order(elements: &Elements) -> (Vec<u32>, Vec<u64>) {
    let codes = morton_codes(elements);
    let mut order: Vec<u32> = (0..elements.len() as u32).collect();
    order.sort_unstable_by_key(|&k| (codes[k as usize], k));
    let sorted_codes = order.iter().map(|&k| codes[k as usize]).collect();
    (order, sorted_codes)
}

/// The 3-bit octant digit of a Morton code at `level` (0 = the root's children).
fn digit(code: u64, level: u32) -> u64 {
    (code >> (3 * (MORTON_BITS - 1 - level))) & 7
}

/// Morton codes of the element positions, quantized to 21 bits per axis in their bounding cube.
pub fn morton_codes(e: &Elements) -> Vec<u64> {
    let n = e.len();
    if n == 0 {
        return Vec::new();
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for k in 0..n {
        for (a, v) in [e.x[k], e.y[k], e.z[k]].into_iter().enumerate() {
            lo[a] = lo[a].min(v);
            hi[a] = hi[a].max(v);
        }
    }
    let side = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f32, f32::max);
    let max_q = ((1u64 << MORTON_BITS) - 1) as f64;
    let scale = if side > 0.0 {
        (1u64 << MORTON_BITS) as f64 / side as f64
    } else {
        0.0
    };
    (0..n)
        .map(|k| {
            let p = [e.x[k], e.y[k], e.z[k]];
            let q: [u64; 3] = std::array::from_fn(|a| {
                (((p[a] - lo[a]) as f64 * scale).floor()).clamp(0.0, max_q) as u64
            });
            spread(q[0]) << 2 | spread(q[1]) << 1 | spread(q[2])
        })
        .collect()
}

/// Spreads the low 21 bits of `v` so that there are two zero bits between each.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_interleaves_bits() {
        assert_eq!(spread(0b1), 0b1);
        assert_eq!(spread(0b11), 0b1001);
        assert_eq!(spread(0b101), 0b1000001);
        assert_eq!(spread(0x1f_ffff).count_ones(), 21);
    }
}
