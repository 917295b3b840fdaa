//! What every long stage reports to and asks of its caller: progress, and whether to stop.

use std::sync::atomic::{AtomicU64, Ordering};

/// The watcher of a long stage: `progress(done, total)` in units of work (receiver
/// evaluations), called from worker threads (so it must be cheap and `Sync`), and
/// `cancelled()`, polled between chunks of work. Once it returns true the stage stops early
/// and its caller in [`crate::bake`] returns [`crate::bake::BakeError::Cancelled`] instead of
/// a partial result. A plain closure `|done, total| …` is a monitor that never cancels.
pub trait Monitor: Sync {
    fn progress(&self, done: u64, total: u64);
    fn cancelled(&self) -> bool {
        false
    }
}

impl<F: Fn(u64, u64) + Sync> Monitor for F {
    fn progress(&self, done: u64, total: u64) {
        self(done, total)
    }
}

/// How stages take their monitor.
pub type Progress<'a> = &'a dyn Monitor;

/// The work a stage's threads have done so far, reported to its monitor as it grows.
pub struct Tally<'a> {
    monitor: Progress<'a>,
    done: AtomicU64,
    total: u64,
}

impl<'a> Tally<'a> {
    /// Nothing done yet of `total` units.
    pub fn new(monitor: Progress<'a>, total: u64) -> Self {
        Tally {
            monitor,
            done: AtomicU64::new(0),
            total,
        }
    }

    /// Reports `n` more units done (none: only asks) and says whether to go on (the monitor has
    /// not cancelled).
    pub fn tick(&self, n: usize) -> bool {
        if n > 0 {
            let d = self.done.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
            self.monitor.progress(d, self.total);
        }
        !self.monitor.cancelled()
    }
}

/// A monitor for one part of a larger job: adds `offset` to `done` and reports against
/// `total`, and cancels when the whole does.
pub struct Part<'a> {
    pub whole: Progress<'a>,
    pub offset: u64,
    pub total: u64,
}

impl Monitor for Part<'_> {
    fn progress(&self, done: u64, _: u64) {
        self.whole.progress(self.offset + done, self.total)
    }
    fn cancelled(&self) -> bool {
        self.whole.cancelled()
    }
}
