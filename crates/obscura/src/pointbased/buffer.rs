//! Point-based AO, stage 2: the per-receiver *micro-buffer* (Christensen 2008, §5: "rasterize
//! the hierarchy cut into a tiny buffer per receiver, with depth"), as a set of 256 cosine-
//! weighted directions of equal weight and one coverage bit each.
//!
//! Directions: the 256-point Hammersley set with the receiver's digital shift, mapped by
//! Malley's method — exactly the directions of [`crate::rays`] at 256 Hammersley rays given
//! the same shift (point-based draws its shift from the vertex index,
//! [`crate::sampling::vertex_shift`]; the ray tracer from the receiver's position and normal),
//! in f32. The points of a (0, 8, 2)-net in base 2 fall one per cell of the 16 × 16 grid
//! of `(u₀, u₁)` and 16 per cell of the 4 × 4 grid, which the polar map turns into 4 bands of
//! `sin²θ` times 4 azimuth quadrants: the 16 *chunks* of 16 directions (one SIMD vector each)
//! this buffer is laid out in. Each chunk has a bounding cap, so a primitive is tested only
//! against the chunks its own bounding cap touches.
//!
//! Coverage instead of depth: a direction is occluded if any surface within the range covers
//! it, which is the same as "its nearest surface is within the range", so a bit per direction
//! (OR over primitives) is all AO needs; the depth of a Christensen micro-buffer matters for
//! colour bleeding and for blending partial coverage, neither of which this buffer does. What
//! hides behind a covered direction cannot count twice: that is the visibility the disk sums
//! lack.
//!
//! Every test here is branch-free over the 16 lanes of a chunk, written as plain loops over
//! `[f32; 16]` that the compiler turns into one AVX-512 (or two AVX2) operation each inside
//! the `#[target_feature]` entry points of [`super::traverse`].

// `!(x > 0.0)` on purpose throughout: NaN takes the early-out branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::math::{cross, dot, sub};
use crate::sampling::frame;

/// Directions per chunk (one 16-lane vector).
pub const LANES: usize = 16;
/// Chunks per buffer.
pub const CHUNKS: usize = 16;
/// Directions per buffer.
pub const SAMPLES: usize = LANES * CHUNKS;

/// Slack added to the cosine thresholds of the conservative cap tests: far above the f32
/// rounding of unit vectors and their dot products (~1e-7), far below any angle that matters.
const CAP_SLACK: f32 = 1e-5;

type L = [f32; LANES];

/// The 16 × 16 directions of one receiver and which of them are covered.
#[derive(Clone, Debug)]
#[repr(C, align(64))]
pub struct MicroBuffer {
    /// `dir[k][axis]`: the directions of chunk `k`, structure of arrays.
    dir: [[L; 3]; CHUNKS],
    /// Bounding caps of the chunks: unit centre (structure of arrays), cosine and sine of the
    /// half-angle (the cosine lowered by [`CAP_SLACK`]).
    cap: [L; 3],
    cap_cos: L,
    cap_sin: L,
    /// Bit `j` of `covered[k]`: direction `j` of chunk `k` is occluded.
    covered: [u16; CHUNKS],
    /// Partial coverage of pixel `(k, j)` by disks smaller than a pixel (in pixels; a covered
    /// bit counts as 1 whatever this holds).
    partial: [L; CHUNKS],
    /// The receiver's frame: tangent, bitangent, normal.
    frame: [[f32; 3]; 3],
    /// `pixel[16a + b]` = `16k + j`: the direction whose sample point lies in cell `(a, b)` of
    /// the 16 × 16 grid of (shifted) `(u₀, u₁)`.
    pixel: [u8; SAMPLES],
}

/// The unshifted points of the 256-point Hammersley set and the angle table the per-receiver
/// mapping reads: shared by every receiver of a bake.
#[derive(Clone, Debug)]
pub struct Pattern {
    /// The 32-bit fractions `(u₀, u₁)` of point `i` before the receiver's shift, in index
    /// order (the shift decides each point's chunk).
    points: Vec<[u32; 2]>,
    /// `(cos, sin)` of `2π·m/256`: a shifted `u₁` is `m/256` plus the shift's low 24 bits,
    /// the same for all 256 points of a receiver, so one rotation turns these into its angles.
    turns: Vec<[f64; 2]>,
}

