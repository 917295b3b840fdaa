//! # obscura-eval: how well and how fast obscura bakes
//!
//! The evaluation tools, kept out of the user's `obscura` binary and the core library (issue
//! 12): none of this is needed to bake. Not published. The binary `obscura-eval` has one
//! subcommand per evaluation ([`cli::Command`]), run from the repository root with the test
//! data in `data`:
//!
//! - [`bench`](mod@bench) (`obscura-eval bench`): the kernel's rate, every method × range × hemisphere test
//!   on the shared meshes, thread scaling, and with `--scaling` cost and memory against n;
//! - [`accuracy`] (`obscura-eval accuracy`): every method and preset against the ray-traced
//!   reference (the README's accuracy table);
//! - [`visibility`] (`obscura-eval visibility`): point-based against rays at equal RMSE;
//! - [`theta_sweep`] (`obscura-eval theta-sweep`): the hierarchy's θ against the exact disk sum;
//! - [`paper`] (`obscura-eval paper`, and the user's `obscura paper`, which calls it): the
//!   paper's tables and figures;
//! - [`rays_accuracy`] (`obscura-eval rays-accuracy`): the ray tracer alone against the
//!   reference;
//! - [`vertex_fit`] (`obscura-eval vertex-fit`): per-vertex sampling against the least-squares
//!   fit, judged over the surface, on the shared meshes and decimated copies;
//! - [`progress`] (`obscura-eval progress`): how well a bake's reported progress tracks its time;
//! - [`texture_sharing`] (`obscura-eval texture-sharing`): the coarse-to-fine texture bake
//!   against tracing every texel.
//!
//! [`measure`] times one configuration; [`shared`] finds the test data; [`print`](mod@print) writes tables
//! and JSON; every evaluation returns a [`Failure`] with its exit code.

pub mod accuracy;
pub mod atlas_transfer;
pub mod bench;
pub mod cli;
mod failure;
pub mod measure;
pub mod paper;
pub mod print;
pub mod progress;
pub mod rays_accuracy;
pub mod real_assets;
pub mod shared;
pub mod texture_sharing;
pub mod theta_sweep;
pub mod vertex_fit;
pub mod visibility;

pub use failure::Failure;

/// Runs one evaluation.
pub fn run(command: cli::Command) -> Result<(), Failure> {
    match command {
        cli::Command::AtlasTransfer(a) => atlas_transfer::run(&a),
        cli::Command::Bench(a) => bench::run(&a),
        cli::Command::Accuracy(a) => accuracy::run(&a),
        cli::Command::Visibility(a) => visibility::run(&a),
        cli::Command::ThetaSweep(a) => theta_sweep::run(&a),
        cli::Command::Paper(a) => paper::run(&a, &paper::no_bars),
        cli::Command::RaysAccuracy(a) => rays_accuracy::run(&a),
        cli::Command::VertexFit(a) => vertex_fit::run(&a),
        cli::Command::Progress(a) => progress::run(&a),
        cli::Command::TextureSharing(a) => texture_sharing::run(&a),
        cli::Command::RealAssets(a) => real_assets::run(&a),
    }
}
