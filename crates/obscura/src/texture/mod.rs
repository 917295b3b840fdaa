//! Texture (lightmap) baking: accessibility per texel of a mesh's UV layout instead of per vertex.
//!
//! The pipeline, one file per stage:
//! 1. [`uv_triangles`] (in [`crate::mesh::uv`]): the faces' fan triangles with their corner UVs ([`Mesh::corner_uvs`]);
//! 2. `raster`: which texels each UV triangle covers (conservatively) and where on the
//!    triangle each texel samples the surface;
//! 3. here: texel samples → surface points (barycentric on the 3D triangle) and normals
//!    (barycentric mix of obscura's vertex normals, see `crate::element`; the face normal
//!    where a vertex has none), evaluated as free receivers by [`bake::bake_receivers`] with
//!    the bake's own options (method, range, passes: the same sums as a vertex bake) —
//!    for ray-traced AO maps coarse to fine (`refine`, [`Refine`]): a lattice of texels
//!    first, finer where neighbours disagree, cross a chart border or a crease, the rest
//!    interpolated;
//! 4. `dilate`: the values grown past the island borders (a "bake margin"), the texels that
//!    remain empty set to the mean of the baked ones;
//! 5. [`Texture::encode_png`]: 8- or 16-bit gray PNG (value = accessibility, 1 = white), or
//!    `Texture::encode_exr` (feature `exr`): single-channel float OpenEXR, values as baked.
//!
//! Texture coordinates come with the mesh (OBJ `vt`, glTF `TEXCOORD_0`) or from a generated
//! atlas ([`crate::mesh::atlas`]). [`bake_texture_map`] bakes the AO, the thickness or the bent
//! normals ([`TextureMap`]); [`bake_texture_transfer`] bakes another mesh's AO into this
//! layout ([`crate::bake::transfer`]). UVs use glTF's convention (v down, see [`Mesh::corner_uvs`]): UV `(u, v)` is at
//! `(u·W, v·H)` in a `W × H` texture whose texel `(x, y)` is the square `[x, x+1] × [y, y+1]`,
//! row 0 at the top. How the layout meets the texture is the sampler's ([`UvLayout`]): clamped
//! (the default, and the sampler of our own glTF files), parts outside `[0, 1]²` are not
//! baked; under `REPEAT` or `MIRRORED_REPEAT` every tile the layout reaches is folded onto the
//! texture as the sampler will read it ([`wrap`]). Islands that overlap (after wrapping: mirrored
//! halves, reused shells) share texels; a shared texel holds the mean of the values of the
//! surfaces whose UV triangles contain its centre ([`Overlap::Mean`], the default: of the
//! rules measured it agrees best with each surface's own values, see
//! docs/gltf-and-textures.md), and the bake says how many with a [`TextureWarning`].
//! [`Overlap::Refuse`] makes overlapping islands an error, found before anything is baked.
//!
//! An asset whose materials have texture sets of their own bakes one map per set
//! ([`crate::mesh::gltf::GltfSource::texture_sets`]) with [`bake_texture_of_faces`]: each set's
//! faces' texels, occluded by the whole mesh, so overlaps and wrap modes are judged within one
//! set ([`check_layout_of_faces`] checks each before anything is baked).

mod bent;
pub(crate) mod dilate;
#[cfg(feature = "exr")]
mod exr;
#[cfg(feature = "render")]
mod png;
pub(crate) mod raster;
mod refine;
pub mod shared;
/// Wrap modes and texture transforms live with the UV geometry in [`crate::mesh::wrap`] (the
/// glTF loader reads them); re-exported here for texture users.
pub use crate::mesh::wrap;

use crate::bake::{self, BakeError, BakeOptions, BakeStats, Quantity};
use crate::element::{Elements, Job};
use crate::mesh::uv::{uv_triangles, uv_triangles_of};
use crate::mesh::Mesh;
use crate::progress::{Monitor, Progress};
pub use bent::NormalSpace;
pub use wrap::{UvTransform, Wrap};

/// What a texel holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Texel {
    /// Nothing baked or dilated reached it: it holds the background value.
    Background,
    /// Its centre lies in a UV triangle: baked at the centre.
    Inside,
    /// A UV triangle overlaps it but not its centre: baked at the triangle's closest point.
    Edge,
    /// Filled by dilation from its neighbours.
    Dilated,
}

impl Texel {
    /// Baked from the surface (inside or on the edge of an island).
    pub fn is_baked(self) -> bool {
        matches!(self, Texel::Inside | Texel::Edge)
    }
}

/// A single-channel texture of accessibility values, row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    values: Vec<f32>,
    texels: Vec<Texel>,
}

/// The sample depth of a written PNG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PngDepth {
    #[default]
    Eight,
    Sixteen,
}

impl Texture {
    /// The largest side a texture may have (a 16384² texture is 1 GiB of working memory).
    pub const MAX_SIDE: u32 = 16_384;

    /// A `width × height` texture of `value`, every texel [`Texel::Background`]; `None` if a
    /// side is 0 or above [`Texture::MAX_SIDE`].
    pub fn new(width: u32, height: u32, value: f32) -> Option<Texture> {
        let n = width as usize * height as usize;
        Self::valid_size(width, height).then(|| Texture {
            width,
            height,
            values: vec![value; n],
            texels: vec![Texel::Background; n],
        })
    }

    /// Whether each side is 1 to [`Texture::MAX_SIDE`] (checked without allocating).
    pub fn valid_size(width: u32, height: u32) -> bool {
        (1..=Self::MAX_SIDE).contains(&width) && (1..=Self::MAX_SIDE).contains(&height)
    }

    /// A texture from values (row-major, top row first), every texel marked
    /// [`Texel::Inside`]; `None` if the sizes disagree or are out of range.
    pub fn from_values(width: u32, height: u32, values: Vec<f32>) -> Option<Texture> {
        let mut t = Texture::new(width, height, 0.0)?;
        if values.len() != t.values.len() {
            return None;
        }
        t.values = values;
        t.texels.fill(Texel::Inside);
        Some(t)
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    /// The values, row-major, top row first.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// What each texel holds, parallel to [`Texture::values`].
    pub fn texels(&self) -> &[Texel] {
        &self.texels
    }

    /// Texel `(x, y)`'s value, or `None` outside the texture.
    pub fn get(&self, x: u32, y: u32) -> Option<f32> {
        (x < self.width && y < self.height)
            .then(|| self.values[y as usize * self.width as usize + x as usize])
    }

    /// The value at `uv` (glTF convention) by bilinear interpolation between texel centres,
    /// which sit at `((x + ½)/W, (y + ½)/H)`; beyond the outer centres the edge texels are
    /// repeated (clamp to edge, as the sampler we write into glTF files). A NaN coordinate
    /// reads column (or row) 0.
    pub fn sample_bilinear(&self, uv: [f32; 2]) -> f32 {
        let axis = |t: f32, n: u32| -> (usize, usize, f32) {
            let x = (t as f64 * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
            let x = if x.is_finite() { x } else { 0.0 };
            let i = (x.floor() as usize).min(n as usize - 1);
            let j = (i + 1).min(n as usize - 1);
            (i, j, (x - i as f64) as f32)
        };
        let (x0, x1, fx) = axis(uv[0], self.width);
        let (y0, y1, fy) = axis(uv[1], self.height);
        let w = self.width as usize;
        let at = |x: usize, y: usize| self.values[y * w + x];
        let top = at(x0, y0) + fx * (at(x1, y0) - at(x0, y0));
        let bottom = at(x0, y1) + fx * (at(x1, y1) - at(x0, y1));
        top + fy * (bottom - top)
    }
}

/// The size of a texture bake, its margin, how its UV layout meets the texture and which
/// texels it traces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureOptions {
    pub width: u32,
    pub height: u32,
    /// Dilation passes: how many texels the values are grown past island borders (Blender's
    /// default bake margin is 16).
    pub dilate: u32,
    /// The sampler's wrap modes and the overlap policy (default: clamped, overlap refused).
    pub layout: UvLayout,
    /// Which texels are traced and which filled from their neighbours (default
    /// [`Refine::Auto`]).
    pub refine: Refine,
}

impl Default for TextureOptions {
    fn default() -> Self {
        TextureOptions {
            width: 1024,
            height: 1024,
            dilate: 16,
            layout: UvLayout::default(),
            refine: Refine::Auto,
        }
    }
}

/// Which texels of an AO map a bake traces, and which it fills from traced neighbours: the
/// coarse-to-fine bake of the `refine` stage (a lattice of every `step`-th texel first, then
/// finer where the neighbours disagree, cross a chart border or a crease, or share texels).
/// Bent-normal and thickness maps trace every texel whatever this says.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Refine {
    /// [`Refine::Coarse`] with [`Refine::DEFAULT_STEP`] and an agreement of the bake's
    /// tolerance (`TracerOptions::tolerance`), else [`Refine::DEFAULT_AGREE`], when the bake
    /// ray traces (`Method::Rays`, the default); every texel with the disk and point-based
    /// methods (whose maps stay those of a bake of every texel).
    #[default]
    Auto,
    /// Every texel traced.
    Every,
    /// Coarse to fine from every `step`-th texel (a power of two, 2..=64); a cell fills when
    /// its corners' values agree within `agree` (accessibility, 0..=1; `None`: the bake's
    /// tolerance, else [`Refine::DEFAULT_AGREE`]).
    Coarse { step: u32, agree: Option<f32> },
}