impl Pattern {
    pub fn new() -> Pattern {
        // Point i of the n-point set is (⌊i·2³²/n⌋, reverse(i)) (see `HammersleySet`).
        Pattern {
            points: (0..SAMPLES as u32)
                .map(|i| [i << 24, i.reverse_bits()])
                .collect(),
            turns: (0..SAMPLES)
                .map(|m| {
                    let (s, c) = (std::f64::consts::TAU * m as f64 / SAMPLES as f64).sin_cos();
                    [c, s]
                })
                .collect(),
        }
    }
}

impl Default for Pattern {
    fn default() -> Self {
        Pattern::new()
    }
}

#[inline(always)]
fn mask(f: impl Fn(usize) -> bool) -> u16 {
    let mut m = 0u16;
    for j in 0..LANES {
        m |= (f(j) as u16) << j;
    }
    m
}

/// The 16-lane tests of the buffer, in implementations that perform the same IEEE operations
/// in the same order (no fused multiply-add), so every one gives the same bits: [`Portable`]
/// loops, which the compiler vectorizes, and, on x86_64, [`Avx2`](crate::cpu::Avx2) (two 8-lane vectors per
/// chunk) and [`Avx512`](crate::cpu::Avx512) (one vector per chunk, comparisons straight into a mask register; the
/// portable loops' bit gathering cost 14% of a bake in the profile).
///
/// A value of a `Lanes` type is a proof that the CPU can run it: [`Portable`] is free to make,
/// [`Avx2::detect`](crate::cpu::Avx2::detect) and [`Avx512::detect`](crate::cpu::Avx512::detect) return one only on a CPU that has the instructions,
/// so the methods are safe to call.
pub trait Lanes: Copy {
    /// Bits of `x·c₀ + y·c₁ + z·c₂ ≥ thr`.
    fn dot_ge(self, v: &[L; 3], c: [f32; 3], thr: f32) -> u16;
    /// Bits of `an ≤ tmax·|x·c₀ + y·c₁ + z·c₂|`.
    fn within(self, v: &[L; 3], c: [f32; 3], an: f32, tmax: f32) -> u16;
    /// Bits of `x·c₀ + y·c₁ + z·c₂ ≥ (cos·kcos[j] − sin·ksin[j]) − CAP_SLACK`.
    fn meets(self, v: &[L; 3], c: [f32; 3], cos: f32, sin: f32, kcos: &L, ksin: &L) -> u16;
}

/// Plain loops (any CPU).
#[derive(Clone, Copy, Debug)]
pub struct Portable;

impl Lanes for Portable {
    #[inline(always)]
    fn dot_ge(self, v: &[L; 3], c: [f32; 3], thr: f32) -> u16 {
        mask(|j| v[0][j] * c[0] + v[1][j] * c[1] + v[2][j] * c[2] >= thr)
    }
    #[inline(always)]
    fn within(self, v: &[L; 3], c: [f32; 3], an: f32, tmax: f32) -> u16 {
        mask(|j| an <= tmax * (v[0][j] * c[0] + v[1][j] * c[1] + v[2][j] * c[2]).abs())
    }
    #[inline(always)]
    fn meets(self, v: &[L; 3], c: [f32; 3], cos: f32, sin: f32, kcos: &L, ksin: &L) -> u16 {
        mask(|j| {
            v[0][j] * c[0] + v[1][j] * c[1] + v[2][j] * c[2]
                >= (cos * kcos[j] - sin * ksin[j]) - CAP_SLACK
        })
    }
}

