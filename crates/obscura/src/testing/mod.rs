//! What the tests of every crate in the workspace share, in one place: compiled for this
//! crate's unit tests, and with the `testing` feature for the integration tests of the
//! library, the CLI and the evaluation crate (which enable it in their `[dev-dependencies]`
//! only, so it is never part of a user's build).
//!
//! - [`data`]: the test meshes and reference values in the repository's `data/` (tests that need
//!   them fail, saying where they looked, when they are missing; none is skipped).
//! - [`scenes`]: small scenes with known shapes built in code (planes, the unit square,
//!   spheres, disks, random scenes, the NaN pattern) and helpers tests of several modules use.
//! - [`encode`]: one scene written in every format the loaders read, for valid files of each
//!   format and malformed files made by breaking one in one place.
//! - [`process`]: running a command-line binary and reading what it printed.
//!
//! Not a stable API: only the workspace's tests use it.

pub mod assets;
pub mod data;
pub mod encode;
mod meshes;
pub mod process;
pub mod scenes;

pub use data::*;
pub use process::*;
pub use scenes::*;
