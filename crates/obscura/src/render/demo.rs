//! The demo scene: a mesh built entirely in code that shows what ambient occlusion does —
//! a trefoil-knot tube hovering just above a ground plane, with a few boxes standing on it.
//!
//! The parts are chosen for AO: the knot's crossings occlude each other, its three lowest
//! points leave contact shadows on the plane, the boxes darken the plane at their feet (the
//! small one in the knot's centre also darkens its inner strands), and every surface is finely subdivided (cells of about 0.1 units) so
//! the per-vertex values can vary across it.
//!
//! - Tube: a circle swept along the trefoil `(sin t + 2 sin 2t, cos t − 2 cos 2t, −sin 3t)`
//!   with a rotation-minimizing frame (the double-reflection method of Wang, Jüttler, Zheng &
//!   Liu, "Computation of Rotation Minimizing Frames", ACM TOG 27(1), 2008), its leftover twist
//!   spread evenly over the loop so the last ring meets the first; the ends are welded (ring
//!   indices wrap), making a closed tube.
//! - Plane: a square grid at y = 0, normals +y.
//! - Boxes: axis-aligned, closed, each face its own grid (faces are not welded to each other,
//!   so each keeps its flat normal — as in CAD meshes).
//!
//! Every part is wound so that `cross(b − a, c − a)` points out of the solid (up for the plane).
//! The scene is y-up; about 31 k vertices.

use crate::math::{add, cross, dot, length, normalize, scale, sub, V3};
use crate::mesh::Mesh;
use crate::render::{Aim, Camera};
use std::f64::consts::TAU;

/// Rings along the knot.
pub const TUBE_RINGS: usize = 320;
/// Vertices around each ring.
pub const TUBE_SIDES: usize = 32;
/// Tube radius (the knot's strands pass ≥ 1.21 apart, so the tube does not touch itself).
pub const TUBE_RADIUS: f64 = 0.42;
/// Gap between the tube's lowest points and the ground.
pub const TUBE_GAP: f64 = 0.04;
/// The ground spans [−G, G]² in x and z.
pub const GROUND_HALF_SIZE: f64 = 7.0;
/// Quads along each side of the ground.
pub const GROUND_QUADS: usize = 128;
/// Target cell size of the box faces.
pub const BOX_CELL: f64 = 0.1;
/// How far the boxes float above the ground (about a pixel in [`demo_camera`]'s picture).
///
/// Why not 0: a box standing exactly on the ground leaves ground vertices inside its footprint,
/// which the disk method sees as fully open (every face of a closed box faces away from them),
/// and the ground triangles passing under each wall then fade from that white into the
/// contact shadow: a bright seam along every foot. Lifted a little, the box's bottom face
/// occludes the ground beneath it, and the seam becomes the dark contact shadow it should be.
pub const BOX_LIFT: f64 = 0.02;

/// The boxes standing on the ground, `(lo, hi)` (each is lifted [`BOX_LIFT`] above it).
pub const BOXES: [([f64; 3], [f64; 3]); 4] = [
    // In the knot's centre, under its inner strands.
    ([-0.35, 0.0, -0.35], [0.35, 0.75, 0.35]),
    // A pillar behind, to the right.
    ([3.4, 0.0, -3.9], [4.5, 2.6, -2.8]),
    // A cube in front, to the left.
    ([-4.5, 0.0, 1.6], [-3.3, 1.2, 2.8]),
    // A low slab behind the knot.
    ([-1.3, 0.0, -4.3], [1.3, 0.45, -3.4]),
];

/// The demo scene (y-up): ground plane, knot tube, boxes. See the module docs.
pub fn demo_scene() -> Mesh {
    let mut scene = ground_plane(GROUND_HALF_SIZE, GROUND_QUADS);
    // The knot lies in its xy plane, z ∈ [−1, 1]: lay it down (knot z → world y, knot y → world
    // −z, a rotation) and lift it so its lowest points clear the ground by the gap.
    let tube = trefoil_tube(TUBE_RINGS, TUBE_SIDES, TUBE_RADIUS);
    let lift = 1.0 + TUBE_RADIUS + TUBE_GAP;
    let laid: Vec<V3> = tube
        .positions
        .iter()
        .map(|p| [p[0], p[2] + lift, -p[1]])
        .collect();
    append(&mut scene, &laid, &tube);
    for (mut lo, mut hi) in BOXES {
        lo[1] += BOX_LIFT;
        hi[1] += BOX_LIFT;
        let b = box_mesh(lo, hi, BOX_CELL);
        append(&mut scene, &b.positions, &b);
    }
    scene
}

