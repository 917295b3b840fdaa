//! What decides a bake: the method, the range, presets chosen by measurement, and every knob.

use crate::solver::{disk_knobs, DiskOptions, EmitterSide, Grouping, Kernel, PassCombine, Sum};
use std::fmt;
use std::str::FromStr;

/// `Display` and `FromStr` of an enum of a closed set of names, from its `ALL` and `name()`:
/// written as [`name`](Method::name), parsed by [`by_name`] (with `kind` in the error), also
/// from the aliases given (`"alias" | … => Variant`, ASCII case ignored as well).
macro_rules! named {
    ($t:ident, $kind:literal $(, $($alias:literal)|+ => $variant:expr)?) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $(
                    if $(s.eq_ignore_ascii_case($alias))||+ {
                        return Ok($variant);
                    }
                )?
                $crate::bake::options::by_name(&$t::ALL, $t::name, s, $kind)
            }
        }
    };
}
pub(crate) use named;

/// Which algorithm computes the sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// All pairs.
    Brute,
    /// The paper's octree with range and hemisphere tests.
    Octree,
    /// The octree with a representative disk in every node, used instead of opening the node
    /// when it is small as seen from the receivers (see [`BakeOptions::theta`]): O(n log n)
    /// at unlimited range, approximate.
    Hierarchy,
    /// Ray-traced: the fraction of cosine-weighted rays that hit nothing within the range
    /// (`crate::rays`); visibility-correct, with sampling noise.
    Rays,
    /// Point-based: per receiver, the triangle hierarchy drawn into a 256-direction buffer
    /// (`crate::pointbased`); visibility-correct, far geometry as disks (see
    /// [`BakeOptions::splat`]).
    #[serde(rename = "point-based")]
    #[cfg_attr(feature = "clap", value(alias = "pointbased", alias = "point"))]
    PointBased,
}

impl Method {
    /// Every method, in the order the docs list them.
    pub const ALL: [Method; 5] = [
        Method::Octree,
        Method::Brute,
        Method::Hierarchy,
        Method::Rays,
        Method::PointBased,
    ];

    /// The method's name, as `--method` and the reports write it.
    pub fn name(self) -> &'static str {
        match self {
            Method::Brute => "brute",
            Method::Octree => "octree",
            Method::Hierarchy => "hierarchy",
            Method::Rays => "rays",
            Method::PointBased => "point-based",
        }
    }
}

// Parsed from a [`Method::name`] (ASCII case ignored), or `pointbased` / `point` for
// point-based.
named!(Method, "method", "pointbased" | "point" => Method::PointBased);

/// The occlusion range: emitters farther than this from a receiver do not count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// No cutoff.
    Infinite,
    /// A fraction of the scene length L (the paper's default is 1/12).
    Relative(f64),
    /// A distance in the mesh's units.
    Absolute(f64),
}

impl Range {
    /// The paper's range: L/12.
    pub const PAPER: Range = Range::Relative(1.0 / 12.0);

    /// The cutoff distance in mesh units for a scene of length `scene_length`, or `None`.
    pub fn distance(&self, scene_length: f64) -> Option<f64> {
        match *self {
            Range::Infinite => None,
            Range::Relative(f) => Some(f * scene_length),
            Range::Absolute(d) => Some(d),
        }
    }
}

