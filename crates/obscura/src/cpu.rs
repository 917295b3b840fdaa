//! Which SIMD instruction sets this CPU has, detected once at run time.
//!
//! Every fast path of obscura (the form-factor kernel in [`crate::solver`], the octree's
//! hemisphere test, the point-based micro-buffer) picks its lanes from [`Level::best`], so a
//! default build (no `-C target-cpu`) runs AVX-512 code on a CPU that has it, AVX2 code on one
//! that has only that, and the portable code elsewhere. Each SIMD path has a scalar oracle that
//! tests compare against bit for bit.
//!
//! The SIMD code runs only through a proof token (`Sse2`, `Avx2`, `Avx512`, `Neon`): a value
//! that only its `detect` makes, and only on a CPU with the instructions, so that a safe
//! function taking it may call the `#[target_feature]` code compiled for them (one `unsafe`
//! call, justified by the token). That code is written once over the ops module of each
//! instruction set (`sse2`, `avx2`, `avx512`, `neon`: its vector type, lanes and operations,
//! safe `#[target_feature]` functions of one instruction or a few), whose only `unsafe` is in
//! the raw loads and stores.

use std::sync::OnceLock;

/// An instruction set the SIMD paths can run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Level {
    /// Portable code only (the scalar oracles).
    Scalar,
    /// x86 SSE2, 4 lanes (baseline on x86_64).
    Sse2,
    /// x86 AVX2 and FMA, 8 lanes.
    Avx2Fma,
    /// x86 AVX-512F (with AVX2 and FMA, as every AVX-512 CPU has), 16 lanes; 8 for blocks of
    /// at most 8 receivers.
    Avx512,
    /// aarch64 NEON (Advanced SIMD), 4 lanes.
    Neon,
}

impl Level {
    /// Every level, slowest first.
    pub const ALL: [Level; 5] = [
        Level::Scalar,
        Level::Sse2,
        Level::Neon,
        Level::Avx2Fma,
        Level::Avx512,
    ];

    /// The level's name: "scalar", "sse2", "avx2+fma", "avx512" or "neon".
    pub fn name(self) -> &'static str {
        match self {
            Level::Scalar => "scalar",
            Level::Sse2 => "sse2",
            Level::Avx2Fma => "avx2+fma",
            Level::Avx512 => "avx512",
            Level::Neon => "neon",
        }
    }

    /// Whether this CPU (at run time) and this build (its target architecture) can run the level.
    pub fn is_available(self) -> bool {
        match self {
            Level::Scalar => true,
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Level::Sse2 => is_x86_feature_detected!("sse2"),
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Level::Avx2Fma => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Level::Avx512 => {
                is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "aarch64")]
            Level::Neon => std::arch::is_aarch64_feature_detected!("neon"),
            #[allow(unreachable_patterns)] // no architecture has every level
            _ => false,
        }
    }

    /// The levels this CPU can run, slowest first (always starts with [`Level::Scalar`]).
    #[cfg(any(test, feature = "internals"))]
    pub fn available() -> Vec<Level> {
        Level::ALL
            .into_iter()
            .filter(|l| l.is_available())
            .collect()
    }

    /// The fastest available level, detected on first use and cached.
    pub fn best() -> Level {
        static BEST: OnceLock<Level> = OnceLock::new();
        *BEST.get_or_init(|| {
            Level::ALL
                .into_iter()
                .rev()
                .find(|l| l.is_available())
                .unwrap_or(Level::Scalar)
        })
    }
}

/// The name of the best level of this CPU (see [`Level::name`]): what the SIMD paths run.
pub fn simd_level() -> &'static str {
    Level::best().name()
}

/// Proof that this CPU has SSE2: the only way to get one is [`Sse2::detect`], so a SIMD form
/// that takes it (the form-factor kernel's 4 lanes, over the ops module `sse2`) can run its
/// `#[target_feature(enable = "sse2")]` code safely. SSE2 is x86_64's baseline; it is detected
/// all the same, as 32-bit x86 may lack it.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug)]
pub struct Sse2(());

