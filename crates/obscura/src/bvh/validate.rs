//! Structural invariants of a [`Bvh`], for tests and debug builds.

use super::build::MAX_DEPTH;
use super::{Bvh, TriangleBlock, BLOCK, EMPTY, WIDTH};

impl Bvh {
    /// Checks: the wide nodes form one depth-first tree (every node reached once, each child's
    /// subtree right after the previous one's, depth ≤ [`MAX_DEPTH`]); the leaves, in order,
    /// partition the blocks; `order` names every input triangle exactly once (so every triangle
    /// is in exactly one leaf) and unused lanes are all zeros; every child box contains the boxes of its own children and, at a leaf, the
    /// finite corners of its triangles; unused slots have empty boxes and come last.
    pub fn validate(&self) -> Result<(), String> {
        if self.order.len() != BLOCK * self.blocks.len() {
            return Err(format!(
                "order has {} entries for {} blocks",
                self.order.len(),
                self.blocks.len()
            ));
        }
        let n = self.order.len();
        let mut seen = vec![false; n];
        for (slot, &k) in self.order.iter().enumerate() {
            if k == EMPTY {
                if self.blocks[slot / BLOCK].lane(slot % BLOCK) != TriangleBlock::ZERO.lane(0) {
                    return Err(format!("unused lane {slot} is not all zeros"));
                }
                continue;
            }
            match seen.get_mut(k as usize) {
                Some(s) if !*s => *s = true,
                _ => return Err(format!("order repeats or overflows at {k}")),
            }
        }
        let triangles = seen.iter().filter(|&&s| s).count();
        if seen[..triangles].iter().any(|&s| !s) {
            return Err("order skips an input triangle".into());
        }
        if n == 0 {
            return if self.nodes.is_empty() {
                Ok(())
            } else {
                Err("nodes without triangles".into())
            };
        }
        let mut next_block = 0usize;
        let end = self.walk(0, 0, &mut next_block)?;
        if end != self.nodes.len() {
            return Err(format!(
                "the tree has {end} nodes, the array {}",
                self.nodes.len()
            ));
        }
        if next_block != self.blocks.len() {
            return Err(format!(
                "the leaves hold {next_block} of {} blocks",
                self.blocks.len()
            ));
        }
        Ok(())
    }

    /// Checks the subtree of wide node `i` and returns one past its last node.
    fn walk(&self, i: usize, depth: usize, next_block: &mut usize) -> Result<usize, String> {
        if depth > MAX_DEPTH {
            return Err(format!("node {i} is deeper than {MAX_DEPTH}"));
        }
        let node = self.nodes.get(i).ok_or(format!("node {i} is missing"))?;
        if node.bounds.iter().flatten().any(|c| c.is_nan()) {
            return Err(format!("node {i} has a NaN box"));
        }
        let mut end = i + 1;
        let mut unused = false;
        for j in 0..WIDTH {
            let (lo, hi) = node.child_box(j);
            let contains =
                |p: [f32; 3], q: [f32; 3]| (0..3).all(|a| lo[a] <= p[a] && q[a] <= hi[a]);
            if !node.is_used(j) {
                unused = true;
                if node.count[j] != 0 || (0..3).any(|a| lo[a] <= hi[a]) {
                    return Err(format!("node {i}: unused slot {j} is not empty"));
                }
                continue;
            }
            if unused {
                return Err(format!("node {i}: slot {j} is used after an unused one"));
            }
            if node.is_leaf(j) {
                let first = node.child[j] as usize;
                let range = first..first + node.count[j] as usize;
                if range.start != *next_block || range.end > self.blocks.len() {
                    return Err(format!(
                        "node {i} slot {j}: leaf holds blocks {range:?}, expected to start at \
                         {next_block}"
                    ));
                }
                for slot in BLOCK * range.start..BLOCK * range.end {
                    if self.order[slot] == EMPTY {
                        continue;
                    }
                    for p in self.blocks[slot / BLOCK].lane(slot % BLOCK).corners() {
                        // An empty box (lo > hi) is allowed: triangles with no finite corner.
                        if p.iter().all(|c| c.is_finite()) && !contains(p, p) {
                            return Err(format!(
                                "node {i} slot {j}: triangle slot {slot} sticks out of the box"
                            ));
                        }
                    }
                }
                *next_block = range.end;
            } else {
                let c = node.child[j] as usize;
                if c != end {
                    return Err(format!(
                        "node {i} slot {j}: child {c}, but the previous subtree ends at {end}"
                    ));
                }
                end = self.walk(c, depth + 1, next_block)?;
                let child = &self.nodes[c];
                for g in 0..WIDTH {
                    if child.is_used(g) {
                        let (glo, ghi) = child.child_box(g);
                        if !contains(glo, ghi) {
                            return Err(format!("node {i} slot {j} does not contain its slot {g}"));
                        }
                    }
                }
            }
        }
        if !node.is_used(0) {
            return Err(format!("node {i} has no children"));
        }
        Ok(end)
    }
}

