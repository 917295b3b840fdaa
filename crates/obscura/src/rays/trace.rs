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

use crate::bvh::near::Near;
use crate::bvh::packet::{self, Packet, PacketCounts, PacketLanes, PACKET};
use crate::bvh::{Bvh, Hemisphere};
use crate::sampling::{receiver_key, round_shift, HammersleySet, VertexSampler, OFFSET};

/// Per-bake settings of the tracer (normalized frame).
#[derive(Clone, Copy, Debug)]
pub struct Tracer<'a> {
    pub bvh: &'a Bvh,
    /// The unshifted sample points (their count is the rays per vertex, or per round with a
    /// tolerance).
    pub set: &'a HammersleySet,
    pub seed: u64,
    /// Hits count at distances `≤ tmax` (∞ for no cutoff).
    pub tmax: f32,
    /// Whether to try to prove vertices fully open before tracing.
    pub open_test: bool,
    /// With a tolerance E: rounds of `set` until the receiver's error estimate allows E
    /// ([`Tracer::receive`]); without, one round.
    pub tolerance: Option<f64>,
}

/// The most rounds a receiver traces with a tolerance: with rounds of
/// [`super::TOLERANCE_ROUND_RAYS`], 4096 rays, the reference's count.
pub(crate) const MAX_ROUNDS: u32 = 128;

/// What one walk of a receiver's set came to: its result, and the sums the estimate is made
/// of (in ray order, f64): of the open rays' weights, of all weights, of the squared weights,
/// and with `BENT` of the open rays' `w·d`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Walked {
    pub result: VertexResult,
    pub open: f64,
    pub total: f64,
    pub squares: f64,
    pub bent: [f64; 3],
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

/// The directions of `sampler` into `dirs`, ordered by [`VertexSampler::cell`] (and by index
/// within a cell): a packet's groups of lanes then hold rays of one part of the hemisphere, so a
/// box seen under a small angle meets the rays of few groups. A vertex's value is a count of
/// hits, which the order does not change; nor does it change which rays are the probes of the
/// open test in a way that matters (the test never changes a value). Generic over the lanes
/// only so that each `#[target_feature]` walk inlines its own copy, compiled for its
/// instruction set.
#[inline(always)]
fn directions_by_cell<L: PacketLanes>(
    _lanes: L,
    sampler: &VertexSampler<'_>,
    dirs: &mut Vec<[f32; 3]>,
    weights: &mut Vec<f64>,
) {
    let n = sampler.len();
    let mut start = [0usize; 9];
    for i in 0..n {
        start[sampler.cell(i) + 1] += 1;
    }
    for c in 0..8 {
        start[c + 1] += start[c];
    }
    let mut order = vec![0usize; n];
    for i in 0..n {
        let c = sampler.cell(i);
        order[start[c]] = i;
        start[c] += 1;
    }
    dirs.clear();
    dirs.resize(n, [0.0; 3]);
    weights.clear();
    weights.resize(n, 1.0);
    sampler.directions(&order, dirs, weights);
}

