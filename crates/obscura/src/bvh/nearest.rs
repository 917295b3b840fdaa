//! Nearest-point queries for transfer baking ([`crate::bake::transfer`]): the closest hit of a
//! segment, and the closest triangle to a point.
//!
//! Both are the textbook branch-and-bound traversals over the wide tree (pbrt-v4's closest-hit
//! loop; Ericson, *Real-Time Collision Detection*, 6.3 for the point query): children are
//! visited near to far and a subtree is skipped once its box cannot hold anything nearer than
//! the best found so far. The boxes are the tree's (f32, in whatever frame it was built in);
//! the exact test of a candidate triangle is the caller's, so that it can work on the mesh's
//! own f64 positions and return its distance in the tree's units. Ties go to the lower input
//! triangle index, so answers do not depend on the tree's shape.

use super::traverse::{Prepared, Ray};
use super::{Bvh, WideNode, BLOCK, EMPTY, WIDTH};

/// Stack bound: each level leaves at most `WIDTH − 1` entries behind.
const STACK: usize = (WIDTH - 1) * super::build::MAX_DEPTH + WIDTH;

/// The best candidate so far: `(input triangle index, key)`.
type Best = Option<(u32, f64)>;

/// Relative slack on distances when pruning by boxes (f32 boxes around f64 triangles).
const SLACK: f32 = 1e-5;

impl Bvh {
    /// The triangle whose exact hit is nearest along `ray` (`0 ≤ t ≤ ray.tmax`):
    /// `hit(triangle)` returns the distance of the caller's exact hit, if any, in units of
    /// `|ray.dir|`; the answer is `(input triangle index, t)`. `None` when nothing is hit.
    pub fn nearest_hit(
        &self,
        ray: &Ray,
        mut hit: impl FnMut(u32) -> Option<f64>,
    ) -> Option<(u32, f64)> {
        let slack = |t: f32| t * (1.0 + SLACK) + SLACK;
        let bound = |best: Best| best.map_or(ray.tmax, |(_, t)| t as f32);
        self.best_first(
            |entry: f32, best| entry > slack(bound(best)),
            |n, best| {
                let r = Prepared::new(&Ray {
                    tmax: slack(bound(best)),
                    ..*ray
                });
                r.slab4(n)
            },
            |tj, _| tj != f32::INFINITY,
            |tri| hit(tri).filter(|&th| th >= 0.0 && th <= ray.tmax as f64),
        )
    }

    /// The triangle nearest to `p` (in the tree's frame): `distance2(triangle)` returns the
    /// caller's exact squared distance from the point to it, in the tree's units; the answer is
    /// `(input triangle index, squared distance)`. `None` for an empty tree.
    pub fn closest_triangle(
        &self,
        p: [f32; 3],
        mut distance2: impl FnMut(u32) -> f64,
    ) -> Option<(u32, f64)> {
        let beyond = |d2: f64, best: Best| {
            best.is_some_and(|(_, b)| d2 > b * (1.0 + 4.0 * SLACK as f64) + 1e-12)
        };
        self.best_first(
            beyond,
            |n, _| {
                std::array::from_fn(|j| {
                    let (lo, hi) = n.child_box(j);
                    (0..3)
                        .map(|a| {
                            let d = (lo[a] as f64 - p[a] as f64)
                                .max(p[a] as f64 - hi[a] as f64)
                                .max(0.0);
                            d * d
                        })
                        .sum()
                })
            },
            |dj, best| !beyond(dj, best),
            |tri| Some(distance2(tri)).filter(|d| d.is_finite()),
        )
    }