impl Refine {
    /// The coarsest spacing of [`Refine::Auto`].
    pub const DEFAULT_STEP: u32 = 8;
    /// The agreement of [`Refine::Auto`] without a tolerance.
    pub const DEFAULT_AGREE: f32 = 0.03;

    /// The refinement of the front ends' settings (`--texel-step`, `--texel-agree`; Python's
    /// `texel_step`, `texel_agree`): step 1 traces every texel, neither is [`Refine::Auto`],
    /// an agreement alone refines from [`Refine::DEFAULT_STEP`].
    pub fn of_settings(step: Option<u32>, agree: Option<f32>) -> Refine {
        match (step, agree) {
            (Some(1), _) => Refine::Every,
            (None, None) => Refine::Auto,
            (step, agree) => Refine::Coarse {
                step: step.unwrap_or(Refine::DEFAULT_STEP),
                agree,
            },
        }
    }

    /// The lattice spacing and the agreement of an AO map baked with `bake`, or `None` when
    /// every texel is traced.
    pub fn schedule(self, bake: &BakeOptions) -> Option<(u32, f32)> {
        let agree = |a: Option<f32>| {
            a.or(bake.tracer.tolerance.map(|t| t as f32))
                .unwrap_or(Refine::DEFAULT_AGREE)
        };
        match self {
            Refine::Every => None,
            Refine::Coarse { step, agree: a } => Some((step, agree(a))),
            Refine::Auto => {
                (bake.kind() == bake::Method::Rays).then(|| (Refine::DEFAULT_STEP, agree(None)))
            }
        }
    }

    /// Whether a bake takes `step` as [`Refine::Coarse`]'s lattice spacing (a power of two,
    /// 2..=64).
    pub fn valid_step(step: u32) -> bool {
        step.is_power_of_two() && (2..=64).contains(&step)
    }

    /// Whether a bake takes `agree` as [`Refine::Coarse`]'s agreement (0..=1).
    pub fn valid_agree(agree: f32) -> bool {
        (0.0..=1.0).contains(&agree)
    }

    /// Whether the settings are ones a bake takes.
    fn valid(self) -> bool {
        match self {
            Refine::Coarse { step, agree } => {
                Refine::valid_step(step) && agree.is_none_or(Refine::valid_agree)
            }
            _ => true,
        }
    }
}

/// What a texture bake computes per texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureMap {
    /// The accessibility, by the bake's method (one channel).
    Ao,
    /// The thickness ([`crate::bake::bake_thickness`]), ray traced whatever the method (one
    /// channel).
    Thickness,
    /// The bent normals by the bake's method, in the given space, encoded `c·½ + ½` (three
    /// channels x, y, z; see `bent`'s docs): a normal map, every texel a unit vector
    /// (dilated and background texels normalized again).
    BentNormals(NormalSpace),
}

/// Counts of a texture bake, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TextureCounts {
    pub texels_inside: usize,
    pub texels_edge: usize,
    pub texels_dilated: usize,
    pub texels_background: usize,
    /// UV triangles of zero area (they cover no texel).
    pub degenerate_uv_triangles: usize,
    /// Triangle corners whose UV lies outside [0, 1]² (baked only where the layout's sampler
    /// wraps, see [`UvLayout`]).
    pub corners_outside_unit_square: usize,
    /// Texels whose centre lies inside two different UV triangles (after wrapping).
    pub overlapping_texels: usize,
    /// Texels (of `texels_inside` and `texels_edge`) not traced but interpolated from traced
    /// neighbours (see [`Refine`]).
    pub texels_interpolated: usize,
}

crate::counts::add_fields!(TextureCounts {
    texels_inside,
    texels_edge,
    texels_dilated,
    texels_background,
    degenerate_uv_triangles,
    corners_outside_unit_square,
    overlapping_texels,
    texels_interpolated,
});

#[cfg(test)]
impl TextureCounts {
    /// These counts with the texel counts of dilation, edge, inside and background of `b`
    /// (which only a bake knows).
    fn with_texels_of(mut self, b: &TextureCounts) -> TextureCounts {
        self.texels_inside = b.texels_inside;
        self.texels_edge = b.texels_edge;
        self.texels_dilated = b.texels_dilated;
        self.texels_background = b.texels_background;
        self
    }
}

/// How a mesh's UV layout meets the texture: the wrap modes of the sampler that will read it
/// (S, T) and what a texel that several surfaces share holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UvLayout {
    pub wrap: [Wrap; 2],
    pub overlap: Overlap,
}

/// What a texel holds whose centre lies inside the UV triangles of several surfaces
/// (overlapping islands after the sampler's wrapping: mirrored or reused shells).
///
/// Only texels whose centre lies strictly inside two triangles count as shared; the texels an
/// island border cuts (sampled at a triangle's closest point, [`Texel::Edge`]) hold the nearest
/// triangle's value under every rule. Bent-normal maps always follow [`Overlap::Nearest`]:
/// their texels' tangent frames differ between mirrored surfaces, so a mean means nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Overlap {
    /// The mean of the surfaces' values (the default).
    #[default]
    Mean,
    /// The largest of the surfaces' values: the most open surface.
    Open,
    /// One surface's value: the triangle whose sample is nearest the texel centre, the
    /// earlier triangle on ties.
    Nearest,
    /// Overlapping islands are an error ([`TextureError::OverlappingUvs`]).
    Refuse,
}

crate::bake::options::named!(Overlap, "overlap rule");

impl Overlap {
    pub const ALL: [Overlap; 4] = [
        Overlap::Mean,
        Overlap::Open,
        Overlap::Nearest,
        Overlap::Refuse,
    ];

    /// Its name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Overlap::Mean => "mean",
            Overlap::Open => "open",
            Overlap::Nearest => "nearest",
            Overlap::Refuse => "refuse",
        }
    }

    /// Whether a shared texel combines the values of all its surfaces.
    fn combines(self) -> bool {
        matches!(self, Overlap::Mean | Overlap::Open)
    }
}

/// What a texture bake did that the user should know, though it baked.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TextureWarning {
    /// Texels that several surfaces share (overlapping islands), and the value they hold.
    SharedTexels { texels: usize, rule: Overlap },
}

impl std::fmt::Display for TextureWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TextureWarning::SharedTexels { texels, rule } => {
                let holds = match rule {
                    Overlap::Mean => "the mean of its surfaces' AO",
                    Overlap::Open => "the AO of its most open surface",
                    Overlap::Nearest | Overlap::Refuse => "one of its surfaces' AO",
                };
                write!(
                    f,
                    "{texels} texels lie inside overlapping UV islands (mirrored or reused \
                     shells); each holds {holds} (--overlap {}; --overlap refuse refuses such \
                     layouts)",
                    rule.name()
                )
            }
        }
    }
}

/// The result of a texture bake.
#[derive(Clone, Debug)]
pub struct TextureBake {
    pub map: TextureMap,
    /// One texture, or three (x, y, z) for [`TextureMap::BentNormals`].
    pub channels: Vec<Texture>,
    /// Of the receiver bake (summed over its chunks).
    pub stats: BakeStats,
    pub counts: TextureCounts,
    /// What the user should know (e.g. shared texels), one item each.
    pub warnings: Vec<TextureWarning>,
}

impl TextureBake {
    /// The (first) texture: the AO or thickness map.
    pub fn texture(&self) -> &Texture {
        &self.channels[0]
    }
}

/// One value per receiver, as a one-channel [`Texels::bake`] takes them.
fn one_channel(b: crate::element::Baked<BakeStats>) -> (Vec<[f32; 1]>, BakeStats) {
    (b.values.into_iter().map(|v| [v]).collect(), b.stats)
}

