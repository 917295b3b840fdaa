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
    /// when it is small as seen from the receivers (see [`MethodOptions::Hierarchy`]): O(n log n)
    /// at unlimited range, approximate.
    Hierarchy,
    /// Ray-traced: the fraction of cosine-weighted rays that hit nothing within the range
    /// (`crate::rays`); visibility-correct, with sampling noise.
    Rays,
    /// Point-based: per receiver, the triangle hierarchy drawn into a 256-direction buffer
    /// (`crate::pointbased`); visibility-correct, far geometry as disks (see
    /// [`MethodOptions::PointBased`]).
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
    /// The options of the disk methods (octree, brute force, hierarchy): their passes and
    /// emitters, the octree's leaves, hemisphere test and grouping (which brute force, having
    /// no octree, does not read), and the form-factor kernel.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct DiskKnobs {} {
        /// The form-factor kernel: the SIMD one (default) or the scalar oracle (for benchmarks
        /// and checks; results are bit-identical).
        pub kernel: Kernel,
    }
}

impl DiskKnobs {
    /// The paper's: leaf size 10, the hemisphere test, one pass, front faces, and `method`'s
    /// measured grouping.
    pub fn default_for(method: Method) -> DiskKnobs {
        DiskKnobs {
            leaf_size: 10,
            hemisphere_test: true,
            grouping: Grouping::default_for(method),
            passes: 1,
            combine: PassCombine::MeanOfLastTwo,
            emitter_side: EmitterSide::Front,
            kernel: Kernel::Simd,
        }
    }
}

/// The ray tracer's options: those of [`Method::Rays`], and of the thickness bake whatever the
/// AO's method (thickness is always ray traced).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracerOptions {
    /// Rays per receiver.
    pub rays: u32,
    /// The point set of the directions.
    pub sampler: crate::sampling::Sampler,
    /// Error-bounded baking (`crate::rays::RayOptions::tolerance`): each receiver traces rounds
    /// of rays until its standard error allows this RMSE (`rays` is then not used); `None` =
    /// `rays` rays each. No preset sets it.
    pub tolerance: Option<f64>,
}

/// The method and the options only it has: an option that a method does not use cannot be
/// set for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MethodOptions {
    /// The paper's octree (exact within the range).
    Octree(DiskKnobs),
    /// Every emitter summed (the octree's oracle).
    Brute(DiskKnobs),
    /// The octree with far nodes as their representative disk: a node whose box diagonal is
    /// below `theta` × its distance from the receivers is replaced by its disk (0 = exact).
    Hierarchy { disk: DiskKnobs, theta: f32 },
    /// Ray traced: the options are the bake's [`TracerOptions`].
    Rays,
    /// Point-based: a node of the triangle hierarchy whose box diagonal is below `splat` × its
    /// distance from the receiver is drawn as one disk (0 = every triangle exactly).
    PointBased { splat: f32 },
}

/// Written as its method's name.
impl fmt::Display for MethodOptions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.method().fmt(f)
    }
}

/// Whether these are the options of that method.
impl PartialEq<Method> for MethodOptions {
    fn eq(&self, method: &Method) -> bool {
        self.method() == *method
    }
}

/// The hierarchy's default opening angle.
pub const DEFAULT_THETA: f32 = 0.4;

impl MethodOptions {
    /// Which method.
    pub fn method(&self) -> Method {
        match self {
            MethodOptions::Octree(_) => Method::Octree,
            MethodOptions::Brute(_) => Method::Brute,
            MethodOptions::Hierarchy { .. } => Method::Hierarchy,
            MethodOptions::Rays => Method::Rays,
            MethodOptions::PointBased { .. } => Method::PointBased,
        }
    }

    /// The disk knobs, for the disk methods.
    pub fn disk(&self) -> Option<&DiskKnobs> {
        match self {
            MethodOptions::Octree(d) | MethodOptions::Brute(d) => Some(d),
            MethodOptions::Hierarchy { disk, .. } => Some(disk),
            MethodOptions::Rays | MethodOptions::PointBased { .. } => None,
        }
    }

    /// The disk knobs to change, for the disk methods.
    pub fn disk_mut(&mut self) -> Option<&mut DiskKnobs> {
        match self {
            MethodOptions::Octree(d) | MethodOptions::Brute(d) => Some(d),
            MethodOptions::Hierarchy { disk, .. } => Some(disk),
            MethodOptions::Rays | MethodOptions::PointBased { .. } => None,
        }
    }