    /// The branch-and-bound walk of both queries, keeping the best candidate `(input triangle
    /// index, key)`, the lower key winning and ties going to the lower index. An entry popped
    /// with `pruned(key, best)` is skipped; a node's children get their keys from
    /// `keys(node, best)` when it is popped, and each non-empty child is taken at its turn if
    /// `reached(key, best)` (with the best as it is then): a leaf's triangles are the
    /// candidates `candidate(triangle)` (a key, or `None` where it does not count), an interior
    /// child is pushed so that the children are visited near to far.
    #[inline(always)]
    fn best_first<K: PartialOrd + Copy + Default>(
        &self,
        pruned: impl Fn(K, Best) -> bool,
        mut keys: impl FnMut(&WideNode, Best) -> [K; WIDTH],
        reached: impl Fn(K, Best) -> bool,
        mut candidate: impl FnMut(u32) -> Option<f64>,
    ) -> Best {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best: Best = None;
        let mut stack = [(0u32, K::default()); STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let (node, entry) = stack[sp];
            if pruned(entry, best) {
                continue;
            }
            let n = &self.nodes[node as usize];
            let key = keys(n, best);
            let mut next = [(K::default(), 0u32); WIDTH];
            let mut len = 0;
            for (j, &kj) in key.iter().enumerate() {
                if n.child[j] == EMPTY || !reached(kj, best) {
                    continue;
                }
                if n.count[j] > 0 {
                    for tri in self.leaf_triangles(n.child[j], n.count[j]) {
                        let Some(v) = candidate(tri) else { continue };
                        let better = match best {
                            None => true,
                            Some((bt, b)) => v < b || (v == b && tri < bt),
                        };
                        if better {
                            best = Some((tri, v));
                        }
                    }
                } else {
                    super::insert_far_first(&mut next, &mut len, (kj, n.child[j]));
                }
            }
            for &(kj, c) in &next[..len] {
                stack[sp] = (c, kj);
                sp += 1;
            }
        }
        best
    }

    /// The input triangle indices of a leaf: `count` blocks from block `first`, padding
    /// skipped.
    fn leaf_triangles(&self, first: u32, count: u32) -> impl Iterator<Item = u32> + '_ {
        let blocks = first as usize..(first + count) as usize;
        self.order[BLOCK * blocks.start..BLOCK * blocks.end]
            .iter()
            .copied()
            .filter(|&t| t != EMPTY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::traverse::closest_point_on_triangle;
    use crate::bvh::BuildOptions;

    fn soup() -> Vec<[[f32; 3]; 3]> {
        let m = crate::testing::random_soup(300, 7);
        m.triangles
            .iter()
            .map(|t| t.map(|i| m.positions[i as usize].map(|c| c as f32)))
            .collect()
    }

    fn f64s(p: [f32; 3]) -> [f64; 3] {
        p.map(|c| c as f64)
    }

    /// Möller–Trumbore in f64, two-sided.
    fn exact_hit(t: &[[f32; 3]; 3], o: [f32; 3], d: [f32; 3]) -> Option<f64> {
        use crate::math::{cross, dot, sub};
        let [a, b, c] = t.map(f64s);
        let (o, d) = (f64s(o), f64s(d));
        let (e1, e2) = (sub(b, a), sub(c, a));
        let p = cross(d, e2);
        let det = dot(e1, p);
        let s = sub(o, a);
        let u = dot(s, p) / det;
        let q = cross(s, e1);
        let v = dot(d, q) / det;
        let t = dot(e2, q) / det;
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t >= 0.0).then_some(t)
    }

    #[test]
    fn nearest_hits_and_closest_triangles_equal_brute_force() {
        let tris = soup();
        let bvh = Bvh::build(&tris, &BuildOptions::default());
        let mut rng = crate::testing::Lcg(3);
        for _ in 0..500 {
            let o = [0; 3].map(|_| (rng.next_f64() * 2.0 - 1.0) as f32);
            let d = [0; 3].map(|_| (rng.next_f64() * 2.0 - 1.0) as f32);
            let ray = Ray {
                origin: o,
                dir: d,
                tmax: 2.0,
            };
            let brute = (0..tris.len() as u32)
                .filter_map(|i| exact_hit(&tris[i as usize], o, d).map(|t| (i, t)))
                .filter(|&(_, t)| t <= 2.0)
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            let got = bvh.nearest_hit(&ray, |i| exact_hit(&tris[i as usize], o, d));
            assert_eq!(got, brute);

            let d2 = |i: u32| {
                let [a, b, c] = tris[i as usize].map(f64s);
                let q = closest_point_on_triangle(f64s(o), a, b, c);
                (0..3).map(|k| (q[k] - o[k] as f64).powi(2)).sum::<f64>()
            };
            let brute = (0..tris.len() as u32)
                .map(|i| (i, d2(i)))
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            assert_eq!(bvh.closest_triangle(o, d2), brute);
        }
    }
}
