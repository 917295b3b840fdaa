//! The solver against known answers, and the octree against brute force.

use obscura::bake::{bake, BakeOptions, Grouping, Method, Range};
use obscura::element::Elements;
use obscura::octree::Octree;
use obscura::testing::{bits, merge, on_threads, plane, random_soup, shared_mesh, uv_sphere};

fn opts(method: Method, range: Range, hemisphere_test: bool) -> BakeOptions {
    BakeOptions {
        range,
        ..BakeOptions::of(method)
    }
    .with_disk(|k| k.hemisphere_test = hemisphere_test)
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            assert_eq!(x.is_nan(), y.is_nan(), "NaN pattern differs");
            if x.is_nan() {
                0.0
            } else {
                (x - y).abs()
            }
        })
        .fold(0.0, f32::max)
}

#[test]
fn a_single_plane_is_fully_open() {
    let mesh = plane(20, 0.0);
    for method in [Method::Brute, Method::Octree] {
        let r = bake(&mesh, &opts(method, Range::Infinite, true)).unwrap();
        assert!(r.accessibility.iter().all(|&a| a == 1.0), "{method}");
    }
}

#[test]
fn the_inside_of_a_closed_sphere_is_fully_occluded() {
    let mesh = uv_sphere(1.0, 24, 48, true);
    let r = bake(&mesh, &opts(Method::Octree, Range::Infinite, true)).unwrap();
    let max = r.accessibility.iter().cloned().fold(0.0f32, f32::max);
    // The disk sum only approximates the exact answer 0: near neighbours are underestimated by the
    // +A in eq. 1's denominator. Measured: max 0.0.
    assert!(max < 0.05, "max accessibility inside a sphere {max}");
    // And from outside, a convex sphere is fully open.
    let out = bake(
        &uv_sphere(1.0, 24, 48, false),
        &opts(Method::Octree, Range::Infinite, true),
    )
    .unwrap();
    assert!(out.accessibility.iter().all(|&a| a == 1.0));
}

