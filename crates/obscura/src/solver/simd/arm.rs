//! The group kernel in aarch64 NEON lanes (4), performing the scalar oracle's IEEE
//! operations in its order, over the ops module [`crate::cpu::neon`], run only through its
//! token [`crate::cpu::Neon`].
//!
//! NEON lanes. `vcgtq`/`vcleq`/`vcgeq` are false on NaN; `!(a <= b)` is their complement.

/// Receiver vectors per emitter broadcast (untuned: no aarch64 machine was at hand).
const NEON_UNROLL: usize = 2;

kernel_lanes!(neon, crate::cpu::Neon, "neon", unroll = NEON_UNROLL, narrow = neon);
