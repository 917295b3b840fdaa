//! `obscura bench`: timings and counts per method × range × hemisphere test.

use crate::cli::BenchArgs;
use crate::Failure;

pub fn run(_args: BenchArgs) -> Result<(), Failure> {
    Err(Failure::runtime("bench is not built yet"))
}