/// Proof that this CPU has AVX2 and FMA: the only way to get one is [`Avx2::detect`], so a SIMD
/// form that takes it (the ray packets', the point-based buffer's and the form-factor kernel's
/// lanes) can run its `#[target_feature(enable = "avx2,fma")]` code safely.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug)]
pub struct Avx2(());

/// Proof that this CPU has AVX-512F (and AVX2 and FMA); see [`Avx2`].
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug)]
pub struct Avx512(());

/// Proof that this CPU has NEON (Advanced SIMD): the form-factor kernel's 4 lanes (`neon`);
/// see [`Avx2`].
#[cfg(target_arch = "aarch64")]
#[derive(Clone, Copy, Debug)]
pub struct Neon(());

/// Test proof for [`emu16`]: the x86 SIMD bodies compiled over 16 emulated lanes, so that the
/// lane-count logic of their AVX-512 form (16 lanes, 16-bit masks) is checked against the
/// portable oracle on any CPU with AVX2, including those without AVX-512. Only with AVX2, as
/// the bodies are compiled with `avx2` enabled.
#[cfg(all(test, target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug)]
pub struct Emu16(());

#[cfg(all(test, target_arch = "x86_64"))]
impl Emu16 {
    pub fn detect() -> Option<Emu16> {
        Level::Avx2Fma.is_available().then_some(Emu16(()))
    }
}

/// The ops of [`avx512`] on 16 plain `f32` lanes with the x86 instructions' semantics
/// (`min(a, b)` is `a < b ? a : b`, `max` `a > b ? a : b`, ordered compares, `abs` clears the
/// sign bit, `blend` picks by the sign bit; IEEE add, sub, mul and div as `vaddps` …): the
/// AVX-512 form's scalar twin for tests ([`Emu16`]).
#[cfg(all(test, target_arch = "x86_64"))]
pub(crate) mod emu16 {
    /// The vector.
    pub(crate) type V = [f32; 16];
    /// Lanes per vector.
    pub(crate) const W: usize = 16;

