//! The rasterizer: triangles → a visibility buffer (nearest triangle and its barycentrics per
//! sample), with a z-buffer.
//!
//! The method is the classic half-space (edge function) rasterizer of Pineda, "A Parallel
//! Algorithm for Polygon Rasterization" (SIGGRAPH 1988), with the top-left fill rule of
//! Direct3D / OpenGL, so that triangles sharing an edge cover every sample on it exactly once,
//! and perspective-correct barycentric interpolation (Heckbert & Moreton, "Interpolation for
//! Polygon Texture Mapping and Shading", 1991).
//!
//! - Samples sit at pixel centres `(x + ½, y + ½)` of a `width × height` grid (supersampling is
//!   the caller's choice of grid size); y grows downwards.
//! - Edge functions are evaluated directly (not incrementally), in f64, always from the edge's
//!   lexicographically smaller end, so the two triangles sharing an edge compute exactly
//!   opposite values and the fill rule decides the ties: no cracks and no double cover.
//! - Triangles are clipped against the near plane in view space (Sutherland–Hodgman); a triangle
//!   wholly behind it draws nothing. Back faces are drawn (meshes may be open).
//! - Depth is a key that is affine in screen space and grows towards the eye (1/depth for
//!   perspective, −depth for orthographic), stored as f32; ties keep the first triangle drawn.
//! - Out-of-range indices, non-finite positions and zero-area triangles draw nothing; nothing
//!   here panics or writes NaN.

use super::camera::{Camera, View};
use crate::math::{is_finite, V3};
use crate::mesh::triangle_corners;

/// The triangle id of a sample that no triangle covers (the texture rasterizer's).
pub use crate::texture::raster::NO_TRIANGLE;

/// Per sample of a `width × height` grid (row-major, top row first): the nearest triangle.
#[derive(Clone, Debug, PartialEq)]
pub struct Visibility {
    pub width: u32,
    pub height: u32,
    /// Depth key of the nearest surface (greater = nearer); `-inf` where nothing was drawn.
    pub depth: Vec<f32>,
    /// Index into the triangle list, or [`NO_TRIANGLE`].
    pub triangle: Vec<u32>,
    /// Perspective-correct barycentric weights of the triangle's 2nd and 3rd vertex (the 1st
    /// weighs `1 − b[0] − b[1]`), in the triangle's own vertex order.
    pub bary: Vec<[f32; 2]>,
}

impl Visibility {
    /// An empty buffer (every sample uncovered).
    pub fn new(width: u32, height: u32) -> Visibility {
        let n = width as usize * height as usize;
        Visibility {
            width,
            height,
            depth: vec![f32::NEG_INFINITY; n],
            triangle: vec![NO_TRIANGLE; n],
            bary: vec![[0.0; 2]; n],
        }
    }

    #[cfg(test)]
    /// Number of covered samples.
    pub fn covered(&self) -> usize {
        self.triangle.iter().filter(|&&t| t != NO_TRIANGLE).count()
    }
}

/// Rasterizes `triangles` (indices into `positions`) seen by `camera` into a `width × height`
/// sample grid. The camera's aspect ratio is used as given (pass `width / height` for square
/// samples).
pub fn rasterize(
    positions: &[[f64; 3]],
    triangles: &[[u32; 3]],
    camera: &Camera,
    width: u32,
    height: u32,
) -> Visibility {
    let mut vis = Visibility::new(width, height);
    if width == 0 || height == 0 {
        return vis;
    }
    let view = camera.view();
    let mut raster = Raster {
        view,
        sx: 0.5 * width as f64,
        sy: 0.5 * height as f64,
        vis: &mut vis,
    };
    for (k, t) in triangles.iter().enumerate() {
        let Some([a, b, c]) = triangle_corners(positions, t) else {
            continue;
        };
        let v = [view.view_point(a), view.view_point(b), view.view_point(c)];
        if !v.iter().all(|&p| is_finite(p)) {
            continue;
        }
        let corners = [
            Corner {
                view: v[0],
                bary: [1.0, 0.0, 0.0],
            },
            Corner {
                view: v[1],
                bary: [0.0, 1.0, 0.0],
            },
            Corner {
                view: v[2],
                bary: [0.0, 0.0, 1.0],
            },
        ];
        let in_front = v.iter().filter(|p| p[2] >= view.near).count();
        match in_front {
            3 => raster.triangle(k as u32, corners),
            0 => {}
            _ => {
                let (poly, n) = clip_near(&corners, view.near);
                for i in 1..n.saturating_sub(1) {
                    raster.triangle(k as u32, [poly[0], poly[i], poly[i + 1]]);
                }
            }
        }
    }
    vis
}

