//! The group kernel in SIMD: [`accumulate`] computes exactly what
//! [`kernel::accumulate_scalar`] computes (eq. 1 of Wassenius, the disk-to-point form factor of
//! Bunnell 2005, see [`form_factor`](super::form_factor)), many receivers at a time.
//!
//! Layout: receivers sit in the vector lanes (16 for AVX-512, 8 for AVX2, 4 for SSE2 and NEON),
//! two vectors of them per emitter; one emitter at a time is broadcast to every lane from the
//! structure-of-arrays emitter data. With receivers, not emitters, in the lanes each lane keeps
//! the oracle's summation order for its receiver (emitters in index order within a span, an f32
//! partial sum per span, added to an f64 total) and no horizontal reduction is needed. The
//! inner loop has no branches: the oracle's four tests become lane masks.
//!
//! Two roundings:
//! - [`accumulate`] / [`accumulate_with`] are **bit-identical to the oracle**, at every level and
//!   on every CPU: each lane performs the oracle's IEEE operations in the oracle's order (no
//!   fused multiply-add, a true division, the same comparisons, NaN included), and a rejected
//!   pair adds +0 as in the oracle.
//! - [`accumulate_fused`] / [`accumulate_fused_with`] compute the two cosines and the
//!   denominator with fused multiply-adds (AVX2, AVX-512, NEON; SSE2 has none and stays exact).
//!   r² is not fused, so every range and coincidence decision is still the oracle's; a cosine
//!   within a few rounding errors of 0 may be kept or dropped. Per pair the difference is at
//!   most ~20 ε·w/(πr² + A) (ε = 2⁻²⁴), a bound on the size of the pair's term whatever its
//!   cosines; summed per span it adds the f32 summation error. This is an absolute bound: a
//!   receiver whose whole occlusion is made of grazing pairs can differ by more than 1e-4
//!   relative (measured: 3e-4 on an occlusion of 8e-9, nefertiti with range L/12; 4e-6 at
//!   most with no range), far below an f32 accessibility's resolution near 1.
//!
//! Dispatch: the best [`Level`] is detected once at run time (`is_x86_feature_detected!`), so a
//! default release build (no `-C target-cpu`) runs the AVX-512 code on a CPU that has it.
//!
//! The levels' speeds (`cargo bench -p obscura --features bench --bench kernel`), and the
//! variants tried and kept or rejected (two vectors per emitter broadcast, chained masked
//! compares; a reciprocal estimate, fused r², flush-to-zero), are in docs/measured-choices.md.

use super::kernel::{self, Emitters};
use crate::cpu::Level;
use crate::element::Elements;
use std::ops::Range;

/// As [`kernel::accumulate_scalar`]: same arguments, same result bits, at the best level.
///
/// Adds to `out[i]` the occlusion of receiver `receivers.start + i` (an index into
/// `receiver_set`) from every emitter of `spans`, with squared cutoff `range2`. A span
/// `(first, end)` with `first >= end` is empty.
///
/// # Panics
/// As the oracle does, if a receiver or a span's emitter is out of range of its arrays.
pub fn accumulate(
    receiver_set: &Elements,
    receivers: Range<usize>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    let args = (receiver_set, receivers, emitters, spans, range2, out);
    run(Level::best(), false, args);
}

/// As [`accumulate`], at a given level.
///
/// # Panics
/// If `level` is not available (see [`Level::is_available`]); as [`accumulate`] otherwise.
#[cfg(any(test, feature = "internals"))]
pub fn accumulate_with(
    level: Level,
    receiver_set: &Elements,
    receivers: Range<usize>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    let args = (receiver_set, receivers, emitters, spans, range2, out);
    run(level, false, args);
}

/// As [`accumulate`], with fused multiply-adds in the cosines and the denominator: faster, and
/// within the bound of the module docs of the oracle instead of equal to it.
#[cfg(any(test, feature = "internals"))]
pub fn accumulate_fused(
    receiver_set: &Elements,
    receivers: Range<usize>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    let args = (receiver_set, receivers, emitters, spans, range2, out);
    run(Level::best(), true, args);
}

/// As [`accumulate_fused`], at a given level.
///
/// # Panics
/// If `level` is not available (see [`Level::is_available`]); as [`accumulate`] otherwise.
#[cfg(any(test, feature = "internals"))]
pub fn accumulate_fused_with(
    level: Level,
    receiver_set: &Elements,
    receivers: Range<usize>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    let args = (receiver_set, receivers, emitters, spans, range2, out);
    run(level, true, args);
}

