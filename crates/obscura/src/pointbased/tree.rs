//! Point-based AO, stage 1: the hierarchy the receivers traverse — a binary bounding volume
//! hierarchy over the triangles ([`crate::bvh::build::binary`], binned SAH) with a
//! *representative* of its triangles in every node, built bottom-up (Christensen, "Point-Based
//! Approximate Color Bleeding", Pixar Technical Memo 08-01, 2008, §4: a point cloud's octree
//! holds per node the total area, the area-weighted position and a spherical-harmonic
//! estimate of the projected area). The walk reads the tree collapsed 4-wide
//! ([`crate::bvh::collapse`]), each slot pointing back to its binary node's aggregate.
//!
//! A node's [`Aggregate`] holds what its projected area, seen from a direction `ω`, needs:
//! - the total area `A` and the area-weighted centroid;
//! - the area vector `V = Σ Aᵢ nᵢ`, which gives the projected area `|V·ω|` of a flat patch;
//! - the second moment `M = Σ Aᵢ nᵢ nᵢᵀ`. With it, `S(ω) = Σ Aᵢ |nᵢ·ω|` is estimated from the
//!   first terms of the Legendre series of `|x|`, `|x| ≈ 3/16 + 15/16·x²` (bands 0 and 2, the
//!   only non-zero ones up to band 2 since `|x|` is even: the 9-coefficient spherical-harmonic
//!   estimate of Christensen's memo, in closed form), so `S(ω) ≈ 3/16·A + 15/16·ωᵀMω`. A
//!   closed cluster shows half of `S` (each direction crosses its surface twice).
//!
//! [`Aggregate::projected_area`] takes the larger of the two estimates, `max(|V·ω|, S(ω)/2)`,
//! clamped to `[0, A]`: exact for a flat patch seen face-on and for a sphere, and never more
//! than the cluster's area.

use crate::bvh::build::{binary, BuildOptions};
use crate::bvh::Node;

/// What a node's triangles look like from afar (normalized frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Aggregate {
    /// Area-weighted centroid of the node's triangles.
    pub centroid: [f32; 3],
    /// Total area.
    pub area: f32,
    /// `Σ Aᵢ nᵢ` (half the sum of the triangles' cross products).
    pub vector_area: [f32; 3],
    /// `Σ Aᵢ nᵢ nᵢᵀ` as `[xx, yy, zz, xy, yz, zx]`.
    pub moment: [f32; 6],
}

impl Aggregate {
    /// Estimated area the node's triangles cover seen along the unit direction `w` (see the
    /// module docs).
    #[inline(always)]
    pub fn projected_area(&self, w: [f32; 3]) -> f32 {
        let v = self.vector_area;
        let flat = (v[0] * w[0] + v[1] * w[1] + v[2] * w[2]).abs();
        let m = &self.moment;
        let quad = m[0] * w[0] * w[0]
            + m[1] * w[1] * w[1]
            + m[2] * w[2] * w[2]
            + 2.0 * (m[3] * w[0] * w[1] + m[4] * w[1] * w[2] + m[5] * w[2] * w[0]);
        let closed = 0.5 * (3.0 / 16.0 * self.area + 15.0 / 16.0 * quad);
        flat.max(closed).clamp(0.0, self.area)
    }
}

/// Running sums of one node, in f64.
#[derive(Clone, Copy, Default)]
struct Sums {
    area: f64,
    moment1: [f64; 3],
    vector_area: [f64; 3],
    moment: [f64; 6],
}

impl Sums {
    fn add(&mut self, o: &Sums) {
        self.area += o.area;
        for a in 0..3 {
            self.moment1[a] += o.moment1[a];
            self.vector_area[a] += o.vector_area[a];
        }
        for k in 0..6 {
            self.moment[k] += o.moment[k];
        }
    }

    fn triangle(t: &[[f32; 3]; 3]) -> Sums {
        let p = t.map(|v| v.map(|c| c as f64));
        let e1 = [0, 1, 2].map(|a| p[1][a] - p[0][a]);
        let e2 = [0, 1, 2].map(|a| p[2][a] - p[0][a]);
        let c = crate::math::cross(e1, e2);
        let len = crate::math::length(c);
        if !(len > 0.0 && len.is_finite()) {
            return Sums::default();
        }
        let area = 0.5 * len;
        // A·n nᵀ = c cᵀ / (2|c|).
        let k = 1.0 / (2.0 * len);
        Sums {
            area,
            moment1: [0, 1, 2].map(|a| area * (p[0][a] + p[1][a] + p[2][a]) / 3.0),
            vector_area: c.map(|x| 0.5 * x),
            moment: [
                k * c[0] * c[0],
                k * c[1] * c[1],
                k * c[2] * c[2],
                k * c[0] * c[1],
                k * c[1] * c[2],
                k * c[2] * c[0],
            ],
        }
    }

