//! Least-squares vertex AO: Kavan, Bargteil and Sloan, *Least Squares Vertex Baking*, EGSR
//! 2011.
//!
//! A renderer draws per-vertex AO interpolated over each triangle, so a coarse mesh whose
//! vertices sit outside a dark band between them draws no band at all. Instead of the value
//! *at* each vertex ([`VertexFit::Sample`], the default), [`VertexFit::LeastSquares`] chooses
//! the vertex values whose barycentric interpolation best matches AO sampled all over the
//! surface:
//!
//! 1. [`stratified_points`]: each triangle of area `a` (normalized: `a / L²`, L the scene
//!    length) is cut into `m²` congruent sub-triangles with `m = max(1, round(√(D·a)))` for a
//!    density of `D` samples per unit of normalized area, and sampled at each sub-triangle's
//!    centroid (one point per stratum, each standing for `a / m²` of area). Auto density:
//!    `max(4 · triangles, 65 536)` samples over the total area.
//! 2. The samples are baked as free receivers with the bake's own method and options
//!    ([`super::bake_receivers_on_mesh`], as texels are), at the barycentric mix of the vertex
//!    normals.
//! 3. [`fit_field`]: minimise `Σₛ wₛ (Σᵢ φᵢ(s) xᵢ − gₛ)² + λ Σ_edges ω (xᵢ − xⱼ)²` over the
//!    vertex values `x` (φ the barycentric hat functions, `wₛ` the sample's area, `gₛ` its AO).
//!    The first term is the paper's (a quadrature of ∫ (f − g)² dA); the second, a graph
//!    Laplacian (every triangle adds ω = ½ to each of its edges, so an interior edge weighs 1,
//!    a border edge ½), determines vertices with little support (e.g. a triangle with one
//!    sample leaves two directions of its three corners free) and is kept small: `λ` is
//!    [`FitOptions::smoothness`] times the mean diagonal of the first term's matrix. The normal
//!    equations `(M + λL) x = b` are symmetric positive definite; they are solved by
//!    Jacobi-preconditioned conjugate gradients ([`super::sparse`]) from `x₀ᵢ` = the weighted
//!    mean of the samples around vertex i.
//! 4. Values are clamped to [0, 1]; a vertex without an element is NaN, as in every bake.
//!
//! A field that is linear over every triangle (an open plane: 1 everywhere) is reproduced
//! exactly. Everything after the receiver bake runs in a fixed order on one thread, so the
//! result is bit-identical for any thread count.

use super::options::named;
use super::sparse::{conjugate_gradients, CgOptions, CgStats, CsrMatrix};
use super::surface::{twice_area, SurfacePoints};
use super::{bake_receivers_on_mesh_with, BakeError, BakeOptions, BakeResult, BakeStats, Quantity};
use crate::element::{Elements, Job};
use crate::mesh::Mesh;
use crate::progress::Progress;
use std::time::Instant;

/// How per-vertex values are obtained.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum VertexFit {
    /// AO evaluated at each vertex (every method's own vertex bake).
    #[default]
    Sample,
    /// AO sampled over the triangles, vertex values fitted to it by least squares.
    LeastSquares,
}

impl VertexFit {
    /// Both, in the order the docs list them.
    pub const ALL: [VertexFit; 2] = [VertexFit::Sample, VertexFit::LeastSquares];

    /// The name `--vertex-fit` takes and the reports write.
    pub fn name(self) -> &'static str {
        match self {
            VertexFit::Sample => "sample",
            VertexFit::LeastSquares => "least-squares",
        }
    }
}

// Parsed from a [`VertexFit::name`] (ASCII case ignored), or `lsq` for least squares.
named!(VertexFit, "vertex fit", "lsq" => VertexFit::LeastSquares);

/// The settings of the least-squares fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Samples per unit of normalized area (area / L²); `None`: auto (see the module docs).
    pub samples_per_area: Option<f64>,
    /// λ of the smoothness term, relative to the mean diagonal of the data term.
    pub smoothness: f64,
    pub cg: CgOptions,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            samples_per_area: None,
            smoothness: 1e-3,
            cg: CgOptions {
                tolerance: 1e-7,
                max_iterations: 5000,
            },
        }
    }
}

/// The most samples a fit places (≈ 100 bytes each while they are baked).
pub const MAX_SAMPLES: u64 = 50_000_000;
/// Auto density: at least this many samples…
const AUTO_MIN_SAMPLES: f64 = 65_536.0;
/// …and on average this many per triangle.
const AUTO_PER_TRIANGLE: f64 = 4.0;

