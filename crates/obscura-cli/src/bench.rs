//! `obscura bench`: timings and counts per method × range × hemisphere test.

use crate::bake::thread_pool;
use crate::cli::BenchArgs;
use crate::{out, Failure};
use obscura::bench::{cpu_name, measure, Measurement};
use obscura::element::Elements;
use obscura::mesh::{self, LoadOptions};
use obscura::solver::{BakeOptions, Method, Range};
use std::path::PathBuf;

/// The shared meshes benchmarked by default.
pub const DEFAULT_MESHES: [&str; 3] = ["teapot", "stanford-bunny", "nefertiti"];

/// `../shared/data/meshes/<name>.obj` relative to the working directory.
pub fn shared_mesh_path(name: &str) -> PathBuf {
    PathBuf::from(format!("../shared/data/meshes/{name}.obj"))
}

pub fn run(args: BenchArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.threads)?;
    let meshes: Vec<PathBuf> = if args.meshes.is_empty() {
        DEFAULT_MESHES.iter().map(|n| shared_mesh_path(n)).collect()
    } else {
        args.meshes.clone()
    };
    let mut rows: Vec<Measurement> = Vec::new();
    out(&format!(
        "obscura bench — CPU: {}, threads: {}, runs: {} (median)",
        cpu_name(),
        pool.current_num_threads(),
        args.runs
    ))?;
    out("")?;
    out("| mesh | elements | method | range | hemisphere | solve s | pairs evaluated | nodes visited | culled range | culled hemisphere | pairs/s | max abs vs brute |")?;
    out("|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|")?;
    for path in &meshes {
        let m =
            mesh::load(path, &LoadOptions::default()).map_err(|e| Failure::input(e.to_string()))?;
        let name = path
            .file_stem()
            .map_or("?".into(), |s| s.to_string_lossy().into_owned());
        let elements = Elements::from_mesh(&m);
        for range in [Range::Infinite, Range::PAPER] {
            let mut group: Vec<Measurement> = Vec::new();
            let include_brute = args.brute || range != Range::Infinite;
            let mut configs: Vec<(Method, bool)> =
                vec![(Method::Octree, false), (Method::Octree, true)];
            if include_brute {
                configs.insert(0, (Method::Brute, false));
            }
            for (method, hemi) in configs {
                let options = BakeOptions {
                    method,
                    range,
                    hemisphere_test: hemi,
                    ..BakeOptions::default()
                };
                let r = pool
                    .install(|| measure(&name, &elements, &options, args.runs))
                    .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
                let diff = group
                    .iter()
                    .find(|g| g.method == "brute")
                    .map(|b| max_abs(&b.accessibility, &r.accessibility));
                out(&format!(
                    "| {} | {} | {} | {} | {} | {:.4} | {} | {} | {} | {} | {:.3e} | {} |",
                    r.mesh,
                    r.elements,
                    r.method,
                    r.range,
                    if r.hemisphere_test { "yes" } else { "no" },
                    r.solve_seconds,
                    r.counts.pairs_evaluated,
                    r.counts.nodes_visited,
                    r.counts.nodes_culled_range,
                    r.counts.nodes_culled_hemisphere,
                    r.pairs_per_second,
                    diff.map_or("–".into(), |d| format!("{d:.1e}")),
                ))?;
                group.push(r);
            }
            rows.extend(group);
        }
    }
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&serde_json::json!({
            "cpu": cpu_name(),
            "threads": pool.current_num_threads(),
            "rows": rows,
        }))
        .map_err(|e| Failure::runtime(e.to_string()))?;
        obscura::output::write_atomic(path, |w| std::io::Write::write_all(w, json.as_bytes()))
            .map_err(|e| Failure::runtime(format!("{}: {e}", path.display())))?;
    }
    Ok(())
}

/// Largest |a − b| over values finite in both.
pub fn max_abs(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
