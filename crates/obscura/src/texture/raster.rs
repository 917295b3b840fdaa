//! UV-space rasterization with conservative coverage: which texels the UV triangles cover, and
//! where on its triangle each covered texel samples the surface.
//!
//! Texel `(x, y)` of a `W × H` texture is the square `[x, x+1] × [y, y+1]` in texel space, in
//! which UV `(u, v)` lies at `(u·W, v·H)`; its centre is `(x + ½, y + ½)`.
//!
//! - Coverage is conservative: a texel is covered by a triangle when the two overlap with
//!   positive area. The test is the separating-axis theorem on the square's two axes and the
//!   triangle's three edge normals (Akenine-Möller, "Fast 3D Triangle-Box Overlap Testing",
//!   2001, reduced to 2D). Touching along a border only is not an overlap.
//! - The sample point is the texel centre when the centre lies in the triangle (borders
//!   included), else the point of the triangle closest to the centre (Ericson, *Real-Time
//!   Collision Detection*, §5.1.5). So texels that an island border cuts still sample the
//!   island's own surface instead of waiting for dilation, as lightmap bakers do.
//! - Several triangles may claim one texel: conservatively, neighbours across a shared edge
//!   both do, and overlapping UV islands do. The claim whose sample lies nearest the centre wins
//!   (0 for a centre inside), ties going to the earlier triangle: a centre inside some triangle
//!   always samples a triangle that contains it, and the result is deterministic.
//! - Texels outside the texture are not stored. Clamped, parts of the layout outside
//!   `[0, 1]²` are not baked; [`rasterize_wrapped`] first maps each triangle onto the texture
//!   as a wrapping sampler shows it (`texture::wrap`). Triangles with a non-finite UV or zero
//!   UV area cover nothing and are counted.
//! - Texel centres strictly inside two different triangles are counted as overlaps, and the
//!   triangles other than the texel's own sample that hold the centre strictly inside are
//!   listed with their samples ([`Coverage::shared`]), so that a bake can give the texel a
//!   value of all the surfaces that share it. The work stays one pass over each triangle's
//!   texels: the first triangle to hold a centre owns it (`interior`), and only texels
//!   where a second one arrives are recorded.

use super::wrap::{wrapped_copies, Wrap};
use crate::mesh::uv::UvTriangle;

/// The triangle id of a texel that no triangle covers.
pub const NO_TRIANGLE: u32 = u32::MAX;

/// Per texel of a `width × height` texture (row-major, top row first): its sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Coverage {
    pub width: u32,
    pub height: u32,
    /// Index into the triangle list, or [`NO_TRIANGLE`].
    pub triangle: Vec<u32>,
    /// Barycentric weights of the sample point for the triangle's 2nd and 3rd corner (the 1st
    /// weighs `1 − b[0] − b[1]`).
    pub bary: Vec<[f32; 2]>,
    /// Distance in texels from the texel centre to the sample point: 0 when the centre is in
    /// the triangle, infinite where nothing covers the texel.
    pub distance: Vec<f32>,
    /// Triangles skipped for a non-finite UV or zero UV area.
    pub degenerate_triangles: usize,
    /// Texels whose centre lies strictly inside two different triangles: overlapping UV
    /// islands (after wrapping), whose texels can hold only one of their surfaces' values.
    pub overlapping_texels: usize,
    /// For the overlapping texels: the further triangles whose interior holds the texel's
    /// centre (each other than [`Coverage::triangle`], once per texel), in texel order.
    pub shared: Vec<Shared>,
}

/// A further surface sample of an overlapping texel (see [`Coverage::shared`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shared {
    /// Row-major texel index.
    pub texel: u32,
    /// Index into the triangle list.
    pub triangle: u32,
    /// Barycentric weights of the texel centre for the triangle's 2nd and 3rd corner.
    pub bary: [f32; 2],
}