impl FromStr for Range {
    type Err = String;
    /// `inf` (or `none`), `L/12`, `0.0833L`, or a plain distance such as `2.5`.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        let bad = || {
            format!("bad range {s:?}: expected inf, L/<n> (e.g. L/12), <x>L (e.g. 0.1L) or a positive distance")
        };
        let positive = |v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad())
            }
        };
        let lower = t.to_ascii_lowercase();
        if lower == "inf" || lower == "infinite" || lower == "none" {
            return Ok(Range::Infinite);
        }
        if let Some(rest) = t.strip_prefix("L/").or_else(|| t.strip_prefix("l/")) {
            let n: f64 = rest.trim().parse().map_err(|_| bad())?;
            return Ok(Range::Relative(1.0 / positive(n)?));
        }
        if let Some(rest) = t.strip_suffix('L').or_else(|| t.strip_suffix('l')) {
            let f: f64 = rest.trim().parse().map_err(|_| bad())?;
            return Ok(Range::Relative(positive(f)?));
        }
        let d: f64 = t.parse().map_err(|_| bad())?;
        Ok(Range::Absolute(positive(d)?))
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Range::Infinite => f.write_str("inf"),
            Range::Relative(x) => {
                let inv = 1.0 / x;
                if (inv - inv.round()).abs() < 1e-9 {
                    write!(f, "L/{}", inv.round())
                } else {
                    write!(f, "{x}L")
                }
            }
            Range::Absolute(d) => write!(f, "{d}"),
        }
    }
}

impl Method {
    /// The disk sum this method runs, or `None` for the visibility-correct methods (rays,
    /// point-based), which need the mesh's triangles.
    pub fn sum(self) -> Option<Sum> {
        match self {
            Method::Brute => Some(Sum::Brute),
            Method::Octree => Some(Sum::Octree),
            Method::Hierarchy => Some(Sum::Hierarchy),
            Method::Rays | Method::PointBased => None,
        }
    }
}

/// Settings chosen by measurement against the ray-traced reference (the README's accuracy
/// table), so that users pick a goal rather than a dozen knobs.
///
/// [`Preset::implied_by`] is the preset a front end uses when the user names none (the CLI
/// without `--preset`, the Python package's `preset=None`): every front end takes it from here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// What `obscura bake` does without method flags: rays, 128 per vertex from the spiral
    /// sampler. Visibility-correct; measured against the 4096-ray reference on the 8 shared
    /// meshes at `inf` and `L/12`: RMSE at most 0.0081 (cow, `inf`), below
    /// Embree's at 64 rays on every mesh and range (docs/accuracy.md).
    Default,
    /// The paper's octree; at unlimited range Bunnell's back-face convention with 2 passes,
    /// which cuts its RMSE 2.4x; at a finite range exactly the paper.
    Fast,
    /// The paper everywhere: the octree, front faces, 1 pass.
    Paper,
    /// Rays, 64 per vertex: several times lower RMSE than the disk methods.
    Balanced,
    /// The RMSE of 256 rays: point-based at a finite range, where it is faster; rays 256 at
    /// unlimited range.
    Accurate,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 5] = [
        Preset::Default,
        Preset::Fast,
        Preset::Paper,
        Preset::Balanced,
        Preset::Accurate,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Preset::Default => "default",
            Preset::Fast => "fast",
            Preset::Paper => "paper",
            Preset::Balanced => "balanced",
            Preset::Accurate => "accurate",
        }
    }
}

impl Preset {
    /// The preset of a bake that names none: with no method or `rays`, [`Preset::Default`];
    /// with a disk method (`octree`, `brute`, `hierarchy`) or `point-based`, [`Preset::Fast`],
    /// the default before it became ray-traced, so that `--method octree` alone gives the same
    /// numbers as it always did.
    pub fn implied_by(method: Option<Method>) -> Preset {
        match method {
            None | Some(Method::Rays) => Preset::Default,
            Some(_) => Preset::Fast,
        }
    }
}

impl Default for Preset {
    /// [`Preset::Default`].
    fn default() -> Self {
        Preset::Default
    }
}

named!(Preset, "preset");

/// The one of `all` named `s` by `name` (ASCII case ignored), or an error naming the `kind`
/// and every name (`unknown preset "x" (expected default, fast, … or accurate)`): the parser
/// of a closed set of names.
pub(crate) fn by_name<T: Copy>(
    all: &[T],
    name: fn(T) -> &'static str,
    s: &str,
    kind: &str,
) -> Result<T, String> {
    if let Some(&t) = all.iter().find(|&&t| name(t).eq_ignore_ascii_case(s)) {
        return Ok(t);
    }
    let names: Vec<&str> = all.iter().map(|&t| name(t)).collect();
    let expected = match names.split_last() {
        Some((last, [])) => last.to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    };
    Err(format!("unknown {kind} {s:?} (expected {expected})"))
}