    /// # Safety
    /// `p .. p + W` must be readable.
    #[inline]
    pub(crate) unsafe fn load(p: *const f32) -> V {
        // SAFETY: the caller's contract.
        std::array::from_fn(|i| unsafe { *p.add(i) })
    }
    #[inline]
    pub(crate) fn set1(x: f32) -> V {
        [x; 16]
    }
    fn zip(a: V, b: V, f: impl Fn(f32, f32) -> f32) -> V {
        std::array::from_fn(|i| f(a[i], b[i]))
    }
    pub(crate) fn add(a: V, b: V) -> V {
        zip(a, b, |x, y| x + y)
    }
    pub(crate) fn sub(a: V, b: V) -> V {
        zip(a, b, |x, y| x - y)
    }
    pub(crate) fn mul(a: V, b: V) -> V {
        zip(a, b, |x, y| x * y)
    }
    pub(crate) fn div(a: V, b: V) -> V {
        zip(a, b, |x, y| x / y)
    }
    pub(crate) fn min(a: V, b: V) -> V {
        zip(a, b, |x, y| if x < y { x } else { y })
    }
    pub(crate) fn max(a: V, b: V) -> V {
        zip(a, b, |x, y| if x > y { x } else { y })
    }
    pub(crate) fn blend(a: V, b: V, sign: V) -> V {
        std::array::from_fn(|i| {
            if sign[i].is_sign_negative() {
                b[i]
            } else {
                a[i]
            }
        })
    }
    pub(crate) fn abs(x: V) -> V {
        x.map(|v| f32::from_bits(v.to_bits() & 0x7fff_ffff))
    }
    fn bits(a: V, b: V, f: impl Fn(f32, f32) -> bool) -> u32 {
        (0..16).fold(0, |m, i| m | (f(a[i], b[i]) as u32) << i)
    }
    pub(crate) fn ge(a: V, b: V) -> u32 {
        bits(a, b, |x, y| x >= y)
    }
    pub(crate) fn le(a: V, b: V) -> u32 {
        bits(a, b, |x, y| x <= y)
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
impl Sse2 {
    /// The token, if this CPU has SSE2.
    pub fn detect() -> Option<Sse2> {
        Level::Sse2.is_available().then_some(Sse2(()))
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
impl Avx2 {
    /// The token, if this CPU has AVX2 and FMA.
    pub fn detect() -> Option<Avx2> {
        Level::Avx2Fma.is_available().then_some(Avx2(()))
    }
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
impl Avx512 {
    /// The token, if this CPU has AVX-512F (and AVX2 and FMA).
    pub fn detect() -> Option<Avx512> {
        Level::Avx512.is_available().then_some(Avx512(()))
    }
}

#[cfg(target_arch = "aarch64")]
impl Neon {
    /// The token, if this CPU has NEON.
    pub fn detect() -> Option<Neon> {
        Level::Neon.is_available().then_some(Neon(()))
    }
}

/// Writes a method that runs one `#[inline(always)]` body on the best lanes of this CPU, and
/// the `#[target_feature]` entries that compile that body for each instruction set:
///
/// ```text
/// best_lanes! {
///     /// Docs of `name`.
///     pub fn name / name_avx512 / name_avx2 (&self, a: A, b: B) -> R
///         = |lanes| self.body(lanes, a, b);
///     portable = Portable
/// }
/// ```
///
/// `name` picks [`Avx512`], else [`Avx2`], else `portable` at run time and evaluates the body
/// with `lanes` bound to it; `name_avx512` and `name_avx2` are the body compiled with
/// `avx512f,avx2,fma` and `avx2,fma`, callable only through the token that proves the CPU has
/// them. The body must be generic over the lanes and inlined, so that each entry compiles its
/// own copy for its instruction set.
macro_rules! best_lanes {
    (
        $(#[$doc:meta])*
        $vis:vis fn $name:ident / $avx512:ident / $avx2:ident
            (&$self:ident $(, $arg:ident: $ty:ty)* $(,)?) $(-> $ret:ty)?
            = |$lanes:ident| $body:expr;
        portable = $portable:expr
    ) => {
        $(#[$doc])*
        $vis fn $name(&$self $(, $arg: $ty)*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                if let Some(lanes) = crate::cpu::Avx512::detect() {
                    // SAFETY: `lanes` exists only on a CPU with AVX-512F, AVX2 and FMA.
                    return unsafe { $self.$avx512(lanes $(, $arg)*) };
                }
                if let Some(lanes) = crate::cpu::Avx2::detect() {
                    // SAFETY: `lanes` exists only on a CPU with AVX2 and FMA.
                    return unsafe { $self.$avx2(lanes $(, $arg)*) };
                }
            }
            let $lanes = $portable;
            $body
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx2,fma")]
        fn $avx512(&$self, $lanes: crate::cpu::Avx512 $(, $arg: $ty)*) $(-> $ret)? {
            $body
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn $avx2(&$self, $lanes: crate::cpu::Avx2 $(, $arg: $ty)*) $(-> $ret)? {
            $body
        }
    };
}
pub(crate) use best_lanes;

/// Instantiates a file's x86 SIMD forms from its macro `$lanes!(token, ops module, feature)`:
/// AVX2 and AVX-512, and in tests the AVX-512 body over 16 emulated lanes ([`Emu16`]).
macro_rules! x86_forms {
    ($lanes:ident) => {
        #[cfg(target_arch = "x86_64")]
        $lanes!(crate::cpu::Avx2, avx2, "avx2");
        #[cfg(target_arch = "x86_64")]
        $lanes!(crate::cpu::Avx512, avx512, "avx512f");
        #[cfg(all(test, target_arch = "x86_64"))]
        $lanes!(crate::cpu::Emu16, emu16, "avx2");
    };
}
pub(crate) use x86_forms;

/// The binary operations of an ops module: `name = intrinsic`, each `fn name(a, b)`.
#[cfg(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64"))]
macro_rules! lane_binary {
    ($feature:literal, $($name:ident = $op:ident),* $(,)?) => {
        $(
            #[inline]
            #[target_feature(enable = $feature)]
            pub(crate) fn $name(a: V, b: V) -> V {
                $op(a, b)
            }
        )*
    };
}

/// What every ops module has: the vector type `V`, its lanes `W`, unaligned loads and stores,
/// `set1`, and IEEE add, sub, mul and div (one instruction each, rounded once).
#[cfg(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64"))]
macro_rules! lane_arith {
    ($feature:literal, $w:literal, $v:ty, $load:ident, $store:ident, $set1:ident, $add:ident,
     $sub:ident, $mul:ident, $div:ident) => {
        /// The vector.
        pub(crate) type V = $v;
        /// Lanes per vector.
        pub(crate) const W: usize = $w;

        /// `W` floats from `p`, unaligned.
        ///
        /// # Safety
        /// `p .. p + W` must be readable.
        #[inline]
        #[target_feature(enable = $feature)]
        pub(crate) unsafe fn load(p: *const f32) -> V {
            // SAFETY: the caller's contract.
            unsafe { $load(p) }
        }

        /// `v`'s `W` floats to `p`, unaligned.
        ///
        /// # Safety
        /// `p .. p + W` must be writable.
        #[inline]
        #[target_feature(enable = $feature)]
        pub(crate) unsafe fn store(p: *mut f32, v: V) {
            // SAFETY: the caller's contract.
            unsafe { $store(p, v) }
        }

        /// `x` in every lane.
        #[inline]
        #[target_feature(enable = $feature)]
        pub(crate) fn set1(x: f32) -> V {
            $set1(x)
        }

        lane_binary!($feature, add = $add, sub = $sub, mul = $mul, div = $div);
    };
}

/// Writes the ops module of one x86 instruction set: the vector type `V`, its lanes `W`, and
/// the operations the SIMD code that is written once over the vector type uses (the ray
/// packets' lanes, the point-based buffer's, the octree's hemisphere test), under the same
/// names in [`avx2`] and [`avx512`]; then `$kernel`, the items only the form-factor kernel
/// uses (its lane masks `M` and fused multiply-add). Each is `#[inline]` and compiled for the
/// instruction set, so it inlines into the `#[target_feature]` code that calls it.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
macro_rules! x86_ops {
    ($(#[$doc:meta])* $mod:ident, $feature:literal, $w:literal, $v:ty, $load:ident, $store:ident,
     $set1:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, $min:ident, $max:ident,
     $blend:path, $abs:path, $cmp:ident; $($kernel:item)*) => {
        $(#[$doc])*
        // The ray packets, the point-based buffer and the octree's test are x86_64 only.
        #[cfg_attr(target_arch = "x86", allow(dead_code))]
        pub(crate) mod $mod {
            #[cfg(target_arch = "x86")]
            use std::arch::x86::*;
            #[cfg(target_arch = "x86_64")]
            use std::arch::x86_64::*;

            lane_arith!($feature, $w, $v, $load, $store, $set1, $add, $sub, $mul, $div);

            lane_binary!($feature, min = $min, max = $max);

            /// `b` where the sign bit of `sign` is set, else `a`.
            #[inline]
            #[target_feature(enable = $feature)]
            pub(crate) fn blend(a: V, b: V, sign: V) -> V {
                $blend(a, b, sign)
            }

            /// `|x|` lane by lane.
            #[inline]
            #[target_feature(enable = $feature)]
            pub(crate) fn abs(x: V) -> V {
                $abs(x)
            }

            /// The lane bits of `a ≥ b` (ordered: false where either is NaN).
            #[inline]
            #[target_feature(enable = $feature)]
            pub(crate) fn ge(a: V, b: V) -> u32 {
                $cmp!(_CMP_GE_OQ, a, b)
            }

            /// The lane bits of `a ≤ b` (ordered).
            #[inline]
            #[target_feature(enable = $feature)]
            pub(crate) fn le(a: V, b: V) -> u32 {
                $cmp!(_CMP_LE_OQ, a, b)
            }

            $($kernel)*
        }
    };
}

/// AVX2 comparison of two `__m256` by predicate `$pred` (`_CMP_GE_OQ`, …), to 8 lane bits.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
macro_rules! cmp256 {
    ($pred:ident, $a:expr, $b:expr) => {
        _mm256_movemask_ps(_mm256_cmp_ps::<$pred>($a, $b)) as u32
    };
}

/// AVX-512 comparison of two `__m512` by predicate `$pred`, to 16 lane bits.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
macro_rules! cmp512 {
    ($pred:ident, $a:expr, $b:expr) => {
        _mm512_cmp_ps_mask::<$pred>($a, $b) as u32
    };
}

#[cfg(target_arch = "x86")]
use std::arch::x86 as arch;
#[cfg(target_arch = "x86_64")]
use std::arch::x86_64 as arch;

/// `|x|` lane by lane (clearing the sign bit, as `f32::abs`).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn abs256(x: arch::__m256) -> arch::__m256 {
    use arch::*;
    _mm256_and_ps(x, _mm256_castsi256_ps(_mm256_set1_epi32(i32::MAX)))
}

/// `b` where the sign bit of `sign` is set, else `a` (AVX-512F has no `blendv`; the sign bits
/// become a mask by an integer compare, `vpmovd2m` needing AVX-512DQ).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[inline]
#[target_feature(enable = "avx512f")]
pub(crate) fn blend512(a: arch::__m512, b: arch::__m512, sign: arch::__m512) -> arch::__m512 {
    use arch::*;
    let negative = _mm512_cmplt_epi32_mask(_mm512_castps_si512(sign), _mm512_setzero_si512());
    _mm512_mask_blend_ps(negative, a, b)
}

// The form-factor kernel's lane masks and compares, in every ops module it runs on: `M` (a
// mask per lane, as the instruction set's compares produce it), `gt` (`a > b`, ordered: false
// where either is NaN), `and_le` (`m && a ≤ b`, ordered), `and_not_le` and `and_not_ge`
// (`m && !(a ≤ b)`, `m && !(a ≥ b)`: unordered, true where either is NaN), `sub_where` (`acc − v`
// where `m` is set, `acc − (+0)`, which is `acc` bit for bit, elsewhere), and `mul_add`
// (`a·b + c`, rounded once where the instruction set has FMA). On x86 the predicates are
// `_OQ` (ordered, quiet) and `_UQ` (unordered, quiet); SSE2's `cmpnle` and `cmpnge` are the
// unordered complements.

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
x86_ops!(
    /// AVX2, 8 lanes.
    avx2, "avx2", 8, __m256, _mm256_loadu_ps, _mm256_storeu_ps, _mm256_set1_ps, _mm256_add_ps,
    _mm256_sub_ps, _mm256_mul_ps, _mm256_div_ps, _mm256_min_ps, _mm256_max_ps, _mm256_blendv_ps,
    crate::cpu::abs256, cmp256;

    /// A lane mask: all bits set where true.
    pub(crate) type M = __m256;

    /// `a·b + c`, rounded once.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn mul_add(a: V, b: V, c: V) -> V {
        _mm256_fmadd_ps(a, b, c)
    }

    /// `a > b` (ordered).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn gt(a: V, b: V) -> M {
        _mm256_cmp_ps::<_CMP_GT_OQ>(a, b)
    }

    /// `m && a ≤ b` (ordered).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn and_le(m: M, a: V, b: V) -> M {
        _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_LE_OQ>(a, b))
    }

    /// `m && !(a ≤ b)` (unordered).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn and_not_le(m: M, a: V, b: V) -> M {
        _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_NLE_UQ>(a, b))
    }

    /// `m && !(a ≥ b)` (unordered).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn and_not_ge(m: M, a: V, b: V) -> M {
        _mm256_and_ps(m, _mm256_cmp_ps::<_CMP_NGE_UQ>(a, b))
    }

    /// `acc − v` where `m` is set, `acc − (+0)` elsewhere.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn sub_where(acc: V, m: M, v: V) -> V {
        _mm256_sub_ps(acc, _mm256_and_ps(m, v))
    }
);

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
x86_ops!(
    /// AVX-512F, 16 lanes.
    avx512, "avx512f", 16, __m512, _mm512_loadu_ps, _mm512_storeu_ps, _mm512_set1_ps,
    _mm512_add_ps, _mm512_sub_ps, _mm512_mul_ps, _mm512_div_ps, _mm512_min_ps, _mm512_max_ps,
    crate::cpu::blend512, _mm512_abs_ps, cmp512;

    /// A lane mask: a bit per lane, set where true.
    pub(crate) type M = __mmask16;

    /// `a·b + c`, rounded once.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(crate) fn mul_add(a: V, b: V, c: V) -> V {
        _mm512_fmadd_ps(a, b, c)
    }

