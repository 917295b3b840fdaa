//! `obscura-eval bench`: the kernel's throughput, every method × range × hemisphere test on
//! the shared meshes, thread scaling, and (with `--scaling`) cost and memory against n on
//! generated scenes. Prints Markdown tables; `--json` keeps everything.
//!
//! The scaling runs bake with the `obscura` binary that sits beside `obscura-eval` (`cargo
//! build --release` puts it in `target/release`, where `cargo run --release -p obscura-eval`
//! puts this one), one process per run, and read its `--report`: the peak memory is then that
//! of a real `obscura bake` (its allocator settings, orientation check and outputs included)
//! and of nothing else. Build it first, or the runs measure a stale `obscura`.

use crate::cli::BenchArgs;
use crate::failure::Failure;
use crate::measure::{cpu_name, measure, Measurement};
use crate::print::{out, table_head, write_json};
use crate::shared::thread_pool;
use crate::shared::{load_named, meshes_or};
use obscura::bake::{BakeOptions, Kernel, Method, Range};
use obscura::cpu;
use obscura::element::Elements;
use serde_json::json;
use std::path::{Path, PathBuf};

/// The shared meshes benchmarked by default.
pub const DEFAULT_MESHES: [&str; 3] = ["teapot", "stanford-bunny", "nefertiti"];

/// The machine's peak: 2 cores × 2 FMA units × 16 lanes × 2.6 GHz ÷ ~20 vector ops per pair
/// (an estimate for a 2-core AVX-512 CPU at 2.6 GHz; docs/measured-choices.md): about 10.7 G
/// pairs/s.
const PEAK_PAIRS_PER_SECOND: f64 = 10.7e9;

fn load(path: &Path) -> Result<(String, Elements), Failure> {
    let (name, m) = load_named(path)?;
    Ok((name, Elements::from_mesh(&m)))
}

/// The `obscura` binary the scaling runs bake with: the one beside this executable.
pub fn obscura_binary() -> Result<PathBuf, Failure> {
    let exe = std::env::current_exe().map_err(|e| Failure::runtime(e.to_string()))?;
    let bin = exe.with_file_name(format!("obscura{}", std::env::consts::EXE_SUFFIX));
    if bin.is_file() {
        Ok(bin)
    } else {
        Err(Failure::runtime(format!(
            "--scaling bakes with the obscura binary beside this one, and there is none at {}: \
             build it with `cargo build --release` from the repository root",
            bin.display()
        )))
    }
}