/// The x86 forms of [`Lanes`], written once over a vector of `$w` lanes (a chunk is `16 / $w`
/// vectors, whose lane bits are put side by side; `$mod` names the instruction set's ops module
/// in [`crate::cpu`]). The same operations in the same order as [`Portable`]'s.
#[cfg(target_arch = "x86_64")]
macro_rules! x86_lanes {
    ($name:ty, $mod:ident, $feature:literal) => {
        mod $mod {
            use super::{L, LANES};
            use crate::cpu::$mod as x;

            /// The bits of `test(h)` for the vectors `h` of a chunk (lanes `h·W .. h·W + W`).
            #[inline(always)]
            fn bits(test: impl Fn(usize) -> u32) -> u16 {
                let mut m = 0u16;
                for h in 0..LANES / x::W {
                    m |= (test(h) as u16) << (x::W * h);
                }
                m
            }

            /// Lanes `h·W .. h·W + W` of `row`.
            #[inline]
            #[target_feature(enable = $feature)]
            fn load(row: &L, h: usize) -> x::V {
                assert!(x::W * (h + 1) <= LANES);
                // SAFETY: the `W` floats read are within the row (checked above).
                unsafe { x::load(row.as_ptr().add(x::W * h)) }
            }

            /// `x·c₀ + y·c₁ + z·c₂` for lanes `h·W .. h·W + W`.
            #[inline]
            #[target_feature(enable = $feature)]
            fn dot(v: &[L; 3], c: [f32; 3], h: usize) -> x::V {
                let x = x::mul(load(&v[0], h), x::set1(c[0]));
                let y = x::mul(load(&v[1], h), x::set1(c[1]));
                let z = x::mul(load(&v[2], h), x::set1(c[2]));
                x::add(x::add(x, y), z)
            }

            #[inline]
            #[target_feature(enable = $feature)]
            pub fn dot_ge(v: &[L; 3], c: [f32; 3], thr: f32) -> u16 {
                let t = x::set1(thr);
                bits(|h| x::ge(dot(v, c, h), t))
            }

            #[inline]
            #[target_feature(enable = $feature)]
            pub fn meets(v: &[L; 3], c: [f32; 3], cos: f32, sin: f32, kcos: &L, ksin: &L) -> u16 {
                bits(|h| {
                    let a = x::mul(x::set1(cos), load(kcos, h));
                    let b = x::mul(x::set1(sin), load(ksin, h));
                    let thr = x::sub(x::sub(a, b), x::set1(super::CAP_SLACK));
                    x::ge(dot(v, c, h), thr)
                })
            }

            #[inline]
            #[target_feature(enable = $feature)]
            pub fn within(v: &[L; 3], c: [f32; 3], an: f32, tmax: f32) -> u16 {
                bits(|h| {
                    let t = x::mul(x::set1(tmax), x::abs(dot(v, c, h)));
                    x::le(x::set1(an), t)
                })
            }
        }

        impl Lanes for $name {
            #[inline(always)]
            fn dot_ge(self, v: &[L; 3], c: [f32; 3], thr: f32) -> u16 {
                // SAFETY: a value of this type exists only on a CPU with the instructions
                // `$mod` is compiled for (see its `detect`).
                unsafe { $mod::dot_ge(v, c, thr) }
            }
            #[inline(always)]
            fn within(self, v: &[L; 3], c: [f32; 3], an: f32, tmax: f32) -> u16 {
                // SAFETY: as in `dot_ge`.
                unsafe { $mod::within(v, c, an, tmax) }
            }
            #[inline(always)]
            fn meets(self, v: &[L; 3], c: [f32; 3], cos: f32, sin: f32, kcos: &L, ksin: &L) -> u16 {
                // SAFETY: as in `dot_ge`.
                unsafe { $mod::meets(v, c, cos, sin, kcos, ksin) }
            }
        }
    };
}

crate::cpu::x86_forms!(x86_lanes);

/// A cone of directions: unit centre, cosine and sine of its half-angle.
#[derive(Clone, Copy, Debug)]
pub struct Cap {
    pub centre: [f32; 3],
    pub cos: f32,
    pub sin: f32,
}

impl Cap {
    /// The cap of directions from the origin to a ball of `radius` at offset `centre` (not
    /// containing the origin: `|centre| > radius`), given `dist = |centre|`.
    #[inline(always)]
    pub fn of_ball(centre: [f32; 3], dist: f32, radius: f32) -> Cap {
        let inv = 1.0 / dist;
        let sin = (radius * inv).min(1.0);
        Cap {
            centre: centre.map(|c| c * inv),
            cos: (1.0 - sin * sin).max(0.0).sqrt(),
            sin,
        }
    }
}

