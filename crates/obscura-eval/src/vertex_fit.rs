//! `obscura-eval vertex-fit`: per-vertex AO sampled at the vertices (`--vertex-fit sample`)
//! against the least-squares fit (`--vertex-fit least-squares`, Kavan, Bargteil and Sloan,
//! EGSR 2011), judged as a renderer shows them: interpolated over the triangles, against
//! AO ray-traced at random surface points (`obscura::bake::surface`). On each mesh and on a
//! decimated copy of it (`obscura::mesh::simplify::decimate`, made in memory: no mesh is
//! written). Prints the Markdown table of docs/vertex-fit.md.

use crate::cli::VertexFitArgs;
use crate::failure::Failure;
use crate::measure::cpu_name;
use crate::print::{out, table_head, write_json};
use crate::shared::thread_pool;
use crate::shared::{load_named, meshes_or, MESHES};
use obscura::bake::surface::{surface_error, SurfaceErrorOptions};
use obscura::bake::{self, BakeOptions, FitOptions};
use obscura::mesh::Mesh;
use serde_json::json;
use std::time::Instant;

pub fn run(args: &VertexFitArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.table.threads)?;
    let meshes = meshes_or(&args.meshes, &MESHES);
    let options = BakeOptions::for_choice(None, None, args.range);
    let options = options.with_tracer(|t| t.rays = args.rays.unwrap_or(t.rays));
    let judge = SurfaceErrorOptions {
        points: args.points,
        rays: args.reference_rays,
        ..SurfaceErrorOptions::default()
    };
    out(&format!(
        "obscura-eval vertex-fit — CPU: {}, threads: {}, bake: {} {} rays at {}, judge: {} \
         random surface points × {} Hammersley rays, decimated copies keep {} of the \
         triangles; command: `{}`",
        cpu_name(),
        pool.current_num_threads(),
        options.method,
        options.tracer.rays,
        args.range,
        judge.points,
        judge.rays,
        args.keep,
        std::env::args().collect::<Vec<_>>().join(" ")
    ))?;
    table_head(
        "| mesh | triangles | samples | CG iterations | RMSE sample | RMSE least-squares | ratio | max sample | max least-squares | seconds sample / least-squares |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    )?;
    let mut rows = Vec::new();
    for path in &meshes {
        let (name, mut full) = load_named(path)?;
        obscura::mesh::orientation::orient(
            &mut full,
            false,
            obscura::mesh::orientation::Policy::default(),
        );
        let coarse = obscura::mesh::simplify::decimate(&full, args.keep);
        for (label, mesh) in [
            (name.clone(), &full),
            (format!("{name} ({})", args.keep), &coarse),
        ] {
            let row = pool.install(|| one(mesh, &options, args, &judge))?;
            out(&format!(
                "| {label} | {} | {} | {} | {:.4} | {:.4} | {:.2} | {:.3} | {:.3} | {:.2} / {:.2} |",
                mesh.triangles.len(),
                row["samples"],
                row["cg_iterations"],
                row["rmse_sample"].as_f64().unwrap_or(f64::NAN),
                row["rmse_least_squares"].as_f64().unwrap_or(f64::NAN),
                row["rmse_least_squares"].as_f64().unwrap_or(f64::NAN)
                    / row["rmse_sample"].as_f64().unwrap_or(f64::NAN),
                row["max_sample"].as_f64().unwrap_or(f64::NAN),
                row["max_least_squares"].as_f64().unwrap_or(f64::NAN),
                row["seconds_sample"].as_f64().unwrap_or(f64::NAN),
                row["seconds_least_squares"].as_f64().unwrap_or(f64::NAN),
            ))?;
            let mut row = row;
            row["mesh"] = label.into();
            rows.push(row);
        }
    }
    write_json(args.table.json.as_deref(), &rows)
}

/// One mesh: both bakes and their surface errors.
fn one(
    mesh: &Mesh,
    options: &BakeOptions,
    args: &VertexFitArgs,
    judge: &SurfaceErrorOptions,
) -> Result<serde_json::Value, Failure> {
    let bad = |e: bake::BakeError| Failure::input(e.to_string());
    let t = Instant::now();
    let sample = bake::bake(mesh, options).map_err(bad)?.accessibility;
    let seconds_sample = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let fit = FitOptions {
        samples_per_area: args.samples_per_area,
        ..FitOptions::default()
    };
    let (fitted, stats) =
        bake::fit::bake_least_squares(mesh, options, &fit, &|_, _| {}).map_err(bad)?;
    let seconds_lsq = t.elapsed().as_secs_f64();
    let errors = surface_error(
        mesh,
        &[&sample, &fitted.accessibility],
        options.range,
        judge,
        &|_, _| {},
    )
    .map_err(bad)?;
    Ok(json!({
        "triangles": mesh.triangles.len(),
        "vertices": mesh.positions.len(),
        "samples": stats.samples,
        "samples_per_area": stats.samples_per_area,
        "cg_iterations": stats.cg_iterations,
        "cg_relative_residual": stats.cg_relative_residual,
        "rmse_sample": errors[0].rmse,
        "rmse_least_squares": errors[1].rmse,
        "max_sample": errors[0].max_abs_error,
        "max_least_squares": errors[1].max_abs_error,
        "mean_signed_sample": errors[0].mean_signed_error,
        "mean_signed_least_squares": errors[1].mean_signed_error,
        "seconds_sample": seconds_sample,
        "seconds_least_squares": seconds_lsq,
    }))
}