/// A camera for [`demo_scene`]: a three-quarter view from the front right, looking down at
/// about 30°, fitted to the knot and the boxes (the ground runs out of the picture). Aspect 4:3
/// (the renderer adapts it to the picture).
pub fn demo_camera() -> Camera {
    let (az, el) = (28f64.to_radians(), 32f64.to_radians());
    let to_eye = [az.sin() * el.cos(), el.sin(), az.cos() * el.cos()];
    // The corners of the box around the knot and the boxes.
    let (lo, hi) = ([-4.9, 0.0, -4.6], [4.9, 2.7, 3.7]);
    let corners: Vec<V3> = (0..8)
        .map(|k| [0, 1, 2].map(|a| if k >> a & 1 == 0 { lo[a] } else { hi[a] }))
        .collect();
    let aim = Aim {
        view_dir: scale(to_eye, -1.0),
        up: [0.0, 1.0, 0.0],
    };
    Camera::fit(&corners, aim, 30.0, 4.0 / 3.0)
}

/// The trefoil knot curve at parameter `t` and its derivative.
fn trefoil(t: f64) -> (V3, V3) {
    let p = [
        t.sin() + 2.0 * (2.0 * t).sin(),
        t.cos() - 2.0 * (2.0 * t).cos(),
        -(3.0 * t).sin(),
    ];
    let d = [
        t.cos() + 4.0 * (2.0 * t).cos(),
        -t.sin() + 4.0 * (2.0 * t).sin(),
        -3.0 * (3.0 * t).cos(),
    ];
    (p, d)
}

/// A closed tube of radius `radius` around the trefoil knot, in the knot's own frame (lying in
/// its xy plane, z ∈ [−1 − radius, 1 + radius]): `rings × sides` vertices, one quad per ring
/// segment and side, wound outwards. `rings` and `sides` are raised to at least 3.
pub fn trefoil_tube(rings: usize, sides: usize, radius: f64) -> Mesh {
    let (n, m) = (rings.max(3), sides.max(3));
    let samples: Vec<(V3, V3)> = (0..=n)
        .map(|i| {
            let (p, d) = trefoil(TAU * i as f64 / n as f64);
            (p, normalize(d).unwrap_or([1.0, 0.0, 0.0]))
        })
        .collect();
    // Double-reflection RMF: reflect the frame across the bisector plane of each chord, then
    // across the plane that maps the reflected tangent onto the next tangent.
    let t0 = samples[0].1;
    let seed = if t0[2].abs() < 0.9 {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let mut r = vec![normalize(cross(cross(t0, seed), t0)).unwrap_or([0.0, 1.0, 0.0])];
    for i in 0..n {
        let (x0, t0) = samples[i];
        let (x1, t1) = samples[i + 1];
        let v1 = sub(x1, x0);
        let c1 = dot(v1, v1);
        let ri = r[i];
        let (rl, tl) = if c1 > 0.0 {
            (
                sub(ri, scale(v1, 2.0 / c1 * dot(v1, ri))),
                sub(t0, scale(v1, 2.0 / c1 * dot(v1, t0))),
            )
        } else {
            (ri, t0)
        };
        let v2 = sub(t1, tl);
        let c2 = dot(v2, v2);
        let next = if c2 > 0.0 {
            sub(rl, scale(v2, 2.0 / c2 * dot(v2, rl)))
        } else {
            rl
        };
        // Re-orthonormalize against rounding drift.
        r.push(normalize(sub(next, scale(t1, dot(next, t1)))).unwrap_or(next));
    }
    // The frame comes back around the closed curve turned by some angle: undo it gradually.
    let back = r[n];
    let twist = dot(cross(back, r[0]), t0).atan2(dot(back, r[0]));

    let mut positions = Vec::with_capacity(n * m);
    for (i, ((x, t), ri)) in samples.iter().zip(&r).take(n).enumerate() {
        let a = twist * i as f64 / n as f64;
        // Rotate r about t by a (Rodrigues; r ⊥ t).
        let u = add(scale(*ri, a.cos()), scale(cross(*t, *ri), a.sin()));
        let w = cross(*t, u);
        for j in 0..m {
            let th = TAU * j as f64 / m as f64;
            let offset = add(scale(u, th.cos()), scale(w, th.sin()));
            positions.push(add(*x, scale(offset, radius)));
        }
    }
    let idx = |i: usize, j: usize| ((i % n) * m + j % m) as u32;
    // Around the ring (θ) first, then along the knot: cross(∂θ, ∂t) points outwards for the
    // right-handed frame (t, u, t × u).
    let quads = (0..n).flat_map(|i| {
        (0..m).map(move |j| [idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j)])
    });
    Mesh::from_polygons(positions, quads)
}

