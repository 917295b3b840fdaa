//! Bent normals and thickness ([`obscura::bake::bake_with_bent_normals`],
//! [`obscura::bake::bake_thickness`]) against known answers.

use obscura::bake::{bake, bake_thickness, bake_with_bent_normals, BakeOptions, Method, Range};
use obscura::mesh::Mesh;
use obscura::testing::{bits, nan_pattern, on_threads, plane, random_soup, uv_sphere};

const ALL: [Method; 5] = [
    Method::Rays,
    Method::PointBased,
    Method::Octree,
    Method::Brute,
    Method::Hierarchy,
];

fn options(method: Method, range: Range, rays: u32) -> BakeOptions {
    BakeOptions {
        range,
        ..BakeOptions::of(method)
    }
    .with_tracer(|t| t.rays = rays)
}

fn angle_deg(a: [f32; 3], b: [f64; 3]) -> f64 {
    let d: f64 = (0..3).map(|k| a[k] as f64 * b[k]).sum();
    let la = (0..3).map(|k| (a[k] as f64).powi(2)).sum::<f64>().sqrt();
    let lb = (0..3).map(|k| b[k].powi(2)).sum::<f64>().sqrt();
    (d / (la * lb)).clamp(-1.0, 1.0).acos().to_degrees()
}

fn unit(v: [f32; 3]) -> bool {
    let l = v.iter().map(|c| c * c).sum::<f32>().sqrt();
    (l - 1.0).abs() < 1e-5
}

#[test]
fn bent_normals_leave_the_ao_bit_identical_for_every_method() {
    let mesh = random_soup(300, 5);
    for method in ALL {
        let o = options(method, Range::Relative(0.3), 32);
        let plain = bake(&mesh, &o).unwrap();
        let (with, bent) = bake_with_bent_normals(&mesh, &o, &|_, _| {}).unwrap();
        assert_eq!(
            bits(&plain.accessibility),
            bits(&with.accessibility),
            "{method}"
        );
        assert_eq!(bent.directions.len(), mesh.positions.len());
        assert_eq!(bent.stats.approximate, method.sum().is_some(), "{method}");
        for (a, b) in with.accessibility.iter().zip(&bent.directions) {
            assert_eq!(a.is_nan(), b[0].is_nan(), "{method}");
            assert!(a.is_nan() || unit(*b), "{method}: {b:?}");
        }
    }
}

#[test]
fn bent_normals_do_not_depend_on_thread_count() {
    let mesh = random_soup(400, 9);
    for method in ALL {
        let o = options(method, Range::Relative(0.3), 16);
        let run = |t| {
            on_threads(t, || {
                let b = bake_with_bent_normals(&mesh, &o, &|_, _| {}).unwrap().1;
                b.directions
                    .iter()
                    .flatten()
                    .map(|c| c.to_bits())
                    .collect::<Vec<_>>()
            })
        };
        let one = run(1);
        assert_eq!(one, run(2), "{method}");
        assert_eq!(one, run(3), "{method}");
    }
}

#[test]
fn bent_normals_are_nan_where_the_ao_is() {
    let mesh = nan_pattern();
    for method in ALL {
        let (r, b) =
            bake_with_bent_normals(&mesh, &options(method, Range::Infinite, 8), &|_, _| {})
                .unwrap();
        for (k, (a, n)) in r.accessibility.iter().zip(&b.directions).enumerate() {
            assert_eq!(a.is_nan(), n.iter().all(|c| c.is_nan()), "{method} {k}");
        }
        assert!(r.accessibility[0].is_nan(), "{method}");
    }
}

#[test]
fn an_open_planes_bent_normal_is_its_normal() {
    // Disk methods: coplanar emitters have zero form factor, so the sum is empty and the bent
    // normal is the normal exactly. Rays and point-based: the mean of the hemisphere's
    // cosine-weighted directions, n up to sampling error: a shifted 4096-point Hammersley set
    // integrates the smooth sin θ cos φ to well under 1e-3; the micro-buffer's 256 to ~1e-2.
    let mesh = plane(6, 0.0);
    for (method, rays, tol) in [
        (Method::Rays, 4096, 1e-3),
        (Method::PointBased, 64, 1.5e-2),
        (Method::Octree, 64, 0.0),
        (Method::Brute, 64, 0.0),
        (Method::Hierarchy, 64, 0.0),
    ] {
        let o = options(method, Range::Infinite, rays);
        let (r, b) = bake_with_bent_normals(&mesh, &o, &|_, _| {}).unwrap();
        assert!(r.accessibility.iter().all(|&a| a == 1.0), "{method}");
        let worst = b
            .directions
            .iter()
            .map(|d| (d[0].powi(2) + d[1].powi(2)).sqrt())
            .fold(0.0f32, f32::max);
        println!("{method}: worst tangential component {worst:.2e}");
        assert!(worst <= tol, "{method}: {worst}");
        assert!(b.directions.iter().all(|d| d[2] > 0.99), "{method}");
    }
}

