//! Packets: up to [`PACKET`] any-hit rays that share one origin and one cutoff (the rays of one
//! vertex), traced through the tree together.
//!
//! A vertex's rays all start at the same point on the surface, so they enter the same boxes
//! around it: traced one by one, each ray descends from the root through every box that holds
//! the origin and tests the same adjacent triangles, and that descent was most of a ray's cost
//! (a ray with tfar → 0 still cost most of a full AO ray in Embree: docs/measured-choices.md). A packet makes
//! that descent once: each node is visited once with the mask of rays that reached it, a box that
//! holds the origin is entered by every active ray without a test, the child boxes are tested
//! only for the groups of lanes that still have active rays, and a ray leaves every mask as soon
//! as it hits (Wald et al., "Interactive Rendering with Coherent Ray Tracing", 2001, for packets;
//! here the coherence is the shared origin, not the directions).
//!
//! **Same answers as single rays, bit for bit.** Each lane performs exactly the operations of
//! [`super::traverse`] for its ray: the slab test of `Prepared::slab4` (near and far planes
//! chosen by the sign of the reciprocal direction, the far distance scaled by 1 + 2γ₃) and the
//! two-sided Möller–Trumbore test of `hits_block`, whose origin-only terms (`s = o − v0`,
//! `q = s × e1`, `e2 · q`) are computed once per triangle with the same roundings. Culling by a
//! box is conservative in both, and an any-hit answer does not depend on the order in which
//! triangles are tested, so every ray's answer equals [`super::Bvh::occluded`]'s (tests compare
//! on random scenes and on shared meshes).
//!
//! Lanes come in groups of [`PacketLanes::W`]: 8 for [`Portable`] (loops the compiler vectorizes)
//! and [`Avx2`](crate::cpu::Avx2), 16 for [`Avx512`](crate::cpu::Avx512). All three give the same bits per lane (no fused
//! multiply-add); a value of the SIMD types proves the CPU has the instructions.

use super::near::{Near, NoSkip, Skip, TOP};
use super::{Bvh, WideNode, EMPTY, WIDTH};
use crate::math::{cross, dot, sub};

/// Rays per packet (one bit each in a `u64` mask).
pub const PACKET: usize = 64;

/// 1 + 2γ₃ for f32, as in [`super::traverse`].
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Up to [`PACKET`] rays `o + t·d`, `0 ≤ t ≤ tmax`, in lanes (structure of arrays).
#[derive(Clone, Debug)]
#[repr(C, align(64))]
pub struct Packet {
    d: [[f32; PACKET]; 3],
    /// `1/d`, with components below 1e-30 in magnitude replaced by ±1e-30 first (as
    /// `traverse::Prepared` does, so no `0·∞` NaN appears).
    inv: [[f32; PACKET]; 3],
    o: [f32; 3],
    tmax: f32,
    len: usize,
    /// A plane `n·x = h` that no ray of the packet can reach below (see [`Packet::above`]).
    floor: Option<([f32; 3], f32)>,
}

impl Packet {
    /// The rays from `origin` along `dirs` (at most [`PACKET`]) with cutoff `tmax`.
    pub fn new(origin: [f32; 3], dirs: &[[f32; 3]], tmax: f32) -> Packet {
        assert!(dirs.len() <= PACKET, "{} rays in one packet", dirs.len());
        let mut p = Packet {
            d: [[0.0; PACKET]; 3],
            inv: [[1e30; PACKET]; 3],
            o: origin,
            tmax,
            len: dirs.len(),
            floor: None,
        };
        for (l, dir) in dirs.iter().enumerate() {
            for (a, &c) in dir.iter().enumerate() {
                let tiny = if c.abs() < 1e-30 {
                    1e-30f32.copysign(c)
                } else {
                    c
                };
                p.d[a][l] = c;
                p.inv[a][l] = 1.0 / tiny;
            }
        }
        p
    }

    /// Declares that every ray of the packet goes into the half-space `n·x ≥ h` (up to
    /// rounding far below the margin the caller puts into `h`): boxes and triangles that lie
    /// wholly below the plane are then skipped without testing a ray against them — the
    /// hemisphere test of Wassenius (eq. 2) applied to a packet. Since no ray could hit them,
    /// this never changes an answer (tests check).
    pub fn above(mut self, n: [f32; 3], h: f32) -> Packet {
        self.floor = Some((n, h));
        self
    }

