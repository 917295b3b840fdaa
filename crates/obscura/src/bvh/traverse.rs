//! BVH queries: any-hit rays with a cutoff (occlusion) and the hemisphere test.
//!
//! - **Any hit**: does the ray `origin + t·dir`, `0 ≤ t ≤ tmax`, hit any triangle, from either
//!   side? Traversal is depth-first with an explicit stack; at a node all four children's boxes
//!   are slab-tested at once (Kay & Kajiya 1986, in the robust form of pbrt-v4: the far distance
//!   is scaled by 1 + 2γ₃ so rounding cannot miss a box the ray touches); leaves hit are tested
//!   at once, interior children hit are pushed far to near; the first triangle hit ends the
//!   query. Triangles use Möller–Trumbore without back-face culling, a block of four at once.
//!   [`Bvh::occluded_brute`] is the scalar reference over all triangles with the same triangle
//!   test; the two agree exactly.
//! - **Hemisphere test** ([`Bvh::reaches_into`]): does any triangle have a point inside a ball,
//!   on the positive side of a plane and (optionally) inside a cone about the plane's normal?
//!   Boxes of nodes, and of triangles before the exact test, are culled four at once by the
//!   box–ball distance (the range test), by the box's farthest corner along the plane normal (the
//!   hemisphere test of Wassenius, eq. 2) and by height against distance (the cone); a triangle
//!   is then clipped to the half-space, its distance to the ball's centre compared with the
//!   radius, and met with the cone exactly. The ray-traced mode uses it to prove that no ray of a
//!   vertex can hit anything within the range.

use super::build::MAX_DEPTH;
#[cfg(test)]
use super::near::NoSkip;
use super::near::Skip;
use super::{Bvh, Triangle, TriangleBlock, WideNode, BLOCK, EMPTY, WIDTH};
#[cfg(test)]
use crate::math::{cross, dot, sub};

/// A ray segment: `origin + t·dir` for `0 ≤ t ≤ tmax` (`tmax` may be infinite). `dir` need not
/// be unit length; `t` is then in units of `|dir|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: [f32; 3],
    pub dir: [f32; 3],
    pub tmax: f32,
}

/// The region `|x − center| ≤ radius` and `normal · x ≥ plane` (radius may be infinite), and,
/// when `cone > 0`, the cone `n̂ · (x − center) ≥ cone · |x − center|` (`n̂` = `normal`
/// normalized): the points a set of rays from `center` with `n̂ · dir ≥ cone` can reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hemisphere {
    pub center: [f32; 3],
    pub radius: f32,
    pub normal: [f32; 3],
    pub plane: f32,
    pub cone: f32,
}

/// What single rays did: nodes visited (each a 4-wide box test) and blocks of 4 triangles
/// tested.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SingleCounts {
    pub nodes: u64,
    pub blocks: u64,
}

/// 1 + 2γ₃ for f32 (pbrt-v4, "Robust ray–bounds intersections").
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// Stack slots: each level of the tree leaves at most `WIDTH − 1` entries behind.
const STACK: usize = (WIDTH - 1) * MAX_DEPTH + WIDTH;

/// Stack slots tried first: enough for trees some 20 wide levels deep.
const SMALL_STACK: usize = 64;

/// A ray with what every box test reuses: the reciprocal direction (zero components replaced by
/// a tiny value of the same sign, so that no `0 · ∞` NaN appears) and, per axis, which side of a
/// box the ray enters (`near[a]` indexes [`WideNode::bounds`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Prepared {
    ray: Ray,
    inv: [f32; 3],
    near: [usize; 3],
}

impl Prepared {
    #[inline(always)]
    pub(super) fn new(ray: &Ray) -> Prepared {
        let inv = ray.dir.map(|c| {
            let c = if c.abs() < 1e-30 {
                1e-30f32.copysign(c)
            } else {
                c
            };
            1.0 / c
        });
        Prepared {
            ray: *ray,
            inv,
            near: [0, 1, 2].map(|a| 2 * a + (inv[a] < 0.0) as usize),
        }
    }

