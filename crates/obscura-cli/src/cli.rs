//! Command-line flags. The flags of `bake` named in the issues (`--method`, `--range`, `--raw`,
//! `--report`, `--leaf-size`, `--no-hemisphere-test`, `--threads`, `--quiet`, `-o`) are a
//! contract with scripts and graders: extend, never rename or drop.

use clap::{Args, Parser, Subcommand};
use obscura::bake::{EmitterSide, Method, PassCombine, Preset, Range, VertexFit};
use obscura::mesh::orientation::Policy;
use obscura::tiles::{TileError, TileId};
use obscura_eval::cli::PaperArgs;
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "obscura",
    version,
    about = "Bake ambient occlusion for triangle meshes (OBJ, PLY, STL, glTF/GLB).",
    long_about = "Bake ambient occlusion (AO) for triangle meshes.\n\n\
        AO values are accessibility in [0, 1] (1 = fully open), one per input vertex, in the \
        input's vertex order. The default bake traces rays (128 per vertex, spiral sampler) up to a \
        range of L/12 (L = bounding-box diagonal): visibility-correct, RMSE <= 0.0081 against a \
        4096-ray reference on the shared meshes. The paper's method (Wassenius: one disk element \
        per vertex, eq. 1 form factors, an octree with range cutoff and hemisphere test) is \
        --preset paper (or --method octree).\n\n\
        Exit codes: 0 success, 2 bad input or usage (nothing is written), 1 failure while \
        working (e.g. the output folder is not writable).",
    after_help = "Examples (from the repository root; outputs go to out/):\n  \
        mkdir -p out\n  \
        obscura bake data/meshes/teapot.obj -o out/teapot-ao.ply\n  \
        obscura bake data/meshes/suzanne.obj --raw out/s.f32 --report out/s.json\n  \
        obscura compare data/reference/suzanne.r12.f32 out/s.f32\n  \
        obscura render out/teapot-ao.ply -o out/teapot.png"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
// Parsed once per run: the size of the bake's flags does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Command {
    /// Bake per-vertex AO for a mesh and write it as a mesh with vertex colours, raw floats and/or a JSON report.
    Bake(BakeArgs),
    /// Compare two per-vertex AO files (raw .f32, or our .ply/.obj outputs): RMSE, MAE, bias, max, p99, correlation;
    /// or, with --surface MESH, judge per-vertex fields interpolated over the surface against ray-traced AO there.
    Compare(CompareArgs),
    /// Bake the built-in demo scene (a trefoil-knot tube and boxes on a ground plane, made by our
    /// own code) and write demo.png (a software-rendered picture shaded by the AO) and demo.ply.
    Demo(DemoArgs),
    /// Render a mesh, optionally with per-vertex AO (from our .ply/.obj output or a raw .f32), to PNG.
    Render(RenderArgs),
    /// Join the parts of `bake --tile K/N --part FILE` (or of chunk bakes) into the usual
    /// outputs, bit-identical to one bake of INPUT.
    Merge(MergeArgs),
    /// Cut a large mesh into per-tile chunk files (each tile and the triangles within range
    /// of it) for `bake CHUNK --part FILE`, so that each tile task reads and holds only its
    /// chunk. Only for `--method rays` at a finite range (other methods need the whole mesh).
    /// A binary PLY, an OBJ, a GLB or a glTF is streamed (the cut never holds the whole mesh's
    /// faces); other inputs (ascii PLY, STL, compressed glTF) are loaded into memory. The bake flags and their defaults are `bake`'s.
    Tile(TileArgs),
    /// Reproduce the paper (Wassenius): its timing tables (four configurations on the teapot and
    /// the head model, beside the paper's numbers) and its figures, into a folder.
    Paper(PaperArgs),
}

#[derive(Args, Debug, Clone)]
pub struct DemoArgs {
    /// Folder for demo.png and demo.ply.
    #[arg(short = 'o', long = "output", default_value = ".", value_name = "DIR")]
    pub output: PathBuf,
    /// Picture width in pixels (height = 3/4 of it).
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub width: u32,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<u32>,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Args, Debug, Clone)]
#[command(after_help = "Examples (from the repository root):\n  \
    mkdir -p out\n  \
    obscura bake data/meshes/teapot.obj -o out/teapot-ao.ply\n  \
    obscura render out/teapot-ao.ply -o out/teapot.png --gamma 2\n  \
    obscura render data/meshes/nefertiti.obj --shading diffuse -o out/n.png\n  \
    obscura render out/teapot-ao.ply --view front -o out/front.png")]