/// What the fit did, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FitStats {
    pub fit: VertexFit,
    /// Surface samples baked.
    pub samples: usize,
    /// The density used: samples per unit of normalized area (area / L²).
    pub samples_per_area: f64,
    pub smoothness: f64,
    /// Vertex values solved for (vertices of triangles with area).
    pub unknowns: usize,
    pub cg_iterations: usize,
    /// ‖b − A x‖ / ‖b‖ of the normal equations at the end.
    pub cg_relative_residual: f64,
    pub cg_converged: bool,
    /// Seconds baking the samples, and assembling and solving the system.
    pub sample_seconds: f64,
    pub fit_seconds: f64,
}

/// Stratified sample points over a mesh's triangles and the area each stands for.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stratified {
    pub points: SurfacePoints,
    /// Normalized area (mesh area / L²) of each point's stratum.
    pub weight: Vec<f64>,
    /// Samples per unit of normalized area used.
    pub samples_per_area: f64,
}

/// The stratified points of step 1 of the module docs, for a mesh of scene length `scale`.
/// Triangles without area get none. Errors: a density that is not positive and finite, or one
/// that would place more than [`MAX_SAMPLES`] points.
pub fn stratified_points(
    mesh: &Mesh,
    scale: f64,
    samples_per_area: Option<f64>,
) -> Result<Stratified, BakeError> {
    let inv = 1.0 / (scale * scale);
    let areas: Vec<f64> = mesh
        .triangles
        .iter()
        .map(|&t| {
            let a = 0.5 * twice_area(mesh, t) * inv;
            if a.is_finite() && a > 0.0 {
                a
            } else {
                0.0
            }
        })
        .collect();
    let total: f64 = areas.iter().sum();
    let with_area = areas.iter().filter(|&&a| a > 0.0).count();
    let density = match samples_per_area {
        Some(d) if d.is_finite() && d > 0.0 => d,
        Some(d) => {
            return Err(BakeError::InvalidOption(format!(
                "samples per area {d} must be a positive number"
            )))
        }
        None if total > 0.0 => (AUTO_PER_TRIANGLE * with_area as f64).max(AUTO_MIN_SAMPLES) / total,
        None => 1.0,
    };
    let side = |a: f64| -> u64 {
        if a > 0.0 {
            ((density * a).sqrt().round() as u64).clamp(1, 1 << 16)
        } else {
            0
        }
    };
    let count: u64 = areas.iter().map(|&a| side(a) * side(a)).sum();
    if count > MAX_SAMPLES {
        return Err(BakeError::InvalidOption(format!(
            "{density} samples per area would place {count} surface samples; at most \
             {MAX_SAMPLES} are baked"
        )));
    }
    let mut s = Stratified {
        samples_per_area: density,
        ..Stratified::default()
    };
    s.points.triangle.reserve_exact(count as usize);
    s.points.weights.reserve_exact(count as usize);
    s.weight.reserve_exact(count as usize);
    for (k, &a) in areas.iter().enumerate() {
        let m = side(a);
        if m == 0 {
            continue;
        }
        let w = a / (m * m) as f64;
        let inv_m = 1.0 / m as f64;
        let mut push = |u: f64, v: f64| {
            s.points.triangle.push(k as u32);
            s.points.weights.push([1.0 - u - v, u, v]);
            s.weight.push(w);
        };
        // Grid cells (i, j) with i + j < m: an upward sub-triangle each, and a downward one
        // where i + j < m − 1; their centroids.
        for i in 0..m {
            for j in 0..m - i {
                push(
                    (i as f64 + 1.0 / 3.0) * inv_m,
                    (j as f64 + 1.0 / 3.0) * inv_m,
                );
                if i + j + 1 < m {
                    push(
                        (i as f64 + 2.0 / 3.0) * inv_m,
                        (j as f64 + 2.0 / 3.0) * inv_m,
                    );
                }
            }
        }
    }
    Ok(s)
}

