//! The `obscura-eval` command: parses the subcommand and its flags, runs that evaluation, and
//! maps its error to an exit code (2 = bad input or usage, 1 = failure while working).

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = obscura_eval::cli::Cli::parse();
    match obscura_eval::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("obscura-eval: error: {f}");
            ExitCode::from(f.exit_code())
        }
    }
}
