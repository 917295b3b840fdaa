//! Transfer baking ("high → low"): the AO of a detailed mesh (HIGH), stored on a coarse one
//! (LOW) that approximates it, per LOW vertex or per texel of LOW's UV layout.
//!
//! The method of xNormal, Substance and Marmoset's bakers ("ray casting within a cage"; e.g.
//! Cignoni, Montani, Rocchini, Scopigno, "A general method for preserving attribute values on
//! simplified meshes", IEEE Visualization 1998, for the correspondence, and Sander et al.,
//! "Texture Mapping Progressive Meshes", SIGGRAPH 2001):
//! 1. every LOW sample (a vertex, or a texel's surface point) casts a segment along LOW's
//!    interpolated normal, in both directions, up to the cage distance; the hit on HIGH nearest
//!    to the sample is its HIGH point (two-sided triangles, so HIGH may lie inside or outside);
//! 2. a sample whose segment hits nothing takes the closest point of HIGH instead (a
//!    *fallback*, counted);
//! 3. a sample that lies exactly on a HIGH vertex (same coordinates bit for bit, as the vertices
//!    a decimation keeps) is that vertex: distance 0 is the nearest any hit can be. It is
//!    evaluated as HIGH's own vertex element, so its value equals HIGH's direct bake bit for
//!    bit (where several HIGH vertices share the position, the one whose normal is nearest the
//!    sample's, then the lowest index);
//! 4. AO is evaluated at the HIGH points with the bake's method, HIGH as the occluding scene,
//!    with HIGH's interpolated vertex normal there (its face normal where that is zero), as
//!    free receivers ([`super::bake_receivers_on_mesh`]).
//!
//! The HIGH triangles are searched through the ray tracer's BVH (`crate::bvh`, built in
//! HIGH's normalized frame); candidates are decided exactly in f64 on HIGH's own positions.

use super::{BakeError, BakeOptions, BakeStats, Quantity};
use crate::bvh::{BuildOptions, Bvh, Ray};
use crate::element::{Element, Elements, Job};
use crate::math::{cross, dot, length, sub};
use crate::mesh::normals::vertex_normals;
use crate::mesh::Mesh;
use crate::progress::Progress;
use std::collections::HashMap;

/// `--cage auto`: this fraction of LOW's scene length L (its bounding-box diagonal).
pub const AUTO_CAGE_FRACTION: f64 = 0.02;

/// How far from LOW the HIGH surface is looked for.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Cage {
    /// [`AUTO_CAGE_FRACTION`] of LOW's scene length.
    #[default]
    Auto,
    /// A distance in mesh units (> 0).
    Distance(f64),
}

impl Cage {
    /// The distance for a LOW mesh of scene length `low_length`.
    pub fn distance(self, low_length: f64) -> f64 {
        match self {
            Cage::Auto => AUTO_CAGE_FRACTION * low_length,
            Cage::Distance(d) => d,
        }
    }
}

/// How the samples found HIGH.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransferCounts {
    /// Samples mapped (LOW vertices with a normal, or baked texels).
    pub samples: usize,
    /// Samples exactly on a HIGH vertex.
    pub on_high_vertices: usize,
    /// Samples whose segment hit HIGH within the cage.
    pub hits: usize,
    /// Samples whose segment missed: they took HIGH's closest point.
    pub fallbacks: usize,
}

crate::counts::add_fields!(TransferCounts {
    samples,
    on_high_vertices,
    hits,
    fallbacks,
});

/// HIGH, prepared for mapping samples onto it.
pub struct Transfer<'a> {
    pub high: &'a Mesh,
    /// HIGH's vertex elements: the emitters, and the frame of every receiver.
    pub elements: Elements,
    bvh: Bvh,
    normals: Vec<[f64; 3]>,
    /// Element index of each HIGH vertex (`u32::MAX`: none).
    element_of: Vec<u32>,
    /// HIGH vertices by the bits of their position.
    at: HashMap<[u64; 3], Vec<u32>>,
    /// The cage distance in mesh units.
    pub cage: f64,
}

