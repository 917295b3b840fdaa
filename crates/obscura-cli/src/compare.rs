//! `obscura compare`: two per-vertex fields, or fields against ray-traced AO at surface points.

use crate::bake::thread_pool;
use crate::cli::CompareArgs;
use crate::failure::{out, Failure};
use obscura::mesh::LoadOptions;
use obscura::output;
use std::path::{Path, PathBuf};

pub fn compare(args: CompareArgs) -> Result<(), Failure> {
    let read = |p: &Path| output::read_values(p).map_err(|e| Failure::input(e.to_string()));
    if let Some(mesh) = &args.surface {
        return compare_surface(&args, mesh);
    }
    let [candidate] = &args.candidate[..] else {
        return Err(Failure::input(format!(
            "compare TRUTH CANDIDATE takes one candidate, not {} (several fields are judged \
             with --surface MESH)",
            args.candidate.len()
        )));
    };
    let truth = read(&args.truth)?;
    let cand = read(candidate)?;
    let c = obscura::bake::compare::compare(&truth, &cand).map_err(|e| {
        Failure::input(format!(
            "{} vs {}: {e}",
            args.truth.display(),
            candidate.display()
        ))
    })?;
    if args.json {
        let json = serde_json::to_string_pretty(&c).map_err(|e| Failure::runtime(e.to_string()))?;
        out(&json)
    } else {
        out(&c.to_string())
    }
}

/// `compare --surface MESH FIELD…`: each per-vertex field interpolated over MESH's triangles
/// against ray-traced AO at random surface points (`obscura::bake::surface`).
fn compare_surface(args: &CompareArgs, mesh_path: &Path) -> Result<(), Failure> {
    use obscura::bake::surface::{surface_error, SurfaceErrorOptions};
    let files: Vec<&PathBuf> = std::iter::once(&args.truth)
        .chain(&args.candidate)
        .collect();
    let pool = thread_pool(args.threads)?;
    let mesh = crate::request::load_oriented(
        mesh_path,
        LoadOptions::default(),
        obscura::job::Orientation::default(),
    )?
    .mesh;
    let mut fields = Vec::with_capacity(files.len());
    for f in &files {
        let v = output::read_values(f).map_err(|e| Failure::input(e.to_string()))?;
        if v.len() != mesh.positions.len() {
            return Err(Failure::input(format!(
                "{}: {} values for the {} vertices of {}",
                f.display(),
                v.len(),
                mesh.positions.len(),
                mesh_path.display()
            )));
        }
        fields.push(v);
    }
    let defaults = SurfaceErrorOptions::default();
    let options = SurfaceErrorOptions {
        points: args.points as usize,
        seed: args.seed.unwrap_or(defaults.seed),
        rays: args.rays,
    };
    let refs: Vec<&[f32]> = fields.iter().map(|f| &f[..]).collect();
    let results = pool
        .install(|| surface_error(&mesh, &refs, args.range, &options, &|_, _| {}))
        .map_err(|e| Failure::input(format!("{}: {e}", mesh_path.display())))?;
    if args.json {
        let rows: Vec<serde_json::Value> = files
            .iter()
            .zip(&results)
            .map(|(f, c)| serde_json::json!({"file": f.display().to_string(), "metrics": c}))
            .collect();
        let json = serde_json::json!({
            "mesh": mesh_path.display().to_string(),
            "points": options.points,
            "seed": options.seed,
            "rays": options.rays,
            "range": args.range.to_string(),
            "fields": rows,
        });
        let text =
            serde_json::to_string_pretty(&json).map_err(|e| Failure::runtime(e.to_string()))?;
        return out(&text);
    }
    out(&format!(
        "{}: {} random surface points (seed {}), reference: {} rays per point, range {}",
        mesh_path.display(),
        options.points,
        options.seed,
        options.rays,
        args.range
    ))?;
    out("field\tcompared\trmse\tmae\tmean_signed\tmax_abs\tp99_abs")?;
    for (f, c) in files.iter().zip(&results) {
        out(&format!(
            "{}\t{}\t{:.5}\t{:.5}\t{:+.5}\t{:.5}\t{:.5}",
            f.display(),
            c.compared,
            c.rmse,
            c.mae,
            c.mean_signed_error,
            c.max_abs_error,
            c.p99_abs_error
        ))?;
    }
    Ok(())
}
