//! The `obscura` command: parses flags, turns them into library options, runs, and maps errors
//! to exit codes (2 = bad input or usage, 1 = failure while working, 0 = success).
//! All the work is in the `obscura` library; `obscura paper` runs the paper reproduction of the
//! evaluation crate (`obscura_eval::paper`), whose other tools have their own binary,
//! `obscura-eval`.

mod bake;
mod batch;
mod cli;
mod compare;
mod demo;
mod failure;
mod merge;
mod progress;
mod request;
mod summary;
mod texture;
mod tile;

use clap::Parser;
use failure::Failure;
use std::process::ExitCode;

fn main() -> ExitCode {
    fixed_mmap_threshold();
    let args = cli::Cli::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("obscura: error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// glibc raises its mmap threshold each time a large block is freed (up to 32 MiB), after
/// which blocks below it come from the heap, whose freed pages stay resident. A bake frees and
/// allocates arrays of a few to tens of MB in turn, so at 4 M elements the solve held 65 B per
/// element instead of the 57 it uses (measured with `MALLOC_MMAP_THRESHOLD_=131072`, which
/// fixes the threshold at glibc's initial 128 KiB, as this does). Setting it explicitly turns
/// the adjustment off; solve times did not change measurably.
fn fixed_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes the allocator's tuning; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

fn run(args: cli::Cli) -> Result<(), Failure> {
    match args.command {
        cli::Command::Bake(a) if batch::wanted(&a) => batch::run(a),
        cli::Command::Bake(a) if tile::wanted(&a) => tile::bake_part(a),
        cli::Command::Bake(a) => bake::run(a),
        cli::Command::Merge(a) => merge::run(a),
        cli::Command::Tile(a) => tile::run(a),
        cli::Command::Compare(a) => compare::compare(a),
        cli::Command::Paper(a) => {
            let bar = |step: &str| -> Box<dyn obscura::job::Monitor> {
                Box::new(progress::StepBar(progress::Bar::new(step, false)))
            };
            obscura_eval::paper::run(&a, &bar).map_err(Failure::from)
        }
        cli::Command::Demo(a) => demo::run(a),
        cli::Command::Render(a) => demo::render(a),
    }
}
