//! The bake job, the same for every front end: a [`BakeRequest`] (the input, how to orient it,
//! the options as named, the products) becomes a [`Plan`] through one `TryFrom` that holds
//! every rule and limit, and [`run`] (or its two stages, [`Plan::load`] and [`Loaded::bake`],
//! for a front end that plans texture maps over the loaded mesh in between) returns the values,
//! the [`Report`] and typed [`Warning`]s. The command line, the Python package and the Blender
//! add-on (through the package) are then: arguments → request → run → print the warnings,
//! write the outputs; so a rule or a message changed here changes in all of them.
//!
//! ```
//! use obscura::job::{self, BakeRequest, Input, Plan};
//! use obscura::mesh::Mesh;
//! // A unit square: nothing occludes anything, every vertex is fully open.
//! let mesh = Mesh::from_polygons(
//!     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     [[0u32, 1, 2, 3]],
//! );
//! let mut request = BakeRequest::new(Input::Mesh { mesh: Box::new(mesh), name: "square".into() });
//! request.choices.rays = Some(16);
//! let plan = Plan::try_from(request).unwrap();
//! let outcome = job::run(plan, &job::Silent).unwrap();
//! assert!(outcome.values.iter().all(|&a| a == 1.0));
//! assert_eq!(outcome.report.ray_keys.map(|k| k.rays_per_receiver.max), Some(16));
//! ```

mod plan;
mod request;
mod run;
mod texture;
mod warning;

pub use plan::{out_of_range, Plan, LIMITS, MAX_THREADS};
pub use request::{BakeRequest, Choices, FromHigh, Input, Orientation, Products};
pub use run::{is_generated, read, Baked, Loaded};
pub use texture::{AtlasPolicy, BakedMaps, MapPlan, MapSize, Maps, NewAtlas, TextureRequest};
pub use warning::{AppliesTo, Level, Notice, Spelling, Warning};
// What a front end's progress display needs of the stages beneath.
pub use crate::progress::{eta, Monitor, Progress};

use crate::bake::{BentNormals, Thickness};
use crate::mesh::LoadError;
use crate::report::Report;

/// Why a job did not finish.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The request: an option out of its limits, products that do not go together.
    #[error("{0}")]
    Request(String),
    /// The input file cannot be read.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The input (or HIGH) was read but cannot be baked as it is (e.g. no surface elements).
    #[error("{0}")]
    Input(String),
    /// The watcher asked to stop.
    #[error("cancelled")]
    Cancelled,
    /// Something failed while working (threads could not start).
    #[error("{0}")]
    Runtime(String),
}

impl JobError {
    /// Whether the request or its input is at fault (the command line's exit code 2), not the
    /// run (cancelled, or a failure while working: exit code 1).
    pub fn is_usage(&self) -> bool {
        !matches!(self, JobError::Cancelled | JobError::Runtime(_))
    }
}

/// What watches a job: each stage's start and end (`atlas`, `baking`, `thickness`, `texture`,
/// …), its progress in
/// even units of work (see [`crate::progress::Monitor`]), and whether to stop (polled between
/// chunks of work; the job then returns [`JobError::Cancelled`]).
pub trait Watch: Sync {
    fn stage(&self, _name: &str) {}
    fn progress(&self, _done: u64, _total: u64) {}
    fn finished(&self) {}
    fn cancelled(&self) -> bool {
        false
    }
    /// Something a stage says as it goes (the layout's and the maps' notes); the warnings
    /// known before any work are [`Loaded::warnings`].
    fn warning(&self, _warning: &Warning) {}
}

/// A watcher that shows nothing and never cancels.
pub struct Silent;

impl Watch for Silent {}

/// What a whole job returns.
#[derive(Debug)]
pub struct Outcome {
    /// Per input vertex, in the input's order (NaN where a vertex has no element).
    pub values: Vec<f32>,
    pub bent: Option<BentNormals>,
    pub thickness: Option<Thickness>,
    pub report: Report,
    /// The plan's warnings, then those about the meshes read.
    pub warnings: Vec<Warning>,
}

/// Loads and bakes `plan`'s input: [`Plan::load`] then [`Loaded::bake`].
pub fn run(plan: Plan, watch: &dyn Watch) -> Result<Outcome, JobError> {
    let t = std::time::Instant::now();
    let loaded = plan.load()?;
    let baked = loaded.bake(watch)?;
    let mut report = loaded.report(&baked);
    report.seconds.total = t.elapsed().as_secs_f64();
    let warnings = loaded.warnings().to_vec();
    Ok(Outcome {
        values: baked.result.accessibility,
        bent: baked.bent,
        thickness: baked.thickness,
        report,
        warnings,
    })
}

#[cfg(test)]
mod tests;
