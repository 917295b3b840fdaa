//! What every long stage reports to and asks of its caller: progress, and whether to stop.

use std::sync::atomic::{AtomicU64, Ordering};

/// The watcher of a long stage: `progress(done, total)` in units of work whose rate is even
/// (so that an ETA from the rate so far is right): receiver evaluations where every receiver
/// costs about the same (the same rays each, the same pairs for brute force, every emitter at
/// unlimited range), and for the octree and the hierarchy at a finite range the receivers'
/// estimated pairs (emitters within range, counted on a grid before the sum; see
/// `solver/estimate.rs`). Called from worker threads (so it must be cheap and `Sync`), and
/// `cancelled()`, polled between chunks of work. Once it returns true the stage stops early
/// and its caller in [`bake`](mod@crate::bake) returns [`crate::bake::BakeError::Cancelled`] instead of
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

    /// Reports `n` more units done (none: nothing).
    pub fn add(&self, n: usize) {
        if n > 0 {
            let d = self.done.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
            self.monitor.progress(d, self.total);
        }
    }

    /// [`Tally::add`], then whether to go on (the monitor has not cancelled).
    pub fn tick(&self, n: usize) -> bool {
        self.add(n);
        !self.monitor.cancelled()
    }
}

/// A monitor for one part of a larger job that stands for `share` of the whole's `total`
/// units, after `offset` of them: the part's own `(done, its total)` — in whatever unit it
/// counts — is scaled to its share, so the whole never overshoots; cancels when the whole does.
pub struct Part<'a> {
    pub whole: Progress<'a>,
    pub offset: u64,
    pub share: u64,
    pub total: u64,
}

impl Monitor for Part<'_> {
    fn progress(&self, done: u64, total: u64) {
        let scaled = (done.min(total) as u128 * self.share as u128)
            .checked_div(total as u128)
            .unwrap_or(0) as u64;
        self.whole.progress(self.offset + scaled, self.total)
    }
    fn cancelled(&self) -> bool {
        self.whole.cancelled()
    }
}

/// A monitor that never reports more done than the total: for a whole whose parts' sizes are
/// upper bounds (a coarse-to-fine texture bake settles some texels twice over).
pub struct Capped<'a>(pub Progress<'a>);

impl Monitor for Capped<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.progress(done.min(total), total)
    }
    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }
}

/// A monitor for run `run` of `runs` equal runs of one job: each run's `(done, total)` is
/// reported as `(run · total + done, runs · total)`, so the whole goes from 0 to its end once
/// whatever unit the runs count in; cancels when the whole does. (The evaluation's.)
#[cfg(any(test, feature = "internals"))]
pub struct Repeat<'a> {
    pub whole: Progress<'a>,
    pub run: u64,
    pub runs: u64,
}

#[cfg(any(test, feature = "internals"))]
impl Monitor for Repeat<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.whole
            .progress(self.run * total + done, self.runs * total)
    }
    fn cancelled(&self) -> bool {
        self.whole.cancelled()
    }
}

/// No ETA before this much time has passed…
const ETA_AFTER: std::time::Duration = std::time::Duration::from_secs(1);
/// …and before this fraction of the work is done.
const ETA_FRACTION: f64 = 0.02;

/// The time left for a job that has done `done` of `total` units of work in `elapsed`, at the
/// average rate since the start; `None` (show no ETA) in the first second, before 2% is done,
/// or when nothing is left. The average over the whole run rather than a recent rate: the
/// first chunks of a bake are the slow ones (structures built, caches cold), and a rate taken
/// then said "23 minutes" for a 12-second job.
pub fn eta(done: u64, total: u64, elapsed: std::time::Duration) -> Option<std::time::Duration> {
    if total == 0 || done == 0 || done >= total || elapsed < ETA_AFTER {
        return None;
    }
    let fraction = done as f64 / total as f64;
    if fraction < ETA_FRACTION {
        return None;
    }
    Some(elapsed.mul_f64((1.0 - fraction) / fraction))
}

#[cfg(test)]
mod tests {
    use super::{eta, Monitor, Part, Repeat};
    use std::sync::Mutex;
    use std::time::Duration;

    #[test]
    fn parts_and_runs_scale_their_own_units_to_the_whole() {
        let seen = Mutex::new(Vec::new());
        let whole = |d: u64, t: u64| seen.lock().unwrap().push((d, t));
        // A part standing for 10 of 100 units after 5, counting 200 of its own.
        let part = Part {
            whole: &whole,
            offset: 5,
            share: 10,
            total: 100,
        };
        part.progress(50, 200);
        part.progress(200, 200);
        part.progress(0, 0);
        // Run 1 (the second) of 3, each counting 10.
        let run = Repeat {
            whole: &whole,
            run: 1,
            runs: 3,
        };
        run.progress(5, 10);
        run.progress(10, 10);
        let seen = seen.into_inner().unwrap();
        assert_eq!(seen, [(7, 100), (15, 100), (5, 100), (15, 30), (20, 30)]);
    }

    #[test]
    fn no_eta_in_the_first_second_or_before_two_percent() {
        let s = Duration::from_secs;
        assert_eq!(eta(50, 100, Duration::from_millis(900)), None);
        assert_eq!(eta(1, 100, s(10)), None);
        assert_eq!(eta(0, 100, s(10)), None);
        assert_eq!(eta(100, 100, s(10)), None);
        assert_eq!(eta(5, 0, s(10)), None);
    }

    /// A 12 s job whose first 5% took 3 s (a slow start): 57 s left at the average rate.
    #[test]
    fn the_eta_is_the_average_rate_over_the_work_done() {
        assert_eq!(eta(5, 100, Duration::from_secs(3)).unwrap().as_secs(), 57);
        assert_eq!(
            eta(50, 100, Duration::from_secs(6)),
            Some(Duration::from_secs(6))
        );
    }
}
