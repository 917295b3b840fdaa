//! Traversal: which emitters a group of receivers must evaluate (Wassenius, section 3).
//!
//! Two tests skip a node and its whole subtree, and both are exact — they only skip emitters
//! whose form factor is 0 for every receiver of the group:
//! - **range test**: the squared distance between the group's bounds and the node's bounds is
//!   more than R²: every emitter in the node is beyond the cutoff from every receiver;
//! - **hemisphere test** (eq. 2): for every receiver, all eight corners `c` of the node's box have
//!   `n·(c − p) ≤ 0`; since every element of the node is a convex combination of the corners,
//!   each has `cosθR ≤ 0` and is clamped to 0. The test on eight corners equals one test on the
//!   box's farthest corner along `n`: `n·(centre − p) + Σ|n_a|·half_a ≤ 0`.
//!
//! Both tests keep a small margin so that rounding can only make them keep a node, never cull a
//! contributing one. The form-factor kernel still applies the exact per-pair cutoff and clamps.

use super::Octree;
use crate::element::Elements;

/// Counts that explain a solve's speed independently of the machine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TraversalStats {
    /// Form factors evaluated (receiver × emitter pairs handed to the kernel).
    pub pairs_evaluated: u64,
    /// Node tests made (each visit tests range and hemisphere).
    pub nodes_visited: u64,
    /// Nodes skipped (with their subtrees) by the range test.
    pub nodes_culled_range: u64,
    /// Nodes skipped (with their subtrees) by the hemisphere test.
    pub nodes_culled_hemisphere: u64,
    /// Hierarchy only: nodes whose representative disk stood in for their subtree.
    pub nodes_aggregated: u64,
}

crate::counts::add_fields!(TraversalStats {
    pairs_evaluated,
    nodes_visited,
    nodes_culled_range,
    nodes_culled_hemisphere,
    nodes_aggregated
});

/// [`HemisphereLanes::any_reaches_lanes`] `$w` receivers per instruction, written once over
/// the x86 vector type (`$mod` the instruction set's ops module in [`crate::cpu`]): the same
/// IEEE operations in the same order (no fused multiply-add), so the same answer on every
/// box.
#[cfg(target_arch = "x86_64")]
macro_rules! any_reaches_x86 {
    ($name:ident, $mod:ident, $feature:literal) => {
        #[target_feature(enable = $feature)]
        fn $name(&self, c: [f32; 3], h: [f32; 3]) -> bool {
            use crate::cpu::$mod as x;
            let arrays = self.arrays();
            let [cx, cy, cz, hx, hy, hz] = [c[0], c[1], c[2], h[0], h[1], h[2]].map(|x| x::set1(x));
            let limit = x::set1(-MARGIN);
            let mut j = 0;
            while j < self.len {
                let [nx, ny, nz, ax, ay, az, q] = arrays.map(|a| {
                    // SAFETY: every array has `len` elements and `j + x::W <= len` (len is a
                    // multiple of 16); unaligned loads.
                    unsafe { x::load(a.as_ptr().add(j)) }
                });
                let d = x::add(x::add(x::mul(nx, cx), x::mul(ny, cy)), x::mul(nz, cz));
                let e = x::add(x::add(x::mul(ax, hx), x::mul(ay, hy)), x::mul(az, hz));
                let reach = x::add(x::sub(d, q), e);
                if x::ge(reach, limit) != 0 {
                    return true;
                }
                j += x::W;
            }
            false
        }
    };
}

/// Relative margin of the culling tests (normalized frame, coordinates of order 1).
const MARGIN: f32 = 1e-6;

/// A set of receivers that share one traversal: elements `first..end` of `receivers` (the
/// octree's own elements, or any receiver points in the same normalized frame).
#[derive(Clone, Copy, Debug)]
pub struct ReceiverGroup<'a> {
    pub receivers: &'a Elements,
    pub first: usize,
    pub end: usize,
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

