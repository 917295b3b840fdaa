//! The `obscura` binary's tests, one test binary for the whole command line (each integration
//! test binary links the library and its dependencies again: five of them cost minutes of a
//! fresh `cargo test --workspace`). One module per subject.

mod atlas_transfer;
mod batch;
mod bent;
mod contract;
mod corpus;
mod first_hour;
mod gltf_asset;
mod gltf_crate;
mod gltf_preserve;
mod gltf_readback;
mod gltf_texture;
mod readme;
mod real_assets;
mod tiles;
mod vertex_fit;
