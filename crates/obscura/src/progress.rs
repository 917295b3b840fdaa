//! The progress callback every long stage takes.

/// Progress callback: `(done, total)` in units of work (receiver evaluations); called from
/// worker threads, so it must be cheap and `Sync`.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);