    /// The mask of all rays.
    pub fn all(&self) -> u64 {
        if self.len == PACKET {
            u64::MAX
        } else {
            (1u64 << self.len) - 1
        }
    }
}

/// The terms of the Möller–Trumbore test that depend only on the triangle and the origin.
#[derive(Clone, Copy, Debug)]
pub struct TriangleTerms {
    e1: [f32; 3],
    e2: [f32; 3],
    /// `o − v0`.
    s: [f32; 3],
    /// `s × e1`.
    q: [f32; 3],
    /// `e2 · q`.
    e2q: f32,
}

impl TriangleTerms {
    fn new(o: [f32; 3], v0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> TriangleTerms {
        let s = sub(o, v0);
        let q = cross(s, e1);
        TriangleTerms {
            e1,
            e2,
            s,
            q,
            e2q: dot(e2, q),
        }
    }
}

/// The lane tests. Each runs over the groups of [`PacketLanes::W`] lanes that hold a ray of
/// `mask` and answers with the bits of the rays of `mask` that pass (bit `l` = ray `l`).
pub trait PacketLanes: Copy {
    /// Lanes per group (8 or 16; divides [`PACKET`]).
    const W: usize;
    /// Which rays enter the box `lo..hi` within their segment (the slab test).
    fn slab(self, p: &Packet, mask: u64, lo: [f32; 3], hi: [f32; 3]) -> u64;
    /// Which rays hit the triangle (two-sided Möller–Trumbore, `0 ≤ t ≤ tmax`).
    fn triangle(self, p: &Packet, mask: u64, t: &TriangleTerms) -> u64;
}

/// Runs `test` on the first lane of every group of `w` lanes that has a ray in `mask`; the
/// groups' bits, restricted to `mask`.
#[inline(always)]
fn over_groups(w: usize, mask: u64, mut test: impl FnMut(usize) -> u32) -> u64 {
    let group = (1u64 << w) - 1;
    let mut out = 0u64;
    let mut first = 0;
    while first < PACKET {
        let m = (mask >> first) & group;
        if m != 0 {
            out |= (test(first) as u64 & m) << first;
        }
        first += w;
    }
    out
}

/// Plain loops over 8 lanes (any CPU).
#[derive(Clone, Copy, Debug)]
pub struct Portable;

impl PacketLanes for Portable {
    const W: usize = 8;

    #[inline(always)]
    fn slab(self, p: &Packet, mask: u64, lo: [f32; 3], hi: [f32; 3]) -> u64 {
        over_groups(Self::W, mask, |first| Portable::slab8(p, first, lo, hi))
    }

    #[inline(always)]
    fn triangle(self, p: &Packet, mask: u64, t: &TriangleTerms) -> u64 {
        over_groups(Self::W, mask, |first| Portable::triangle8(p, first, t))
    }
}

impl Portable {
    #[inline(always)]
    fn slab8(p: &Packet, first: usize, lo: [f32; 3], hi: [f32; 3]) -> u32 {
        let mut bits = 0u32;
        for k in 0..8 {
            let l = first + k;
            let (mut t0, mut t1) = (0.0f32, p.tmax);
            for a in 0..3 {
                let inv = p.inv[a][l];
                let (near, far) = if inv < 0.0 {
                    (hi[a], lo[a])
                } else {
                    (lo[a], hi[a])
                };
                let tn = (near - p.o[a]) * inv;
                let tf = (far - p.o[a]) * inv * FAR_SCALE;
                t0 = if tn > t0 { tn } else { t0 };
                t1 = if tf < t1 { tf } else { t1 };
            }
            bits |= ((t0 <= t1) as u32) << k;
        }
        bits
    }

