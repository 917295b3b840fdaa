//! Fuzz target: the glTF loader on arbitrary bytes, read both as a GLB container and as `.gltf`
//! JSON in a folder that holds a real external buffer (`buffer.bin`, `sub/buffer.bin`). Each
//! must return a valid mesh or a one-line error naming the file, and never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use obscura::mesh::Format;

fuzz_target!(|data: &[u8]| {
    let options = obscura_fuzz::loader_options();
    obscura_fuzz::load_and_check(data, Format::Glb, &options);
    obscura_fuzz::load_and_check(data, Format::Gltf, &options);
});
