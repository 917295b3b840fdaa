//! `obscura-eval theta-sweep`: the hierarchy's opening angle θ against the exact disk sum
//! (RMSE and max error against κ, and time against κ, at inf and L/12). For each
//! mesh and range, brute force and the exact octree are timed once as the baselines, then the
//! hierarchy at each θ with the same options (one pass, front faces, so the only difference is
//! the aggregates): RMSE and max |error| against the octree's values, seconds (median of
//! `--runs`), pairs evaluated and the speed-up over brute force.

use crate::cli::ThetaSweepArgs;
use crate::failure::Failure;
use crate::measure::{cpu_name, median};
use crate::print::{out, table_head, write_json};
use crate::shared::thread_pool;
use crate::shared::{load_named, meshes_or};
use obscura::bake::compare::compare;
use obscura::bake::{bake, BakeOptions, Grouping, Method, MethodOptions, Range};
use serde_json::json;

const THETAS: [f32; 7] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8];

/// Runs the sweep and prints its table.
pub fn run(args: &ThetaSweepArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.table.threads)?;
    let meshes = meshes_or(&args.meshes, &["nefertiti"]);
    let runs = args.runs.max(1);
    out(&format!(
        "obscura-eval theta-sweep — CPU: {}, threads: {}, median of {runs} runs; error against \
         the exact octree (same options: 1 pass, front faces)",
        cpu_name(),
        pool.current_num_threads()
    ))?;
    table_head(
        "| mesh | range | θ | RMSE vs exact | max abs vs exact | solve s | pairs evaluated | speed-up vs brute |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    )?;
    let mut rows = Vec::new();
    for path in &meshes {
        let (name, m) = load_named(path)?;
        for (tag, range) in [("inf", Range::Infinite), ("L/12", Range::PAPER)] {
            let time = |o: &BakeOptions| -> Result<(Vec<f32>, f64, u64), Failure> {
                let mut secs = Vec::new();
                let mut last = None;
                for _ in 0..runs {
                    let r = pool
                        .install(|| bake(&m, o))
                        .map_err(|e| Failure::input(format!("{name}: {e}")))?;
                    secs.push(r.stats.solve_seconds);
                    last = Some(r);
                }
                let r = last.expect("at least one run");
                Ok((
                    r.accessibility,
                    median(&mut secs),
                    r.stats.traversal.pairs_evaluated,
                ))
            };
            let base = BakeOptions {
                range,
                ..BakeOptions::default()
            };
            let (_, brute_s, _) = time(&base.with_method(Method::Brute))?;
            let (exact, octree_s, octree_pairs) = time(&base)?;
            out(&format!(
                "| {name} | {tag} | octree (exact) | 0 | 0 | {octree_s:.4} | {octree_pairs} | {:.1}x |",
                brute_s / octree_s
            ))?;
            for theta in THETAS {
                let o = BakeOptions {
                    method: MethodOptions::Hierarchy {
                        disk: base.knobs(),
                        theta,
                    },
                    ..base
                }
                .with_disk(|k| k.grouping = Grouping::default_for(Method::Hierarchy));
                let (v, s, pairs) = time(&o)?;
                let c = compare(&exact, &v).map_err(|e| Failure::input(e.to_string()))?;
                out(&format!(
                    "| {name} | {tag} | {theta} | {:.5} | {:.5} | {s:.4} | {pairs} | {:.1}x |",
                    c.rmse,
                    c.max_abs_error,
                    brute_s / s
                ))?;
                rows.push(
                    json!({"mesh": name, "range": tag, "theta": theta, "rmse": c.rmse,
                    "max_abs": c.max_abs_error, "seconds": s, "pairs": pairs,
                    "brute_seconds": brute_s, "octree_seconds": octree_s}),
                );
            }
        }
    }
    write_json(args.table.json.as_deref(), &json!({"rows": rows}))
}
