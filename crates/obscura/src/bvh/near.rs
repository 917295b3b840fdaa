//! Shared descent: the triangles near a group of receivers, collected once for the group and
//! tested by every ray of the group directly, so that no ray descends into the small boxes
//! around its origin.
//!
//! Take any ball B. Its *near set* is every triangle under a *maximal* box that lies wholly
//! inside B (a child box inside B whose ancestors' boxes are not). A traversal that skips every
//! child box lying inside B then reaches exactly the triangles not in the near set, so
//!
//! ```text
//! hit(ray) = (some near triangle is hit) or (the traversal skipping boxes inside B hits)
//! ```
//!
//! holds for every ray whatever its origin, with the same box test deciding "inside" in both
//! halves (it is evaluated on the same stored box with the same code, so it cannot disagree).
//! What a traversal from the root also requires of a triangle before testing it is that the ray
//! pass the slab tests of every box above it; a near triangle a ray hits is therefore counted
//! only once the ray has passed the slab tests of its boxes (each box holding the origin is
//! passed without one, as in the packet traversal). The answer per ray is then the same
//! any-hit boolean as [`Bvh::occluded`]'s, bit for bit, for any ball, group and order: which
//! triangles the two halves test depends on B, what each test answers does not.
//!
//! The ball is the group's business: about the ray origins of a few receivers that lie close
//! together, with a radius somewhat beyond them ([`crate::rays`] chooses it).
//!
//! It does not pay (the ray bakes leave it off, see `rays::SHARED`): a packet from the root
//! already makes the descent once for 64 rays, and what each ray still does there, the slab
//! tests of the boxes beside its origin and of the few triangles in the leaves it enters,
//! depends on its direction. Testing the near set instead trades those (a few per tree level
//! inside the ball) for every near triangle (as many as the ball's area holds).

use super::{Bvh, WideNode, BLOCK, EMPTY, WIDTH};

/// A ball `|x − center|² ≤ r2`, in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    pub center: [f64; 3],
    pub r2: f64,
}

impl Ball {
    /// Whether the box `lo..hi` lies wholly inside the ball (its farthest corner does). An empty
    /// box (`lo > hi`) is not inside. Both halves of a shared traversal call this on the same
    /// stored box, so they agree on every box.
    #[inline(always)]
    pub fn holds_box(&self, lo: [f32; 3], hi: [f32; 3]) -> bool {
        let mut d2 = 0.0f64;
        for a in 0..3 {
            let c = self.center[a];
            let g = (hi[a] as f64 - c).max(c - lo[a] as f64);
            d2 += g * g;
        }
        lo[0] <= hi[0] && d2 <= self.r2
    }

    /// Whether the box may meet the ball: its nearest point is within the radius raised by a
    /// relative 1e-9, far above the f64 rounding of either test, so that a box holding one that
    /// [`Ball::holds_box`] finds inside always meets the ball.
    #[inline(always)]
    fn meets_box(&self, lo: [f32; 3], hi: [f32; 3]) -> bool {
        let mut d2 = 0.0f64;
        for a in 0..3 {
            let c = self.center[a];
            let g = (lo[a] as f64 - c).max(c - hi[a] as f64).max(0.0);
            d2 += g * g;
        }
        d2 <= self.r2 * (1.0 + 1e-9)
    }
}

/// Skipping boxes in a traversal: [`NoSkip`] (plain traversal) or a [`Ball`] (the far half of a
/// shared one).
pub trait Skip: Copy {
    /// Whether the traversal skips the child box `lo..hi`.
    fn skips(self, lo: [f32; 3], hi: [f32; 3]) -> bool;
}

/// Skips nothing (compiles away).
#[derive(Clone, Copy, Debug)]
pub struct NoSkip;

impl Skip for NoSkip {
    #[inline(always)]
    fn skips(self, _: [f32; 3], _: [f32; 3]) -> bool {
        false
    }
}