/// The kernel's arguments, as the oracle takes them.
type Args<'a, 'b> = (
    &'a Elements,
    Range<usize>,
    Emitters<'a>,
    &'a [(u32, u32)],
    f32,
    &'b mut [f64],
);

fn run(level: Level, fused: bool, args: Args<'_, '_>) {
    let (receiver_set, receivers, emitters, spans, range2, out) = args;
    assert!(
        level.is_available(),
        "SIMD level {} is not available on this CPU",
        level.name()
    );
    debug_assert_eq!(out.len(), receivers.len());
    if level == Level::Scalar {
        return kernel::accumulate_scalar::<kernel::Occlusion>(
            receiver_set,
            receivers,
            emitters,
            spans,
            range2,
            out,
        );
    }
    // The oracle pairs `out` with the receivers as `zip` does: the shorter one decides.
    let n = out.len().min(receivers.len());
    let out = &mut out[..n];
    let first = receivers.start;
    let r = Receivers::new(receiver_set, first..first + n);
    // Each level runs through the token that proves this CPU has it (`is_available` checked
    // above, so `detect` gives it).
    match level {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        Level::Sse2 => {
            let lanes = proof(crate::cpu::Sse2::detect());
            x86::sse2::run(lanes, r, emitters, spans, range2, out, fused)
        }
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        Level::Avx2Fma => {
            let lanes = proof(crate::cpu::Avx2::detect());
            x86::avx2::run(lanes, r, emitters, spans, range2, out, fused)
        }
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        Level::Avx512 => {
            let lanes = proof(crate::cpu::Avx512::detect());
            x86::avx512::run(lanes, r, emitters, spans, range2, out, fused)
        }
        #[cfg(target_arch = "aarch64")]
        Level::Neon => {
            let lanes = proof(crate::cpu::Neon::detect());
            arm::neon::run(lanes, r, emitters, spans, range2, out, fused)
        }
        // Scalar returned above; the other levels are never available on this architecture.
        _ => unreachable!("level {level:?} is available on the wrong architecture"),
    }
}

/// The receivers' positions and normals, each slice of the same length.
#[derive(Clone, Copy)]
struct Receivers<'a> {
    x: &'a [f32],
    y: &'a [f32],
    z: &'a [f32],
    nx: &'a [f32],
    ny: &'a [f32],
    nz: &'a [f32],
}

impl<'a> Receivers<'a> {
    /// Panics (as the oracle's `get`) when `range` is out of bounds.
    fn new(set: &'a Elements, range: Range<usize>) -> Self {
        Receivers {
            x: &set.x[range.clone()],
            y: &set.y[range.clone()],
            z: &set.z[range.clone()],
            nx: &set.nx[range.clone()],
            ny: &set.ny[range.clone()],
            nz: &set.nz[range],
        }
    }

    fn len(&self) -> usize {
        self.x.len()
    }

    fn slice(&self, r: Range<usize>) -> Self {
        Receivers {
            x: &self.x[r.clone()],
            y: &self.y[r.clone()],
            z: &self.z[r.clone()],
            nx: &self.nx[r.clone()],
            ny: &self.ny[r.clone()],
            nz: &self.nz[r],
        }
    }
}

/// Most receivers one block holds (2 AVX-512 vectors).
const MAX_BLOCK: usize = 32;

/// The token of a level that [`run`] found available.
#[cfg(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64"))]
fn proof<T>(token: Option<T>) -> T {
    token.expect("an available level has its token")
}

