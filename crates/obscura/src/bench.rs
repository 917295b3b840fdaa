//! Measuring solves: median seconds over several runs plus the machine-independent counts
//! (pairs evaluated, nodes visited and culled) that explain them, and the resident memory of
//! the process and of one phase of it (issue 5: bytes per element for the solve). Used by
//! `obscura bench`, `obscura bake` and `obscura paper`.

use crate::bake::{bake_elements, BakeError, BakeOptions};
use crate::element::Elements;
use crate::octree::traverse::TraversalStats;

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
    let runs = runs.max(1);
    let mut solve = Vec::new();
    let mut build = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let r = bake_elements(elements, options, &|_, _| {})?;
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
        hemisphere_test: options.hemisphere_test,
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

/// Peak resident memory of this process in bytes (Linux `VmHWM`), if known. After
/// [`reset_peak_rss`] it is the peak since the reset.
pub fn peak_rss_bytes() -> Option<u64> {
    status_bytes("VmHWM:")
}

/// Resident memory of this process now, in bytes (Linux `VmRSS`), if known.
pub fn current_rss_bytes() -> Option<u64> {
    status_bytes("VmRSS:")
}

/// Resets this process's peak resident memory ([`peak_rss_bytes`]) to its current resident
/// memory, by writing `5` to `/proc/self/clear_refs` (Linux 4.0 and later). Returns whether
/// that worked; where it did not, the peak is unchanged.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", b"5").is_ok()
}

/// A field of `/proc/self/status` given in kB (`"VmHWM:   1234 kB"`), in bytes.
fn status_bytes(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// The resident memory of one phase of a process (e.g. the solve, apart from loading the
/// mesh), measured by resetting the peak at its start. The process's own peak is kept: ask
/// [`PhaseMemory::process_peak`] instead of [`peak_rss_bytes`] once a phase has begun.
#[derive(Clone, Copy, Debug)]
pub struct PhaseMemory {
    /// The process's peak before the reset.
    peak_before: u64,
    /// Resident memory just before the reset: what the phase starts on top of.
    start: u64,
}

/// What a phase used: its peak and that peak above the resident memory at its start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PhaseUsage {
    /// Peak resident memory of the process during the phase, in bytes.
    pub peak: u64,
    /// `peak` minus the resident memory just before the phase: what the phase added.
    pub added: u64,
}

impl PhaseMemory {
    /// Records the resident memory now and resets the peak; `None` (and nothing reset) where
    /// the counters cannot be read or the peak cannot be reset, so that no wrong number is
    /// ever reported.
    pub fn begin() -> Option<PhaseMemory> {
        let peak_before = peak_rss_bytes()?;
        let start = current_rss_bytes()?;
        reset_peak_rss().then_some(PhaseMemory { peak_before, start })
    }

    /// The peak since [`PhaseMemory::begin`] and how far above the start it rose. Call it
    /// when the phase ends (anything after the phase also counts).
    pub fn usage(&self) -> Option<PhaseUsage> {
        let peak = peak_rss_bytes()?;
        Some(PhaseUsage {
            peak,
            added: peak.saturating_sub(self.start),
        })
    }

    /// The whole process's peak resident memory, before and since the reset.
    pub fn process_peak(&self) -> Option<u64> {
        Some(peak_rss_bytes()?.max(self.peak_before))
    }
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

    #[cfg(target_os = "linux")]
    const MIB: u64 = 1 << 20;

    /// Runs `body` only in a fresh copy of this test binary that runs the test `name` alone on
    /// one thread, so that no other test allocates beside it while it reads the process's
    /// memory counters; the calling test passes if that copy does.
    #[cfg(target_os = "linux")]
    fn alone(name: &str, body: impl FnOnce()) {
        const CHILD: &str = "OBSCURA_BENCH_MEMORY_TEST_CHILD";
        if std::env::var_os(CHILD).is_some() {
            body();
            return;
        }
        let module = module_path!().split_once("::").map_or("", |(_, m)| m);
        let exe = std::env::current_exe().expect("the test binary's path");
        let run = std::process::Command::new(exe)
            .args([&format!("{module}::{name}"), "--exact", "--test-threads=1"])
            .env(CHILD, "1")
            .output()
            .expect("the test binary runs again");
        assert!(
            run.status.success(),
            "{name} failed in its own process:\n{}{}",
            String::from_utf8_lossy(&run.stdout),
            String::from_utf8_lossy(&run.stderr)
        );
    }

    /// 64 MiB, every page written (so resident).
    #[cfg(target_os = "linux")]
    fn touched_block() -> Vec<u8> {
        std::hint::black_box(vec![1u8; (64 * MIB) as usize])
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn current_rss_rises_by_a_touched_block_and_falls_when_it_is_freed() {
        alone(
            "current_rss_rises_by_a_touched_block_and_falls_when_it_is_freed",
            || {
                let before = current_rss_bytes().unwrap();
                let block = touched_block();
                let with = current_rss_bytes().unwrap();
                assert!(with >= before + 60 * MIB, "{before} → {with}");
                drop(block);
                let after = current_rss_bytes().unwrap();
                assert!(after + 60 * MIB <= with, "{with} → {after}");
                // The kernel's counters are approximate by a few pages.
                assert!(peak_rss_bytes().unwrap() + MIB >= with);
            },
        );
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn resetting_the_peak_brings_it_down_to_the_current_rss() {
        alone(
            "resetting_the_peak_brings_it_down_to_the_current_rss",
            || {
                drop(touched_block());
                let old = peak_rss_bytes().unwrap();
                assert!(reset_peak_rss(), "/proc/self/clear_refs is not writable");
                let peak = peak_rss_bytes().unwrap();
                let now = current_rss_bytes().unwrap();
                assert!(peak <= old, "{old} → {peak}");
                assert!(
                    peak + 60 * MIB <= old,
                    "the freed block is still in the peak"
                );
                assert!(peak + MIB >= now, "peak {peak} below current {now}");
            },
        );
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn after_a_reset_a_touched_block_raises_the_peak_by_its_size() {
        alone(
            "after_a_reset_a_touched_block_raises_the_peak_by_its_size",
            || {
                assert!(reset_peak_rss());
                let p0 = peak_rss_bytes().unwrap();
                let block = touched_block();
                let p1 = peak_rss_bytes().unwrap();
                assert!(p1 >= p0 + 60 * MIB, "{p0} → {p1}");
                drop(block);
            },
        );
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_phase_reports_what_it_added_and_keeps_the_process_peak() {
        alone(
            "a_phase_reports_what_it_added_and_keeps_the_process_peak",
            || {
                // An earlier, larger peak that the phase must not hide from the process peak.
                drop(std::hint::black_box(vec![1u8; (128 * MIB) as usize]));
                let process = peak_rss_bytes().unwrap();
                let phase = PhaseMemory::begin().expect("the peak can be reset");
                let block = touched_block();
                let u = phase.usage().unwrap();
                drop(block);
                assert!(u.added >= 60 * MIB && u.added <= 72 * MIB, "{u:?}");
                assert!(u.peak + 60 * MIB <= process, "{u:?} vs {process}");
                assert!(phase.process_peak().unwrap() >= process);
            },
        );
    }
}
