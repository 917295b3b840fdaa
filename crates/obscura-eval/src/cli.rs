//! Command-line flags of `obscura-eval`: one subcommand per evaluation, each with only the
//! flags it uses, so that two evaluations cannot be asked for at once. [`PaperArgs`] are also
//! the flags of the user's `obscura paper`.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "obscura-eval",
    version,
    about = "Evaluate obscura: timings, accuracy against the ray-traced reference, the \
             hierarchy's θ, and the paper's tables and figures.",
    long_about = "Evaluate obscura: timings, accuracy against the ray-traced reference, the \
        hierarchy's θ, and the paper's tables and figures. Run it from the repository root \
        with the test data in data/ (run from the repository root); every evaluation prints Markdown tables.\n\n\
        Exit codes: 0 success, 2 bad input or usage, 1 failure while working.",
    after_help = "Examples:\n  \
        cargo run --release -p obscura-eval -- bench data/meshes/teapot.obj --runs 1\n  \
        cargo run --release -p obscura-eval -- accuracy\n  \
        cargo run --release -p obscura-eval -- theta-sweep --runs 3"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The UV atlas generator's time on each mesh of a folder, and transfer baking from each
    /// mesh to a decimated copy of it: texture RMSE against the mesh's direct bake at the same
    /// surface points (docs/atlas-transfer.md).
    AtlasTransfer(AtlasTransferArgs),
    /// The coarse-to-fine texture bake against tracing every texel, on meshes with UVs:
    /// seconds, texels and rays traced, RMSE against a many-ray map
    /// (docs/texture-sharing.md).
    TextureSharing(TextureSharingArgs),
    /// Texture bakes of every glTF asset of a folder (`obscura bake ASSET -o OUT.glb
    /// --texture SIZE`), each checked as the CLI's real-assets test checks the committed
    /// corpus: one Markdown row per asset (docs/real-assets.md).
    RealAssets(RealAssetsArgs),
    /// Time the methods on meshes: the kernel's rate, seconds, pairs evaluated and nodes
    /// visited per configuration, thread scaling, and (with --scaling) cost and memory on
    /// generated scenes.
    Bench(BenchArgs),
    /// Accuracy of every method and preset against the ray-traced reference on the 8 shared
    /// meshes at both ranges (RMSE, p99, solve seconds): the README's accuracy table.
    Accuracy(AccuracyArgs),
    /// The two visibility-correct methods, point-based and rays (64, 128, 256 per vertex), on
    /// the 8 shared meshes at both ranges, in one run: RMSE against the reference, seconds
    /// (fastest of --runs), and point-based's time against what rays need for the same RMSE.
    Visibility(VisibilityArgs),
    /// The hierarchy's accuracy knob. For each mesh (default nefertiti) at inf and L/12, θ from
    /// 0 to 0.8: RMSE and max |error| against the exact disk sum (octree, same options),
    /// seconds (median of --runs) and the speed-up over brute force.
    ThetaSweep(ThetaSweepArgs),
    /// Reproduce the paper (Wassenius): its timing tables (four configurations on the teapot and
    /// the head model, beside the paper's numbers) and its figures, into a folder. The same as
    /// `obscura paper`.
    Paper(PaperArgs),
    /// The ray-traced mode alone against the reference, at 64 and 256 rays: RMSE, max |error|,
    /// seconds, ray rate and the share of vertices proved fully open, on every mesh of a folder.
    RaysAccuracy(RaysAccuracyArgs),
    /// Per-vertex AO sampled at the vertices against the least-squares fit, each judged
    /// interpolated over the surface against ray-traced AO at random points, on each mesh and
    /// a decimated copy (docs/vertex-fit.md).
    VertexFit(VertexFitArgs),
    /// How well a bake's progress tracks its time (the ETA's basis): the fraction of the
    /// solve's time passed at 10% … 90% of the reported progress, for the paper's octree, the
    /// hierarchy and rays at L/12 on each scene (`mixed:N`, `terrain:N`, `synthetic:N` or a
    /// mesh path).
    Progress(ProgressArgs),
}

#[derive(Args, Debug, Clone)]
pub struct ProgressArgs {
    /// Scenes (default: `mixed:400000`, a terrain with a dense cluster of spheres).
    #[arg(default_value = "mixed:400000", value_name = "SCENE")]
    pub scenes: Vec<String>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<u32>,
}

/// The flags every table-printing evaluation has.
#[derive(Args, Debug, Clone)]
pub struct TableArgs {
    /// Write the table as JSON too.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<u32>,
}

#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Meshes to time (default: teapot, bunny and nefertiti from data/meshes).
    pub meshes: Vec<PathBuf>,
    /// Timed runs per configuration (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    /// Include brute force (all pairs) at range inf in the methods table.
    #[arg(long)]
    pub brute: bool,
    /// Also time generated scenes of these sizes (vertices, comma-separated, e.g.
    /// 100000,1000000,4000000), octree at L/12 and hierarchy at inf, each baked by the
    /// `obscura` binary beside this one in its own process, so its peak memory is measured
    /// alone (`cargo build --release` builds it).
    #[arg(long, value_delimiter = ',', value_name = "N,N,…")]
    pub scaling: Vec<usize>,
    #[command(flatten)]
    pub table: TableArgs,
}

#[derive(Args, Debug, Clone)]
pub struct AccuracyArgs {
    #[command(flatten)]
    pub table: TableArgs,
}

