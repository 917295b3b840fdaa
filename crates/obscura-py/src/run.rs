//! Running a bake off the calling thread: the GIL released while it runs, progress forwarded
//! to a Python callable from the calling thread (at most every [`POLL`]), and Ctrl-C (or an
//! exception raised by that callable) turned into the library's cancellation.

use obscura::job::Monitor;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// How often the calling thread wakes to report progress and check for signals: ten times a
/// second, so Ctrl-C stops a bake well within a second (the library skips its remaining
/// chunks once cancelled).
pub const POLL: Duration = Duration::from_millis(100);

/// The bake's monitor: the latest progress, and the flag the calling thread raises to stop it.
#[derive(Default)]
pub struct Watch {
    done: AtomicU64,
    total: AtomicU64,
    cancel: AtomicBool,
}

/// The job's stages report to the same counters (each stage starts its own count).
impl obscura::job::Watch for Watch {
    fn progress(&self, done: u64, total: u64) {
        Monitor::progress(self, done, total)
    }
    fn cancelled(&self) -> bool {
        Monitor::cancelled(self)
    }
}

impl Monitor for Watch {
    fn progress(&self, done: u64, total: u64) {
        self.total.store(total, Ordering::Relaxed);
        self.done.fetch_max(done, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// Runs `work` on a worker thread (which installs the job's own pool of threads) while the
/// calling thread, without the GIL, waits for it; every [`POLL`] it takes the GIL
/// back to call `progress(done, total)` (when the count moved) and to check for signals. A
/// KeyboardInterrupt (or an exception from `progress`) cancels the work and is raised once it
/// has stopped. A panic in the library becomes a RuntimeError, never a crash.
pub fn run<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&Watch) -> T + Send,
) -> PyResult<T> {
    let watch = Watch::default();
    let finished = (Mutex::new(false), Condvar::new());
    std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let r = catch_unwind(AssertUnwindSafe(|| work(&watch)));
            *finished.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
            finished.1.notify_all();
            r
        });
        let mut reported = (0, 0);
        let mut failure: Option<PyErr> = None;
        loop {
            let done = py.detach(|| {
                let guard = finished.0.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = finished
                    .1
                    .wait_timeout_while(guard, POLL, |f| !*f)
                    .unwrap_or_else(|e| e.into_inner());
                *guard
            });
            if failure.is_none() {
                let now = (
                    watch.done.load(Ordering::Relaxed),
                    watch.total.load(Ordering::Relaxed),
                );
                if let Some(cb) = progress.filter(|_| now != reported && now.1 > 0) {
                    reported = now;
                    failure = cb.call1(now).err();
                }
                if failure.is_none() {
                    failure = py.check_signals().err();
                }
                if failure.is_some() {
                    watch.cancel.store(true, Ordering::Relaxed);
                }
            }
            if done {
                break;
            }
        }
        let result = worker.join().unwrap_or_else(Err);
        if let Some(e) = failure {
            return Err(e);
        }
        result.map_err(|panic| {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            PyRuntimeError::new_err(format!("internal error in obscura (please report): {why}"))
        })
    })
}
