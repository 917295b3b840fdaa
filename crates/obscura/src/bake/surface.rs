//! AO at points on the surface between the vertices: where the points go (stratified over each
//! triangle for the least-squares fit, [`super::fit`]; area-weighted at random for judging a
//! per-vertex field), the field that a renderer draws from per-vertex values (barycentric
//! interpolation), and the error of that field against AO ray-traced at the points.
//!
//! This is the measurement of Kavan, Bargteil and Sloan, *Least Squares Vertex Baking* (EGSR
//! 2011): per-vertex AO is seen through interpolation, so it is judged over the surface, not
//! at the vertices it was computed at.

use super::{bake_receivers_on_mesh, BakeError, BakeOptions, Quantity, Sampler};
use crate::bake::compare::{compare, Comparison};
use crate::element::{Elements, Job};
use crate::math::{cross, length, sub};
use crate::mesh::normals::{surface_point, vertex_normals};
use crate::mesh::Mesh;
use crate::progress::Progress;

/// Points on a mesh's triangles: triangle `triangle[k]` (an index into `mesh.triangles`) at
/// barycentric weights `weights[k]` (of its corners 0, 1, 2; they sum to 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfacePoints {
    pub triangle: Vec<u32>,
    pub weights: Vec<[f64; 3]>,
}

impl SurfacePoints {
    pub fn len(&self) -> usize {
        self.triangle.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangle.is_empty()
    }

    /// The positions and shading normals of the points (as texels get theirs: the barycentric
    /// mix of the vertex normals, see [`crate::texture`]), in mesh units.
    pub fn positions_and_normals(&self, mesh: &Mesh) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let normals = vertex_normals(&mesh.positions, &mesh.triangles);
        self.triangle
            .iter()
            .zip(&self.weights)
            .map(|(&t, &w)| surface_point(&mesh.positions, &normals, mesh.triangles[t as usize], w))
            .unzip()
    }

    /// The per-vertex field `values` (one per input vertex) interpolated at the points:
    /// Σ wᵢ·valueᵢ over the triangle's corners; NaN where a corner is NaN.
    pub fn interpolate(&self, mesh: &Mesh, values: &[f32]) -> Vec<f32> {
        self.triangle
            .iter()
            .zip(&self.weights)
            .map(|(&t, w)| {
                let c = mesh.triangles[t as usize].map(|v| values[v as usize] as f64);
                (w[0] * c[0] + w[1] * c[1] + w[2] * c[2]) as f32
            })
            .collect()
    }
}