pub struct RenderArgs {
    /// The mesh to draw (any input format; our .ply output carries its AO along).
    pub input: PathBuf,
    /// Output PNG (the only format written; another extension is refused).
    #[arg(short = 'o', long = "output", value_name = "FILE.png")]
    pub output: PathBuf,
    /// Per-vertex AO to shade with: raw .f32, or our .ply/.obj/.glb/.gltf output. Default: the
    /// input's own `ao` values when it is our .ply/.obj/.glb/.gltf output.
    #[arg(long, value_name = "FILE")]
    pub ao: Option<PathBuf>,
    /// An AO texture (PNG, e.g. from `bake --texture`) to shade with instead, over the mesh's
    /// texture coordinates (read bilinearly at each pixel's UV).
    #[arg(long, value_name = "FILE.png", conflicts_with = "ao")]
    pub texture: Option<PathBuf>,
    /// `ao` (gray = accessibility), `diffuse` (Lambert), or `ao-diffuse` (their product).
    #[arg(long, default_value = "ao", value_parser = ["ao", "diffuse", "ao-diffuse"])]
    pub shading: String,
    /// The mesh's up axis: `auto` (default: y for glTF, whose convention it is; for the other
    /// formats guessed from a flat base or the flattest extent, and said on stderr), `y` or `z`.
    #[arg(long, default_value = "auto", value_parser = ["auto", "y", "z"])]
    pub up: String,
    /// Where to look from, around the up axis: `iso` (default: the front three-quarter view
    /// from the right and above), `front`, `back`, `left`, `right` or `top`. The front is +z
    /// for y-up meshes, −y for z-up ones.
    #[arg(long, default_value = "iso", value_parser = ["iso", "front", "back", "left", "right", "top"])]
    pub view: String,
    /// Degrees from the front towards the right (overrides --view's).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true, value_parser = parse_azimuth)]
    pub azimuth: Option<f64>,
    /// Degrees above the horizon, −90..=90 (overrides --view's).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true,
          value_parser = parse_elevation)]
    pub elevation: Option<f64>,
    /// A contrast curve for the picture only: AO is drawn as AO^GAMMA (1 = as baked; 2 makes
    /// the small differences of a range-limited bake, mostly near 1, visible). The baked
    /// values are never changed.
    #[arg(long, default_value_t = 1.0, value_name = "GAMMA", value_parser = parse_gamma)]
    pub gamma: f32,
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub width: u32,
    #[arg(long, default_value_t = 768, value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub height: u32,
}

fn parse_gamma(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(g) if g.is_finite() && (0.05..=20.0).contains(&g) => Ok(g),
        _ => Err(format!("{s:?} is not a gamma in 0.05..=20")),
    }
}

fn parse_azimuth(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(a) if a.is_finite() => Ok(a),
        _ => Err(format!("{s:?} is not an angle in degrees")),
    }
}

fn parse_elevation(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(e) if (-90.0..=90.0).contains(&e) => Ok(e),
        _ => Err(format!("{s:?} is not an elevation in −90..=90 degrees")),
    }
}

#[derive(Args, Debug, Clone)]
pub struct BakeArgs {
    /// Input mesh: .obj, .ply (ascii or binary), .stl (ascii or binary), .gltf or .glb; or
    /// a generated scene of about N vertices for scaling benchmarks: `synthetic:N` (512
    /// spheres) or `terrain:N` (a bumpy height field).
    pub input: PathBuf,

    /// More inputs (files, folders, or quoted globs such as 'assets/*.glb'): a batch, baked
    /// one after another into --out-dir (see docs/large-meshes.md).
    #[arg(value_name = "MORE")]
    pub more_inputs: Vec<PathBuf>,

    #[command(flatten)]
    pub batch: BatchArgs,

    #[command(flatten)]
    pub tile: TileTaskArgs,

    /// Output mesh with AO, chosen by extension: .ply (binary; gray vertex colours and a float
    /// `ao` property), .obj (`v x y z r g b`), or .glb / .gltf (COLOR_0 gray and a float `_AO`
    /// attribute per primitive; a glTF input keeps its nodes, materials and attributes, each
    /// mesh instance getting its own AO; with --texture the PNG as the material's
    /// occlusionTexture instead of COLOR_0). Written atomically; never the input.
    #[arg(short = 'o', long = "output", value_name = "OUTPUT")]
    pub output: Option<PathBuf>,

    /// Also write raw AO: little-endian f32, one per input vertex (NaN for unused vertices).
    #[arg(long, value_name = "FILE.f32")]
    pub raw: Option<PathBuf>,

    /// Also write a JSON report: counts (vertices, elements, pairs evaluated, nodes visited and
    /// culled), options and timings in seconds.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,

