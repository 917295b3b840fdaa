//! Criterion benches of whole solves on shared meshes: brute force and the octree at `inf` and
//! `L/12`, hemisphere test on and off; and the two visibility-correct methods, point-based and
//! rays at 256 per vertex (the same RMSE at L/12), on teapot and spot.
//! `cargo bench -p obscura --features bench --bench solve`. (`obscura-eval bench` prints the disk configurations
//! as a table with counts, `obscura-eval visibility` the visibility-correct ones on every mesh.)

use criterion::{criterion_group, criterion_main, Criterion};
use obscura::bake::{bake, bake_elements, BakeOptions, Method, Range};
use obscura::element::Elements;
use obscura::testing::shared_mesh as mesh;

fn elements(name: &str) -> Elements {
    Elements::from_mesh(&mesh(name))
}

fn solves(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve");
    g.sample_size(10);
    for name in ["teapot", "nefertiti"] {
        let e = elements(name);
        for (label, method, range, hemi) in [
            ("octree-inf-hemi", Method::Octree, Range::Infinite, true),
            ("octree-L12", Method::Octree, Range::PAPER, false),
            ("octree-L12-hemi", Method::Octree, Range::PAPER, true),
            ("brute-L12", Method::Brute, Range::PAPER, false),
        ] {
            let o = (BakeOptions {
                range,
                ..BakeOptions::default()
            }
            .with_method(method)
            .with_disk(|k| {
                k.hemisphere_test = hemi;
            }));
            g.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| bake_elements(&e, &o, &|_, _| {}).unwrap())
            });
        }
    }
    g.finish();
}

fn visibility(c: &mut Criterion) {
    let mut g = c.benchmark_group("visibility");
    g.sample_size(10);
    for name in ["teapot", "spot"] {
        let m = mesh(name);
        for (label, method, range) in [
            ("point-based-inf", Method::PointBased, Range::Infinite),
            ("point-based-L12", Method::PointBased, Range::PAPER),
            ("rays256-inf", Method::Rays, Range::Infinite),
            ("rays256-L12", Method::Rays, Range::PAPER),
        ] {
            let o = (BakeOptions {
                range,
                ..BakeOptions::default()
            }
            .with_method(method)
            .with_tracer(|t| {
                t.rays = 256;
            }));
            g.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| bake(&m, &o).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, solves, visibility);
criterion_main!(benches);
