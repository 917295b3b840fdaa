//! A [`BakeRequest`] checked: every limit and every rule about which options and products go
//! together, in one place for every front end, and the options it resolves to (the preset's,
//! with what was named replacing them). Nothing is read or baked here.

use super::request::{BakeRequest, Choices, Products};
use super::warning::{AppliesTo, Warning};
use super::JobError;
use crate::bake::{BakeOptions, Grouping, Method, MethodOptions, Preset, VertexFit};

/// A request that can be run: its options resolved and checked, and what they say before
/// anything is read (options the method does not use).
#[derive(Clone, Debug)]
pub struct Plan {
    pub(super) request: BakeRequest,
    options: BakeOptions,
    preset: Preset,
    pub(super) warnings: Vec<Warning>,
}

/// The most worker threads a bake starts.
pub const MAX_THREADS: usize = 1024;

impl TryFrom<BakeRequest> for Plan {
    type Error = JobError;

    fn try_from(request: BakeRequest) -> Result<Plan, JobError> {
        check_limits(&request)?;
        check_products(&request.products)?;
        let choices = &request.choices;
        let preset = choices.preset.unwrap_or(Preset::implied_by(choices.method));
        let options = resolve(choices);
        options
            .validate()
            .map_err(|e| JobError::Request(e.to_string()))?;
        let warnings = ignored(choices, &request.products, &options);
        Ok(Plan {
            request,
            options,
            preset,
            warnings,
        })
    }
}

impl Plan {
    /// The options the bake runs with.
    pub fn options(&self) -> &BakeOptions {
        &self.options
    }

    /// The preset the options started from (named, or implied by the method).
    pub fn preset(&self) -> Preset {
        self.preset
    }

    /// What the options say before anything is read: options the method does not use.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The request as checked.
    pub fn request(&self) -> &BakeRequest {
        &self.request
    }

    /// A pool of the request's worker threads (all cores when none were named).
    pub fn thread_pool(&self) -> Result<rayon::ThreadPool, JobError> {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = self.request.threads {
            b = b.num_threads(n);
        }
        b.build()
            .map_err(|e| JobError::Runtime(format!("cannot start threads: {e}")))
    }
}

/// The counts a request takes and their largest values (each at least 1): those of the
/// command line's flags.
pub const LIMITS: [(&str, u64); 5] = [
    ("rays", 65536),
    ("passes", 16),
    ("leaf size", 65536),
    ("threads", MAX_THREADS as u64),
    ("group", 4096),
];

/// The error of the count `name` (one of [`LIMITS`]) given as `got`, e.g. by a front end whose
/// numbers can be negative.
pub fn out_of_range(name: &str, got: i64) -> JobError {
    let max = LIMITS.iter().find(|l| l.0 == name).map_or(0, |l| l.1);
    JobError::Request(format!("{name} must be between 1 and {max}, got {got}"))
}

/// A count in `1..=` its limit, or the error naming it.
fn in_range(name: &str, v: Option<u64>) -> Result<(), JobError> {
    let max = LIMITS.iter().find(|l| l.0 == name).map_or(0, |l| l.1);
    match v {
        Some(n) if !(1..=max).contains(&n) => Err(out_of_range(name, n as i64)),
        _ => Ok(()),
    }
}

/// The limits of the counts (those the command line's flags have).
fn check_limits(r: &BakeRequest) -> Result<(), JobError> {
    let c = &r.choices;
    in_range("rays", c.rays.map(u64::from))?;
    in_range("passes", c.passes.map(u64::from))?;
    in_range("leaf size", Some(c.leaf_size.into()))?;
    in_range("threads", r.threads.map(|n| n as u64))?;
    if let Some(Grouping::PerNode(n)) = c.grouping {
        in_range("group", Some(n.into()))?;
    }
    Ok(())
}