impl MicroBuffer {
    /// The buffer of a receiver with unit `normal` whose sample points are shifted by `shift`
    /// ([`crate::sampling::vertex_shift`]), nothing covered.
    pub fn new(pattern: &Pattern, normal: [f32; 3], shift: [u32; 2]) -> MicroBuffer {
        let n64 = normal.map(|c| c as f64);
        let len = (n64[0] * n64[0] + n64[1] * n64[1] + n64[2] * n64[2]).sqrt();
        let n64 = n64.map(|c| c / len);
        let (t, b) = frame(n64);
        let mut buf = MicroBuffer {
            dir: [[[0.0; LANES]; 3]; CHUNKS],
            cap: [[0.0; LANES]; 3],
            cap_cos: [0.0; LANES],
            cap_sin: [0.0; LANES],
            covered: [0; CHUNKS],
            partial: [[0.0; LANES]; CHUNKS],
            frame: [
                t.map(|c| c as f32),
                b.map(|c| c as f32),
                n64.map(|c| c as f32),
            ],
            pixel: [0; SAMPLES],
        };
        let mut fill = [0usize; CHUNKS];
        const SCALE: f64 = 1.0 / 4_294_967_296.0;
        // The low 24 bits of both shifted coordinates are the shift's (a point of the 256-set
        // has only 8 significant bits), so the angle 2π·u₁ is a table entry turned by one
        // rotation, and only the two square roots of Malley's map remain per point.
        let (rs, rc) = (std::f64::consts::TAU * (shift[1] & 0xff_ffff) as f64 * SCALE).sin_cos();
        for p in &pattern.points {
            let u = [p[0] ^ shift[0], p[1] ^ shift[1]];
            let k = ((u[0] >> 30) * 4 + (u[1] >> 30)) as usize;
            let j = fill[k] & (LANES - 1);
            fill[k] += 1;
            debug_assert!(
                fill[k] <= LANES,
                "the net property puts 16 points in each chunk"
            );
            buf.pixel[((u[0] >> 28) * 16 + (u[1] >> 28)) as usize] = (16 * k + j) as u8;
            let u0 = u[0] as f64 * SCALE;
            let [tc, ts] = pattern.turns[(u[1] >> 24) as usize];
            let (cos, sin) = (tc * rc - ts * rs, ts * rc + tc * rs);
            let r = u0.sqrt();
            let (x, y, z) = (r * cos, r * sin, (1.0 - u0).max(0.0).sqrt());
            for a in 0..3 {
                buf.dir[k][a][j] = (x * t[a] + y * b[a] + z * n64[a]) as f32;
            }
        }
        for k in 0..CHUNKS {
            let d = &buf.dir[k];
            let c: [f64; 3] = std::array::from_fn(|a| d[a].iter().map(|&x| x as f64).sum());
            let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            let c = c.map(|v| (v / l) as f32);
            let cos = (0..LANES)
                .map(|j| dot(c, [d[0][j], d[1][j], d[2][j]]))
                .fold(1.0f32, f32::min)
                - CAP_SLACK;
            let cos = cos.max(-1.0);
            for (cap, &ca) in buf.cap.iter_mut().zip(&c) {
                cap[k] = ca;
            }
            buf.cap_cos[k] = cos;
            buf.cap_sin[k] = (1.0 - cos * cos).max(0.0).sqrt();
        }
        buf
    }

    #[cfg(test)]
    /// Direction `j` of chunk `k`.
    pub fn direction(&self, k: usize, j: usize) -> [f32; 3] {
        [self.dir[k][0][j], self.dir[k][1][j], self.dir[k][2][j]]
    }

    #[cfg(test)]
    /// Number of covered directions.
    pub fn covered_count(&self) -> u32 {
        self.covered.iter().map(|m| m.count_ones()).sum()
    }

    /// Direction `j` of chunk `k`'s coverage: 1 if covered, else its partial coverage up to 1.
    #[inline(always)]
    fn coverage(&self, k: usize, j: usize) -> f32 {
        if self.covered[k] >> j & 1 == 1 {
            1.0
        } else {
            self.partial[k][j].min(1.0)
        }
    }

    /// Occlusion in pixels: covered directions count 1, the others their partial coverage up
    /// to 1. Summed in a fixed order.
    pub fn occlusion(&self) -> f32 {
        let mut total = 0.0f32;
        for k in 0..CHUNKS {
            for j in 0..LANES {
                total += self.coverage(k, j);
            }
        }
        total
    }

    /// `Σ (1 − c)·d` over the directions `d` of the buffer, `c` each one's coverage as
    /// [`MicroBuffer::occlusion`] counts it (1 if covered, else its partial coverage up to 1):
    /// the unnormalized cosine-weighted mean of the unoccluded directions (the directions are
    /// cosine-distributed with equal weights), in f64, summed in a fixed order.
    pub fn open_direction_sum(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for k in 0..CHUNKS {
            for j in 0..LANES {
                let c = self.coverage(k, j);
                let open = (1.0 - c).max(0.0) as f64;
                for (a, s) in s.iter_mut().enumerate() {
                    *s += open * self.dir[k][a][j] as f64;
                }
            }
        }
        s
    }