disk_knobs! {
    /// Everything that decides a bake's result and cost.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct BakeOptions {
        pub method: Method,
        pub range: Range,
    } {
        /// Hierarchy only: the opening angle. A node whose box diagonal is below `theta` × its
        /// distance from the receivers is replaced by its representative disk (0 = exact).
        pub theta: f32,
        /// Rays only: rays per vertex.
        pub rays: u32,
        /// Rays only: the point set of the directions.
        pub sampler: crate::sampling::Sampler,
        /// Rays only: error-bounded baking (`crate::rays::RayOptions::tolerance`): each
        /// receiver traces rounds of rays until its standard error allows this RMSE (`rays` is
        /// then not used); `None` = `rays` rays each. No preset sets it.
        pub tolerance: Option<f64>,
        /// Point-based only: a node of the triangle hierarchy whose box diagonal is below
        /// `splat` × its distance from the receiver is drawn as one disk (0 = every triangle
        /// exactly).
        pub splat: f32,
        /// The form-factor kernel: the SIMD one (default) or the scalar oracle (for benchmarks
        /// and checks; results are bit-identical).
        pub kernel: Kernel,
    }
}

/// The paper's field values, the base every preset starts from: the octree, `L/12`, leaf size
/// 10, front faces, 1 pass (and 64 Hammersley rays should the method be changed to rays). Not
/// what `obscura bake` does without flags: that is
/// [`BakeOptions::from_preset`]`(`[`Preset::default()`]`, range)`.
impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            method: Method::Octree,
            range: Range::PAPER,
            leaf_size: 10,
            hemisphere_test: true,
            grouping: Grouping::default_for(Method::Octree),
            passes: 1,
            combine: PassCombine::MeanOfLastTwo,
            emitter_side: EmitterSide::Front,
            theta: 0.4,
            kernel: Kernel::Simd,
            rays: 64,
            sampler: crate::sampling::Sampler::Hammersley,
            tolerance: None,
            splat: crate::pointbased::DEFAULT_SPLAT,
        }
    }
}

impl Grouping {
    /// The measured default for a method: subtrees of up to 128 receivers for the exact
    /// octree (nefertiti at L/12: 0.026 s against 0.039 s with 32), 256 for the hierarchy,
    /// whose opening test is then made once for more receivers (5x faster than 32 at inf).
    pub fn default_for(method: Method) -> Grouping {
        Grouping::PerNode(if method == Method::Hierarchy {
            256
        } else {
            128
        })
    }
}

impl BakeOptions {
    /// The options of `preset` at `range` (see [`Preset`]); every other field at its default.
    pub fn from_preset(preset: Preset, range: Range) -> BakeOptions {
        use crate::sampling::Sampler::{Hammersley, Spiral};
        let unlimited = range == Range::Infinite;
        let (method, passes, emitter_side, rays, sampler) = match preset {
            Preset::Default => (Method::Rays, 1, EmitterSide::Front, 128, Spiral),
            Preset::Paper => (Method::Octree, 1, EmitterSide::Front, 64, Hammersley),
            Preset::Balanced => (Method::Rays, 1, EmitterSide::Front, 64, Hammersley),
            // The RMSE of 256 rays; point-based gets it in 0.23–0.69x the time at a finite
            // range, but is slower and a little less accurate at unlimited range.
            Preset::Accurate if unlimited => (Method::Rays, 1, EmitterSide::Front, 256, Hammersley),
            Preset::Accurate => (Method::PointBased, 1, EmitterSide::Front, 256, Hammersley),
            // The measured best disk settings for the range.
            Preset::Fast if unlimited => (Method::Octree, 2, EmitterSide::Back, 64, Hammersley),
            Preset::Fast => (Method::Octree, 1, EmitterSide::Front, 64, Hammersley),
        };
        BakeOptions {
            range,
            passes,
            emitter_side,
            rays,
            sampler,
            ..BakeOptions::default().with_method(method)
        }
    }

