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
use std::f32::consts::PI;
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
    match level {
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `is_available` checked that the CPU has SSE2.
        Level::Sse2 => unsafe { x86::accumulate_sse2(r, emitters, spans, range2, out, fused) },
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `is_available` checked that the CPU has AVX2 and FMA.
        Level::Avx2Fma => unsafe { x86::accumulate_avx2(r, emitters, spans, range2, out, fused) },
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        // SAFETY: `is_available` checked that the CPU has AVX-512F, AVX2 and FMA.
        Level::Avx512 => unsafe { x86::accumulate_avx512(r, emitters, spans, range2, out, fused) },
        #[cfg(target_arch = "aarch64")]
        // SAFETY: `is_available` checked that the CPU has NEON.
        Level::Neon => unsafe { arm::accumulate_neon(r, emitters, spans, range2, out, fused) },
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

/// Vector operations of one instruction set, lane by lane, with IEEE single-precision semantics.
///
/// # Safety
/// Every method may only be called on a CPU that has the instruction set the implementation
/// uses. The methods are `#[inline(always)]` so that they compile into the
/// `#[target_feature]` function that calls them (the pattern of the `memchr` crate).
trait Lanes {
    /// Lanes per vector.
    const WIDTH: usize;
    type F: Copy;
    type M: Copy;
    unsafe fn splat(x: f32) -> Self::F;
    /// The first `WIDTH` values of `a` (panics if shorter).
    unsafe fn load(a: &[f32]) -> Self::F;
    /// Into the first `WIDTH` values of `a` (panics if shorter).
    unsafe fn store(v: Self::F, a: &mut [f32]);
    unsafe fn add(a: Self::F, b: Self::F) -> Self::F;
    unsafe fn sub(a: Self::F, b: Self::F) -> Self::F;
    unsafe fn mul(a: Self::F, b: Self::F) -> Self::F;
    /// `a·b + c`, rounded once where the instruction set has FMA (twice on SSE2).
    unsafe fn mul_add(a: Self::F, b: Self::F, c: Self::F) -> Self::F;
    unsafe fn div(a: Self::F, b: Self::F) -> Self::F;
    /// `a > b`, false if either is NaN.
    unsafe fn gt(a: Self::F, b: Self::F) -> Self::M;
    /// `m && a <= b`, false if either is NaN.
    unsafe fn and_le(m: Self::M, a: Self::F, b: Self::F) -> Self::M;
    /// `m && !(a <= b)`, true if either is NaN (and `m`).
    unsafe fn and_not_le(m: Self::M, a: Self::F, b: Self::F) -> Self::M;
    /// `m && !(a >= b)`, true if either is NaN (and `m`).
    unsafe fn and_not_ge(m: Self::M, a: Self::F, b: Self::F) -> Self::M;
    /// `acc − v` where `m` is set, `acc − (+0)` (= `acc`, bit for bit) elsewhere.
    unsafe fn sub_where(acc: Self::F, m: Self::M, v: Self::F) -> Self::F;

    /// `a·b + c`: fused when `FUSED`, else a product and a sum as in the oracle.
    #[inline(always)]
    unsafe fn mul_add_if<const FUSED: bool>(a: Self::F, b: Self::F, c: Self::F) -> Self::F {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe {
            if FUSED {
                Self::mul_add(a, b, c)
            } else {
                Self::add(Self::mul(a, b), c)
            }
        }
    }
}

/// Most receivers one block holds (2 AVX-512 vectors).
const MAX_BLOCK: usize = 32;

/// The whole call at one level: blocks of `U` (1 or 2) vectors `V` of receivers; a last block
/// that fits one `V` runs as one, and one that fits the narrower `N` runs in `N` (small octree
/// leaves: on AVX-512, 8 receivers run 1.7× faster in 256-bit vectors than in half-empty
/// 512-bit ones). Every lane computes the same bits whatever its vector width.
///
/// # Safety
/// The CPU must have `V`'s and `N`'s instruction sets.
#[inline(always)]
unsafe fn accumulate_lanes<V: Lanes, N: Lanes, const U: usize, const FUSED: bool>(
    receivers: Receivers<'_>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    // SAFETY: this function's contract: the CPU has the instruction set of its
    // lanes (checked by the dispatch that calls it).
    unsafe {
        debug_assert_eq!(receivers.len(), out.len());
        debug_assert!(V::WIDTH * U <= MAX_BLOCK && (1..=2).contains(&U));
        // `r² <= ∞` holds for every r² that passes `r² > 0`, so an infinite range needs no test.
        let ranged = range2 != f32::INFINITY;
        let step = V::WIDTH * U;
        for (b, out) in out.chunks_mut(step).enumerate() {
            let r = receivers.slice(b * step..b * step + out.len());
            let c = out.len();
            match ranged {
                true if c <= N::WIDTH => {
                    block::<N, 1, true, FUSED>(r, emitters, spans, range2, out)
                }
                false if c <= N::WIDTH => {
                    block::<N, 1, false, FUSED>(r, emitters, spans, range2, out)
                }
                true if c <= V::WIDTH => {
                    block::<V, 1, true, FUSED>(r, emitters, spans, range2, out)
                }
                false if c <= V::WIDTH => {
                    block::<V, 1, false, FUSED>(r, emitters, spans, range2, out)
                }
                true => block::<V, U, true, FUSED>(r, emitters, spans, range2, out),
                false => block::<V, U, false, FUSED>(r, emitters, spans, range2, out),
            }
        }
    }
}

/// Up to `U × V::WIDTH` receivers against every span. Lanes past the receivers compute on
/// zeros (normal 0, so every pair is rejected) and are dropped.
///
/// # Safety
/// The CPU must have `V`'s instruction set.
#[inline(always)]
unsafe fn block<V: Lanes, const U: usize, const RANGED: bool, const FUSED: bool>(
    receivers: Receivers<'_>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [f64],
) {
    // SAFETY: this function's contract: the CPU has the instruction set of its
    // lanes (checked by the dispatch that calls it).
    unsafe {
        let count = out.len();
        debug_assert!(count <= U * V::WIDTH && U * V::WIDTH <= MAX_BLOCK);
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
        let load =
            |c: usize| -> [V::F; U] { std::array::from_fn(|u| V::load(&lanes[c][u * V::WIDTH..])) };
        let (px, py, pz) = (load(0), load(1), load(2));
        let (qx, qy, qz) = (load(3), load(4), load(5));

        let zero = V::splat(0.0);
        let pi = V::splat(PI);
        let max_r2 = V::splat(range2);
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
                    let (ex, ey, ez) = (V::splat(x[k]), V::splat(y[k]), V::splat(z[k]));
                    let (fx, fy, fz) = (V::splat(nx[k]), V::splat(ny[k]), V::splat(nz[k]));
                    let (a, w) = (V::splat(area[k]), V::splat(weighted[k]));
                    for u in 0..U {
                        let dx = V::sub(ex, px[u]);
                        let dy = V::sub(ey, py[u]);
                        let dz = V::sub(ez, pz[u]);
                        // r² is never fused: the range and coincidence decisions are the oracle's.
                        let r2 = V::add(V::add(V::mul(dx, dx), V::mul(dy, dy)), V::mul(dz, dz));
                        // (a + b) + c in the oracle; c + (b + a) here, the same bits unfused
                        // (IEEE addition commutes).
                        let dot = |x: V::F, y: V::F, z: V::F| {
                            V::mul_add_if::<FUSED>(
                                z,
                                dz,
                                V::mul_add_if::<FUSED>(y, dy, V::mul(x, dx)),
                            )
                        };
                        let cos_r = dot(qx[u], qy[u], qz[u]);
                        // The oracle's cos_e is −(n_e·d); negation is exact, so keep n_e·d and
                        // fold the sign into the comparison and the final subtraction.
                        let minus_cos_e = dot(fx, fy, fz);
                        let mut keep = V::gt(r2, zero);
                        if RANGED {
                            keep = V::and_le(keep, r2, max_r2);
                        }
                        keep = V::and_not_le(keep, cos_r, zero);
                        keep = V::and_not_ge(keep, minus_cos_e, zero);
                        // wA·cos_r·cos_e / (r²(πr² + A)) = −(wA·cos_r·(n_e·d)) / (…), exactly.
                        let num = V::mul(V::mul(w, cos_r), minus_cos_e);
                        let den = V::mul(r2, V::mul_add_if::<FUSED>(pi, r2, a));
                        partial[u] = V::sub_where(partial[u], keep, V::div(num, den));
                    }
                }
            }
            let mut sums = [0.0f32; MAX_BLOCK];
            for (u, &p) in partial.iter().enumerate() {
                V::store(p, &mut sums[u * V::WIDTH..]);
            }
            for (t, &s) in total.iter_mut().zip(&sums).take(U * V::WIDTH) {
                *t += s as f64;
            }
        }
        out.copy_from_slice(&total[..count]);
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod x86;

#[cfg(target_arch = "aarch64")]
mod arm;

#[cfg(test)]
mod tests;
