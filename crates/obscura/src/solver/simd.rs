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
//! Measured 2025-12-12 with `cargo bench -p obscura --bench kernel` on the 2-core AVX-512 Xeon
//! dev machine, shared with other jobs (load ≈ 4), so in G pairs per CPU-second of the bench's
//! threads: nefertiti, 4096 receivers × 49,971 emitters in spans of 256, no range, one thread:
//! scalar 0.39, SSE2 1.27, AVX2 2.60 (exact) / 3.08 (fused), AVX-512 3.45 / 4.15. All 49,971²
//! pairs on 2 threads: 3.56 / 4.16 per CPU-second (2.42 / 2.94 G pairs/s of wall time, the
//! other jobs taking the rest). Tried and kept: two AVX-512 vectors (32 receivers) per emitter
//! broadcast, 3–5% faster than one; masked compares chained into one mask (`vcmpps k{k}`), ~7%
//! faster than separate masks and `kand`; blocks of ≤ 8 receivers in 256-bit vectors (8 per
//! call: 2.4 instead of 1.7). Tried and rejected: a reciprocal estimate and one Newton step
//! instead of the division, ~5% faster fused, not worth its different zero and subnormal
//! behaviour; fusing r² too, ~5% faster, but it moves pairs across the range boundary;
//! flush-to-zero/denormals-are-zero: no measurable change on nefertiti (subnormals are rare),
//! so the floating-point environment is left alone.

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
        return kernel::accumulate_scalar(receiver_set, receivers, emitters, spans, range2, out);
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
        if FUSED {
            Self::mul_add(a, b, c)
        } else {
            Self::add(Self::mul(a, b), c)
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
    debug_assert_eq!(receivers.len(), out.len());
    debug_assert!(V::WIDTH * U <= MAX_BLOCK && (1..=2).contains(&U));
    // `r² <= ∞` holds for every r² that passes `r² > 0`, so an infinite range needs no test.
    let ranged = range2 != f32::INFINITY;
    let step = V::WIDTH * U;
    for (b, out) in out.chunks_mut(step).enumerate() {
        let r = receivers.slice(b * step..b * step + out.len());
        let c = out.len();
        match ranged {
            true if c <= N::WIDTH => block::<N, 1, true, FUSED>(r, emitters, spans, range2, out),
            false if c <= N::WIDTH => block::<N, 1, false, FUSED>(r, emitters, spans, range2, out),
            true if c <= V::WIDTH => block::<V, 1, true, FUSED>(r, emitters, spans, range2, out),
            false if c <= V::WIDTH => block::<V, 1, false, FUSED>(r, emitters, spans, range2, out),
            true => block::<V, U, true, FUSED>(r, emitters, spans, range2, out),
            false => block::<V, U, false, FUSED>(r, emitters, spans, range2, out),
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
                        V::mul_add_if::<FUSED>(z, dz, V::mul_add_if::<FUSED>(y, dy, V::mul(x, dx)))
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

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
mod x86 {
    //! SSE2, AVX2 and AVX-512 lanes. Comparison predicates: `_OQ` (ordered, quiet) is false on
    //! NaN, `_UQ` (unordered) is true on NaN: the oracle's `>` and `<=`, and `!(<=)`, `!(>=)`.
    use super::{accumulate_lanes, Emitters, Lanes, Receivers};
    #[cfg(target_arch = "x86")]
    use std::arch::x86::*;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    pub(super) struct Sse2;
    pub(super) struct Avx2;
    pub(super) struct Avx512;

    /// Receiver vectors per emitter broadcast (see the module docs for the measurements).
    const SSE2_UNROLL: usize = 2;
    const AVX2_UNROLL: usize = 2;
    const AVX512_UNROLL: usize = 2;

    impl Lanes for Sse2 {
        const WIDTH: usize = 4;
        type F = __m128;
        type M = __m128;
        #[inline(always)]
        unsafe fn splat(x: f32) -> __m128 {
            _mm_set1_ps(x)
        }
        #[inline(always)]
        unsafe fn load(a: &[f32]) -> __m128 {
            let a = &a[..4];
            // SAFETY: `a` has 4 readable f32s; the load is unaligned.
            unsafe { _mm_loadu_ps(a.as_ptr()) }
        }
        #[inline(always)]
        unsafe fn store(v: __m128, a: &mut [f32]) {
            let a = &mut a[..4];
            // SAFETY: `a` has 4 writable f32s; the store is unaligned.
            unsafe { _mm_storeu_ps(a.as_mut_ptr(), v) }
        }
        #[inline(always)]
        unsafe fn add(a: __m128, b: __m128) -> __m128 {
            _mm_add_ps(a, b)
        }
        #[inline(always)]
        unsafe fn sub(a: __m128, b: __m128) -> __m128 {
            _mm_sub_ps(a, b)
        }
        #[inline(always)]
        unsafe fn mul(a: __m128, b: __m128) -> __m128 {
            _mm_mul_ps(a, b)
        }
        #[inline(always)]
        unsafe fn mul_add(a: __m128, b: __m128, c: __m128) -> __m128 {
            _mm_add_ps(_mm_mul_ps(a, b), c)
        }
        #[inline(always)]
        unsafe fn div(a: __m128, b: __m128) -> __m128 {
            _mm_div_ps(a, b)
        }
        #[inline(always)]
        unsafe fn gt(a: __m128, b: __m128) -> __m128 {
            _mm_cmpgt_ps(a, b)
        }
        #[inline(always)]
        unsafe fn and_le(m: __m128, a: __m128, b: __m128) -> __m128 {
            _mm_and_ps(m, _mm_cmple_ps(a, b))
        }
        #[inline(always)]
        unsafe fn and_not_le(m: __m128, a: __m128, b: __m128) -> __m128 {
            _mm_and_ps(m, _mm_cmpnle_ps(a, b))
        }
        #[inline(always)]
        unsafe fn and_not_ge(m: __m128, a: __m128, b: __m128) -> __m128 {
            _mm_and_ps(m, _mm_cmpnge_ps(a, b))
        }
        #[inline(always)]
        unsafe fn sub_where(acc: __m128, m: __m128, v: __m128) -> __m128 {
            _mm_sub_ps(acc, _mm_and_ps(m, v))
        }
    }

    impl Lanes for Avx2 {
        const WIDTH: usize = 8;
        type F = __m256;
        type M = __m256;
        #[inline(always)]
        unsafe fn splat(x: f32) -> __m256 {
            _mm256_set1_ps(x)
        }
        #[inline(always)]
        unsafe fn load(a: &[f32]) -> __m256 {
            let a = &a[..8];
            // SAFETY: `a` has 8 readable f32s; the load is unaligned.
            unsafe { _mm256_loadu_ps(a.as_ptr()) }
        }
        #[inline(always)]
        unsafe fn store(v: __m256, a: &mut [f32]) {
            let a = &mut a[..8];
            // SAFETY: `a` has 8 writable f32s; the store is unaligned.
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) }
        }
        #[inline(always)]
        unsafe fn add(a: __m256, b: __m256) -> __m256 {
            _mm256_add_ps(a, b)
        }
        #[inline(always)]
        unsafe fn sub(a: __m256, b: __m256) -> __m256 {
            _mm256_sub_ps(a, b)
        }
        #[inline(always)]
        unsafe fn mul(a: __m256, b: __m256) -> __m256 {
            _mm256_mul_ps(a, b)
        }
        #[inline(always)]
        unsafe fn mul_add(a: __m256, b: __m256, c: __m256) -> __m256 {
            _mm256_fmadd_ps(a, b, c)
        }
        #[inline(always)]
        unsafe fn div(a: __m256, b: __m256) -> __m256 {
            _mm256_div_ps(a, b)
        }
        #[inline(always)]
        unsafe fn gt(a: __m256, b: __m256) -> __m256 {
            _mm256_cmp_ps::<_CMP_GT_OQ>(a, b)
        }
        #[inline(always)]
        unsafe fn and_le(m: __m256, a: __m256, b: __m256) -> __m256 {
            _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_LE_OQ>(a, b))
        }
        #[inline(always)]
        unsafe fn and_not_le(m: __m256, a: __m256, b: __m256) -> __m256 {
            _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_NLE_UQ>(a, b))
        }
        #[inline(always)]
        unsafe fn and_not_ge(m: __m256, a: __m256, b: __m256) -> __m256 {
            _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_NGE_UQ>(a, b))
        }
        #[inline(always)]
        unsafe fn sub_where(acc: __m256, m: __m256, v: __m256) -> __m256 {
            _mm256_sub_ps(acc, _mm256_and_ps(m, v))
        }
    }

    impl Lanes for Avx512 {
        const WIDTH: usize = 16;
        type F = __m512;
        type M = __mmask16;
        #[inline(always)]
        unsafe fn splat(x: f32) -> __m512 {
            _mm512_set1_ps(x)
        }
        #[inline(always)]
        unsafe fn load(a: &[f32]) -> __m512 {
            let a = &a[..16];
            // SAFETY: `a` has 16 readable f32s; the load is unaligned.
            unsafe { _mm512_loadu_ps(a.as_ptr()) }
        }
        #[inline(always)]
        unsafe fn store(v: __m512, a: &mut [f32]) {
            let a = &mut a[..16];
            // SAFETY: `a` has 16 writable f32s; the store is unaligned.
            unsafe { _mm512_storeu_ps(a.as_mut_ptr(), v) }
        }
        #[inline(always)]
        unsafe fn add(a: __m512, b: __m512) -> __m512 {
            _mm512_add_ps(a, b)
        }
        #[inline(always)]
        unsafe fn sub(a: __m512, b: __m512) -> __m512 {
            _mm512_sub_ps(a, b)
        }
        #[inline(always)]
        unsafe fn mul(a: __m512, b: __m512) -> __m512 {
            _mm512_mul_ps(a, b)
        }
        #[inline(always)]
        unsafe fn mul_add(a: __m512, b: __m512, c: __m512) -> __m512 {
            _mm512_fmadd_ps(a, b, c)
        }
        #[inline(always)]
        unsafe fn div(a: __m512, b: __m512) -> __m512 {
            _mm512_div_ps(a, b)
        }
        #[inline(always)]
        unsafe fn gt(a: __m512, b: __m512) -> __mmask16 {
            _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, b)
        }
        #[inline(always)]
        unsafe fn and_le(m: __mmask16, a: __m512, b: __m512) -> __mmask16 {
            _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(m, a, b)
        }
        #[inline(always)]
        unsafe fn and_not_le(m: __mmask16, a: __m512, b: __m512) -> __mmask16 {
            _mm512_mask_cmp_ps_mask::<_CMP_NLE_UQ>(m, a, b)
        }
        #[inline(always)]
        unsafe fn and_not_ge(m: __mmask16, a: __m512, b: __m512) -> __mmask16 {
            _mm512_mask_cmp_ps_mask::<_CMP_NGE_UQ>(m, a, b)
        }
        #[inline(always)]
        unsafe fn sub_where(acc: __m512, m: __mmask16, v: __m512) -> __m512 {
            _mm512_mask_sub_ps(acc, m, acc, v)
        }
    }

    /// # Safety
    /// The CPU must have SSE2.
    #[target_feature(enable = "sse2")]
    pub(super) unsafe fn accumulate_sse2(
        receivers: Receivers<'_>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        out: &mut [f64],
        fused: bool,
    ) {
        // SAFETY: the caller guarantees SSE2.
        unsafe {
            if fused {
                accumulate_lanes::<Sse2, Sse2, SSE2_UNROLL, true>(
                    receivers, emitters, spans, range2, out,
                )
            } else {
                accumulate_lanes::<Sse2, Sse2, SSE2_UNROLL, false>(
                    receivers, emitters, spans, range2, out,
                )
            }
        }
    }

    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn accumulate_avx2(
        receivers: Receivers<'_>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        out: &mut [f64],
        fused: bool,
    ) {
        // SAFETY: the caller guarantees AVX2.
        unsafe {
            if fused {
                accumulate_lanes::<Avx2, Avx2, AVX2_UNROLL, true>(
                    receivers, emitters, spans, range2, out,
                )
            } else {
                accumulate_lanes::<Avx2, Avx2, AVX2_UNROLL, false>(
                    receivers, emitters, spans, range2, out,
                )
            }
        }
    }

    /// # Safety
    /// The CPU must have AVX-512F, AVX2 and FMA.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn accumulate_avx512(
        receivers: Receivers<'_>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        out: &mut [f64],
        fused: bool,
    ) {
        // SAFETY: the caller guarantees AVX-512F, AVX2 and FMA.
        unsafe {
            if fused {
                accumulate_lanes::<Avx512, Avx2, AVX512_UNROLL, true>(
                    receivers, emitters, spans, range2, out,
                )
            } else {
                accumulate_lanes::<Avx512, Avx2, AVX512_UNROLL, false>(
                    receivers, emitters, spans, range2, out,
                )
            }
        }
    }
}