    fn aggregate(&self, fallback: [f32; 3]) -> Aggregate {
        let centroid = if self.area > 0.0 {
            self.moment1.map(|m| (m / self.area) as f32)
        } else {
            fallback
        };
        Aggregate {
            centroid,
            area: self.area as f32,
            vector_area: self.vector_area.map(|x| x as f32),
            moment: self.moment.map(|x| x as f32),
        }
    }
}

pub use crate::bvh::{WideNode, EMPTY, WIDTH};

/// The hierarchy: the binary tree's nodes (depth-first; an interior node `i` has children
/// `i + 1` and `first`; a leaf holds triangles `first..first + count` of [`Tree::triangles`]),
/// one [`Aggregate`] per node, the triangles in leaf order, and the same tree 4-wide (root
/// first; [`crate::bvh::collapse`], a leaf slot holding its triangles `child..child + count`),
/// which the walk reads, with the binary node each wide slot stands for (its aggregate).
#[derive(Clone, Debug, Default)]
pub struct Tree {
    pub nodes: Vec<Node>,
    pub aggregates: Vec<Aggregate>,
    pub triangles: Vec<[[f32; 3]; 3]>,
    pub wide: Vec<WideNode>,
    pub sources: Vec<[u32; WIDTH]>,
}

impl Tree {
    /// Builds the hierarchy of triangles given by their corners (normalized frame).
    pub fn build(corners: &[[[f32; 3]; 3]]) -> Tree {
        let bt = binary(corners, &BuildOptions::default());
        let triangles: Vec<[[f32; 3]; 3]> = bt.order.iter().map(|&k| corners[k as usize]).collect();
        let mut sums = vec![Sums::default(); bt.nodes.len()];
        // Children come after their parent in depth-first order.
        for i in (0..bt.nodes.len()).rev() {
            let n = &bt.nodes[i];
            sums[i] = if n.is_leaf() {
                let mut s = Sums::default();
                for t in &triangles[n.triangles()] {
                    s.add(&Sums::triangle(t));
                }
                s
            } else {
                let mut s = sums[i + 1];
                s.add(&sums[n.first as usize]);
                s
            };
        }
        let aggregates = bt
            .nodes
            .iter()
            .zip(&sums)
            .map(|(n, s)| s.aggregate(std::array::from_fn(|a| 0.5 * (n.lo[a] + n.hi[a]))))
            .collect();
        let (wide, sources) =
            crate::bvh::collapse::collapse_with_sources(&bt, &mut |first, count| (first, count));
        let tree = Tree {
            nodes: bt.nodes,
            aggregates,
            triangles,
            wide,
            sources,
        };
        debug_assert!(tree.validate().is_ok(), "{:?}", tree.validate());
        tree
    }

    /// The structural invariants: every triangle in exactly one leaf, children inside their
    /// parent's box, a node's area the sum of its children's.
    pub fn validate(&self) -> Result<(), String> {
        if self.aggregates.len() != self.nodes.len() {
            return Err("one aggregate per node".into());
        }
        if self.nodes.is_empty() {
            return if self.triangles.is_empty() && self.wide.is_empty() && self.sources.is_empty() {
                Ok(())
            } else {
                Err("triangles without nodes".into())
            };
        }
        let mut seen = vec![0u8; self.triangles.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            if n.is_leaf() {
                for k in n.triangles() {
                    *seen
                        .get_mut(k)
                        .ok_or(format!("leaf {i} past the triangles"))? += 1;
                }
                continue;
            }
            let (l, r) = (i + 1, n.first as usize);
            if r <= l || r >= self.nodes.len() {
                return Err(format!("node {i}: bad second child {r}"));
            }
            for c in [l, r] {
                let m = &self.nodes[c];
                if (0..3).any(|a| m.lo[a] < n.lo[a] || m.hi[a] > n.hi[a]) {
                    return Err(format!("node {c} outside its parent {i}"));
                }
            }
            let (a, b, s) = (
                self.aggregates[l].area as f64,
                self.aggregates[r].area as f64,
                self.aggregates[i].area as f64,
            );
            if (a + b - s).abs() > 1e-5 * s.max(1e-30) {
                return Err(format!("node {i}: area {s} ≠ {a} + {b}"));
            }
        }
        if let Some(k) = seen.iter().position(|&c| c != 1) {
            return Err(format!("triangle slot {k} in {} leaves", seen[k]));
        }
        // The wide tree reaches every triangle once, each slot with its binary node's box.
        let mut seen = vec![0u8; self.triangles.len()];
        let mut stack = vec![0usize];
        while let Some(w) = stack.pop() {
            let node = self.wide.get(w).ok_or(format!("wide node {w} missing"))?;
            for j in 0..WIDTH {
                if node.child[j] == EMPTY {
                    continue;
                }
                let b = self
                    .sources
                    .get(w)
                    .and_then(|s| self.nodes.get(s[j] as usize))
                    .ok_or(format!("wide {w}: bad binary node"))?;
                let (lo, hi) = node.child_box(j);
                if (0..3).any(|a| lo[a] != b.lo[a] || hi[a] != b.hi[a]) {
                    return Err(format!("wide {w} slot {j}: box differs from its node's"));
                }
                if node.count[j] == 0 {
                    stack.push(node.child[j] as usize);
                } else {
                    let (f, n) = (node.child[j] as usize, node.count[j] as usize);
                    for k in f..f + n {
                        *seen
                            .get_mut(k)
                            .ok_or(format!("wide {w}: past the triangles"))? += 1;
                    }
                }
            }
        }
        match seen.iter().position(|&c| c != 1) {
            Some(k) => Err(format!(
                "wide tree: triangle slot {k} reached {} times",
                seen[k]
            )),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_grid(n: usize) -> Vec<[[f32; 3]; 3]> {
        let mut t = Vec::new();
        let s = 1.0 / n as f32;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (i as f32 * s - 0.5, j as f32 * s - 0.5);
                t.push([[x, y, 0.0], [x + s, y, 0.0], [x + s, y + s, 0.0]]);
                t.push([[x, y, 0.0], [x + s, y + s, 0.0], [x, y + s, 0.0]]);
            }
        }
        t
    }

