//! Criterion benches of whole solves on shared meshes: brute force and the octree at `inf` and
//! `L/12`, hemisphere test on and off. `cargo bench -p obscura --bench solve`.
//! (`obscura bench` prints the same configurations as a table with counts.)

use criterion::{criterion_group, criterion_main, Criterion};
use obscura::element::Elements;
use obscura::mesh::{load, LoadOptions};
use obscura::solver::{bake_elements, BakeOptions, Method, Range};
use std::path::PathBuf;

fn elements(name: &str) -> Elements {
    let p = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/meshes"
    ))
    .join(format!("{name}.obj"));
    let mesh = load(&p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    Elements::from_mesh(&mesh)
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
            let o = BakeOptions {
                method,
                range,
                hemisphere_test: hemi,
                ..BakeOptions::default()
            };
            g.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| bake_elements(&e, &o, &|_, _| {}).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, solves);
criterion_main!(benches);