/// Why a texture bake could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TextureError {
    #[error("--texture needs texture coordinates (OBJ vt / glTF TEXCOORD_0); this mesh has none, or not on every face")]
    NoTextureCoordinates,
    #[error("invalid texture size {0} × {1} (each side 1..=16384)")]
    InvalidSize(u32, u32),
    #[error(
        "invalid texel refinement: step {step} (a power of two, 2..=64), agreement {agree} (0..=1)"
    )]
    InvalidRefine { step: u32, agree: f32 },
    /// No texel of the texture lies on the UV layout, so the bake would write a blank texture
    /// (never a success).
    #[error("no texel of the {width} × {height} texture lies on the mesh's UV layout, so nothing would be baked ({triangles} UV triangles: {degenerate} of zero area; {outside} of their corners outside [0, 1]: an OBJ, PLY or STL input's tiled layout bakes with --wrap repeat, and --atlas new makes a new layout)")]
    NothingToBake {
        width: u32,
        height: u32,
        triangles: usize,
        degenerate: usize,
        outside: usize,
    },
    /// A face index of [`bake_texture_of_faces`] past the mesh's faces.
    #[error("face {face} is out of range for a mesh of {faces} faces")]
    FaceOutOfRange { face: u32, faces: usize },
    #[error("the UV layout overlaps itself (after the sampler's wrapping): {texels} texels lie inside two different triangles (--overlap refuse; --overlap mean bakes them with the mean of the surfaces' AO, --atlas new gives every surface its own UV space)")]
    OverlappingUvs { texels: usize },
    /// MikkTSpace could not build tangents for a tangent-space bent-normal texture.
    #[error(
        "MikkTSpace could not build tangents over this UV layout (use --bent-normals-space object)"
    )]
    NoTangents,
    #[error(transparent)]
    Bake(#[from] BakeError),
}

/// Bakes the accessibility of `mesh` into a texture over its UV layout (see the module docs):
/// [`bake_texture_map`] with [`TextureMap::Ao`].
pub fn bake_texture(
    mesh: &Mesh,
    bake: &BakeOptions,
    options: &TextureOptions,
    progress: Progress<'_>,
) -> Result<TextureBake, TextureError> {
    bake_texture_map(mesh, bake, options, TextureMap::Ao, progress)
}

/// Bakes `map` of `mesh` into a texture over its UV layout, as the sampler `options.layout`
/// reads it: every texel the sampler shows a triangle at is baked from that triangle (see the
/// module docs).
///
/// `bake` is used as for a vertex bake (method, range, passes, emitter side …): the emitters
/// are the mesh's vertex elements, the receivers the texels' surface points. Progress counts
/// work as [`bake::bake_receivers`] does. Errors: no UVs, a bad size, the bake's own errors
/// (e.g. a mesh without elements), [`TextureError::OverlappingUvs`] when islands overlap after
/// wrapping under [`Overlap::Refuse`] (checked before anything is baked; see also
/// [`check_layout`]), and
/// for tangent-space bent normals [`TextureError::NoTangents`] when MikkTSpace cannot build
/// tangents.
pub fn bake_texture_map(
    mesh: &Mesh,
    bake: &BakeOptions,
    options: &TextureOptions,
    map: TextureMap,
    progress: Progress<'_>,
) -> Result<TextureBake, TextureError> {
    bake_texels(
        Texels::new(mesh, options, combines_shared(map))?,
        bake,
        options,
        map,
        progress,
    )
}

/// Bakes `map` into a texture over the UV layout of `faces` only (indices into `mesh`'s
/// faces, in any order, repeats allowed), while the whole of `mesh` occludes: the texture of
/// one object of a scene, occluded by the scene. The texels are those of [`bake_texture_map`]
/// on a mesh of these faces alone (the UVs of the other faces are not read, and overlaps,
/// counts and errors concern these faces only); the emitters and the vertex normals are the
/// whole mesh's. With every face listed the result is [`bake_texture_map`]'s, bit for bit.
/// Errors as [`bake_texture_map`], and [`TextureError::FaceOutOfRange`] for an index past
/// the faces.
pub fn bake_texture_of_faces(
    mesh: &Mesh,
    faces: &[u32],
    bake: &BakeOptions,
    options: &TextureOptions,
    map: TextureMap,
    progress: Progress<'_>,
) -> Result<TextureBake, TextureError> {
    bake_texels(
        Texels::of_faces(mesh, options, Some(faces), combines_shared(map))?,
        bake,
        options,
        map,
        progress,
    )
}

/// One map of [`bake_texture_sets`]: the faces whose UV layout it covers and its options
/// (size, margin, the set's wrap modes and overlap rule).
#[derive(Clone, Copy, Debug)]
pub struct FaceSet<'a> {
    /// Indices into the mesh's faces; `None`: every face (the one map over the whole mesh).
    pub faces: Option<&'a [u32]>,
    pub options: TextureOptions,
}

/// Why [`bake_texture_sets`] failed: the set (index into its `sets`) and the error.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("texture set {set}: {error}")]
pub struct SetError {
    pub set: usize,
    pub error: TextureError,
}

/// Bakes `map` once per set of faces (e.g. a glTF asset's texture sets,
/// [`crate::mesh::gltf::GltfSource::texture_sets`]), each with [`bake_texture_of_faces`]: the
/// texels of its own faces, occluded by the whole mesh, so overlaps and wrap modes are judged
/// within a set only. Every set's layout is checked ([`check_texture_sets`]) before any set
/// is baked. Returns one bake per set, in order; each is bit for bit the bake of
/// [`bake_texture_of_faces`] on its own. Progress runs over the sets one after another: the
/// total grows as each set starts (a set's work is known when its bake begins).
pub fn bake_texture_sets(
    mesh: &Mesh,
    sets: &[FaceSet<'_>],
    bake: &BakeOptions,
    map: TextureMap,
    progress: Progress<'_>,
) -> Result<Vec<TextureBake>, SetError> {
    check_texture_sets(mesh, sets)?;
    bake_checked_texture_sets(mesh, sets, bake, map, progress)
}

/// [`bake_texture_sets`] without checking the sets first: for a caller that checked them
/// with [`check_texture_sets`] before other work (each check rasterizes every set's layout
/// once more). A set that would be refused fails when its turn comes, after the sets before
/// it were baked.
pub fn bake_checked_texture_sets(
    mesh: &Mesh,
    sets: &[FaceSet<'_>],
    bake: &BakeOptions,
    map: TextureMap,
    progress: Progress<'_>,
) -> Result<Vec<TextureBake>, SetError> {
    let mut before = 0u64;
    let mut out = Vec::with_capacity(sets.len());
    for (set, s) in sets.iter().enumerate() {
        let offset = Offset {
            inner: progress,
            before,
            total: std::sync::atomic::AtomicU64::new(0),
        };
        let baked =
            bake_face_set(mesh, s, bake, map, &offset).map_err(|error| SetError { set, error })?;
        before += offset.total.load(std::sync::atomic::Ordering::Relaxed);
        out.push(baked);
    }
    Ok(out)
}

/// Bakes `map` over one set of faces ([`bake_texture_of_faces`], or [`bake_texture_map`] when
/// the set is every face), without checking the other sets first: for a caller that checked
/// them ([`check_texture_sets`]) or has one map.
pub fn bake_face_set(
    mesh: &Mesh,
    set: &FaceSet<'_>,
    bake: &BakeOptions,
    map: TextureMap,
    progress: Progress<'_>,
) -> Result<TextureBake, TextureError> {
    let texels = Texels::of_faces(mesh, &set.options, set.faces, combines_shared(map))?;
    bake_texels(texels, bake, &set.options, map, progress)
}

/// Checks every set's layout as [`check_layout_of_faces`] does (what would refuse its bake),
/// before anything is baked: the first set that would be refused, and why. A mesh without
/// elements is not refused here: it fails every set alike, and the bake says why in more
/// words.
pub fn check_texture_sets(mesh: &Mesh, sets: &[FaceSet<'_>]) -> Result<(), SetError> {
    for (set, s) in sets.iter().enumerate() {
        match Texels::of_faces(mesh, &s.options, s.faces, false) {
            Ok(_) | Err(TextureError::Bake(_)) => {}
            Err(error) => return Err(SetError { set, error }),
        }
    }
    Ok(())
}

/// A later set's progress, after the work of the sets before it.
struct Offset<'p> {
    inner: Progress<'p>,
    before: u64,
    /// The largest total this set reported.
    total: std::sync::atomic::AtomicU64,
}

impl crate::progress::Monitor for Offset<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.total
            .fetch_max(total, std::sync::atomic::Ordering::Relaxed);
        self.inner.progress(self.before + done, self.before + total);
    }

    fn cancelled(&self) -> bool {
        self.inner.cancelled()
    }
}

