//! Tests of the point-based mode against known answers, the ray mode and the reference.

use super::*;
use crate::rays::RayOptions;
use crate::testing::{
    bits, disk, merge, nan_pattern, on_threads, plane, random_scene, scaled, uv_sphere,
};

/// [`crate::testing::receiver`] as an index.
fn receiver(mesh: &mut Mesh) -> usize {
    crate::testing::receiver(mesh) as usize
}

fn bake(mesh: &Mesh, splat: f32, range: Option<f64>) -> (Vec<f32>, PointStats) {
    let opts = PointOptions {
        range,
        splat,
        ..PointOptions::default()
    };
    bake_point_based(mesh, &opts, &|_, _| {})
}

#[test]
fn open_plane_is_exactly_one() {
    for range in [None, Some(0.3)] {
        let (v, s) = bake(&plane(8, 0.0), DEFAULT_SPLAT, range);
        assert!(v.iter().all(|&a| a == 1.0), "{range:?}: {v:?}");
        assert_eq!(
            s.counts.triangles, 0,
            "every triangle is below the tangent planes"
        );
    }
}

#[test]
fn inside_of_a_closed_sphere_is_zero_and_outside_is_one() {
    for range in [None, Some(2.5)] {
        let (v, s) = bake(&uv_sphere(1.0, 12, 24, true), DEFAULT_SPLAT, range);
        assert!(v.iter().all(|&a| a == 0.0), "{range:?}: {v:?}");
        assert_eq!(s.counts.receivers_covered, v.len() as u64);
        let (v, _) = bake(&uv_sphere(1.0, 12, 24, false), DEFAULT_SPLAT, range);
        assert!(v.iter().all(|&a| a == 1.0), "{range:?}: {v:?}");
    }
}

