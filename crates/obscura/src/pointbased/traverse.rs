//! Point-based AO, stage 3: one receiver — walk the hierarchy ([`super::tree`]) from the
//! receiver's ray origin, nearest child first, and draw what it accepts into the receiver's
//! [`MicroBuffer`]:
//!
//! - a node wholly below the receiver's tangent plane, or wholly beyond the range, is skipped
//!   (no ray of the receiver can reach it: the paper's hemisphere and range tests, on boxes);
//! - a node whose every direction is already covered is skipped (occlusion culling: what it
//!   holds is hidden behind nearer surfaces, Christensen 2008 §5.3);
//! - a node that looks small — box diagonal below `splat` × its distance — and lies wholly
//!   within the range is drawn as one disk: its aggregate's projected area
//!   ([`super::tree::Aggregate::projected_area`]) at its centroid, facing the receiver. A disk
//!   smaller than a pixel (1/256 of the cosine-weighted hemisphere) adds its share to the
//!   partial coverage of the pixel it lies in; a larger one covers the directions inside it.
//!   Point-sampling small disks instead was tried first and fails on regular geometry: the
//!   disks of a far grid and the sample lattice alias (a 32 × 32 grid at height 3 covered 3
//!   directions where 32 were due);
//! - otherwise its children are visited, and a leaf's triangles are drawn exactly.
//!
//! With `splat = 0` nothing is drawn as a disk and the result is the ray-traced mode's at 256
//! rays up to rounding at triangle edges (tests check).
//!
//! The walk runs in a `#[target_feature(enable = "avx512f")]` copy on CPUs that have it (the
//! buffer's 16-lane loops are then one instruction each), else in the baseline build; both
//! compute the same IEEE operations in the same order, so results do not depend on the CPU.

// `!(x > 0.0)` on purpose: NaN takes the early-out branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::buffer::{triangle_cap, Cap, MicroBuffer, SAMPLES, WHOLE};
use super::tree::Tree;
use crate::bvh::build::MAX_DEPTH;

/// Ray origins sit this far along the normal (normalized frame), as in [`crate::rays`].
pub use crate::rays::trace::OFFSET;

/// Per-bake settings of the walk (normalized frame).
#[derive(Clone, Copy, Debug)]
pub struct Walk<'a> {
    pub tree: &'a Tree,
    /// Hits count at distances `≤ tmax` (∞ for no cutoff).
    pub tmax: f32,
    /// A node whose box diagonal is below `splat × distance` is drawn as a disk.
    pub splat: f32,
}

/// Counts of one or many receivers' walks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct WalkCounts {
    /// Nodes popped from the walk's stack.
    pub nodes_visited: u64,
    /// Nodes skipped as below the tangent plane.
    pub nodes_culled_horizon: u64,
    /// Nodes skipped as beyond the range.
    pub nodes_culled_range: u64,
    /// Nodes skipped because every direction towards them was covered.
    pub nodes_culled_covered: u64,
    /// Nodes drawn as one disk.
    pub splats: u64,
    /// Triangles drawn exactly.
    pub triangles: u64,
    /// Receivers whose every direction was covered before the walk ended.
    pub receivers_covered: u64,
}

impl WalkCounts {
    pub fn add(&mut self, o: &WalkCounts) {
        self.nodes_visited += o.nodes_visited;
        self.nodes_culled_horizon += o.nodes_culled_horizon;
        self.nodes_culled_range += o.nodes_culled_range;
        self.nodes_culled_covered += o.nodes_culled_covered;
        self.splats += o.splats;
        self.triangles += o.triangles;
        self.receivers_covered += o.receivers_covered;
    }
}