    #[inline(always)]
    fn triangle8(p: &Packet, first: usize, t: &TriangleTerms) -> u32 {
        let mut bits = 0u32;
        for k in 0..8 {
            let l = first + k;
            let d = [p.d[0][l], p.d[1][l], p.d[2][l]];
            let pv = cross(d, t.e2);
            let inv = 1.0 / dot(t.e1, pv);
            let u = dot(t.s, pv) * inv;
            let v = dot(d, t.q) * inv;
            let tt = t.e2q * inv;
            let hit = (0.0..=1.0).contains(&u)
                & (v >= 0.0)
                & (u + v <= 1.0)
                & (0.0..=p.tmax).contains(&tt);
            bits |= (hit as u32) << k;
        }
        bits
    }
}

/// The x86 forms, written once over a vector type by a macro: `$mod` names the instruction
/// set's ops module in [`crate::cpu`] (its vector type, lanes and operations).
#[cfg(target_arch = "x86_64")]
macro_rules! x86_lanes {
    ($name:ty, $mod:ident, $feature:literal) => {
        mod $mod {
            use super::{Packet, TriangleTerms, FAR_SCALE};
            use crate::cpu::$mod as x;

            #[inline]
            #[target_feature(enable = $feature)]
            fn load(row: &[f32; super::PACKET], first: usize) -> x::V {
                assert!(first + x::W <= super::PACKET);
                // SAFETY: `first + W` lanes are within the row (checked above).
                unsafe { x::load(row.as_ptr().add(first)) }
            }

            /// [`super::PacketLanes::slab`] over every group with a ray in `mask`.
            #[target_feature(enable = $feature)]
            pub fn slab_mask(p: &Packet, mask: u64, lo: [f32; 3], hi: [f32; 3]) -> u64 {
                super::over_groups(x::W, mask, |first| slab(p, first, lo, hi))
            }

            /// [`super::PacketLanes::triangle`] over every group with a ray in `mask`.
            #[target_feature(enable = $feature)]
            pub fn triangle_mask(p: &Packet, mask: u64, t: &TriangleTerms) -> u64 {
                super::over_groups(x::W, mask, |first| triangle(p, first, t))
            }

            #[inline]
            #[target_feature(enable = $feature)]
            fn slab(p: &Packet, first: usize, lo: [f32; 3], hi: [f32; 3]) -> u32 {
                let mut t0 = x::set1(0.0);
                let mut t1 = x::set1(p.tmax);
                for a in 0..3 {
                    let inv = load(&p.inv[a], first);
                    // Near plane: hi where inv < 0, lo elsewhere (by the sign bit; inv is never
                    // ±0 or NaN).
                    let near = x::blend(x::set1(lo[a]), x::set1(hi[a]), inv);
                    let far = x::blend(x::set1(hi[a]), x::set1(lo[a]), inv);
                    let o = x::set1(p.o[a]);
                    let tn = x::mul(x::sub(near, o), inv);
                    let tf = x::mul(x::mul(x::sub(far, o), inv), x::set1(FAR_SCALE));
                    // max(a, b) is `a > b ? a : b`, min(a, b) `a < b ? a : b`: a NaN lane
                    // keeps the running bound, as the scalar form does.
                    t0 = x::max(tn, t0);
                    t1 = x::min(tf, t1);
                }
                x::le(t0, t1)
            }

            #[inline]
            #[target_feature(enable = $feature)]
            fn triangle(p: &Packet, first: usize, t: &TriangleTerms) -> u32 {
                let d = [0, 1, 2].map(|a| load(&p.d[a], first));
                let e2 = t.e2.map(|x| x::set1(x));
                // p = d × e2, lane by lane as `math::cross`.
                let pv = [
                    x::sub(x::mul(d[1], e2[2]), x::mul(d[2], e2[1])),
                    x::sub(x::mul(d[2], e2[0]), x::mul(d[0], e2[2])),
                    x::sub(x::mul(d[0], e2[1]), x::mul(d[1], e2[0])),
                ];
                let dot_c = |c: [f32; 3], v: &[x::V; 3]| {
                    x::add(
                        x::add(x::mul(x::set1(c[0]), v[0]), x::mul(x::set1(c[1]), v[1])),
                        x::mul(x::set1(c[2]), v[2]),
                    )
                };
                let det = dot_c(t.e1, &pv);
                let inv = x::div(x::set1(1.0), det);
                let u = x::mul(dot_c(t.s, &pv), inv);
                // d · q with d in the lanes: the same order, d₀q₀ + d₁q₁ + d₂q₂.
                let dq = x::add(
                    x::add(x::mul(d[0], x::set1(t.q[0])), x::mul(d[1], x::set1(t.q[1]))),
                    x::mul(d[2], x::set1(t.q[2])),
                );
                let v = x::mul(dq, inv);
                let tt = x::mul(x::set1(t.e2q), inv);
                let zero = x::set1(0.0);
                let one = x::set1(1.0);
                x::ge(u, zero)
                    & x::le(u, one)
                    & x::ge(v, zero)
                    & x::le(x::add(u, v), one)
                    & x::ge(tt, zero)
                    & x::le(tt, x::set1(p.tmax))
            }
        }

        impl PacketLanes for $name {
            const W: usize = crate::cpu::$mod::W;
            #[inline(always)]
            fn slab(self, p: &Packet, mask: u64, lo: [f32; 3], hi: [f32; 3]) -> u64 {
                // SAFETY: a value of this type exists only on a CPU with the instructions
                // `$mod` is compiled for (see its `detect`).
                unsafe { $mod::slab_mask(p, mask, lo, hi) }
            }
            #[inline(always)]
            fn triangle(self, p: &Packet, mask: u64, t: &TriangleTerms) -> u64 {
                // SAFETY: as in `slab`.
                unsafe { $mod::triangle_mask(p, mask, t) }
            }
        }
    };
}

crate::cpu::x86_forms!(x86_lanes);

/// Counts of packet traversals, per ray (machine-independent: lanes of inactive rays are not
/// counted, whatever the group width).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PacketCounts {
    /// Nodes visited by a packet.
    pub nodes: u64,
    /// Ray–box tests of active rays (a box holding the origin is entered without one).
    pub ray_boxes: u64,
    /// Ray–triangle tests of active rays.
    pub ray_triangles: u64,
    /// Subtrees handed to single rays (see `alone`), and what those rays did there: nodes
    /// visited (each one 4-wide box test) and triangles tested (in blocks of 4).
    pub single: u64,
    pub single_nodes: u64,
    pub single_triangles: u64,
    /// Boxes and triangles skipped because they lie below the packet's floor.
    pub below: u64,
    /// Shared descent ([`super::near`]): groups of receivers, the nodes visited to collect
    /// their near sets and the triangles in them (once per group); ray–triangle tests of near
    /// triangles, slab tests of the boxes above a near triangle a ray hits, and child boxes
    /// the far half skipped as inside the group's ball (once per packet).
    pub groups: u64,
    pub group_nodes: u64,
    pub group_triangles: u64,
    pub near_triangles: u64,
    pub near_checks: u64,
    pub near_skipped: u64,
    /// Ray–box tests of boxes farther from the origin than the range (counted in tests only).
    pub beyond_range: u64,
}