    /// Entry distances into the four child boxes; `+∞` where the segment misses one.
    ///
    /// Written lane by lane on arrays so that it compiles to 4-wide SIMD; `max`/`min` as
    /// compare-and-select (a NaN lane keeps the running bound). Selecting the near and far
    /// planes by the ray's direction signs, rather than by min/max of both, is what makes an
    /// empty box (`lo = +∞ > hi = −∞`) a miss.
    #[inline(always)]
    pub(super) fn slab4(&self, n: &WideNode) -> [f32; WIDTH] {
        let mut t0 = [0.0f32; WIDTH];
        let mut t1 = [self.ray.tmax; WIDTH];
        for a in 0..3 {
            let near = &n.bounds[self.near[a]];
            let far = &n.bounds[self.near[a] ^ 1];
            for j in 0..WIDTH {
                let tn = (near[j] - self.ray.origin[a]) * self.inv[a];
                let tf = (far[j] - self.ray.origin[a]) * self.inv[a] * FAR_SCALE;
                t0[j] = if tn > t0[j] { tn } else { t0[j] };
                t1[j] = if tf < t1[j] { tf } else { t1[j] };
            }
        }
        std::array::from_fn(|j| if t0[j] <= t1[j] { t0[j] } else { f32::INFINITY })
    }
}

#[cfg(test)]
/// Möller–Trumbore, two-sided: does the segment hit the triangle at some `0 ≤ t ≤ tmax`?
/// Rays parallel to the plane (determinant 0), degenerate triangles and non-finite values miss.
#[inline(always)]
pub fn hits_triangle(tri: &Triangle, origin: [f32; 3], dir: [f32; 3], tmax: f32) -> bool {
    moller_trumbore(tri.v0, tri.e1, tri.e2, origin, dir, tmax)
}

/// Whether the segment hits any triangle of the block: [`hits_triangle`] on four lanes at once
/// (the same operations in the same order, so the same answer per lane; tests compare).
#[inline(always)]
pub fn hits_block(b: &TriangleBlock, origin: [f32; 3], dir: [f32; 3], tmax: f32) -> bool {
    let v0 = b.v0.map(F4);
    let e1 = b.e1.map(F4);
    let e2 = b.e2.map(F4);
    let o = origin.map(F4::splat);
    let d = dir.map(F4::splat);
    let p = cross4(d, e2);
    let det = dot4(e1, p);
    let inv = F4::splat(1.0) / det;
    let s = [o[0] - v0[0], o[1] - v0[1], o[2] - v0[2]];
    let u = dot4(s, p) * inv;
    let q = cross4(s, e1);
    let v = dot4(d, q) * inv;
    let t = dot4(e2, q) * inv;
    let uv = u + v;
    let hit: [bool; BLOCK] = std::array::from_fn(|k| {
        (u.0[k] >= 0.0)
            & (u.0[k] <= 1.0)
            & (v.0[k] >= 0.0)
            & (uv.0[k] <= 1.0)
            & (t.0[k] >= 0.0)
            & (t.0[k] <= tmax)
    });
    hit.iter().fold(false, |a, &h| a | h)
}

/// Four f32 lanes; each operator works lane by lane (and compiles to one SIMD instruction).
#[derive(Clone, Copy, Debug)]
struct F4([f32; BLOCK]);

impl F4 {
    #[inline(always)]
    fn splat(x: f32) -> F4 {
        F4([x; BLOCK])
    }
}