    /// `a > b` (ordered).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(crate) fn gt(a: V, b: V) -> M {
        _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, b)
    }

    /// `m && a ≤ b` (ordered), one masked compare.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(crate) fn and_le(m: M, a: V, b: V) -> M {
        _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(m, a, b)
    }

    /// `m && !(a ≤ b)` (unordered), one masked compare.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(crate) fn and_not_le(m: M, a: V, b: V) -> M {
        _mm512_mask_cmp_ps_mask::<_CMP_NLE_UQ>(m, a, b)
    }

    /// `m && !(a ≥ b)` (unordered), one masked compare.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(crate) fn and_not_ge(m: M, a: V, b: V) -> M {
        _mm512_mask_cmp_ps_mask::<_CMP_NGE_UQ>(m, a, b)
    }

    /// `acc − v` where `m` is set, `acc` (the bits of `acc − (+0)`) elsewhere: a masked
    /// subtraction.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(crate) fn sub_where(acc: V, m: M, v: V) -> V {
        _mm512_mask_sub_ps(acc, m, acc, v)
    }
);

/// SSE2, 4 lanes: what the form-factor kernel uses (see the kernel's ops above [`avx2`]).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
pub(crate) mod sse2 {
    #[cfg(target_arch = "x86")]
    use std::arch::x86::*;
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::*;

