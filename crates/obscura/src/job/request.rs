//! What a front end asks for: the input, how to orient it, the options as the user named them
//! and the products wanted. Plain data with public fields and defaults (those of `obscura bake`
//! without flags), built by the CLI from its flags, by the Python package from its keyword
//! arguments; [`super::Plan`] holds every rule about it.

use crate::bake::transfer::Cage;
use crate::bake::{
    EmitterSide, Grouping, Method, PassCombine, Preset, Range, Sampler, VertexFit, DEFAULT_SPLAT,
};
use crate::mesh::orientation::Policy;
use crate::mesh::{LoadOptions, Mesh};
use std::path::PathBuf;

/// Where a mesh comes from.
#[derive(Clone, Debug)]
pub enum Input {
    /// A mesh file (OBJ, PLY, STL, glTF), or a generated scene: `synthetic:N` (512 spheres of
    /// about N vertices in all) or `terrain:N` (a bumpy height field), for scaling benchmarks.
    Path(PathBuf),
    /// A mesh in memory, named `name` in messages and the report (the Python package's
    /// `"arrays"`).
    Mesh { mesh: Box<Mesh>, name: String },
}

impl Input {
    /// How messages and the report name it: the path as given, or the mesh's name.
    pub fn name(&self) -> String {
        match self {
            Input::Path(p) => p.display().to_string(),
            Input::Mesh { name, .. } => name.clone(),
        }
    }
}

/// How the input's winding is handled before the bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Orientation {
    /// Reverse every face's winding first.
    pub flip_normals: bool,
    /// What to do with a mesh wound inside-out.
    pub policy: Policy,
}

/// The bake options as a user names them: `None` (or the default value) where nothing was
/// named, so that the preset decides and an option the method does not use can be told from
/// one left alone. The defaults are `obscura bake`'s without flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choices {
    pub preset: Option<Preset>,
    pub method: Option<Method>,
    pub range: Range,
    /// Rays per receiver, 1..=65536.
    pub rays: Option<u32>,
    pub sampler: Option<Sampler>,
    /// Error-bounded ray baking: a finite number > 0.
    pub tolerance: Option<f64>,
    /// The hierarchy's opening angle, finite and ≥ 0.
    pub theta: f32,
    /// Point-based's splat angle, finite and ≥ 0.
    pub splat: f32,
    /// Elements per octree leaf, 1..=65536.
    pub leaf_size: u32,
    pub hemisphere_test: bool,
    /// The octree methods' receiver grouping (`PerNode(n)`: n in 1..=4096).
    pub grouping: Option<Grouping>,
    /// Passes of the disk methods, 1..=16.
    pub passes: Option<u32>,
    pub combine: PassCombine,
    pub emitter_side: Option<EmitterSide>,
}

impl Default for Choices {
    fn default() -> Self {
        let o = crate::bake::DiskKnobs::default_for(Method::Octree);
        Choices {
            preset: None,
            method: None,
            range: Range::PAPER,
            rays: None,
            sampler: None,
            tolerance: None,
            theta: crate::bake::DEFAULT_THETA,
            splat: DEFAULT_SPLAT,
            leaf_size: o.leaf_size as u32,
            hemisphere_test: o.hemisphere_test,
            grouping: None,
            passes: None,
            combine: o.combine,
            emitter_side: None,
        }
    }
}

/// `--from HIGH`: the AO of another mesh, found within a cage around the input.
#[derive(Clone, Debug)]
pub struct FromHigh {
    pub input: Input,
    pub cage: Cage,
}

/// What the bake makes besides the per-vertex AO.
#[derive(Clone, Debug, Default)]
pub struct Products {
    /// Each vertex's bent normal (the mean unoccluded direction).
    pub bent_normals: bool,
    /// Each vertex's thickness (ray traced whatever the AO's method).
    pub thickness: bool,
    /// A bent-normal map over the texture's layout (baked by the front end).
    pub bent_normals_map: bool,
    /// A thickness map over the texture's layout (baked by the front end).
    pub thickness_map: bool,
    /// How the vertex values are made.
    pub vertex_fit: VertexFit,
    /// The least-squares fit's samples per unit of normalized area (`None`: auto); only with
    /// [`VertexFit::LeastSquares`].
    pub samples_per_area: Option<f64>,
    /// A transfer bake from another mesh.
    pub from: Option<FromHigh>,
    /// AO texture maps ([`Loaded::plan_maps`](super::Loaded::plan_maps),
    /// [`Loaded::bake_maps`](super::Loaded::bake_maps)).
    pub texture: Option<super::TextureRequest>,
}

/// One bake as a front end asks for it; [`super::Plan::try_from`] checks it.
#[derive(Clone, Debug)]
pub struct BakeRequest {
    pub input: Input,
    /// The loaders' limits (of the input and of HIGH).
    pub load: LoadOptions,
    /// Keep a glTF input's source (its scene, to be rebuilt around the AO).
    pub keep_gltf_source: bool,
    pub orientation: Orientation,
    pub choices: Choices,
    pub products: Products,
    /// Worker threads, 1..=1024; `None`: all cores (results are bit-identical for any count).
    pub threads: Option<usize>,
    /// Measure the bake's own memory for the report (resets the process's peak counter).
    pub measure_memory: bool,
}

impl BakeRequest {
    /// A request for `input` with every other part at `obscura bake`'s defaults.
    pub fn new(input: Input) -> BakeRequest {
        BakeRequest {
            input,
            load: LoadOptions::default(),
            keep_gltf_source: false,
            orientation: Orientation::default(),
            choices: Choices::default(),
            products: Products::default(),
            threads: None,
            measure_memory: false,
        }
    }
}