macro_rules! lanewise {
    ($trait:ident, $f:ident, $op:tt) => {
        impl std::ops::$trait for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(std::array::from_fn(|k| self.0[k] $op o.0[k]))
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

#[inline(always)]
fn dot4(a: [F4; 3], b: [F4; 3]) -> F4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross4(a: [F4; 3], b: [F4; 3]) -> [F4; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
/// The Möller–Trumbore test without branches (a NaN anywhere fails every comparison: a miss).
#[inline(always)]
fn moller_trumbore(
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    origin: [f32; 3],
    dir: [f32; 3],
    tmax: f32,
) -> bool {
    let p = cross(dir, e2);
    let det = dot(e1, p);
    let inv = 1.0 / det;
    let s = sub(origin, v0);
    let u = dot(s, p) * inv;
    let q = cross(s, e1);
    let v = dot(dir, q) * inv;
    let t = dot(e2, q) * inv;
    (0.0..=1.0).contains(&u) & (v >= 0.0) & (u + v <= 1.0) & (0.0..=tmax).contains(&t)
}

impl Bvh {
    #[cfg(test)]
    /// Whether the ray hits any triangle within `0 ≤ t ≤ ray.tmax` (either side).
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let r = Prepared::new(ray);
        // A small stack on the machine stack serves every real tree (clearing the full bound of
        // `STACK` slots for every ray cost 3% of the instructions); deeper ones start over with
        // the full bound.
        let mut small = [0u32; SMALL_STACK];
        let mut counts = SingleCounts::default();
        if let Some(hit) = self.any_hit(&r, 0, NoSkip, &mut small, &mut counts) {
            return hit;
        }
        let mut large = vec![0u32; STACK];
        match self.any_hit(&r, 0, NoSkip, &mut large, &mut counts) {
            Some(hit) => hit,
            None => self.occluded_brute(ray), // only a hand-made tree deeper than any build
        }
    }

    /// Whether the ray hits a triangle under node `start` (the subtree's part of
    /// [`Bvh::occluded`]); the packets hand rays over to it once few are left.
    #[inline(always)]
    pub(super) fn occluded_from<S: Skip>(
        &self,
        ray: &Ray,
        start: u32,
        skip: S,
        counts: &mut SingleCounts,
    ) -> bool {
        let r = Prepared::new(ray);
        let mut small = [0u32; SMALL_STACK];
        if let Some(hit) = self.any_hit(&r, start, skip, &mut small, counts) {
            return hit;
        }
        let mut large = vec![0u32; STACK];
        self.any_hit(&r, start, skip, &mut large, counts)
            .expect("a full-size stack holds any valid tree")
    }

    /// The traversal of [`Bvh::occluded`] from node `start` on a given stack; `None` if the
    /// stack was too small.
    #[inline(always)]
    fn any_hit<S: Skip>(
        &self,
        r: &Prepared,
        start: u32,
        skip: S,
        stack: &mut [u32],
        counts: &mut SingleCounts,
    ) -> Option<bool> {
        stack[0] = start;
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            counts.nodes += 1;
            let node = &self.nodes[stack[sp] as usize];
            let t = r.slab4(node);
            // Interior children hit, to be pushed far to near so the nearest is popped first.
            let mut next = [(0.0f32, 0u32); WIDTH];
            let mut len = 0;
            for (j, &tj) in t.iter().enumerate() {
                if tj == f32::INFINITY || node.child[j] == EMPTY {
                    continue;
                }
                let (lo, hi) = node.child_box(j);
                if skip.skips(lo, hi) {
                    continue;
                }
                if node.count[j] > 0 {
                    let first = node.child[j] as usize;
                    let leaf = &self.blocks[first..first + node.count[j] as usize];
                    if leaf.iter().any(|b| {
                        counts.blocks += 1;
                        hits_block(b, r.ray.origin, r.ray.dir, r.ray.tmax)
                    }) {
                        return Some(true);
                    }
                } else {
                    super::insert_far_first(&mut next, &mut len, (tj, node.child[j]));
                }
            }
            if sp + len > stack.len() {
                return None;
            }
            for &(_, c) in &next[..len] {
                stack[sp] = c;
                sp += 1;
            }
        }
        Some(false)
    }

    #[cfg(test)]
    /// The scalar reference for [`Bvh::occluded`]: the same triangle test over every triangle.
    pub fn occluded_brute(&self, ray: &Ray) -> bool {
        self.triangles()
            .any(|(_, t)| hits_triangle(&t, ray.origin, ray.dir, ray.tmax))
    }

    #[cfg(test)]
    /// Whether some triangle has a point in the region `h` (up to rounding, which it resolves in
    /// favour of "yes" only by the margins the caller puts into `h`).
    pub fn reaches_into(&self, h: &Hemisphere) -> bool {
        self.reaches_into_within(h, u64::MAX).unwrap_or(true)
    }

    /// [`Bvh::reaches_into`] with a budget of `work` units (a node visited or a triangle tested
    /// is one): `None` if the answer was not found within it.
    pub fn reaches_into_within(&self, h: &Hemisphere, mut work: u64) -> Option<bool> {
        if self.nodes.is_empty() {
            return Some(false);
        }
        let cull = RegionCull::new(h);
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            work = work.checked_sub(1)?;
            let node = &self.nodes[i as usize];
            let (keep, d2) = cull.boxes(&node.bounds);
            let mut next = [(0.0f64, 0u32); WIDTH];
            let mut len = 0;
            for j in 0..WIDTH {
                if !keep[j] || !node.is_used(j) {
                    continue;
                }
                if node.is_leaf(j) {
                    let first = node.child[j] as usize;
                    for b in first..first + node.count[j] as usize {
                        let keep_tri = cull.triangles(&self.blocks[b]);
                        for (k, &keep_k) in keep_tri.iter().enumerate() {
                            if !keep_k || self.order.get(BLOCK * b + k).is_none_or(|&t| t == EMPTY)
                            {
                                continue;
                            }
                            work = work.checked_sub(1)?;
                            if triangle_reaches_into(&self.blocks[b].lane(k), h) {
                                return Some(true);
                            }
                        }
                    }
                } else {
                    super::insert_far_first(&mut next, &mut len, (d2[j], node.child[j]));
                }
            }
            stack.extend(next[..len].iter().map(|&(_, c)| c));
        }
        Some(false)
    }

    #[cfg(test)]
    /// The scalar reference for [`Bvh::reaches_into`]: every triangle.
    pub fn reaches_into_brute(&self, h: &Hemisphere) -> bool {
        self.triangles().any(|(_, t)| triangle_reaches_into(&t, h))
    }
}