/// Rasterizes `triangles` into a `width × height` texture (see the module docs), as they
/// are: parts outside `[0, 1]²` are not baked (a clamping sampler).
#[cfg(test)]
pub fn rasterize(triangles: &[UvTriangle], width: u32, height: u32) -> Coverage {
    rasterize_wrapped(triangles, [Wrap::ClampToEdge; 2], width, height)
}

/// Rasterizes `triangles` into a `width × height` texture that a sampler with wrap modes
/// `wrap` (S, T) shows: each triangle as the copies [`wrap::wrapped_copies`] gives, each
/// clipped to the texture. [`Coverage::triangle`] indexes `triangles`.
///
/// Overlaps: a texel whose centre lies strictly inside two different triangles (after
/// wrapping) is counted in [`Coverage::overlapping_texels`]; centres on a shared edge are
/// not overlaps.
///
/// The texture is cut into bands of [`BAND_ROWS`] rows rasterized in parallel, each band
/// visiting the triangles that reach it in the triangles' order: a texel sees the same
/// claims in the same order as in one pass, so the result is that of one pass, bit for bit,
/// for any thread count (tested against one band of every row).
pub fn rasterize_wrapped(
    triangles: &[UvTriangle],
    wrap: [Wrap; 2],
    width: u32,
    height: u32,
) -> Coverage {
    rasterize_in_bands(triangles, wrap, width, height, BAND_ROWS)
}

/// [`rasterize_wrapped`] in bands of `band_rows` rows (one band of every row: one pass over
/// the triangles, the order the bands must reproduce).
fn rasterize_in_bands(
    triangles: &[UvTriangle],
    wrap: [Wrap; 2],
    width: u32,
    height: u32,
    band_rows: usize,
) -> Coverage {
    use rayon::prelude::*;
    let n = width as usize * height as usize;
    let mut c = Coverage {
        width,
        height,
        triangle: vec![NO_TRIANGLE; n],
        bary: vec![[0.0; 2]; n],
        distance: vec![f32::INFINITY; n],
        degenerate_triangles: 0,
        overlapping_texels: 0,
        shared: Vec::new(),
    };
    if n == 0 {
        return c;
    }
    let (placed, degenerate) = place(triangles, wrap, width, height);
    c.degenerate_triangles = degenerate;
    let w = width as usize;
    let bands = (height as usize).div_ceil(band_rows);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (k, t) in placed.iter().enumerate() {
        for bin in &mut bins[t.y0 / band_rows..=t.y1 / band_rows] {
            bin.push(k as u32);
        }
    }
    // The triangle whose interior holds each texel's centre, and whether a second one did.
    let mut interior = vec![NO_TRIANGLE; n];
    let mut overlapped = vec![false; n];
    let len = band_rows * w;
    let per_band: Vec<(Vec<Shared>, usize)> = c
        .triangle
        .par_chunks_mut(len)
        .zip(c.bary.par_chunks_mut(len))
        .zip(c.distance.par_chunks_mut(len))
        .zip(interior.par_chunks_mut(len))
        .zip(overlapped.par_chunks_mut(len))
        .enumerate()
        .map(
            |(b, ((((triangle, bary), distance), interior), overlapped))| {
                let mut band = Band {
                    row0: b * band_rows,
                    width: w,
                    triangle,
                    bary,
                    distance,
                    interior,
                    overlapped,
                    claims: Vec::new(),
                    overlaps: 0,
                };
                for &k in &bins[b] {
                    band.cover(&placed[k as usize]);
                }
                (band.claims, band.overlaps)
            },
        )
        .collect();
    let mut claims: Vec<Shared> = Vec::new();
    for (band_claims, overlaps) in per_band {
        claims.extend(band_claims);
        c.overlapping_texels += overlaps;
    }
    claims.retain(|s| overlapped[s.texel as usize]);
    // Once per texel and triangle (a triangle across tiles can reach a texel twice), in
    // texel order; the sort is stable, so ties keep the triangles' order.
    claims.sort_by_key(|s| (s.texel, s.triangle));
    claims.dedup_by_key(|s| (s.texel, s.triangle));
    c.shared = claims;
    c
}