crate::counts::add_fields!(PacketCounts {
    nodes,
    ray_boxes,
    ray_triangles,
    single,
    single_nodes,
    single_triangles,
    below,
    groups,
    group_nodes,
    group_triangles,
    near_triangles,
    near_checks,
    near_skipped,
    beyond_range
});

/// Whether the rays of `mask` should go on alone ([`Bvh::occluded_from`]) rather than as a
/// packet. Past the shared descent rays fan out: a node then costs a packet one lane group's
/// box test per child (four per group) where a single ray tests all four children at once, so
/// the rays go alone once there are fewer than `SPLIT` per active group.
#[inline(always)]
fn alone<L: PacketLanes>(mask: u64) -> bool {
    let group = (1u64 << L::W) - 1;
    let groups = (0..PACKET / L::W)
        .filter(|g| (mask >> (g * L::W)) & group != 0)
        .count() as u32;
    mask.count_ones() < SPLIT * groups
}

/// See [`alone`].
pub const SPLIT: u32 = 4;

/// Stack entries: each level of the tree leaves at most `WIDTH − 1` behind.
const STACK: usize = (WIDTH - 1) * super::build::MAX_DEPTH + WIDTH;

impl Bvh {
    /// Which of the rays in `active` hit a triangle within their segment (a subset of
    /// `active`); the same answer as [`Bvh::occluded`] for each ray. Inlined, so that the
    /// caller's `#[target_feature]` context compiles the lanes' tests into the traversal.
    #[inline(always)]
    pub fn occluded_packet<L: PacketLanes>(
        &self,
        lanes: L,
        p: &Packet,
        active: u64,
        counts: &mut PacketCounts,
    ) -> u64 {
        self.occluded_packet_skipping(lanes, p, active, NoSkip, counts)
    }