    /// Also write bent normals: per vertex the cosine-weighted mean of its unoccluded
    /// directions, unit length, as raw little-endian f32, three per input vertex (x y z, the
    /// mesh's frame; NaN where the AO is NaN; the vertex normal where every direction is
    /// occluded). From the bake's own method: rays (its rays), point-based (its micro-buffer),
    /// the disk methods by Bunnell's approximation (n − Σ form factor × direction). Also added
    /// to -o: PLY properties bnx bny bnz, glTF attribute _BENT_NORMAL (a glTF input is then
    /// written as one node; OBJ has no place for them). See docs/bent-normals-thickness.md.
    #[arg(long, value_name = "FILE.f32")]
    pub bent_normals: Option<PathBuf>,

    /// Also write thickness: the AO of the surface with its normals inverted (rays from just
    /// inside, into the hemisphere about −n, with the bake's --range, --rays and --sampler),
    /// raw little-endian f32, one per input vertex: near 0 where the inside is thin within the
    /// range. Always ray traced: with another --method, thickness still casts --rays rays per
    /// vertex (the preset's count unless given).
    #[arg(long, value_name = "FILE.f32")]
    pub thickness: Option<PathBuf>,

    /// The options of the bake (shared with `obscura tile`).
    #[command(flatten)]
    pub options: OptionArgs,

    /// Worker threads (default: all cores). Results are bit-identical for any value.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,

    /// Also bake the AO into a SIZE × SIZE texture (lightmap) over the mesh's texture
    /// coordinates (OBJ vt / glTF TEXCOORD_0, or a new UV atlas when it has none: see
    /// --atlas), with the same method, range and passes, and write it as an 8-bit gray PNG
    /// (see --texture-out). A glTF input gets one map per texture set: materials whose
    /// textures share one image share a map, every other material gets its own, each in the
    /// UV set, sampler and transform its occlusion slot uses. SIZE 16..=8192, or `match`:
    /// each map at the size of the largest image its materials reference (PNG or JPEG, at
    /// most 8192 a side; 1024 × 1024 where they reference none, and for OBJ, PLY and STL
    /// inputs).
    #[arg(long, value_name = "SIZE|match", value_parser = parse_texture_size)]
    pub texture: Option<TextureSize>,

    /// The texture's file. Default: beside -o, named <-o's stem>_ao.png (_ao.exr with
    /// --texture-format exr); its extension must match the format. With several maps (a glTF
    /// input's texture sets) one file per map: FILE's stem, `_`, the map's name (its first
    /// material's name, characters other than letters, digits, - and _ as _), e.g.
    /// out_ao_wood.png.
    #[arg(long, value_name = "FILE.png", requires = "texture")]
    pub texture_out: Option<PathBuf>,