/// The region's tests on four boxes at once (`bounds` laid out as [`WideNode::bounds`]), in
/// f64 with a 1e-9 slack, conservative: a box is dropped only if it lies beyond the radius, wholly
/// below the plane, or (with a cone) wholly under the cone by height and distance: every point of
/// the cone has `n̂·(x − apex) ≥ cone·|x − apex|`, so a box whose highest point along `n̂` is
/// lower than `cone` times its least distance from the apex misses it.
struct RegionCull {
    center: [f64; 3],
    normal: [f64; 3],
    r2: f64,
    plane: f64,
    /// `n·apex` with the (unnormalized) normal the supports use.
    apex_height: f64,
    /// `(cone·|n|)²`, or `None` without a cone.
    cone2: Option<f64>,
}

impl RegionCull {
    const SLACK: f64 = 1e-9;

    fn new(h: &Hemisphere) -> RegionCull {
        let center = h.center.map(|c| c as f64);
        let normal = h.normal.map(|c| c as f64);
        let len2 = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
        RegionCull {
            center,
            normal,
            r2: h.radius as f64 * h.radius as f64,
            plane: h.plane as f64 - Self::SLACK,
            apex_height: normal[0] * center[0] + normal[1] * center[1] + normal[2] * center[2],
            cone2: (h.cone > 0.0).then_some(h.cone as f64 * h.cone as f64 * len2),
        }
    }

    /// Which of the four boxes may reach into the region, and their squared distances from the
    /// centre. Written lane by lane so that it compiles to SIMD.
    #[inline(always)]
    fn boxes(&self, bounds: &[[f32; WIDTH]; 6]) -> ([bool; WIDTH], [f64; WIDTH]) {
        let mut d2 = [0.0f64; WIDTH];
        let mut support = [0.0f64; WIDTH];
        for a in 0..3 {
            let (c, n) = (self.center[a], self.normal[a]);
            for j in 0..WIDTH {
                let (lo, hi) = (bounds[2 * a][j] as f64, bounds[2 * a + 1][j] as f64);
                let gap = (lo - c).max(c - hi).max(0.0);
                d2[j] += gap * gap;
                support[j] += (n * lo).max(n * hi);
            }
        }
        (std::array::from_fn(|j| self.keep(support[j], d2[j])), d2)
    }

    /// Which triangles of the block may reach into the region: the same tests with the highest
    /// of a triangle's corners along the normal (tighter than its box's) and its box's distance.
    #[inline(always)]
    fn triangles(&self, block: &TriangleBlock) -> [bool; BLOCK] {
        let (lo, hi) = block.lane_bounds();
        let mut d2 = [0.0f64; BLOCK];
        let mut h = [[0.0f64; BLOCK]; 3];
        for a in 0..3 {
            let (c, n) = (self.center[a], self.normal[a]);
            for k in 0..BLOCK {
                let gap = (lo[a][k] as f64 - c).max(c - hi[a][k] as f64).max(0.0);
                d2[k] += gap * gap;
                let v0 = block.v0[a][k];
                h[0][k] += n * v0 as f64;
                h[1][k] += n * (v0 + block.e1[a][k]) as f64;
                h[2][k] += n * (v0 + block.e2[a][k]) as f64;
            }
        }
        std::array::from_fn(|k| self.keep(h[0][k].max(h[1][k]).max(h[2][k]), d2[k]))
    }

