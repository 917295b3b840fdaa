//! Throughput of the group kernel (`solver::kernel` and `solver::simd`) in pairs per second on
//! the nefertiti bust (49,971 elements), no range cutoff:
//! - `kernel/slice-4096/<level>[-fused]`: one thread, 4096 receivers × all emitters in spans of
//!   256, at every available level, exact and (where it differs) fused;
//! - `all-pairs-2-threads/<level>[-fused]`: all n² pairs on a 2-thread rayon pool over blocks of
//!   64 receivers, at the best level, as `solver::solve_brute` does.
//!
//! Run: `cargo bench -p obscura --features bench --bench kernel` (about a minute and a half). Besides criterion's
//! report it prints, best of 3, G pairs/s per wall-clock second and per CPU-second of this
//! process's threads (Linux `/proc/self/task/*/schedstat`; on a machine shared with other jobs
//! the second is the steadier number), and for all pairs the fraction of 10.7 G pairs/s, the
//! 2-core FMA-throughput limit quoted in the issue.

use criterion::measurement::WallTime;
use criterion::{
    criterion_group, criterion_main, BenchmarkGroup, BenchmarkId, Criterion, Throughput,
};
use obscura::cpu::{self, Level};
use obscura::element::Elements;
use obscura::solver::kernel::Emitters;
use obscura::solver::simd;
use rayon::prelude::*;
use std::time::{Duration, Instant};

const SPAN: usize = 256;
const SLICE: usize = 4096;
/// Receivers per rayon task in the all-pairs run.
const TASK: usize = 64;
const FMA_LIMIT: f64 = 10.7e9;

/// A criterion group of 10 samples after a short warm-up, measured for `seconds`, its
/// throughput `pairs` form factors per iteration.
fn bench_group<'c>(
    c: &'c mut Criterion,
    name: &str,
    seconds: u64,
    pairs: usize,
) -> BenchmarkGroup<'c, WallTime> {
    let mut group = c.benchmark_group(name);
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(seconds))
        .throughput(Throughput::Elements(pairs as u64));
    group
}

fn nefertiti() -> Elements {
    Elements::from_mesh(&obscura::testing::shared_mesh("nefertiti"))
}

/// CPU time of all of this process's threads so far, where Linux tells it.
fn cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// Runs `f` 3 times; prints the best wall-clock and CPU-time throughputs for `pairs` pairs.
fn report(what: &str, pairs: f64, limit: Option<f64>, mut f: impl FnMut()) {
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        let c = cpu_seconds();
        let t = Instant::now();
        f();
        wall = wall.min(t.elapsed().as_secs_f64());
        if let (Some(c0), Some(c1)) = (c, cpu_seconds()) {
            cpu = cpu.min(c1 - c0);
        }
    }
    let fraction = limit.map_or(String::new(), |l| {
        format!(
            " = {:.0}% of the 10.7 G/s FMA limit",
            100.0 * pairs / wall / l
        )
    });
    eprintln!(
        "{what}: {:.3} s, {:.2} G pairs/s{fraction}; {:.3} CPU-s, {:.2} G pairs per CPU-s",
        wall,
        pairs / wall / 1e9,
        cpu,
        pairs / cpu / 1e9
    );
}

fn spans(n: usize) -> Vec<(u32, u32)> {
    (0..n)
        .step_by(SPAN)
        .map(|s| (s as u32, (s + SPAN).min(n) as u32))
        .collect()
}

/// The kernel at `level`, exact or fused.
type Kernel =
    fn(Level, &Elements, std::ops::Range<usize>, Emitters<'_>, &[(u32, u32)], f32, &mut [f64]);

fn kernel_for(fused: bool) -> Kernel {
    if fused {
        simd::accumulate_fused_with
    } else {
        simd::accumulate_with
    }
}

/// The variants worth timing: every level exact, and fused where fusing changes the code.
fn variants() -> Vec<(Level, bool, String)> {
    let mut v = Vec::new();
    for level in Level::available() {
        v.push((level, false, level.name().to_string()));
        if !matches!(level, Level::Scalar | Level::Sse2) {
            v.push((level, true, format!("{}-fused", level.name())));
        }
    }
    v
}

fn all_pairs(kernel: Kernel, level: Level, set: &Elements, spans: &[(u32, u32)], out: &mut [f64]) {
    let emitters = Emitters {
        elements: set,
        weighted_area: &set.area,
    };
    out.par_chunks_mut(TASK).enumerate().for_each(|(b, out)| {
        out.fill(0.0);
        let first = b * TASK;
        let receivers = first..first + out.len();
        kernel(level, set, receivers, emitters, spans, f32::INFINITY, out);
    });
}

fn kernel(c: &mut Criterion) {
    let set = nefertiti();
    let n = set.len();
    let spans = spans(n);
    let emitters = Emitters {
        elements: &set,
        weighted_area: &set.area,
    };
    let first = n / 2 - SLICE / 2;
    eprintln!("nefertiti: {n} elements; best level {}", cpu::simd_level());

    let mut group = bench_group(c, "kernel", 2, SLICE * n);
    let mut out = vec![0.0f64; SLICE];
    // One thread's slice of receivers against every emitter.
    let slice = |level, fused, out: &mut [f64]| {
        out.fill(0.0);
        let receivers = first..first + SLICE;
        kernel_for(fused)(level, &set, receivers, emitters, &spans, f32::INFINITY, out);
    };
    for (level, fused, name) in variants() {
        let what = format!("slice 4096 × {n}, 1 thread, {name}");
        report(&what, (SLICE * n) as f64, None, || {
            slice(level, fused, &mut out)
        });
    }
    for (level, fused, name) in variants() {
        group.bench_function(BenchmarkId::new("slice-4096", name), |b| {
            b.iter(|| slice(level, fused, &mut out))
        });
    }
    group.finish();

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a 2-thread pool");
    let mut out = vec![0.0f64; n];
    let best = Level::best();
    let pairs = (n * n) as f64;
    let mut group = bench_group(c, "all-pairs-2-threads", 3, n * n);
    for fused in [false, true] {
        let kernel = kernel_for(fused);
        let name = format!("{}{}", best.name(), if fused { "-fused" } else { "" });
        let what = format!("all {n}² pairs, 2 threads, {name}");
        report(&what, pairs, Some(FMA_LIMIT), || {
            pool.install(|| all_pairs(kernel, best, &set, &spans, &mut out))
        });
        group.bench_function(name, |b| {
            b.iter(|| pool.install(|| all_pairs(kernel, best, &set, &spans, &mut out)))
        });
    }
    group.finish();
}

criterion_group!(benches, kernel);
criterion_main!(benches);