/// Runs the benchmark that `args` describe.
pub fn run(args: &BenchArgs) -> Result<(), Failure> {
    // Before hours of timing, not after them.
    let obscura = if args.scaling.is_empty() {
        None
    } else {
        Some(obscura_binary()?)
    };
    let pool = thread_pool(args.table.threads)?;
    let threads = pool.current_num_threads();
    let meshes = meshes_or(&args.meshes, &DEFAULT_MESHES);
    let mut report = serde_json::Map::new();
    out(&format!(
        "obscura-eval bench — CPU: {}, SIMD: {}, threads: {threads}, runs: {} (median), command: `{}`",
        cpu_name(),
        cpu::simd_level(),
        args.runs,
        std::env::args().collect::<Vec<_>>().join(" ")
    ))?;
    report.insert("cpu".into(), cpu_name().into());
    report.insert("simd".into(), cpu::simd_level().into());
    report.insert("threads".into(), threads.into());

    // 1. The kernel: all pairs on the largest mesh, SIMD against the scalar oracle.
    let (kname, kel) = load(meshes.last().expect("at least one mesh"))?;
    let brute = |kernel| {
        BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::of(Method::Brute)
        }
        .with_disk(|k| k.kernel = kernel)
    };
    let fast = pool
        .install(|| measure(&kname, &kel, &brute(Kernel::Simd), args.runs))
        .map_err(|e| Failure::input(e.to_string()))?;
    let slow = pool
        .install(|| measure(&kname, &kel, &brute(Kernel::Scalar), 1))
        .map_err(|e| Failure::input(e.to_string()))?;
    let kernel_rate = fast.pairs_per_second;
    out("")?;
    out("## Kernel: all pairs (brute force, range inf)")?;
    table_head(
        "| mesh | elements | kernel | solve s | G pairs/s | of ~10.7 G/s | vs scalar |",
        "|---|---:|---|---:|---:|---:|---:|",
    )?;
    for (label, m) in [(cpu::simd_level(), &fast), ("scalar", &slow)] {
        out(&format!(
            "| {} | {} | {} | {:.3} | {:.2} | {:.0}% | {:.1}x |",
            m.mesh,
            m.elements,
            label,
            m.solve_seconds,
            m.pairs_per_second / 1e9,
            100.0 * m.pairs_per_second / PEAK_PAIRS_PER_SECOND,
            m.pairs_per_second / slow.pairs_per_second
        ))?;
    }
    report.insert(
        "kernel".into(),
        json!({"simd": fast, "scalar": slow, "ratio": fast.pairs_per_second / slow.pairs_per_second}),
    );

    // 2. Methods on the shared meshes.
    out("")?;
    out("## Methods")?;
    table_head(
        "| mesh | elements | method | range | hemisphere | solve s | pairs evaluated | nodes visited | culled range | culled hemisphere | G pairs/s | of kernel rate | max abs vs brute |",
        "|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    )?;
    let mut rows: Vec<Measurement> = Vec::new();
    for path in &meshes {
        let (name, elements) = load(path)?;
        for range in [Range::Infinite, Range::PAPER] {
            let mut configs = vec![
                (Method::Octree, false),
                (Method::Octree, true),
                (Method::Hierarchy, true),
            ];
            if args.brute || range != Range::Infinite {
                configs.insert(0, (Method::Brute, true));
            }
            let mut group: Vec<Measurement> = Vec::new();
            for (method, hemi) in configs {
                let options = BakeOptions {
                    range,
                    ..BakeOptions::of(method)
                }
                .with_disk(|k| k.hemisphere_test = hemi);
                let r = pool
                    .install(|| measure(&name, &elements, &options, args.runs))
                    .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
                let diff = group
                    .iter()
                    .find(|g| g.method == "brute")
                    .and_then(|b| {
                        obscura::bake::compare::compare(&b.accessibility, &r.accessibility).ok()
                    })
                    .map(|c| c.max_abs_error);
                out(&format!(
                    "| {} | {} | {} | {} | {} | {:.4} | {} | {} | {} | {} | {:.2} | {:.0}% | {} |",
                    r.mesh,
                    r.elements,
                    r.method,
                    r.range,
                    if r.hemisphere_test { "yes" } else { "no" },
                    r.solve_seconds,
                    r.counts.pairs_evaluated,
                    r.counts.nodes_visited,
                    r.counts.nodes_culled_range,
                    r.counts.nodes_culled_hemisphere,
                    r.pairs_per_second / 1e9,
                    100.0 * r.pairs_per_second / kernel_rate,
                    diff.map_or("–".into(), |d| format!("{d:.1e}")),
                ))?;
                group.push(r);
            }
            rows.extend(group);
        }
    }
    report.insert(
        "methods".into(),
        serde_json::to_value(&rows).unwrap_or_default(),
    );

    // 3. Threads: the same solve on 1 thread and on all.
    out("")?;
    out("## Threads")?;
    table_head(
        "| mesh | method | range | threads | solve s | speed-up |",
        "|---|---|---|---:|---:|---:|",
    )?;
    let mut thread_rows = Vec::new();
    for (method, range) in [
        (Method::Octree, Range::PAPER),
        (Method::Brute, Range::Infinite),
    ] {
        let o = BakeOptions {
            range,
            ..BakeOptions::of(method)
        };
        let one = thread_pool(Some(1))?
            .install(|| measure(&kname, &kel, &o, args.runs))
            .map_err(|e| Failure::input(e.to_string()))?;
        let all = pool
            .install(|| measure(&kname, &kel, &o, args.runs))
            .map_err(|e| Failure::input(e.to_string()))?;
        for m in [&one, &all] {
            out(&format!(
                "| {} | {} | {} | {} | {:.4} | {:.2}x |",
                m.mesh,
                m.method,
                m.range,
                m.threads,
                m.solve_seconds,
                one.solve_seconds / m.solve_seconds
            ))?;
        }
        thread_rows.push(json!({"one": one, "all": all}));
    }
    report.insert("threads_scaling".into(), thread_rows.into());

    // 4. Cost and memory against n, each in a fresh process so peak memory is its own.
    if let Some(obscura) = obscura {
        out("")?;
        out("## Scaling on generated scenes (512 spheres; each run in its own process)")?;
        out("")?;
        out(
            "Memory: *process* is the peak resident memory of the whole `obscura bake` run \
             (generating the mesh, the orientation check, the solve, the outputs); *solve* is \
             the peak during the solve (elements, octree, all passes) minus the resident memory \
             just before it (the loaded mesh), i.e. what the solve itself added; both per \
             element too. – where the peak cannot be reset (not Linux).",
        )?;
        table_head(
            "| scene | elements | method | range | solve s | pairs evaluated | nodes visited | process peak MiB | process B/element | solve added MiB | solve B/element |",
            "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|",
        )?;
        let mut scale_rows = Vec::new();
        for &n in &args.scaling {
            for (method, range) in [("octree", "L/12"), ("hierarchy", "inf")] {
                let dir =
                    std::env::temp_dir().join(format!("obscura-bench-{}", std::process::id()));
                std::fs::create_dir_all(&dir).map_err(|e| Failure::runtime(e.to_string()))?;
                let rep = dir.join("report.json");
                let mut cmd = std::process::Command::new(&obscura);
                cmd.args([
                    "bake",
                    &format!("synthetic:{n}"),
                    "--method",
                    method,
                    "--range",
                    range,
                    "--quiet",
                ])
                .arg("--report")
                .arg(&rep);
                if let Some(t) = args.table.threads {
                    cmd.args(["--threads", &t.to_string()]);
                }
                let status = cmd.status().map_err(|e| Failure::runtime(e.to_string()))?;
                if !status.success() {
                    return Err(Failure::runtime(format!(
                        "scaling run synthetic:{n} failed"
                    )));
                }
                let r: serde_json::Value = serde_json::from_slice(
                    &std::fs::read(&rep).map_err(|e| Failure::runtime(e.to_string()))?,
                )
                .map_err(|e| Failure::runtime(e.to_string()))?;
                let _ = std::fs::remove_dir_all(&dir);
                let elements = r["elements"].as_u64().unwrap_or(0);
                // MiB and bytes per element of a report key, "–" where it is absent.
                let memory = |key: &str| {
                    r[key]
                        .as_u64()
                        .map_or(["–".to_string(), "–".to_string()], |b| {
                            [
                                format!("{:.0}", b as f64 / (1u64 << 20) as f64),
                                format!("{:.0}", b as f64 / elements.max(1) as f64),
                            ]
                        })
                };
                let [peak_mib, peak_per] = memory("peak_rss_bytes");
                let [solve_mib, solve_per] = memory("solve_added_rss_bytes");
                out(&format!(
                    "| synthetic:{n} | {elements} | {method} | {range} | {:.3} | {} | {} | {peak_mib} | {peak_per} | {solve_mib} | {solve_per} |",
                    r["seconds"]["solve"].as_f64().unwrap_or(f64::NAN),
                    r["pairs_evaluated"],
                    r["nodes_visited"],
                ))?;
                scale_rows.push(r);
            }
        }
        report.insert("scaling".into(), scale_rows.into());
    }

    write_json(args.table.json.as_deref(), &report)
}