/// Step 3 of the module docs: the vertex values (one per input vertex, NaN for a vertex of no
/// sampled triangle; not clamped) whose interpolation best fits `values` (one per sample of
/// `samples`), and what the solver did. Samples that are not finite are left out.
pub fn fit_field(
    mesh: &Mesh,
    samples: &Stratified,
    values: &[f32],
    options: &FitOptions,
) -> (Vec<f64>, CgStats, usize) {
    debug_assert_eq!(values.len(), samples.points.len());
    let n = mesh.positions.len();
    // Per triangle: the data term's 3 × 3 block (upper triangle: 00 01 02 11 12 22), in the
    // samples' order, which follows the triangles'.
    let mut blocks: Vec<(u32, [f64; 6])> = Vec::new();
    let mut rhs = vec![0.0f64; n];
    let mut support = vec![0.0f64; n];
    for ((&t, w), (&weight, &g)) in samples
        .points
        .triangle
        .iter()
        .zip(&samples.points.weights)
        .zip(samples.weight.iter().zip(values))
    {
        if !g.is_finite() {
            continue;
        }
        if blocks.last().is_none_or(|b| b.0 != t) {
            blocks.push((t, [0.0; 6]));
        }
        let b = &mut blocks.last_mut().expect("just pushed").1;
        b[0] += weight * w[0] * w[0];
        b[1] += weight * w[0] * w[1];
        b[2] += weight * w[0] * w[2];
        b[3] += weight * w[1] * w[1];
        b[4] += weight * w[1] * w[2];
        b[5] += weight * w[2] * w[2];
        for (c, &v) in mesh.triangles[t as usize].iter().enumerate() {
            rhs[v as usize] += weight * w[c] * g as f64;
            support[v as usize] += weight * w[c];
        }
    }
    // Unknowns: the vertices of sampled triangles, in input order.
    let mut index = vec![u32::MAX; n];
    let mut unknowns = 0usize;
    for (v, &s) in support.iter().enumerate() {
        if s > 0.0 {
            index[v] = unknowns as u32;
            unknowns += 1;
        }
    }
    let diagonal_sum: f64 = blocks.iter().map(|(_, b)| b[0] + b[3] + b[5]).sum();
    let lambda = options.smoothness * diagonal_sum / unknowns.max(1) as f64;
    let mut triplets = Vec::with_capacity(blocks.len() * 21);
    for (t, b) in &blocks {
        let c = mesh.triangles[*t as usize].map(|v| index[v as usize]);
        let full = [[b[0], b[1], b[2]], [b[1], b[3], b[4]], [b[2], b[4], b[5]]];
        for (&ci, row) in c.iter().zip(&full) {
            for (&cj, &v) in c.iter().zip(row) {
                triplets.push((ci, cj, v));
            }
        }
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let h = 0.5 * lambda;
            triplets.push((c[i], c[i], h));
            triplets.push((c[j], c[j], h));
            triplets.push((c[i], c[j], -h));
            triplets.push((c[j], c[i], -h));
        }
    }
    drop(blocks);
    let a = CsrMatrix::from_triplets(unknowns, triplets);
    let mut b = vec![0.0; unknowns];
    let mut x = vec![0.0; unknowns];
    for ((&k, &r), &w) in index.iter().zip(&rhs).zip(&support) {
        if k != u32::MAX {
            b[k as usize] = r;
            x[k as usize] = r / w;
        }
    }
    let stats = conjugate_gradients(&a, &b, &mut x, &options.cg);
    let out = index
        .iter()
        .map(|&k| match k {
            u32::MAX => f64::NAN,
            k => x[k as usize],
        })
        .collect();
    (out, stats, unknowns)
}