    /// The texture file's format: `png8` (default: 8-bit gray PNG), `png16` (16-bit gray
    /// PNG, no banding under later processing) or `exr` (OpenEXR, one float channel `Y`,
    /// values exactly as baked). Values are linear accessibility (1 = open, no sRGB curve). A
    /// glTF output (-o .glb/.gltf) always embeds an 8-bit PNG of the same texture as its
    /// occlusionTexture (glTF images are PNG or JPEG, and many viewers mishandle 16-bit PNG);
    /// the png16 or exr file is the texture file beside it (docs/texture-formats.md).
    #[arg(long, value_enum, default_value_t = TextureFormat::Png8, value_name = "FORMAT",
          requires = "texture", hide_possible_values = true)]
    pub texture_format: TextureFormat,

    /// With --texture: also bake bent normals (see --bent-normals) over the same texels, by
    /// the bake's method, into FILE.png: an 8-bit RGB normal map, n·½ + ½ per channel, in
    /// --bent-normals-space.
    #[arg(long, value_name = "FILE.png", requires = "texture")]
    pub bent_normals_texture: Option<PathBuf>,

    /// The frame of --bent-normals-texture: `tangent` (default: each texel's MikkTSpace
    /// tangent frame, +X along u, +Y up the image, Z the surface normal — the glTF/OpenGL
    /// normal-map convention) or `object` (the mesh's own frame, as --bent-normals writes).
    #[arg(
        long,
        value_enum,
        value_name = "SPACE",
        default_value_t = obscura::texture::NormalSpace::Tangent,
        requires = "bent_normals_texture"
    )]
    pub bent_normals_space: obscura::texture::NormalSpace,

    /// With --texture: also bake thickness (see --thickness) over the same texels into
    /// FILE.png, 8-bit gray; ray traced with --rays whatever the method.
    #[arg(long, value_name = "FILE.png", requires = "texture")]
    pub thickness_texture: Option<PathBuf>,

    /// Texels to grow the texture past the UV islands' borders (a bake margin, so filtering
    /// and mipmaps do not pull in the background). Default 16.
    #[arg(long, value_name = "N", requires = "texture", value_parser = clap::value_parser!(u32).range(0..=1024))]
    pub dilate: Option<u32>,

    /// With --texture: trace every N-th texel across and down first (a power of two, 2..=64),
    /// then finer only where neighbours disagree by more than --texel-agree or cross a chart
    /// border, a crease or overlapping islands; the other texels are interpolated from their
    /// traced neighbours (coarse to fine, docs/texture-sharing.md). 1 traces every texel.
    /// Default: 8 with the ray tracer (the default method), 1 with the disk and point-based
    /// methods. The report counts the interpolated texels (texels_interpolated).
    #[arg(long, value_name = "N", requires = "texture", value_parser = parse_texel_step)]
    pub texel_step: Option<u32>,

    /// With --texture: how far apart (in accessibility) traced neighbours may be for the
    /// texels between them to be interpolated (see --texel-step). Default: --tolerance, else
    /// 0.03.
    #[arg(long, value_name = "D", requires = "texture", value_parser = parse_texel_agree)]
    pub texel_agree: Option<f32>,

    /// With --texture: the UV layout. `auto` (default): the mesh's own texture coordinates, or
    /// a new atlas (uvunwrap: charts flattened and packed into the SIZE × SIZE texture, each
    /// padded by --dilate texels, at most SIZE/256 or 1) when it has none; `keep`: only the mesh's own (a mesh
    /// without them is refused, exit 2); `new`: always a new atlas, replacing the mesh's own.
    /// A glTF scene keeps its own UVs: only its primitives whose UVs cannot hold their AO
    /// (`new`: all of them) are laid out, as their own texture set and map: those without
    /// UVs, with flat ones (palette UVs that cover no texel), or, unless --overlap names a
    /// rule, whose UVs share texels with other surfaces (tiled, reused or mirrored shells, a
    /// mesh placed by several nodes: at least 5% of their texels); written back as glTF, each gets the
    /// layout as a new TEXCOORD_n (the first free n; vertices copied on seams) and its
    /// material an occlusionTexture on it, everything else of the scene kept. Other inputs:
    /// the atlas's UVs are written to -o (glTF TEXCOORD_0, OBJ vt, PLY u v) with its faces as
    /// triangles; glTF and PLY copy the vertices on seams after the input's (one UV per
    /// vertex), --raw keeps the input's vertices. See docs/atlas-transfer.md.
    #[arg(long, value_enum, default_value_t = AtlasArg::Auto, value_name = "MODE", requires = "texture")]
    pub atlas: AtlasArg,

    /// Transfer bake: compute the AO on the high-poly mesh HIGH (the occluding scene; --range
    /// is relative to HIGH's size) and store it on INPUT (the low-poly): each INPUT vertex, or
    /// each texel with --texture, is mapped onto HIGH along INPUT's normal, both ways within
    /// --cage (nearest hit; a miss takes HIGH's closest point, counted), and evaluated there
    /// with HIGH's normal. The outputs are INPUT's (-o, --raw per INPUT vertex, --texture over
    /// INPUT's UVs, or a new atlas).
    #[arg(long, value_name = "HIGH")]
    pub from: Option<PathBuf>,

    /// With --from: how far from INPUT's surface HIGH is looked for, each way along the
    /// normal: `auto` (default: 2% of INPUT's bounding-box diagonal) or a distance in mesh
    /// units.
    #[arg(long, value_name = "DIST|auto", requires = "from", value_parser = parse_cage)]
    pub cage: Option<obscura::bake::transfer::Cage>,

    /// With --texture: what a texel holds that several surfaces share (UV islands that overlap
    /// after the sampler's wrapping: mirrored halves, reused shells). `mean` (default: the mean
    /// of the surfaces' AO; measured closest to each surface's own AO), `open` (the most open
    /// surface's), `nearest` (one surface's: the triangle sampled nearest the texel centre),
    /// `refuse` (overlapping islands are an error, exit 2, before anything is baked). A line
    /// on stderr counts the shared texels. Over a new atlas (--atlas) the default is `nearest`.
    /// A glTF scene baked with neither --overlap nor --atlas keep instead lays the primitives
    /// whose UVs share texels out anew (see --atlas); giving a RULE keeps their UVs.
    #[arg(
        long,
        value_enum,
        value_name = "RULE",
        requires = "texture",
        conflicts_with = "allow_overlap"
    )]
    pub overlap: Option<obscura::texture::Overlap>,

    /// The same as --overlap nearest (each shared texel holds one of the surfaces' AO).
    #[arg(long, requires = "texture")]
    pub allow_overlap: bool,

    /// OBJ, PLY and STL inputs with --texture: how the texture will be sampled where the UVs
    /// leave [0, 1] (tiled layouts): `repeat` (default, as engines read a bare UV), `mirror`
    /// (mirrored repeat) or `clamp` (parts outside [0, 1] are not baked). A glTF output gets
    /// a sampler with these modes when the UVs leave [0, 1]. glTF inputs follow their
    /// materials' samplers.
    #[arg(long, value_enum, value_name = "MODE", requires = "texture")]
    pub wrap: Option<WrapArg>,

    /// glTF input and output with --texture: where the AO goes in the asset's materials:
    /// `occlusion` (a new gray image as each baked material's occlusionTexture) or `orm` (the
    /// red channel of a copy of its metallic-roughness PNG, the ORM packing).
    #[arg(long, value_enum, default_value_t = AoIntoArg::Occlusion, requires = "texture")]
    pub ao_into: AoIntoArg,

    /// Per-vertex values: `sample` (default: AO evaluated at each vertex) or `least-squares`
    /// (Kavan et al. 2011: AO sampled at stratified points all over each triangle with the
    /// same method and options, then the vertex values whose barycentric interpolation best
    /// fits those samples, so that a coarse mesh's vertex colours carry the shadows between
    /// its vertices; costs a bake of every sample: docs/vertex-fit.md).
    #[arg(long, value_enum, default_value_t = VertexFit::Sample, value_name = "FIT",
          hide_possible_values = true)]
    pub vertex_fit: VertexFit,

    /// With --vertex-fit least-squares: surface samples per unit of normalized area (area
    /// divided by L², L the bounding-box diagonal); each triangle gets m² stratified samples,
    /// m = max(1, round(√(N × its normalized area))). Default: auto, max(4 × triangles, 65536)
    /// samples over the whole surface.
    #[arg(long, value_name = "N", value_parser = parse_positive)]
    pub samples_per_area: Option<f64>,

    /// No progress bar and no summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The flags that decide a bake's result: `bake`'s and `tile`'s (one declaration, so that both
