//! `obscura-eval rays-accuracy`: accuracy and speed of the ray-traced mode against the Embree
//! reference (`data/reference/README.md`): for every mesh of a folder, both ranges
//! (`inf`, `r12` = L/12) and 64 / 256 rays, the RMSE over vertices finite in both, the time,
//! the ray rate and the fraction of vertices the fully-open test proved open.
//!
//! The issue's bar: RMSE within 10% of what the reference's own sampler gets with as many rays
//! and another seed, measured as 0.0079–0.0150 at 64 rays and 0.0029–0.0054 at 256 rays (cow
//! `inf` hardest: 0.0150 and 0.0054).
//!
//! ```text
//! cargo run --release -p obscura-eval -- rays-accuracy [MESH_DIR REFERENCE_DIR]
//! ```

use crate::cli::RaysAccuracyArgs;
use crate::failure::Failure;
use crate::print::out;
use crate::shared::{load_mesh, obj_files};
use obscura::rays::{bake_rays, RayOptions};

/// Runs the comparison on every `.obj` of `args.meshes` and prints one line per case.
pub fn run(args: &RaysAccuracyArgs) -> Result<(), Failure> {
    let (meshes, reference) = (&args.meshes, &args.reference);
    let paths = obj_files(meshes)?;
    out(&format!(
        "threads: {}; seconds = BVH build + trace; Mrays/s = rays traced / trace seconds; \
         eff = vertices × rays / trace seconds (counts the rays the open test spared); \
         open = vertices proved fully open",
        rayon::current_num_threads()
    ))?;
    out(&format!(
        "{:<15} {:>5} {:>5} {:>8} {:>8} {:>8} {:>7} {:>7} {:>6}",
        "mesh", "range", "rays", "RMSE", "max|d|", "seconds", "Mrays/s", "eff", "open"
    ))?;
    for path in &paths {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .ok_or_else(|| Failure::input(format!("{}: bad file name", path.display())))?;
        let mesh = load_mesh(path)?;
        let l = mesh.scene_length();
        for (tag, range) in [("inf", None), ("r12", Some(l / 12.0))] {
            let want_path = reference.join(format!("{stem}.{tag}.f32"));
            let want = obscura::output::read_raw(&want_path)
                .map_err(|e| Failure::input(format!("{}: {e}", want_path.display())))?;
            if want.len() != mesh.positions.len() {
                return Err(Failure::input(format!(
                    "{stem}.{tag}: {} reference values for {} vertices",
                    want.len(),
                    mesh.positions.len()
                )));
            }
            for rays in [64, 256] {
                let opts = RayOptions {
                    rays,
                    range,
                    ..RayOptions::default()
                };
                let (got, stats) = bake_rays(&mesh, &opts, &|_, _| {});
                let (mut sum, mut count, mut worst, mut nan_mismatch) = (0.0f64, 0, 0.0f64, 0);
                for (&g, &w) in got.iter().zip(&want) {
                    if g.is_finite() && w.is_finite() {
                        let d = g as f64 - w as f64;
                        sum += d * d;
                        count += 1;
                        worst = worst.max(d.abs());
                    } else if g.is_finite() != w.is_finite() {
                        nan_mismatch += 1;
                    }
                }
                let rmse = (sum / count.max(1) as f64).sqrt();
                let vertices = got.iter().filter(|g| g.is_finite()).count() as f64;
                let per_second = |n: f64| n / stats.trace_seconds.max(1e-9) / 1e6;
                out(&format!(
                    "{:<15} {:>5} {:>5} {:>8.4} {:>8.4} {:>8.3} {:>7.2} {:>7.2} {:>5.1}%{}",
                    stem,
                    tag,
                    rays,
                    rmse,
                    worst,
                    stats.build_seconds + stats.trace_seconds,
                    per_second(stats.rays_traced as f64),
                    per_second(vertices * rays as f64),
                    100.0 * stats.vertices_skipped_open as f64 / vertices.max(1.0),
                    if nan_mismatch > 0 {
                        format!("  ({nan_mismatch} vertices NaN in only one)")
                    } else {
                        String::new()
                    }
                ))?;
            }
        }
    }
    Ok(())
}