    /// The options of a front end's preset and method choices (either may be absent): the
    /// preset's options, or with none named those of [`Preset::implied_by`]`(method)`, with the
    /// method, when named, replacing the preset's. The CLI's `bake` and `tile` and the Python
    /// package all start from this.
    pub fn for_choice(preset: Option<Preset>, method: Option<Method>, range: Range) -> BakeOptions {
        let preset = preset.unwrap_or(Preset::implied_by(method));
        let options = BakeOptions::from_preset(preset, range);
        match method {
            Some(m) => options.with_method(m),
            None => options,
        }
    }

    /// These options with another method, and that method's measured default grouping.
    pub fn with_method(self, method: Method) -> BakeOptions {
        BakeOptions {
            method,
            grouping: Grouping::default_for(method),
            ..self
        }
    }

    /// Checks the options the method uses (the others are ignored): leaf size, passes and θ for
    /// the disk methods, at least one ray, a finite splat angle ≥ 0.
    pub fn validate(&self) -> Result<(), super::BakeError> {
        let bad = |m: &str| Err(super::BakeError::InvalidOption(m.into()));
        match self.method {
            Method::Rays if self.rays == 0 => bad("rays must be at least 1"),
            Method::Rays if self.tolerance.is_some_and(|e| !(e > 0.0 && e.is_finite())) => {
                bad("tolerance must be a finite number > 0")
            }
            Method::PointBased if !(self.splat >= 0.0 && self.splat.is_finite()) => {
                bad("splat must be a finite number ≥ 0")
            }
            Method::Rays | Method::PointBased => Ok(()),
            _ if self.leaf_size == 0 => bad("leaf size must be at least 1"),
            _ if self.passes == 0 => bad("passes must be at least 1"),
            _ if !(self.theta >= 0.0 && self.theta.is_finite()) => {
                bad("theta must be a finite number ≥ 0")
            }
            _ => Ok(()),
        }
    }