/// Rows of one band of [`rasterize_wrapped`]: a few UV triangles' heights of a dense layout,
/// so that most triangles fall in one band and the bands balance over the threads.
pub(crate) const BAND_ROWS: usize = 16;

/// One copy of a UV triangle in texel space, clipped to the texture: its corners, twice its
/// signed area, the rows and columns of the texels its bounding box overlaps, and its
/// extent along each edge normal (the separating axes).
struct Placed {
    id: u32,
    p: [[f64; 2]; 3],
    area2: f64,
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
    axes: [([f64; 2], f64, f64); 3],
}

/// The copies of `triangles` that reach the texture, in order, and the count of triangles
/// skipped for a non-finite UV or zero UV area (once per triangle).
fn place(
    triangles: &[UvTriangle],
    wrap: [Wrap; 2],
    width: u32,
    height: u32,
) -> (Vec<Placed>, usize) {
    let (w, h) = (width as f64, height as f64);
    let copies = triangles.iter().enumerate().flat_map(|(id, t)| {
        let copies = match wrap {
            [Wrap::ClampToEdge, Wrap::ClampToEdge] => vec![t.uvs],
            _ => wrapped_copies(t.uvs, wrap),
        };
        copies.into_iter().map(move |uvs| (id, uvs))
    });
    let (mut placed, mut degenerate) = (Vec::new(), 0);
    let mut last_degenerate = usize::MAX;
    for (id, uvs) in copies {
        let p = uvs.map(|uv| [uv[0] as f64 * w, uv[1] as f64 * h]);
        let area2 = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        if !(p.iter().flatten().all(|x| x.is_finite()) && area2 != 0.0 && area2.is_finite()) {
            if last_degenerate != id {
                degenerate += 1;
                last_degenerate = id;
            }
            continue;
        }
        // Texels whose squares overlap the bounding box with positive area.
        let lo = [0, 1].map(|a| p[0][a].min(p[1][a]).min(p[2][a]));
        let hi = [0, 1].map(|a| p[0][a].max(p[1][a]).max(p[2][a]));
        let x0 = lo[0].floor().max(0.0);
        let x1 = (hi[0].ceil() - 1.0).min(w - 1.0);
        let y0 = lo[1].floor().max(0.0);
        let y1 = (hi[1].ceil() - 1.0).min(h - 1.0);
        if x1 < x0 || y1 < y0 {
            continue;
        }
        let axes = std::array::from_fn(|e| {
            let (a, b, other) = (p[e], p[(e + 1) % 3], p[(e + 2) % 3]);
            let normal = [a[1] - b[1], b[0] - a[0]];
            let (da, dc): (f64, f64) = (dot(normal, a), dot(normal, other));
            (normal, da.min(dc), da.max(dc))
        });
        placed.push(Placed {
            id: id as u32,
            p,
            area2,
            x0: x0 as usize,
            x1: x1 as usize,
            y0: y0 as usize,
            y1: y1 as usize,
            axes,
        });
    }
    (placed, degenerate)
}

/// The rows `row0..` of the coverage being built, with the claims and overlaps found in them.
struct Band<'a> {
    row0: usize,
    width: usize,
    triangle: &'a mut [u32],
    bary: &'a mut [[f32; 2]],
    distance: &'a mut [f32],
    interior: &'a mut [u32],
    overlapped: &'a mut [bool],
    claims: Vec<Shared>,
    overlaps: usize,
}