/// resolve them alike and chunk parts join `bake --tile` parts made with the same flags).
#[derive(Args, Debug, Clone)]
pub struct OptionArgs {
    /// Algorithm: `octree` (the paper: exact same sums as brute, far fewer pairs), `brute`
    /// (all pairs; the reference for octree), `hierarchy` (octree with a representative disk
    /// per node: O(n log n) at unlimited range, approximate, see --theta), `rays` (ray-traced
    /// against the triangles: visibility-correct, with sampling noise, see --rays) or
    /// `point-based` (per vertex, the triangle hierarchy drawn into a 256-direction buffer:
    /// visibility-correct like rays, far geometry as disks, see --splat).
    /// Default: from --preset (`rays` without one; octree for `paper` and `fast`).
    #[arg(
        long,
        value_name = "METHOD",
        value_enum,
        ignore_case = true,
        hide_possible_values = true
    )]
    pub method: Option<Method>,

    /// Settings chosen by measurement against the ray-traced reference (docs/accuracy.md):
    /// `default` (what a bake with no method flags does: rays, 128 per vertex from the spiral
    /// sampler; RMSE <= 0.0081 on every shared mesh and range, below Embree at 64 rays),
    /// `paper` (the paper's octree everywhere: front faces, 1 pass; no visibility, so bright
    /// at contacts), `fast` (the paper's octree; at unlimited range Bunnell's back-face
    /// convention with 2 passes, which cuts its RMSE 2.4x), `balanced` (rays, 64 per vertex,
    /// Hammersley), `accurate` (the RMSE of 256 rays: point-based at a finite range, where it
    /// is faster, rays 256 at `inf`). Explicit --method, --passes, --emitter-side, --rays and
    /// --sampler override it. Without --preset: `default`, or with --method octree, brute,
    /// hierarchy or point-based the settings that method always had (`fast`).
    #[arg(long, value_enum, hide_possible_values = true)]
    pub preset: Option<Preset>,

    /// Occlusion range: emitters farther than this do not occlude. `inf` (no cutoff), `L/12` or
    /// `0.0833L` (a fraction of L, the bounding-box diagonal), or a distance in mesh units.
    #[arg(long, default_value = "L/12", value_name = "RANGE", value_parser = parse_range)]
    pub range: Range,

    /// Rays only: cosine-weighted rays per vertex (fixed-seed low-discrepancy set; the noise
    /// falls as 1/√N: RMSE vs a 4096-ray reference ≈ 0.008–0.015 at 64, 0.003–0.005 at 256).
    /// Default: 128 (64 with --method rays --preset balanced, 256 with --preset accurate).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub rays: Option<u32>,

    /// Rays only: the point set of the directions: `spiral` (default: a golden-ratio lattice
    /// spiral with more rays toward the horizon, each weighted; 0.87-0.90x Hammersley's RMSE at
    /// equal rays) or `hammersley` (the reference's set; the default of --preset balanced and
    /// accurate).
    #[arg(long, value_enum, hide_possible_values = true)]
    pub sampler: Option<obscura::bake::Sampler>,

    /// Rays only (and --thickness): error-bounded baking. Each vertex (or texel) traces rounds
    /// of 32 rays, each round the sampler's set turned and shifted anew, until the standard
    /// error of its estimate from the binomial variance of its hits so far is at most E (an
    /// upper bound on the stratified sets' error), or 4096 rays; a receiver whose first round
    /// is all open or all occluded stops there. --rays is then not used. The aim: RMSE against
    /// converged AO at most E (measured, not proved: docs/tolerance.md). The report gives
    /// `tolerance` and `rays_per_receiver` (mean, max). Default: off (--rays rays each).
    #[arg(long, value_name = "E", value_parser = parse_tolerance)]
    pub tolerance: Option<f64>,

    /// Hierarchy only: opening angle. A node whose box diagonal is below THETA × its distance
    /// from the receivers is replaced by one representative disk. Smaller is more accurate and
    /// slower; 0 is exact (equals octree).
    #[arg(long, default_value_t = 0.4, value_name = "THETA")]
    pub theta: f32,

    /// Point-based only: a node of the triangle hierarchy whose box diagonal is below SPLAT ×
    /// its distance from the vertex is drawn as one disk instead of its triangles. Smaller is
    /// more accurate and slower; 0 draws every triangle (then equal to --method rays --rays 256
    /// up to rounding).
    #[arg(long, default_value_t = obscura::bake::DEFAULT_SPLAT, value_name = "ANGLE")]
    pub splat: f32,

    /// Octree leaf capacity in elements (the paper uses 10).
    #[arg(long, default_value_t = 10, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub leaf_size: u32,

    /// Turn off the hemisphere test on octree nodes (eq. 2). Results do not change, only time.
    #[arg(long)]
    pub no_hemisphere_test: bool,

    /// One octree traversal per receiver, as in the paper (default: receivers of a subtree of
    /// at most --group elements share one).
    #[arg(long)]
    pub per_receiver: bool,

    /// Receivers per shared octree traversal: the largest subtrees with at most N elements.
    /// Default 128: measured on an idle machine, nefertiti at L/12 solves in 0.026 s with 128
    /// against 0.039 s with 32 (more pairs, far fewer node tests); 256 for the hierarchy, whose
    /// opening test is then made once for more receivers (nefertiti at inf: 5x faster than 32).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub group: Option<u32>,

    /// Bunnell's multi-pass correction for over-shadowing: pass k weights each emitter by its
    /// accessibility from pass k − 1 (1 = the paper's single pass).
    /// Default: from --preset (1, or 2 with `fast` at unlimited range).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=16))]
    pub passes: Option<u32>,

    /// With --passes ≥ 2, the result: `mean` of the last two passes, or the `last` pass.
    #[arg(
        long,
        default_value = "mean",
        value_name = "HOW",
        value_enum,
        hide_possible_values = true
    )]
    pub combine: PassCombine,

    /// Which face of an emitter disk shadows: `front` (eq. 1 as written), `back` (Bunnell's
    /// shader) or `both`.
    /// Default: from --preset (`front`, or `back` with `fast` at unlimited range).
    #[arg(
        long,
        value_name = "SIDE",
        value_enum,
        ignore_case = true,
        hide_possible_values = true
    )]
    pub emitter_side: Option<EmitterSide>,

    /// Reverse every face's winding before baking (for meshes whose normals point inwards).
    #[arg(long)]
    pub flip_normals: bool,

    /// Inside-out meshes: `auto` (default: flip when the evidence is clear — a closed,
    /// consistently wound mesh with negative volume — and say so on stderr), `warn` (say so,
    /// suggest --flip-normals, bake it as it is) or `keep` (bake it as it is, say nothing).
    #[arg(
        long,
        default_value_t = Policy::default(),
        value_name = "MODE",
        value_enum,
        hide_possible_values = true
    )]
    pub orientation: Policy,

    /// Refuse meshes with more vertices than this (protects against huge or hostile files).
    #[arg(long, default_value_t = 50_000_000, value_name = "N")]
    pub max_elements: usize,
}

