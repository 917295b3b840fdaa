//! Bent normals and thickness beside the AO: the two maps game-asset bakers (xNormal,
//! Substance, Marmoset, Blender) offer next to ambient occlusion.
//!
//! - **Bent normal**: the cosine-weighted mean of a vertex's unoccluded directions, normalized
//!   (Landis, "Production-Ready Global Illumination", SIGGRAPH 2002 course 16; the bent normals
//!   PRMan computes beside occlusion). The ray-traced method averages the directions of the
//!   rays that hit nothing ([`crate::rays::bake_rays_bent`]); point-based the micro-buffer's
//!   directions by how uncovered each is ([`crate::pointbased::bake_point_based_bent`]); the
//!   disk methods use Bunnell's formulation (GPU Gems 2 ch. 14): `n − Σ F·d̂` over the
//!   emitters, normalized ([`crate::solver::solve_bent`]), approximate as their AO is. A vertex
//!   whose every direction is occluded gets its vertex normal.
//! - **Thickness**: the accessibility of the surface with its normals inverted: rays from
//!   `p − 1e-4·L·n` into the hemisphere about `−n`, with the bake's range, ray count and
//!   sampler ([`crate::rays::bake_thickness`]). Always ray traced: the disk sums and the
//!   point-based hierarchy assume receivers outside the surface, so whatever the bake's method,
//!   thickness uses rays with [`BakeOptions::rays`].
//!
//! Neither changes the AO: the bake with bent normals returns bit-identical accessibility
//! (tests check), and the AO-only paths do not run the bent code (const generics in the
//! tracer and the point-based walk; a separate scalar kernel beside the disk sums).

use super::{checked, finished, BakeError, BakeOptions, BakeResult, BakeStats, Method};
use crate::element::Elements;
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::solver;
use std::borrow::Cow;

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
    let elements = Elements::from_mesh(mesh);
    let range = checked(&elements, options)?;
    let mut stats = BakeStats::of(&elements, range);
    let (accessibility, directions, bent) = match options.method {
        Method::Rays => {
            let o = ray_options(options, range);
            let (v, b, rs) = crate::rays::bake_rays_bent(mesh, &o, progress);
            (stats.build_seconds, stats.solve_seconds) = (rs.build_seconds, rs.trace_seconds);
            stats.rays = Some(rs);
            let s = BentStats {
                method: options.method,
                samples_per_vertex: Some(options.rays.max(1)),
                rays_traced: Some(rs.rays_traced),
                fully_occluded: Some(zeros(&v)),
                approximate: false,
            };
            (v, b, s)
        }
        Method::PointBased => {
            let o = crate::pointbased::PointOptions {
                range,
                splat: options.splat,
                ..crate::pointbased::PointOptions::default()
            };
            let (v, b, ps) = crate::pointbased::bake_point_based_bent(mesh, &o, progress);
            (stats.build_seconds, stats.solve_seconds) = (ps.build_seconds, ps.solve_seconds);
            stats.point_based = Some(ps);
            let s = BentStats {
                method: options.method,
                samples_per_vertex: Some(ps.samples as u32),
                rays_traced: None,
                fully_occluded: Some(zeros(&v)),
                approximate: false,
            };
            (v, b, s)
        }
        method => {
            let sum = method.sum().expect("the other methods are disk sums");
            let (v, b, d) =
                solver::solve_bent(Cow::Owned(elements), &options.disk(sum, range), progress);
            stats = stats.with_disk(d);
            let s = BentStats {
                method,
                samples_per_vertex: None,
                rays_traced: None,
                fully_occluded: None,
                approximate: true,
            };
            (v, b, s)
        }
    };
    finished(progress)?;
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

/// What [`bake_receivers_bent_on_mesh`] returns: per receiver the accessibility and the bent
/// normal, and the stats.
pub type ReceiversBent = (Vec<f32>, Vec<[f32; 3]>, BakeStats);