impl Tracer<'_> {
    crate::cpu::best_lanes! {
        /// The accessibility of the receiver at `position` with unit `normal`; `dirs` is
        /// scratch space for its ray directions. Its rays go through the tree in packets
        /// ([`crate::bvh::packet`]) on the best lanes of this CPU; the answer does not depend
        /// on which.
        pub fn vertex / vertex_avx512 / vertex_avx2 (&self, position: [f32; 3],
            normal: [f32; 3], near: Option<&Near>, dirs: &mut Vec<[f32; 3]>,
            counts: &mut PacketCounts) -> VertexResult
            = |lanes| self.receive::<_, false>(lanes, position, normal, near, dirs, counts).0;
        portable = packet::Portable
    }

    crate::cpu::best_lanes! {
        /// [`Tracer::vertex`], and the vertex's bent normal: the unit cosine-weighted mean of its
        /// unoccluded ray directions (`Σ w·d` over the rays that hit nothing, normalized; the
        /// rays are cosine-distributed, so their plain mean is the cosine-weighted one). A vertex
        /// whose every ray is occluded gets its `normal`. A vertex the open test proves open gets
        /// the mean of all its rays, exactly what tracing them would give. The accessibility is
        /// bit-identical to [`Tracer::vertex`]'s: the bent sum is a separate pass over the same
        /// hit masks, compiled only into this entry (a const generic of the walk).
        pub fn bent_vertex / bent_vertex_avx512 / bent_vertex_avx2 (&self,
            position: [f32; 3], normal: [f32; 3], near: Option<&Near>, dirs: &mut Vec<[f32; 3]>,
            counts: &mut PacketCounts) -> (VertexResult, [f32; 3])
            = |lanes| bent(self.receive::<_, true>(lanes, position, normal, near, dirs, counts),
                normal);
        portable = packet::Portable
    }

    /// One receiver's rays on the given lanes, shifted by a hash of the seed and its position
    /// and normal ([`receiver_key`]); with `BENT`, also `Σ w·d` over its unoccluded rays (in ray
    /// order, f64), else zero ([`bent`] turns it into [`Tracer::bent_vertex`]'s answer).
    ///
    /// Without a tolerance: one walk of the set (round 0). With a tolerance E: rounds of the
    /// set, round `r` shifted by [`round_shift`]`(key, r)` (each round's azimuths rotated
    /// independently, its elevations moved to other strata, so that the rounds so far stratify
    /// the elevation as one larger set would), until the estimate's plain Monte Carlo standard
    /// error, `√(â(1 − â)·Σw²) / Σw` from the binomial variance of the hits so far (`â` the
    /// estimate, the sums over every ray traced), is at most E, or [`MAX_ROUNDS`] rounds are
    /// traced. The binomial variance bounds that of a stratified set of as many points, which
    /// is what makes E a bound on the RMSE (see `docs/tolerance.md` for what it does not
    /// cover). A receiver whose rays so far are all open
    /// or all occluded (`â` = 1 or 0) stops after its first round. The value is then
    /// `Σw·open / Σw` over every round, exactly 1 with no hit and 0 with all.
    #[inline(always)]
    pub(crate) fn receive<L: PacketLanes, const BENT: bool>(
        &self,
        lanes: L,
        position: [f32; 3],
        normal: [f32; 3],
        near: Option<&Near>,
        dirs: &mut Vec<[f32; 3]>,
        counts: &mut PacketCounts,
    ) -> (VertexResult, [f64; 3]) {
        let key = receiver_key(self.seed, position, normal);
        // Rounds stratify the elevation jointly in strata of the set's size (a power of two
        // with a tolerance; round 0 alone does not use it).
        let log2 = self.set.len().trailing_zeros();
        let first = self.walk::<L, BENT>(
            lanes,
            round_shift(key, 0, log2),
            position,
            normal,
            near,
            dirs,
            counts,
        );
        let Some(tolerance) = self.tolerance else {
            return (first.result, first.bent);
        };
        let bound = tolerance * tolerance;
        let mut sum = first;
        let mut round = 1;
        loop {
            let a = sum.open / sum.total;
            let variance = a * (1.0 - a) * sum.squares / (sum.total * sum.total);
            // Go on only while the variance is above the bound: a NaN (no weight) stops.
            if round >= MAX_ROUNDS
                || variance.partial_cmp(&bound) != Some(std::cmp::Ordering::Greater)
            {
                break;
            }
            let w = self.walk::<L, BENT>(
                lanes,
                round_shift(key, round, log2),
                position,
                normal,
                near,
                dirs,
                counts,
            );
            sum.open += w.open;
            sum.total += w.total;
            sum.squares += w.squares;
            sum.result.rays_traced += w.result.rays_traced;
            for a in 0..3 {
                sum.bent[a] += w.bent[a];
            }
            round += 1;
        }
        let result = VertexResult {
            accessibility: if round == 1 {
                first.result.accessibility
            } else {
                (sum.open / sum.total) as f32
            },
            rays_traced: sum.result.rays_traced,
            proved_open: first.result.proved_open && round == 1,
        };
        (result, sum.bent)
    }

    /// One walk of the set shifted by `shift` on the given lanes (see [`Walked`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the receiver, its group's near set, the scratch
    pub(crate) fn walk<L: PacketLanes, const BENT: bool>(
        &self,
        lanes: L,
        shift: [u32; 2],
        position: [f32; 3],
        normal: [f32; 3],
        near: Option<&Near>,
        dirs: &mut Vec<[f32; 3]>,
        counts: &mut PacketCounts,
    ) -> Walked {
        let origin: [f32; 3] = std::array::from_fn(|a| position[a] + OFFSET * normal[a]);
        let sampler = VertexSampler::new(self.set, normal, shift);
        let mut weights = Vec::new();
        directions_by_cell(lanes, &sampler, dirs, &mut weights);
        let rays = dirs.len() as u32;
        // Every ray goes up from the origin (n·d ≥ 0 up to rounding), so nothing below the
        // origin's tangent plane lowered by half the offset can be hit: the margin of
        // `reach` (adjacent triangles of a flat or convex neighbourhood lie at −OFFSET).
        let floor: f32 = (0..3).map(|a| normal[a] * origin[a]).sum::<f32>() - 0.5 * OFFSET;
        // Which rays hit, a mask per packet of PACKET rays.
        let mut hit_masks = vec![0u64; dirs.len().div_ceil(PACKET)];
        // Probe rays first: a vertex that one of them finds occluded is not open, and the test
        // is not worth its cost. They are spread over the rays (which are sorted by cell), so
        // that they look into every part of the hemisphere.
        let probes = if self.open_test {
            (dirs.len() / PROBE_FRACTION).max(4).min(dirs.len())
        } else {
            0
        };
        let stride = dirs.len() / probes.max(1);
        let probe_index = |k: usize| k * stride;
        let mut hit = 0;
        for first in (0..probes).step_by(PACKET) {
            let ks = first..(first + PACKET).min(probes);
            let chosen: Vec<[f32; 3]> = ks.clone().map(|k| dirs[probe_index(k)]).collect();
            let p = Packet::new(origin, &chosen, self.tmax).above(normal, floor);
            let m = self.occluded(lanes, &p, p.all(), near, counts);
            hit += m.count_ones();
            for (j, k) in ks.enumerate() {
                let i = probe_index(k);
                hit_masks[i / PACKET] |= (m >> j & 1) << (i % PACKET);
            }
        }
        if probes > 0 && hit == 0 {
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
                let r = VertexResult {
                    accessibility: 1.0,
                    rays_traced: probes as u32,
                    proved_open: true,
                };
                let (total, squares) = weight_sums(&weights);
                // Every ray is open: the sum over all of them, as tracing would give.
                return Walked {
                    result: r,
                    open: total,
                    total,
                    squares,
                    bent: open_sum::<BENT>(dirs, &weights, &[]),
                };
            }
        }
        // The other rays, a packet at a time (the probes' answers are known).
        for first in (0..dirs.len()).step_by(PACKET) {
            let end = (first + PACKET).min(dirs.len());
            let p = Packet::new(origin, &dirs[first..end], self.tmax).above(normal, floor);
            let mut done = 0u64;
            for k in 0..probes {
                let i = probe_index(k);
                if (first..end).contains(&i) {
                    done |= 1 << (i - first);
                }
            }
            let m = self.occluded(lanes, &p, p.all() & !done, near, counts);
            hit += m.count_ones();
            hit_masks[first / PACKET] |= m;
        }
        // Σ w·open and Σ w, both summed in ray order (integers for unit weights), and Σ w².
        let (mut open, mut total, mut squares) = (0.0f64, 0.0f64, 0.0f64);
        for (i, &w) in weights.iter().enumerate() {
            total += w;
            squares += w * w;
            if hit_masks[i / PACKET] >> (i % PACKET) & 1 == 0 {
                open += w;
            }
        }
        let accessibility = if sampler.is_weighted() {
            // Exactly 1 with no hit, 0 with all.
            (open / total) as f32
        } else {
            ((rays - hit) as f64 / rays as f64) as f32
        };
        let r = VertexResult {
            accessibility,
            rays_traced: rays,
            proved_open: false,
        };
        Walked {
            result: r,
            open,
            total,
            squares,
            bent: open_sum::<BENT>(dirs, &weights, &hit_masks),
        }
    }

    /// Which rays of `active` in `p` hit: with a near set, by the shared descent
    /// ([`crate::bvh::near`]), else by a plain packet traversal; the same answer either way.
    #[inline(always)]
    fn occluded<L: PacketLanes>(
        &self,
        lanes: L,
        p: &Packet,
        active: u64,
        near: Option<&Near>,
        counts: &mut PacketCounts,
    ) -> u64 {
        match near {
            Some(near) => self.bvh.occluded_packet_near(lanes, p, active, near, counts),
            None => self.bvh.occluded_packet(lanes, p, active, counts),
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

/// `(Σ w, Σ w²)` in ray order.
fn weight_sums(weights: &[f64]) -> (f64, f64) {
    weights
        .iter()
        .fold((0.0, 0.0), |(t, q), &w| (t + w, q + w * w))
}

/// `Σ w·d` over the rays whose bit in `hit_masks` is clear (every ray when `hit_masks` is
/// empty), in ray order, in f64; zero without `BENT` (nothing is computed).
#[inline(always)]
fn open_sum<const BENT: bool>(dirs: &[[f32; 3]], weights: &[f64], hit_masks: &[u64]) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    if !BENT {
        return s;
    }
    for (i, (d, &w)) in dirs.iter().zip(weights).enumerate() {
        let hit = hit_masks
            .get(i / PACKET)
            .is_some_and(|m| m >> (i % PACKET) & 1 == 1);
        if !hit {
            for a in 0..3 {
                s[a] += w * d[a] as f64;
            }
        }
    }
    s
}

/// A [`Tracer::walk`] with `BENT` as [`Tracer::bent_vertex`] answers: the sum made a unit
/// vector, or `normal` where it has no length.
#[inline(always)]
pub(crate) fn bent(walked: (VertexResult, [f64; 3]), normal: [f32; 3]) -> (VertexResult, [f32; 3]) {
    (walked.0, unit_or(walked.1, normal))
}

/// `v` scaled to unit length and rounded to f32, or `fallback` when `v` has no length (or is
/// not finite).
pub(crate) fn unit_or(v: [f64; 3], fallback: [f32; 3]) -> [f32; 3] {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if len > 0.0 && len.is_finite() {
        v.map(|c| (c / len) as f32)
    } else {
        fallback
    }
}
