//! `obscura-eval accuracy`: every method and preset on every shared mesh at both ranges,
//! against the ray-traced reference: RMSE, p99 and solve seconds. The README's accuracy table
//! is this command's output.

use crate::cli::AccuracyArgs;
use crate::failure::Failure;
use crate::print::{out, table_head, write_json};
use crate::shared::thread_pool;
use crate::shared::{load_reference, load_shared_mesh, reference_dir, MESHES};
use obscura::bake::compare::compare;
use obscura::bake::{bake, BakeOptions, EmitterSide, Method, PassCombine, Range};
use serde_json::json;

/// The configurations compared: a name and its options (range filled in per run).
fn configs() -> Vec<(&'static str, BakeOptions)> {
    let d = BakeOptions::default();
    let two = |side| {
        d.with_disk(|k| {
            k.passes = 2;
            k.combine = PassCombine::MeanOfLastTwo;
            k.emitter_side = side;
        })
    };
    let rays = |n| d.with_method(Method::Rays).with_tracer(|t| t.rays = n);
    vec![
        ("octree (paper: 1 pass, front)", d),
        (
            "octree, back side",
            d.with_disk(|k| k.emitter_side = EmitterSide::Back),
        ),
        (
            "octree, both sides",
            d.with_disk(|k| k.emitter_side = EmitterSide::Both),
        ),
        ("octree, 2 passes mean, front", two(EmitterSide::Front)),
        (
            "octree, 2 passes last, front",
            two(EmitterSide::Front).with_disk(|k| k.combine = PassCombine::Last),
        ),
        ("octree, 2 passes mean, back", two(EmitterSide::Back)),
        (
            "octree, 3 passes mean, front",
            two(EmitterSide::Front).with_disk(|k| k.passes = 3),
        ),
        (
            "hierarchy θ=0.4, 2 passes mean, back",
            two(EmitterSide::Back).with_method(Method::Hierarchy),
        ),
        ("rays 64", rays(64)),
        ("rays 128", rays(128)),
        ("rays 256", rays(256)),
        ("point-based (splat 0.1)", d.with_method(Method::PointBased)),
    ]
}

/// Runs the comparison and prints the per-mesh table and the summary.
pub fn run(args: &AccuracyArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.table.threads)?;
    let mut rows = Vec::new();
    let configs = configs();
    // [config][range] → (sum rmse, sum p99, sum seconds, worst rmse)
    let mut summary = vec![[(0.0f64, 0.0f64, 0.0f64, 0.0f64); 2]; configs.len()];
    out(&format!(
        "obscura-eval accuracy — CPU: {}, threads: {}, reference: {} (Embree, 4096 rays)",
        crate::measure::cpu_name(),
        pool.current_num_threads(),
        reference_dir().display()
    ))?;
    table_head(
        "| mesh | range | method | RMSE | p99 abs | mean signed | solve s |",
        "|---|---|---|---:|---:|---:|---:|",
    )?;
    for name in MESHES {
        let m = load_shared_mesh(name)?;
        for (ri, (tag, range)) in [("inf", Range::Infinite), ("r12", Range::PAPER)]
            .into_iter()
            .enumerate()
        {
            let truth = load_reference(name, tag)?;
            for (ci, (label, o)) in configs.iter().enumerate() {
                let o = BakeOptions { range, ..*o };
                let r = pool
                    .install(|| bake(&m, &o))
                    .map_err(|e| Failure::input(format!("{name}: {e}")))?;
                let c =
                    compare(&truth, &r.accessibility).map_err(|e| Failure::input(e.to_string()))?;
                let secs = r.stats.solve_seconds + r.stats.build_seconds;
                out(&format!(
                    "| {name} | {} | {label} | {:.4} | {:.4} | {:+.4} | {:.3} |",
                    if tag == "inf" { "inf" } else { "L/12" },
                    c.rmse,
                    c.p99_abs_error,
                    c.mean_signed_error,
                    secs
                ))?;
                let s = &mut summary[ci][ri];
                s.0 += c.rmse;
                s.1 += c.p99_abs_error;
                s.2 += secs;
                s.3 = s.3.max(c.rmse);
                rows.push(json!({"mesh": name, "range": tag, "method": label, "comparison": c, "seconds": secs}));
            }
        }
    }
    out("")?;
    out("### Summary over the 8 meshes")?;
    table_head(
        "| method | range | mean RMSE | worst RMSE | mean p99 | total solve s |",
        "|---|---|---:|---:|---:|---:|",
    )?;
    let n = MESHES.len() as f64;
    for (ci, (label, _)) in configs.iter().enumerate() {
        for (ri, tag) in ["inf", "L/12"].iter().enumerate() {
            let s = summary[ci][ri];
            out(&format!(
                "| {label} | {tag} | {:.4} | {:.4} | {:.4} | {:.2} |",
                s.0 / n,
                s.3,
                s.1 / n,
                s.2
            ))?;
        }
    }
    write_json(args.table.json.as_deref(), &json!({"rows": rows}))
}
