//! Measuring solves: median seconds over several runs plus the machine-independent counts
//! (pairs evaluated, nodes visited and culled) that explain them, and the machine's name that
//! every table carries. Used by `obscura-eval bench`, `theta-sweep` and `paper`.

use obscura::bake::{bake_elements, BakeError, BakeOptions};
use obscura::element::Elements;
use obscura::octree::TraversalStats;
use obscura::progress::{Progress, Repeat};

/// One measured configuration.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Measurement {
    pub mesh: String,
    pub elements: usize,
    pub method: String,
    pub range: String,
    pub hemisphere_test: bool,
    pub threads: usize,
    pub runs: u32,
    /// Median solve time (the octree build is timed separately).
    pub solve_seconds: f64,
    pub build_seconds: f64,
    #[serde(flatten)]
    pub counts: TraversalStats,
    /// Pairs evaluated per second of solve.
    pub pairs_per_second: f64,
    #[serde(skip)]
    pub accessibility: Vec<f32>,
}

/// Runs `options` on `elements` `runs` times (at least once) and keeps the median times.
pub fn measure(
    mesh: &str,
    elements: &Elements,
    options: &BakeOptions,
    runs: u32,
) -> Result<Measurement, BakeError> {
    measure_with(mesh, elements, options, runs, &|_, _| {})
}

/// [`measure`], reporting to `progress` the work of all runs together (`runs` × one run's).
pub fn measure_with(
    mesh: &str,
    elements: &Elements,
    options: &BakeOptions,
    runs: u32,
    progress: Progress<'_>,
) -> Result<Measurement, BakeError> {
    let runs = runs.max(1);
    let mut solve = Vec::new();
    let mut build = Vec::new();
    let mut last = None;
    for run in 0..runs as u64 {
        let part = Repeat {
            whole: progress,
            run,
            runs: runs as u64,
        };
        let r = bake_elements(elements, options, &part)?;
        solve.push(r.stats.solve_seconds);
        build.push(r.stats.build_seconds);
        last = Some(r);
    }
    let r = last.expect("at least one run");
    let solve_seconds = median(&mut solve);
    Ok(Measurement {
        mesh: mesh.to_string(),
        elements: elements.len(),
        method: options.method.to_string(),
        range: options.range.to_string(),
        hemisphere_test: options.knobs().hemisphere_test,
        threads: rayon::current_num_threads(),
        runs,
        solve_seconds,
        build_seconds: median(&mut build),
        counts: r.stats.traversal,
        pairs_per_second: r.stats.traversal.pairs_evaluated as f64 / solve_seconds.max(1e-12),
        accessibility: r.accessibility,
    })
}

/// The median of `v` (the mean of the middle two for even lengths); NaN if empty.
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The CPU's model name (from /proc/cpuinfo on Linux), or "unknown".
pub fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }
}
