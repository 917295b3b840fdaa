//! The group kernel in x86 lanes: SSE2 (4), AVX2 with FMA (8) and AVX-512F (16), each
//! performing the scalar oracle's IEEE operations in its order, over the ops modules
//! [`crate::cpu::sse2`], [`crate::cpu::avx2`] and [`crate::cpu::avx512`], and each run only
//! through its token ([`crate::cpu::Sse2`], [`crate::cpu::Avx2`], [`crate::cpu::Avx512`]).
//!
//! Comparison predicates: `_OQ` (ordered, quiet) is false on
//! NaN, `_UQ` (unordered) is true on NaN: the oracle's `>` and `<=`, and `!(<=)`, `!(>=)`.

/// Receiver vectors per emitter broadcast (see the module docs for the measurements).
const SSE2_UNROLL: usize = 2;
const AVX2_UNROLL: usize = 2;
const AVX512_UNROLL: usize = 2;

kernel_lanes!(sse2, crate::cpu::Sse2, "sse2", unroll = SSE2_UNROLL, narrow = sse2);

kernel_lanes!(avx2, crate::cpu::Avx2, "avx2,fma", unroll = AVX2_UNROLL, narrow = avx2);

// Blocks of at most 8 receivers run in AVX2's vectors.
kernel_lanes!(
    avx512,
    crate::cpu::Avx512,
    "avx512f,avx2,fma",
    unroll = AVX512_UNROLL,
    narrow = avx2
);