impl Band<'_> {
    /// Adds triangle copy `t`'s claims on this band's texels (see the module docs).
    fn cover(&mut self, t: &Placed) {
        let rows = self.triangle.len() / self.width;
        let id = t.id;
        for y in t.y0.max(self.row0)..=t.y1.min(self.row0 + rows - 1) {
            for x in t.x0..=t.x1 {
                let centre = [x as f64 + 0.5, y as f64 + 0.5];
                let separated = t.axes.iter().any(|&(normal, tlo, thi)| {
                    let mid = dot(normal, centre);
                    let half = 0.5 * (normal[0].abs() + normal[1].abs());
                    mid + half <= tlo || mid - half >= thi
                });
                if separated {
                    continue;
                }
                let (bary, distance) = sample_point(centre, &t.p, t.area2);
                let (i, distance) = ((y - self.row0) * self.width + x, distance as f32);
                let bary32 = [bary[0] as f32, bary[1] as f32];
                if distance < self.distance[i] {
                    self.triangle[i] = id;
                    self.bary[i] = bary32;
                    self.distance[i] = distance;
                }
                if strictly_inside(bary) {
                    match self.interior[i] {
                        NO_TRIANGLE => self.interior[i] = id,
                        other if other != id && !self.overlapped[i] => {
                            self.overlapped[i] = true;
                            self.overlaps += 1;
                        }
                        _ => {}
                    }
                    // The sample is at distance 0 from here on, so the texel's triangle no
                    // longer changes: a claim by another triangle is a further surface.
                    if self.triangle[i] != id {
                        self.claims.push(Shared {
                            texel: (y * self.width + x) as u32,
                            triangle: id,
                            bary: bary32,
                        });
                    }
                }
            }
        }
    }
}

/// Whether barycentric weights `[s, t]` (of the 2nd and 3rd corner) are inside the triangle
/// by more than rounding: a texel centre on an edge two triangles share is in neither.
fn strictly_inside([s, t]: [f64; 2]) -> bool {
    const EPS: f64 = 1e-6;
    s > EPS && t > EPS && s + t < 1.0 - EPS
}

/// The sample of `q` on triangle `p` (twice-signed area `area2`): barycentric weights of the 2nd
/// and 3rd corner and the distance from `q`. `q` itself (distance 0) when inside.
fn sample_point(q: [f64; 2], p: &[[f64; 2]; 3], area2: f64) -> ([f64; 2], f64) {
    let (ab, ac, aq) = (sub(p[1], p[0]), sub(p[2], p[0]), sub(q, p[0]));
    let s = cross(aq, ac) / area2;
    let t = cross(ab, aq) / area2;
    if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
        return ([s, t], 0.0);
    }
    let [_, s, t] = closest_point(q, p);
    let point = [
        p[0][0] + s * ab[0] + t * ac[0],
        p[0][1] + s * ab[1] + t * ac[1],
    ];
    let d = sub(point, q);
    ([s, t], dot(d, d).sqrt())
}