    /// [`Bvh::occluded_packet`] with a shared descent ([`super::near`]): the rays of `active`
    /// first test the triangles of `near` directly (a hit counted once the ray passes the slab
    /// tests of the boxes above the triangle), then the rest traverse the tree skipping the
    /// boxes inside `near`'s ball. The same answer per ray as [`Bvh::occluded_packet`].
    #[inline(always)]
    pub fn occluded_packet_near<L: PacketLanes>(
        &self,
        lanes: L,
        p: &Packet,
        active: u64,
        near: &Near,
        counts: &mut PacketCounts,
    ) -> u64 {
        let active = active & p.all();
        if active == 0 {
            return 0;
        }
        let mut hit = 0u64;
        for t in &near.triangles {
            let m = active & !hit;
            if m == 0 {
                return hit;
            }
            let tri = self.blocks[t.block as usize].lane(t.lane as usize);
            if let Some((n, h)) = p.floor {
                let [a, b, c] = tri.corners();
                if dot(n, a) < h && dot(n, b) < h && dot(n, c) < h {
                    counts.below += 1;
                    continue;
                }
            }
            let terms = TriangleTerms::new(p.o, tri.v0, tri.e1, tri.e2);
            counts.near_triangles += m.count_ones() as u64;
            let mut found = lanes.triangle(p, m, &terms);
            // The boxes above the triangle, up to the root: a ray that a traversal from the
            // root would have culled on the way does not count the hit.
            let mut s = t.slot;
            while found != 0 && s != TOP {
                let slot = near.slots[s as usize];
                let (lo, hi) = self.nodes[slot.node as usize].child_box(slot.child as usize);
                if !holds(lo, hi, p.o) {
                    counts.near_checks += found.count_ones() as u64;
                    found = lanes.slab(p, found, lo, hi);
                }
                s = slot.parent;
            }
            hit |= found;
        }
        if hit == active {
            return hit;
        }
        hit | self.occluded_packet_skipping(lanes, p, active & !hit, &near.ball, counts)
    }

    /// [`Bvh::occluded_packet`], skipping the child boxes `skip` names (and the triangles
    /// under them).
    #[inline(always)]
    fn occluded_packet_skipping<L: PacketLanes, S: Skip>(
        &self,
        lanes: L,
        p: &Packet,
        active: u64,
        skip: S,
        counts: &mut PacketCounts,
    ) -> u64 {
        let active = active & p.all();
        if self.nodes.is_empty() || active == 0 {
            return 0;
        }
        let mut hit = 0u64;
        // Each level leaves at most WIDTH − 1 entries behind: the bound of a single ray's stack.
        let mut stack = [(0u32, 0u64); STACK];
        stack[0] = (0, active);
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let (i, mask) = stack[sp];
            let mask = mask & !hit;
            if mask == 0 {
                continue;
            }
            if alone::<L>(mask) {
                // Too few rays left to share the work: each goes on alone.
                let mut m = mask;
                while m != 0 {
                    let l = m.trailing_zeros() as usize;
                    m &= m - 1;
                    counts.single += 1;
                    let ray = super::Ray {
                        origin: p.o,
                        dir: [p.d[0][l], p.d[1][l], p.d[2][l]],
                        tmax: p.tmax,
                    };
                    let mut single = super::traverse::SingleCounts::default();
                    if self.occluded_from(&ray, i, skip, &mut single) {
                        hit |= 1 << l;
                    }
                    counts.single_nodes += single.nodes;
                    counts.single_triangles += super::BLOCK as u64 * single.blocks;
                }
                if hit == active {
                    return hit;
                }
                continue;
            }
            counts.nodes += 1;
            let node = &self.nodes[i as usize];
            // Interior children reached, to be pushed far to near.
            let mut next = [(0.0f32, (0u32, 0u64)); WIDTH];
            let mut len = 0;
            for j in 0..WIDTH {
                if node.child[j] == EMPTY {
                    continue;
                }
                let m = mask & !hit;
                if m == 0 {
                    break;
                }
                let (lo, hi) = node.child_box(j);
                if skip.skips(lo, hi) {
                    counts.near_skipped += 1;
                    continue;
                }
                if p.floor.is_some_and(|(n, h)| box_below(lo, hi, n, h)) {
                    counts.below += 1;
                    continue;
                }
                let reached = if holds(lo, hi, p.o) {
                    m
                } else {
                    if cfg!(test) && p.tmax.is_finite() {
                        // What a test of the box's distance against the range, once per
                        // packet, would spare (measured in tests only).
                        let reach = p.tmax * (1.0 + 1e-5) + 1e-6;
                        if crate::math::box_distance2(lo, hi, p.o, p.o) > reach * reach {
                            counts.beyond_range += m.count_ones() as u64;
                        }
                    }
                    counts.ray_boxes += m.count_ones() as u64;
                    lanes.slab(p, m, lo, hi)
                };
                if reached == 0 {
                    continue;
                }
                if node.count[j] > 0 {
                    hit |= self.leaf(lanes, p, node, j, reached, counts);
                } else {
                    // The squared distance from the origin (0 inside): nearer boxes first.
                    let d = crate::math::box_distance2(lo, hi, p.o, p.o);
                    super::insert_far_first(&mut next, &mut len, (d, (node.child[j], reached)));
                }
            }
            if hit == active {
                return hit;
            }
            for &(_, (c, m)) in &next[..len] {
                stack[sp] = (c, m);
                sp += 1;
            }
        }
        hit
    }

    /// The rays of `mask` that hit a triangle of leaf child `j` of `node`.
    #[inline(always)]
    fn leaf<L: PacketLanes>(
        &self,
        lanes: L,
        p: &Packet,
        node: &WideNode,
        j: usize,
        mask: u64,
        counts: &mut PacketCounts,
    ) -> u64 {
        let first = node.child[j] as usize;
        let mut hit = 0u64;
        for b in first..first + node.count[j] as usize {
            let block = &self.blocks[b];
            for k in 0..super::BLOCK {
                let m = mask & !hit;
                if m == 0 {
                    return hit;
                }
                if self
                    .order
                    .get(super::BLOCK * b + k)
                    .is_none_or(|&t| t == EMPTY)
                {
                    continue;
                }
                let t = block.lane(k);
                if let Some((n, h)) = p.floor {
                    // The corners as the test sees them (v0 + e1, v0 + e2, rounded).
                    let [a, b, c] = t.corners();
                    if dot(n, a) < h && dot(n, b) < h && dot(n, c) < h {
                        counts.below += 1;
                        continue;
                    }
                }
                let terms = TriangleTerms::new(p.o, t.v0, t.e1, t.e2);
                counts.ray_triangles += m.count_ones() as u64;
                hit |= lanes.triangle(p, m, &terms);
            }
        }
        hit
    }
}