fn parse_positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a positive number")),
    }
}

/// `--texture-format`.
/// `--texture`: one size for every map, or each map at its materials' own texture size (the
/// job's).
pub use obscura::job::MapSize as TextureSize;

fn parse_texture_size(s: &str) -> Result<TextureSize, String> {
    if s == "match" {
        return Ok(TextureSize::Match);
    }
    match s.parse::<u32>() {
        Ok(n) if (16..=8192).contains(&n) => Ok(TextureSize::Side(n)),
        Ok(_) => Err("SIZE must be in 16..=8192".into()),
        Err(_) => Err("expected a size in 16..=8192 or `match`".into()),
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TextureFormat {
    /// 8-bit gray PNG.
    Png8,
    /// 16-bit gray PNG.
    Png16,
    /// OpenEXR, one 32-bit float channel `Y`.
    Exr,
}

impl TextureFormat {
    /// The file extension the texture file must have.
    pub fn extension(self) -> &'static str {
        match self {
            TextureFormat::Png8 | TextureFormat::Png16 => "png",
            TextureFormat::Exr => "exr",
        }
    }
}

#[derive(Args, Debug, Clone)]
#[command(after_help = "Examples (from the repository root):\n  \
    obscura compare data/reference/suzanne.r12.f32 out/s.f32\n  \
    obscura compare --surface data/meshes/suzanne.obj out/s.f32 --points 2000")]
pub struct CompareArgs {
    /// Ground truth: raw .f32, or our .ply/.obj output. With --surface: the first per-vertex
    /// field to judge.
    pub truth: PathBuf,
    /// The values to judge, same formats (one; with --surface, any number of further fields).
    #[arg(required_unless_present = "surface")]
    pub candidate: Vec<PathBuf>,
    /// Judge per-vertex fields of MESH as a renderer draws them, interpolated over its
    /// triangles: against AO ray-traced (Hammersley, --rays per point) at --points random
    /// surface points (area-weighted, fixed --seed), not at the vertices. MESH is read and
    /// oriented as `bake` does by default (--orientation auto).
    #[arg(long, value_name = "MESH")]
    pub surface: Option<PathBuf>,
    /// --surface: random surface points.
    #[arg(long, default_value_t = 20_000, value_name = "N", requires = "surface",
          value_parser = clap::value_parser!(u32).range(1..=10_000_000))]
    pub points: u32,
    /// --surface: rays per point of the reference.
    #[arg(long, default_value_t = 1024, value_name = "N", requires = "surface",
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub rays: u32,
    /// --surface: the reference's range, as `bake --range` (give the fields' own).
    #[arg(long, default_value = "L/12", value_name = "RANGE", value_parser = parse_range,
          requires = "surface")]
    pub range: Range,
    /// --surface: the seed of the points.
    #[arg(long, value_name = "SEED", requires = "surface")]
    pub seed: Option<u64>,
    /// --surface: worker threads for the reference (default: all cores; results do not
    /// depend on it).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Print the metrics as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn parse_range(s: &str) -> Result<Range, String> {
    s.parse()
}