/// Barycentric weights of the point of triangle `p` closest to `q` (Ericson §5.1.5: the
/// Voronoi regions of the corners, then of the edges, then the interior).
fn closest_point(q: [f64; 2], p: &[[f64; 2]; 3]) -> [f64; 3] {
    let (a, b, c) = (p[0], p[1], p[2]);
    let (ab, ac) = (sub(b, a), sub(c, a));
    let aq = sub(q, a);
    let (d1, d2) = (dot(ab, aq), dot(ac, aq));
    if d1 <= 0.0 && d2 <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let bq = sub(q, b);
    let (d3, d4) = (dot(ab, bq), dot(ac, bq));
    if d3 >= 0.0 && d4 <= d3 {
        return [0.0, 1.0, 0.0];
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [1.0 - v, v, 0.0];
    }
    let cq = sub(q, c);
    let (d5, d6) = (dot(ab, cq), dot(ac, cq));
    if d6 >= 0.0 && d5 <= d6 {
        return [0.0, 0.0, 1.0];
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [1.0 - w, 0.0, w];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return [0.0, 1.0 - w, w];
    }
    // Inside (reached only through rounding: the caller tests inside first).
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [1.0 - v - w, v, w]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(uvs: [[f32; 2]; 3]) -> UvTriangle {
        UvTriangle {
            vertices: [0, 1, 2],
            uvs,
        }
    }

    fn covered(c: &Coverage) -> usize {
        c.triangle.iter().filter(|&&t| t != NO_TRIANGLE).count()
    }

    /// `n` random triangles of up to `size` UV units, some reaching outside [0, 1]² and
    /// overlapping each other, some degenerate (a fixed LCG: the same every run).
    fn random_layout(n: usize, size: f32, seed: u64) -> Vec<UvTriangle> {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|k| {
                let c = [next() * 1.2 - 0.1, next() * 1.2 - 0.1];
                let mut uvs =
                    [0; 3].map(|_| [c[0] + size * (next() - 0.5), c[1] + size * (next() - 0.5)]);
                if k % 97 == 0 {
                    uvs[2] = uvs[1];
                }
                tri(uvs)
            })
            .collect()
    }

    #[test]
    fn banded_parallel_rasterization_is_the_one_pass_oracle_bit_for_bit() {
        let wraps = [
            [Wrap::ClampToEdge; 2],
            [Wrap::Repeat; 2],
            [Wrap::MirroredRepeat, Wrap::Repeat],
        ];
        for (seed, (n, size)) in [(2000, 0.03), (300, 0.2), (50, 0.9)]
            .into_iter()
            .enumerate()
        {
            let t = random_layout(n, size, seed as u64 + 1);
            for wrap in wraps {
                for (w, h) in [(64, 64), (37, 101), (200, 15), (1, 1)] {
                    let oracle = rasterize_in_bands(&t, wrap, w, h, h as usize);
                    let one =
                        crate::testing::scenes::on_threads(1, || rasterize_wrapped(&t, wrap, w, h));
                    let two =
                        crate::testing::scenes::on_threads(2, || rasterize_wrapped(&t, wrap, w, h));
                    assert_eq!(one, oracle, "{n} {wrap:?} {w}×{h}");
                    assert_eq!(two, oracle, "{n} {wrap:?} {w}×{h}");
                }
            }
            // The layouts do overlap and do have degenerate triangles.
            let c = rasterize_wrapped(&t, [Wrap::ClampToEdge; 2], 64, 64);
            assert!(c.overlapping_texels > 0 && !c.shared.is_empty(), "{n}");
            assert!(n < 97 || c.degenerate_triangles > 0, "{n}");
        }
    }

    #[test]
    fn a_square_on_texel_borders_covers_exactly_its_texels() {
        // [0.25, 0.75]² of an 8 × 8 texture: texels 2..6 in each axis, all centres inside.
        let q = [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]];
        let t = [tri([q[0], q[1], q[2]]), tri([q[0], q[2], q[3]])];
        let c = rasterize(&t, 8, 8);
        assert_eq!(covered(&c), 16);
        for y in 0..8 {
            for x in 0..8 {
                let i = y * 8 + x;
                let inside = (2..6).contains(&x) && (2..6).contains(&y);
                assert_eq!(c.triangle[i] != NO_TRIANGLE, inside, "{x} {y}");
                if inside {
                    assert_eq!(c.distance[i], 0.0);
                }
            }
        }
    }

    #[test]
    fn conservative_coverage_takes_every_texel_the_triangle_touches() {
        // A small triangle inside texel (3, 3) of 8 × 8, away from its centre (3.5, 3.5).
        let s = 1.0 / 8.0;
        let t = [tri([
            [3.05 * s, 3.05 * s],
            [3.3 * s, 3.05 * s],
            [3.05 * s, 3.3 * s],
        ])];
        let c = rasterize(&t, 8, 8);
        assert_eq!(covered(&c), 1);
        let i = 3 * 8 + 3;
        // The closest point is on the hypotenuse x + y = 6.35, nearest (3.5, 3.5): (3.175, 3.175).
        let expect = ((3.5f64 - 3.175).powi(2) * 2.0).sqrt();
        assert!(
            (c.distance[i] as f64 - expect).abs() < 1e-5,
            "{}",
            c.distance[i]
        );
        let [b1, b2] = c.bary[i];
        assert!(
            (b1 - 0.5).abs() < 1e-5 && (b2 - 0.5).abs() < 1e-5,
            "{b1} {b2}"
        );
    }

    #[test]
    fn a_thin_sliver_covers_the_texels_it_crosses_not_their_neighbours() {
        // A sliver along y = 2.5 (texel row 2 of 8) from x = 0.5 to 6.5: it crosses texels
        // (0..=6, 2) and no other row, although no texel centre is strictly inside it.
        let s = 1.0 / 8.0;
        let t = [tri([
            [0.5 * s, 2.49 * s],
            [6.5 * s, 2.49 * s],
            [6.5 * s, 2.51 * s],
        ])];
        let c = rasterize(&t, 8, 8);
        let rows: Vec<usize> = (0..64)
            .filter(|&i| c.triangle[i] != NO_TRIANGLE)
            .map(|i| i / 8)
            .collect();
        assert_eq!(rows, vec![2; 7]);
    }

    #[test]
    fn an_inside_centre_beats_a_conservative_claim_whatever_the_order() {
        // Texel (1, 1) of 4 × 4 has its centre on the border of `big`; `graze` only clips its
        // left side: the texel keeps the inside sample, whichever triangle comes first.
        let s = 0.25;
        let big = tri([[1.0 * s, 1.0 * s], [2.0 * s, 1.0 * s], [1.0 * s, 2.0 * s]]);
        let graze = tri([[0.5 * s, 1.2 * s], [1.1 * s, 1.4 * s], [0.5 * s, 1.6 * s]]);
        for order in [[graze, big], [big, graze]] {
            let c = rasterize(&order, 4, 4);
            let i = 4 + 1;
            assert_eq!(c.distance[i], 0.0);
            assert_eq!(order[c.triangle[i] as usize], big);
        }
    }

    #[test]
    fn shared_edges_through_centres_are_claimed_by_the_first_triangle() {
        // The diagonal of a 4 × 4 square passes through the texel centres (k + ½, k + ½).
        let q = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let t = [tri([q[0], q[1], q[2]]), tri([q[0], q[2], q[3]])];
        let c = rasterize(&t, 4, 4);
        assert_eq!(covered(&c), 16);
        for k in 0..4 {
            assert_eq!(c.triangle[k * 4 + k], 0);
            assert_eq!(c.distance[k * 4 + k], 0.0);
        }
        assert!(c.distance.iter().all(|&d| d == 0.0));
    }

    #[test]
    fn triangles_outside_the_texture_or_without_area_draw_nothing() {
        let t = [
            tri([[1.5, 0.0], [2.5, 0.0], [2.0, 1.0]]),
            tri([[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]]),
            tri([[f32::NAN, 0.0], [0.5, 0.0], [0.0, 0.5]]),
            tri([[-1e30, -1e30], [1e30, -1e30], [0.0, -1e29]]),
        ];
        let c = rasterize(&t, 8, 8);
        assert_eq!(covered(&c), 0);
        assert_eq!(c.degenerate_triangles, 2);
        assert_eq!(rasterize(&t, 0, 0).triangle.len(), 0);
    }

    #[test]
    fn a_triangle_larger_than_the_texture_is_clipped_and_covers_it_all() {
        let t = [tri([[-1.0, -1.0], [3.0, -1.0], [-1.0, 3.0]])];
        let c = rasterize(&t, 5, 3);
        assert_eq!(covered(&c), 15);
        assert!(c.distance.iter().all(|&d| d == 0.0));
    }

    #[test]
    fn closest_point_handles_every_voronoi_region() {
        let p = [[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]];
        assert_eq!(closest_point([-1.0, -1.0], &p), [1.0, 0.0, 0.0]);
        assert_eq!(closest_point([5.0, -1.0], &p), [0.0, 1.0, 0.0]);
        assert_eq!(closest_point([-1.0, 5.0], &p), [0.0, 0.0, 1.0]);
        assert_eq!(closest_point([2.0, -3.0], &p), [0.5, 0.5, 0.0]);
        assert_eq!(closest_point([-3.0, 1.0], &p), [0.75, 0.0, 0.25]);
        assert_eq!(closest_point([3.0, 3.0], &p), [0.0, 0.5, 0.5]);
    }

    #[test]
    fn repeat_bakes_a_tile_shifted_layout_where_the_sampler_reads_it() {
        let q = [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]];
        let t = [tri([q[0], q[1], q[2]]), tri([q[0], q[2], q[3]])];
        let shifted = t.map(|t| tri(t.uvs.map(|[u, v]| [u + 3.0, v - 2.0])));
        let base = rasterize(&t, 8, 8);
        assert_eq!(rasterize(&shifted, 8, 8).triangle, vec![NO_TRIANGLE; 64]);
        let wrapped = rasterize_wrapped(&shifted, [Wrap::Repeat; 2], 8, 8);
        assert_eq!(wrapped.triangle, base.triangle);
        assert_eq!(wrapped.bary, base.bary);
        assert_eq!(wrapped.overlapping_texels, 0);
    }

    #[test]
    fn mirrored_repeat_bakes_an_odd_tile_mirrored() {
        // A triangle in u ∈ [1.25, 1.5]: mirrored, it shows at u ∈ [0.5, 0.75].
        let t = [tri([[1.25, 0.25], [1.5, 0.25], [1.25, 0.5]])];
        let c = rasterize_wrapped(&t, [Wrap::MirroredRepeat, Wrap::ClampToEdge], 8, 8);
        let mirrored = [tri([[0.75, 0.25], [0.5, 0.25], [0.75, 0.5]])];
        assert_eq!(c.triangle, rasterize(&mirrored, 8, 8).triangle);
        assert_ne!(covered(&c), 0);
    }

    #[test]
    fn a_triangle_across_a_repeat_border_covers_both_sides() {
        let t = [tri([[0.75, 0.25], [1.25, 0.25], [1.0, 0.75]])];
        let clamped = covered(&rasterize(&t, 8, 8));
        let c = rasterize_wrapped(&t, [Wrap::Repeat, Wrap::ClampToEdge], 8, 8);
        assert!(covered(&c) > clamped, "{} vs {clamped}", covered(&c));
        assert!(
            c.triangle[8 * 3] == 0,
            "texel (0, 3) shows the part past u = 1"
        );
    }

    #[test]
    fn overlapping_islands_are_counted_and_shared_edges_are_not() {
        let q = [[0.25, 0.25], [0.75, 0.25], [0.75, 0.75], [0.25, 0.75]];
        let t = [tri([q[0], q[1], q[2]]), tri([q[0], q[2], q[3]])];
        assert_eq!(rasterize(&t, 8, 8).overlapping_texels, 0);
        // The same island again one tile over: under REPEAT it lands on the first.
        let twice = [t[0], t[1], tri(t[0].uvs.map(|[u, v]| [u + 1.0, v]))];
        assert_eq!(rasterize(&twice, 8, 8).overlapping_texels, 0);
        let c = rasterize_wrapped(&twice, [Wrap::Repeat; 2], 8, 8);
        // Texel centres strictly inside the lower-right triangle of 4 × 4 texels: 6.
        assert_eq!(c.overlapping_texels, 6);
        // Each lists the copy as its further surface, at the same point of the triangle.
        assert_eq!(c.shared.len(), 6);
        for s in &c.shared {
            assert_eq!(s.triangle, 2);
            assert_eq!(c.triangle[s.texel as usize], 0);
            let own = c.bary[s.texel as usize];
            assert!((s.bary[0] - own[0]).abs() < 1e-6 && (s.bary[1] - own[1]).abs() < 1e-6);
        }
        assert!(rasterize(&t, 8, 8).shared.is_empty());
    }
}