#[inline(always)]
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Walk<'_> {
    /// Walks the tree for the receiver whose rays start at `origin` about the unit `normal`,
    /// drawing into `buf`; adds to `counts`.
    pub fn run(
        &self,
        origin: [f32; 3],
        normal: [f32; 3],
        buf: &mut MicroBuffer,
        counts: &mut WalkCounts,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if avx512() {
                // SAFETY: the CPU has AVX-512F (checked at run time).
                return unsafe { self.run_avx512(origin, normal, buf, counts) };
            }
        }
        self.run_impl(origin, normal, buf, counts)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn run_avx512(
        &self,
        origin: [f32; 3],
        normal: [f32; 3],
        buf: &mut MicroBuffer,
        counts: &mut WalkCounts,
    ) {
        self.run_impl(origin, normal, buf, counts)
    }

    #[inline(always)]
    fn run_impl(
        &self,
        origin: [f32; 3],
        normal: [f32; 3],
        buf: &mut MicroBuffer,
        counts: &mut WalkCounts,
    ) {
        let tree = self.tree;
        if tree.nodes.is_empty() {
            return;
        }
        let plane = -0.5 * OFFSET;
        let tmax = self.tmax;
        let tmax2 = tmax * tmax;
        let splat2 = self.splat * self.splat;
        let abs_n = normal.map(f32::abs);
        let mut stack = [0u32; MAX_DEPTH + 2];
        let mut top = 1usize;
        let mut c = WalkCounts::default();
        while top > 0 {
            top -= 1;
            let i = stack[top] as usize;
            let node = &tree.nodes[i];
            c.nodes_visited += 1;
            let half: [f32; 3] = std::array::from_fn(|a| 0.5 * (node.hi[a] - node.lo[a]));
            let centre: [f32; 3] =
                std::array::from_fn(|a| 0.5 * (node.hi[a] + node.lo[a]) - origin[a]);
            // Highest point of the box above the tangent plane.
            if dot(normal, centre) + dot(abs_n, half) <= plane {
                c.nodes_culled_horizon += 1;
                continue;
            }
            let dist2 = dot(centre, centre);
            if tmax.is_finite() {
                let gap: [f32; 3] = std::array::from_fn(|a| (centre[a].abs() - half[a]).max(0.0));
                if dot(gap, gap) > tmax2 {
                    c.nodes_culled_range += 1;
                    continue;
                }
            }
            let radius2 = dot(half, half);
            // Box diagonal (2·radius) below splat × distance.
            if 4.0 * radius2 < splat2 * dist2 {
                let dist = dist2.sqrt();
                let radius = radius2.sqrt();
                if !tmax.is_finite() || dist + radius <= tmax {
                    self.splat(i, origin, normal, buf);
                    c.splats += 1;
                    if buf.full() {
                        break;
                    }
                    continue;
                }
            }
            if dist2 > radius2 * (1.0 + 1e-4) {
                let dist = dist2.sqrt();
                let cap = Cap::of_ball(centre, dist, radius2.sqrt() * (1.0 + 1e-5));
                if !buf.uncovered_in(&cap) {
                    c.nodes_culled_covered += 1;
                    continue;
                }
            }
            if node.is_leaf() {
                for t in &tree.triangles[node.triangles()] {
                    let (a, b, d) = (sub(t[0], origin), sub(t[1], origin), sub(t[2], origin));
                    // Wholly below the tangent plane: no ray reaches it.
                    if dot(normal, a).max(dot(normal, b)).max(dot(normal, d)) <= plane {
                        continue;
                    }
                    let cap = triangle_cap(a, b, d).unwrap_or(WHOLE);
                    buf.cover_triangle(a, b, d, tmax, &cap);
                    c.triangles += 1;
                }
                if buf.full() {
                    break;
                }
                continue;
            }
            // Nearest child last on the stack, so it is drawn first.
            let (l, r) = (i + 1, node.first as usize);
            let d = |k: usize| {
                let n = &tree.nodes[k];
                let m: [f32; 3] = std::array::from_fn(|a| 0.5 * (n.hi[a] + n.lo[a]) - origin[a]);
                dot(m, m)
            };
            let (near, far) = if d(l) <= d(r) { (l, r) } else { (r, l) };
            debug_assert!(top + 2 <= stack.len());
            stack[top] = far as u32;
            stack[top + 1] = near as u32;
            top += 2;
        }
        if buf.full() {
            c.receivers_covered += 1;
        }
        counts.add(&c);
    }

    /// Draws node `i` as a disk of its projected area at its centroid, facing the origin.
    #[inline(always)]
    fn splat(&self, i: usize, origin: [f32; 3], normal: [f32; 3], buf: &mut MicroBuffer) {
        let agg = &self.tree.aggregates[i];
        let g = sub(agg.centroid, origin);
        let d2 = dot(g, g);
        if !(d2 > 0.0) {
            return;
        }
        let d = d2.sqrt();
        let w = g.map(|x| x / d);
        let area = agg.projected_area(w);
        if !(area > 0.0) {
            return;
        }
        // The disk's solid angle, ≈ area/d², and its share of the cosine-weighted hemisphere
        // in pixels (each pixel holds 1/256 of it).
        let omega = area / d2;
        let pixels = omega * dot(w, normal) * (SAMPLES as f32 / std::f32::consts::PI);
        if pixels < 1.0 {
            buf.add_partial(w, pixels.max(0.0));
            return;
        }
        // Larger than a pixel: cover the directions inside it, 2π(1 − cos α) = Ω.
        let cos = (1.0 - omega / (2.0 * std::f32::consts::PI)).max(-1.0);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        buf.cover_cap(&Cap {
            centre: w,
            cos,
            sin,
        });
    }
}

#[cfg(target_arch = "x86_64")]
fn avx512() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
    })
}