/// `--texel-step`: 1 (every texel) or a lattice spacing the library takes.
fn parse_texel_step(s: &str) -> Result<u32, String> {
    use obscura::texture::Refine;
    match s.parse::<u32>() {
        Ok(n) if n == 1 || Refine::valid_step(n) => Ok(n),
        _ => Err(format!("{s}: expected 1 or a power of two 2..=64")),
    }
}

/// `--texel-agree`: an agreement the library takes.
fn parse_texel_agree(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(d) if obscura::texture::Refine::valid_agree(d) => Ok(d),
        _ => Err(format!("{s}: expected a number in 0..=1")),
    }
}

fn parse_tolerance(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(e) if e > 0.0 && e.is_finite() => Ok(e),
        _ => Err(format!("expected a positive number (e.g. 0.01), not {s:?}")),
    }
}

fn parse_cage(s: &str) -> Result<obscura::bake::transfer::Cage, String> {
    use obscura::bake::transfer::Cage;
    if s.eq_ignore_ascii_case("auto") {
        return Ok(Cage::Auto);
    }
    match s.parse::<f64>() {
        Ok(d) if d > 0.0 && d.is_finite() => Ok(Cage::Distance(d)),
        _ => Err(format!(
            "expected `auto` or a positive distance in mesh units, not {s:?}"
        )),
    }
}

/// `--atlas`: where a texture's UV layout comes from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AtlasArg {
    /// The mesh's own UVs, or a new atlas when it has none.
    #[default]
    Auto,
    /// Only the mesh's own UVs (none: exit 2).
    Keep,
    /// Always a new atlas.
    New,
}