    lane_arith!(
        "sse2", 4, __m128, _mm_loadu_ps, _mm_storeu_ps, _mm_set1_ps, _mm_add_ps, _mm_sub_ps,
        _mm_mul_ps, _mm_div_ps
    );

    /// A lane mask: all bits set where true.
    pub(crate) type M = __m128;

    /// `a·b + c`, rounded twice: SSE2 has no FMA.
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(crate) fn mul_add(a: V, b: V, c: V) -> V {
        _mm_add_ps(_mm_mul_ps(a, b), c)
    }

    /// `a > b` (ordered).
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(crate) fn gt(a: V, b: V) -> M {
        _mm_cmpgt_ps(a, b)
    }

    /// `m && a ≤ b` (ordered).
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(crate) fn and_le(m: M, a: V, b: V) -> M {
        _mm_and_ps(m, _mm_cmple_ps(a, b))
    }

    /// `m && !(a ≤ b)` (unordered).
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(crate) fn and_not_le(m: M, a: V, b: V) -> M {
        _mm_and_ps(m, _mm_cmpnle_ps(a, b))
    }

    /// `m && !(a ≥ b)` (unordered).
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(crate) fn and_not_ge(m: M, a: V, b: V) -> M {
        _mm_and_ps(m, _mm_cmpnge_ps(a, b))
    }