    /// The tests on a set with highest point `support` along the normal and least squared
    /// distance `d2` from the centre.
    #[inline(always)]
    fn keep(&self, support: f64, d2: f64) -> bool {
        let rise = support - self.apex_height + Self::SLACK;
        let in_cone = match self.cone2 {
            None => true,
            Some(c2) => rise >= 0.0 && rise * rise >= c2 * d2 * (1.0 - Self::SLACK),
        };
        (d2 * (1.0 - Self::SLACK) <= self.r2) & (support >= self.plane) & in_cone
    }
}

/// Whether the triangle has a point in the region `h`: clip it to the half-space (Sutherland–
/// Hodgman, one plane: at most four corners), then compare the polygon's distance to the centre
/// with the radius. Computed in f64.
pub fn triangle_reaches_into(tri: &Triangle, h: &Hemisphere) -> bool {
    let corners = tri.corners().map(|p| p.map(|c| c as f64));
    let n = h.normal.map(|c| c as f64);
    let side = |p: [f64; 3]| n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - h.plane as f64;
    let mut poly = [[0.0f64; 3]; 4];
    let mut len = 0;
    for k in 0..3 {
        let (p, q) = (corners[k], corners[(k + 1) % 3]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            poly[len] = p;
            len += 1;
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let t = sp / (sp - sq);
            poly[len] = std::array::from_fn(|a| p[a] + t * (q[a] - p[a]));
            len += 1;
        }
    }
    if len == 0 {
        return false;
    }
    if h.radius == f32::INFINITY {
        return h.cone <= 0.0 || triangle_meets_cone(&corners, h);
    }
    if h.cone > 0.0 && !triangle_meets_cone(&corners, h) {
        return false;
    }
    let c = h.center.map(|v| v as f64);
    let r2 = h.radius as f64 * h.radius as f64;
    // Fan the convex polygon (1 to 4 corners, possibly repeated) into triangles.
    let fan: &[[usize; 3]] = match len {
        1 => &[[0, 0, 0]],
        2 => &[[0, 1, 1]],
        3 => &[[0, 1, 2]],
        _ => &[[0, 1, 2], [0, 2, 3]],
    };
    fan.iter().any(|&[i, j, k]| {
        let p = closest_point_on_triangle(c, poly[i], poly[j], poly[k]);
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2
    })
}

/// Whether the triangle meets the cone of `h` (`h.cone > 0`), each comparison leaning towards
/// "yes" by 1e-12. The cone is convex and, for `cone > 0`, lies on one side of its apex, so a
/// triangle meets it iff a corner lies inside, an edge crosses it, or the cone's axis pierces the
/// triangle (a cut of the cone wholly inside the triangle contains the axis's crossing point).
fn triangle_meets_cone(corners: &[[f64; 3]; 3], h: &Hemisphere) -> bool {
    const SLACK: f64 = 1e-12;
    let n = h.normal.map(|c| c as f64);
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let n = n.map(|c| c / len);
    let c = h.cone as f64;
    let o = h.center.map(|v| v as f64);
    let rel = corners.map(|p| [p[0] - o[0], p[1] - o[1], p[2] - o[2]]);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let inside = |x: [f64; 3]| dot(n, x) + SLACK >= c * dot(x, x).sqrt();
    if rel.iter().any(|&x| inside(x)) {
        return true;
    }
    // Edges a + t·e, t ∈ [0, 1]: g(t) = (n·x)² − c²|x|² = αt² + βt + κ is ≥ 0 on the double cone;
    // every piece of [0, 1] where g ≥ 0 holds one of 0, 1, a root, or the vertex of g, and the
    // nappe (the sign of n·x) only changes through the apex, itself a root.
    for k in 0..3 {
        let (a, b) = (rel[k], rel[(k + 1) % 3]);
        let e = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let (ha, he) = (dot(n, a), dot(n, e));
        let alpha = he * he - c * c * dot(e, e);
        let beta = 2.0 * (ha * he - c * c * dot(a, e));
        let kappa = ha * ha - c * c * dot(a, a);
        let mut ts = [f64::NAN; 3];
        if alpha != 0.0 {
            ts[0] = -beta / (2.0 * alpha);
            let disc = beta * beta - 4.0 * alpha * kappa;
            if disc >= 0.0 {
                let r = disc.sqrt();
                ts[1] = (-beta - r) / (2.0 * alpha);
                ts[2] = (-beta + r) / (2.0 * alpha);
            }
        } else if beta != 0.0 {
            ts[0] = -kappa / beta;
        }
        for t in ts {
            if (0.0..=1.0).contains(&t)
                && inside([a[0] + t * e[0], a[1] + t * e[1], a[2] + t * e[2]])
            {
                return true;
            }
        }
    }
    // The axis from the apex along n, against the triangle (two-sided Möller–Trumbore, f64).
    let (e1, e2) = (
        [
            rel[1][0] - rel[0][0],
            rel[1][1] - rel[0][1],
            rel[1][2] - rel[0][2],
        ],
        [
            rel[2][0] - rel[0][0],
            rel[2][1] - rel[0][1],
            rel[2][2] - rel[0][2],
        ],
    );
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let p = cross(n, e2);
    let det = dot(e1, p);
    if det == 0.0 {
        return false; // the axis is parallel to the plane; corners and edges decided
    }
    let s = rel[0].map(|v| -v);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let v = dot(n, q) / det;
    let t = dot(e2, q) / det;
    u >= -SLACK && v >= -SLACK && u + v <= 1.0 + SLACK && t >= -SLACK
}