impl Skip for &Ball {
    #[inline(always)]
    fn skips(self, lo: [f32; 3], hi: [f32; 3]) -> bool {
        self.holds_box(lo, hi)
    }
}

/// No slot above (a child of the root).
pub(super) const TOP: u32 = u32::MAX;

/// A child slot of the tree that the near set hangs from: node, child index, and the index of
/// the slot above it in [`Near::slots`] ([`TOP`] for a child of the root).
#[derive(Clone, Copy, Debug)]
pub(super) struct Slot {
    pub node: u32,
    pub child: u8,
    pub parent: u32,
}

/// One near triangle: its block and lane, and the slot of its leaf.
#[derive(Clone, Copy, Debug)]
pub(super) struct NearTriangle {
    pub block: u32,
    pub lane: u8,
    pub slot: u32,
}

/// The near set of a ball (see the module docs): its triangles, and the slots of the boxes
/// above each (the chain a ray's slab tests must pass).
#[derive(Clone, Debug)]
pub struct Near {
    pub ball: Ball,
    pub(super) slots: Vec<Slot>,
    pub(super) triangles: Vec<NearTriangle>,
    /// Nodes visited to collect it.
    pub nodes_visited: u64,
}

impl Near {
    /// Triangles in the near set.
    pub(crate) fn len(&self) -> usize {
        self.triangles.len()
    }
}

impl Bvh {
    /// The near set of `ball`: a descent through the boxes that meet it, taking everything
    /// under each box inside it.
    pub fn near(&self, ball: Ball) -> Near {
        let mut near = Near {
            ball,
            slots: Vec::new(),
            triangles: Vec::new(),
            nodes_visited: 0,
        };
        if self.nodes.is_empty() {
            return near;
        }
        // (node, slot above it, whether its box is inside: then every child is taken).
        let mut stack = vec![(0u32, TOP, false)];
        while let Some((i, parent, inside)) = stack.pop() {
            near.nodes_visited += 1;
            let node: &WideNode = &self.nodes[i as usize];
            for j in 0..WIDTH {
                if node.child[j] == EMPTY {
                    continue;
                }
                let (lo, hi) = node.child_box(j);
                let take = inside || ball.holds_box(lo, hi);
                if !take && (node.count[j] > 0 || !ball.meets_box(lo, hi)) {
                    // A leaf the far half tests, or a box with nothing inside the ball.
                    continue;
                }
                let slot = near.slots.len() as u32;
                near.slots.push(Slot {
                    node: i,
                    child: j as u8,
                    parent,
                });
                if node.count[j] == 0 {
                    stack.push((node.child[j], slot, take));
                    continue;
                }
                let first = node.child[j] as usize;
                for b in first..first + node.count[j] as usize {
                    for k in 0..BLOCK {
                        if self.order.get(BLOCK * b + k).is_some_and(|&t| t != EMPTY) {
                            near.triangles.push(NearTriangle {
                                block: b as u32,
                                lane: k as u8,
                                slot,
                            });
                        }
                    }
                }
            }
        }
        near
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::packet::{Packet, PacketCounts, PacketLanes, Portable};
    use crate::bvh::traverse::tests::{soup, Rng};
    use crate::bvh::BuildOptions;

    /// Random packets from points on triangles and anywhere, each with a random ball (about the
    /// origin, beside it, or not holding it; small to large), against [`Bvh::occluded`] ray by
    /// ray; returns (hits, rays, near triangle tests) so the test can check it is not vacuous.
    fn check<L: PacketLanes>(lanes: L) -> (u32, u32, u64) {
        let mut rng = Rng(11);
        let (mut hits, mut rays, mut near_tests) = (0, 0, 0);
        for leaf in [1, 4, 8] {
            let tris = soup(&mut rng, 400);
            let options = BuildOptions {
                max_leaf: leaf,
                ..BuildOptions::default()
            };
            let bvh = Bvh::build(&tris, &options);
            for k in 0..300 {
                let origin = if k % 3 != 2 {
                    let t = tris[k % tris.len()];
                    let (u, v) = (rng.next() * 0.5, rng.next() * 0.5);
                    [0, 1, 2].map(|a| t[0][a] + u * (t[1][a] - t[0][a]) + v * (t[2][a] - t[0][a]))
                } else {
                    rng.point(0.7)
                };
                let shift = [0.0, 0.02, 0.3][k % 3];
                let center = [0, 1, 2].map(|a| (origin[a] + shift * (rng.next() - 0.5)) as f64);
                let radius: f64 = [0.0, 0.01, 0.05, 0.2, 2.0][k % 5];
                let near = bvh.near(Ball {
                    center,
                    r2: radius * radius,
                });
                let n = [1, 9, 40, 64][k % 4];
                let dirs: Vec<[f32; 3]> = (0..n).map(|_| rng.unit()).collect();
                let tmax = [f32::INFINITY, 0.3, 0.0, 0.05][k % 4 / 2 + (k % 3) % 2];
                let p = Packet::new(origin, &dirs, tmax);
                let active = if k % 2 == 0 {
                    p.all()
                } else {
                    p.all() & 0x3333_3333_3333_3333
                };
                let mut counts = PacketCounts::default();
                let got = bvh.occluded_packet_near(lanes, &p, active, &near, &mut counts);
                near_tests += counts.near_triangles;
                let (h, r) = crate::bvh::packet::tests::against_single_rays(
                    &bvh, origin, &dirs, tmax, active, got, leaf, k,
                );
                hits += h;
                rays += r;
            }
        }
        (hits, rays, near_tests)
    }

    #[test]
    fn shared_descent_answers_as_single_rays_do() {
        let want = check(Portable);
        let (hits, rays, near_tests) = want;
        assert!(
            hits > rays / 10 && hits < rays - rays / 10,
            "{hits} of {rays}"
        );
        assert!(near_tests > 1000, "{near_tests} near tests");
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(lanes) = crate::cpu::Avx2::detect() {
                assert_eq!(check(lanes), want);
            }
            if let Some(lanes) = crate::cpu::Avx512::detect() {
                assert_eq!(check(lanes), want);
            }
            if let Some(lanes) = crate::cpu::Emu16::detect() {
                assert_eq!(check(lanes), want);
            }
        }
    }

