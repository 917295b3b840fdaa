//! # obscura: ambient occlusion baking for triangle meshes
//!
//! obscura computes per-vertex ambient occlusion (as *accessibility*: 1 = fully open) for real
//! triangle meshes. Its core is the method of Wassenius, "Accelerated Ambient Occlusion Using
//! Spatial Subdivision Structures": one oriented disk ("surface element") per vertex, the
//! disk-to-point form factor of Bunnell (GPU Gems 2, ch. 14) summed over emitters, and an octree
//! of elements that skips, exactly, the emitters beyond a range cutoff and the nodes behind the
//! receiver's tangent plane.
//!
//! Data flows one way: file → [`mesh::Mesh`] → `element::Elements` → `octree::Octree` →
//! `solver` → per-vertex values → [`output`].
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

// The public surface: what a user of the library needs.
pub mod bake;
pub mod job;
pub mod mesh;
pub mod output;
#[cfg(feature = "render")]
pub mod render;
pub mod report;
#[cfg(any(test, feature = "testing"))]
pub mod testing;
pub mod texture;
pub mod tiles;

// The elements, structures and kernels beneath the bake: crate-private, and public with the
// `internals` feature for the benchmarks and the evaluation crate, so that renaming one is no
// breaking change for users of the crate.
pub(crate) mod bvh;
pub(crate) mod counts;
pub(crate) mod math;
pub(crate) mod sampling;

/// Declares modules that are crate-private, and public with the `internals` feature.
macro_rules! internal_modules {
    ($($name:ident),* $(,)?) => {$(
        #[cfg(feature = "internals")]
        pub mod $name;
        #[cfg(not(feature = "internals"))]
        pub(crate) mod $name;
    )*};
}
internal_modules!(cpu, element, octree, pointbased, progress, rays, solver);

pub use bake::{
    bake, bake_with_progress, BakeError, BakeOptions, BakeResult, Method, Preset, Range,
};
pub use progress::Progress;
