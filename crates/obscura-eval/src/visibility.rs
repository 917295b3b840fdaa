//! `obscura-eval visibility`: the point-based method against the ray-traced one, in one
//! run, on every shared mesh at both ranges: RMSE against the reference and seconds (BVH or
//! hierarchy build + solve, fastest of `--runs`), and the comparison that decides between them — point-based's
//! time against what rays need for the *same* RMSE.
//!
//! Rays' noise falls as `1/√N`, so from its RMSE at 256 rays the ray count of equal RMSE is
//! `N = 256·(rmse₂₅₆ / rmse_pb)²` and, since its time grows linearly in N (measured at 64, 128
//! and 256: the table shows it), its time there is interpolated linearly between the measured
//! counts (extrapolated from the last two beyond them). The ratio is point-based seconds over
//! that time: the target is ≤ 0.5.

use crate::cli::VisibilityArgs;
use crate::failure::Failure;
use crate::print::{out, table_head, write_json};
use crate::shared::thread_pool;
use crate::shared::{load_reference, load_shared_mesh, reference_dir, MESHES};
use obscura::bake::compare::compare;
use obscura::bake::{bake, BakeOptions, Method, Range};
use serde_json::json;

const RAYS: [u32; 3] = [64, 128, 256];

/// Runs the comparison and prints its table and the summary line.
pub fn run(args: &VisibilityArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.table.threads)?;
    let runs = args.runs.max(1);
    out(&format!(
        "obscura-eval visibility — CPU: {}, threads: {}, fastest of {runs} runs, reference: {} \
         (Embree, 4096 rays); seconds = build + solve",
        crate::measure::cpu_name(),
        pool.current_num_threads(),
        reference_dir().display()
    ))?;
    table_head(
        "| mesh | range | rays 64 RMSE / s | rays 128 RMSE / s | rays 256 RMSE / s | point-based RMSE / s | rays for same RMSE | their s | point-based / rays |",
        "|---|---|---|---|---|---|---:|---:|---:|",
    )?;
    let mut rows = Vec::new();
    let mut ratios = Vec::new();
    let mut worst = 0.0f64;
    for name in MESHES {
        let m = load_shared_mesh(name)?;
        for (tag, range) in [("inf", Range::Infinite), ("r12", Range::PAPER)] {
            let truth = load_reference(name, tag)?;
            let measure = |o: BakeOptions| -> Result<(f64, f64), Failure> {
                let mut best = f64::INFINITY;
                let mut values = Vec::new();
                for _ in 0..runs {
                    let r = pool
                        .install(|| bake(&m, &o))
                        .map_err(|e| Failure::input(format!("{name}: {e}")))?;
                    best = best.min(r.stats.build_seconds + r.stats.solve_seconds);
                    values = r.accessibility; // the same bits every run
                }
                let c = compare(&truth, &values).map_err(|e| Failure::input(e.to_string()))?;
                Ok((c.rmse, best))
            };
            let d = BakeOptions {
                range,
                ..BakeOptions::default()
            };
            let mut rays = Vec::new();
            for n in RAYS {
                rays.push(measure(
                    d.with_method(Method::Rays).with_tracer(|t| t.rays = n),
                )?);
            }
            let pb = measure(d.with_method(Method::PointBased))?;
            worst = worst.max(pb.0);
            let equal = 256.0 * (rays[2].0 / pb.0).powi(2);
            let their = rays_seconds_at(equal, &rays);
            let ratio = pb.1 / their;
            ratios.push(ratio);
            let cell = |(r, s): (f64, f64)| format!("{r:.4} / {s:.3}");
            out(&format!(
                "| {name} | {} | {} | {} | {} | {} | {equal:.0} | {their:.3} | {ratio:.2} |",
                if tag == "inf" { "inf" } else { "L/12" },
                cell(rays[0]),
                cell(rays[1]),
                cell(rays[2]),
                cell(pb),
            ))?;
            rows.push(json!({
                "mesh": name, "range": tag,
                "rays": RAYS.iter().zip(&rays).map(|(n, (r, s))| json!({"rays": n, "rmse": r, "seconds": s})).collect::<Vec<_>>(),
                "point_based": {"rmse": pb.0, "seconds": pb.1},
                "rays_for_same_rmse": equal, "rays_seconds_at_same_rmse": their, "ratio": ratio,
            }));
        }
    }
    let geo = (ratios.iter().map(|r| r.ln()).sum::<f64>() / ratios.len() as f64).exp();
    out("")?;
    out(&format!(
        "point-based: worst RMSE {worst:.4} (target ≤ 0.010); time / rays' time at the same \
         RMSE: geometric mean {geo:.2}, range {:.2}–{:.2} (target ≤ 0.5)",
        ratios.iter().cloned().fold(f64::INFINITY, f64::min),
        ratios.iter().cloned().fold(0.0, f64::max),
    ))?;
    write_json(args.table.json.as_deref(), &json!({"rows": rows}))
}

/// Rays' seconds at `n` rays, linear in n through the measured points `(rmse, seconds)` at
/// [`RAYS`] (extrapolated from the nearest two outside them).
fn rays_seconds_at(n: f64, measured: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = RAYS
        .iter()
        .zip(measured)
        .map(|(&r, &(_, s))| (r as f64, s))
        .collect();
    let k = if n <= pts[1].0 { 0 } else { 1 };
    let ((x0, y0), (x1, y1)) = (pts[k], pts[k + 1]);
    (y0 + (y1 - y0) * (n - x0) / (x1 - x0)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_interpolate_and_extrapolate_linearly() {
        let m = [(0.0, 1.0), (0.0, 2.0), (0.0, 4.0)];
        assert_eq!(rays_seconds_at(64.0, &m), 1.0);
        assert_eq!(rays_seconds_at(96.0, &m), 1.5);
        assert_eq!(rays_seconds_at(256.0, &m), 4.0);
        assert_eq!(rays_seconds_at(512.0, &m), 8.0);
        assert_eq!(rays_seconds_at(0.0, &m), 0.0);
    }
}