/// The point of triangle `abc` closest to `p` (Ericson, "Real-Time Collision Detection", 5.1.5).
pub fn closest_point_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let s = |x: [f64; 3], y: [f64; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let d = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let at = |o: [f64; 3], e: [f64; 3], t: f64| [o[0] + t * e[0], o[1] + t * e[1], o[2] + t * e[2]];
    let (ab, ac, ap) = (s(b, a), s(c, a), s(p, a));
    let (d1, d2) = (d(ab, ap), d(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = s(p, b);
    let (d3, d4) = (d(ab, bp), d(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return at(a, ab, v);
    }
    let cp = s(p, c);
    let (d5, d6) = (d(ab, cp), d(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return at(a, ac, w);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return at(b, s(c, b), w);
    }
    let denom = va + vb + vc;
    if denom.is_nan() || denom <= 0.0 {
        // Degenerate (collinear) triangle: the closest of its three edges' points.
        let best = [(a, b), (b, c), (c, a)]
            .map(|(x, y)| {
                let e = s(y, x);
                let ee = d(e, e);
                let t = if ee > 0.0 {
                    (d(s(p, x), e) / ee).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let q = at(x, e, t);
                let r = s(q, p);
                (d(r, r), q)
            })
            .into_iter()
            .min_by(|x, y| x.0.total_cmp(&y.0));
        return best.map_or(a, |b| b.1);
    }
    let v = vb / denom;
    let w = vc / denom;
    [
        a[0] + ab[0] * v + ac[0] * w,
        a[1] + ab[1] * v + ac[1] * w,
        a[2] + ab[2] * v + ac[2] * w,
    ]
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::bvh::BuildOptions;

    /// A small deterministic generator (SplitMix64) for random scenes.
    pub(in crate::bvh) struct Rng(pub(in crate::bvh) u64);
    impl Rng {
        pub(in crate::bvh) fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
        }
        pub(in crate::bvh) fn point(&mut self, half: f32) -> [f32; 3] {
            [0; 3].map(|_| (self.next() - 0.5) * 2.0 * half)
        }
        pub(in crate::bvh) fn unit(&mut self) -> [f32; 3] {
            loop {
                let p = self.point(1.0);
                let l = dot(p, p).sqrt();
                if l > 0.1 && l <= 1.0 {
                    return p.map(|c| c / l);
                }
            }
        }
    }

    /// Random small triangles in a box, plus a few large ones and an axis-aligned flat one.
    pub(in crate::bvh) fn soup(rng: &mut Rng, n: usize) -> Vec<[[f32; 3]; 3]> {
        let mut tris: Vec<[[f32; 3]; 3]> = (0..n)
            .map(|_| {
                let c = rng.point(0.5);
                let size = 0.01 + 0.1 * rng.next();
                [0; 3].map(|_| {
                    let d = rng.point(size);
                    [c[0] + d[0], c[1] + d[1], c[2] + d[2]]
                })
            })
            .collect();
        tris.push([[-0.5, -0.5, -0.5], [0.5, -0.5, -0.5], [0.5, 0.5, -0.5]]);
        tris.push([[-0.5, 0.5, 0.3], [0.5, -0.5, 0.1], [0.0, 0.4, -0.2]]);
        tris
    }

    #[test]
    fn any_hit_equals_brute_force_on_random_rays() {
        let mut rng = Rng(1);
        for leaf in [1, 4, 8] {
            let bvh = Bvh::build(
                &soup(&mut rng, 400),
                &BuildOptions {
                    max_leaf: leaf,
                    ..BuildOptions::default()
                },
            );
            bvh.validate().unwrap();
            let (mut hits, mut misses) = (0, 0);
            for k in 0..4000 {
                let tmax = match k % 3 {
                    0 => f32::INFINITY,
                    1 => 0.05,
                    _ => rng.next(),
                };
                let ray = Ray {
                    origin: rng.point(0.6),
                    dir: rng.unit(),
                    tmax,
                };
                let want = bvh.occluded_brute(&ray);
                assert_eq!(bvh.occluded(&ray), want, "ray {k}: {ray:?}");
                if want {
                    hits += 1;
                } else {
                    misses += 1;
                }
            }
            // Both answers occur often enough for the comparison to mean something.
            assert!(hits > 500 && misses > 500, "{hits} hits, {misses} misses");
        }
    }

    #[test]
    fn any_hit_sees_both_sides_and_respects_tmax() {
        let tri = Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let up = [0.0, 0.0, 1.0];
        let down = [0.0, 0.0, -1.0];
        assert!(hits_triangle(&tri, [0.2, 0.2, -1.0], up, 2.0));
        assert!(hits_triangle(&tri, [0.2, 0.2, 1.0], down, 2.0));
        assert!(!hits_triangle(&tri, [0.2, 0.2, 1.0], down, 0.99));
        assert!(hits_triangle(&tri, [0.2, 0.2, 1.0], down, 1.0));
        assert!(!hits_triangle(&tri, [0.2, 0.2, 1.0], up, f32::INFINITY));
        assert!(!hits_triangle(&tri, [0.8, 0.8, 1.0], down, 2.0));
        // Parallel to the plane: no hit, no NaN trouble.
        assert!(!hits_triangle(&tri, [0.2, 0.2, 0.0], [1.0, 0.0, 0.0], 2.0));
    }

    #[test]
    fn any_hit_finds_triangles_in_flat_axis_aligned_boxes() {
        // A grid of triangles in z = 0.25: every leaf box is flat in z; rays straight down
        // through their interiors must all hit.
        let mut tris = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (x, y) = (i as f32 * 0.05 - 0.5, j as f32 * 0.05 - 0.5);
                tris.push([[x, y, 0.25], [x + 0.05, y, 0.25], [x, y + 0.05, 0.25]]);
            }
        }
        let bvh = Bvh::build(&tris, &BuildOptions::default());
        for i in 0..20 {
            for j in 0..20 {
                let (x, y) = (i as f32 * 0.05 - 0.49, j as f32 * 0.05 - 0.49);
                let ray = Ray {
                    origin: [x, y, 1.0],
                    dir: [0.0, 0.0, -1.0],
                    tmax: f32::INFINITY,
                };
                assert!(bvh.occluded(&ray), "({i}, {j})");
            }
        }
    }

    #[test]
    fn hemisphere_test_equals_brute_force() {
        let mut rng = Rng(2);
        let bvh = Bvh::build(&soup(&mut rng, 300), &BuildOptions::default());
        let (mut yes, mut no) = (0, 0);
        for k in 0..3000 {
            let center = rng.point(0.6);
            let normal = rng.unit();
            let h = Hemisphere {
                center,
                radius: if k % 4 == 0 {
                    f32::INFINITY
                } else {
                    0.2 * rng.next()
                },
                normal,
                plane: dot(normal, center) - 0.01,
                cone: if k % 3 == 0 { 0.3 * rng.next() } else { 0.0 },
            };
            let want = bvh.reaches_into_brute(&h);
            assert_eq!(bvh.reaches_into(&h), want, "query {k}: {h:?}");
            if want {
                yes += 1;
            } else {
                no += 1;
            }
        }
        assert!(yes > 300 && no > 300, "{yes} yes, {no} no");
    }

    #[test]
    fn hemisphere_test_of_one_triangle_has_known_answers() {
        let tri = Triangle::new([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let query = |center: [f32; 3], radius: f32, normal: [f32; 3], plane: f32| {
            triangle_reaches_into(
                &tri,
                &Hemisphere {
                    center,
                    radius,
                    normal,
                    plane,
                    cone: 0.0,
                },
            )
        };
        // Ball above the triangle's interior: reaches iff radius ≥ height.
        assert!(query([0.2, 0.2, 0.5], 0.51, [0.0, 0.0, 1.0], -1.0));
        assert!(!query([0.2, 0.2, 0.5], 0.49, [0.0, 0.0, 1.0], -1.0));
        // Nearest point is the corner (1, 0, 0): distance √(0.5² + 0.5²).
        assert!(query([1.5, -0.5, 0.0], 0.71, [0.0, 0.0, 1.0], -1.0));
        assert!(!query([1.5, -0.5, 0.0], 0.70, [0.0, 0.0, 1.0], -1.0));
        // The triangle lies in the plane z = 0: a half-space z ≥ 1e-6 excludes it wholly.
        assert!(!query([0.2, 0.2, 0.0], 10.0, [0.0, 0.0, 1.0], 1e-6));
        // Half-space x ≥ 0.9 keeps only the tip near (1, 0, 0), 0.8 away from (0.1, 0.05, 0).
        assert!(!query([0.1, 0.05, 0.0], 0.75, [1.0, 0.0, 0.0], 0.9));
        assert!(query([0.1, 0.05, 0.0], 0.85, [1.0, 0.0, 0.0], 0.9));
        assert!(query([0.1, 0.05, 0.0], f32::INFINITY, [1.0, 0.0, 0.0], 0.9));
    }

    fn meets_cone(c: [[f64; 3]; 3], cone: f32) -> bool {
        let h = Hemisphere {
            center: [0.0; 3],
            radius: f32::INFINITY,
            normal: [0.0, 0.0, 1.0],
            plane: -1.0,
            cone,
        };
        triangle_meets_cone(&c, &h)
    }

    #[test]
    fn cone_test_has_known_answers() {
        // cone 0.5: 60° about +z. Low and to the side: elevation at most ~5.7°.
        assert!(!meets_cone(
            [[1.0, 0.0, 0.1], [2.0, 0.0, 0.1], [1.0, 1.0, 0.1]],
            0.5
        ));
        // Same footprint at height 1: the corner (1, 0, 1) is 45° off the axis.
        assert!(meets_cone(
            [[1.0, 0.0, 1.0], [2.0, 0.0, 1.0], [1.0, 1.0, 1.0]],
            0.5
        ));
        // Corners all outside, one edge passing over the axis.
        assert!(meets_cone(
            [[-2.0, 0.1, 1.0], [2.0, 0.1, 1.0], [0.0, 5.0, 1.0]],
            0.5
        ));
        // Corners and edges all outside, the axis through the interior.
        assert!(meets_cone(
            [[-10.0, -10.0, 1.0], [10.0, -10.0, 1.0], [0.0, 10.0, 1.0]],
            0.5
        ));
        // Below the apex: never.
        assert!(!meets_cone(
            [[-10.0, -10.0, -1.0], [10.0, -10.0, -1.0], [0.0, 10.0, -1.0]],
            0.1
        ));
    }

    #[test]
    fn cone_test_never_misses_a_sampled_point() {
        let mut rng = Rng(3);
        let mut met = 0;
        for _ in 0..2000 {
            let tri = [0; 3].map(|_| rng.point(1.0).map(|c| c as f64));
            let cone = 0.05 + 0.9 * rng.next();
            let any_inside = (0..400).any(|_| {
                let (mut u, mut v) = (rng.next() as f64, rng.next() as f64);
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                let x: [f64; 3] = std::array::from_fn(|a| {
                    tri[0][a] + u * (tri[1][a] - tri[0][a]) + v * (tri[2][a] - tri[0][a])
                });
                let len = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                x[2] >= cone as f64 * len
            });
            if any_inside {
                met += 1;
                assert!(meets_cone(tri, cone), "{tri:?} cone {cone}");
            }
        }
        assert!(met > 200, "{met}");
    }

    #[test]
    fn empty_tree_answers_no() {
        let bvh = Bvh::build(&[], &BuildOptions::default());
        let ray = Ray {
            origin: [0.0; 3],
            dir: [0.0, 0.0, 1.0],
            tmax: f32::INFINITY,
        };
        assert!(!bvh.occluded(&ray));
        assert!(!bvh.reaches_into(&Hemisphere {
            center: [0.0; 3],
            radius: f32::INFINITY,
            normal: [0.0, 0.0, 1.0],
            plane: -1.0,
            cone: 0.0,
        }));
    }
}
