//! Fuzz target: the PLY loader on arbitrary bytes. It must return a valid mesh or a one-line
//! error naming the file, and never panic (see `obscura_fuzz`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use obscura::mesh::Format;

fuzz_target!(|data: &[u8]| {
    obscura_fuzz::load_and_check(data, Format::Ply, &obscura_fuzz::loader_options());
});
