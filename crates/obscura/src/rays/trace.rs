//! Tracing one vertex: its rays, each an any-hit query, and the fully-open test that can spare
//! most of them.
//!
//! A vertex's rays all start at `p + OFFSET·n` (normalized frame) and go into the hemisphere
//! about `n`, so every point a ray can reach within the range lies in the ball of radius R about
//! the origin and on the upper side of the origin's tangent plane. The rays also stay inside a
//! cone about `n`: none is lower than the lowest of them (a cosine of at most `1/√n` for a
//! power-of-two `n` rays, whose sampler stratifies `sin²θ` into `n` strata), and a triangle outside that cone, such
//! as a neighbour rising just above the tangent plane at a slightly concave vertex, cannot be hit
//! either. If no triangle reaches into ball ∩ half-space ∩ cone
//! ([`crate::bvh::Bvh::reaches_into_within`]), no ray can hit anything and the value is 1
//! exactly. The region handed to the BVH is larger than the true one by margins far above rounding
//! (the plane lowered by half the offset, the radius raised by a relative 1e-5, the cone widened
//! by `CONE_MARGIN`), so the test can only fail to prove, never prove open a vertex a ray would
//! see occluded: results are bit-identical with and without it (tests lock this in on random
//! scenes and on every shared mesh).
//!
//! The test is worth its cost only where tracing is dearer than the proof: the vertex first
//! traces a few probe rays (one in `PROBE_FRACTION` = 16, at least 4; a hit ends the idea), and the proof is
//! abandoned past a work budget proportional to the rays it would save. When the test runs at
//! all is decided per bake: see [`super::bake_rays`].

use crate::bvh::{Bvh, Hemisphere, Ray};
use crate::sampling::{HammersleySet, VertexSampler, OFFSET};

/// Per-bake settings of the tracer (normalized frame).
#[derive(Clone, Copy, Debug)]
pub struct Tracer<'a> {
    pub bvh: &'a Bvh,
    /// The unshifted sample points (their count is the rays per vertex).
    pub set: &'a HammersleySet,
    pub seed: u64,
    /// Hits count at distances `≤ tmax` (∞ for no cutoff).
    pub tmax: f32,
    /// Whether to try to prove vertices fully open before tracing.
    pub open_test: bool,
}

/// What one vertex came to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexResult {
    /// Fraction of rays that hit nothing within the range.
    pub accessibility: f32,
    /// Rays traced (only the probes when the open test proved the vertex open).
    pub rays_traced: u32,
    /// Whether the open test proved the vertex open (its value is then exactly 1).
    pub proved_open: bool,
}

/// Rays traced before the open test is tried (one in this many, at least 4): most occluded
/// vertices show it in these, and the test is not worth its cost for them.
const PROBE_FRACTION: usize = 16;

/// Work units (node visits and triangle tests) the open test may spend per ray it would save;
/// beyond that, tracing the rays is cheaper than going on with the proof.
const OPEN_TEST_BUDGET_PER_RAY: u64 = 2;

/// How far below its rays' lowest cosine a vertex's cone is widened: ~1e-3 rad, ten thousand
/// times the rounding of a direction to f32 and of a hit by the f32 triangle test.
const CONE_MARGIN: f64 = 1e-3;

impl Tracer<'_> {
    /// The accessibility of input vertex `vertex` at `position` with unit `normal`; `dirs` is
    /// scratch space for the vertex's ray directions.
    pub fn vertex(
        &self,
        vertex: u32,
        position: [f32; 3],
        normal: [f32; 3],
        dirs: &mut Vec<[f32; 3]>,
    ) -> VertexResult {
        let origin: [f32; 3] = std::array::from_fn(|a| position[a] + OFFSET * normal[a]);
        let sampler = VertexSampler::new(self.set, normal, self.seed, vertex);
        dirs.clear();
        dirs.extend((0..sampler.len()).map(|i| sampler.direction(i)));
        let rays = dirs.len() as u32;
        let hit = |dir: &[f32; 3]| {
            let ray = Ray {
                origin,
                dir: *dir,
                tmax: self.tmax,
            };
            self.bvh.occluded(&ray)
        };
        // Probe rays first: a vertex that one of them finds occluded is not open, and the test
        // is not worth its cost.
        let probes = if self.open_test {
            (dirs.len() / PROBE_FRACTION).max(4).min(dirs.len())
        } else {
            0
        };
        let mut hits = dirs[..probes].iter().filter(|d| hit(d)).count() as u32;
        if probes > 0 && hits == 0 {
            // The rays stay in the cone n̂·d ≥ (their lowest cosine).
            let n = sampler.normal();
            let lowest = dirs
                .iter()
                .map(|d| n[0] * d[0] as f64 + n[1] * d[1] as f64 + n[2] * d[2] as f64)
                .fold(f64::INFINITY, f64::min);
            let cone = (lowest - CONE_MARGIN).max(0.0) as f32;
            let region = self.reach(origin, normal, cone);
            let budget = (OPEN_TEST_BUDGET_PER_RAY * (rays as u64 - probes as u64)).max(1);
            if self.bvh.reaches_into_within(&region, budget) == Some(false) {
                return VertexResult {
                    accessibility: 1.0,
                    rays_traced: probes as u32,
                    proved_open: true,
                };
            }
        }
        hits += dirs[probes..].iter().filter(|d| hit(d)).count() as u32;
        VertexResult {
            accessibility: ((rays - hits) as f64 / rays as f64) as f32,
            rays_traced: rays,
            proved_open: false,
        }
    }

    /// A region that contains every point a ray from `origin` about `normal`, within `cone`,
    /// can reach.
    ///
    /// Margins: a direction rounded to f32 has `n·d ≥ −1e-7`, and every hit is within distance
    /// ~1 of the origin (the scene's bounding box has diagonal 1 in this frame), so a reachable
    /// point is at most ~1e-7 below the origin's tangent plane, far above the plane lowered by
    /// `OFFSET / 2 = 5e-5`; adjacent triangles of a flat or convex neighbourhood lie at
    /// `−OFFSET` and stay out. The cone is widened by [`CONE_MARGIN`].
    fn reach(&self, origin: [f32; 3], normal: [f32; 3], cone: f32) -> Hemisphere {
        let radius = if self.tmax == f32::INFINITY {
            f32::INFINITY
        } else {
            self.tmax * (1.0 + 1e-5) + 1e-6
        };
        let height: f32 = (0..3).map(|a| normal[a] * origin[a]).sum();
        Hemisphere {
            center: origin,
            radius,
            normal,
            plane: height - 0.5 * OFFSET,
            cone,
        }
    }
}