#[derive(Args, Debug, Clone)]
pub struct VisibilityArgs {
    /// Timed runs per configuration (the fastest is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    #[command(flatten)]
    pub table: TableArgs,
}

#[derive(Args, Debug, Clone)]
pub struct ThetaSweepArgs {
    /// Meshes to sweep (default: nefertiti from data/meshes).
    pub meshes: Vec<PathBuf>,
    /// Timed runs per configuration (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    #[command(flatten)]
    pub table: TableArgs,
}

#[derive(Args, Debug, Clone)]
pub struct VertexFitArgs {
    /// Meshes (default: the 8 shared meshes from data/meshes).
    pub meshes: Vec<PathBuf>,
    /// The bake's range (as `obscura bake --range`).
    #[arg(long, default_value = "L/12", value_parser = |s: &str| s.parse::<obscura::bake::Range>())]
    pub range: obscura::bake::Range,
    /// Rays per vertex or sample of both bakes (default: the default preset's, 128).
    #[arg(long)]
    pub rays: Option<u32>,
    /// The fit's samples per unit of normalized area (default: auto).
    #[arg(long)]
    pub samples_per_area: Option<f64>,
    /// The share of triangles the decimated copies keep.
    #[arg(long, default_value_t = 0.1)]
    pub keep: f32,
    /// Random surface points of the judge.
    #[arg(long, default_value_t = 20_000)]
    pub points: usize,
    /// Rays per point of the judge's reference.
    #[arg(long, default_value_t = 1024)]
    pub reference_rays: u32,
    #[command(flatten)]
    pub table: TableArgs,
}

#[derive(Args, Debug, Clone)]
pub struct RaysAccuracyArgs {
    /// Folder of .obj meshes; each needs `<stem>.inf.f32` and `<stem>.r12.f32` in the
    /// reference folder.
    #[arg(default_value = "data/meshes", value_name = "MESH_DIR")]
    pub meshes: PathBuf,
    /// Reference AO folder.
    #[arg(default_value = "data/reference", value_name = "REFERENCE_DIR")]
    pub reference: PathBuf,
}

#[derive(Args, Debug, Clone)]
pub struct AtlasTransferArgs {
    /// Folder of .obj meshes.
    #[arg(default_value = "data/meshes", value_name = "MESH_DIR")]
    pub meshes: PathBuf,
    /// Texture side (texels) of the atlases and the transfer textures.
    #[arg(long, default_value_t = 512)]
    pub texture: u32,
    /// Chart padding and texture dilation (texels).
    #[arg(long, default_value_t = 4)]
    pub dilate: u32,
    /// Share of HIGH's triangles that LOW keeps.
    #[arg(long, default_value_t = 0.1)]
    pub keep: f32,
    /// Timed atlas runs per mesh (the fastest is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
}

#[derive(Args, Debug, Clone)]
pub struct TextureSharingArgs {
    /// Folder of .obj meshes with texture coordinates (those without are skipped).
    #[arg(value_name = "MESH_DIR")]
    pub meshes: PathBuf,
    /// Texture side (texels).
    #[arg(long, default_value_t = 2048)]
    pub texture: u32,
    /// Rays per texel of the reference map (every texel traced).
    #[arg(long, default_value_t = 1024)]
    pub reference_rays: u32,
    /// Timed runs of each bake (the fastest is reported).
    #[arg(long, default_value_t = 1)]
    pub runs: u32,
}

#[derive(Args, Debug, Clone)]
pub struct RealAssetsArgs {
    /// Folder of .glb and .gltf assets (searched recursively).
    #[arg(value_name = "ASSET_DIR")]
    pub assets: PathBuf,
    /// The obscura binary that bakes them.
    #[arg(long, value_name = "BIN")]
    pub obscura: PathBuf,
    /// Texture side (texels).
    #[arg(long, default_value_t = 512)]
    pub texture: u32,
    /// A flag for every bake (repeat for more), e.g. `--flag=--atlas --flag=new`.
    #[arg(long = "flag", value_name = "FLAG", allow_hyphen_values = true)]
    pub flags: Vec<String>,
}

#[derive(Args, Debug, Clone)]
pub struct PaperArgs {
    /// Output folder (created if missing; files in it are replaced).
    #[arg(
        short = 'o',
        long = "output",
        default_value = "paper-results",
        value_name = "DIR"
    )]
    pub output: PathBuf,
    /// The teapot mesh (the paper's first scene).
    #[arg(long, default_value = "data/meshes/teapot.obj", value_name = "FILE")]
    pub teapot: PathBuf,
    /// The head model (the paper's second scene).
    #[arg(long, default_value = "data/meshes/nefertiti.obj", value_name = "FILE")]
    pub head: PathBuf,
    /// Reference AO folder for the error heat maps (`<mesh>.inf.f32`, `<mesh>.r12.f32`).
    #[arg(long, default_value = "data/reference", value_name = "DIR")]
    pub reference: PathBuf,
    /// Also time the teapot midpoint-subdivided N times (1 → 13k elements, towards the
    /// paper's 19,200).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=3))]
    pub subdivide: Option<u32>,
    /// Timed runs per configuration (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    /// Traverse once per receiver as the paper does (default), or once per leaf (`leaf`).
    #[arg(long, default_value = "receiver", value_parser = ["receiver", "leaf"])]
    pub traversal: String,
    /// A fast variant for tests: one run, the teapot only at full size, smaller figures.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<u32>,
}