    /// Adds `amount` pixels of partial coverage to the pixel that holds the unit direction
    /// `w` (nothing when `w` is below the horizon): a disk smaller than a pixel, whose share
    /// of the pixel's cosine-weighted solid angle this is (Christensen's micro-buffer keeps
    /// such partial coverage per pixel too).
    #[inline(always)]
    pub fn add_partial(&mut self, w: [f32; 3], amount: f32) {
        let [t, b, n] = self.frame;
        let z = dot(n, w);
        if !(z > 0.0) {
            return;
        }
        // The inverse of Malley's polar map: u₀ = sin²θ, u₁ = φ / 2π.
        let u0 = (1.0 - z * z).clamp(0.0, 1.0);
        let u1 = atan2_turns(dot(b, w), dot(t, w));
        let a = ((u0 * 16.0) as usize).min(15);
        let c = ((u1 * 16.0) as usize).min(15);
        let p = self.pixel[16 * a + c] as usize;
        self.partial[p >> 4][p & 15] += amount;
    }

    /// Whether every direction is covered.
    #[inline(always)]
    pub fn full(&self) -> bool {
        self.covered.iter().all(|&m| m == u16::MAX)
    }

    /// The chunks whose cap may meet `cap` (conservative).
    #[inline(always)]
    pub fn chunks_meeting<I: Lanes>(&self, lanes: I, cap: &Cap) -> u16 {
        // The test below needs both half-angles below π/2 (chunks are, see the tests).
        if cap.cos <= 0.0 {
            return u16::MAX;
        }
        // cos(ρ + ρₖ), both half-angles below π/2.
        lanes.meets(
            &self.cap,
            cap.centre,
            cap.cos,
            cap.sin,
            &self.cap_cos,
            &self.cap_sin,
        )
    }

    /// Whether some direction inside `cap` is not covered yet (conservative: true when in
    /// doubt).
    #[inline(always)]
    pub fn uncovered_in<I: Lanes>(&self, lanes: I, cap: &Cap) -> bool {
        let mut chunks = self.chunks_meeting(lanes, cap);
        let c = cap.centre;
        let thr = cap.cos - CAP_SLACK;
        while chunks != 0 {
            let k = chunks.trailing_zeros() as usize;
            chunks &= chunks - 1;
            let open = !self.covered[k];
            if open == 0 {
                continue;
            }
            if lanes.dot_ge(&self.dir[k], c, thr) & open != 0 {
                return true;
            }
        }
        false
    }

    /// Covers the directions within `cap` (a splat: a disk seen from the receiver).
    #[inline(always)]
    pub fn cover_cap<I: Lanes>(&mut self, lanes: I, cap: &Cap) {
        let mut chunks = self.chunks_meeting(lanes, cap);
        while chunks != 0 {
            let k = chunks.trailing_zeros() as usize;
            chunks &= chunks - 1;
            self.covered[k] |= lanes.dot_ge(&self.dir[k], cap.centre, cap.cos);
        }
    }

    /// Covers the directions whose ray from the origin hits the triangle `(a, b, c)` (corners
    /// relative to the origin; either side) at a distance of at most `tmax` (`∞` for no
    /// limit); `cap` bounds the triangle's directions. Returns whether the triangle is
    /// degenerate as seen from the origin (its plane through the origin), which no ray hits.
    ///
    /// A ray `d` hits the triangle iff `d = αa + βb + γc` with α, β, γ ≥ 0, i.e. iff
    /// `d·(b×c)`, `d·(c×a)`, `d·(a×b)` all have the sign of `a·(b×c)`; its distance then is
    /// `t = (a·N)/(d·N)` with `N = (b − a)×(c − a)`. The edge planes of a shared edge are
    /// computed from the same two corners in both triangles (`b×a = −(a×b)` exactly in IEEE
    /// arithmetic), so no direction slips between two triangles of a mesh.
    #[inline(always)]
    pub fn cover_triangle<I: Lanes>(
        &mut self,
        lanes: I,
        a: [f32; 3],
        b: [f32; 3],
        c: [f32; 3],
        tmax: f32,
        cap: &Cap,
    ) {
        let (mut e0, mut e1, mut e2) = (cross(b, c), cross(c, a), cross(a, b));
        let s = dot(a, e0);
        if !(s != 0.0) {
            return;
        }
        if s < 0.0 {
            e0 = e0.map(|x| -x);
            e1 = e1.map(|x| -x);
            e2 = e2.map(|x| -x);
        }
        let limited = tmax.is_finite() && dot(a, a).max(dot(b, b)).max(dot(c, c)) > tmax * tmax;
        let nrm = cross(sub(b, a), sub(c, a));
        let an = dot(a, nrm).abs();
        let mut chunks = self.chunks_meeting(lanes, cap);
        while chunks != 0 {
            let k = chunks.trailing_zeros() as usize;
            chunks &= chunks - 1;
            let d = &self.dir[k];
            let hit =
                lanes.dot_ge(d, e0, 0.0) & lanes.dot_ge(d, e1, 0.0) & lanes.dot_ge(d, e2, 0.0);
            let hit = if limited && hit != 0 {
                hit & lanes.within(d, nrm, an, tmax)
            } else {
                hit
            };
            self.covered[k] |= hit;
        }
    }