impl<'a> ReceiverGroup<'a> {
    /// The group of elements `first..end` of `e` with their bounds.
    pub fn new(e: &'a Elements, first: usize, end: usize) -> ReceiverGroup<'a> {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for k in first..end {
            for (a, v) in [e.x[k], e.y[k], e.z[k]].into_iter().enumerate() {
                lo[a] = lo[a].min(v);
                hi[a] = hi[a].max(v);
            }
        }
        ReceiverGroup {
            receivers: e,
            first,
            end,
            lo,
            hi,
        }
    }
}

/// Tests on or off, and the squared range in the normalized frame (`f32::INFINITY` for none).
#[derive(Clone, Copy, Debug)]
pub struct Culling {
    pub range2: f32,
    pub hemisphere_test: bool,
}

impl Octree {
    /// Appends to `spans` the emitter ranges (`first..end`, merged where contiguous) that the
    /// receivers of `group` must evaluate, and counts the node tests in `stats`.
    pub(crate) fn gather_spans(
        &self,
        group: &ReceiverGroup<'_>,
        culling: Culling,
        spans: &mut Vec<(u32, u32)>,
        stats: &mut TraversalStats,
    ) {
        let mut no_aggregates = Vec::new();
        self.gather(group, culling, None, spans, &mut no_aggregates, stats);
        debug_assert!(no_aggregates.is_empty());
    }

    /// As [`gather_spans`](Self::gather_spans), but a node that is small as seen from the whole
    /// group — its box diagonal below `theta` times the distance between the group's box and the
    /// node's box — and entirely within the range is not opened: its index goes to `aggregates`
    /// and its representative disk stands in for its subtree.
    pub(crate) fn gather_hierarchy(
        &self,
        group: &ReceiverGroup<'_>,
        culling: Culling,
        theta: f32,
        spans: &mut Vec<(u32, u32)>,
        aggregates: &mut Vec<u32>,
        stats: &mut TraversalStats,
    ) {
        self.gather(group, culling, Some(theta), spans, aggregates, stats);
    }

    fn gather(
        &self,
        group: &ReceiverGroup<'_>,
        culling: Culling,
        theta: Option<f32>,
        spans: &mut Vec<(u32, u32)>,
        aggregates: &mut Vec<u32>,
        stats: &mut TraversalStats,
    ) {
        spans.clear();
        aggregates.clear();
        let e = group.receivers;
        let range_limit = if culling.range2.is_finite() {
            culling.range2 * (1.0 + 4.0 * MARGIN) + MARGIN
        } else {
            f32::INFINITY
        };
        let theta2 = theta.map(|t| t * t);
        let receivers = (group.end - group.first) as u64;
        let lanes = HemisphereLanes::new(e, group.first, group.end);
        let mut i = 0usize;
        while i < self.nodes.len() {
            let node = &self.nodes[i];
            stats.nodes_visited += 1;
            let d2 = box_distance2(group.lo, group.hi, node.lo, node.hi);
            if d2 > range_limit {
                stats.nodes_culled_range += 1;
                i = node.skip as usize;
                continue;
            }
            if culling.hemisphere_test {
                let c = [
                    0.5 * (node.lo[0] + node.hi[0]),
                    0.5 * (node.lo[1] + node.hi[1]),
                    0.5 * (node.lo[2] + node.hi[2]),
                ];
                let h = [
                    0.5 * (node.hi[0] - node.lo[0]),
                    0.5 * (node.hi[1] - node.lo[1]),
                    0.5 * (node.hi[2] - node.lo[2]),
                ];
                if !lanes.any_reaches(c, h) {
                    stats.nodes_culled_hemisphere += 1;
                    i = node.skip as usize;
                    continue;
                }
            }
            if let Some(theta2) = theta2 {
                if node.count > 1 {
                    let s2 = (0..3)
                        .map(|a| (node.hi[a] - node.lo[a]).powi(2))
                        .sum::<f32>();
                    let inside_range = !culling.range2.is_finite()
                        || box_max_distance2(group.lo, group.hi, node.lo, node.hi)
                            <= culling.range2;
                    if s2 < theta2 * d2 && inside_range {
                        aggregates.push(i as u32);
                        stats.nodes_aggregated += 1;
                        stats.pairs_evaluated += receivers;
                        i = node.skip as usize;
                        continue;
                    }
                }
            }
            if node.is_leaf() {
                let (first, end) = (node.first, node.first + node.count);
                match spans.last_mut() {
                    Some(last) if last.1 == first => last.1 = end,
                    _ => spans.push((first, end)),
                }
                stats.pairs_evaluated += receivers * node.count as u64;
                i = node.skip as usize;
            } else {
                i += 1;
            }
        }
    }
}

/// The receivers of a group laid out for the hemisphere test of many nodes: for receiver k,
/// `reach_k(c, h) = n_k·c − n_k·p_k + |n_k|·h` is the largest `n_k·(x − p_k)` over the box with
/// centre `c` and half-size `h` (its farthest corner along `n_k`). Padding lanes have n = 0 and
/// n·p = +∞, so they never reach.
struct HemisphereLanes {
    len: usize,
    n: [Vec<f32>; 3],
    abs_n: [Vec<f32>; 3],
    n_dot_p: Vec<f32>,
}

impl HemisphereLanes {
    fn new(e: &Elements, first: usize, end: usize) -> HemisphereLanes {
        let len = (end - first).div_ceil(16) * 16;
        let mut l = HemisphereLanes {
            len,
            n: std::array::from_fn(|_| vec![0.0; len]),
            abs_n: std::array::from_fn(|_| vec![0.0; len]),
            n_dot_p: vec![f32::INFINITY; len],
        };
        for (j, k) in (first..end).enumerate() {
            let n = [e.nx[k], e.ny[k], e.nz[k]];
            for (a, &c) in n.iter().enumerate() {
                l.n[a][j] = c;
                l.abs_n[a][j] = c.abs();
            }
            l.n_dot_p[j] = n[0] * e.x[k] + n[1] * e.y[k] + n[2] * e.z[k];
        }
        l
    }