/// Products that do not go together.
fn check_products(p: &Products) -> Result<(), JobError> {
    let refuse = |m: &str| Err(JobError::Request(m.into()));
    if p.from.is_some() && (p.bent_normals || p.thickness || p.bent_normals_map || p.thickness_map)
    {
        return refuse(
            "--from (a transfer bake) does not make bent normals or thickness yet: bake them \
             on HIGH itself",
        );
    }
    if p.vertex_fit == VertexFit::LeastSquares && (p.from.is_some() || p.bent_normals) {
        return refuse(
            "--vertex-fit least-squares fits the AO of this mesh's own vertices: it does not go \
             with --from or --bent-normals yet",
        );
    }
    if p.samples_per_area.is_some() && p.vertex_fit != VertexFit::LeastSquares {
        return refuse(
            "--samples-per-area sets the samples of --vertex-fit least-squares; give that too",
        );
    }
    Ok(())
}

/// The options of the choices: the preset's (or the method's implied preset's), with every
/// named option replacing the preset's value.
fn resolve(c: &Choices) -> BakeOptions {
    let mut o = BakeOptions::for_choice(c.preset, c.method, c.range);
    if let Some(d) = o.method.disk_mut() {
        if let Some(g) = c.grouping {
            d.grouping = g;
        }
        d.leaf_size = c.leaf_size as usize;
        d.hemisphere_test = c.hemisphere_test;
        d.passes = c.passes.unwrap_or(d.passes);
        d.combine = c.combine;
        d.emitter_side = c.emitter_side.unwrap_or(d.emitter_side);
    }
    match &mut o.method {
        MethodOptions::Hierarchy { theta, .. } => *theta = c.theta,
        MethodOptions::PointBased { splat } => *splat = c.splat,
        _ => {}
    }
    let t = &mut o.tracer;
    t.rays = c.rays.unwrap_or(t.rays);
    t.sampler = c.sampler.unwrap_or(t.sampler);
    t.tolerance = c.tolerance.or(t.tolerance);
    o
}

/// Options named that the chosen method does not use (said, not refused: a preset or a script
/// may pass them for every method).
fn ignored(c: &Choices, p: &Products, options: &BakeOptions) -> Vec<Warning> {
    let m = options.kind();
    let visibility = matches!(m, Method::Rays | Method::PointBased);
    let mut out = Vec::new();
    if p.thickness && m != Method::Rays {
        out.push(Warning::ThicknessRayTraced {
            method: m,
            rays: options.tracer.rays.max(1),
        });
    }
    if p.bent_normals && m.sum().is_some() {
        out.push(Warning::BentNormalsOfDisks { method: m });
    }
    // Thickness is ray traced whatever the method.
    let rays_used = m == Method::Rays || p.thickness;
    if c.tolerance.is_some() && c.rays.is_some() && rays_used {
        out.push(Warning::RaysWithTolerance);
    }
    let mut say = |named: bool, option: &'static str, applies_to: AppliesTo| {
        if named {
            out.push(Warning::Ignored {
                option,
                method: m,
                applies_to,
            });
        }
    };
    say(
        c.rays.is_some() && !rays_used,
        "rays",
        AppliesTo::RaysAndThickness,
    );
    say(
        c.sampler.is_some() && !rays_used,
        "sampler",
        AppliesTo::RaysAndThickness,
    );
    say(
        c.tolerance.is_some() && !rays_used,
        "tolerance",
        AppliesTo::RaysAndThickness,
    );
    let defaults = Choices::default();
    say(
        c.splat != defaults.splat && m != Method::PointBased,
        "splat",
        AppliesTo::PointBased,
    );
    say(
        c.theta != defaults.theta && m != Method::Hierarchy,
        "theta",
        AppliesTo::Hierarchy,
    );
    if visibility {
        say(
            c.passes.is_some_and(|p| p > 1),
            "passes",
            AppliesTo::DiskPasses,
        );
        say(
            c.emitter_side.is_some(),
            "emitter-side",
            AppliesTo::DiskMethods,
        );
        say(c.grouping.is_some(), "group", AppliesTo::OctreeMethods);
    }
    out
}