    /// The hierarchy's θ, when it is the hierarchy.
    pub fn theta(&self) -> Option<f32> {
        match self {
            MethodOptions::Hierarchy { theta, .. } => Some(*theta),
            _ => None,
        }
    }

    /// Point-based's splat angle, when it is point-based.
    pub fn splat(&self) -> Option<f32> {
        match self {
            MethodOptions::PointBased { splat } => Some(*splat),
            _ => None,
        }
    }

    /// Another method: the disk knobs carried over between the disk methods (with the new
    /// method's measured grouping), the defaults where this method had none.
    pub fn with_method(self, method: Method) -> MethodOptions {
        let mut disk = self
            .disk()
            .copied()
            .unwrap_or(DiskKnobs::default_for(method));
        disk.grouping = Grouping::default_for(method);
        match method {
            Method::Octree => MethodOptions::Octree(disk),
            Method::Brute => MethodOptions::Brute(disk),
            Method::Hierarchy => MethodOptions::Hierarchy {
                disk,
                theta: self.theta().unwrap_or(DEFAULT_THETA),
            },
            Method::Rays => MethodOptions::Rays,
            Method::PointBased => MethodOptions::PointBased {
                splat: self.splat().unwrap_or(crate::pointbased::DEFAULT_SPLAT),
            },
        }
    }
}

/// Everything that decides a bake's result and cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeOptions {
    pub range: Range,
    /// The method and its own options.
    pub method: MethodOptions,
    /// The ray tracer's: of [`Method::Rays`], and of thickness for every method.
    pub tracer: TracerOptions,
}

