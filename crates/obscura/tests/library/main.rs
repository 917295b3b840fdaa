//! The library's integration tests on real meshes, as one test binary (each separate binary
//! links the library and its dependencies again). One module per subject.

mod accuracy;
mod bent;
mod gltf_compressed;
mod gltf_draco_corpus;
mod gltf_layout;
mod seeds;
mod solver;
mod texture;
mod tiles;
mod tiles_gltf;
mod transfer;
