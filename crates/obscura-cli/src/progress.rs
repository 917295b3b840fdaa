//! A progress bar on stderr, hidden when stderr is not a terminal or with `--quiet`.
//!
//! The ETA is the library's ([`obscura::job::eta`]), not indicatif's: indicatif's follows
//! the recent rate, and the first chunks of a bake are the slow ones, so it started at "eta
//! 23m" for a 12 s job. Ours is the average rate since the start over the work done, in the
//! stage's own units of work, hidden until a second has passed and 2% is done.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use obscura::job::{eta, Monitor};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A bar for `total` units of work; call [`Bar::update`] from workers.
pub struct Bar {
    bar: ProgressBar,
    start: Instant,
}

/// `eta 1m05s`, `eta 12s`, or nothing.
fn eta_text(eta: Option<Duration>) -> String {
    match eta.map(|d| d.as_secs()) {
        None => String::new(),
        Some(s) if s >= 60 => format!("eta {}m{:02}s", s / 60, s % 60),
        Some(s) => format!("eta {s}s"),
    }
}

impl Bar {
    pub fn new(label: &str, quiet: bool) -> Bar {
        let bar = ProgressBar::hidden();
        if !quiet && std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::stderr_with_hz(10));
            bar.set_style(
                ProgressStyle::with_template(
                    "{prefix:>8} [{bar:40.cyan/blue}] {percent:>3}% {elapsed} {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar.set_prefix(label.to_string());
        }
        Bar {
            bar,
            start: Instant::now(),
        }
    }

    /// Sets the position; safe to call from many threads.
    pub fn update(&self, done: u64, total: u64) {
        if self.bar.is_hidden() {
            return;
        }
        if self.bar.length() != Some(total) {
            self.bar.set_length(total);
        }
        self.bar.set_position(done);
        self.bar
            .set_message(eta_text(eta(done, total, self.start.elapsed())));
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A bar for one step of a longer job (`obscura paper`'s configurations): a library monitor
/// that clears itself when the step drops it.
pub struct StepBar(pub Bar);

impl Monitor for StepBar {
    fn progress(&self, done: u64, total: u64) {
        self.0.update(done, total)
    }
}

impl Drop for StepBar {
    fn drop(&mut self) {
        self.0.finish()
    }
}