#[test]
fn octree_equals_brute_on_random_scenes() {
    for seed in 0..6 {
        let mesh = random_soup(400, seed);
        for range in [
            Range::Infinite,
            Range::PAPER,
            Range::Relative(0.3),
            Range::Absolute(0.05),
        ] {
            let brute = bake(&mesh, &opts(Method::Brute, range, true)).unwrap();
            for hemi in [false, true] {
                for grouping in [
                    Grouping::PerLeaf,
                    Grouping::PerReceiver,
                    Grouping::PerNode(32),
                ] {
                    for leaf_size in [1, 3, 10, 64] {
                        let o = opts(Method::Octree, range, hemi).with_disk(|k| {
                            k.grouping = grouping;
                            k.leaf_size = leaf_size;
                        });
                        let oct = bake(&mesh, &o).unwrap();
                        let d = max_abs_diff(&brute.accessibility, &oct.accessibility);
                        assert!(
                            d <= 1e-5,
                            "seed {seed} {range} hemi {hemi} {grouping:?} leaf {leaf_size}: {d}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn octree_equals_brute_on_shared_meshes() {
    for name in ["teapot", "suzanne", "spot", "cow", "fandisk", "rocker-arm"] {
        let mesh = shared_mesh(name);
        for range in [Range::Infinite, Range::PAPER] {
            let brute = bake(&mesh, &opts(Method::Brute, range, true)).unwrap();
            let oct = bake(&mesh, &opts(Method::Octree, range, true)).unwrap();
            let d = max_abs_diff(&brute.accessibility, &oct.accessibility);
            assert!(d <= 1e-5, "{name} {range}: max |octree − brute| = {d}");
            assert!(oct.stats.traversal.pairs_evaluated < brute.stats.traversal.pairs_evaluated);
        }
    }
}

#[test]
fn hemisphere_test_changes_counts_not_values() {
    let mesh = shared_mesh("teapot");
    for range in [Range::Infinite, Range::PAPER] {
        let off = bake(&mesh, &opts(Method::Octree, range, false)).unwrap();
        let on = bake(&mesh, &opts(Method::Octree, range, true)).unwrap();
        // Culled emitters contribute exactly 0, but spans split differently: summation order only.
        assert!(max_abs_diff(&off.accessibility, &on.accessibility) <= 1e-5);
        assert!(on.stats.traversal.nodes_culled_hemisphere > 0);
        assert_eq!(off.stats.traversal.nodes_culled_hemisphere, 0);
        assert!(on.stats.traversal.pairs_evaluated < off.stats.traversal.pairs_evaluated);
    }
}

#[test]
fn results_are_bit_identical_for_any_thread_count() {
    let mesh = shared_mesh("cow");
    let run = |threads: usize, method: Method| {
        on_threads(threads, || {
            bake(&mesh, &opts(method, Range::PAPER, true))
                .unwrap()
                .accessibility
        })
    };
    for method in [Method::Brute, Method::Octree] {
        let one = run(1, method);
        for threads in [2, 3] {
            assert_eq!(
                bits(&one),
                bits(&run(threads, method)),
                "{method} differs between 1 and {threads} threads"
            );
        }
    }
}

#[test]
fn octree_is_valid_on_shared_meshes_and_degenerate_inputs() {
    for name in ["teapot", "suzanne"] {
        let e = Elements::from_mesh(&shared_mesh(name));
        for leaf in [1, 10, 100] {
            Octree::build(&e, leaf).validate().unwrap();
        }
    }
    // Many coincident elements: the deepest level holds them all in one leaf.
    let mut mesh = random_soup(50, 7);
    let p = mesh.positions[0];
    for q in mesh.positions.iter_mut().skip(1).step_by(2) {
        *q = p;
    }
    let e = Elements::from_mesh(&mesh);
    Octree::build(&e, 2).validate().unwrap();
}

#[test]
fn vertices_without_elements_are_nan_and_keep_their_place() {
    // Vertex 1 is unused; output keeps four values in input order.
    let mesh = obscura::mesh::Mesh::from_polygons(
        vec![
            [0.0, 0.0, 0.0],
            [9.0, 9.0, 9.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        ],
        [[0u32, 2, 3]],
    );
    let r = bake(&mesh, &BakeOptions::default()).unwrap();
    assert_eq!(r.accessibility.len(), 4);
    assert!(r.accessibility[1].is_nan());
    assert_eq!(r.accessibility[0], 1.0);
}

#[test]
fn passes_and_emitter_sides_equal_brute_force() {
    use obscura::bake::{EmitterSide, PassCombine};
    let mesh = random_soup(300, 11);
    for side in [EmitterSide::Front, EmitterSide::Back, EmitterSide::Both] {
        for (passes, combine) in [
            (1, PassCombine::Last),
            (2, PassCombine::Last),
            (3, PassCombine::MeanOfLastTwo),
        ] {
            for range in [Range::Infinite, Range::PAPER] {
                let o = opts(Method::Brute, range, true).with_disk(|k| {
                    k.passes = passes;
                    k.combine = combine;
                    k.emitter_side = side;
                });
                let brute = bake(&mesh, &o).unwrap();
                let oct = bake(&mesh, &(o.with_method(Method::Octree))).unwrap();
                let d = max_abs_diff(&brute.accessibility, &oct.accessibility);
                assert!(d <= 1e-5, "{side} passes {passes} {range}: {d}");
            }
        }
    }
}

/// Two parallel facing squares: with the front convention each shadows the other; with the
/// back convention neither does (each sees the other's front); `both` equals `front` here.
#[test]
fn emitter_side_conventions_on_facing_squares() {
    use obscura::bake::EmitterSide;
    // Squares of side 2, half their side apart.
    let mut top = plane(6, 1.0);
    obscura::mesh::orientation::flip(&mut top); // faces down, towards the bottom square
    let mesh = merge(&plane(6, 0.0), &top);
    let run = |side| {
        bake(
            &mesh,
            &(opts(Method::Brute, Range::Infinite, true).with_disk(|k| {
                k.emitter_side = side;
            })),
        )
        .unwrap()
        .accessibility
    };
    let front = run(EmitterSide::Front);
    let back = run(EmitterSide::Back);
    let both = run(EmitterSide::Both);
    assert!(
        front.iter().all(|&a| a < 0.9),
        "front: facing squares must shadow each other"
    );
    assert!(
        back.iter().all(|&a| a == 1.0),
        "back: a facing front face casts nothing"
    );
    assert_eq!(max_abs_diff(&front, &both), 0.0);
}

/// A second pass weights each emitter by its first-pass accessibility, so it can only lighten.
#[test]
fn a_second_pass_lightens() {
    use obscura::bake::PassCombine;
    let mesh = shared_mesh("suzanne");
    let one = bake(&mesh, &opts(Method::Octree, Range::Infinite, true))
        .unwrap()
        .accessibility;
    let two = bake(
        &mesh,
        &(opts(Method::Octree, Range::Infinite, true).with_disk(|k| {
            k.passes = 2;
            k.combine = PassCombine::Last;
        })),
    )
    .unwrap()
    .accessibility;
    let mean = bake(
        &mesh,
        &(opts(Method::Octree, Range::Infinite, true).with_disk(|k| {
            k.passes = 2;
        })),
    )
    .unwrap()
    .accessibility;
    for k in 0..one.len() {
        if one[k].is_nan() {
            continue;
        }
        assert!(
            two[k] >= one[k] - 1e-6,
            "vertex {k}: {} < {}",
            two[k],
            one[k]
        );
        assert!((mean[k] - 0.5 * (one[k] + two[k])).abs() < 1e-6);
    }
}

#[test]
fn hierarchy_with_theta_zero_equals_brute() {
    let mesh = random_soup(300, 5);
    for range in [Range::Infinite, Range::PAPER] {
        let brute = bake(&mesh, &opts(Method::Brute, range, true)).unwrap();
        let h = bake(
            &mesh,
            &(opts(Method::Hierarchy, range, true).with_theta(0.0)),
        )
        .unwrap();
        assert_eq!(h.stats.traversal.nodes_aggregated, 0);
        assert!(max_abs_diff(&brute.accessibility, &h.accessibility) <= 1e-5);
    }
}

#[test]
fn hierarchy_error_shrinks_with_theta_and_work_drops() {
    let mesh = shared_mesh("rocker-arm");
    let brute = bake(&mesh, &opts(Method::Brute, Range::Infinite, true)).unwrap();
    let mut last_rmse = f64::INFINITY;
    let mut last_pairs = 0;
    for theta in [0.6f32, 0.3, 0.1] {
        let h = bake(
            &mesh,
            // Small groups, so that small θ is not made conservative by a large group box.
            &opts(Method::Hierarchy, Range::Infinite, true)
                .with_theta(theta)
                .with_disk(|k| k.grouping = Grouping::PerNode(32)),
        )
        .unwrap();
        let c = obscura::bake::compare::compare(&brute.accessibility, &h.accessibility).unwrap();
        assert!(
            c.rmse < last_rmse,
            "theta {theta}: rmse {} not below {last_rmse}",
            c.rmse
        );
        assert!(h.stats.traversal.pairs_evaluated > last_pairs);
        assert!(h.stats.traversal.pairs_evaluated < brute.stats.traversal.pairs_evaluated / 4);
        last_rmse = c.rmse;
        last_pairs = h.stats.traversal.pairs_evaluated;
    }
    // Measured on rocker-arm: rmse vs brute 0.0006 at theta 0.1.
    assert!(last_rmse < 0.003, "theta 0.1: rmse {last_rmse}");
}

/// Baking the element positions as free receivers gives the vertex bake, for every method and
/// with several passes.
#[test]
fn receivers_at_the_vertices_equal_the_vertex_bake() {
    use obscura::bake::bake_receivers;
    let mesh = shared_mesh("suzanne");
    let e = Elements::from_mesh(&mesh);
    let points: Vec<[f64; 3]> = e
        .vertex
        .iter()
        .map(|&v| mesh.positions[v as usize])
        .collect();
    let normals: Vec<[f64; 3]> = (0..e.len())
        .map(|k| [e.nx[k] as f64, e.ny[k] as f64, e.nz[k] as f64])
        .collect();
    let receivers = e.receivers_at(&points, &normals);
    for method in [Method::Brute, Method::Octree, Method::Hierarchy] {
        for passes in [1, 2] {
            let o = opts(method, Range::PAPER, true).with_disk(|k| {
                k.passes = passes;
            });
            let vertex = bake(&mesh, &o).unwrap().accessibility;
            let (free, _) = bake_receivers(&e, &receivers, &o, &|_, _| {}).unwrap();
            let by_vertex: Vec<f32> = e.vertex.iter().map(|&v| vertex[v as usize]).collect();
            let d = max_abs_diff(&by_vertex, &free);
            // Hierarchy groups differ (16 Morton neighbours vs octree leaves), so its
            // aggregates open differently; the exact methods differ only in summation order.
            let tol = if method == Method::Hierarchy {
                0.02
            } else {
                2e-5
            };
            assert!(d <= tol, "{method} passes {passes}: {d}");
        }
    }
}

/// The hierarchy's accuracy target on the head model at unlimited range: RMSE vs the exact
/// disk sum ≤ 0.005, with more than 20x fewer form factors than brute force (speed itself is
/// measured in `obscura-eval bench`, not here).
#[test]
fn hierarchy_meets_its_accuracy_target_on_nefertiti() {
    let mesh = shared_mesh("nefertiti");
    let brute = bake(&mesh, &opts(Method::Brute, Range::Infinite, true)).unwrap();
    let o = opts(Method::Hierarchy, Range::Infinite, true)
        .with_disk(|k| {
            k.grouping = Grouping::PerNode(256);
        })
        .with_theta(0.4);
    let h = bake(&mesh, &o).unwrap();
    let c = obscura::bake::compare::compare(&brute.accessibility, &h.accessibility).unwrap();
    assert!(c.rmse <= 0.005, "rmse {}", c.rmse);
    let ratio =
        brute.stats.traversal.pairs_evaluated as f64 / h.stats.traversal.pairs_evaluated as f64;
    assert!(ratio > 20.0, "only {ratio:.1}x fewer pairs");
}