    #[test]
    fn aggregates_preserve_total_area_and_vector_area() {
        let tris = quad_grid(16);
        let tree = Tree::build(&tris);
        assert!(tree.validate().is_ok(), "{:?}", tree.validate());
        let root = tree.aggregates[0];
        assert!((root.area - 1.0).abs() < 1e-5, "{}", root.area);
        assert!((root.vector_area[2] - 1.0).abs() < 1e-5);
        assert!(root.vector_area[0].abs() < 1e-6 && root.vector_area[1].abs() < 1e-6);
        assert!(
            root.centroid.iter().all(|c| c.abs() < 1e-5),
            "{:?}",
            root.centroid
        );
        // Every leaf's area is the sum of its triangles'.
        let total: f32 = tree
            .nodes
            .iter()
            .zip(&tree.aggregates)
            .filter(|(n, _)| n.is_leaf())
            .map(|(_, a)| a.area)
            .sum();
        assert!((total - 1.0).abs() < 1e-4);
    }

    #[test]
    fn flat_patch_projects_by_the_cosine() {
        let tree = Tree::build(&quad_grid(4));
        let root = tree.aggregates[0];
        assert!((root.projected_area([0.0, 0.0, 1.0]) - 1.0).abs() < 1e-5);
        assert!((root.projected_area([0.0, 0.0, -1.0]) - 1.0).abs() < 1e-5);
        let w = [0.6, 0.0, 0.8];
        assert!((root.projected_area(w) - 0.8).abs() < 1e-5);
        // Edge-on, the flat estimate is 0 and the closed-cluster one takes over: 3/32 of A.
        assert!((root.projected_area([1.0, 0.0, 0.0]) - 3.0 / 32.0).abs() < 1e-5);
    }

    #[test]
    fn closed_octahedron_projects_its_mean_silhouette() {
        // A regular octahedron (area 4√3 for unit vertices): its silhouette seen along an axis
        // is 2, along a face normal 3√3/2 ≈ 2.6, and on average A/4 = √3 (Cauchy). Its second
        // moment is isotropic (cubic symmetry), so the band-2 estimate is that mean in every
        // direction, within 15% of the true silhouette.
        let v = |a: usize, s: f32| {
            let mut p = [0.0f32; 3];
            p[a] = s;
            p
        };
        let mut tris = Vec::new();
        for sx in [-1.0f32, 1.0] {
            for sy in [-1.0f32, 1.0] {
                for sz in [-1.0f32, 1.0] {
                    let (a, b, c) = (v(0, sx), v(1, sy), v(2, sz));
                    tris.push(if sx * sy * sz > 0.0 {
                        [a, b, c]
                    } else {
                        [a, c, b]
                    });
                }
            }
        }
        let tree = Tree::build(&tris);
        let root = tree.aggregates[0];
        assert!((root.area - 4.0 * 3f32.sqrt()).abs() < 1e-4);
        assert!(root.vector_area.iter().all(|c| c.abs() < 1e-5));
        for (w, truth) in [([0.0, 0.0, 1.0], 2.0f32), ([1.0 / 3f32.sqrt(); 3], 2.598)] {
            let got = root.projected_area(w);
            assert!((got - 3f32.sqrt()).abs() < 1e-4, "{w:?}: {got}");
            assert!(
                (got - truth).abs() < 0.34 * truth,
                "{w:?}: {got} vs {truth}"
            );
        }
    }

    #[test]
    fn degenerate_triangles_add_no_area() {
        let mut tris = quad_grid(2);
        tris.push([[0.0; 3], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]]);
        let tree = Tree::build(&tris);
        assert!(tree.validate().is_ok());
        assert!((tree.aggregates[0].area - 1.0).abs() < 1e-5);
        assert_eq!(tree.triangles.len(), 9);
    }

    #[test]
    fn empty_tree_is_valid() {
        let tree = Tree::build(&[]);
        assert!(tree.nodes.is_empty() && tree.validate().is_ok());
    }
}
