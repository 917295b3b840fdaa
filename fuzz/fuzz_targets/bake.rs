//! Fuzz target: load → elements → bake, octree against brute force and point-based against the
//! conventions, on small meshes (at most 2000 vertices). Byte 0 picks the format, bytes 1–2 the
//! bake options (range, leaf size, hemisphere test, grouping, passes, emitter side, splat
//! angle); see `obscura_fuzz::bake_check`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    obscura_fuzz::single_thread();
    obscura_fuzz::bake_check(data);
});