    /// `acc − v` where `m` is set, `acc − (+0)` elsewhere.
    #[inline]
    #[target_feature(enable = "sse2")]
    pub(crate) fn sub_where(acc: V, m: M, v: V) -> V {
        _mm_sub_ps(acc, _mm_and_ps(m, v))
    }
}

/// NEON, 4 lanes: what the form-factor kernel uses (see the kernel's ops above [`avx2`]).
/// `vcgtq`, `vcleq` and `vcgeq` are false on NaN; `!(a ≤ b)` is their complement.
#[cfg(target_arch = "aarch64")]
pub(crate) mod neon {
    use std::arch::aarch64::*;

    lane_arith!(
        "neon", 4, float32x4_t, vld1q_f32, vst1q_f32, vdupq_n_f32, vaddq_f32, vsubq_f32,
        vmulq_f32, vdivq_f32
    );

    /// A lane mask: all bits set where true.
    pub(crate) type M = uint32x4_t;

    /// `a·b + c`, rounded once.
    #[inline]
    #[target_feature(enable = "neon")]
    pub(crate) fn mul_add(a: V, b: V, c: V) -> V {
        vfmaq_f32(c, a, b)
    }

    /// `a > b` (ordered).
    #[inline]
    #[target_feature(enable = "neon")]
    pub(crate) fn gt(a: V, b: V) -> M {
        vcgtq_f32(a, b)
    }