/// Writes the kernel on one instruction set's lanes: a module `$mod` over the ops module
/// `crate::cpu::$mod` (its vectors `V` of `W` lanes, lane masks `M` and their operations, each
/// one instruction with IEEE single-precision semantics), compiled with `$feature`. Its `run`
/// takes the token `$token` that proves the CPU has the instruction set, and is the only way in.
///
/// Blocks hold `$unroll` (1 or 2) vectors of receivers, which share each emitter broadcast; a
/// last block that fits one vector runs as one, and one that fits the narrower vectors of
/// `$narrow` (a kernel module of the same file whose instruction set this one includes) runs in
/// those (small octree leaves: on AVX-512, 8 receivers run 1.7× faster in 256-bit vectors than
/// in half-empty 512-bit ones). Every lane computes the same bits whatever its vector width.
macro_rules! kernel_lanes {
    ($mod:ident, $token:ty, $feature:literal, unroll = $unroll:ident, narrow = $narrow:ident) => {
        pub(super) mod $mod {
            use super::$narrow as narrow;
            use crate::cpu::$mod as x;
            use crate::solver::simd::{Emitters, Receivers, MAX_BLOCK};
            use std::f32::consts::PI;

            /// Lanes per vector.
            pub(super) const W: usize = x::W;

            /// As [`kernel::accumulate_scalar`](crate::solver::kernel::accumulate_scalar) on
            /// `receivers` (as many as `out`), on these lanes, which `lanes` proves the CPU has.
            pub(in crate::solver::simd) fn run(
                lanes: $token,
                receivers: Receivers<'_>,
                emitters: Emitters<'_>,
                spans: &[(u32, u32)],
                range2: f32,
                out: &mut [f64],
                fused: bool,
            ) {
                // SAFETY: `lanes` exists only on a CPU with the instructions `$feature` enables
                // (see its `detect`).
                unsafe { entry(lanes, receivers, emitters, spans, range2, out, fused) }
            }

            #[target_feature(enable = $feature)]
            fn entry(
                _: $token,
                receivers: Receivers<'_>,
                emitters: Emitters<'_>,
                spans: &[(u32, u32)],
                range2: f32,
                out: &mut [f64],
                fused: bool,
            ) {
                if fused {
                    accumulate::<true>(receivers, emitters, spans, range2, out)
                } else {
                    accumulate::<false>(receivers, emitters, spans, range2, out)
                }
            }

            /// The whole call, in blocks (see the macro's docs).
            #[inline]
            #[target_feature(enable = $feature)]
            fn accumulate<const FUSED: bool>(
                receivers: Receivers<'_>,
                emitters: Emitters<'_>,
                spans: &[(u32, u32)],
                range2: f32,
                out: &mut [f64],
            ) {
                const U: usize = super::$unroll;
                debug_assert_eq!(receivers.len(), out.len());
                debug_assert!(W * U <= MAX_BLOCK && (1..=2).contains(&U));
                // `r² <= ∞` holds for every r² that passes `r² > 0`, so an infinite range needs
                // no test.
                let ranged = range2 != f32::INFINITY;
                let step = W * U;
                for (b, out) in out.chunks_mut(step).enumerate() {
                    let r = receivers.slice(b * step..b * step + out.len());
                    let c = out.len();
                    match ranged {
                        true if c <= narrow::W => {
                            narrow::block::<1, true, FUSED>(r, emitters, spans, range2, out)
                        }
                        false if c <= narrow::W => {
                            narrow::block::<1, false, FUSED>(r, emitters, spans, range2, out)
                        }
                        true if c <= W => block::<1, true, FUSED>(r, emitters, spans, range2, out),
                        false if c <= W => {
                            block::<1, false, FUSED>(r, emitters, spans, range2, out)
                        }
                        true => block::<U, true, FUSED>(r, emitters, spans, range2, out),
                        false => block::<U, false, FUSED>(r, emitters, spans, range2, out),
                    }
                }
            }

            /// The first `W` values of `a` (panics if shorter).
            #[inline]
            #[target_feature(enable = $feature)]
            fn load(a: &[f32]) -> x::V {
                let a = &a[..W];
                // SAFETY: `a` has `W` readable floats; the load is unaligned.
                unsafe { x::load(a.as_ptr()) }
            }

            /// `v` into the first `W` values of `a` (panics if shorter).
            #[inline]
            #[target_feature(enable = $feature)]
            fn store(v: x::V, a: &mut [f32]) {
                let a = &mut a[..W];
                // SAFETY: `a` has `W` writable floats; the store is unaligned.
                unsafe { x::store(a.as_mut_ptr(), v) }
            }

            /// `a·b + c`: fused when `FUSED`, else a product and a sum as in the oracle.
            #[inline]
            #[target_feature(enable = $feature)]
            fn mul_add_if<const FUSED: bool>(a: x::V, b: x::V, c: x::V) -> x::V {
                if FUSED {
                    x::mul_add(a, b, c)
                } else {
                    x::add(x::mul(a, b), c)
                }
            }

            /// Up to `U × W` receivers against every span. Lanes past the receivers compute on
            /// zeros (normal 0, so every pair is rejected) and are dropped.
            #[inline]
            #[target_feature(enable = $feature)]
            pub(super) fn block<const U: usize, const RANGED: bool, const FUSED: bool>(
                receivers: Receivers<'_>,
                emitters: Emitters<'_>,
                spans: &[(u32, u32)],
                range2: f32,
                out: &mut [f64],
            ) {
                let count = out.len();
                debug_assert!(count <= U * W && U * W <= MAX_BLOCK);
                let mut lanes = [[0.0f32; MAX_BLOCK]; 6];
                for (dst, src) in lanes.iter_mut().zip([
                    receivers.x,
                    receivers.y,
                    receivers.z,
                    receivers.nx,
                    receivers.ny,
                    receivers.nz,
                ]) {
                    dst[..count].copy_from_slice(src);
                }
                let row = |c: usize| -> [x::V; U] {
                    std::array::from_fn(|u| load(&lanes[c][u * W..]))
                };
                let (px, py, pz) = (row(0), row(1), row(2));
                let (qx, qy, qz) = (row(3), row(4), row(5));

                let zero = x::set1(0.0);
                let pi = x::set1(PI);
                let max_r2 = x::set1(range2);
                let mut total = [0.0f64; MAX_BLOCK];
                total[..count].copy_from_slice(out);
                let e = emitters.elements;
                for &(first, end) in spans {
                    let mut partial = [zero; U];
                    if first < end {
                        let s = first as usize..end as usize;
                        let (x, y, z) = (&e.x[s.clone()], &e.y[s.clone()], &e.z[s.clone()]);
                        let (nx, ny, nz) = (&e.nx[s.clone()], &e.ny[s.clone()], &e.nz[s.clone()]);
                        let (area, weighted) = (&e.area[s.clone()], &emitters.weighted_area[s]);
                        let m = x.len();
                        let (y, z, nx, ny, nz) = (&y[..m], &z[..m], &nx[..m], &ny[..m], &nz[..m]);
                        let (area, weighted) = (&area[..m], &weighted[..m]);
                        for k in 0..m {
                            let (ex, ey, ez) = (x::set1(x[k]), x::set1(y[k]), x::set1(z[k]));
                            let (fx, fy, fz) = (x::set1(nx[k]), x::set1(ny[k]), x::set1(nz[k]));
                            let (a, w) = (x::set1(area[k]), x::set1(weighted[k]));
                            for u in 0..U {
                                let dx = x::sub(ex, px[u]);
                                let dy = x::sub(ey, py[u]);
                                let dz = x::sub(ez, pz[u]);
                                // r² is never fused: the range and coincidence decisions are the
                                // oracle's.
                                let r2 =
                                    x::add(x::add(x::mul(dx, dx), x::mul(dy, dy)), x::mul(dz, dz));
                                // (a + b) + c in the oracle; c + (b + a) here, the same bits
                                // unfused (IEEE addition commutes).
                                let dot = |x: x::V, y: x::V, z: x::V| {
                                    mul_add_if::<FUSED>(
                                        z,
                                        dz,
                                        mul_add_if::<FUSED>(y, dy, x::mul(x, dx)),
                                    )
                                };
                                let cos_r = dot(qx[u], qy[u], qz[u]);
                                // The oracle's cos_e is −(n_e·d); negation is exact, so keep
                                // n_e·d and fold the sign into the comparison and the final
                                // subtraction.
                                let minus_cos_e = dot(fx, fy, fz);
                                let mut keep = x::gt(r2, zero);
                                if RANGED {
                                    keep = x::and_le(keep, r2, max_r2);
                                }
                                keep = x::and_not_le(keep, cos_r, zero);
                                keep = x::and_not_ge(keep, minus_cos_e, zero);
                                // wA·cos_r·cos_e / (r²(πr² + A)) = −(wA·cos_r·(n_e·d)) / (…),
                                // exactly.
                                let num = x::mul(x::mul(w, cos_r), minus_cos_e);
                                let den = x::mul(r2, mul_add_if::<FUSED>(pi, r2, a));
                                partial[u] = x::sub_where(partial[u], keep, x::div(num, den));
                            }
                        }
                    }
                    let mut sums = [0.0f32; MAX_BLOCK];
                    for (u, &p) in partial.iter().enumerate() {
                        store(p, &mut sums[u * W..]);
                    }
                    for (t, &s) in total.iter_mut().zip(&sums).take(U * W) {
                        *t += s as f64;
                    }
                }
                out.copy_from_slice(&total[..count]);
            }
        }
    };
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod x86;

#[cfg(target_arch = "aarch64")]
mod arm;

#[cfg(test)]
mod tests;
