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
//! Tried and rejected: a walk shared by 16–64 neighbouring receivers (Morton order) down to
//! nodes a few times the group's size, each receiver walking on from there, with the nodes
//! small for the whole group drawn as disks by all (the issue's "receivers of one leaf sharing
//! one traversal"). On stanford-bunny at unlimited range it was no faster (1.95–2.15 s against
//! 1.92 s, 2 threads): the shared walk cannot cull by any one receiver's tangent plane or
//! coverage, so it hands each receiver many small roots that its own walk would have culled
//! in one test higher up (1,174 slot tests per receiver instead of 903, horizon culls 352
//! instead of 65).
//!
//! Also tried: disks of more than a pixel with a soft edge one pixel wide (partial coverage
//! falling linearly in the cosine) instead of covering the directions inside them: no RMSE
//! changed in the fourth digit at splat 0.1–0.2 on bunny, teapot and nefertiti at unlimited
//! range, so they are drawn hard.
//!
//! And: spreading each sub-pixel disk's partial coverage over the directions within a pixel of
//! it (weights `cos δ − cos ρ`, normalized to the disk's share) instead of adding it all to its
//! own pixel: RMSE fell a little at unlimited range (bunny 0.0066 → 0.0061, teapot 0.0059 →
//! 0.0054) but the bake took 1.6x as long, worse against rays at equal RMSE; and weighting a
//! pixel's partial coverage by the open fraction of its 3 × 3 neighbours, which made every
//! mesh worse (bunny 0.0081).
//!
//! With `splat = 0` nothing is drawn as a disk and the result is the ray-traced mode's at 256
//! rays up to rounding at triangle edges (tests check).
//!
//! The walk reads the 4-wide tree: a node's four child slots are tested together, survivors
//! opened nearest first. It runs in a `#[target_feature(enable = "avx512f")]` copy with the
//! buffer's [`crate::cpu::Avx512`] lanes on CPUs that have it (compares straight into mask
//! registers), else with the [`Portable`] loops; both compute the same IEEE operations in the
//! same order, so results do not depend on the CPU (tested bit for bit).

// `!(x > 0.0)` on purpose: NaN takes the early-out branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::buffer::{triangle_cap, Cap, Lanes, MicroBuffer, Portable, SAMPLES, WHOLE};
use super::tree::{Tree, EMPTY, WIDTH};
use crate::bvh::build::MAX_DEPTH;
use crate::math::{dot, sub};

/// Ray origins sit this far along the normal (normalized frame), as in [`crate::rays`].
pub use crate::sampling::OFFSET;

/// Per-bake settings of the walk (normalized frame).
#[derive(Clone, Copy, Debug)]
pub struct Walk<'a> {
    pub tree: &'a Tree,
    /// Hits count at distances `≤ tmax` (∞ for no cutoff).
    pub tmax: f32,
    /// A node whose box diagonal is below `splat × distance` is drawn as a disk.
    pub splat: f32,
    /// Skip nodes whose every direction is already covered (never changes a result; off only
    /// in the test that checks so).
    pub cull_covered: bool,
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

crate::counts::add_fields!(WalkCounts {
    nodes_visited,
    nodes_culled_horizon,
    nodes_culled_range,
    nodes_culled_covered,
    splats,
    triangles,
    receivers_covered
});

impl WalkCounts {
    pub fn add(&mut self, o: &WalkCounts) {
        *self += *o;
    }
}