/// Twice the area of triangle `t` (mesh units²).
pub(crate) fn twice_area(mesh: &Mesh, t: [u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
    length(cross(sub(b, a), sub(c, a)))
}

/// SplitMix64 (Steele, Lea, Flood 2014): a fixed-seed stream of uniform numbers in [0, 1).
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `count` points uniformly distributed over the surface by area (a triangle is chosen with
/// probability proportional to its area, then a uniform point on it: Turk, *Generating random
/// points in triangles*, Graphics Gems 1990), from `seed`: the same seed gives the same
/// points on every machine. Empty when the mesh has no area.
pub fn random_points(mesh: &Mesh, count: usize, seed: u64) -> SurfacePoints {
    let mut cumulative = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0f64;
    for &t in &mesh.triangles {
        let a = twice_area(mesh, t);
        total += if a.is_finite() { a } else { 0.0 };
        cumulative.push(total);
    }
    let mut points = SurfacePoints::default();
    if !(total > 0.0 && total.is_finite()) {
        return points;
    }
    let mut rng = SplitMix(seed);
    for _ in 0..count {
        let target = rng.next_f64() * total;
        // The first triangle whose cumulative area exceeds the target (never a zero-area one).
        let k = cumulative
            .partition_point(|&c| c <= target)
            .min(cumulative.len() - 1);
        let (r1, r2) = (rng.next_f64().sqrt(), rng.next_f64());
        points.triangle.push(k as u32);
        points.weights.push([1.0 - r1, r1 * (1.0 - r2), r1 * r2]);
    }
    points
}

/// How [`surface_error`] judges per-vertex fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceErrorOptions {
    /// Random surface points ([`random_points`]).
    pub points: usize,
    pub seed: u64,
    /// Rays per point of the reference (Hammersley, cosine-weighted), at the bake's range.
    pub rays: u32,
}

impl Default for SurfaceErrorOptions {
    fn default() -> Self {
        SurfaceErrorOptions {
            points: 20_000,
            // Not the fit's: its points are stratified, not random, but a different seed
            // from anything else in the crate keeps the judge independent.
            seed: 0x005e_ed0f_5afe,
            rays: 1024,
        }
    }
}

/// The reference AO at `points`: rays (Hammersley, `rays` per point) against the whole mesh
/// at `options`' range, from each point's shading normal.
pub fn reference_at(
    mesh: &Mesh,
    points: &SurfacePoints,
    range: super::Range,
    rays: u32,
    progress: Progress<'_>,
) -> Result<Vec<f32>, BakeError> {
    let options = BakeOptions {
        method: super::MethodOptions::Rays,
        tracer: super::TracerOptions {
            rays,
            sampler: Sampler::Hammersley,
            tolerance: None,
        },
        range,
    };
    let elements = Elements::from_mesh(mesh);
    let (p, n) = points.positions_and_normals(mesh);
    let receivers = elements.receivers_at(&p, &n);
    let job = Job::new(mesh, &elements, &receivers, progress);
    bake_receivers_on_mesh(job, &options, Quantity::Ao).map(|b| b.values)
}

/// The error of each per-vertex field in `fields` (one value per input vertex of `mesh`),
/// interpolated over the triangles, against ray-traced AO at random surface points (see
/// [`SurfaceErrorOptions`]; range `range`): one [`Comparison`] per field, the reference the
/// truth. Points on a triangle with a NaN corner are left out (counted as NaN candidates).
pub fn surface_error(
    mesh: &Mesh,
    fields: &[&[f32]],
    range: super::Range,
    options: &SurfaceErrorOptions,
    progress: Progress<'_>,
) -> Result<Vec<Comparison>, BakeError> {
    for f in fields {
        if f.len() != mesh.positions.len() {
            return Err(BakeError::InvalidOption(format!(
                "{} values for a mesh of {} vertices",
                f.len(),
                mesh.positions.len()
            )));
        }
    }
    let points = random_points(mesh, options.points, options.seed);
    if points.is_empty() {
        return Err(BakeError::NoElements);
    }
    let truth = reference_at(mesh, &points, range, options.rays, progress)?;
    Ok(fields
        .iter()
        .map(|f| {
            compare(&truth, &points.interpolate(mesh, f)).expect("one value per surface point")
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_points_are_spread_by_area_and_reproducible() {
        // Two triangles, the second with 6x the first's area (and a degenerate one, dropped).
        let mesh = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [3.0, 0.0, 0.0],
                [0.0, 3.0, 0.0],
                [5.0, 5.0, 0.0],
            ],
            [vec![0u32, 1, 2], vec![1, 3, 4], vec![2, 2, 5]],
        );
        let p = random_points(&mesh, 4000, 1);
        assert_eq!(p, random_points(&mesh, 4000, 1));
        assert_ne!(p, random_points(&mesh, 4000, 2));
        let second = p.triangle.iter().filter(|&&t| t == 1).count() as f64 / 4000.0;
        // Areas 0.5 and 3: 6/7 of the points on the second.
        assert!((second - 6.0 / 7.0).abs() < 0.02, "{second}");
        assert!(p
            .weights
            .iter()
            .all(|w| w.iter().all(|&x| (0.0..=1.0).contains(&x))
                && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12));
        // A linear field is interpolated exactly: value = x at every point.
        let x: Vec<f32> = mesh.positions.iter().map(|p| p[0] as f32).collect();
        let (pos, _) = p.positions_and_normals(&mesh);
        for (v, q) in p.interpolate(&mesh, &x).iter().zip(&pos) {
            assert!((*v as f64 - q[0]).abs() < 1e-6);
        }
    }
}