/// Bakes `mesh` with `options` and fits the vertex values by least squares (the module docs).
/// The result has one value per input vertex in [0, 1], NaN where a vertex has no element;
/// its stats are the sample bake's (counts summed over its chunks; the fit's time added to
/// the solve time). Progress counts sample evaluations. Errors: the bake's, and a bad density
/// ([`stratified_points`]).
pub fn bake_least_squares(
    mesh: &Mesh,
    options: &BakeOptions,
    fit: &FitOptions,
    progress: Progress<'_>,
) -> Result<(BakeResult, FitStats), BakeError> {
    if !(fit.smoothness.is_finite() && fit.smoothness >= 0.0) {
        return Err(BakeError::InvalidOption(format!(
            "smoothness {} must be a number ≥ 0",
            fit.smoothness
        )));
    }
    let elements = Elements::from_mesh(mesh);
    if elements.is_empty() {
        return Err(BakeError::NoElements);
    }
    let t = Instant::now();
    let samples = stratified_points(mesh, elements.scale, fit.samples_per_area)?;
    let (points, normals) = samples.points.positions_and_normals(mesh);
    let passes_before = options.knobs().passes.saturating_sub(1) as u64;
    let chunks = points.len().div_ceil(super::RECEIVER_CHUNK) as u64;
    let total = chunks * elements.len() as u64 * passes_before + points.len() as u64;
    let mut values = Vec::with_capacity(points.len());
    let mut stats: Option<BakeStats> = None;
    let mut done_before = 0u64;
    // The ray tracer's BVH, built once for every chunk.
    let bvh = std::sync::OnceLock::new();
    for (p, n) in points
        .chunks(super::RECEIVER_CHUNK)
        .zip(normals.chunks(super::RECEIVER_CHUNK))
    {
        let receivers = elements.receivers_at(p, n);
        let share = elements.len() as u64 * passes_before + p.len() as u64;
        let part = crate::progress::Part {
            whole: progress,
            offset: done_before,
            share,
            total,
        };
        let job = Job::new(mesh, &elements, &receivers, &part);
        let (v, s) =
            bake_receivers_on_mesh_with(job, options, Quantity::Ao, Some(&bvh))?.into_pair();
        done_before += share;
        values.extend(v);
        stats = Some(match stats {
            None => s,
            Some(mut acc) => {
                acc.traversal += s.traversal;
                acc.build_seconds += s.build_seconds;
                acc.solve_seconds += s.solve_seconds;
                if let (Some(a), Some(b)) = (&mut acc.rays, s.rays) {
                    a.rays_traced += b.rays_traced;
                    a.receivers_traced += b.receivers_traced;
                    a.max_rays_per_receiver = a.max_rays_per_receiver.max(b.max_rays_per_receiver);
                    a.vertices_skipped_open += b.vertices_skipped_open;
                }
                acc
            }
        });
    }
    drop((points, normals));
    let sample_seconds = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let (x, cg, unknowns) = fit_field(mesh, &samples, &values, fit);
    let mut has_element = vec![false; mesh.positions.len()];
    for &v in &elements.vertex {
        has_element[v as usize] = true;
    }
    let accessibility = x
        .iter()
        .zip(&has_element)
        .map(|(&x, &e)| {
            if e && x.is_finite() {
                x.clamp(0.0, 1.0) as f32
            } else {
                f32::NAN
            }
        })
        .collect();
    let fit_seconds = t.elapsed().as_secs_f64();
    let mut stats = stats.unwrap_or_else(|| BakeStats::of(&elements, None));
    stats.solve_seconds += fit_seconds;
    Ok((
        BakeResult {
            accessibility,
            stats,
        },
        FitStats {
            fit: VertexFit::LeastSquares,
            samples: values.len(),
            samples_per_area: samples.samples_per_area,
            smoothness: fit.smoothness,
            unknowns,
            cg_iterations: cg.iterations,
            cg_relative_residual: cg.relative_residual,
            cg_converged: cg.converged,
            sample_seconds,
            fit_seconds,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{Method, Range};

    #[test]
    fn strata_cover_each_triangle_evenly() {
        let mesh = crate::testing::unit_square_triangles();
        for m in 1..6u64 {
            // Normalized area of each triangle: 0.5 / L² with L = √2.
            let a = 0.25;
            let d = (m * m) as f64 / a;
            let s = stratified_points(&mesh, 2f64.sqrt(), Some(d)).unwrap();
            assert_eq!(s.points.len() as u64, 2 * m * m, "m = {m}");
            let total: f64 = s.weight.iter().sum();
            assert!((total - 0.5).abs() < 1e-12);
            // The centroids of the strata average to the triangle's centroid.
            let mean: Vec<f64> = (0..3)
                .map(|c| {
                    s.points.weights[..(m * m) as usize]
                        .iter()
                        .map(|w| w[c])
                        .sum::<f64>()
                        / (m * m) as f64
                })
                .collect();
            for c in mean {
                assert!((c - 1.0 / 3.0).abs() < 1e-12, "{c}");
            }
        }
        assert!(stratified_points(&mesh, 1.0, Some(0.0)).is_err());
        assert!(stratified_points(&mesh, 1.0, Some(f64::NAN)).is_err());
        assert!(stratified_points(&mesh, 1.0, Some(1e12)).is_err());
        // Auto places at least the floor, and at least one sample on every triangle.
        let auto = stratified_points(&mesh, 2f64.sqrt(), None).unwrap();
        assert!(auto.points.len() as f64 >= AUTO_MIN_SAMPLES * 0.9);
    }

    #[test]
    fn a_linear_field_is_reproduced_exactly() {
        // Values linear in position over a jittered grid: the fit must give them back at the
        // vertices (the smoothness term cannot pull a linear field, whose Laplacian over a
        // regular interior is zero … but not at the border, so keep λ = 0 here).
        let mesh = crate::testing::plane(6, 0.0);
        let s = stratified_points(&mesh, mesh.scene_length(), Some(2000.0)).unwrap();
        let (p, _) = s.points.positions_and_normals(&mesh);
        let g: Vec<f32> = p
            .iter()
            .map(|q| (0.2 + 0.1 * q[0] + 0.05 * q[1]) as f32)
            .collect();
        let options = FitOptions {
            smoothness: 0.0,
            ..FitOptions::default()
        };
        let (x, stats, unknowns) = fit_field(&mesh, &s, &g, &options);
        assert!(stats.converged, "{stats:?}");
        assert_eq!(unknowns, mesh.positions.len());
        for (v, q) in x.iter().zip(&mesh.positions) {
            let want = 0.2 + 0.1 * q[0] + 0.05 * q[1];
            assert!((v - want).abs() < 1e-5, "{v} vs {want}");
        }
    }

    #[test]
    fn an_open_plane_fits_to_exactly_one_for_every_method_and_thread_count() {
        let mesh = crate::testing::plane(5, 0.0);
        for method in [Method::Octree, Method::Rays, Method::PointBased] {
            let options = BakeOptions {
                range: Range::Infinite,
                ..BakeOptions::default().with_method(method)
            };
            let fit = FitOptions {
                samples_per_area: Some(200.0),
                ..FitOptions::default()
            };
            let one = crate::testing::on_threads(1, || {
                bake_least_squares(&mesh, &options, &fit, &|_, _| {}).unwrap()
            });
            let two = crate::testing::on_threads(2, || {
                bake_least_squares(&mesh, &options, &fit, &|_, _| {}).unwrap()
            });
            assert!(
                one.0.accessibility.iter().all(|&a| a == 1.0),
                "{method}: {:?}",
                one.0.accessibility
            );
            assert_eq!(
                crate::testing::bits(&one.0.accessibility),
                crate::testing::bits(&two.0.accessibility)
            );
            assert!(one.1.samples >= mesh.triangles.len());
        }
    }

    #[test]
    fn least_squares_sees_the_dark_band_that_vertex_samples_miss() {
        // A ground of two big triangles over [-1, 1]² and a wall of two more standing on it
        // along y = 0: the contact shadow at the wall's foot lies between the ground's
        // corners, which are all far from it, so their values interpolate to a field that is
        // far too open there.
        let wall = Mesh::from_polygons(
            vec![
                [-1.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 0.0, 0.6],
                [-1.0, 0.0, 0.6],
            ],
            [vec![0u32, 1, 2, 3]],
        );
        let mesh = crate::testing::merge(&crate::testing::plane(1, 0.0), &wall);
        let options = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default().with_method(Method::Rays)
        }
        .with_tracer(|t| {
            t.rays = 256;
        });
        let sample = crate::bake::bake(&mesh, &options).unwrap().accessibility;
        let fit = FitOptions {
            samples_per_area: Some(20_000.0),
            ..FitOptions::default()
        };
        let (fitted, stats) = bake_least_squares(&mesh, &options, &fit, &|_, _| {}).unwrap();
        assert!(stats.cg_converged, "{stats:?}");
        let judge = crate::bake::surface::SurfaceErrorOptions {
            points: 3000,
            rays: 512,
            ..Default::default()
        };
        let errors = crate::bake::surface::surface_error(
            &mesh,
            &[&sample, &fitted.accessibility],
            Range::Infinite,
            &judge,
            &|_, _| {},
        )
        .unwrap();
        let (plain, lsq) = (errors[0].rmse, errors[1].rmse);
        // The fit minimizes this very error (up to sampling noise and the small smoothness
        // term), so it must be clearly lower, not just a little.
        assert!(lsq < 0.8 * plain, "least squares {lsq} vs sample {plain}");
        // The ground's corners come out darker than sampled there: they carry the band.
        for (v, (f, s)) in fitted.accessibility.iter().zip(&sample).take(4).enumerate() {
            assert!(f < s, "vertex {v}: {f} vs {s}");
        }
    }
}
