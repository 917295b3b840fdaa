//! The names of the shared meshes, in one file: [`SHARED_MESHES`] of the tests, which the
//! evaluation crate (whose normal build has no `testing` module) also compiles, by path, as its
//! list of the meshes it evaluates.

/// The shared meshes, in the reference's order (the order of the evaluation tables).
pub const SHARED_MESHES: [&str; 8] = [
    "teapot",
    "stanford-bunny",
    "nefertiti",
    "spot",
    "fandisk",
    "rocker-arm",
    "suzanne",
    "cow",
];