/// Whether every point of the box `lo..hi` has `n·x < h` (its farthest corner along `n`).
#[inline(always)]
fn box_below(lo: [f32; 3], hi: [f32; 3], n: [f32; 3], h: f32) -> bool {
    let far = [0, 1, 2].map(|a| if n[a] >= 0.0 { hi[a] } else { lo[a] });
    dot(n, far) < h
}

/// Whether the box `lo..hi` holds the point (every ray from it enters the box at t = 0).
#[inline(always)]
fn holds(lo: [f32; 3], hi: [f32; 3], o: [f32; 3]) -> bool {
    (0..3).all(|a| lo[a] <= o[a] && o[a] <= hi[a])
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bvh::traverse::tests::{soup, Rng};
    use crate::bvh::{BuildOptions, Ray};
    #[cfg(target_arch = "x86_64")]
    use crate::cpu::{Avx2, Avx512};

    /// Every ray of random packets, from points on triangles (as AO rays start) and from
    /// anywhere, against [`Bvh::occluded`]: the same answer per ray, for every lane type this
    /// CPU has; returns how many rays hit (so the test can check it is not vacuous).
    fn check<L: PacketLanes>(lanes: L) -> (u32, u32) {
        let mut rng = Rng(7);
        let (mut hits, mut rays) = (0, 0);
        for leaf in [1, 4, 8] {
            let tris = soup(&mut rng, 300);
            let bvh = Bvh::build(
                &tris,
                &BuildOptions {
                    max_leaf: leaf,
                    ..BuildOptions::default()
                },
            );
            for k in 0..300 {
                let origin = if k % 2 == 0 {
                    let t = tris[k % tris.len()];
                    let (u, v) = (rng.next() * 0.5, rng.next() * 0.5);
                    [0, 1, 2].map(|a| t[0][a] + u * (t[1][a] - t[0][a]) + v * (t[2][a] - t[0][a]))
                } else {
                    rng.point(0.7)
                };
                let n = [1, 7, 33, 64][k % 4];
                let dirs: Vec<[f32; 3]> = (0..n).map(|_| rng.unit()).collect();
                let tmax = [f32::INFINITY, 0.3, 0.0, 0.05][k % 4 / 2 + (k % 3) % 2];
                let p = Packet::new(origin, &dirs, tmax);
                // Every other packet starts with some rays inactive.
                let active = if k % 2 == 0 {
                    p.all()
                } else {
                    p.all() & 0x5555_5555_5555_5555
                };
                let got = bvh.occluded_packet(lanes, &p, active, &mut PacketCounts::default());
                let (h, r) = against_single_rays(&bvh, origin, &dirs, tmax, active, got, leaf, k);
                hits += h;
                rays += r;
            }
        }
        (hits, rays)
    }

    /// Checks a packet's answer `got` over `active` ray by ray against single-ray traversal
    /// (and that no inactive ray is reported); returns the hits and the rays checked.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn against_single_rays(
        bvh: &Bvh,
        origin: [f32; 3],
        dirs: &[[f32; 3]],
        tmax: f32,
        active: u64,
        got: u64,
        leaf: usize,
        k: usize,
    ) -> (u32, u32) {
        assert_eq!(got & !active, 0, "inactive rays reported");
        let (mut hits, mut rays) = (0, 0);
        for (l, &dir) in dirs.iter().enumerate() {
            if active >> l & 1 == 0 {
                continue;
            }
            let want = bvh.occluded(&Ray { origin, dir, tmax });
            assert_eq!(got >> l & 1 == 1, want, "leaf {leaf}, packet {k}, ray {l}");
            hits += want as u32;
            rays += 1;
        }
        (hits, rays)
    }

    #[test]
    fn packets_answer_as_single_rays_do() {
        let (hits, rays) = check(Portable);
        assert!(
            hits > rays / 10 && hits < rays - rays / 10,
            "{hits} of {rays}"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(lanes) = Avx2::detect() {
                assert_eq!(check(lanes), (hits, rays));
            }
            if let Some(lanes) = Avx512::detect() {
                assert_eq!(check(lanes), (hits, rays));
            }
            // The AVX-512 body over 16 emulated lanes, on any AVX2 CPU.
            if let Some(lanes) = crate::cpu::Emu16::detect() {
                assert_eq!(check(lanes), (hits, rays));
            }
        }
    }

    #[test]
    fn the_simd_lanes_equal_the_portable_ones_on_every_lane() {
        #[cfg(target_arch = "x86_64")]
        {
            let mut rng = Rng(3);
            let tris = soup(&mut rng, 50);
            let mut compared = 0;
            for k in 0..2000 {
                let dirs: Vec<[f32; 3]> = (0..PACKET).map(|_| rng.unit()).collect();
                let p = Packet::new(rng.point(0.6), &dirs, [f32::INFINITY, 0.2][k % 2]);
                let t = tris[k % tris.len()];
                let terms = TriangleTerms::new(p.o, t[0], sub(t[1], t[0]), sub(t[2], t[0]));
                let (a, b) = (rng.point(0.5), rng.point(0.5));
                let lo = [0, 1, 2].map(|i| a[i].min(b[i]));
                let hi = [0, 1, 2].map(|i| a[i].max(b[i]));
                let mask = [u64::MAX, 0x00ff_0000_f0f0_0001][k % 2];
                let want = (
                    Portable.slab(&p, mask, lo, hi),
                    Portable.triangle(&p, mask, &terms),
                );
                if let Some(l) = Avx2::detect() {
                    assert_eq!(
                        (l.slab(&p, mask, lo, hi), l.triangle(&p, mask, &terms)),
                        want
                    );
                    compared += 1;
                }
                if let Some(l) = Avx512::detect() {
                    assert_eq!(
                        (l.slab(&p, mask, lo, hi), l.triangle(&p, mask, &terms)),
                        want
                    );
                    compared += 1;
                }
                if let Some(l) = crate::cpu::Emu16::detect() {
                    assert_eq!(
                        (l.slab(&p, mask, lo, hi), l.triangle(&p, mask, &terms)),
                        want,
                        "AVX-512 body, emulated"
                    );
                    compared += 1;
                }
            }
            assert!(compared > 0 || !crate::cpu::Level::Avx2Fma.is_available());
        }
    }
}