    /// `m && a ≤ b` (ordered).
    #[inline]
    #[target_feature(enable = "neon")]
    pub(crate) fn and_le(m: M, a: V, b: V) -> M {
        vandq_u32(m, vcleq_f32(a, b))
    }

    /// `m && !(a ≤ b)` (unordered).
    #[inline]
    #[target_feature(enable = "neon")]
    pub(crate) fn and_not_le(m: M, a: V, b: V) -> M {
        vandq_u32(m, vmvnq_u32(vcleq_f32(a, b)))
    }

    /// `m && !(a ≥ b)` (unordered).
    #[inline]
    #[target_feature(enable = "neon")]
    pub(crate) fn and_not_ge(m: M, a: V, b: V) -> M {
        vandq_u32(m, vmvnq_u32(vcgeq_f32(a, b)))
    }

    /// `acc − v` where `m` is set, `acc − (+0)` elsewhere.
    #[inline]
    #[target_feature(enable = "neon")]
    pub(crate) fn sub_where(acc: V, m: M, v: V) -> V {
        vsubq_f32(
            acc,
            vreinterpretq_f32_u32(vandq_u32(m, vreinterpretq_u32_f32(v))),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_level_is_the_fastest_available_and_names_it() {
        let available = Level::available();
        assert_eq!(available.first(), Some(&Level::Scalar));
        assert_eq!(Some(&Level::best()), available.last());
        assert_eq!(simd_level(), Level::best().name());
        #[cfg(target_arch = "x86_64")]
        {
            assert!(
                available.contains(&Level::Sse2),
                "SSE2 is x86_64's baseline"
            );
            if is_x86_feature_detected!("avx512f") {
                assert_eq!(simd_level(), "avx512");
            } else if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                assert_eq!(simd_level(), "avx2+fma");
            }
        }
        #[cfg(target_arch = "aarch64")]
        assert_eq!(simd_level(), "neon");
    }

    #[test]
    fn level_names_are_the_documented_ones() {
        let names: Vec<_> = Level::ALL.iter().map(|l| l.name()).collect();
        assert_eq!(names, ["scalar", "sse2", "neon", "avx2+fma", "avx512"]);
    }
}