#[cfg(target_arch = "aarch64")]
mod arm {
    //! NEON lanes. `vcgtq`/`vcleq`/`vcgeq` are false on NaN; `!(a <= b)` is their complement.
    use super::{accumulate_lanes, Emitters, Lanes, Receivers};
    use std::arch::aarch64::*;

    pub(super) struct Neon;

    /// Receiver vectors per emitter broadcast (untuned: no aarch64 machine was at hand).
    const NEON_UNROLL: usize = 2;

    impl Lanes for Neon {
        const WIDTH: usize = 4;
        type F = float32x4_t;
        type M = uint32x4_t;
        #[inline(always)]
        unsafe fn splat(x: f32) -> float32x4_t {
            vdupq_n_f32(x)
        }
        #[inline(always)]
        unsafe fn load(a: &[f32]) -> float32x4_t {
            let a = &a[..4];
            // SAFETY: `a` has 4 readable f32s.
            unsafe { vld1q_f32(a.as_ptr()) }
        }
        #[inline(always)]
        unsafe fn store(v: float32x4_t, a: &mut [f32]) {
            let a = &mut a[..4];
            // SAFETY: `a` has 4 writable f32s.
            unsafe { vst1q_f32(a.as_mut_ptr(), v) }
        }
        #[inline(always)]
        unsafe fn add(a: float32x4_t, b: float32x4_t) -> float32x4_t {
            vaddq_f32(a, b)
        }
        #[inline(always)]
        unsafe fn sub(a: float32x4_t, b: float32x4_t) -> float32x4_t {
            vsubq_f32(a, b)
        }
        #[inline(always)]
        unsafe fn mul(a: float32x4_t, b: float32x4_t) -> float32x4_t {
            vmulq_f32(a, b)
        }
        #[inline(always)]
        unsafe fn mul_add(a: float32x4_t, b: float32x4_t, c: float32x4_t) -> float32x4_t {
            vfmaq_f32(c, a, b)
        }
        #[inline(always)]
        unsafe fn div(a: float32x4_t, b: float32x4_t) -> float32x4_t {
            vdivq_f32(a, b)
        }
        #[inline(always)]
        unsafe fn gt(a: float32x4_t, b: float32x4_t) -> uint32x4_t {
            vcgtq_f32(a, b)
        }
        #[inline(always)]
        unsafe fn and_le(m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> uint32x4_t {
            vandq_u32(m, vcleq_f32(a, b))
        }
        #[inline(always)]
        unsafe fn and_not_le(m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> uint32x4_t {
            vandq_u32(m, vmvnq_u32(vcleq_f32(a, b)))
        }
        #[inline(always)]
        unsafe fn and_not_ge(m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> uint32x4_t {
            vandq_u32(m, vmvnq_u32(vcgeq_f32(a, b)))
        }
        #[inline(always)]
        unsafe fn sub_where(acc: float32x4_t, m: uint32x4_t, v: float32x4_t) -> float32x4_t {
            vsubq_f32(
                acc,
                vreinterpretq_f32_u32(vandq_u32(m, vreinterpretq_u32_f32(v))),
            )
        }
    }

    /// # Safety
    /// The CPU must have NEON.
    #[target_feature(enable = "neon")]
    pub(super) unsafe fn accumulate_neon(
        receivers: Receivers<'_>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        out: &mut [f64],
        fused: bool,
    ) {
        // SAFETY: the caller guarantees NEON.
        unsafe {
            if fused {
                accumulate_lanes::<Neon, Neon, NEON_UNROLL, true>(
                    receivers, emitters, spans, range2, out,
                )
            } else {
                accumulate_lanes::<Neon, Neon, NEON_UNROLL, false>(
                    receivers, emitters, spans, range2, out,
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::Element;
    use proptest::prelude::*;

    /// Equal bits, or both NaN (a NaN's sign and payload are not part of the contract).
    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// One call of the kernel at `level`, exact or fused.
    #[allow(clippy::too_many_arguments)]
    fn call(
        level: Level,
        fused: bool,
        receiver_set: &Elements,
        receivers: Range<usize>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        out: &mut [f64],
    ) {
        let f = if fused {
            accumulate_fused_with
        } else {
            accumulate_with
        };
        f(level, receiver_set, receivers, emitters, spans, range2, out);
    }

    fn oracle(
        receiver_set: &Elements,
        receivers: Range<usize>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        init: &[f64],
    ) -> Vec<f64> {
        let mut out = init.to_vec();
        kernel::accumulate_scalar(receiver_set, receivers, emitters, spans, range2, &mut out);
        out
    }

    /// Every available level, exact: the oracle's bits.
    fn check_exact(
        receiver_set: &Elements,
        receivers: Range<usize>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        init: &[f64],
    ) -> Result<(), String> {
        let expect = oracle(
            receiver_set,
            receivers.clone(),
            emitters,
            spans,
            range2,
            init,
        );
        for level in Level::available() {
            let mut got = init.to_vec();
            let r = receivers.clone();
            call(
                level,
                false,
                receiver_set,
                r,
                emitters,
                spans,
                range2,
                &mut got,
            );
            for (i, (&g, &e)) in got.iter().zip(&expect).enumerate() {
                if !same(g, e) {
                    return Err(format!(
                        "{}: receiver {i} of {receivers:?}: {g:e} vs oracle {e:e} (range² {range2}, spans {spans:?})",
                        level.name()
                    ));
                }
            }
        }
        Ok(())
    }

    /// The fused bound of the module docs for receiver `r`, from first principles (ε = 2⁻²⁴,
    /// η = 2⁻¹⁵⁰ the absolute rounding error of a product in the subnormal range):
    /// - a pair's term is at most E = |w|/(πr² + A) whatever its cosines (|cos·r| ≤ |d|), and
    ///   fusing moves each cosine by at most 6ε|d| and the denominator by 3ε relative, so the
    ///   terms differ by at most 20ε·E (a cosine near 0 that flips sign: its term ≤ 6ε·E);
    /// - the two f32 partial sums of a span of m terms each err by at most (m − 1)ε·ΣE;
    /// - products that underflow add at most 64η(1 + |d|)/den per pair;
    /// - the f64 totals add one rounding of 2⁻⁵³ per span.
    ///
    /// Valid while r² is 0 or normal-sized (≥ 1e-12, so den is a normal number) and nothing
    /// overflows: the fused generator below keeps to that.
    fn fused_bound(
        receiver: Element,
        e: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        init: f64,
    ) -> f64 {
        let eps = f64::from(f32::EPSILON) / 2.0;
        let eta = 2f64.powi(-150);
        let pi = f64::from(PI);
        let (mut bound, mut size) = (0.0, init.abs());
        for &(first, end) in spans {
            let (mut sum_e, mut underflow, mut m) = (0.0, 0.0, 0usize);
            for k in first as usize..end as usize {
                let p = receiver.position;
                let d = [
                    e.elements.x[k] - p[0],
                    e.elements.y[k] - p[1],
                    e.elements.z[k] - p[2],
                ];
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if !(r2 > 0.0 && r2 <= range2) {
                    continue;
                }
                let (r2, a) = (f64::from(r2), f64::from(e.elements.area[k]));
                sum_e += f64::from(e.weighted_area[k]).abs() / (pi * r2 + a);
                underflow += 64.0 * eta * (1.0 + r2.sqrt()) / (r2 * (pi * r2 + a));
                m += 1;
            }
            bound += (2 * m + 24) as f64 * eps * sum_e + underflow;
            size += sum_e;
        }
        bound + 4.0 * spans.len() as f64 * f64::EPSILON * size
    }

    /// Every available level, fused: within [`fused_bound`] of the oracle (and SSE2, which has
    /// no FMA, exactly on it), and the same bits whether a receiver runs alone or in a block.
    fn check_fused(
        receiver_set: &Elements,
        receivers: Range<usize>,
        emitters: Emitters<'_>,
        spans: &[(u32, u32)],
        range2: f32,
        init: &[f64],
    ) -> Result<(), String> {
        let expect = oracle(
            receiver_set,
            receivers.clone(),
            emitters,
            spans,
            range2,
            init,
        );
        for level in Level::available() {
            let mut got = init.to_vec();
            let r = receivers.clone();
            call(
                level,
                true,
                receiver_set,
                r,
                emitters,
                spans,
                range2,
                &mut got,
            );
            for (i, (&g, &e)) in got.iter().zip(&expect).enumerate() {
                // A receiver's result does not depend on its neighbours in the call (nor on
                // the vector width that the block size picks).
                let mut alone = [init[i]];
                let k = receivers.start + i;
                call(
                    level,
                    true,
                    receiver_set,
                    k..k + 1,
                    emitters,
                    spans,
                    range2,
                    &mut alone,
                );
                if !same(alone[0], g) {
                    return Err(format!(
                        "{} fused: receiver {i} of {receivers:?}: {g:e} in the block, {:e} alone",
                        level.name(),
                        alone[0]
                    ));
                }
                let receiver = receiver_set.get(k);
                let bound = fused_bound(receiver, emitters, spans, range2, init[i]);
                let exact = matches!(level, Level::Scalar | Level::Sse2);
                let ok = if exact {
                    same(g, e)
                } else {
                    (g - e).abs() <= bound
                };
                if !ok {
                    return Err(format!(
                        "{} fused: receiver {i} of {receivers:?}: {g:e} vs oracle {e:e}, bound {bound:e} (range² {range2}, spans {spans:?})",
                        level.name()
                    ));
                }
            }
        }
        Ok(())
    }

    fn set(elements: &[Element]) -> Elements {
        let mut s = Elements::default();
        for (k, &e) in elements.iter().enumerate() {
            s.push(e, k as u32);
        }
        s
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    #[should_panic(expected = "not available")]
    fn forcing_a_level_of_another_architecture_panics() {
        let s = set(&[]);
        let emitters = Emitters {
            elements: &s,
            weighted_area: &[],
        };
        accumulate_with(Level::Neon, &s, 0..0, emitters, &[], 1.0, &mut []);
    }

    /// 19 receivers (a tail at every width) at the origin, 13 facing +z and 6 facing −z, and six
    /// emitters on the z axis whose form factors are exact in f32:
    /// E0 (0,0,1) facing −z, A = 1: 1/(π + 1) to the up-facing receivers, 0 to the others;
    /// E1 (0,0,2) facing −z, A = 4π: r² = 4, both cosines 2, 16π/(4·8π) = ½ exactly (up only);
    /// E2 (0,0,−1) facing +z, A = 1: 1/(π + 1) to the down-facing receivers only;
    /// E3 (0,0,1) facing +z: shows its back to everyone; E4 at the origin: coincident;
    /// E5 (0,0,4) facing −z, A = 16π: ½ exactly to the up-facing ones, when r² = 16 is in range.
    /// On the axis every product has a zero factor but one, so fusing changes nothing either.
    #[test]
    fn on_axis_disks_give_their_exact_form_factors_at_every_level() {
        let up = [0.0, 0.0, 1.0];
        let down = [0.0, 0.0, -1.0];
        let el = |z: f32, normal: [f32; 3], area: f32| Element {
            position: [0.0, 0.0, z],
            normal,
            area,
        };
        let emitter_set = set(&[
            el(1.0, down, 1.0),
            el(2.0, down, 4.0 * PI),
            el(-1.0, up, 1.0),
            el(1.0, up, 1.0),
            el(0.0, down, 1.0),
            el(4.0, down, 16.0 * PI),
        ]);
        // Three unrelated elements first, so the receivers start at an offset.
        let mut receiver_list = vec![el(9.0, up, 1.0); 3];
        receiver_list.extend((0..19).map(|i| el(0.0, if i % 3 == 2 { down } else { up }, 1.0)));
        let receiver_set = set(&receiver_list);
        let emitters = Emitters {
            elements: &emitter_set,
            weighted_area: &emitter_set.area,
        };
        // Spans include an empty one and a reversed one (both add +0).
        let spans = [(0, 1), (1, 4), (4, 6), (6, 6), (5, 3)];
        let q = f64::from(1.0f32 / (PI + 1.0));
        for (range2, far) in [(f32::INFINITY, 0.5), (16.0, 0.5), (15.9, 0.0), (4.0, 0.0)] {
            for level in Level::available() {
                for fused in [false, true] {
                    let mut out = vec![0.25f64; 19];
                    let r = 3..22;
                    call(
                        level,
                        fused,
                        &receiver_set,
                        r,
                        emitters,
                        &spans,
                        range2,
                        &mut out,
                    );
                    for (i, &o) in out.iter().enumerate() {
                        let expect = if i % 3 == 2 {
                            0.25 + q
                        } else {
                            0.25 + q + 0.5 + far
                        };
                        assert_eq!(
                            o,
                            expect,
                            "{} fused {fused} receiver {i} range² {range2}",
                            level.name()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn no_receivers_or_no_spans_leave_out_unchanged() {
        let s = set(&[Element {
            position: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            area: 1.0,
        }]);
        let emitters = Emitters {
            elements: &s,
            weighted_area: &s.area,
        };
        for level in Level::available() {
            for fused in [false, true] {
                call(level, fused, &s, 0..0, emitters, &[(0, 1)], 1.0, &mut []);
                let mut out = [-0.0f64];
                call(level, fused, &s, 0..1, emitters, &[], 1.0, &mut out);
                assert_eq!(out[0].to_bits(), (-0.0f64).to_bits(), "{}", level.name());
                // One (empty) span adds +0, which turns −0 into +0, as in the oracle.
                call(level, fused, &s, 0..1, emitters, &[(1, 1)], 1.0, &mut out);
                assert_eq!(out[0].to_bits(), 0.0f64.to_bits(), "{}", level.name());
            }
        }
    }

    /// An infinite offset makes a cosine 0·∞ = NaN. The oracle's `cos <= 0` is false for NaN,
    /// so the pair is kept and its NaN term poisons the sum; every level must agree.
    #[test]
    fn nan_cosines_are_kept_as_the_oracle_keeps_them() {
        let emitter = Element {
            position: [f32::MAX, 0.0, 0.0],
            normal: [0.0, 0.0, -1.0],
            area: 1.0,
        };
        let receiver = Element {
            position: [-f32::MAX, 0.0, 0.0],
            normal: [0.0, 0.0, 1.0],
            area: 1.0,
        };
        // Element 0 is the emitter; 1..=40 are receivers (1, 5, 12 and 40 of them reach every
        // vector width and block shape).
        let s = set(&[vec![emitter], vec![receiver; 40]].concat());
        let emitters = Emitters {
            elements: &s,
            weighted_area: &s.area,
        };
        let expect = oracle(&s, 1..2, emitters, &[(0, 1)], f32::INFINITY, &[0.0]);
        assert!(expect[0].is_nan(), "the oracle gives {}", expect[0]);
        for level in Level::available() {
            for fused in [false, true] {
                for count in [1, 5, 12, 40] {
                    let mut out = vec![0.0; count];
                    let r = 1..1 + count;
                    call(
                        level,
                        fused,
                        &s,
                        r,
                        emitters,
                        &[(0, 1)],
                        f32::INFINITY,
                        &mut out,
                    );
                    for (i, o) in out.iter().enumerate() {
                        assert!(
                            o.is_nan(),
                            "{} fused {fused} {i} of {count}: {o}",
                            level.name()
                        );
                    }
                }
            }
        }
    }

    /// The first folder `shared/data/meshes` above this crate (the repository's neighbour).
    fn shared_mesh(name: &str) -> std::path::PathBuf {
        let here = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        here.ancestors()
            .map(|a| a.join("shared/data/meshes").join(name))
            .find(|p| p.exists())
            .unwrap_or_else(|| {
                panic!(
                    "test mesh {name} not found in shared/data/meshes above {}",
                    here.display()
                )
            })
    }

    #[test]
    fn matches_the_oracle_on_suzanne_all_pairs() {
        let path = shared_mesh("suzanne.obj");
        let mesh = crate::mesh::load(&path, &Default::default())
            .unwrap_or_else(|e| panic!("loading {}: {e}", path.display()));
        let s = Elements::from_mesh(&mesh);
        let n = s.len();
        assert!(n > 400, "suzanne has {n} elements");
        // Second-pass style weights, so the weighted area differs from the area.
        let weighted: Vec<f32> = s
            .area
            .iter()
            .enumerate()
            .map(|(k, &a)| a * (k % 7) as f32 / 6.0)
            .collect();
        let spans: Vec<(u32, u32)> = (0..n)
            .step_by(64)
            .map(|f| (f as u32, (f + 64).min(n) as u32))
            .collect();
        for (weighted_area, range2) in [
            (&s.area, f32::INFINITY),
            (&weighted, (1.0f32 / 12.0).powi(2)),
        ] {
            let emitters = Emitters {
                elements: &s,
                weighted_area,
            };
            let init = vec![0.0; n];
            check_exact(&s, 0..n, emitters, &spans, range2, &init).unwrap();
            check_fused(&s, 0..n, emitters, &spans, range2, &init).unwrap();
        }
    }

    /// Coordinates with the cases that matter: coincident points (a coarse grid), r² that
    /// underflows or is subnormal, r² that overflows, and infinite offsets (NaN cosines).
    fn coordinate() -> impl Strategy<Value = f32> + Clone {
        prop_oneof![
            8 => -1.0f32..1.0,
            4 => (-4i32..=4).prop_map(|i| i as f32 * 0.25),
            1 => (-1.0f32..1.0).prop_map(|v| v * 1e-20),
            1 => Just(1e-40f32),
            1 => Just(3e19f32),
            1 => Just(f32::MAX),
            1 => Just(-f32::MAX),
        ]
    }

    /// Coordinates within the fused bound's domain: r² is 0 or not tiny, nothing overflows.
    fn tame_coordinate() -> impl Strategy<Value = f32> + Clone {
        prop_oneof![
            2 => -1.0f32..1.0,
            1 => (-4i32..=4).prop_map(|i| i as f32 * 0.25),
        ]
    }

    fn normal() -> impl Strategy<Value = [f32; 3]> {
        [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0]
            .prop_filter("nonzero", |v| v.iter().map(|c| c * c).sum::<f32>() > 1e-4)
            .prop_map(|v| {
                let l = v.iter().map(|c| c * c).sum::<f32>().sqrt();
                v.map(|c| c / l)
            })
    }

    /// Areas (with the weighted area) including 0 and subnormals.
    fn area() -> impl Strategy<Value = (f32, f32)> {
        let a = prop_oneof![
            6 => 1e-6f32..0.1,
            2 => 0.0f32..4.0,
            1 => Just(0.0f32),
            1 => Just(1e-40f32),
        ];
        let w = prop_oneof![3 => Just(1.0f32), 2 => 0.0f32..1.0, 1 => Just(0.0), 1 => Just(1e-38)];
        (a, w).prop_map(|(a, w)| (a, a * w))
    }

    /// Elements and their weighted areas.
    fn elements(
        coordinate: impl Strategy<Value = f32> + Clone,
        max: usize,
    ) -> impl Strategy<Value = (Elements, Vec<f32>)> {
        let position = [coordinate.clone(), coordinate.clone(), coordinate];
        prop::collection::vec((position, normal(), area()), 1..max).prop_map(|v| {
            let list: Vec<Element> = v
                .iter()
                .map(|&(position, normal, (area, _))| Element {
                    position,
                    normal,
                    area,
                })
                .collect();
            (set(&list), v.iter().map(|e| e.2 .1).collect())
        })
    }

    fn range2() -> impl Strategy<Value = f32> {
        prop_oneof![
            3 => Just(f32::INFINITY),
            3 => 0.0f32..4.0,
            1 => Just(0.0f32),
            1 => Just(0.0625f32),
            1 => Just(f32::MAX),
        ]
    }

    /// A case: emitters, receivers (the emitters themselves or others), 1..=40 of them from some
    /// offset, spans (possibly empty or reversed), a range and the initial totals.
    struct Case {
        emitters: (Elements, Vec<f32>),
        receivers: Option<Elements>,
        first: usize,
        count: usize,
        spans: Vec<(u32, u32)>,
        range2: f32,
        init: Vec<f64>,
    }

    fn case(coordinate: impl Strategy<Value = f32> + Clone) -> impl Strategy<Value = Case> {
        (
            elements(coordinate.clone(), 90),
            prop::option::of(elements(coordinate, 60).prop_map(|e| e.0)),
            0usize..60,
            1usize..=40,
            prop::collection::vec((0.0f64..=1.0, 0.0f64..=1.0), 0..6),
            range2(),
            prop::collection::vec(prop_oneof![Just(0.0f64), Just(-0.0), -2.0f64..2.0], 40),
        )
            .prop_map(|(emitters, receivers, first, count, ends, range2, init)| {
                let n = receivers.as_ref().unwrap_or(&emitters.0).len();
                let count = count.min(n);
                let first = first.min(n - count);
                let m = emitters.0.len() as f64;
                let spans = ends
                    .iter()
                    .map(|&(a, b)| ((a * m).round() as u32, (b * m).round() as u32))
                    .collect();
                Case {
                    emitters,
                    receivers,
                    first,
                    count,
                    spans,
                    range2,
                    init: init[..count].to_vec(),
                }
            })
    }

    impl std::fmt::Debug for Case {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(
                f,
                "{} emitters, receivers {}..{} of {}, spans {:?}, range² {}",
                self.emitters.0.len(),
                self.first,
                self.first + self.count,
                if self.receivers.is_some() {
                    "their own set"
                } else {
                    "the emitters"
                },
                self.spans,
                self.range2
            )
        }
    }

    /// [`check_exact`] or [`check_fused`].
    type Check =
        fn(&Elements, Range<usize>, Emitters<'_>, &[(u32, u32)], f32, &[f64]) -> Result<(), String>;

    impl Case {
        fn check(&self, check: Check) -> Result<(), String> {
            let (set, weighted) = &self.emitters;
            let emitters = Emitters {
                elements: set,
                weighted_area: weighted,
            };
            let receivers = self.receivers.as_ref().unwrap_or(set);
            let r = self.first..self.first + self.count;
            check(receivers, r, emitters, &self.spans, self.range2, &self.init)
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        #[test]
        fn every_level_matches_the_oracle_bit_for_bit(c in case(coordinate())) {
            let result = c.check(check_exact);
            prop_assert!(result.is_ok(), "{}", result.unwrap_err());
        }

        #[test]
        fn every_level_fused_stays_within_the_rounding_bound(c in case(tame_coordinate())) {
            let result = c.check(check_fused);
            prop_assert!(result.is_ok(), "{}", result.unwrap_err());
        }
    }
}
