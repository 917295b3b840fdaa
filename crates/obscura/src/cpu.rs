//! Which SIMD instruction sets this CPU has, detected once at run time.
//!
//! Every fast path of obscura (the form-factor kernel in [`crate::solver`], the octree's
//! hemisphere test, the point-based micro-buffer) picks its lanes from [`Level::best`], so a
//! default build (no `-C target-cpu`) runs AVX-512 code on a CPU that has it, AVX2 code on one
//! that has only that, and the portable code elsewhere. Each SIMD path has a scalar oracle that
//! tests compare against bit for bit.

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

/// Proof that this CPU has AVX2 and FMA: the only way to get one is [`Avx2::detect`], so a SIMD
/// form that takes it (the ray packets' and the point-based buffer's lanes) can run its
/// `#[target_feature(enable = "avx2,fma")]` code safely.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx2(());

/// Proof that this CPU has AVX-512F (and AVX2 and FMA); see [`Avx2`].
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx512(());

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    /// The token, if this CPU has AVX2 and FMA.
    pub fn detect() -> Option<Avx2> {
        Level::Avx2Fma.is_available().then_some(Avx2(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl Avx512 {
    /// The token, if this CPU has AVX-512F (and AVX2 and FMA).
    pub fn detect() -> Option<Avx512> {
        Level::Avx512.is_available().then_some(Avx512(()))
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