impl Walk<'_> {
    crate::cpu::best_lanes! {
        /// Walks the tree for the receiver whose rays start at `origin` about the unit
        /// `normal`, drawing into `buf`; adds to `counts`. The whole walk (the portable parts
        /// too) is compiled for each instruction set.
        pub fn run / run_avx512 / run_avx2 (&self, origin: [f32; 3], normal: [f32; 3],
            buf: &mut MicroBuffer, counts: &mut WalkCounts)
            = |lanes| self.run_impl(lanes, origin, normal, buf, counts);
        portable = Portable
    }

    #[inline(always)]
    fn run_impl<I: Lanes>(
        &self,
        lanes: I,
        origin: [f32; 3],
        normal: [f32; 3],
        buf: &mut MicroBuffer,
        counts: &mut WalkCounts,
    ) {
        let tree = self.tree;
        if tree.wide.is_empty() {
            return;
        }
        let plane = -0.5 * OFFSET;
        let tmax = self.tmax;
        let tmax2 = tmax * tmax;
        let splat2 = self.splat * self.splat;
        let abs_n = normal.map(f32::abs);
        // Each wide node leaves at most three siblings on the stack per level.
        let mut stack = [0u32; 3 * MAX_DEPTH + 4];
        let mut top = 1usize;
        let mut c = WalkCounts::default();
        'walk: while top > 0 {
            top -= 1;
            let w = stack[top] as usize;
            let node = &tree.wide[w];
            // The four child boxes at once.
            let mut half = [[0.0f32; WIDTH]; 3];
            let mut centre = [[0.0f32; WIDTH]; 3];
            for a in 0..3 {
                for j in 0..WIDTH {
                    let (lo, hi) = (node.bounds[2 * a][j], node.bounds[2 * a + 1][j]);
                    half[a][j] = 0.5 * (hi - lo);
                    centre[a][j] = 0.5 * (hi + lo) - origin[a];
                }
            }
            // The culling quantities of the four slots as plain lane loops (vectorized).
            let mut height = [0.0f32; WIDTH];
            let mut gap2 = [0.0f32; WIDTH];
            let mut dist2 = [0.0f32; WIDTH];
            let mut radius2 = [0.0f32; WIDTH];
            for j in 0..WIDTH {
                let (h, m) = (
                    [half[0][j], half[1][j], half[2][j]],
                    [centre[0][j], centre[1][j], centre[2][j]],
                );
                // Highest point of the box above the tangent plane.
                height[j] = dot(normal, m) + dot(abs_n, h);
                let gap: [f32; 3] = std::array::from_fn(|a| (m[a].abs() - h[a]).max(0.0));
                gap2[j] = dot(gap, gap);
                dist2[j] = dot(m, m);
                radius2[j] = dot(h, h);
            }
            // Survivors to open: (squared distance, slot).
            let mut open = [(0.0f32, 0usize); WIDTH];
            let mut n_open = 0;
            for j in 0..WIDTH {
                if node.child[j] == EMPTY {
                    continue;
                }
                c.nodes_visited += 1;
                if height[j] <= plane {
                    c.nodes_culled_horizon += 1;
                    continue;
                }
                if tmax.is_finite() && gap2[j] > tmax2 {
                    c.nodes_culled_range += 1;
                    continue;
                }
                let (d2, r2) = (dist2[j], radius2[j]);
                // Box diagonal (2·radius) below splat × distance, wholly within range.
                if 4.0 * r2 < splat2 * d2 && (!tmax.is_finite() || d2.sqrt() + r2.sqrt() <= tmax) {
                    self.splat(lanes, tree.sources[w][j] as usize, origin, normal, buf);
                    c.splats += 1;
                    continue;
                }
                if self.cull_covered && d2 > r2 * (1.0 + 1e-4) {
                    let m = [centre[0][j], centre[1][j], centre[2][j]];
                    let cap = Cap::of_ball(m, d2.sqrt(), r2.sqrt() * (1.0 + 1e-5));
                    if !buf.uncovered_in(lanes, &cap) {
                        c.nodes_culled_covered += 1;
                        continue;
                    }
                }
                // Insertion by distance (at most four).
                let mut k = n_open;
                while k > 0 && open[k - 1].0 > d2 {
                    open[k] = open[k - 1];
                    k -= 1;
                }
                open[k] = (d2, j);
                n_open += 1;
            }
            if buf.full() {
                break;
            }
            // Nearest first: leaves are drawn now, subtrees pushed so the nearest pops first.
            let open = &open[..n_open];
            for &(_, j) in open.iter() {
                if node.count[j] == 0 {
                    continue;
                }
                let first = node.child[j] as usize;
                for t in &tree.triangles[first..first + node.count[j] as usize] {
                    let (a, b, d) = (sub(t[0], origin), sub(t[1], origin), sub(t[2], origin));
                    // Wholly below the tangent plane: no ray reaches it.
                    if dot(normal, a).max(dot(normal, b)).max(dot(normal, d)) <= plane {
                        continue;
                    }
                    let cap = triangle_cap(a, b, d).unwrap_or(WHOLE);
                    buf.cover_triangle(lanes, a, b, d, tmax, &cap);
                    c.triangles += 1;
                }
                if buf.full() {
                    break 'walk;
                }
            }
            for &(_, j) in open.iter().rev() {
                if node.count[j] == 0 {
                    debug_assert!(top < stack.len());
                    stack[top] = node.child[j];
                    top += 1;
                }
            }
        }
        if buf.full() {
            c.receivers_covered += 1;
        }
        counts.add(&c);
    }

    /// Draws node `i` as a disk of its projected area at its centroid, facing the origin.
    #[inline(always)]
    fn splat<I: Lanes>(
        &self,
        lanes: I,
        i: usize,
        origin: [f32; 3],
        normal: [f32; 3],
        buf: &mut MicroBuffer,
    ) {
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
        buf.cover_cap(
            lanes,
            &Cap {
                centre: w,
                cos,
                sin,
            },
        );
    }
}
