//! `obscura-eval atlas-transfer`: the UV atlas generator's time on the shared meshes, and the
//! accuracy of transfer baking against a direct bake (docs/atlas-transfer.md).
//!
//! For every `.obj` of a folder:
//! - **atlas**: [`obscura::mesh::atlas::unwrap`] of the mesh into a `--texture` texture with
//!   `--dilate` texels of padding: seconds (fastest of `--runs`), charts, vertices after
//!   splitting at seams;
//! - **transfer**: HIGH = the mesh, LOW = [`obscura::mesh::simplify::decimate`] of it to
//!   `--keep` of its triangles, laid out in a new atlas; the transfer texture
//!   ([`obscura::texture::bake_texture_transfer`], the default method and range, cage auto)
//!   against HIGH's direct bake at the same surface points: each baked texel's LOW point taken
//!   to HIGH's closest point and evaluated there as a free receiver with the same ray seeds
//!   ([`obscura::bake::transfer::Transfer::closest_receivers`]). The RMSE over baked texels,
//!   the share of texels that differ at all, and the cast segments' hits and fallbacks.
//!
//! ```text
//! cargo run --release -p obscura-eval -- atlas-transfer [MESH_DIR] [--texture 512] [--dilate 4]
//! ```

use crate::cli::AtlasTransferArgs;
use crate::failure::Failure;
use crate::print::out;
use crate::shared::{load_named, obj_files};
use obscura::bake::transfer::{Cage, Transfer};
use obscura::bake::{self, BakeOptions, Job, Quantity};
use obscura::mesh::atlas::{unwrap, AtlasOptions};
use obscura::texture::{self, TextureOptions, UvLayout};
use std::path::PathBuf;
use std::time::Instant;

/// This process's user + system CPU seconds (Linux `/proc/self/stat`, 100 ticks a second;
/// `None` elsewhere): the unwrapper runs on rayon's threads, so wall time alone says little.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

pub fn run(args: &AtlasTransferArgs) -> Result<(), Failure> {
    let paths = obj_files(&args.meshes)?;
    let atlas_options = AtlasOptions {
        resolution: args.texture,
        padding: args.dilate,
    };
    let texture_options = TextureOptions {
        width: args.texture,
        height: args.texture,
        dilate: args.dilate,
        layout: UvLayout {
            overlap: obscura::texture::Overlap::Nearest,
            ..UvLayout::default()
        },
        // Every texel, as the measurements of docs/atlas-transfer.md were made.
        refine: obscura::texture::Refine::Every,
    };
    let fail = |p: &PathBuf, e: String| Failure::runtime(format!("{}: {e}", p.display()));
    out(&format!(
        "threads: {}; texture {t}×{t}, padding/dilate {d}; LOW = decimate(mesh, {k}); \
         atlas s = fastest of {r} runs (wall), cpu s = their mean CPU seconds; transfer: the default bake (rays 128, L/12 of HIGH), \
         cage auto; RMSE and max|d| over baked texels against HIGH's direct bake at its closest \
         points",
        rayon::current_num_threads(),
        t = args.texture,
        d = args.dilate,
        k = args.keep,
        r = args.runs
    ))?;
    out(&format!(
        "{:<15} {:>7} {:>7} {:>8} {:>7} {:>7} {:>9} {:>7} {:>7} {:>8} {:>8} {:>7} {:>7} {:>8}",
        "mesh",
        "verts",
        "charts",
        "uv-verts",
        "atlas s",
        "cpu s",
        "low tris",
        "texels",
        "hits",
        "fallback",
        "RMSE",
        "max|d|",
        "differ",
        "bake s"
    ))?;
    for path in &paths {
        let (name, mesh) = load_named(path)?;
        let mut best = f64::INFINITY;
        let mut stats = None;
        let cpu0 = cpu_seconds();
        for _ in 0..args.runs.max(1) {
            let t = Instant::now();
            let (_, s) = unwrap(&mesh, &atlas_options).map_err(|e| fail(path, e.to_string()))?;
            best = best.min(t.elapsed().as_secs_f64());
            stats = Some(s);
        }
        let cpu = cpu0
            .zip(cpu_seconds())
            .map_or(f64::NAN, |(a, b)| (b - a) / args.runs.max(1) as f64);
        let stats = stats.expect("one run");

        let low = obscura::mesh::simplify::decimate(&mesh, args.keep);
        let (low, _) = unwrap(&low, &atlas_options).map_err(|e| fail(path, e.to_string()))?;
        let options = BakeOptions::default();
        let t = Instant::now();
        let transfer = Transfer::new(&mesh, Cage::Auto.distance(low.scene_length()))
            .map_err(|e| fail(path, e.to_string()))?;
        let (baked, counts) =
            texture::bake_texture_transfer(&low, &transfer, &options, &texture_options, &|_, _| {})
                .map_err(|e| fail(path, e.to_string()))?;
        let bake_seconds = t.elapsed().as_secs_f64();
        let samples = texture::texel_samples(&low, &texture_options)
            .map_err(|e| fail(path, e.to_string()))?;
        let ids: Vec<u32> = (0..samples.points.len() as u32).collect();
        let receivers = transfer.closest_receivers(&samples.points, &ids);
        let job = Job::new(&mesh, &transfer.elements, &receivers, &|_, _| {});
        let direct = bake::bake_receivers_on_mesh(job, &options, Quantity::Ao)
            .map_err(|e| fail(path, e.to_string()))?
            .values;
        let values = baked.texture().values();
        let (mut sum, mut max, mut differ) = (0.0f64, 0.0f64, 0usize);
        for (&i, &d) in samples.texels.iter().zip(&direct) {
            let e = (values[i] - d) as f64;
            sum += e * e;
            max = max.max(e.abs());
            differ += (e != 0.0) as usize;
        }
        let n = samples.texels.len().max(1);
        out(&format!(
            "{:<15} {:>7} {:>7} {:>8} {:>7.3} {:>7.2} {:>9} {:>7} {:>7} {:>8} {:>8.4} {:>7.3} {:>6.1}% {:>8.2}",
            name,
            mesh.positions.len(),
            stats.charts,
            stats.uv_vertices,
            best,
            cpu,
            low.triangles.len(),
            samples.texels.len(),
            counts.hits + counts.on_high_vertices,
            counts.fallbacks,
            (sum / n as f64).sqrt(),
            max,
            100.0 * differ as f64 / n as f64,
            bake_seconds
        ))?;
    }
    Ok(())
}