/// The bake of [`bake_texture_map`] and [`bake_texture_of_faces`] over their texels.
fn bake_texels(
    texels: Texels<'_>,
    bake: &BakeOptions,
    options: &TextureOptions,
    map: TextureMap,
    progress: Progress<'_>,
) -> Result<TextureBake, TextureError> {
    let combine = combines_shared(map);
    let (channels, stats, counts) = match map {
        TextureMap::Ao => texels.bake_one(bake, options, Quantity::Ao, progress)?,
        // Ray traced: no disk passes over the emitters before the last.
        TextureMap::Thickness => texels.bake_one(bake, options, Quantity::Thickness, progress)?,
        TextureMap::BentNormals(space) => bent::bake(&texels, bake, options, space, progress)?,
    };
    let rule = if combine {
        options.layout.overlap
    } else {
        Overlap::Nearest
    };
    Ok(TextureBake {
        map,
        channels,
        stats,
        warnings: warnings(&counts, rule),
        counts,
    })
}

/// Whether a bake of `map` combines the values of a shared texel's surfaces: bent normals
/// keep one surface per texel (see [`Overlap`]).
fn combines_shared(map: TextureMap) -> bool {
    !matches!(map, TextureMap::BentNormals(_))
}

/// The warnings of a bake with these counts under overlap rule `rule`.
fn warnings(counts: &TextureCounts, rule: Overlap) -> Vec<TextureWarning> {
    let mut out = Vec::new();
    if counts.overlapping_texels > 0 {
        out.push(TextureWarning::SharedTexels {
            texels: counts.overlapping_texels,
            rule,
        });
    }
    out
}

/// Checks, before anything is baked, what would make [`bake_texture_map`] (or
/// [`bake_texture_transfer`]) refuse `mesh` with `options`: no UVs, a bad size, a mesh without
/// elements, overlapping islands under [`Overlap::Refuse`], no texel on the layout. Returns
/// the counts of the layout's texels that the bake will report (those of dilation and the
/// background are 0: they are known after the bake). The cost is one rasterization of the
/// layout (see docs/gltf-and-textures.md for its measured share of a bake).
pub fn check_layout(mesh: &Mesh, options: &TextureOptions) -> Result<TextureCounts, TextureError> {
    Texels::new(mesh, options, false).map(|t| t.counts)
}

/// [`check_layout`] for a bake of `faces` only ([`bake_texture_of_faces`]): what would refuse
/// it, and the counts of its layout's texels. A bake per texture set checks every set so
/// before any set is baked.
pub fn check_layout_of_faces(
    mesh: &Mesh,
    faces: &[u32],
    options: &TextureOptions,
) -> Result<TextureCounts, TextureError> {
    Texels::of_faces(mesh, options, Some(faces), false).map(|t| t.counts)
}

/// Bakes HIGH's AO into a texture over LOW's (`mesh`'s) UV layout: each texel's surface point
/// on LOW is mapped onto HIGH by `transfer` ([`crate::bake::transfer`]) and evaluated there
/// with `bake`. Errors as [`bake_texture_map`]; also returns how the texels found HIGH.
pub fn bake_texture_transfer(
    mesh: &Mesh,
    transfer: &crate::bake::transfer::Transfer<'_>,
    bake: &BakeOptions,
    options: &TextureOptions,
    progress: Progress<'_>,
) -> Result<(TextureBake, crate::bake::transfer::TransferCounts), TextureError> {
    transfer_texels(
        Texels::new(mesh, options, true)?,
        transfer,
        bake,
        options,
        progress,
    )
}

/// [`bake_texture_transfer`] over the UV layout of `faces` only (as [`bake_texture_of_faces`]:
/// the texels of these faces, mapped onto HIGH as in the bake of all of them); `None`: every
/// face, [`bake_texture_transfer`] itself.
pub fn bake_texture_transfer_of_faces(
    mesh: &Mesh,
    faces: Option<&[u32]>,
    transfer: &crate::bake::transfer::Transfer<'_>,
    bake: &BakeOptions,
    options: &TextureOptions,
    progress: Progress<'_>,
) -> Result<(TextureBake, crate::bake::transfer::TransferCounts), TextureError> {
    transfer_texels(
        Texels::of_faces(mesh, options, faces, true)?,
        transfer,
        bake,
        options,
        progress,
    )
}

/// The transfer bake of [`bake_texture_transfer`] over its texels.
fn transfer_texels(
    texels: Texels<'_>,
    transfer: &crate::bake::transfer::Transfer<'_>,
    bake: &BakeOptions,
    options: &TextureOptions,
    progress: Progress<'_>,
) -> Result<(TextureBake, crate::bake::transfer::TransferCounts), TextureError> {
    let mut counts = crate::bake::transfer::TransferCounts::default();
    let emitter_work = emitter_work(&transfer.elements, bake.knobs().passes);
    let schedule = options.refine.schedule(bake);
    // HIGH's, built once for every chunk and level.
    let bvh = std::sync::OnceLock::new();
    let ([texture], stats, texel_counts) =
        texels.bake::<1>(options, emitter_work, progress, schedule, |s| {
            let ids: Vec<u32> = (0..s.points.len() as u32).collect();
            let (receivers, c) = transfer.receivers(&s.points, &s.normals, &ids);
            drop(s.points);
            drop(s.normals);
            counts += c;
            let on_high = Job::new(transfer.high, &transfer.elements, &receivers, s.progress);
            bake::bake_receivers_on_mesh_with(on_high, bake, Quantity::Ao, Some(&bvh))
                .map(one_channel)
        })?;
    let baked = TextureBake {
        map: TextureMap::Ao,
        channels: vec![texture],
        stats,
        warnings: warnings(&texel_counts, options.layout.overlap),
        counts: texel_counts,
    };
    Ok((baked, counts))
}

/// Where a texture bake samples the surface: for each baked texel (in row-major order, see
/// [`Texel::is_baked`]) its surface point and (unnormalized) normal, exactly as
/// [`bake_texture_map`] hands them to the method. For evaluations that compare a
/// texture with other values at its texels' points.
#[derive(Clone, Debug, Default)]
pub struct TexelSamples {
    /// Row-major indices of the baked texels.
    pub texels: Vec<usize>,
    pub points: Vec<[f64; 3]>,
    pub normals: Vec<[f64; 3]>,
}

/// The [`TexelSamples`] of a texture bake of `mesh` (nothing is baked). Errors as
/// [`bake_texture_map`], before any baking.
pub fn texel_samples(mesh: &Mesh, options: &TextureOptions) -> Result<TexelSamples, TextureError> {
    let texels = Texels::new(mesh, options, false)?;
    let (points, normals) = texels.covered.iter().map(|&i| texels.sample(i)).unzip();
    Ok(TexelSamples {
        texels: texels.covered.clone(),
        points,
        normals,
    })
}

/// One chunk of covered texels as a bake evaluates them: their indices (in order), their
/// surface points and (unnormalized) normals, and the chunk's share of the progress.
pub(crate) struct Samples<'c, 'p> {
    pub(crate) texels: &'c [usize],
    pub(crate) points: Vec<[f64; 3]>,
    pub(crate) normals: Vec<[f64; 3]>,
    pub(crate) progress: Progress<'p>,
}

/// The progress units a chunk spends on the disk passes over `emitters` before the last
/// (`passes − 1` of them), ahead of its receivers.
fn emitter_work(emitters: &Elements, passes: u32) -> u64 {
    emitters.len() as u64 * passes.saturating_sub(1) as u64
}

/// The texels as the coarse-to-fine bake sees them ([`refine::Lattice`]).
struct TexelLattice<'t, 'm> {
    texels: &'t Texels<'m>,
    /// The chart of each UV triangle ([`refine::charts`]).
    charts: Vec<u32>,
}

impl refine::Lattice for TexelLattice<'_, '_> {
    fn size(&self) -> (usize, usize) {
        let c = &self.texels.coverage;
        (c.width as usize, c.height as usize)
    }

    fn site(&self, texel: usize) -> refine::Site {
        let c = &self.texels.coverage;
        match c.triangle[texel] {
            raster::NO_TRIANGLE => refine::Site::Empty,
            // `shared` is in texel order.
            _ if self.texels.shares(texel) => refine::Site::Shared,
            _ if c.distance[texel] > 0.0 => refine::Site::Border,
            t => refine::Site::Chart(self.charts[t as usize]),
        }
    }