/// `--wrap`: the sampler an OBJ, PLY or STL input's texture is read with.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WrapArg {
    /// REPEAT: the texture tiles the plane.
    #[default]
    Repeat,
    /// MIRRORED_REPEAT: every other tile mirrored.
    Mirror,
    /// CLAMP_TO_EDGE: coordinates outside [0, 1] hold the border texel.
    Clamp,
}

impl WrapArg {
    pub fn wrap(self) -> obscura::texture::Wrap {
        match self {
            WrapArg::Repeat => obscura::texture::Wrap::Repeat,
            WrapArg::Mirror => obscura::texture::Wrap::MirroredRepeat,
            WrapArg::Clamp => obscura::texture::Wrap::ClampToEdge,
        }
    }
}

/// `--ao-into`: where a glTF asset's baked AO texture goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AoIntoArg {
    /// A new gray image as each baked material's occlusionTexture.
    Occlusion,
    /// The red channel of a copy of each baked material's metallic-roughness image.
    Orm,
}

// The flags of batch bakes, tile tasks, `merge` and `tile` (their commands are batch.rs,
// tile.rs and merge.rs, which read these; kept here so that the flags import nothing above them).

/// The batch flags of `bake`.
#[derive(Args, Debug, Clone, Default)]
pub struct BatchArgs {
    /// Bake every input into this folder (created if missing), with DIR/manifest.json.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Output format of a batch: ply, obj, glb, gltf, or f32 (raw only).
    #[arg(long, value_name = "FORMAT", default_value = "ply", value_parser = ["ply", "obj", "glb", "gltf", "f32"])]
    pub format: String,
    /// Bake inputs again even when the manifest says they are up to date.
    #[arg(long)]
    pub force: bool,
    /// Inputs baked at once, each with 1/J of the threads (default 1: one after another, all
    /// threads each).
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u32).range(1..=256))]
    pub jobs: Option<u32>,
}

#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// The input the parts were baked from (its hash must be theirs; -o writes its mesh).
    pub input: PathBuf,
    /// The part files, one per tile, in any order.
    #[arg(required = true, value_name = "PARTS")]
    pub parts: Vec<PathBuf>,
    /// Output mesh with AO: .ply, .obj, .glb or .gltf (one node; a glTF input's scene is not
    /// rebuilt here).
    #[arg(short = 'o', long = "output", value_name = "OUTPUT")]
    pub output: Option<PathBuf>,
    /// Raw AO: little-endian f32 per input vertex (NaN for unused vertices).
    #[arg(long, value_name = "FILE.f32")]
    pub raw: Option<PathBuf>,
    /// The report of the joined bake (counts and seconds summed over the tiles).
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    #[arg(long, default_value_t = 50_000_000, value_name = "N")]
    pub max_elements: usize,
    #[arg(short, long)]
    pub quiet: bool,
}

/// The tile-task flags of `bake`.
#[derive(Args, Debug, Clone, Default)]
pub struct TileTaskArgs {
    /// Bake only the receivers of tile K of N (from 0: 0/8 … 7/8; a deterministic split of
    /// the vertices, balanced by count) into --part; join the parts with `obscura merge`.
    /// Rays at a finite range load only the tile and the triangles within range of it; the
    /// other methods load the whole mesh (their sums depend on structures over all of it).
    #[arg(long, value_name = "K/N", value_parser = parse_tile, requires = "part")]
    pub tile: Option<TileId>,

    /// Where a tile task writes its part: the tile's vertex indices and values, the options
    /// and the input's hash (so that `merge` refuses parts that do not belong together).
    #[arg(long, value_name = "FILE")]
    pub part: Option<PathBuf>,
}

/// `obscura tile`: flags.
#[derive(Args, Debug, Clone)]
pub struct TileArgs {
    /// The mesh to cut (any input format, or synthetic:N / terrain:N).
    pub input: PathBuf,
    /// Number of tiles.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub tiles: u32,
    /// Folder for the chunk files tile-K-of-N.chunk (created if missing).
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: PathBuf,
    /// The options the chunks are cut for and baked with, the same flags and defaults as
    /// `bake` (the default: rays, 128 per vertex, spiral sampler, L/12, --orientation auto
    /// decided on the whole mesh). Only rays at a finite range have chunks smaller than the
    /// mesh.
    #[command(flatten)]
    pub options: OptionArgs,
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--tile K/N`.
fn parse_tile(s: &str) -> Result<TileId, String> {
    s.parse().map_err(|e: TileError| e.to_string())
}
