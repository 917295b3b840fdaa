//! The group kernel in aarch64 NEON lanes (4), performing the scalar oracle's IEEE
//! operations in its order.
//!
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
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vdupq_n_f32(x) }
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
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vaddq_f32(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: float32x4_t, b: float32x4_t) -> float32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vsubq_f32(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: float32x4_t, b: float32x4_t) -> float32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vmulq_f32(a, b) }
    }
    #[inline(always)]
    unsafe fn mul_add(a: float32x4_t, b: float32x4_t, c: float32x4_t) -> float32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vfmaq_f32(c, a, b) }
    }
    #[inline(always)]
    unsafe fn div(a: float32x4_t, b: float32x4_t) -> float32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vdivq_f32(a, b) }
    }
    #[inline(always)]
    unsafe fn gt(a: float32x4_t, b: float32x4_t) -> uint32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vcgtq_f32(a, b) }
    }
    #[inline(always)]
    unsafe fn and_le(m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> uint32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vandq_u32(m, vcleq_f32(a, b)) }
    }
    #[inline(always)]
    unsafe fn and_not_le(m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> uint32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vandq_u32(m, vmvnq_u32(vcleq_f32(a, b))) }
    }
    #[inline(always)]
    unsafe fn and_not_ge(m: uint32x4_t, a: float32x4_t, b: float32x4_t) -> uint32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe { vandq_u32(m, vmvnq_u32(vcgeq_f32(a, b))) }
    }
    #[inline(always)]
    unsafe fn sub_where(acc: float32x4_t, m: uint32x4_t, v: float32x4_t) -> float32x4_t {
        // SAFETY: the trait's contract: the CPU has NEON.
        unsafe {
            vsubq_f32(
                acc,
                vreinterpretq_f32_u32(vandq_u32(m, vreinterpretq_u32_f32(v))),
            )
        }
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