/// A triangle corner in view space with its barycentric coordinates in the original triangle
/// (corners made by clipping lie between original corners).
#[derive(Clone, Copy, Debug)]
struct Corner {
    view: V3,
    bary: V3,
}

/// Clips a triangle to `depth ≥ near`: at most 4 corners.
fn clip_near(corners: &[Corner; 3], near: f64) -> ([Corner; 4], usize) {
    let mut out = [corners[0]; 4];
    let mut n = 0;
    for i in 0..3 {
        let a = corners[i];
        let b = corners[(i + 1) % 3];
        let a_in = a.view[2] >= near;
        let b_in = b.view[2] >= near;
        if a_in {
            out[n] = a;
            n += 1;
        }
        if a_in != b_in && n < 4 {
            // The crossing point, computed from the edge's inside end for stability.
            let (p, q) = if a_in { (a, b) } else { (b, a) };
            let t = (p.view[2] - near) / (p.view[2] - q.view[2]);
            let lerp = |x: V3, y: V3| {
                [
                    x[0] + t * (y[0] - x[0]),
                    x[1] + t * (y[1] - x[1]),
                    x[2] + t * (y[2] - x[2]),
                ]
            };
            let mut view = lerp(p.view, q.view);
            view[2] = near;
            out[n] = Corner {
                view,
                bary: lerp(p.bary, q.bary),
            };
            n += 1;
        }
    }
    (out, n)
}

struct Raster<'a> {
    view: View,
    sx: f64,
    sy: f64,
    vis: &'a mut Visibility,
}

/// One edge's function `E(p) = a·(p.y − o.y) − b·(p.x − o.x)`, positive inside.
#[derive(Clone, Copy, Debug)]
struct Edge {
    o: [f64; 2],
    a: f64,
    b: f64,
    /// Whether samples exactly on the edge belong to this triangle (top-left rule).
    owns_ties: bool,
}

impl Edge {
    /// The edge from `p` to `q` of a triangle whose interior is on the positive side.
    fn new(p: [f64; 2], q: [f64; 2]) -> Edge {
        // Evaluate from the lexicographically smaller end, negating when the edge runs the other
        // way: the neighbour across this edge then computes exactly −E at every sample.
        let forward = (p[0], p[1]) < (q[0], q[1]);
        let (o, e, s) = if forward { (p, q, 1.0) } else { (q, p, -1.0) };
        let dx = q[0] - p[0];
        let dy = q[1] - p[1];
        Edge {
            o,
            a: s * (e[0] - o[0]),
            b: s * (e[1] - o[1]),
            // Exactly one of the two directions of an edge owns its ties.
            owns_ties: dy > 0.0 || (dy == 0.0 && dx < 0.0),
        }
    }

    #[inline]
    fn eval(&self, x: f64, y: f64) -> f64 {
        self.a * (y - self.o[1]) - self.b * (x - self.o[0])
    }

    #[inline]
    fn inside(&self, e: f64) -> bool {
        e > 0.0 || (e == 0.0 && self.owns_ties)
    }
}