    /// True if some receiver's tangent half-space (with the margin) reaches the box.
    #[inline]
    fn any_reaches(&self, c: [f32; 3], h: [f32; 3]) -> bool {
        // Most boxes that are kept are reached by the first receiver: test it alone first.
        if self.reach(0, c, h) >= -MARGIN {
            return true;
        }
        #[cfg(target_arch = "x86_64")]
        {
            match crate::cpu::Level::best() {
                // SAFETY: AVX-512F was detected at run time.
                crate::cpu::Level::Avx512 => return unsafe { self.any_reaches_avx512(c, h) },
                // SAFETY: AVX2 was detected at run time.
                crate::cpu::Level::Avx2Fma => return unsafe { self.any_reaches_avx2(c, h) },
                _ => {}
            }
        }
        self.any_reaches_lanes(c, h)
    }

    #[inline(always)]
    fn reach(&self, j: usize, c: [f32; 3], h: [f32; 3]) -> f32 {
        let n = &self.n;
        let a = &self.abs_n;
        n[0][j] * c[0] + n[1][j] * c[1] + n[2][j] * c[2] - self.n_dot_p[j]
            + (a[0][j] * h[0] + a[1][j] * h[1] + a[2][j] * h[2])
    }

    /// The portable form (and the oracle of the SIMD ones): branch-free over all lanes in
    /// blocks of 16, which the compiler vectorizes.
    #[inline(always)]
    fn any_reaches_lanes(&self, c: [f32; 3], h: [f32; 3]) -> bool {
        let len = self.len;
        let (nx, ny, nz) = (&self.n[0][..len], &self.n[1][..len], &self.n[2][..len]);
        let (ax, ay, az) = (
            &self.abs_n[0][..len],
            &self.abs_n[1][..len],
            &self.abs_n[2][..len],
        );
        let q = &self.n_dot_p[..len];
        let mut j = 0;
        while j < len {
            let mut any = 0u32;
            for l in j..j + 16 {
                let reach = nx[l] * c[0] + ny[l] * c[1] + nz[l] * c[2] - q[l]
                    + (ax[l] * h[0] + ay[l] * h[1] + az[l] * h[2]);
                any |= (reach >= -MARGIN) as u32;
            }
            if any != 0 {
                return true;
            }
            j += 16;
        }
        false
    }

    /// The arrays the SIMD forms load, each `len` (a multiple of 16) long.
    fn arrays(&self) -> [&[f32]; 7] {
        let len = self.len;
        [
            &self.n[0][..len],
            &self.n[1][..len],
            &self.n[2][..len],
            &self.abs_n[0][..len],
            &self.abs_n[1][..len],
            &self.abs_n[2][..len],
            &self.n_dot_p[..len],
        ]
    }

