//! `obscura-eval progress`: how well a bake's progress tracks its time, i.e. whether the ETA a
//! front end derives from it ([`obscura::progress::eta`]) is right. For each scene and method,
//! the bake's monitor is timed, and the table gives the fraction of the solve's time that had
//! passed when the reported progress reached 10%, 20%, …, 90%: a perfect unit of work gives
//! 0.10, 0.20, …, 0.90 (any row far from that diagonal is an ETA that is wrong by as much).
//!
//! The scene `mixed:N` is a terrain of `N` vertices with a cluster of 512 spheres of `N/2`
//! vertices in all on one corner: receivers there have many times the neighbours within range
//! of those on the terrain, the case where counting finished receivers misjudges the time left
//! of a range-limited disk sum. `terrain:N`, `synthetic:N` (the spheres)
//! and mesh paths are accepted too.
//!
//! ```text
//! cargo run --release -p obscura-eval -- progress mixed:400000 data/meshes/nefertiti.obj
//! ```

use crate::cli::ProgressArgs;
use crate::failure::Failure;
use crate::print::out;
use crate::shared::load_mesh;
use obscura::bake::{bake_with_progress, BakeOptions, Method, Preset, Range};
use obscura::mesh::Mesh;
use std::sync::Mutex;
use std::time::Instant;

/// A terrain of `n` vertices with `n/2` vertices of dense spheres on one corner.
pub fn mixed(n: usize) -> Mesh {
    let mut mesh = obscura::mesh::synthetic::terrain(n);
    let spheres = obscura::mesh::synthetic::spheres(n / 2);
    let (lo, hi) = mesh.bounds();
    let (slo, shi) = spheres.bounds();
    // The spheres' box scaled to a fifth of the terrain's width, on its low corner.
    let k = 0.2 * (hi[0] - lo[0]) / (shi[0] - slo[0]);
    let base = mesh.positions.len() as u32;
    mesh.positions.extend(spheres.positions.iter().map(|p| {
        [
            lo[0] + (p[0] - slo[0]) * k,
            lo[1] + (p[1] - slo[1]) * k,
            hi[2] + (p[2] - slo[2]) * k,
        ]
    }));
    for t in &spheres.triangles {
        mesh.push_triangle([t[0] + base, t[1] + base, t[2] + base]);
    }
    mesh
}

fn scene(text: &str) -> Result<Mesh, Failure> {
    let count = |s: &str| {
        s.parse::<usize>()
            .map_err(|_| Failure::input(format!("{text}: not a vertex count")))
    };
    if let Some(n) = text.strip_prefix("mixed:") {
        Ok(mixed(count(n)?))
    } else if let Some(n) = text.strip_prefix("terrain:") {
        Ok(obscura::mesh::synthetic::terrain(count(n)?))
    } else if let Some(n) = text.strip_prefix("synthetic:") {
        Ok(obscura::mesh::synthetic::spheres(count(n)?))
    } else {
        load_mesh(std::path::Path::new(text))
    }
}

/// The time fractions at 10%, …, 90% of the reported progress of one bake.
fn track(mesh: &Mesh, options: &BakeOptions) -> Result<(f64, Vec<f64>), Failure> {
    let start = Instant::now();
    let log = Mutex::new(Vec::<(f64, f64)>::new());
    let monitor = |done: u64, total: u64| {
        if let Ok(mut log) = log.lock() {
            log.push((
                start.elapsed().as_secs_f64(),
                done as f64 / total.max(1) as f64,
            ));
        }
    };
    bake_with_progress(mesh, options, &monitor).map_err(|e| Failure::runtime(e.to_string()))?;
    let end = start.elapsed().as_secs_f64();
    let log = log
        .into_inner()
        .map_err(|_| Failure::runtime("monitor poisoned"))?;
    // From the first report (the solve's start: elements and structures are built before it).
    let t0 = log.first().map_or(0.0, |x| x.0);
    let fractions = (1..10)
        .map(|q| {
            let f = q as f64 / 10.0;
            log.iter()
                .find(|x| x.1 >= f)
                .map_or(f64::NAN, |x| (x.0 - t0) / (end - t0))
        })
        .collect();
    Ok((end - t0, fractions))
}

/// Runs the table.
pub fn run(args: &ProgressArgs) -> Result<(), Failure> {
    let pool = crate::shared::thread_pool(args.threads)?;
    let range = Range::Relative(1.0 / 12.0);
    let mut methods = vec![(
        "paper octree",
        BakeOptions::from_preset(Preset::Paper, range),
    )];
    let hierarchy = BakeOptions::from_preset(Preset::Paper, range).with_method(Method::Hierarchy);
    methods.push(("hierarchy", hierarchy));
    methods.push(("rays 64", BakeOptions::from_preset(Preset::Balanced, range)));
    out(&format!(
        "threads: {}; range L/12; time fraction of the solve when the progress reached 10% … 90%",
        pool.current_num_threads()
    ))?;
    out(&format!(
        "| {:<28} | {:<12} | {:>8} | {} |",
        "scene", "method", "seconds", "at 10% 20% 30% 40% 50% 60% 70% 80% 90%"
    ))?;
    out("|---|---|---:|---|")?;
    for text in &args.scenes {
        let mesh = scene(text)?;
        for (name, options) in &methods {
            let (seconds, fractions) = pool.install(|| track(&mesh, options))?;
            let row: Vec<String> = fractions.iter().map(|f| format!("{f:.2}")).collect();
            out(&format!(
                "| {:<28} | {:<12} | {:>8.2} | {} |",
                text,
                name,
                seconds,
                row.join(" ")
            ))?;
        }
    }
    Ok(())
}
