//! The group kernel: occlusion of a block of receivers from spans of emitters.
//!
//! This is the hot loop of every disk-sum method. [`accumulate_scalar`] of [`Occlusion`] is the reference: it
//! evaluates [`form_factor_weighted`](super::form_factor::form_factor_weighted) pair by pair.
//! Faster kernels take the same arguments and must agree with it (tests compare them).
//!
//! Summation order is fixed: for each receiver, spans in the given order, emitters in index
//! order within a span; each span's partial sum is accumulated in f32 and added to an f64 total.
//! The result therefore depends only on the inputs, never on threads or scheduling.

use crate::element::{Element, Elements};

/// Emitter data the kernel reads: the elements and each emitter's weighted area (area × weight;
/// equal to the area in a single pass).
#[derive(Clone, Copy)]
pub struct Emitters<'a> {
    pub elements: &'a Elements,
    pub weighted_area: &'a [f32],
}

/// What the scalar kernel adds up over a span of emitters: [`Occlusion`] (the AO, the oracle
/// of the SIMD kernels) or [`BentSum`].
pub trait SpanSum {
    /// One receiver's total.
    type Slot;
    /// Adds the span's emitters, in index order with their weighted form factors on
    /// `receiver`, to the receiver's `slot`.
    fn add(
        slot: &mut Self::Slot,
        receiver: &Element,
        factors: impl Iterator<Item = (Element, f32)>,
    );
}

/// The occlusion: each span's form factors summed in f32, the partial sum added in f64.
pub struct Occlusion;

impl SpanSum for Occlusion {
    type Slot = f64;
    #[inline(always)]
    fn add(slot: &mut f64, _: &Element, factors: impl Iterator<Item = (Element, f32)>) {
        let mut partial = 0.0f32;
        for (_, f) in factors {
            partial += f;
        }
        *slot += partial as f64;
    }
}

/// The form-factor-weighted unit directions `Σ F(i, j)·d̂ᵢⱼ` from a receiver to its emitters
/// (Bunnell's bent-normal sum, GPU Gems 2 ch. 14: the bent normal is `n − Σ F·d̂`,
/// normalized), in f64. Scalar only: it runs beside the AO kernel, only when bent normals are
/// asked for, and never changes the AO.
pub struct BentSum;

impl SpanSum for BentSum {
    type Slot = [f64; 3];
    #[inline(always)]
    fn add(slot: &mut [f64; 3], receiver: &Element, factors: impl Iterator<Item = (Element, f32)>) {
        for (emitter, f) in factors {
            if f > 0.0 {
                let d: [f64; 3] =
                    std::array::from_fn(|a| (emitter.position[a] - receiver.position[a]) as f64);
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                for a in 0..3 {
                    slot[a] += f as f64 * d[a] / len;
                }
            }
        }
    }
}

/// Adds to `out[i]` the sum `S` ([`Occlusion`] or [`BentSum`]) of receiver
/// `receivers.start + i` (an index into `receiver_set`) over every emitter of `spans`, with
/// squared cutoff `range2`: [`SpanSum::add`] for each span in order.
#[inline(always)]
pub fn accumulate_scalar<S: SpanSum>(
    receiver_set: &Elements,
    receivers: std::ops::Range<usize>,
    emitters: Emitters<'_>,
    spans: &[(u32, u32)],
    range2: f32,
    out: &mut [S::Slot],
) {
    debug_assert_eq!(out.len(), receivers.len());
    for (slot, r) in out.iter_mut().zip(receivers) {
        let receiver = receiver_set.get(r);
        for &span in spans {
            S::add(
                slot,
                &receiver,
                span_factors(&receiver, emitters, span, range2),
            );
        }
    }
}

/// The emitters of `span` in index order, each with its weighted form factor on `receiver`.
#[inline(always)]
fn span_factors<'a>(
    receiver: &'a Element,
    emitters: Emitters<'a>,
    (first, end): (u32, u32),
    range2: f32,
) -> impl Iterator<Item = (Element, f32)> + 'a {
    let e = emitters.elements;
    (first as usize..end as usize).map(move |k| {
        let emitter = Element {
            position: [e.x[k], e.y[k], e.z[k]],
            normal: [e.nx[k], e.ny[k], e.nz[k]],
            area: e.area[k],
        };
        let f = super::form_factor::form_factor_weighted(
            receiver,
            &emitter,
            emitters.weighted_area[k],
            range2,
        );
        (emitter, f)
    })
}
