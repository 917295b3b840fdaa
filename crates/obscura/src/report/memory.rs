//! The resident memory of the process and of one phase of it, for `obscura bake`'s report
//! (`peak_rss_bytes`, `solve_peak_rss_bytes`, `solve_added_rss_bytes`: bytes per element for
//! the solve; the evaluation crate's scaling runs read them from it).
//!
//! Linux only: the counters come from `/proc/self/status` (`VmHWM`, `VmRSS`) and the peak is
//! reset through `/proc/self/clear_refs`. Elsewhere every function returns `None` (or `false`),
//! so that no wrong number is ever reported.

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

// The counters exist on Linux only.
#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    const MIB: u64 = 1 << 20;

    /// Runs `body` only in a fresh copy of this test binary that runs the test `name` alone on
    /// one thread, so that no other test allocates beside it while it reads the process's
    /// memory counters; the calling test passes if that copy does.
    fn alone(name: &str, body: impl FnOnce()) {
        const CHILD: &str = "OBSCURA_MEMORY_TEST_CHILD";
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
    fn touched_block() -> Vec<u8> {
        std::hint::black_box(vec![1u8; (64 * MIB) as usize])
    }

    #[test]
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