/// The paper's options, the base every preset starts from: the octree, `L/12`, leaf size 10,
/// front faces, 1 pass (and 64 Hammersley rays for thickness or should the method be changed
/// to rays). Not what `obscura bake` does without flags: that is
/// [`BakeOptions::from_preset`]`(`[`Preset::default()`]`, range)`.
impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            range: Range::PAPER,
            method: MethodOptions::Octree(DiskKnobs::default_for(Method::Octree)),
            tracer: TracerOptions {
                rays: 64,
                sampler: crate::sampling::Sampler::Hammersley,
                tolerance: None,
            },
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
        let mut options = BakeOptions {
            range,
            tracer: TracerOptions {
                rays,
                sampler,
                ..BakeOptions::default().tracer
            },
            ..BakeOptions::default().with_method(method)
        };
        if let Some(d) = options.method.disk_mut() {
            d.passes = passes;
            d.emitter_side = emitter_side;
        }
        options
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

    /// These options with another method (see [`MethodOptions::with_method`]).
    pub fn with_method(self, method: Method) -> BakeOptions {
        BakeOptions {
            method: self.method.with_method(method),
            ..self
        }
    }

    /// Which method.
    pub fn kind(&self) -> Method {
        self.method.method()
    }

    /// The default options (see [`Default`]) with `method` and its defaults.
    pub fn of(method: Method) -> BakeOptions {
        BakeOptions::default().with_method(method)
    }

    /// These options with the disk knobs changed by `f` (nothing changes for a method
    /// without them).
    pub fn with_disk(mut self, f: impl FnOnce(&mut DiskKnobs)) -> BakeOptions {
        if let Some(d) = self.method.disk_mut() {
            f(d)
        }
        self
    }

    /// These options with the hierarchy's θ (nothing changes for another method).
    pub fn with_theta(mut self, theta: f32) -> BakeOptions {
        if let MethodOptions::Hierarchy { theta: t, .. } = &mut self.method {
            *t = theta
        }
        self
    }

    /// These options with point-based's splat angle (nothing changes for another method).
    pub fn with_splat(mut self, splat: f32) -> BakeOptions {
        if let MethodOptions::PointBased { splat: s } = &mut self.method {
            *s = splat
        }
        self
    }

    /// These options with the tracer's changed by `f`.
    pub fn with_tracer(mut self, f: impl FnOnce(&mut TracerOptions)) -> BakeOptions {
        f(&mut self.tracer);
        self
    }

    /// The disk knobs: the method's, or the defaults for a method without them (what reports
    /// and part files record for it).
    pub fn knobs(&self) -> DiskKnobs {
        self.method
            .disk()
            .copied()
            .unwrap_or(DiskKnobs::default_for(self.kind()))
    }

    /// The hierarchy's θ, or the default for another method.
    pub fn theta(&self) -> f32 {
        self.method.theta().unwrap_or(DEFAULT_THETA)
    }

    /// Point-based's splat angle, or the default for another method.
    pub fn splat(&self) -> f32 {
        self.method
            .splat()
            .unwrap_or(crate::pointbased::DEFAULT_SPLAT)
    }

    /// Checks the options: leaf size, passes and θ of the disk methods, the rays and the
    /// tolerance of the tracer (used by rays and by thickness), a finite splat angle ≥ 0.
    pub fn validate(&self) -> Result<(), super::BakeError> {
        let bad = |m: &str| Err(super::BakeError::InvalidOption(m.into()));
        let t = &self.tracer;
        if self.kind() == Method::Rays && t.rays == 0 {
            return bad("rays must be at least 1");
        }
        if t.tolerance.is_some_and(|e| !(e > 0.0 && e.is_finite())) {
            return bad("tolerance must be a finite number > 0");
        }
        if let Some(d) = self.method.disk() {
            if d.leaf_size == 0 {
                return bad("leaf size must be at least 1");
            }
            if d.passes == 0 {
                return bad("passes must be at least 1");
            }
        }
        match self.method {
            MethodOptions::Hierarchy { theta, .. } if !(theta >= 0.0 && theta.is_finite()) => {
                bad("theta must be a finite number ≥ 0")
            }
            MethodOptions::PointBased { splat } if !(splat >= 0.0 && splat.is_finite()) => {
                bad("splat must be a finite number ≥ 0")
            }
            _ => Ok(()),
        }
    }

    /// The disk-sum options for `sum`, with the cutoff `range` in mesh units (the defaults of
    /// the disk knobs for a method without them).
    pub(crate) fn disk(&self, sum: Sum, range: Option<f64>) -> DiskOptions {
        let (knobs, theta) = (self.knobs(), self.theta());
        disk_knobs!(DiskOptions { sum, range, theta, kernel: knobs.kernel, } knobs of knobs)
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
                    o.knobs().grouping,
                    Grouping::default_for(o.kind()),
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
            (
                o.kind(),
                o.knobs().passes,
                o.knobs().emitter_side,
                o.tracer.rays,
            )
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
        assert_eq!(o.knobs().grouping, Grouping::PerNode(256));
    }

    #[test]
    fn invalid_options_are_refused_for_the_methods_that_use_them() {
        let base = BakeOptions::default();
        let bad = |o: BakeOptions| o.validate().is_err();
        assert!(bad(base.with_disk(|k| k.leaf_size = 0)));
        assert!(bad(base.with_disk(|k| k.passes = 0)));
        assert!(bad(base
            .with_method(Method::Hierarchy)
            .with_theta(f32::NAN)));
        let rays = base.with_method(Method::Rays);
        assert!(bad(rays.with_tracer(|t| t.rays = 0)));
        for e in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            // The tracer's tolerance is checked for every method (thickness uses it).
            assert!(bad(rays.with_tracer(|t| t.tolerance = Some(e))));
            assert!(bad(base.with_tracer(|t| t.tolerance = Some(e))));
        }
        assert!(!bad(rays.with_tracer(|t| t.tolerance = Some(0.01))));
        assert!(bad(base.with_method(Method::PointBased).with_splat(-1.0)));
        // What a method does not use is not checked: rays of a disk method, and what it has
        // not cannot even be set.
        assert!(!bad(base.with_tracer(|t| t.rays = 0)));
        assert_eq!(rays.with_disk(|k| k.leaf_size = 0), rays);
        assert_eq!(base.with_theta(f32::NAN), base);
    }

    #[test]
    fn a_method_change_keeps_the_disk_knobs_between_disk_methods_and_defaults_them_otherwise() {
        let two = BakeOptions::default().with_disk(|k| {
            k.passes = 2;
            k.emitter_side = EmitterSide::Back;
        });
        let h = two.with_method(Method::Hierarchy);
        assert_eq!(h.knobs().passes, 2);
        assert_eq!(h.knobs().grouping, Grouping::default_for(Method::Hierarchy));
        assert_eq!(h.theta(), DEFAULT_THETA);
        let back = two.with_method(Method::Rays).with_method(Method::Octree);
        assert_eq!(back.knobs(), DiskKnobs::default_for(Method::Octree));
        assert_eq!(
            BakeOptions::of(Method::PointBased).splat(),
            crate::pointbased::DEFAULT_SPLAT
        );
        assert!(MethodOptions::Rays == Method::Rays && MethodOptions::Rays.disk().is_none());
        assert_eq!(BakeOptions::of(Method::Brute).method.to_string(), "brute");
    }
}
