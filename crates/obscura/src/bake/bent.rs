//! Bent normals and thickness beside the AO: the two maps game-asset bakers (xNormal,
//! Substance, Marmoset, Blender) offer next to ambient occlusion.
//!
//! - **Bent normal**: the cosine-weighted mean of a vertex's unoccluded directions, normalized
//!   (Landis, "Production-Ready Global Illumination", SIGGRAPH 2002 course 16; the bent normals
//!   PRMan computes beside occlusion). The ray-traced method averages the directions of the
//!   rays that hit nothing ([`crate::rays::bake_rays_at`]); point-based the micro-buffer's
//!   directions by how uncovered each is ([`crate::pointbased::bake_point_based_at`]); the
//!   disk methods use Bunnell's formulation (GPU Gems 2 ch. 14): `n − Σ F·d̂` over the
//!   emitters, normalized ([`crate::solver::solve_bent`]), approximate as their AO is. A vertex
//!   whose every direction is occluded gets its vertex normal.
//! - **Thickness**: the accessibility of the surface with its normals inverted: rays from
//!   `p − 1e-4·L·n` into the hemisphere about `−n`, with the bake's range, ray count and
//!   sampler ([`bake_thickness`]). Always ray traced: the disk sums and the
//!   point-based hierarchy assume receivers outside the surface, so whatever the bake's method,
//!   thickness uses rays with [`TracerOptions::rays`](super::TracerOptions::rays).
//!
//! Neither changes the AO: the bake with bent normals returns bit-identical accessibility
//! (tests check), and the AO-only paths do not run the bent code (const generics in the
//! tracer and the point-based walk; a separate scalar kernel beside the disk sums).

use super::{
    checked, finished, ray_options, BakeError, BakeOptions, BakeResult, BakeStats, Method,
};
use crate::element::{Baked, Elements, Job};
use crate::mesh::Mesh;
use crate::progress::Progress;

/// How the bent normals of a bake were computed (for reports).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BentStats {
    /// The method they come from (that of the AO).
    #[serde(serialize_with = "as_text")]
    pub method: Method,
    /// Directions each mean is over: the rays per vertex, or the micro-buffer's 256; `None`
    /// for the disk methods (every emitter in range).
    pub samples_per_vertex: Option<u32>,
    /// Rays traced (the ray method; the same rays as the AO's, traced once).
    pub rays_traced: Option<u64>,
    /// Vertices whose every direction is occluded (rays and point-based), whose bent normal is
    /// their vertex normal.
    pub fully_occluded: Option<u64>,
    /// Whether the formulation is approximate (Bunnell's, for the disk methods).
    pub approximate: bool,
}

/// Per-vertex bent normals: unit vectors in the mesh's frame (input order and count; NaN
/// where the AO is NaN), and how they were computed.
#[derive(Clone, Debug)]
pub struct BentNormals {
    pub directions: Vec<[f32; 3]>,
    pub stats: BentStats,
}

/// [`super::bake_with_progress`] and the bent normals of the same bake (same method, options
/// and rays; see the module docs). The accessibility is bit-identical to a bake without them.
pub fn bake_with_bent_normals(
    mesh: &Mesh,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<(BakeResult, BentNormals), BakeError> {
    let b = super::bake_vertices(mesh, options, true, progress)?;
    let (accessibility, directions, stats) = (b.values, b.bent, b.stats);
    let bent = BentStats {
        method: options.kind(),
        // The rays per vertex, or the micro-buffer's directions.
        samples_per_vertex: stats
            .rays
            .map(|_| options.tracer.rays.max(1))
            .or(stats.point_based.map(|p| p.samples as u32)),
        rays_traced: stats.rays.map(|r| r.rays_traced),
        fully_occluded: options
            .kind()
            .sum()
            .is_none()
            .then(|| zeros(&accessibility)),
        approximate: options.kind().sum().is_some(),
    };
    Ok((
        BakeResult {
            accessibility,
            stats,
        },
        BentNormals {
            directions,
            stats: bent,
        },
    ))
}

/// Thickness ([`bake_thickness`]) of `job`'s receivers, in receiver order; ray traced
/// whatever the method (see the module docs).
pub(super) fn thickness(
    job: Job<'_>,
    options: &BakeOptions,
) -> Result<Baked<BakeStats>, BakeError> {
    let as_rays = options.with_method(Method::Rays);
    let range = checked(job.frame, &as_rays)?;
    let inside = job.receivers.with_reversed_normals();
    let o = ray_options(&as_rays, range);
    let b = crate::rays::bake_rays_at(job.with_receivers(&inside), &o, false);
    finished(job.progress)?;
    Ok(b.map_stats(|r| BakeStats::of(job.frame, range).with_rays(r)))
}

/// How a thickness bake went (for reports).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ThicknessStats {
    /// Always `rays` (see the module docs).
    #[serde(serialize_with = "as_text")]
    pub method: Method,
    /// Rays per vertex ([`TracerOptions::rays`](super::TracerOptions::rays)).
    pub rays: u32,
    /// The cutoff in mesh units, or `None` for none (the bake's range).
    pub range: Option<f64>,
    /// Mean thickness over the vertices with a value.
    pub mean: f64,
    #[serde(flatten)]
    pub rays_stats: crate::rays::RayStats,
}

/// Per-vertex thickness (input order and count; NaN where a vertex has no element) and stats.
#[derive(Clone, Debug)]
pub struct Thickness {
    pub values: Vec<f32>,
    pub stats: ThicknessStats,
}

/// Per-vertex thickness of `mesh`: the accessibility of the surface with normals inverted,
/// ray traced whatever `options.method` is, with its range, [`TracerOptions::rays`](super::TracerOptions::rays) and
/// [`TracerOptions::sampler`](super::TracerOptions::sampler) (see the module docs). Errors as a bake's (no elements, a bad
/// range, zero rays).
pub fn bake_thickness(
    mesh: &Mesh,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<Thickness, BakeError> {
    let elements = Elements::from_mesh(mesh);
    let b = thickness(Job::new(mesh, &elements, &elements, progress), options)?;
    let values = elements.scatter(&b.values);
    let known: Vec<f64> = values
        .iter()
        .filter(|v| !v.is_nan())
        .map(|&v| v as f64)
        .collect();
    let mean = known.iter().sum::<f64>() / known.len().max(1) as f64;
    Ok(Thickness {
        values,
        stats: ThicknessStats {
            method: Method::Rays,
            rays: options.tracer.rays.max(1),
            range: b.stats.range,
            mean,
            rays_stats: b.stats.rays.expect("thickness is ray traced"),
        },
    })
}

/// Vertices with accessibility exactly 0.
fn zeros(values: &[f32]) -> u64 {
    values.iter().filter(|&&v| v == 0.0).count() as u64
}

/// A method as its command-line name (as the report's `method` field is).
fn as_text<S: serde::Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(m)
}
