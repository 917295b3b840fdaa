//! The group kernel in x86 lanes: SSE2 (4), AVX2 with FMA (8) and AVX-512F (16), each
//! performing the scalar oracle's IEEE operations in its order.
//!
//! Comparison predicates: `_OQ` (ordered, quiet) is false on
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
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_set1_ps(x) }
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
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul_add(a: __m128, b: __m128, c: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_add_ps(_mm_mul_ps(a, b), c) }
    }
    #[inline(always)]
    unsafe fn div(a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_div_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn gt(a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_cmpgt_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn and_le(m: __m128, a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_and_ps(m, _mm_cmple_ps(a, b)) }
    }
    #[inline(always)]
    unsafe fn and_not_le(m: __m128, a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_and_ps(m, _mm_cmpnle_ps(a, b)) }
    }
    #[inline(always)]
    unsafe fn and_not_ge(m: __m128, a: __m128, b: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_and_ps(m, _mm_cmpnge_ps(a, b)) }
    }
    #[inline(always)]
    unsafe fn sub_where(acc: __m128, m: __m128, v: __m128) -> __m128 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm_sub_ps(acc, _mm_and_ps(m, v)) }
    }
}

impl Lanes for Avx2 {
    const WIDTH: usize = 8;
    type F = __m256;
    type M = __m256;
    #[inline(always)]
    unsafe fn splat(x: f32) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_set1_ps(x) }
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
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul_add(a: __m256, b: __m256, c: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn div(a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_div_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn gt(a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_cmp_ps::<_CMP_GT_OQ>(a, b) }
    }
    #[inline(always)]
    unsafe fn and_le(m: __m256, a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_LE_OQ>(a, b)) }
    }
    #[inline(always)]
    unsafe fn and_not_le(m: __m256, a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_NLE_UQ>(a, b)) }
    }
    #[inline(always)]
    unsafe fn and_not_ge(m: __m256, a: __m256, b: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_NGE_UQ>(a, b)) }
    }
    #[inline(always)]
    unsafe fn sub_where(acc: __m256, m: __m256, v: __m256) -> __m256 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm256_sub_ps(acc, _mm256_and_ps(m, v)) }
    }
}

impl Lanes for Avx512 {
    const WIDTH: usize = 16;
    type F = __m512;
    type M = __mmask16;
    #[inline(always)]
    unsafe fn splat(x: f32) -> __m512 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_set1_ps(x) }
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
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m512, b: __m512) -> __m512 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m512, b: __m512) -> __m512 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul_add(a: __m512, b: __m512, c: __m512) -> __m512 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn div(a: __m512, b: __m512) -> __m512 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_div_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn gt(a: __m512, b: __m512) -> __mmask16 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, b) }
    }
    #[inline(always)]
    unsafe fn and_le(m: __mmask16, a: __m512, b: __m512) -> __mmask16 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(m, a, b) }
    }
    #[inline(always)]
    unsafe fn and_not_le(m: __mmask16, a: __m512, b: __m512) -> __mmask16 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_mask_cmp_ps_mask::<_CMP_NLE_UQ>(m, a, b) }
    }
    #[inline(always)]
    unsafe fn and_not_ge(m: __mmask16, a: __m512, b: __m512) -> __mmask16 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_mask_cmp_ps_mask::<_CMP_NGE_UQ>(m, a, b) }
    }
    #[inline(always)]
    unsafe fn sub_where(acc: __m512, m: __mmask16, v: __m512) -> __m512 {
        // SAFETY: this function's contract: the CPU has the instruction set of its
        // lanes (checked by the dispatch that calls it).
        unsafe { _mm512_mask_sub_ps(acc, m, acc, v) }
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