impl Raster<'_> {
    fn triangle(&mut self, id: u32, mut c: [Corner; 3]) {
        let view = self.view;
        let screen = |v: V3| {
            let [x, y] = view.ndc(v);
            [(x + 1.0) * self.sx, (1.0 - y) * self.sy]
        };
        let mut s = [screen(c[0].view), screen(c[1].view), screen(c[2].view)];
        let area =
            (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[1][1] - s[0][1]) * (s[2][0] - s[0][0]);
        if !(area.abs() > 0.0 && area.is_finite()) {
            return;
        }
        if area < 0.0 {
            // Make the interior the positive side of every edge (back faces are drawn too).
            s.swap(1, 2);
            c.swap(1, 2);
        }
        let inv_area = 1.0 / area.abs();
        let edges = [
            Edge::new(s[1], s[2]),
            Edge::new(s[2], s[0]),
            Edge::new(s[0], s[1]),
        ];
        // Depth key (affine in screen space) and the perspective weight 1/w per corner.
        let (key, inv_w) = if view.perspective {
            let w = c.map(|c| 1.0 / c.view[2]);
            (w, w)
        } else {
            (c.map(|c| -c.view[2]), [1.0; 3])
        };

        let (w, h) = (self.vis.width as f64, self.vis.height as f64);
        let min_x = s[0][0].min(s[1][0]).min(s[2][0]);
        let max_x = s[0][0].max(s[1][0]).max(s[2][0]);
        let min_y = s[0][1].min(s[1][1]).min(s[2][1]);
        let max_y = s[0][1].max(s[1][1]).max(s[2][1]);
        // Samples i with min ≤ i + ½ ≤ max, clamped to the grid (the clamps also tame the huge
        // coordinates that corners just past the near plane can have).
        let x0 = (min_x - 0.5).ceil().clamp(0.0, w);
        let x1 = (max_x - 0.5).floor().clamp(-1.0, w - 1.0);
        let y0 = (min_y - 0.5).ceil().clamp(0.0, h);
        let y1 = (max_y - 0.5).floor().clamp(-1.0, h - 1.0);
        if x1 < x0 || y1 < y0 {
            return;
        }
        let (x0, x1, y0, y1) = (x0 as usize, x1 as usize, y0 as usize, y1 as usize);
        let stride = self.vis.width as usize;
        for y in y0..=y1 {
            let py = y as f64 + 0.5;
            let row = y * stride;
            for x in x0..=x1 {
                let px = x as f64 + 0.5;
                let e0 = edges[0].eval(px, py);
                let e1 = edges[1].eval(px, py);
                let e2 = edges[2].eval(px, py);
                if !(edges[0].inside(e0) && edges[1].inside(e1) && edges[2].inside(e2)) {
                    continue;
                }
                let l = [e0 * inv_area, e1 * inv_area, e2 * inv_area];
                let depth = (l[0] * key[0] + l[1] * key[1] + l[2] * key[2]) as f32;
                let i = row + x;
                // Strictly nearer only (ties keep the first triangle; NaN never wins).
                if depth.partial_cmp(&self.vis.depth[i]) != Some(std::cmp::Ordering::Greater) {
                    continue;
                }
                let q = [l[0] * inv_w[0], l[1] * inv_w[1], l[2] * inv_w[2]];
                let sum = q[0] + q[1] + q[2];
                if !(sum > 0.0 && sum.is_finite()) {
                    continue;
                }
                let inv = 1.0 / sum;
                let mut b = [0.0f64; 2];
                for (k, bk) in b.iter_mut().enumerate() {
                    *bk = (q[0] * c[0].bary[k + 1]
                        + q[1] * c[1].bary[k + 1]
                        + q[2] * c[2].bary[k + 1])
                        * inv;
                }
                self.vis.depth[i] = depth;
                self.vis.triangle[i] = id;
                self.vis.bary[i] = [b[0] as f32, b[1] as f32];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::Projection;

    /// An orthographic camera looking down −z at the square [0, w] × [0, h] of the z = 0 plane,
    /// so that world (x, y) lands on sample (x, h − y): one world unit per sample.
    fn pixel_camera(w: u32, h: u32) -> Camera {
        let c = [0.5 * w as f64, 0.5 * h as f64];
        Camera {
            eye: [c[0], c[1], 10.0],
            target: [c[0], c[1], 0.0],
            up: [0.0, 1.0, 0.0],
            projection: Projection::Orthographic {
                half_height: 0.5 * h as f64,
            },
            aspect: w as f64 / h as f64,
            near: 0.1,
        }
    }

    fn square(x0: f64, y0: f64, x1: f64, y1: f64, z: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (
            vec![[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    #[test]
    fn square_covers_exactly_the_samples_whose_centres_it_contains() {
        // [10.25, 30.25] × [5.75, 20.75]: sample centres 10.5..29.5 in x (20) and rows whose
        // centres are inside in y (15).
        let (p, t) = square(10.25, 5.75, 30.25, 20.75, 0.0);
        let vis = rasterize(&p, &t, &pixel_camera(64, 32), 64, 32);
        assert_eq!(vis.covered(), 20 * 15);
        for y in 0..32u32 {
            for x in 0..64u32 {
                let (px, py) = (x as f64 + 0.5, 32.0 - (y as f64 + 0.5));
                let inside = px > 10.25 && px < 30.25 && py > 5.75 && py < 20.75;
                let id = vis.triangle[(y * 64 + x) as usize];
                assert_eq!(inside, id != NO_TRIANGLE, "sample {x} {y}");
            }
        }
    }

    #[test]
    fn shared_diagonal_through_sample_centres_is_covered_once() {
        // A square whose diagonal passes exactly through sample centres, and whose outer edges
        // do too: the fill rule must count each boundary sample on exactly one side.
        let (p, t) = square(2.5, 2.5, 12.5, 12.5, 0.0);
        let cam = pixel_camera(16, 16);
        let vis = rasterize(&p, &t, &cam, 16, 16);
        // Both triangles alone cover, together, exactly the union (no double cover: count the
        // samples each triangle claims on its own).
        let a = rasterize(&p, &t[..1], &cam, 16, 16).covered();
        let b = rasterize(&p, &t[1..], &cam, 16, 16).covered();
        assert_eq!(a + b, vis.covered());
        // Half-open coverage of a 10 × 10 square on sample centres: exactly 100 samples.
        assert_eq!(vis.covered(), 100);
    }

    #[test]
    fn fan_around_a_sample_centre_covers_it_exactly_once() {
        // Eight triangles meeting at the sample centre (8.5, 8.5), in both windings.
        let c = [8.5, 8.5, 0.0];
        let mut p = vec![c];
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            p.push([c[0] + 5.0 * a.cos(), c[1] + 5.0 * a.sin(), 0.0]);
        }
        for flip in [false, true] {
            let t: Vec<[u32; 3]> = (0..8u32)
                .map(|k| {
                    let (a, b) = (1 + k, 1 + (k + 1) % 8);
                    if flip {
                        [0, b, a]
                    } else {
                        [0, a, b]
                    }
                })
                .collect();
            let cam = pixel_camera(17, 17);
            let total: usize = (0..8)
                .map(|k| rasterize(&p, &t[k..k + 1], &cam, 17, 17).covered())
                .sum();
            let vis = rasterize(&p, &t, &cam, 17, 17);
            assert_eq!(total, vis.covered(), "a sample was claimed twice");
            assert_ne!(vis.triangle[8 * 17 + 8], NO_TRIANGLE);
        }
    }

    #[test]
    fn jittered_mesh_covers_every_sample_exactly_once() {
        // A 12 × 12 grid of quads over more than the whole image, corners jittered to awkward
        // coordinates, split along alternating diagonals: a watertight tessellation in general
        // position, where rounding would open cracks or double-cover samples without the
        // canonical edge evaluation.
        let (w, h) = (48u32, 40u32);
        let n = 12;
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut jitter = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let inner = i > 0 && i < n && j > 0 && j < n;
                let (jx, jy) = if inner {
                    (jitter(), jitter())
                } else {
                    (0.0, 0.0)
                };
                p.push([
                    -2.0 + (i as f64 + 0.9 * jx) * (w as f64 + 4.0) / n as f64,
                    -2.0 + (j as f64 + 0.9 * jy) * (h as f64 + 4.0) / n as f64,
                    0.0,
                ]);
            }
        }
        let idx = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                if (i + j) % 2 == 0 {
                    t.extend([[a, b, c], [a, c, d]]);
                } else {
                    t.extend([[a, b, d], [b, c, d]]);
                }
            }
        }
        let cam = pixel_camera(w, h);
        let mut count = vec![0u32; (w * h) as usize];
        for tri in &t {
            let vis = rasterize(&p, std::slice::from_ref(tri), &cam, w, h);
            for (c, &id) in count.iter_mut().zip(&vis.triangle) {
                *c += (id != NO_TRIANGLE) as u32;
            }
        }
        assert!(
            count.iter().all(|&c| c == 1),
            "{:?}",
            count.iter().filter(|&&c| c != 1).count()
        );
    }

    #[test]
    fn shared_edges_passing_within_rounding_of_sample_centres_have_no_cracks_or_overlaps() {
        // Two triangles share the edge A–B, which would pass exactly through a row of sample
        // centres but for the rounding of A and B (awkward fractions). There the edge function is
        // a few ulps from zero and its sign depends on how it is evaluated: both triangles must
        // evaluate it identically, so every such sample is claimed exactly once.
        let (w, h) = (64u32, 64u32);
        let cam = pixel_camera(w, h);
        let mut checked = 0;
        for (slope_x, slope_y) in [(1.0, 2.0), (2.0, 1.0), (1.0, -3.0), (3.0, 2.0), (-2.0, 5.0)] {
            for k in 1..12 {
                let f = k as f64 / 13.0 + 1.0 / 3.0;
                let c = [20.5 + (k % 3) as f64, 30.5 - (k % 4) as f64];
                let a = [
                    c[0] - (5.0 + f) * slope_x / 6.0,
                    c[1] - (5.0 + f) * slope_y / 6.0,
                ];
                let b = [
                    c[0] + (7.0 + f) * slope_x / 6.0,
                    c[1] + (7.0 + f) * slope_y / 6.0,
                ];
                // Corners on either side of the line, off the sample lattice.
                let nrm = [-slope_y, slope_x];
                let side = |s: f64| [c[0] + s * nrm[0] + 0.37, c[1] + s * nrm[1] + 0.21, 0.0];
                let p = vec![[a[0], a[1], 0.0], [b[0], b[1], 0.0], side(4.1), side(-3.9)];
                let t = [[0u32, 1, 2], [1u32, 0, 3]];
                let one = rasterize(&p, &t[..1], &cam, w, h);
                let two = rasterize(&p, &t[1..], &cam, w, h);
                for i in 0..(w * h) as usize {
                    let (x, y) = (
                        (i % w as usize) as f64 + 0.5,
                        h as f64 - ((i / w as usize) as f64 + 0.5),
                    );
                    // Only the samples on the shared edge's line, well inside the quad.
                    let along = ((x - c[0]) * slope_x + (y - c[1]) * slope_y)
                        / (slope_x * slope_x + slope_y * slope_y);
                    let off = (x - c[0]) * slope_y - (y - c[1]) * slope_x;
                    if off.abs() > 1e-9 || along * 6.0 < -4.0 || along * 6.0 > 6.0 {
                        continue;
                    }
                    let claims = (one.triangle[i] != NO_TRIANGLE) as u32
                        + (two.triangle[i] != NO_TRIANGLE) as u32;
                    assert_eq!(
                        claims, 1,
                        "slope {slope_x}/{slope_y}, k {k}, sample ({x}, {y})"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn depth_test_keeps_the_nearer_of_two_overlapping_squares() {
        let cam = pixel_camera(32, 32);
        let (mut p, mut t) = square(4.0, 4.0, 20.0, 20.0, -1.0); // farther from the eye at z=10
        let (p2, t2) = square(10.0, 10.0, 28.0, 28.0, 1.0);
        let off = p.len() as u32;
        p.extend(p2);
        t.extend(t2.iter().map(|t| t.map(|i| i + off)));
        for order in [false, true] {
            let mut tris = t.clone();
            if order {
                tris.reverse();
            }
            let vis = rasterize(&p, &tris, &cam, 32, 32);
            // Sample (15, 16) → world (15.5, 15.5): inside both; the nearer is the second square.
            let id = vis.triangle[16 * 32 + 15] as usize;
            assert!(tris[id].iter().all(|&i| i >= off), "far square won");
            // Sample (6, 26) → world (6.5, 5.5): only the far square.
            let id = vis.triangle[26 * 32 + 6] as usize;
            assert!(tris[id].iter().all(|&i| i < off));
        }
    }

    #[test]
    fn perspective_barycentrics_reproduce_the_vertex_weights_at_corners_and_sum_to_one() {
        let cam = Camera::look_at(
            [0.0, 0.0, 5.0],
            [0.0; 3],
            [0.0, 1.0, 0.0],
            Projection::Perspective { fov_y_deg: 60.0 },
            1.0,
        );
        // A slanted triangle, so perspective correction matters.
        let p = vec![[-2.0, -2.0, -3.0], [2.0, -2.0, 1.0], [0.0, 2.0, 0.0]];
        let vis = rasterize(&p, &[[0, 1, 2]], &cam, 64, 64);
        assert!(vis.covered() > 100);
        let view = cam.view();
        for (i, &id) in vis.triangle.iter().enumerate() {
            if id == NO_TRIANGLE {
                continue;
            }
            let [b1, b2] = vis.bary[i];
            let b0 = 1.0 - b1 - b2;
            assert!(b0 >= -1e-5 && b1 >= -1e-5 && b2 >= -1e-5);
            // The interpolated world point projects back onto this sample.
            let w: Vec<f64> = (0..3)
                .map(|a| b0 as f64 * p[0][a] + b1 as f64 * p[1][a] + b2 as f64 * p[2][a])
                .collect();
            let [x, y] = view.ndc(view.view_point([w[0], w[1], w[2]]));
            let (sx, sy) = ((x + 1.0) * 32.0, (1.0 - y) * 32.0);
            let (ex, ey) = ((i % 64) as f64 + 0.5, (i / 64) as f64 + 0.5);
            assert!(
                (sx - ex).abs() < 1e-3 && (sy - ey).abs() < 1e-3,
                "{sx} {sy} vs {ex} {ey}"
            );
        }
    }

    #[test]
    fn triangles_behind_the_camera_draw_nothing() {
        let cam = Camera::look_at(
            [0.0, 0.0, 5.0],
            [0.0; 3],
            [0.0, 1.0, 0.0],
            Projection::Perspective { fov_y_deg: 60.0 },
            1.0,
        );
        let p = vec![[-1.0, -1.0, 6.0], [1.0, -1.0, 6.0], [0.0, 1.0, 7.0]];
        let vis = rasterize(&p, &[[0, 1, 2]], &cam, 32, 32);
        assert_eq!(vis.covered(), 0);
    }

    #[test]
    fn triangles_crossing_the_near_plane_are_clipped_not_dropped() {
        let cam = Camera::look_at(
            [0.0, 0.0, 5.0],
            [0.0; 3],
            [0.0, 1.0, 0.0],
            Projection::Perspective { fov_y_deg: 60.0 },
            1.0,
        );
        // A floor quad under the camera that runs from far in front to far behind the eye.
        let p = vec![
            [-3.0, -1.0, -20.0],
            [3.0, -1.0, -20.0],
            [3.0, -1.0, 20.0],
            [-3.0, -1.0, 20.0],
        ];
        let vis = rasterize(&p, &[[0, 1, 2], [0, 2, 3]], &cam, 32, 32);
        assert!(vis.covered() > 32 * 8, "{}", vis.covered());
        assert!(vis.depth.iter().all(|d| !d.is_nan()));
        assert!(vis
            .bary
            .iter()
            .all(|b| b[0].is_finite() && b[1].is_finite()));
        // Nothing above the horizon row.
        assert!(vis.triangle[..32 * 15].iter().all(|&t| t == NO_TRIANGLE));
    }

    #[test]
    fn bad_triangles_are_skipped_without_panicking() {
        let cam = pixel_camera(8, 8);
        let p = vec![
            [1.0, 1.0, 0.0],
            [5.0, 1.0, 0.0],
            [f64::NAN, 3.0, 0.0],
            [3.0, 3.0, 0.0],
            [9.0, 9.0, 0.0],
        ];
        // NaN corner, out-of-range index, zero-area (collinear) triangle.
        let t = vec![[0, 1, 2], [0, 1, 99], [0, 1, 4 - 4], [0, 3, 4]];
        let vis = rasterize(&p, &t, &cam, 8, 8);
        assert_eq!(vis.covered(), 0);
        assert_eq!(rasterize(&p, &t, &cam, 0, 0).depth.len(), 0);
    }
}