/// A floor `z = 0` (`x ∈ [0, W]`) and a wall `x = 0` (`z ∈ [0, W]`), both `y ∈ [−W, W]`,
/// facing into the quarter-space `x, z > 0`, meeting at the crease vertex 0 at the origin;
/// and a small receiver triangle lying on the floor at `(d, 0, 0)` (vertex 1 of the mesh + 10).
fn inner_corner(w: f64, d: f64) -> (Mesh, u32) {
    let positions = vec![
        [0.0, 0.0, 0.0],
        [0.0, -w, 0.0],
        [w, -w, 0.0],
        [w, w, 0.0],
        [0.0, w, 0.0],
        [0.0, w, w],
        [0.0, -w, w],
        [d, 0.0, 0.0],
        [d + 1e-3, 0.0, 0.0],
        [d, 1e-3, 0.0],
    ];
    let mesh = Mesh::from_polygons(
        positions,
        [
            vec![0u32, 1, 2, 3, 4], // floor, normal +z
            vec![0, 4, 5, 6, 1],    // wall, normal +x
            vec![7, 8, 9],          // the receiver on the floor, normal +z
        ],
    );
    (mesh, 7)
}

#[test]
fn at_the_bottom_of_an_inner_corner_the_bent_normal_tilts_toward_the_opening() {
    let (mesh, floor_point) = inner_corner(1000.0, 1.0);
    let o = options(Method::Rays, Range::Infinite, 4096);
    let (r, b) = bake_with_bent_normals(&mesh, &o, &|_, _| {}).unwrap();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    // The crease vertex: its normal is the bisector (the floor's and wall's area-weighted
    // sum); what it sees open is the quarter-space, symmetric about the bisector, so the bent
    // normal is the bisector: tilted 45° from the floor's normal toward the opening. Its
    // accessibility is the hemisphere less two caps cut by planes at 45° to the normal, each
    // (1 − cos 45°)/2 of the cosine-weighted measure: cos 45°.
    let crease = b.directions[0];
    let tilt = angle_deg(crease, [0.0, 0.0, 1.0]);
    let off = angle_deg(crease, [s, 0.0, s]);
    println!(
        "crease: {crease:?}, tilt {tilt:.3}°, off bisector {off:.3}°, AO {}",
        r.accessibility[0]
    );
    // Sampling error: the 4096 rays' stratified estimate of a mean with a discontinuity (the
    // walls' edges) is good to a few 1e-3 per component, under 0.5°; the finite walls (W = 1000
    // from the crease) hide under 1e-3 of the hemisphere.
    assert!(
        off < 0.5,
        "crease bent normal {crease:?} is {off}° off the bisector"
    );
    assert!(
        (r.accessibility[0] as f64 - s).abs() < 3e-3,
        "{}",
        r.accessibility[0]
    );
    // A point on the floor 1 from the wall (W = 1000: the wall is 1000 high and 2000 wide; the
    // grazing directions that escape past its edges are ~5e-4 of the hemisphere): its open
    // directions are the half of its hemisphere with x > 0. Their cosine-weighted mean has
    // x : z = (∫ sin²θ cos θ dθ · ∫ cos φ dφ) : (∫ cos²θ sin θ dθ · π) = (2/3) : (π/3), so it
    // tilts atan(2/π) = 32.48° toward the opening, in the xz-plane.
    let p = b.directions[floor_point as usize];
    let want = (2.0 / std::f64::consts::PI).atan().to_degrees();
    let tilt = angle_deg(p, [0.0, 0.0, 1.0]);
    println!(
        "floor point: {p:?}, tilt {tilt:.3}° (want {want:.3}°), AO {}",
        r.accessibility[floor_point as usize]
    );
    assert!(p[0] > 0.0 && p[1].abs() < 1e-2, "{p:?}");
    assert!((tilt - want).abs() < 0.5, "tilt {tilt}° vs {want}°");
    assert!((r.accessibility[floor_point as usize] - 0.5).abs() < 3e-3);

    // Point-based (256 directions, exact triangles at splat 0): the same within its coarser
    // sampling (256 directions: ~1° per component).
    let o = options(Method::PointBased, Range::Infinite, 64).with_splat(0.0);
    let (_, b) = bake_with_bent_normals(&mesh, &o, &|_, _| {}).unwrap();
    let p = b.directions[floor_point as usize];
    let tilt = angle_deg(p, [0.0, 0.0, 1.0]);
    let off = angle_deg(b.directions[0], [s, 0.0, s]);
    println!("point-based: floor point {p:?} tilt {tilt:.3}°, crease off {off:.3}°");
    assert!((tilt - want).abs() < 2.0, "point-based: {tilt}° vs {want}°");
    assert!(off < 2.0, "point-based: crease {off}°");
}