    #[cfg(target_arch = "x86_64")]
    any_reaches_x86!(any_reaches_avx2, avx2, "avx2");

    #[cfg(target_arch = "x86_64")]
    any_reaches_x86!(any_reaches_avx512, avx512, "avx512f");

    // The AVX-512 body over 16 emulated lanes, for the tests ([`crate::cpu::Emu16`]).
    #[cfg(all(test, target_arch = "x86_64"))]
    any_reaches_x86!(any_reaches_emu16, emu16, "avx2");
}

/// Squared largest distance between a point of one box and a point of the other.
#[inline]
pub fn box_max_distance2(alo: [f32; 3], ahi: [f32; 3], blo: [f32; 3], bhi: [f32; 3]) -> f32 {
    let mut d2 = 0.0;
    for a in 0..3 {
        let far = (bhi[a] - alo[a]).abs().max((ahi[a] - blo[a]).abs());
        d2 += far * far;
    }
    d2
}

/// Squared distance between two boxes (in [`crate::math`], shared with the BVH's queries).
pub use crate::math::box_distance2;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::Element;

    /// A group of receivers with random unit normals, and boxes placed so that many sit
    /// within rounding of the margin: every SIMD form of the hemisphere test must decide as
    /// the portable one does on each (the pair counts then do not depend on the CPU).
    #[test]
    fn simd_hemisphere_tests_equal_the_portable_one_on_every_box() {
        let mut rng = crate::testing::Lcg(11);
        let mut rnd = || rng.next_f64() as f32 * 2.0 - 1.0;
        let mut e = Elements::default();
        for k in 0..37u32 {
            // Normals within ~17° of +z on a thin slab: boxes above are reached, below not.
            let n = [0.3 * rnd(), 0.3 * rnd(), 1.0];
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let element = Element {
                position: [rnd(), rnd(), 0.05 * rnd()],
                normal: n.map(|c| c / l),
                area: 1.0,
            };
            e.push(element, k);
        }
        let lanes = HemisphereLanes::new(&e, 0, e.len());
        let (mut tested, mut reached, mut compared) = (0, 0, 0);
        for i in 0..20_000 {
            let c = [rnd(), rnd(), rnd()].map(|x| 2.0 * x);
            let mut h = [rnd().abs(), rnd().abs(), rnd().abs()].map(|x| 0.1 * x);
            // Every other box is shrunk onto the margin of receiver i % 37's plane.
            if i % 2 == 0 {
                let j = i % 37;
                let r = lanes.reach(j, c, [0.0; 3]);
                let a = &lanes.abs_n;
                let span = a[0][j] * h[0] + a[1][j] * h[1] + a[2][j] * h[2];
                let f = ((-MARGIN - r) / span).clamp(0.0, 4.0);
                h = h.map(|x| x * f);
            }
            let portable = lanes.any_reaches_lanes(c, h);
            tested += 1;
            reached += portable as u32;
            #[cfg(target_arch = "x86_64")]
            {
                if crate::cpu::Level::Avx2Fma.is_available() {
                    // SAFETY: AVX2 detected.
                    let simd = unsafe { lanes.any_reaches_avx2(c, h) };
                    assert_eq!(simd, portable, "AVX2, box {i}");
                    compared += 1;
                }
                if crate::cpu::Level::Avx512.is_available() {
                    // SAFETY: AVX-512F detected.
                    let simd = unsafe { lanes.any_reaches_avx512(c, h) };
                    assert_eq!(simd, portable, "AVX-512, box {i}");
                    compared += 1;
                }
                if crate::cpu::Level::Avx2Fma.is_available() {
                    // The AVX-512 body over 16 emulated lanes (compiled with AVX2).
                    // SAFETY: AVX2 detected.
                    let simd = unsafe { lanes.any_reaches_emu16(c, h) };
                    assert_eq!(simd, portable, "AVX-512 body emulated, box {i}");
                    compared += 1;
                }
            }
        }
        // Not vacuous: both answers occur, and some SIMD form ran where the CPU has one.
        assert!(
            reached > 1000 && reached < tested - 1000,
            "{reached} of {tested}"
        );
        #[cfg(target_arch = "x86_64")]
        assert!(compared >= tested || !crate::cpu::Level::Avx2Fma.is_available());
        let _ = compared;
    }
}
