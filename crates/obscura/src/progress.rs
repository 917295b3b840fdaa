//! What every long stage reports to and asks of its caller: progress, and whether to stop.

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