    #[test]
    fn the_near_set_is_what_the_far_half_skips() {
        // Every triangle is either in the near set or under a box the far half enters.
        let mut rng = Rng(5);
        let tris = soup(&mut rng, 300);
        let bvh = Bvh::build(&tris, &BuildOptions::default());
        for k in 0..50 {
            let c = rng.point(0.5).map(|x| x as f64);
            let r = [0.01, 0.1, 0.3, 1.0, 5.0][k % 5];
            let ball = Ball {
                center: c,
                r2: r * r,
            };
            let near = bvh.near(ball);
            let mut seen = vec![0u32; bvh.order.len()];
            for t in &near.triangles {
                seen[BLOCK * t.block as usize + t.lane as usize] += 1;
            }
            let mut stack = vec![0u32];
            while let Some(i) = stack.pop() {
                let node = &bvh.nodes[i as usize];
                for j in 0..WIDTH {
                    let (lo, hi) = node.child_box(j);
                    if node.child[j] == EMPTY || ball.holds_box(lo, hi) {
                        continue;
                    }
                    if node.count[j] == 0 {
                        stack.push(node.child[j]);
                        continue;
                    }
                    let first = node.child[j] as usize;
                    let slots = BLOCK * first..BLOCK * (first + node.count[j] as usize);
                    for (n, &t) in seen[slots.clone()].iter_mut().zip(&bvh.order[slots]) {
                        *n += (t != EMPTY) as u32;
                    }
                }
            }
            for (s, &n) in seen.iter().enumerate() {
                assert_eq!(n, (bvh.order[s] != EMPTY) as u32, "ball {k}, slot {s}");
            }
        }
    }
}