/// A square grid at y = 0 over [−half_size, half_size]² in x and z with `quads × quads` cells,
/// wound so its normals point +y. `quads` is raised to at least 1.
pub fn ground_plane(half_size: f64, quads: usize) -> Mesh {
    let n = quads.max(1);
    let coord = |k: usize| -half_size + 2.0 * half_size * k as f64 / n as f64;
    let positions: Vec<V3> = (0..=n)
        .flat_map(|iz| (0..=n).map(move |ix| [coord(ix), 0.0, coord(iz)]))
        .collect();
    let idx = |ix: usize, iz: usize| (iz * (n + 1) + ix) as u32;
    // (x0,z0) → (x0,z1) → (x1,z1) → (x1,z0): cross(+z, +x) = +y.
    let faces = (0..n).flat_map(|iz| {
        (0..n).map(move |ix| {
            [
                idx(ix, iz),
                idx(ix, iz + 1),
                idx(ix + 1, iz + 1),
                idx(ix + 1, iz),
            ]
        })
    });
    Mesh::from_polygons(positions, faces)
}

/// A closed axis-aligned box `lo..hi`, each face a grid of cells no larger than `cell` (at
/// least 8 along each side), wound outwards. Faces do not share vertices.
pub fn box_mesh(lo: [f64; 3], hi: [f64; 3], cell: f64) -> Mesh {
    let d = sub(hi, lo);
    let (x, y, z) = ([d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]);
    // (origin, u, v) with cross(u, v) pointing out of the box.
    let faces = [
        ([hi[0], lo[1], lo[2]], y, z), // +x
        (lo, z, y),                    // −x
        ([lo[0], hi[1], lo[2]], z, x), // +y
        (lo, x, z),                    // −y
        ([lo[0], lo[1], hi[2]], x, y), // +z
        (lo, y, x),                    // −z
    ];
    let cells = |len: f64| {
        let c = if cell > 0.0 && cell.is_finite() {
            // The tolerance keeps 1.5 / 0.1 at 15 cells despite rounding.
            (len.abs() / cell - 1e-9).ceil()
        } else {
            0.0
        };
        (c as usize).clamp(8, 4096)
    };
    let mut mesh = Mesh {
        polygon_starts: vec![0],
        ..Mesh::default()
    };
    for (o, u, v) in faces {
        let (nu, nv) = (cells(length(u)), cells(length(v)));
        let base = mesh.positions.len() as u32;
        for j in 0..=nv {
            for i in 0..=nu {
                let p = add(
                    o,
                    add(
                        scale(u, i as f64 / nu as f64),
                        scale(v, j as f64 / nv as f64),
                    ),
                );
                mesh.positions.push(p);
            }
        }
        let idx = |i: usize, j: usize| base + (j * (nu + 1) + i) as u32;
        for j in 0..nv {
            for i in 0..nu {
                mesh.push_polygon(&[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]);
            }
        }
    }
    mesh
}