#[test]
fn facing_disk_blocks_its_analytic_fraction() {
    // An on-axis disk of radius R at height h blocks R²/(h² + R²) of the cosine hemisphere.
    // 256 stratified directions: within ~1/256 per stratum crossing the rim, so 0.02. (Much
    // larger splat angles than the default are less accurate: at 0.3 this disk came out 0.61
    // instead of 0.50; the README shows the trade on the shared meshes.)
    for (r, h) in [(1.0, 1.0), (0.5, 1.5), (2.0, 0.7)] {
        let mut mesh = disk(r, h, 64, 8);
        let v0 = receiver(&mut mesh);
        let he = h - 1e-4 * mesh.scene_length();
        let want = 1.0 - r * r / (he * he + r * r);
        for splat in [0.0, 0.5 * DEFAULT_SPLAT, DEFAULT_SPLAT] {
            let got = bake(&mesh, splat, None).0[v0] as f64;
            assert!(
                (got - want).abs() < 0.02,
                "R {r}, h {h}, splat {splat}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn a_hidden_occluder_does_not_count_twice() {
    // Two parallel disks over the receiver, the upper one wholly behind the lower one: the
    // lower alone decides. Disk sums would add both form factors.
    let mut one = disk(1.0, 1.0, 64, 8);
    let v0 = receiver(&mut one);
    let two = merge(&one, &disk(0.8, 2.0, 64, 8));
    for splat in [0.0, DEFAULT_SPLAT] {
        let a = bake(&one, splat, None).0[v0];
        let b = bake(&two, splat, None).0[v0];
        assert!(a > 0.4 && a < 0.6, "{a}");
        assert_eq!(a, b, "splat {splat}");
    }
}

#[test]
fn range_cutoff_counts_only_surfaces_within_range() {
    let mut mesh = plane(8, 1.0);
    mesh.positions.iter_mut().for_each(|p| {
        p[0] *= 10.0;
        p[1] *= 10.0;
    });
    let v0 = receiver(&mut mesh);
    let he = 1.0 - 1e-4 * mesh.scene_length();
    assert_eq!(bake(&mesh, DEFAULT_SPLAT, Some(0.99 * he)).0[v0], 1.0);
    for r in [1.01 * he, 2.0 * he] {
        // Directions with cos θ ≥ h/R reach the plane within R: a fraction 1 − (h/R)².
        let want = (he / r).powi(2);
        let got = bake(&mesh, DEFAULT_SPLAT, Some(r)).0[v0] as f64;
        assert!(
            got < 1.0 && (got - want).abs() < 0.02,
            "R {r}: {got} vs {want}"
        );
    }
}

#[test]
fn without_splats_it_is_the_ray_mode_at_256_rays() {
    let mesh = random_scene();
    for range in [None, Some(0.2)] {
        let (ours, stats) = bake(&mesh, 0.0, range);
        assert_eq!(stats.counts.splats, 0);
        let opts = RayOptions {
            rays: 256,
            range,
            ..RayOptions::default()
        };
        // The ray tracer with point-based's shifts (it seeds by position itself).
        let rays = crate::rays::bake_rays_seeded_by_index(&mesh, &opts);
        let mut differ = 0;
        for (a, b) in ours.iter().zip(&rays) {
            if a.to_bits() != b.to_bits() {
                differ += 1;
                // A grazing direction or two, at an edge.
                assert!((a - b).abs() <= 2.0 / 256.0, "{a} vs {b}");
            }
        }
        assert!(
            differ <= ours.len() / 50,
            "{range:?}: {differ} of {}",
            ours.len()
        );
        assert!(ours.iter().any(|&a| a < 0.9));
    }
}

#[test]
fn coverage_culling_never_changes_results() {
    // A node is culled only when every direction towards it is covered already; what it holds
    // could only add to covered pixels. Compare with walks that never cull, bit for bit, with
    // and without disks, at both ranges; and check that culling happened.
    let scenes = [random_scene(), uv_sphere(1.0, 12, 24, true), {
        let mut m = merge(&random_scene(), &plane(8, 0.6));
        m.positions.push([0.0, 0.0, 0.3]);
        m
    }];
    let (mut culled, mut full) = ([0u64; 3], [0u64; 3]);
    for (i, mesh) in scenes.iter().enumerate() {
        let e = Elements::from_mesh(mesh);
        for range in [None, Some(0.4)] {
            for splat in [0.0, DEFAULT_SPLAT] {
                let opts = PointOptions {
                    range,
                    splat,
                    ..PointOptions::default()
                };
                let job = Job::new(mesh, &e, &e, &|_, _| {});
                let (on, s_on) = solve_with::<false, true>(job, &opts).into_pair();
                let (off, s_off) = solve_with::<false, false>(job, &opts).into_pair();
                assert_eq!(bits(&on), bits(&off), "scene {i}, {range:?}, splat {splat}");
                assert_eq!(s_off.counts.nodes_culled_covered, 0);
                culled[i] += s_on.counts.nodes_culled_covered;
                full[i] += s_on.counts.receivers_covered;
            }
        }
    }
    // Not vacuous: the open scenes cull, and the closed sphere stops early (every direction
    // covered) instead.
    assert!(culled[0] > 0 && culled[2] > 0, "{culled:?}");
    assert!(full[1] > 0, "{full:?}");
}

#[test]
fn hidden_geometry_below_the_ground_changes_nothing() {
    // A sheet under the ground plane is below every ground vertex's tangent plane.
    let base = random_scene();
    let hidden = merge(&base, &{
        let mut m = plane(6, -0.05);
        m.positions
            .iter_mut()
            .for_each(|p| p[2] = -0.05 - 0.01 * p[0]);
        m
    });
    let (a, _) = bake(&base, DEFAULT_SPLAT, None);
    let (b, _) = bake(&hidden, DEFAULT_SPLAT, None);
    // The ground's own vertices (the first 17²) see the same.
    assert_eq!(a[..289], b[..289]);
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let mesh = random_scene();
    let run = |threads| {
        bits(&on_threads(threads, || {
            bake(&mesh, DEFAULT_SPLAT, Some(0.3)).0
        }))
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
}

#[test]
fn vertices_without_element_are_nan_and_order_is_kept() {
    let mesh = nan_pattern();
    let (v, _) = bake(&mesh, DEFAULT_SPLAT, None);
    assert_eq!(v.len(), 7);
    assert!(v[0].is_nan() && v[3].is_nan());
    assert!(v[4..].iter().all(|&a| a == 1.0), "{v:?}");
}

#[test]
fn splats_replace_far_triangles() {
    // Many small triangles far above: with splats, far fewer are drawn, and the value moves
    // by little.
    let mut mesh = plane(32, 3.0);
    let v0 = receiver(&mut mesh);
    let (exact, se) = bake(&mesh, 0.0, None);
    let (approx, sa) = bake(&mesh, 0.3, None);
    assert!(
        sa.counts.splats > 0 && sa.counts.triangles * 4 < se.counts.triangles,
        "{sa:?} {se:?}"
    );
    assert!(
        (exact[v0] - approx[v0]).abs() < 0.05,
        "{} vs {}",
        exact[v0],
        approx[v0]
    );
}

#[test]
fn scale_does_not_change_results() {
    let mesh = random_scene();
    let (a, _) = bake(&mesh, DEFAULT_SPLAT, Some(0.2));
    for s in [1e-20, 1e20] {
        let (b, _) = bake(&scaled(&mesh, s), DEFAULT_SPLAT, Some(0.2 * s));
        // The bake runs in the normalized frame; rounding of the frame may move a grazing
        // direction or two.
        let differ = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| (**x - **y).abs() > 2.0 / 256.0)
            .count();
        assert_eq!(differ, 0, "scale {s}");
    }
}

#[test]
fn degenerate_and_tiny_meshes_do_not_panic() {
    // A single triangle, a needle, all corners coincident, and a triangle seen edge-on by
    // its own vertices: values are 1 (nothing above any tangent plane) or NaN (no element).
    let cases = [
        Mesh::from_polygons(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            [[0u32, 1, 2]],
        ),
        Mesh::from_polygons(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 1e-30, 0.0]],
            [[0u32, 1, 2]],
        ),
        Mesh::from_polygons(vec![[1.0, 1.0, 1.0]; 3], [[0u32, 1, 2]]),
    ];
    for (i, m) in cases.iter().enumerate() {
        for range in [None, Some(0.5)] {
            for splat in [0.0, DEFAULT_SPLAT, 10.0] {
                let (v, _) = bake(m, splat, range);
                assert_eq!(v.len(), 3);
                assert!(v.iter().all(|&a| a.is_nan() || a == 1.0), "case {i}: {v:?}");
            }
        }
    }
}
