//! Every SIMD level against the scalar oracle, bit for bit (and the fused kernel within its bound).

use super::*;
use crate::element::Element;
use std::f32::consts::PI;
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
    kernel::accumulate_scalar::<kernel::Occlusion>(
        receiver_set,
        receivers,
        emitters,
        spans,
        range2,
        &mut out,
    );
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

#[test]
fn matches_the_oracle_on_suzanne_all_pairs() {
    let mesh = crate::testing::shared_mesh("suzanne");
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