/// Appends `part`'s faces to `scene`, with `positions` replacing the part's own.
fn append(scene: &mut Mesh, positions: &[V3], part: &Mesh) {
    debug_assert_eq!(positions.len(), part.positions.len());
    let base = scene.positions.len() as u32;
    scene.positions.extend_from_slice(positions);
    let mut poly = Vec::new();
    for k in 0..part.face_count() {
        poly.clear();
        poly.extend(part.face(k).iter().map(|&i| i + base));
        scene.push_polygon(&poly);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ a · (b × c) / 6: the enclosed volume, positive when the triangles wind outwards.
    fn signed_volume(mesh: &Mesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                dot(a, cross(b, c)) / 6.0
            })
            .sum()
    }

    /// Every undirected edge is used by exactly two triangles, once in each direction.
    fn is_closed_and_consistently_wound(mesh: &Mesh) -> bool {
        let mut edges = std::collections::HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0u32) += 1;
            }
        }
        edges
            .iter()
            .all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
    }

    fn min_twice_area(mesh: &Mesh) -> f64 {
        mesh.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                length(cross(sub(b, a), sub(c, a)))
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn tube_is_closed_outward_and_has_the_volume_of_a_swept_disk() {
        let tube = trefoil_tube(TUBE_RINGS, TUBE_SIDES, TUBE_RADIUS);
        assert_eq!(tube.positions.len(), TUBE_RINGS * TUBE_SIDES);
        assert!(is_closed_and_consistently_wound(&tube));
        // Pappus: volume = π r² × curve length (the polygonal tube is a little smaller).
        let length: f64 = (0..TUBE_RINGS)
            .map(|i| {
                let a = trefoil(TAU * i as f64 / TUBE_RINGS as f64).0;
                let b = trefoil(TAU * (i + 1) as f64 / TUBE_RINGS as f64).0;
                length(sub(b, a))
            })
            .sum();
        let expected = std::f64::consts::PI * TUBE_RADIUS * TUBE_RADIUS * length;
        let v = signed_volume(&tube);
        assert!(v > 0.0, "tube winds inwards: volume {v}");
        assert!((v / expected - 1.0).abs() < 0.02, "{v} vs {expected}");
    }

    #[test]
    fn tube_rings_are_circles_around_the_curve_without_twist_jumps() {
        let (n, m) = (TUBE_RINGS, TUBE_SIDES);
        let tube = trefoil_tube(n, m, TUBE_RADIUS);
        for i in 0..n {
            let (c, _) = trefoil(TAU * i as f64 / n as f64);
            for j in 0..m {
                let d = length(sub(tube.positions[i * m + j], c));
                assert!((d - TUBE_RADIUS).abs() < 1e-9);
            }
            // Vertex j of ring i and of ring i + 1 stay close (no sudden twist, including the
            // welded seam from the last ring back to the first).
            let next = (i + 1) % n;
            let step = length(sub(tube.positions[next * m], tube.positions[i * m]));
            assert!(step < 0.2, "ring {i}: step {step}");
        }
    }

    #[test]
    fn boxes_are_closed_outward_with_their_volume() {
        let (lo, hi) = ([1.0, 0.0, -2.0], [2.5, 0.7, -1.0]);
        let b = box_mesh(lo, hi, 0.1);
        let v = signed_volume(&b);
        assert!((v - 1.5 * 0.7 * 1.0).abs() < 1e-9, "{v}");
        // Faces are separate grids, so check each face's normal instead of edge pairing.
        let center = [1.75, 0.35, -1.5];
        for t in &b.triangles {
            let [p, q, r] = t.map(|i| b.positions[i as usize]);
            let n = cross(sub(q, p), sub(r, p));
            assert!(dot(n, sub(p, center)) > 0.0, "inward face at {p:?}");
        }
        // Cells no larger than 0.1 and at least 8 a side: 15 × 8 × 10 cells, one vertex grid
        // per face.
        let verts = 2 * (9 * 11) + 2 * (11 * 16) + 2 * (16 * 9);
        assert_eq!(b.positions.len(), verts);
    }

    #[test]
    fn ground_normals_point_up() {
        let g = ground_plane(2.0, 10);
        assert_eq!(g.positions.len(), 121);
        assert_eq!(g.triangles.len(), 200);
        for t in &g.triangles {
            let [a, b, c] = t.map(|i| g.positions[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            assert!(n[1] > 0.0 && n[0] == 0.0 && n[2] == 0.0);
        }
    }

    #[test]
    fn demo_scene_is_valid_and_sized_as_documented() {
        let s = demo_scene();
        assert!(s.validate().is_ok(), "{:?}", s.validate());
        assert_eq!(s.info.dropped_degenerate_triangles, 0);
        assert!(
            (30_000..=60_000).contains(&s.positions.len()),
            "{}",
            s.positions.len()
        );
        assert!(min_twice_area(&s) > 1e-4);
        // Every vertex is used.
        let mut used = vec![false; s.positions.len()];
        for t in &s.triangles {
            for &i in t {
                used[i as usize] = true;
            }
        }
        assert!(used.iter().all(|&u| u));
        // Nothing below the ground; the tube's lowest point just above it.
        let (lo, hi) = s.bounds();
        assert_eq!(lo[1], 0.0);
        assert!(hi[1] > 2.0);
        let tube_low = s.positions[(GROUND_QUADS + 1).pow(2)..][..TUBE_RINGS * TUBE_SIDES]
            .iter()
            .fold(f64::INFINITY, |m, p| m.min(p[1]));
        assert!(tube_low > 0.0 && tube_low < 2.0 * TUBE_GAP, "{tube_low}");
    }

    #[test]
    fn knot_clears_the_boxes() {
        let s = demo_scene();
        let tube = &s.positions[(GROUND_QUADS + 1).pow(2)..][..TUBE_RINGS * TUBE_SIDES];
        for (lo, hi) in BOXES {
            for p in tube {
                let inside = (0..3).all(|a| p[a] > lo[a] - 0.05 && p[a] < hi[a] + 0.05);
                assert!(!inside, "tube vertex {p:?} inside box {lo:?}..{hi:?}");
            }
        }
    }

    #[test]
    fn demo_camera_sees_the_whole_knot() {
        let s = demo_scene();
        let view = demo_camera().view();
        let tube = &s.positions[(GROUND_QUADS + 1).pow(2)..][..TUBE_RINGS * TUBE_SIDES];
        for &p in tube {
            let v = view.view_point(p);
            assert!(v[2] > view.near);
            let [x, y] = view.ndc(v);
            assert!(x.abs() < 1.0 && y.abs() < 1.0);
        }
    }
}

/// The README's claim about the picture: with the default bake the ground is dark along the
/// boxes' feet (a contact shadow). The paper's disk sum has no visibility: the ground vertices
/// under a box's footprint come out mostly open (their hemisphere holds only the box's bottom
/// face, seen from behind), and the ground triangles passing under each wall fade from them:
/// the bright rim of the old hero picture.
#[cfg(test)]
mod contact_shadow_tests {
    use super::*;
    use crate::bake::{bake, BakeOptions, Preset, Range};

    /// Mean accessibility of the ground vertices whose distance to box `b`'s footprint lies in
    /// `band` (`(-1, 0)`: inside it).
    fn ground_band_mean(scene: &Mesh, ao: &[f32], b: usize, band: (f64, f64)) -> f64 {
        let (lo, hi) = BOXES[b];
        let ground = (GROUND_QUADS + 1) * (GROUND_QUADS + 1);
        let values: Vec<f64> = scene.positions[..ground]
            .iter()
            .zip(ao)
            .filter_map(|(p, &a)| {
                let dx = (lo[0] - p[0]).max(p[0] - hi[0]).max(0.0);
                let dz = (lo[2] - p[2]).max(p[2] - hi[2]).max(0.0);
                let d = dx.hypot(dz);
                (d > band.0 && d <= band.1).then_some(a as f64)
            })
            .collect();
        assert!(
            values.len() >= 8,
            "box {b}: {} vertices in {band:?}",
            values.len()
        );
        values.iter().sum::<f64>() / values.len() as f64
    }

    #[test]
    fn default_bake_darkens_the_ground_at_the_boxes_feet_and_the_paper_does_not() {
        let scene = demo_scene();
        let bake_with = |preset| {
            bake(&scene, &BakeOptions::from_preset(preset, Range::PAPER))
                .unwrap()
                .accessibility
        };
        let default = bake_with(Preset::default());
        let paper = bake_with(Preset::Paper);
        // Measured: under the free-standing boxes the default gives 0.01-0.03,
        // the paper 0.73-0.75; just outside (0-0.06) both about 0.5-0.58, 0.4-0.6 out 0.81-0.86.
        // (The first box stands under the knot, which shades its ground too.)
        for b in 1..BOXES.len() {
            let under = ground_band_mean(&scene, &default, b, (-1.0, 0.0));
            let foot = ground_band_mean(&scene, &default, b, (0.0, 0.12));
            let out = ground_band_mean(&scene, &default, b, (0.4, 0.6));
            assert!(
                under < 0.1,
                "default, box {b}: the ground under it is {under:.3}"
            );
            assert!(
                foot < out - 0.1,
                "default, box {b}: foot {foot:.3} not darker than farther out {out:.3}"
            );
            let paper_under = ground_band_mean(&scene, &paper, b, (-1.0, 0.0));
            assert!(
                paper_under > 0.5,
                "paper, box {b}: the ground under it is {paper_under:.3}, not the open value \
                 that makes the bright rim"
            );
        }
    }
}