/// [`inner_corner`] as grids of `cells` squares of side `h` per unit of extent, so that the
/// disk methods have elements on the wall near the point: floor `x ∈ [0, w]`, wall
/// `z ∈ [0, w]`, both `y ∈ [−w, w]`; returns the mesh and the floor vertex at `(d, 0, 0)`.
fn inner_corner_grid(w: f64, h: f64, d: f64) -> (Mesh, u32) {
    let n = (w / h).round() as u32;
    let mut positions = Vec::new();
    // Row a (0..=n) across the crease: a < 0 ... the wall then the floor, sharing a = 0.
    let col = |a: i64, j: u32| ((a + n as i64) as u32) * (2 * n + 1) + j;
    for a in -(n as i64)..=n as i64 {
        for j in 0..=2 * n {
            let y = j as f64 * h - w;
            positions.push(if a <= 0 {
                [0.0, y, -a as f64 * h]
            } else {
                [a as f64 * h, y, 0.0]
            });
        }
    }
    let mut quads = Vec::new();
    for a in -(n as i64)..n as i64 {
        for j in 0..2 * n {
            // Wound so that the floor faces +z and the wall +x.
            quads.push(vec![
                col(a, j),
                col(a + 1, j),
                col(a + 1, j + 1),
                col(a, j + 1),
            ]);
        }
    }
    let k = (d / h).round() as i64;
    (Mesh::from_polygons(positions, quads), col(k, n))
}

#[test]
fn the_disk_methods_bent_normal_tilts_toward_the_opening_too() {
    // Bunnell's `n − Σ F·d̂` has no visibility and starts from n, not the hemisphere's own
    // mean ⅔·n: it tilts the right way, by an amount it only approximates (documented).
    let (mesh, floor_point) = inner_corner_grid(8.0, 0.25, 1.0);
    let p0 = mesh.positions[floor_point as usize];
    assert_eq!(p0, [1.0, 0.0, 0.0]);
    for method in [Method::Octree, Method::Brute, Method::Hierarchy] {
        let (_, b) =
            bake_with_bent_normals(&mesh, &options(method, Range::Infinite, 64), &|_, _| {})
                .unwrap();
        let p = b.directions[floor_point as usize];
        let tilt = angle_deg(p, [0.0, 0.0, 1.0]);
        println!("{method}: floor point {p:?} tilt {tilt:.3}°");
        assert!(p[0] > 0.0 && p[1].abs() < 1e-2, "{method}: {p:?}");
        assert!(tilt > 5.0 && tilt < 60.0, "{method}: tilt {tilt}°");
    }
}

#[test]
fn a_spheres_thickness_is_its_analytic_value() {
    // From inside a sphere of radius R, the ray at angle θ from the inward normal leaves
    // through the far side after the chord 2R·cos θ: it counts as open when the chord is longer
    // than the range r, i.e. cos θ > r/2R, a cosine-weighted fraction 1 − (r/2R)² (0 for
    // r ≥ 2R). Tolerance: the 1024 rays per vertex (a stratified estimate of a smooth
    // cap, ~1e-3) and the facets (128 segments: the surface lies within R(1 − cos(π/128)) ≈
    // 3e-4 R inside the sphere), far below the differences between ranges tested.
    let r = 1.0;
    let mesh = uv_sphere(r, 64, 128, false);
    for (range, want) in [
        (1.0, 0.75),
        (0.5, 1.0 - 0.0625),
        (1.6, 1.0 - 0.64),
        (2.5, 0.0),
    ] {
        let o = options(Method::Rays, Range::Absolute(range * r), 1024);
        let t = bake_thickness(&mesh, &o, &|_, _| {}).unwrap();
        assert_eq!(t.values.len(), mesh.positions.len());
        assert_eq!(t.stats.rays, 1024);
        // The poles' fans are skewed; the rest are checked one by one.
        let worst = t.values[1..t.values.len() - 1]
            .iter()
            .map(|&v| (v as f64 - want).abs())
            .fold(0.0, f64::max);
        println!(
            "range {range}: mean {:.5} want {want:.5} worst {worst:.2e}",
            t.stats.mean
        );
        assert!(worst < 1e-2, "range {range}: worst {worst}");
        assert!(
            (t.stats.mean - want).abs() < 3e-3,
            "range {range}: {}",
            t.stats.mean
        );
    }
    // The outside of the sphere is open (its AO is 1), while the thickness is not.
    let o = options(Method::Rays, Range::Absolute(r), 64);
    assert!(bake(&mesh, &o)
        .unwrap()
        .accessibility
        .iter()
        .all(|&a| a == 1.0));
}

#[test]
fn thickness_uses_rays_whatever_the_method() {
    let mesh = uv_sphere(1.0, 16, 32, false);
    let rays = bake_thickness(
        &mesh,
        &options(Method::Rays, Range::Absolute(1.0), 64),
        &|_, _| {},
    )
    .unwrap();
    for method in [Method::Octree, Method::PointBased] {
        let other = bake_thickness(
            &mesh,
            &options(method, Range::Absolute(1.0), 64),
            &|_, _| {},
        )
        .unwrap();
        assert_eq!(bits(&rays.values), bits(&other.values), "{method}");
        assert_eq!(other.stats.method, Method::Rays);
    }
    // An open plane has nothing behind it either: thickness 1.
    let t = bake_thickness(
        &plane(4, 0.0),
        &options(Method::Rays, Range::Infinite, 16),
        &|_, _| {},
    )
    .unwrap();
    assert!(t.values.iter().all(|&v| v == 1.0));
}