impl<'a> Transfer<'a> {
    /// Prepares HIGH for a cage of `cage` mesh units. Errors: HIGH has no elements, or the cage
    /// is not a positive finite distance.
    pub fn new(high: &'a Mesh, cage: f64) -> Result<Transfer<'a>, BakeError> {
        if !(cage > 0.0 && cage.is_finite()) {
            return Err(BakeError::InvalidOption(format!(
                "the cage distance {cage} must be a positive distance"
            )));
        }
        let elements = Elements::from_mesh(high);
        if elements.is_empty() {
            return Err(BakeError::NoElements);
        }
        let bvh = Bvh::build(
            &elements.normalized_triangles(high),
            &BuildOptions::default(),
        );
        let mut element_of = vec![u32::MAX; high.positions.len()];
        for (k, &v) in elements.vertex.iter().enumerate() {
            element_of[v as usize] = k as u32;
        }
        let mut at: HashMap<[u64; 3], Vec<u32>> = HashMap::new();
        for (v, p) in high.positions.iter().enumerate() {
            if element_of[v] != u32::MAX {
                at.entry(p.map(f64::to_bits)).or_default().push(v as u32);
            }
        }
        Ok(Transfer {
            normals: vertex_normals(&high.positions, &high.triangles),
            high,
            elements,
            bvh,
            element_of,
            at,
            cage,
        })
    }

    /// The receivers on HIGH (in [`Transfer::elements`]' frame) of LOW samples at `points` with
    /// LOW normals `normals` (any length; a zero normal casts no segment and falls back to the
    /// closest point), in their order; and how they were found. `ids[k]` is receiver `k`'s
    /// `vertex` (the ray tracer seeds its directions from it) unless it is a HIGH vertex.
    pub fn receivers(
        &self,
        points: &[[f64; 3]],
        normals: &[[f64; 3]],
        ids: &[u32],
    ) -> (Elements, TransferCounts) {
        debug_assert!(points.len() == normals.len() && points.len() == ids.len());
        let mut r = Elements {
            center: self.elements.center,
            scale: self.elements.scale,
            vertex_count: points.len(),
            ..Elements::default()
        };
        let mut counts = TransferCounts {
            samples: points.len(),
            ..TransferCounts::default()
        };
        let inv = 1.0 / self.elements.scale;
        let frame = |p: [f64; 3]| -> [f32; 3] {
            std::array::from_fn(|a| ((p[a] - self.elements.center[a]) * inv) as f32)
        };
        for k in 0..points.len() {
            let (p, n) = (points[k], normals[k]);
            if let Some(v) = self.vertex_at(p, n) {
                counts.on_high_vertices += 1;
                r.push(self.elements.get(self.element_of[v as usize] as usize), v);
                continue;
            }
            let (point, normal) = match self.hit(p, n) {
                Some(found) => {
                    counts.hits += 1;
                    found
                }
                None => {
                    counts.fallbacks += 1;
                    self.closest(p)
                }
            };
            let len = length(normal);
            let normal = if len > 0.0 && len.is_finite() {
                normal.map(|c| (c / len) as f32)
            } else {
                [0.0; 3]
            };
            r.push(
                Element {
                    position: frame(point),
                    normal,
                    area: 0.0,
                },
                ids[k],
            );
        }
        (r, counts)
    }

    /// Receivers at HIGH's closest points to `points` (no segments cast), with HIGH's normal
    /// there and `vertex` = `ids[k]`: the direct evaluation of HIGH "at the same surface
    /// points", to compare a transfer with.
    pub fn closest_receivers(&self, points: &[[f64; 3]], ids: &[u32]) -> Elements {
        let normals: Vec<[f64; 3]>;
        let found: Vec<[f64; 3]>;
        (found, normals) = points.iter().map(|&p| self.closest(p)).unzip();
        let mut r = self.elements.receivers_at(&found, &normals);
        r.vertex = ids.to_vec();
        r
    }

    /// The HIGH vertex exactly at `p` (see the module docs), if any.
    fn vertex_at(&self, p: [f64; 3], n: [f64; 3]) -> Option<u32> {
        let candidates = self.at.get(&p.map(f64::to_bits))?;
        let mut best: Option<(f64, u32)> = None;
        for &v in candidates {
            let d = dot(self.normals[v as usize], n);
            let d = if d.is_finite() { d } else { f64::NEG_INFINITY };
            if best.is_none_or(|(bd, _)| d > bd) {
                best = Some((d, v));
            }
        }
        best.map(|(_, v)| v)
    }

    /// The corners of HIGH's triangle `t` (mesh units).
    fn corners(&self, t: u32) -> [[f64; 3]; 3] {
        self.high.triangles[t as usize].map(|v| self.high.positions[v as usize])
    }

    /// The point of HIGH triangle `t` at barycentric `(1 − u − v, u, v)` and the interpolated
    /// vertex normal there (the face normal where that is zero).
    fn surface(&self, t: u32, u: f64, v: f64) -> ([f64; 3], [f64; 3]) {
        let tri = self.high.triangles[t as usize];
        let [a, b, c] = self.corners(t);
        let w = [1.0 - u - v, u, v];
        let point = std::array::from_fn(|i| w[0] * a[i] + w[1] * b[i] + w[2] * c[i]);
        let face = cross(sub(b, a), sub(c, a));
        let n = tri.map(|i| {
            let n = self.normals[i as usize];
            if n == [0.0; 3] {
                face
            } else {
                n
            }
        });
        let mut normal: [f64; 3] =
            std::array::from_fn(|i| w[0] * n[0][i] + w[1] * n[1][i] + w[2] * n[2][i]);
        if length(normal) == 0.0 {
            normal = face;
        }
        (point, normal)
    }

    /// The nearest HIGH hit of the segments from `p` along `±n` within the cage.
    fn hit(&self, p: [f64; 3], n: [f64; 3]) -> Option<([f64; 3], [f64; 3])> {
        let len = length(n);
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let d = n.map(|c| c / len);
        let inv = 1.0 / self.elements.scale;
        let origin: [f32; 3] =
            std::array::from_fn(|a| ((p[a] - self.elements.center[a]) * inv) as f32);
        // Segments in the frame: direction unit length, so t is in frame units.
        let tmax = (self.cage * inv) as f32;
        let mut best: Option<(f64, u32, f64, f64)> = None;
        for sign in [1.0, -1.0] {
            let dir = d.map(|c| c * sign);
            let ray = Ray {
                origin,
                dir: dir.map(|c| c as f32),
                tmax,
            };
            let found = self.bvh.nearest_hit(&ray, |t| {
                let h = moller_trumbore(self.corners(t), p, dir)?;
                let t_frame = h.0 * inv;
                (t_frame <= tmax as f64 * (1.0 + 1e-9) && h.0 <= self.cage).then_some(t_frame)
            });
            if let Some((t, _)) = found {
                // The winner's exact hit again (deterministic: the value the walk accepted).
                let (th, u, v) = moller_trumbore(self.corners(t), p, dir)
                    .expect("the nearest hit was found by this test");
                if best.is_none_or(|(bt, bi, _, _)| th < bt || (th == bt && t < bi)) {
                    best = Some((th, t, u, v));
                }
            }
        }
        best.map(|(_, t, u, v)| self.surface(t, u, v))
    }

    /// HIGH's closest point to `p` and the normal there.
    fn closest(&self, p: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let inv = 1.0 / self.elements.scale;
        let origin: [f32; 3] =
            std::array::from_fn(|a| ((p[a] - self.elements.center[a]) * inv) as f32);
        let found = self.bvh.closest_triangle(origin, |t| {
            let [a, b, c] = self.corners(t);
            let q = crate::bvh::traverse::closest_point_on_triangle(p, a, b, c);
            let d = sub(q, p);
            dot(d, d) * inv * inv
        });
        let Some((t, _)) = found else {
            return (p, [0.0; 3]);
        };
        let [a, b, c] = self.corners(t);
        let q = crate::bvh::traverse::closest_point_on_triangle(p, a, b, c);
        let (u, v) = barycentric(q, a, b, c);
        self.surface(t, u, v)
    }
}

/// Two-sided Möller–Trumbore in f64: `(t, u, v)` of the hit of `o + t·d`, `t ≥ 0`.
fn moller_trumbore(tri: [[f64; 3]; 3], o: [f64; 3], d: [f64; 3]) -> Option<(f64, f64, f64)> {
    let [a, b, c] = tri;
    let (e1, e2) = (sub(b, a), sub(c, a));
    let p = cross(d, e2);
    let det = dot(e1, p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let s = sub(o, a);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let v = dot(d, q) / det;
    let t = dot(e2, q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t >= 0.0).then_some((t, u, v))
}

/// Barycentric `(u, v)` of a point `q` of triangle `abc` (weights of `b` and `c`).
fn barycentric(q: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> (f64, f64) {
    let (e1, e2, s) = (sub(b, a), sub(c, a), sub(q, a));
    let (d11, d12, d22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
    let (s1, s2) = (dot(s, e1), dot(s, e2));
    let det = d11 * d22 - d12 * d12;
    if det.is_nan() || det <= 0.0 {
        return (0.0, 0.0);
    }
    let u = ((d22 * s1 - d12 * s2) / det).clamp(0.0, 1.0);
    let v = ((d11 * s2 - d12 * s1) / det).clamp(0.0, 1.0 - u);
    (u, v)
}

/// Options of a transfer bake.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransferOptions {
    pub cage: Cage,
}

/// The result of [`bake_transfer`]: one value per LOW vertex.
#[derive(Clone, Debug)]
pub struct TransferResult {
    /// Per LOW vertex, input order and count; NaN where LOW has no element.
    pub accessibility: Vec<f32>,
    pub stats: BakeStats,
    pub counts: TransferCounts,
    /// The cage distance used, in mesh units.
    pub cage: f64,
}

/// Bakes HIGH's AO onto LOW's vertices (see the module docs): each LOW vertex with an element
/// is mapped onto HIGH along its vertex normal and evaluated there with `options`. The range
/// (`L/12` …) is HIGH's: HIGH is the scene. Errors: either mesh without elements, a bad cage
/// or the bake's own errors.
pub fn bake_transfer(
    low: &Mesh,
    high: &Mesh,
    options: &BakeOptions,
    transfer: &TransferOptions,
    progress: Progress<'_>,
) -> Result<TransferResult, BakeError> {
    let t = Transfer::new(high, transfer.cage.distance(low.scene_length()))?;
    bake_transfer_with(low, &t, options, progress)
}

/// [`bake_transfer`] onto a prepared HIGH (so that a vertex and a texture bake share it).
pub fn bake_transfer_with(
    low: &Mesh,
    t: &Transfer<'_>,
    options: &BakeOptions,
    progress: Progress<'_>,
) -> Result<TransferResult, BakeError> {
    let low_elements = Elements::from_mesh(low);
    if low_elements.is_empty() {
        return Err(BakeError::NoElements);
    }
    let (high, cage) = (t.high, t.cage);
    let normals = vertex_normals(&low.positions, &low.triangles);
    let vertices = &low_elements.vertex;
    let points: Vec<[f64; 3]> = vertices
        .iter()
        .map(|&v| low.positions[v as usize])
        .collect();
    let ns: Vec<[f64; 3]> = vertices.iter().map(|&v| normals[v as usize]).collect();
    let (receivers, counts) = t.receivers(&points, &ns, vertices);
    let job = Job::new(high, &t.elements, &receivers, progress);
    let (values, stats) = super::bake_receivers_on_mesh(job, options, Quantity::Ao)?.into_pair();
    let accessibility = low_elements.scatter(&values);
    Ok(TransferResult {
        accessibility,
        stats,
        counts,
        cage,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{bake, Method, Range};
    use crate::testing::{bits, merge, plane};

    fn methods() -> [BakeOptions; 3] {
        [
            BakeOptions::default(),
            BakeOptions::default().with_method(Method::PointBased),
            BakeOptions::default().with_method(Method::Octree),
        ]
    }

    /// A floor with a box on it: enough occlusion to tell points apart.
    fn scene() -> Mesh {
        let mut m = plane(8, 0.0);
        let cube = crate::testing::uv_sphere(0.3, 6, 12, false);
        let mut lifted = cube.clone();
        for p in &mut lifted.positions {
            p[2] += 0.35;
        }
        m = merge(&m, &lifted);
        m
    }

    #[test]
    fn a_mesh_transferred_onto_itself_is_its_direct_bake_bit_for_bit() {
        let m = scene();
        for o in methods() {
            let direct = bake(&m, &o).unwrap().accessibility;
            let t = bake_transfer(&m, &m, &o, &TransferOptions::default(), &|_, _| {}).unwrap();
            assert_eq!(bits(&t.accessibility), bits(&direct), "{}", o.method);
            assert_eq!(t.counts.on_high_vertices, t.counts.samples);
        }
    }

    /// LOW: the floor lifted by δ (inside the cage). Each LOW vertex's segment down hits the
    /// floor at its own (x, y): the values are free receivers there, facing up.
    #[test]
    fn samples_off_the_surface_take_the_nearest_hit_along_their_normal() {
        let high = scene();
        let delta = 0.0078125; // 2^-7: exact in binary
        let low = plane(8, delta);
        let o = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default()
        };
        let tr = TransferOptions {
            cage: Cage::Distance(0.05),
        };
        let t = bake_transfer(&low, &high, &o, &tr, &|_, _| {}).unwrap();
        assert_eq!(t.counts.hits, low.positions.len());
        assert_eq!(t.counts.fallbacks, 0);
        let e = Elements::from_mesh(&high);
        let points: Vec<[f64; 3]> = low.positions.iter().map(|p| [p[0], p[1], 0.0]).collect();
        let mut r = e.receivers_at(&points, &vec![[0.0, 0.0, 1.0]; points.len()]);
        r.vertex = (0..points.len() as u32).collect();
        let job = Job::new(&high, &e, &r, &|_, _| {});
        let free = crate::bake::bake_receivers_on_mesh(job, &o, Quantity::Ao)
            .unwrap()
            .values;
        assert_eq!(bits(&t.accessibility), bits(&free));
        // The box's shadow is there: the floor under it is occluded.
        assert!(t.accessibility.iter().any(|&a| a < 0.8));
    }

    #[test]
    fn beyond_the_cage_samples_fall_back_to_the_closest_point() {
        let high = plane(4, 0.0);
        let low = plane(4, 0.5);
        let tr = TransferOptions {
            cage: Cage::Distance(0.1),
        };
        let t = bake_transfer(&low, &high, &BakeOptions::default(), &tr, &|_, _| {}).unwrap();
        assert_eq!(t.counts.fallbacks, low.positions.len());
        // A lone plane is open everywhere.
        assert!(t.accessibility.iter().all(|&a| a == 1.0));
        let bad = TransferOptions {
            cage: Cage::Distance(0.0),
        };
        assert!(matches!(
            bake_transfer(&low, &high, &BakeOptions::default(), &bad, &|_, _| {}),
            Err(BakeError::InvalidOption(_))
        ));
    }

    #[test]
    fn the_auto_cage_is_a_fiftieth_of_lows_scene_length() {
        let low = plane(2, 0.0);
        let t = bake_transfer(
            &low,
            &low,
            &BakeOptions::default(),
            &TransferOptions::default(),
            &|_, _| {},
        )
        .unwrap();
        assert_eq!(t.cage, 0.02 * low.scene_length());
    }
}