/// [`super::bake_receivers_on_mesh`] with each receiver's bent normal (unit, the frame of
/// `elements`' mesh; receivers in their order), by the bake's method as for vertices. For the
/// texture variants ([`crate::texture::bake_bent_normal_texture`]).
pub fn bake_receivers_bent_on_mesh(
    mesh: &Mesh,
    elements: &Elements,
    receivers: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<ReceiversBent, BakeError> {
    let range = checked(elements, options)?;
    let mut stats = BakeStats::of(elements, range);
    let (values, bent) = match options.method {
        Method::Rays => {
            let o = ray_options(options, range);
            let (v, b, rs) =
                crate::rays::bake_rays_bent_at(mesh, elements, receivers, &o, progress);
            (stats.build_seconds, stats.solve_seconds) = (rs.build_seconds, rs.trace_seconds);
            stats.rays = Some(rs);
            (v, b)
        }
        Method::PointBased => {
            let o = crate::pointbased::PointOptions {
                range,
                splat: options.splat,
                ..crate::pointbased::PointOptions::default()
            };
            let (v, b, ps) = crate::pointbased::bake_point_based_bent_at(
                mesh, elements, receivers, &o, progress,
            );
            (stats.build_seconds, stats.solve_seconds) = (ps.build_seconds, ps.solve_seconds);
            stats.point_based = Some(ps);
            (v, b)
        }
        method => {
            let sum = method.sum().expect("the other methods are disk sums");
            let (v, b, d) = solver::solve_receivers_bent(
                elements,
                receivers,
                &options.disk(sum, range),
                progress,
            );
            stats = stats.with_disk(d);
            (v, b)
        }
    };
    finished(progress)?;
    Ok((values, bent, stats))
}

/// Thickness ([`bake_thickness`]) of arbitrary receivers in the frame of `elements`, in
/// receiver order; ray traced whatever the method. For the texture variant
/// ([`crate::texture::bake_thickness_texture`]).
pub fn bake_thickness_receivers(
    mesh: &Mesh,
    elements: &Elements,
    receivers: &Elements,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<(Vec<f32>, BakeStats), BakeError> {
    let as_rays = BakeOptions {
        method: Method::Rays,
        ..*options
    };
    let range = checked(elements, &as_rays)?;
    let o = ray_options(&as_rays, range);
    let (values, rs) = crate::rays::bake_thickness_at(mesh, elements, receivers, &o, progress);
    finished(progress)?;
    let mut stats = BakeStats::of(elements, range);
    (stats.build_seconds, stats.solve_seconds) = (rs.build_seconds, rs.trace_seconds);
    stats.rays = Some(rs);
    Ok((values, stats))
}

/// How a thickness bake went (for reports).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ThicknessStats {
    /// Always `rays` (see the module docs).
    #[serde(serialize_with = "as_text")]
    pub method: Method,
    /// Rays per vertex ([`BakeOptions::rays`]).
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
/// ray traced whatever `options.method` is, with its range, [`BakeOptions::rays`] and
/// [`BakeOptions::sampler`] (see the module docs). Errors as a bake's (no elements, a bad
/// range, zero rays).
pub fn bake_thickness(
    mesh: &Mesh,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<Thickness, BakeError> {
    let as_rays = BakeOptions {
        method: Method::Rays,
        ..*options
    };
    let elements = Elements::from_mesh(mesh);
    let range = checked(&elements, &as_rays)?;
    let o = ray_options(&as_rays, range);
    let (values, rs) = crate::rays::bake_thickness_at(mesh, &elements, &elements, &o, progress);
    let values = elements.scatter(&values);
    finished(progress)?;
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
            rays: options.rays.max(1),
            range,
            mean,
            rays_stats: rs,
        },
    })
}

fn ray_options(options: &BakeOptions, range: Option<f64>) -> crate::rays::RayOptions {
    crate::rays::RayOptions {
        rays: options.rays,
        range,
        sampler: options.sampler,
        ..crate::rays::RayOptions::default()
    }
}

/// Vertices with accessibility exactly 0.
fn zeros(values: &[f32]) -> u64 {
    values.iter().filter(|&&v| v == 0.0).count() as u64
}

/// A method as its command-line name (as the report's `method` field is).
fn as_text<S: serde::Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(m)
}
