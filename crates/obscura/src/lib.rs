//! # obscura: ambient occlusion baking for triangle meshes
//!
//! obscura computes per-vertex ambient occlusion (as *accessibility*: 1 = fully open) for real
//! triangle meshes. Its core is the method of Wassenius, "Accelerated Ambient Occlusion Using
//! Spatial Subdivision Structures": one oriented disk ("surface element") per vertex, the
//! disk-to-point form factor of Bunnell (GPU Gems 2, ch. 14) summed over emitters, and an octree
//! of elements that skips, exactly, the emitters beyond a range cutoff and the nodes behind the
//! receiver's tangent plane.
//!
//! Data flows one way: file → [`mesh::Mesh`] → [`element::Elements`] → [`octree::Octree`] →
//! [`solver`] → per-vertex values → [`output`].
//!
//! ```
//! use obscura::{bake, mesh::Mesh, BakeOptions};
//! // A unit square: nothing occludes anything, every vertex is fully open.
//! let mesh = Mesh::from_polygons(
//!     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     [[0u32, 1, 2, 3]],
//! );
//! let result = bake(&mesh, &BakeOptions::default()).unwrap();
//! assert!(result.accessibility.iter().all(|&a| a == 1.0));
//! ```

#![deny(unsafe_op_in_unsafe_fn)]
#![warn(clippy::undocumented_unsafe_blocks)]

pub mod bake;
pub(crate) mod bvh;
pub mod compare;
pub(crate) mod counts;
pub mod cpu;
#[cfg(feature = "render")]
pub mod demo;
pub mod element;
pub(crate) mod math;
pub mod memory;
pub mod mesh;
pub mod octree;
pub mod orientation;
pub mod output;
pub mod pointbased;
pub mod progress;
pub mod rays;
#[cfg(feature = "render")]
pub mod render;
pub mod report;
pub(crate) mod sampling;
pub mod solver;
pub mod synthetic;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod texture;
pub mod tiles;

pub use bake::{
    bake, bake_with_progress, BakeError, BakeOptions, BakeResult, Method, Preset, Range,
};
pub use progress::Progress;