    /// The disk-sum options for `sum`, with the cutoff `range` in mesh units.
    pub(crate) fn disk(&self, sum: Sum, range: Option<f64>) -> DiskOptions {
        disk_knobs!(DiskOptions { sum, range, theta: self.theta, kernel: self.kernel, } knobs of self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_parses_every_documented_form() {
        assert_eq!("inf".parse::<Range>().unwrap(), Range::Infinite);
        assert_eq!(
            "L/12".parse::<Range>().unwrap(),
            Range::Relative(1.0 / 12.0)
        );
        assert_eq!("0.25L".parse::<Range>().unwrap(), Range::Relative(0.25));
        assert_eq!("2.5".parse::<Range>().unwrap(), Range::Absolute(2.5));
        for bad in ["", "L/0", "L/-3", "-1", "0", "abc", "L/x", "nanL"] {
            assert!(bad.parse::<Range>().is_err(), "{bad:?} parsed");
        }
        assert_eq!(Range::PAPER.to_string(), "L/12");
        assert_eq!(Range::Relative(0.3).to_string(), "0.3L");
        assert_eq!(Range::Relative(0.1).distance(5.0), Some(0.5));
    }

    #[test]
    fn every_preset_gives_valid_options_that_bake_at_both_ranges() {
        let mesh = crate::testing::random_scene();
        for preset in Preset::ALL {
            assert_eq!(preset.to_string().parse::<Preset>(), Ok(preset));
            for range in [Range::Infinite, Range::PAPER] {
                let o = BakeOptions::from_preset(preset, range);
                assert_eq!(o.range, range);
                assert_eq!(
                    o.grouping,
                    Grouping::default_for(o.method),
                    "{preset} {range}"
                );
                o.validate()
                    .unwrap_or_else(|e| panic!("{preset} {range}: {e}"));
                let r = crate::bake::bake(&mesh, &o).unwrap();
                assert_eq!(r.accessibility.len(), mesh.positions.len());
                assert!(r.accessibility.iter().all(|a| (0.0..=1.0).contains(a)));
            }
        }
    }

    #[test]
    fn methods_parse_by_name_and_alias_and_print_their_names() {
        for m in Method::ALL {
            assert_eq!(m.to_string().parse::<Method>(), Ok(m));
            assert_eq!(m.name().to_uppercase().parse::<Method>(), Ok(m));
        }
        assert_eq!("Point".parse::<Method>(), Ok(Method::PointBased));
        assert_eq!("pointbased".parse::<Method>(), Ok(Method::PointBased));
        assert_eq!(Method::PointBased.to_string(), "point-based");
        assert_eq!(
            "raytrace".parse::<Method>(),
            Err(
                "unknown method \"raytrace\" (expected octree, brute, hierarchy, rays or \
                 point-based)"
                    .to_string()
            )
        );
    }

    #[test]
    fn an_unknown_preset_is_refused_with_every_name() {
        assert_eq!(
            "fastest".parse::<Preset>(),
            Err(
                "unknown preset \"fastest\" (expected default, fast, paper, balanced or \
                 accurate)"
                    .to_string()
            )
        );
        assert_eq!("PAPER".parse::<Preset>(), Ok(Preset::Paper));
    }

    #[test]
    fn the_default_preset_is_one_of_all_and_bakes_at_the_default_range() {
        let p = Preset::default();
        assert!(Preset::ALL.contains(&p));
        let o = BakeOptions::from_preset(p, BakeOptions::default().range);
        o.validate().unwrap();
        assert_eq!(o.range, Range::PAPER);
    }

    #[test]
    fn presets_pick_the_documented_methods() {
        let pick = |p, r| {
            let o = BakeOptions::from_preset(p, r);
            (o.method, o.passes, o.emitter_side, o.rays)
        };
        let (inf, l12) = (Range::Infinite, Range::PAPER);
        use EmitterSide::{Back, Front};
        assert_eq!(pick(Preset::Paper, inf), (Method::Octree, 1, Front, 64));
        assert_eq!(pick(Preset::Paper, l12), (Method::Octree, 1, Front, 64));
        assert_eq!(pick(Preset::Fast, inf), (Method::Octree, 2, Back, 64));
        assert_eq!(pick(Preset::Fast, l12), (Method::Octree, 1, Front, 64));
        assert_eq!(pick(Preset::Balanced, l12), (Method::Rays, 1, Front, 64));
        assert_eq!(pick(Preset::Accurate, inf), (Method::Rays, 1, Front, 256));
        assert_eq!(
            pick(Preset::Accurate, l12),
            (Method::PointBased, 1, Front, 256)
        );
        // An explicit method takes its own measured grouping.
        let o = BakeOptions::from_preset(Preset::Paper, l12).with_method(Method::Hierarchy);
        assert_eq!(o.grouping, Grouping::PerNode(256));
    }

    #[test]
    fn invalid_options_are_refused_for_the_methods_that_use_them() {
        let base = BakeOptions::default();
        let bad = |o: BakeOptions| o.validate().is_err();
        assert!(bad(BakeOptions {
            leaf_size: 0,
            ..base
        }));
        assert!(bad(BakeOptions { passes: 0, ..base }));
        assert!(bad(BakeOptions {
            theta: f32::NAN,
            ..base
        }));
        assert!(bad(BakeOptions {
            rays: 0,
            ..base.with_method(Method::Rays)
        }));
        for e in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            assert!(bad(BakeOptions {
                tolerance: Some(e),
                ..base.with_method(Method::Rays)
            }));
        }
        assert!(!bad(BakeOptions {
            tolerance: Some(0.01),
            ..base.with_method(Method::Rays)
        }));
        assert!(bad(BakeOptions {
            splat: -1.0,
            ..base.with_method(Method::PointBased)
        }));
        // What a method does not use is not checked.
        assert!(!bad(BakeOptions { rays: 0, ..base }));
        assert!(!bad(BakeOptions {
            leaf_size: 0,
            ..base.with_method(Method::Rays)
        }));
    }
}
