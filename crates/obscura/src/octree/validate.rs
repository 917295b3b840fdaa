//! Structural invariants of an [`Octree`], for tests and debug builds.

use super::Octree;

impl Octree {
    /// Checks: pre-order skip links, children inside parents, leaves partitioning the elements in
    /// order, leaf sizes, and bounds that contain every element of the node.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.elements.len();
        if n == 0 {
            return if self.nodes.is_empty() {
                Ok(())
            } else {
                Err("nodes without elements".into())
            };
        }
        let root = self.nodes.first().ok_or("no root")?;
        if root.first != 0 || root.count as usize != n || root.skip as usize != self.nodes.len() {
            return Err("the root does not span everything".into());
        }
        let mut next_leaf_start = 0usize;
        let e = &self.elements;
        for (i, node) in self.nodes.iter().enumerate() {
            let skip = node.skip as usize;
            if skip <= i || skip > self.nodes.len() {
                return Err(format!("node {i}: bad skip {skip}"));
            }
            if node.is_leaf() {
                if skip != i + 1 {
                    return Err(format!("leaf {i} has a subtree"));
                }
                if node.first as usize != next_leaf_start {
                    return Err(format!(
                        "leaf {i} starts at {}, expected {next_leaf_start}",
                        node.first
                    ));
                }
                next_leaf_start += node.count as usize;
                if node.count == 0 {
                    return Err(format!("leaf {i} is empty"));
                }
            } else {
                // Children: i+1, then each child's skip, until the parent's skip.
                let mut c = i + 1;
                let mut covered = node.first;
                let mut k = 0;
                while c < skip {
                    let child = &self.nodes[c];
                    if child.first != covered {
                        return Err(format!("node {i}: child {c} does not continue its range"));
                    }
                    covered += child.count;
                    c = child.skip as usize;
                    k += 1;
                }
                if c != skip || covered != node.first + node.count || k != node.children {
                    return Err(format!("node {i}: children do not add up"));
                }
                if k < 2 {
                    return Err(format!("node {i}: a single-child chain was not collapsed"));
                }
            }
            for k in node.elements() {
                let p = [e.x[k], e.y[k], e.z[k]];
                if (0..3).any(|a| p[a] < node.lo[a] || p[a] > node.hi[a]) {
                    return Err(format!("node {i}: element {k} is outside its bounds"));
                }
            }
        }
        if next_leaf_start != n {
            return Err("the leaves do not cover every element".into());
        }
        Ok(())
    }
}
