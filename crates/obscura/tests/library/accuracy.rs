//! Accuracy against the independent ray-traced reference (data/reference).

use obscura::bake::compare::compare;
use obscura::bake::{bake, BakeOptions, Method, Range};
use obscura::testing::{reference, shared_mesh};

/// `rays` at 64 rays: RMSE within 10% of the reference sampler's own 64-ray noise, whose
/// worst case over the shared meshes is 0.0150 (the issue's measurement). Small meshes only, so
/// the test stays fast; `obscura-eval accuracy` covers all eight.
#[test]
fn rays_match_the_reference_within_its_own_noise() {
    let o = BakeOptions::default()
        .with_method(Method::Rays)
        .with_tracer(|t| {
            t.rays = 64;
        });
    assert_small_meshes_within(&o, 0.0150 * 1.1);
}

/// The small shared meshes, both ranges: the reference's NaN pattern and RMSE at most `bar`.
fn assert_small_meshes_within(options: &BakeOptions, bar: f64) {
    for name in ["teapot", "suzanne", "cow", "spot", "fandisk"] {
        let mesh = shared_mesh(name);
        for (tag, range) in [("inf", Range::Infinite), ("r12", Range::PAPER)] {
            let o = BakeOptions { range, ..*options };
            let ours = bake(&mesh, &o).unwrap().accessibility;
            let c = compare(&reference(name, tag), &ours).unwrap();
            assert_eq!(
                c.nan_candidate_only + c.nan_truth_only,
                0,
                "{name} {tag}: NaN patterns differ"
            );
            assert!(c.rmse <= bar, "{name} {tag}: rmse {:.4}", c.rmse);
        }
    }
}

/// More rays, less noise: 256 rays must be within 10% of the reference sampler's worst
/// 256-ray RMSE (0.0054).
#[test]
fn rays_converge_with_more_rays() {
    let mesh = shared_mesh("cow");
    let truth = reference("cow", "inf");
    let run = |rays| {
        let o = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default()
        }
        .with_method(Method::Rays)
        .with_tracer(|t| {
            t.rays = rays;
        });
        compare(&truth, &bake(&mesh, &o).unwrap().accessibility)
            .unwrap()
            .rmse
    };
    let (r64, r256) = (run(64), run(256));
    assert!(r256 < r64 * 0.6, "64 rays {r64:.4}, 256 rays {r256:.4}");
    assert!(r256 <= 0.0054 * 1.1, "256 rays: {r256:.4}");
}

/// The disk method's NaN pattern is the reference's: unused vertices (bunny) and zero-normal
/// vertices (suzanne vertex 137) are NaN in both.
#[test]
fn nan_vertices_match_the_reference() {
    for name in ["suzanne", "stanford-bunny"] {
        let ours = bake(&shared_mesh(name), &BakeOptions::default())
            .unwrap()
            .accessibility;
        let truth = reference(name, "r12");
        let c = compare(&truth, &ours).unwrap();
        assert_eq!((c.nan_truth_only, c.nan_candidate_only), (0, 0), "{name}");
        assert!(c.nan_both > 0, "{name}");
    }
    assert!(bake(&shared_mesh("suzanne"), &BakeOptions::default())
        .unwrap()
        .accessibility[137]
        .is_nan());
}

/// `point-based` (the visibility-correct disk mode) at its default splat angle: RMSE against
/// the reference within the issue's bar, 0.010, on the small shared meshes at both ranges, and
/// the reference's NaN pattern. `obscura-eval visibility` covers all eight, with times.
#[test]
fn point_based_meets_the_reference_within_the_issue_bar() {
    let o = BakeOptions::default().with_method(Method::PointBased);
    assert_small_meshes_within(&o, 0.010);
}

/// Visibility is what point-based adds over the disk sums: on suzanne, whose eyes sit inside
/// the head (11% of vertices fully occluded), its RMSE is far below the paper's octree's.
#[test]
fn point_based_beats_the_disk_sums_where_visibility_matters() {
    let mesh = shared_mesh("suzanne");
    let truth = reference("suzanne", "inf");
    let rmse = |method| {
        let o = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default()
        }
        .with_method(method);
        compare(&truth, &bake(&mesh, &o).unwrap().accessibility)
            .unwrap()
            .rmse
    };
    let (pb, disks) = (rmse(Method::PointBased), rmse(Method::Octree));
    assert!(pb * 5.0 < disks, "point-based {pb:.4}, octree {disks:.4}");
}