    /// Covers every direction.
    #[cfg(test)]
    pub fn cover_all(&mut self) {
        self.covered = [u16::MAX; CHUNKS];
    }
}

/// `atan2(y, x)` in turns, in `[0, 1)`; error below 1e-5 turns (the degree-11 odd polynomial
/// for atan on [0, 1] of Abramowitz & Stegun 4.4.49's family, error ~2e-6 rad, divided by 2π).
#[inline(always)]
fn atan2_turns(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    if !(hi > 0.0) {
        return 0.0;
    }
    let r = lo / hi;
    let r2 = r * r;
    // atan(r) / 2π for r in [0, 1].
    let mut t = r
        * (0.159_151_3
            + r2 * (-0.052_938_7
                + r2 * (0.030_803_4
                    + r2 * (-0.018_530_9 + r2 * (0.008_380_1 - r2 * 0.001_865_5)))));
    if ay > ax {
        t = 0.25 - t;
    }
    if x < 0.0 {
        t = 0.5 - t;
    }
    if y < 0.0 {
        t = 1.0 - t;
    }
    if t >= 1.0 {
        0.0
    } else {
        t
    }
}

/// The cap of the triangle `(a, b, c)` (corners relative to the origin): of its bounding ball
/// about the centroid, or `None` when that ball holds the origin (every chunk may meet it).
#[inline(always)]
pub fn triangle_cap(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> Option<Cap> {
    let g: [f32; 3] = std::array::from_fn(|i| (a[i] + b[i] + c[i]) * (1.0 / 3.0));
    let d2 = |p: [f32; 3]| {
        let v = sub(p, g);
        dot(v, v)
    };
    let r = d2(a).max(d2(b)).max(d2(c)).sqrt() * (1.0 + 1e-5) + 1e-7;
    let dist = dot(g, g).sqrt();
    (dist > r).then(|| Cap::of_ball(g, dist, r))
}

/// The cap that holds every direction (for primitives around the origin).
pub const WHOLE: Cap = Cap {
    centre: [0.0, 0.0, 1.0],
    cos: -1.0,
    sin: 0.0,
};

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "x86_64")]
    use crate::cpu::{Avx2, Avx512};
    use crate::sampling::{vertex_shift, HammersleySet, VertexSampler};

    fn buffer(normal: [f32; 3], vertex: u32) -> MicroBuffer {
        MicroBuffer::new(&Pattern::new(), normal, vertex_shift(7, vertex))
    }

    #[test]
    fn directions_are_the_ray_modes_256_rays() {
        let normal = [0.3f32, -0.5, 0.81].map(|c| c / (0.09f32 + 0.25 + 0.6561).sqrt());
        let buf = buffer(normal, 42);
        let set = HammersleySet::new(256);
        let sampler = VertexSampler::new(&set, normal, vertex_shift(7, 42));
        let mut ours: Vec<[f32; 3]> = (0..CHUNKS)
            .flat_map(|k| (0..LANES).map(move |j| (k, j)))
            .map(|(k, j)| buf.direction(k, j))
            .collect();
        let mut theirs: Vec<[f32; 3]> = (0..256).map(|i| sampler.direction(i).0).collect();
        let key = |d: &[f32; 3]| d.map(|c| c.to_bits());
        ours.sort_by_key(key);
        theirs.sort_by_key(key);
        // The same directions; the angle comes from a rotated table here and from a
        // polynomial there, so the last bit may differ.
        for (a, b) in ours.iter().zip(&theirs) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 2e-7, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn chunk_caps_hold_their_directions() {
        for v in 0..20 {
            let buf = buffer([0.0, 0.6, 0.8], v);
            for k in 0..CHUNKS {
                let c = [buf.cap[0][k], buf.cap[1][k], buf.cap[2][k]];
                for j in 0..LANES {
                    assert!(dot(c, buf.direction(k, j)) >= buf.cap_cos[k]);
                }
                // Compact: no chunk spans more than a quarter turn.
                assert!(buf.cap_cos[k] > 0.0, "chunk {k}: {}", buf.cap_cos[k]);
            }
        }
    }

    /// Brute force: which directions a triangle covers, one direction at a time in f64.
    fn covered_brute(buf: &MicroBuffer, t: [[f32; 3]; 3], tmax: f64) -> Vec<bool> {
        let f = |p: [f32; 3]| p.map(|c| c as f64);
        let (a, b, c) = (f(t[0]), f(t[1]), f(t[2]));
        let mut out = Vec::new();
        for k in 0..CHUNKS {
            for j in 0..LANES {
                let d = f(buf.direction(k, j));
                // Möller–Trumbore in f64.
                let e1 = [0, 1, 2].map(|i| b[i] - a[i]);
                let e2 = [0, 1, 2].map(|i| c[i] - a[i]);
                let p = cross(d, e2);
                let det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
                let s = [0, 1, 2].map(|i| -a[i]);
                let u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) / det;
                let q = cross(s, e1);
                let v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
                let tt = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
                out.push(u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 && tt <= tmax);
            }
        }
        out
    }

    fn bits(buf: &MicroBuffer) -> Vec<bool> {
        (0..CHUNKS)
            .flat_map(|k| (0..LANES).map(move |j| buf.covered[k] >> j & 1 == 1))
            .collect()
    }

    #[test]
    fn triangles_cover_what_rays_hit() {
        let mut rng = crate::testing::Lcg(99);
        let mut rnd = || rng.next_f64() as f32 * 2.0 - 1.0;
        let mut disagree = 0;
        let mut covered = 0;
        for v in 0..300u32 {
            let normal = [0.0f32, 0.0, 1.0];
            let mut buf = buffer(normal, v);
            let t = [0, 1, 2].map(|_| [rnd(), rnd(), rnd() * 0.5 + 0.3]);
            let tmax = if v % 2 == 0 { f32::INFINITY } else { 0.9 };
            let cap = triangle_cap(t[0], t[1], t[2]).unwrap_or(WHOLE);
            buf.cover_triangle(Portable, t[0], t[1], t[2], tmax, &cap);
            let want = covered_brute(&buf, t, tmax as f64);
            let got = bits(&buf);
            covered += got.iter().filter(|&&x| x).count();
            disagree += got.iter().zip(&want).filter(|(a, b)| a != b).count();
        }
        assert!(covered > 5000, "{covered}");
        // Only directions within rounding of an edge may disagree.
        assert!(disagree <= 2, "{disagree} of {covered}");
    }

    #[test]
    fn two_triangles_of_a_quad_leave_no_gap() {
        // A quad over the receiver split along its diagonal, the diagonal right through the
        // middle of the buffer's directions: every direction towards the quad is covered.
        for v in 0..50 {
            let mut buf = buffer([0.0, 0.0, 1.0], v);
            let (p, q, r, s) = (
                [-3.0f32, -3.0, 0.2],
                [3.0, -3.0, 0.2],
                [3.0, 3.0, 0.2],
                [-3.0, 3.0, 0.2],
            );
            for t in [[p, q, r], [p, r, s]] {
                buf.cover_triangle(Portable, t[0], t[1], t[2], f32::INFINITY, &WHOLE);
            }
            // Every direction steeper than the quad's edges (cos θ > 0.2/√(0.04+18)) hits it.
            for k in 0..CHUNKS {
                for j in 0..LANES {
                    let d = buf.direction(k, j);
                    let inside = d[0].abs() * 0.2 < 3.0 * d[2] && d[1].abs() * 0.2 < 3.0 * d[2];
                    let bit = buf.covered[k] >> j & 1 == 1;
                    assert!(!inside || bit, "gap at {d:?}");
                }
            }
        }
    }

    #[test]
    fn caps_cover_their_directions_and_report_uncovered_ones() {
        let mut buf = buffer([0.0, 0.0, 1.0], 3);
        let up = Cap {
            centre: [0.0, 0.0, 1.0],
            cos: 0.5,
            sin: 0.75f32.sqrt(),
        };
        assert!(buf.uncovered_in(Portable, &up));
        buf.cover_cap(Portable, &up);
        assert!(!buf.uncovered_in(
            Portable,
            &Cap {
                cos: 0.6,
                sin: 0.8,
                ..up
            }
        ));
        // cos θ ≥ 0.5 is sin²θ ≤ 0.75: the first three bands, 3/4 of the directions.
        assert_eq!(buf.covered_count(), 192);
        assert!(buf.uncovered_in(Portable, &WHOLE));
        buf.cover_all();
        assert!(buf.full() && !buf.uncovered_in(Portable, &WHOLE));
    }

    #[test]
    fn atan2_turns_is_accurate() {
        for k in 0..3600 {
            let a = k as f64 / 3600.0 * std::f64::consts::TAU;
            let (y, x) = ((a.sin() * 0.7) as f32, (a.cos() * 0.7) as f32);
            let got = atan2_turns(y, x) as f64;
            let want = (a / std::f64::consts::TAU).rem_euclid(1.0);
            let d = (got - want).abs().min(1.0 - (got - want).abs());
            assert!(d < 1e-5, "{a}: {got} vs {want}");
        }
    }

    #[test]
    fn partial_coverage_lands_in_the_pixel_of_its_direction() {
        let mut buf = buffer([0.0, 0.6, 0.8], 5);
        for k in 0..CHUNKS {
            for j in 0..LANES {
                let mut b = buf.clone();
                b.add_partial(b.direction(k, j), 0.25);
                assert_eq!(b.partial[k][j], 0.25, "{k} {j}");
                assert_eq!(b.occlusion(), 0.25);
            }
        }
        // Partial coverage saturates at one pixel, and a covered pixel counts 1.
        let d = buf.direction(3, 4);
        for _ in 0..8 {
            buf.add_partial(d, 0.25);
        }
        assert_eq!(buf.occlusion(), 1.0);
        buf.covered[3] |= 1 << 4;
        assert_eq!(buf.occlusion(), 1.0);
        // Below the horizon: nothing.
        buf.add_partial([0.0, -0.6, -0.8], 1.0);
        assert_eq!(buf.occlusion(), 1.0);
    }

    /// Buffers drawn with `lanes` and with the portable loops: how many differ in any bit.
    fn buffers_differing_from_portable<I: Lanes>(lanes: I) -> usize {
        let mut rng = crate::testing::Lcg(7);
        let mut rnd = || rng.next_f64() as f32 * 2.0 - 1.0;
        let mut differ = 0;
        for v in 0..400u32 {
            let normal = [rnd(), rnd(), rnd() + 1.5];
            let l = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
            let base = buffer(normal.map(|c| c / l), v);
            let (mut p, mut q) = (base.clone(), base.clone());
            for _ in 0..4 {
                let t = [0, 1, 2].map(|_| [rnd(), rnd(), rnd()]);
                let tmax = if v % 2 == 0 { f32::INFINITY } else { 0.8 };
                let cap = triangle_cap(t[0], t[1], t[2]).unwrap_or(WHOLE);
                p.cover_triangle(Portable, t[0], t[1], t[2], tmax, &cap);
                q.cover_triangle(lanes, t[0], t[1], t[2], tmax, &cap);
                let w = [rnd(), rnd(), rnd() + 1.0];
                let l = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
                let cos = 0.9 + 0.1 * rnd().abs();
                let cap = Cap {
                    centre: w.map(|c| c / l),
                    cos,
                    sin: (1.0 - cos * cos).sqrt(),
                };
                p.cover_cap(Portable, &cap);
                q.cover_cap(lanes, &cap);
                if p.uncovered_in(Portable, &cap) != q.uncovered_in(lanes, &cap) {
                    differ += 1;
                }
            }
            if p.covered != q.covered {
                differ += 1;
            }
        }
        differ
    }

    /// Every SIMD form this CPU has draws exactly what the portable loops draw. On x86_64 at
    /// least the AVX2 form runs (both CPU kinds the project runs on have it); the AVX-512 form
    /// runs where the CPU has it, and the test says which ran.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn detected_lanes_equal_the_portable_ones_bit_for_bit() {
        let mut ran = Vec::new();
        if let Some(lanes) = Avx2::detect() {
            assert_eq!(buffers_differing_from_portable(lanes), 0, "AVX2");
            ran.push("avx2");
        }
        if let Some(lanes) = Avx512::detect() {
            assert_eq!(buffers_differing_from_portable(lanes), 0, "AVX-512");
            ran.push("avx512");
        }
        // The AVX-512 body over 16 emulated lanes: its lane logic, on any AVX2 CPU.
        if let Some(lanes) = crate::cpu::Emu16::detect() {
            assert_eq!(
                buffers_differing_from_portable(lanes),
                0,
                "AVX-512 body, emulated"
            );
            ran.push("avx512-emulated");
        }
        eprintln!("point-based lanes compared with the portable loops: {ran:?}");
        assert!(
            !ran.is_empty() || !crate::cpu::Level::Avx2Fma.is_available(),
            "no SIMD lanes were compared"
        );
    }
}