#[cfg(test)]
mod tests {
    use crate::bvh::{BuildOptions, Bvh, WIDTH};

    fn first_leaf(bvh: &Bvh) -> (usize, usize) {
        for (i, n) in bvh.nodes.iter().enumerate() {
            if let Some(j) = (0..WIDTH).find(|&j| n.is_leaf(j)) {
                return (i, j);
            }
        }
        panic!("no leaf");
    }

    fn grid(n: usize) -> Vec<[[f32; 3]; 3]> {
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f32, j as f32);
                let z = ((i * 7 + j * 3) % 5) as f32 * 0.1;
                tris.push([[x, y, z], [x + 1.0, y, z], [x, y + 1.0, z + 0.5]]);
            }
        }
        tris
    }

    #[test]
    fn built_trees_are_valid_for_every_leaf_size() {
        for max_leaf in [1, 2, 4, 8, 16] {
            for n in [1, 2, 3, 10] {
                let tris = grid(n);
                let bvh = Bvh::build(
                    &tris,
                    &BuildOptions {
                        max_leaf,
                        ..BuildOptions::default()
                    },
                );
                bvh.validate().unwrap();
                assert_eq!(bvh.len(), tris.len());
                assert!(bvh
                    .nodes
                    .iter()
                    .all(|n| n.count.iter().all(|&c| c as usize <= max_leaf)));
                // The stored triangles are the input ones.
                assert_eq!(bvh.triangles().count(), tris.len());
                for (slot, t) in bvh.triangles() {
                    assert_eq!(t.v0, tris[bvh.order[slot] as usize][0]);
                }
            }
        }
    }

    #[test]
    fn coincident_triangles_still_split_and_stay_shallow() {
        // 1000 copies of one triangle: no centroid split exists; the median keeps depth ~log n.
        let tris = vec![[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]; 1000];
        let bvh = Bvh::build(&tris, &BuildOptions::default());
        bvh.validate().unwrap();
        assert!(bvh.depth().unwrap() <= 12, "{:?}", bvh.depth());
    }

    #[test]
    fn validate_rejects_a_box_that_loses_a_triangle() {
        let mut bvh = Bvh::build(&grid(4), &BuildOptions::default());
        let (i, j) = first_leaf(&bvh);
        bvh.nodes[i].bounds[5][j] = bvh.nodes[i].bounds[4][j];
        assert!(bvh.validate().is_err());
    }

    #[test]
    fn validate_rejects_a_triangle_in_no_leaf_or_two() {
        let good = Bvh::build(&grid(4), &BuildOptions::default());
        let (i, j) = first_leaf(&good);
        let mut lost = good.clone();
        lost.nodes[i].count[j] += 1;
        assert!(lost.validate().is_err());
        let mut twice = good.clone();
        twice.order[1] = twice.order[0];
        assert!(twice.validate().is_err());
    }

    #[test]
    fn validate_rejects_a_broken_child_link() {
        let mut bvh = Bvh::build(&grid(10), &BuildOptions::default());
        let j = (0..WIDTH).find(|&j| !bvh.nodes[0].is_leaf(j)).unwrap();
        bvh.nodes[0].child[j] += 1;
        assert!(bvh.validate().is_err());
    }
}