    fn sample(&self, texel: usize) -> ([f64; 3], [f64; 3]) {
        let (p, n) = self.texels.sample(texel);
        (p, crate::math::normalize(n).unwrap_or([0.0; 3]))
    }
}

/// The texels of a UV layout that a bake evaluates: the UV triangles, which texels they cover
/// and where, and the surface point and normal of each (stages 1–3 of the module docs).
pub(crate) struct Texels<'m> {
    mesh: &'m Mesh,
    pub(crate) triangles: Vec<crate::mesh::uv::UvTriangle>,
    pub(crate) coverage: raster::Coverage,
    elements: Elements,
    /// obscura's vertex normals (zero where a vertex has none).
    pub(crate) normals: Vec<[f64; 3]>,
    /// The covered texels, in index order.
    covered: Vec<usize>,
    /// The further samples of shared texels (empty unless the overlap rule combines them).
    shared: Vec<raster::Shared>,
    /// The texel of every sample a bake evaluates: `covered`, then the texels of `shared`.
    sample_texels: Vec<usize>,
    counts: TextureCounts,
}

impl<'m> Texels<'m> {
    /// Rasterizes the layout. Errors: no UVs, a bad size, no elements, overlapping islands
    /// under [`Overlap::Refuse`], no texel covered. With `combine` and a rule that combines
    /// ([`Overlap::Mean`], [`Overlap::Open`]), shared texels are sampled on every surface.
    pub(crate) fn new(
        mesh: &'m Mesh,
        options: &TextureOptions,
        combine: bool,
    ) -> Result<Texels<'m>, TextureError> {
        Texels::of_faces(mesh, options, None, combine)
    }

    /// [`Texels::new`] over the UV layout of `faces` only (indices into the mesh's faces; all
    /// of them for `None`). The elements and vertex normals stay the whole mesh's, so every
    /// face occludes the texels and a texel's normal is what it is in the whole mesh. Errors
    /// as [`Texels::new`], and [`TextureError::FaceOutOfRange`].
    pub(crate) fn of_faces(
        mesh: &'m Mesh,
        options: &TextureOptions,
        faces: Option<&[u32]>,
        combine: bool,
    ) -> Result<Texels<'m>, TextureError> {
        let layout = &options.layout;
        let triangles = match faces {
            None => uv_triangles(mesh),
            Some(faces) => {
                let mut keep = vec![false; mesh.face_count()];
                for &f in faces {
                    *keep
                        .get_mut(f as usize)
                        .ok_or(TextureError::FaceOutOfRange {
                            face: f,
                            faces: mesh.face_count(),
                        })? = true;
                }
                uv_triangles_of(mesh, |f| keep[f])
            }
        }
        .ok_or(TextureError::NoTextureCoordinates)?;
        if !Texture::valid_size(options.width, options.height) {
            return Err(TextureError::InvalidSize(options.width, options.height));
        }
        if !options.refine.valid() {
            let (step, agree) = match options.refine {
                Refine::Coarse { step, agree } => (step, agree.unwrap_or(Refine::DEFAULT_AGREE)),
                _ => (0, 0.0),
            };
            return Err(TextureError::InvalidRefine { step, agree });
        }
        let elements = Elements::from_mesh(mesh);
        if elements.is_empty() {
            return Err(BakeError::NoElements.into());
        }
        let mut coverage =
            raster::rasterize_wrapped(&triangles, layout.wrap, options.width, options.height);
        if coverage.overlapping_texels > 0 && layout.overlap == Overlap::Refuse {
            return Err(TextureError::OverlappingUvs {
                texels: coverage.overlapping_texels,
            });
        }
        let counts = TextureCounts {
            overlapping_texels: coverage.overlapping_texels,
            degenerate_uv_triangles: coverage.degenerate_triangles,
            corners_outside_unit_square: triangles
                .iter()
                .flat_map(|t| t.uvs)
                .filter(|uv| !uv.iter().all(|c| (0.0..=1.0).contains(c)))
                .count(),
            ..TextureCounts::default()
        };
        let normals = crate::mesh::normals::vertex_normals(&mesh.positions, &mesh.triangles);
        let covered: Vec<usize> = (0..coverage.triangle.len())
            .filter(|&i| coverage.triangle[i] != raster::NO_TRIANGLE)
            .collect();
        if covered.is_empty() {
            return Err(TextureError::NothingToBake {
                width: options.width,
                height: options.height,
                triangles: triangles.len(),
                degenerate: counts.degenerate_uv_triangles,
                outside: counts.corners_outside_unit_square,
            });
        }
        let shared = if combine && layout.overlap.combines() {
            std::mem::take(&mut coverage.shared)
        } else {
            Vec::new()
        };
        let sample_texels = covered
            .iter()
            .copied()
            .chain(shared.iter().map(|s| s.texel as usize))
            .collect();
        Ok(Texels {
            mesh,
            triangles,
            coverage,
            elements,
            normals,
            covered,
            shared,
            sample_texels,
            counts,
        })
    }

    /// The surface point and (unnormalized) normal of sample `k` (of `sample_texels`).
    fn sample_k(&self, k: usize) -> ([f64; 3], [f64; 3]) {
        match k.checked_sub(self.covered.len()) {
            None => self.sample(self.covered[k]),
            Some(j) => {
                let s = &self.shared[j];
                let t = &self.triangles[s.triangle as usize];
                let (b1, b2) = (s.bary[0] as f64, s.bary[1] as f64);
                crate::mesh::normals::surface_point(
                    &self.mesh.positions,
                    &self.normals,
                    t.vertices,
                    [1.0 - b1 - b2, b1, b2],
                )
            }
        }
    }

    /// Whether texel `i` has further samples (several surfaces share it, and the bake combines
    /// them).
    fn shares(&self, i: usize) -> bool {
        self.shared
            .binary_search_by_key(&(i as u32), |s| s.texel)
            .is_ok()
    }

    /// The barycentric weights of texel `i`'s sample on its triangle.
    pub(crate) fn weights(&self, i: usize) -> [f64; 3] {
        let b = self.coverage.bary[i];
        [1.0 - b[0] as f64 - b[1] as f64, b[0] as f64, b[1] as f64]
    }

    /// The surface point and (unnormalized) normal of covered texel `i`
    /// ([`crate::mesh::normals::surface_point`]).
    pub(crate) fn sample(&self, i: usize) -> ([f64; 3], [f64; 3]) {
        let t = &self.triangles[self.coverage.triangle[i] as usize];
        crate::mesh::normals::surface_point(
            &self.mesh.positions,
            &self.normals,
            t.vertices,
            self.weights(i),
        )
    }

    /// A one-channel map ([`Quantity::Ao`] or [`Quantity::Thickness`]) of the texels as
    /// receivers on this mesh.
    fn bake_one(
        &self,
        bake: &BakeOptions,
        options: &TextureOptions,
        quantity: Quantity,
        progress: Progress<'_>,
    ) -> Result<(Vec<Texture>, BakeStats, TextureCounts), TextureError> {
        let passes = if quantity == Quantity::Thickness {
            1
        } else {
            bake.knobs().passes
        };
        let work = emitter_work(&self.elements, passes);
        let schedule = match quantity {
            Quantity::Ao => options.refine.schedule(bake),
            _ => None,
        };
        // Built once for every chunk and level.
        let bvh = std::sync::OnceLock::new();
        let ([texture], stats, counts) =
            self.bake::<1>(options, work, progress, schedule, |s| {
                let (receivers, progress) = self.receivers(s);
                let job = Job::new(self.mesh, &self.elements, &receivers, progress);
                bake::bake_receivers_on_mesh_with(job, bake, quantity, Some(&bvh)).map(one_channel)
            })?;
        Ok((vec![texture], stats, counts))
    }

    /// A chunk's samples as receivers on this mesh (the samples freed), with its progress.
    pub(crate) fn receivers<'p>(&self, s: Samples<'_, 'p>) -> (Elements, Progress<'p>) {
        (
            self.elements.receivers_at(&s.points, &s.normals),
            s.progress,
        )
    }

    /// Bakes `C` channels: `evaluate(samples)` gives each receiver's values (the surface
    /// points and normals of one chunk of covered texels, their indices in order, and the
    /// chunk's share of the progress), then every channel
    /// is dilated and its background set to the mean of its baked texels (stages 3–4).
    /// `emitter_work` is the progress units each chunk spends before its receivers (the disk
    /// passes over the emitters before the last), for the progress total. `schedule`: the
    /// coarse-to-fine lattice spacing and agreement ([`Refine::schedule`]), or `None` to
    /// evaluate every texel.
    pub(crate) fn bake<const C: usize>(
        &self,
        options: &TextureOptions,
        emitter_work: u64,
        progress: Progress<'_>,
        schedule: Option<(u32, f32)>,
        mut evaluate: impl FnMut(Samples<'_, '_>) -> Result<(Vec<[f32; C]>, BakeStats), BakeError>,
    ) -> Result<([Texture; C], BakeStats, TextureCounts), TextureError> {
        let coverage = &self.coverage;
        let mut counts = self.counts;
        let blank = Texture::new(options.width, options.height, 1.0)
            .ok_or(TextureError::InvalidSize(options.width, options.height))?;
        let mut textures: [Texture; C] = std::array::from_fn(|_| blank.clone());
        let samples = self.sample_texels.len();
        let chunks = samples.div_ceil(bake::RECEIVER_CHUNK) as u64;
        let total = chunks * emitter_work + samples as u64;
        let progress = crate::progress::Capped(progress);
        let mut stats = BakeStats::default();
        let done_before = std::cell::Cell::new(0u64);
        // Evaluates samples `ks` (indices of `sample_texels`, at most a chunk of them).
        let mut chunk = |ks: &[usize]| -> Result<Vec<[f32; C]>, BakeError> {
            let texels: Vec<usize> = ks.iter().map(|&k| self.sample_texels[k]).collect();
            let (points, normals): (Vec<[f64; 3]>, Vec<[f64; 3]>) =
                ks.iter().map(|&k| self.sample_k(k)).unzip();
            let chunk_total = emitter_work + ks.len() as u64;
            let part = crate::progress::Part {
                whole: &progress,
                offset: done_before.get(),
                share: chunk_total,
                total,
            };
            let (values, s) = evaluate(Samples {
                texels: &texels,
                points,
                normals,
                progress: &part,
            })?;
            done_before.set(done_before.get() + chunk_total);
            let mut traversal = stats.traversal;
            traversal += s.traversal;
            stats = BakeStats {
                traversal,
                build_seconds: stats.build_seconds + s.build_seconds,
                solve_seconds: stats.solve_seconds + s.solve_seconds,
                rays: crate::rays::RayStats::merged(stats.rays, s.rays),
                ..s
            };
            Ok(values)
        };
        let primary = self.covered.len();
        // The values of the further samples of shared texels, in `shared`'s order.
        let mut shared_values: Vec<[f32; C]> = Vec::with_capacity(self.shared.len());
        match schedule {
            None => {
                for first in (0..samples).step_by(bake::RECEIVER_CHUNK) {
                    let ks: Vec<usize> =
                        (first..samples.min(first + bake::RECEIVER_CHUNK)).collect();
                    let values = chunk(&ks)?;
                    for (&k, v) in ks.iter().zip(values) {
                        match self.covered.get(k) {
                            Some(&i) => textures
                                .iter_mut()
                                .zip(v)
                                .for_each(|(t, v)| t.values[i] = v),
                            None => shared_values.push(v),
                        }
                    }
                }
            }
            Some((step, agree)) => {
                let lattice = TexelLattice {
                    texels: self,
                    charts: refine::charts(&self.triangles),
                };
                let mut values: [&mut [f32]; C] = textures.each_mut().map(|t| &mut t.values[..]);
                let refined = refine::refine(
                    &lattice,
                    step as usize,
                    agree,
                    &mut values,
                    |texels| {
                        let mut out = Vec::with_capacity(texels.len());
                        for part in texels.chunks(bake::RECEIVER_CHUNK) {
                            // `covered` is in index order: a texel's primary sample.
                            let ks: Vec<usize> = part
                                .iter()
                                .map(|i| self.covered.binary_search(i).expect("a covered texel"))
                                .collect();
                            out.extend(chunk(&ks)?);
                        }
                        Ok::<_, BakeError>(out)
                    },
                    |n| {
                        done_before.set(done_before.get() + n as u64);
                        progress.progress(done_before.get(), total);
                    },
                )?;
                counts.texels_interpolated = refined.filled;
                let further: Vec<usize> = (primary..samples).collect();
                for ks in further.chunks(bake::RECEIVER_CHUNK) {
                    shared_values.extend(chunk(ks)?);
                }
                progress.progress(total, total);
            }
        }
        for &i in &self.covered {
            let texel = if coverage.distance[i] == 0.0 {
                Texel::Inside
            } else {
                Texel::Edge
            };
            for t in textures.iter_mut() {
                t.texels[i] = texel;
            }
        }

        self.combine_shared(&mut textures, &shared_values, options.layout.overlap);

        Self::finish(&mut textures, options, &mut counts);
        Ok((textures, stats, counts))
    }

    /// Stage 4 of each channel: dilation, then the background set to the mean of the baked
    /// texels; the texel counts of the first channel (every channel has the same texels).
    fn finish<const C: usize>(
        textures: &mut [Texture; C],
        options: &TextureOptions,
        counts: &mut TextureCounts,
    ) {
        let (w, h) = (options.width as usize, options.height as usize);
        for (c, texture) in textures.iter_mut().enumerate() {
            let dilated = dilate::dilate(
                &mut texture.values,
                &mut texture.texels,
                w,
                h,
                options.dilate,
            );
            // The rest: the mean of the baked texels, so mipmaps and filtering fade to a
            // neutral value.
            let baked: Vec<f64> = (0..texture.values.len())
                .filter(|&i| texture.texels[i].is_baked())
                .map(|i| texture.values[i] as f64)
                .collect();
            let background = if baked.is_empty() {
                1.0
            } else {
                (baked.iter().sum::<f64>() / baked.len() as f64) as f32
            };
            // Every channel has the same texels; the counts are the first one's.
            if c == 0 {
                counts.texels_dilated = dilated;
            }
            for (v, t) in texture.values.iter_mut().zip(&texture.texels) {
                match t {
                    Texel::Background => {
                        *v = background;
                        if c == 0 {
                            counts.texels_background += 1;
                        }
                    }
                    Texel::Inside if c == 0 => counts.texels_inside += 1,
                    Texel::Edge if c == 0 => counts.texels_edge += 1,
                    _ => {}
                }
            }
        }
    }

    /// Gives each shared texel the value `rule` makes of its own sample's and its further
    /// samples' values (`shared_values`, parallel to `shared`, which is in texel order).
    fn combine_shared<const C: usize>(
        &self,
        textures: &mut [Texture; C],
        shared_values: &[[f32; C]],
        rule: Overlap,
    ) {
        let mut k = 0;
        while k < self.shared.len() {
            let texel = self.shared[k].texel as usize;
            let end = k + self.shared[k..]
                .iter()
                .take_while(|s| s.texel as usize == texel)
                .count();
            for (c, t) in textures.iter_mut().enumerate() {
                let others = shared_values[k..end].iter().map(|v| v[c]);
                let own = t.values[texel];
                t.values[texel] = match rule {
                    Overlap::Open => others.fold(own, f32::max),
                    _ => {
                        let sum: f64 = others.map(f64::from).sum::<f64>() + f64::from(own);
                        (sum / (end - k + 1) as f64) as f32
                    }
                };
            }
            k = end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{Method, Range};

    use crate::testing::unit_square_with_uvs as square_with_uvs;

    #[test]
    fn a_lone_plane_bakes_fully_open_everywhere() {
        let bake = bake_texture(
            &square_with_uvs(),
            &BakeOptions::default(),
            &TextureOptions {
                width: 8,
                height: 8,
                dilate: 2,
                ..TextureOptions::default()
            },
            &|_, _| {},
        )
        .unwrap();
        assert!(bake.texture().values().iter().all(|&v| v == 1.0));
        // The square fills the texture exactly: every texel centre is inside.
        assert_eq!(bake.counts.texels_inside, 64);
        assert_eq!(bake.counts.texels_edge + bake.counts.texels_dilated, 0);
    }

    #[test]
    fn missing_uvs_and_bad_sizes_are_errors() {
        let mut m = square_with_uvs();
        let opts = TextureOptions::default();
        let none = &|_: u64, _: u64| {};
        m.corner_uvs = None;
        assert_eq!(
            bake_texture(&m, &BakeOptions::default(), &opts, none).unwrap_err(),
            TextureError::NoTextureCoordinates
        );
        let m = square_with_uvs();
        let bad = TextureOptions { width: 0, ..opts };
        assert_eq!(
            bake_texture(&m, &BakeOptions::default(), &bad, none).unwrap_err(),
            TextureError::InvalidSize(0, 1024)
        );
    }

    /// A floor (UV island on the left half) beside a wall (right half): the floor's texels
    /// equal free receivers placed by hand at their surface points, with the face normal.
    #[test]
    fn texels_equal_free_receivers_at_their_surface_points() {
        let m = floor_and_wall([[0.5, 1.0], [1.0, 1.0], [1.0, 0.0], [0.5, 0.0]]);
        let o = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default()
        }
        .with_method(Method::Brute);
        let tex = TextureOptions {
            width: 16,
            height: 8,
            dilate: 0,
            ..TextureOptions::default()
        };
        let bake = bake_texture(&m, &o, &tex, &|_, _| {}).unwrap();
        let t = bake.texture();
        // Floor texel (x, 4): surface point ((x + ½)/8, 1 − 4.5/8, 0).
        let e = Elements::from_mesh(&m);
        let points: Vec<[f64; 3]> = (0..8)
            .map(|x| [(x as f64 + 0.5) / 8.0, 1.0 - 4.5 / 8.0, 0.0])
            .collect();
        let r = e.receivers_at(&points, &[[0.0, 0.0, 1.0]; 8]);
        let (free, _) = bake::bake_receivers(&e, &r, &o, &|_, _| {}).unwrap();
        for x in 0..8 {
            let v = t.get(x, 4).unwrap();
            assert!(
                (v - free[x as usize]).abs() < 1e-6,
                "{x}: {v} vs {}",
                free[x as usize]
            );
        }
        // The wall occludes the floor (its four corner disks are a coarse stand-in for it, so
        // the exact profile along x is not a wall's; the sums are what is checked above).
        let row: Vec<f32> = (0..8).map(|x| t.get(x, 4).unwrap()).collect();
        assert!(row.iter().all(|&v| v < 1.0), "{row:?}");
    }

    /// A floor (z = 0, x, y ∈ [0, 1], its UV island the left half) and a wall (x = 1, facing
    /// −x, height 1), the wall's UVs given by `wall_uvs`.
    fn floor_and_wall(wall_uvs: [[f32; 2]; 4]) -> Mesh {
        let mut m = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 0.0, 1.0],
                [1.0, 1.0, 1.0],
                [1.0, 1.0, 0.0],
            ],
            [[0u32, 1, 2, 3], [4, 5, 6, 7]],
        );
        let floor = [[0.0, 1.0], [0.5, 1.0], [0.5, 0.0], [0.0, 0.0]];
        m.corner_uvs = Some([floor, wall_uvs].concat());
        m
    }

    #[test]
    fn a_bake_of_every_face_is_the_whole_bake_bit_for_bit() {
        let m = floor_and_wall([[0.5, 1.0], [1.0, 1.0], [1.0, 0.0], [0.5, 0.0]]);
        let tex = TextureOptions {
            width: 16,
            height: 8,
            dilate: 2,
            ..TextureOptions::default()
        };
        let none = &|_: u64, _: u64| {};
        for map in [TextureMap::Ao, TextureMap::BentNormals(NormalSpace::Object)] {
            let o = BakeOptions::default();
            let whole = bake_texture_map(&m, &o, &tex, map, none).unwrap();
            // Any order, repeats allowed.
            let all = bake_texture_of_faces(&m, &[1, 0, 1], &o, &tex, map, none).unwrap();
            assert_eq!(all.counts, whole.counts);
            for (a, b) in all.channels.iter().zip(&whole.channels) {
                assert_eq!(a.texels(), b.texels());
                assert_eq!(
                    crate::testing::bits(a.values()),
                    crate::testing::bits(b.values())
                );
            }
        }
    }

    /// The floor's texture alone, the wall's UVs on top of the floor's (so the whole layout
    /// overlaps): the wall still occludes the floor, as much as in the bake of both.
    #[test]
    fn a_bake_of_some_faces_is_occluded_by_all_of_them() {
        let o = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default()
        }
        .with_method(Method::Brute);
        let tex = TextureOptions {
            width: 16,
            height: 8,
            dilate: 0,
            ..TextureOptions::default()
        };
        let none = &|_: u64, _: u64| {};
        let apart = floor_and_wall([[0.5, 1.0], [1.0, 1.0], [1.0, 0.0], [0.5, 0.0]]);
        let whole = bake_texture(&apart, &o, &tex, none).unwrap();
        let stacked = floor_and_wall([[0.0, 1.0], [0.5, 1.0], [0.5, 0.0], [0.0, 0.0]]);
        let refuse = TextureOptions {
            layout: UvLayout {
                overlap: Overlap::Refuse,
                ..UvLayout::default()
            },
            ..tex
        };
        assert!(matches!(
            bake_texture(&stacked, &o, &refuse, none),
            Err(TextureError::OverlappingUvs { .. })
        ));
        let both = bake_texture(&stacked, &o, &tex, none).unwrap();
        assert!(matches!(
            both.warnings.as_slice(),
            [TextureWarning::SharedTexels {
                rule: Overlap::Mean,
                ..
            }]
        ));
        let floor = bake_texture_of_faces(&stacked, &[0], &o, &tex, TextureMap::Ao, none).unwrap();
        let t = floor.texture();
        assert_eq!(floor.counts.texels_inside, 64, "the left half");
        let mut inside = 0;
        for (i, texel) in t.texels().iter().enumerate() {
            if *texel == Texel::Inside {
                inside += 1;
                assert!(t.values()[i] < 1.0, "texel {i}: {}", t.values()[i]);
                assert_eq!(
                    t.values()[i].to_bits(),
                    whole.texture().values()[i].to_bits()
                );
            }
        }
        assert_eq!(inside, 64);
        // The floor alone is fully open.
        let alone = Mesh {
            corner_uvs: Some(stacked.corner_uvs.clone().unwrap()[..4].to_vec()),
            ..Mesh::from_polygons(stacked.positions[..4].to_vec(), [[0u32, 1, 2, 3]])
        };
        let open = bake_texture(&alone, &o, &tex, none).unwrap();
        assert!(open.texture().values().iter().all(|&v| v == 1.0));
    }

    /// The floor and the wall stacked on the same UVs, as two sets: each set's map is its own
    /// bake of faces, bit for bit, without the overlap of the one map over both; an overlap
    /// refused in the second set fails before the first is baked.
    #[test]
    fn texture_sets_bake_each_set_alone_and_check_every_set_first() {
        let m = floor_and_wall([[0.0, 1.0], [0.5, 1.0], [0.5, 0.0], [0.0, 0.0]]);
        let o = BakeOptions::default();
        let tex = TextureOptions {
            width: 16,
            height: 8,
            dilate: 2,
            layout: UvLayout {
                overlap: Overlap::Refuse,
                ..UvLayout::default()
            },
            ..TextureOptions::default()
        };
        let none = &|_: u64, _: u64| {};
        assert!(matches!(
            bake_texture(&m, &o, &tex, none),
            Err(TextureError::OverlappingUvs { .. })
        ));
        let sets = [
            FaceSet {
                faces: Some(&[0]),
                options: tex,
            },
            FaceSet {
                faces: Some(&[1]),
                options: tex,
            },
        ];
        use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
        let (calls, most_done, most_total) =
            (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
        let watch = |d: u64, n: u64| {
            calls.fetch_add(1, Relaxed);
            most_done.fetch_max(d, Relaxed);
            most_total.fetch_max(n, Relaxed);
        };
        // The work of each set alone.
        let work = |faces: &[u32]| {
            let total = AtomicU64::new(0);
            let count = |_: u64, n: u64| {
                total.fetch_max(n, Relaxed);
            };
            bake_texture_of_faces(&m, faces, &o, &tex, TextureMap::Ao, &count).unwrap();
            total.load(Relaxed)
        };
        let bakes = bake_texture_sets(&m, &sets, &o, TextureMap::Ao, &watch).unwrap();
        assert_eq!(bakes.len(), 2);
        for (b, set) in bakes.iter().zip(&sets) {
            let alone =
                bake_texture_of_faces(&m, set.faces.unwrap(), &o, &tex, TextureMap::Ao, none)
                    .unwrap();
            assert_eq!(b.counts, alone.counts);
            assert_eq!(b.counts.overlapping_texels, 0);
            assert!(b.warnings.is_empty());
            assert_eq!(
                crate::testing::bits(b.texture().values()),
                crate::testing::bits(alone.texture().values())
            );
        }
        // Progress runs over both sets' work, one after the other, to its end.
        let both_work = work(&[0]) + work(&[1]);
        assert!(both_work > work(&[0]));
        assert_eq!(most_total.load(Relaxed), both_work);
        assert_eq!(most_done.load(Relaxed), both_work);
        // A second set of both faces overlaps itself: refused before any ray.
        calls.store(0, Relaxed);
        let both = [
            sets[0],
            FaceSet {
                faces: Some(&[0, 1]),
                options: tex,
            },
        ];
        let e = bake_texture_sets(&m, &both, &o, TextureMap::Ao, &watch).unwrap_err();
        assert_eq!(e.set, 1);
        assert!(matches!(e.error, TextureError::OverlappingUvs { .. }));
        assert_eq!(calls.load(Relaxed), 0);
    }

    #[test]
    fn a_face_past_the_mesh_is_an_error() {
        let m = crate::testing::unit_square_with_uvs();
        let faces = m.face_count();
        let e = bake_texture_of_faces(
            &m,
            &[0, faces as u32],
            &BakeOptions::default(),
            &TextureOptions::default(),
            TextureMap::Ao,
            &|_, _| {},
        )
        .unwrap_err();
        assert_eq!(
            e,
            TextureError::FaceOutOfRange {
                face: faces as u32,
                faces
            }
        );
    }

    /// The square with its UVs moved one tile up and two right, as tiled layouts are.
    fn tiled_square() -> Mesh {
        let mut m = square_with_uvs();
        for uv in m.corner_uvs.as_mut().unwrap() {
            *uv = [uv[0] + 2.0, uv[1] + 1.0];
        }
        m
    }

    #[test]
    fn a_tiled_layout_bakes_under_repeat_and_mirrored_repeat_and_not_under_clamp() {
        let opts = TextureOptions {
            width: 8,
            height: 8,
            dilate: 0,
            ..TextureOptions::default()
        };
        let none = &|_: u64, _: u64| {};
        let bake_with = |wrap| {
            let layout = UvLayout {
                wrap,
                overlap: Overlap::Refuse,
            };
            let opts = TextureOptions { layout, ..opts };
            bake_texture(&tiled_square(), &BakeOptions::default(), &opts, none)
        };
        // Clamped, the tile lies outside [0, 1]² and covers no texel: never a blank success.
        assert!(matches!(
            bake_with([Wrap::ClampToEdge; 2]),
            Err(TextureError::NothingToBake { outside: 6, .. })
        ));
        assert_eq!(
            bake_with([Wrap::Repeat; 2]).unwrap().counts.texels_inside,
            64
        );
        assert_eq!(
            bake_with([Wrap::MirroredRepeat; 2])
                .unwrap()
                .counts
                .texels_inside,
            64
        );
        assert!(
            matches!(
                bake_with([Wrap::Repeat, Wrap::ClampToEdge]),
                Err(TextureError::NothingToBake { .. })
            ),
            "v in [1, 2] clamped"
        );
    }

    /// Two squares over the same UVs facing each other: the unit square facing up and, one
    /// unit above it, a half-size square facing down. Each shades the other, the small one
    /// (which sees the big one) more.
    fn stacked_squares() -> Mesh {
        let mut m = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.25, 0.25, 1.0],
                [0.75, 0.25, 1.0],
                [0.75, 0.75, 1.0],
                [0.25, 0.75, 1.0],
            ],
            [[0u32, 1, 2, 3], [4, 7, 6, 5]],
        );
        let uvs = square_with_uvs().corner_uvs.unwrap();
        let down = vec![uvs[0], uvs[3], uvs[2], uvs[1]];
        m.corner_uvs = Some([uvs, down].concat());
        m
    }

    #[test]
    fn shared_texels_follow_the_overlap_rule_and_refuse_is_an_error_found_before_baking() {
        let m = stacked_squares();
        let none = &|_: u64, _: u64| {};
        let bake = BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::default()
        }
        .with_method(Method::Brute);
        let with = |overlap| TextureOptions {
            width: 8,
            height: 8,
            dilate: 0,
            layout: UvLayout {
                overlap,
                ..UvLayout::default()
            },
            ..TextureOptions::default()
        };
        let refuse = with(Overlap::Refuse);
        let e = bake_texture(&m, &bake, &refuse, none).unwrap_err();
        assert!(
            matches!(e, TextureError::OverlappingUvs { texels } if texels > 0),
            "{e:?}"
        );
        assert_eq!(check_layout(&m, &refuse).unwrap_err(), e);
        let counts = check_layout(&m, &with(Overlap::Mean)).unwrap();
        assert!(counts.overlapping_texels > 0);

        let run = |o| bake_texture(&m, &bake, &with(o), none).unwrap();
        let (nearest, open, mean) = (
            run(Overlap::Nearest),
            run(Overlap::Open),
            run(Overlap::Mean),
        );
        assert_eq!(
            UvLayout::default().overlap,
            Overlap::Mean,
            "the default rule"
        );
        for b in [&nearest, &open, &mean] {
            assert_eq!(b.counts, counts.with_texels_of(&b.counts));
            assert!(matches!(
                b.warnings.as_slice(),
                [TextureWarning::SharedTexels { texels, .. }] if *texels == counts.overlapping_texels
            ));
        }
        // The big square comes first: the nearest rule keeps its value `n`; the mean `a` is
        // halfway to the small square's value `2a − n`, and the open rule takes the larger.
        let mut shared = 0;
        for i in 0..64 {
            let (n, o, a) = (
                nearest.texture().values()[i],
                open.texture().values()[i],
                mean.texture().values()[i],
            );
            if a != n {
                shared += 1;
                let other = 2.0 * a - n;
                assert!(
                    (o - n.max(other)).abs() < 1e-5,
                    "{i}: open {o} nearest {n} mean {a}"
                );
            } else {
                assert_eq!(o, n, "{i}");
            }
        }
        assert_eq!(shared, counts.overlapping_texels);
    }

    #[test]
    fn bilinear_sampling_hits_texel_centres_and_clamps_at_the_edges() {
        let t = Texture::from_values(2, 2, vec![0.0, 1.0, 0.5, 0.25]).unwrap();
        assert_eq!(t.sample_bilinear([0.25, 0.25]), 0.0);
        assert_eq!(t.sample_bilinear([0.75, 0.25]), 1.0);
        assert_eq!(t.sample_bilinear([0.25, 0.75]), 0.5);
        assert_eq!(t.sample_bilinear([0.5, 0.25]), 0.5);
        assert!((t.sample_bilinear([0.5, 0.5]) - 0.4375).abs() < 1e-7);
        // Clamp to edge outside the centres and outside [0, 1].
        assert_eq!(t.sample_bilinear([0.0, 0.0]), 0.0);
        assert_eq!(t.sample_bilinear([-3.0, 0.25]), 0.0);
        assert_eq!(t.sample_bilinear([7.0, 0.25]), 1.0);
        assert_eq!(t.sample_bilinear([f32::NAN, f32::INFINITY]), 0.5);
    }

    #[test]
    fn png_round_trips_at_8_and_16_bits() {
        let values: Vec<f32> = (0..12).map(|k| k as f32 / 11.0).collect();
        let t = Texture::from_values(4, 3, values.clone()).unwrap();
        for (depth, tol) in [
            (PngDepth::Eight, 0.5 / 255.0),
            (PngDepth::Sixteen, 0.5 / 65535.0),
        ] {
            let png = t.encode_png(depth);
            assert_eq!(&png[1..4], b"PNG");
            let back = Texture::decode_png(&png).unwrap();
            assert_eq!((back.width(), back.height()), (4, 3));
            for (a, b) in back.values().iter().zip(&values) {
                assert!((a - b).abs() <= tol + 1e-7, "{depth:?}: {a} vs {b}");
            }
        }
        assert!(Texture::decode_png(b"not a png").is_err());
    }

    #[cfg(feature = "exr")]
    #[test]
    fn exr_round_trips_every_value_bit_for_bit() {
        // Values no 16-bit PNG holds exactly, and a non-square size (rows must stay rows).
        let values: Vec<f32> = (0..5 * 3)
            .map(|i| (i as f32 * 0.0713).fract() + 1e-6)
            .collect();
        let t = Texture::from_values(5, 3, values.clone()).unwrap();
        let bytes = t.encode_exr();
        assert_eq!(
            &bytes[..4],
            &[0x76, 0x2f, 0x31, 0x01],
            "the OpenEXR magic number"
        );
        let back = Texture::decode_exr(&bytes).unwrap();
        assert_eq!((back.width(), back.height()), (5, 3));
        assert_eq!(
            crate::testing::bits(back.values()),
            crate::testing::bits(&values)
        );
        assert!(Texture::decode_exr(b"not an exr").is_err());
    }
}
