//! The texture maps of a job: the UV layout (the input's, or a new atlas for what has none),
//! one AO map per texture set of a glTF input (else one over the whole mesh), every check that
//! can refuse them before a ray is traced, their bakes after the vertices', and the extra maps
//! (bent normals, thickness) over the one map's layout. Where each map's file goes is the
//! front end's.

use super::run::Loaded;
use super::warning::Warning;
use super::{JobError, Watch};
use crate::bake::transfer::{Transfer, TransferCounts};
use crate::mesh::atlas::{self, AtlasOptions, AtlasStats};
use crate::mesh::gltf::{AtlasScope, GltfSource, TextureSet};
use crate::mesh::Mesh;
use crate::output;
use crate::texture::{
    self as tx, FaceSet, NormalSpace, Overlap, Refine, TextureBake, TextureError, TextureMap,
    TextureOptions, UvLayout, Wrap,
};

/// `--atlas`: when the mesh gets a new UV layout.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AtlasPolicy {
    /// The mesh's own UVs, or a new atlas for what has none (or unusable ones).
    #[default]
    Auto,
    /// Only the mesh's own UVs (none: refused).
    Keep,
    /// Always a new atlas.
    New,
}

/// `--texture`: one side for every map, or each map at its materials' own texture size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapSize {
    Side(u32),
    Match,
}

impl MapSize {
    /// The side of a `match` map whose materials reference no image (and of the UV atlas made
    /// for a `match` bake).
    pub const MATCH_DEFAULT: u32 = 1024;
    /// The largest side of a `match` map (that of `--texture SIZE`).
    pub const MATCH_MOST: u32 = 8192;

    /// The side given, or [`MapSize::MATCH_DEFAULT`] for `match`.
    pub fn side_or_default(self) -> u32 {
        match self {
            MapSize::Side(n) => n,
            MapSize::Match => Self::MATCH_DEFAULT,
        }
    }
}

/// The AO maps asked for, and how they meet the layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRequest {
    pub size: MapSize,
    pub atlas: AtlasPolicy,
    /// The rule for texels several surfaces share; `None`: the default (over a new atlas,
    /// nearest), and in a kept glTF scene overlapping primitives get a new atlas instead.
    pub overlap: Option<Overlap>,
    /// The sampler of an OBJ, PLY or STL input's texture (`None`: repeat); a glTF input's
    /// materials decide theirs.
    pub wrap: Option<Wrap>,
    /// Texels of dilation (`None`: the texture bake's default).
    pub dilate: Option<u32>,
    pub texel_step: Option<u32>,
    pub texel_agree: Option<f32>,
    /// The AO goes into the asset's own metallic-roughness images (`--ao-into orm`).
    pub into_orm: bool,
    /// The output is glTF (a glTF input is then rebuilt around the maps where it can be).
    pub gltf_output: bool,
    /// The space of the bent-normal map (with [`super::Products::bent_normals_map`]).
    pub bent_normals_space: NormalSpace,
}

impl TextureRequest {
    /// Maps of `size`, every other choice at `obscura bake --texture`'s default.
    pub fn new(size: MapSize) -> TextureRequest {
        TextureRequest {
            size,
            atlas: AtlasPolicy::Auto,
            overlap: None,
            wrap: None,
            dilate: None,
            texel_step: None,
            texel_agree: None,
            into_orm: false,
            gltf_output: false,
            bent_normals_space: NormalSpace::default(),
        }
    }

    /// The dilation, or the texture bake's default.
    pub fn dilate(&self) -> u32 {
        self.dilate.unwrap_or(TextureOptions::default().dilate)
    }
}

/// A new UV atlas.
#[derive(Clone, Copy, Debug)]
pub struct NewAtlas {
    pub stats: AtlasStats,
    /// Whether it was made for some primitives of a glTF scene that is kept
    /// ([`GltfSource::lay_out`]), rather than over the whole mesh.
    pub in_scene: bool,
}

/// One AO map: the whole mesh's layout, or a texture set's.
#[derive(Clone, Debug)]
pub struct MapPlan {
    /// `None`: one map over every face (inputs without glTF materials, an asset of one texture
    /// set, a new atlas over the whole mesh).
    pub set: Option<TextureSet>,
    pub options: TextureOptions,
}

impl MapPlan {
    /// The faces and options of its bake.
    pub fn face_set(&self) -> FaceSet<'_> {
        FaceSet {
            faces: self.set.as_ref().map(|s| s.faces.as_slice()),
            options: self.options,
        }
    }

    /// The map's name in messages: empty for the one map over the whole mesh.
    pub fn label(&self) -> String {
        self.set
            .as_ref()
            .map_or(String::new(), |s| format!(" (map {})", s.name))
    }
}

/// The maps planned over a loaded input.
#[derive(Clone, Debug, Default)]
pub struct Maps {
    /// The new UV atlas, if one was made.
    pub atlas: Option<NewAtlas>,
    pub plans: Vec<MapPlan>,
}

impl Maps {
    /// Whether the mesh was given a new atlas over all of it (not kept in a glTF scene).
    pub fn whole_atlas(&self) -> bool {
        self.atlas.is_some_and(|a| !a.in_scene)
    }

    /// The map baked over a new atlas of some primitives of a kept glTF scene, if any: the
    /// plan of the `atlas` texture set, or the one plan when all were laid out.
    pub fn scene_atlas_map(&self) -> Option<usize> {
        if !self.atlas.is_some_and(|a| a.in_scene) {
            return None;
        }
        match self.plans.as_slice() {
            [_] => Some(0),
            plans => plans
                .iter()
                .position(|p| p.set.as_ref().is_some_and(|s| s.new_atlas)),
        }
    }
}

/// The baked maps.
#[derive(Default)]
pub struct BakedMaps {
    /// One per plan, in order.
    pub maps: Vec<TextureBake>,
    /// How the texels found HIGH (a transfer bake).
    pub transfer: Option<TransferCounts>,
    /// The bent-normal map's (x, y, z) channels, over the one map's layout.
    pub bent: Option<TextureBake>,
    /// The thickness map, over the one map's layout.
    pub thickness: Option<TextureBake>,
}

impl Loaded {
    /// Lays out what needs UVs and plans the maps of the request's texture (none without one),
    /// then runs every check that can refuse them: all before a ray is traced. `watch` hears
    /// the atlas stage and the notes about the layout.
    pub fn plan_maps(&mut self, watch: &dyn Watch) -> Result<Maps, JobError> {
        let Some(t) = self.plan().request().products.texture else {
            return Ok(Maps::default());
        };
        let atlas = self.lay_out(&t, watch)?;
        let whole_atlas = atlas.is_some_and(|a| !a.in_scene);
        let source = self.gltf_source.as_ref().filter(|_| !whole_atlas);
        let plans = plan(&t, &self.name, &self.mesh, source, whole_atlas)?;
        let maps = Maps { atlas, plans };
        self.check_maps(&t, &maps)?;
        Ok(maps)
    }

    /// `--atlas`: a new UV layout when the mesh has none (`auto`) or always (`new`); `keep`
    /// refuses a mesh without UVs.
    fn lay_out(
        &mut self,
        t: &TextureRequest,
        watch: &dyn Watch,
    ) -> Result<Option<NewAtlas>, JobError> {
        let size = t.size.side_or_default();
        let input = self.name.clone();
        let bent_normals = self.plan().request().products.bent_normals;
        let (mesh, source) = (&mut self.mesh, self.gltf_source.as_mut());
        // A glTF scene that can be written back keeps its primitives' own UVs: only those
        // without usable ones (or, with --atlas new, all) are laid out, and the writer adds the
        // layout. With bent normals the glTF output is our one-node file, which holds one map:
        // the whole mesh gets the atlas then.
        let in_scene = source
            .filter(|s| output::gltf::check_preservable(s).is_ok())
            .filter(|_| !bent_normals);
        let scope = match t.atlas {
            AtlasPolicy::New => AtlasScope::All,
            _ => AtlasScope::Missing,
        };
        let which = in_scene
            .as_deref()
            .map(|s| instances_to_lay_out(t, &input, mesh, s, scope, watch));
        let needed = match (t.atlas, &which) {
            (AtlasPolicy::Keep, _) | (AtlasPolicy::Auto, None) => mesh.corner_uvs.is_none(),
            (AtlasPolicy::Auto, Some(which)) => which.contains(&true),
            (AtlasPolicy::New, _) => true,
        };
        if !needed {
            return Ok(None);
        }
        if t.atlas == AtlasPolicy::Keep {
            return Err(JobError::Input(format!(
                "{input}: {} (--atlas keep; --atlas auto makes one)",
                TextureError::NoTextureCoordinates
            )));
        }
        if t.into_orm {
            return Err(JobError::Input(format!(
                "{input}: --ao-into orm writes into the asset's own metallic-roughness images \
                 over its own UVs; it cannot be used with a new UV atlas (give the mesh UVs, or \
                 use --ao-into occlusion)"
            )));
        }
        // Charts padded by the dilation, but never by more than SIZE/256 (4 texels at 1024², at
        // least 1): the padding does not shrink with the charts, and 16 texels around each of
        // nefertiti's 458 charts left them 8.5 % of a 1024² texture (44 % on the bunny's 53), 4
        // texels 56 % (docs/atlas-transfer.md). Dilation only fills empty texels, so margins
        // that meet between charts never overwrite baked texels; 2 × SIZE/256 texels between
        // charts keep them apart in the mipmaps down to 128².
        let options = AtlasOptions {
            resolution: size,
            padding: t.dilate().min((size / 256).max(1)),
        };
        let failure = |e| JobError::Input(format!("{input}: --atlas: {e}"));
        watch.stage("atlas");
        let progress = |d, n| watch.progress(d, n);
        let made = match (in_scene, which) {
            (Some(source), Some(which)) => source
                .lay_out_instances(mesh, which, &options, &progress)
                .map_err(failure)?
                .map(|stats| NewAtlas {
                    stats,
                    in_scene: true,
                }),
            _ => {
                let (laid_out, stats) =
                    atlas::unwrap_with_progress(mesh, &options, &progress).map_err(failure)?;
                *mesh = laid_out;
                Some(NewAtlas {
                    stats,
                    in_scene: false,
                })
            }
        };
        watch.finished();
        Ok(made)
    }

    /// What would refuse the maps, found before a ray is traced: each map's layout (size, UVs,
    /// overlaps under `--overlap refuse`, a layout no texel lies on), several maps where one is
    /// written, and with the AO into the asset's ORM images of a kept glTF, extensions that
    /// cannot be kept and metallic-roughness images that cannot take it.
    fn check_maps(&self, t: &TextureRequest, maps: &Maps) -> Result<(), JobError> {
        let input = &self.name;
        let failure = |e: String| JobError::Input(format!("{input}: {e}"));
        let plans = &maps.plans;
        let sets: Vec<_> = plans.iter().map(MapPlan::face_set).collect();
        tx::check_texture_sets(&self.mesh, &sets).map_err(|e| {
            JobError::Input(format!("{input}{}: {}", plans[e.set].label(), e.error))
        })?;
        let products = &self.plan().request().products;
        // A glTF output keeps the scene unless the whole mesh got an atlas or bent normals
        // make it our one-node file.
        let kept = t.gltf_output && !maps.whole_atlas() && !products.bent_normals;
        if plans.len() > 1 {
            if products.bent_normals_map || products.thickness_map {
                return Err(failure(format!(
                    "--bent-normals-texture and --thickness-texture write one map, and this \
                     asset has {} texture sets (one AO map each); bake them per set is not \
                     supported yet",
                    plans.len()
                )));
            }
            if t.gltf_output && !kept {
                return Err(failure(format!(
                    "this asset has {} texture sets (one AO map each), and the glTF output is \
                     written as one node with one material (--bent-normals), which holds one \
                     map: leave out --bent-normals, or write the texture without a glTF output",
                    plans.len()
                )));
            }
        }
        if let (Some(source), true) = (self.gltf_source.as_ref().filter(|_| kept), t.into_orm) {
            output::gltf::check_preservable(source)
                .map_err(|e| failure(format!("--ao-into orm: {e}")))?;
            output::gltf::check_occlusion(source, output::gltf::AoInto::Orm).map_err(failure)?;
        }
        Ok(())
    }

    /// Bakes the planned maps over the mesh's UVs (all of them, or each set's faces') with the
    /// bake's options, from HIGH when the vertex bake had a transfer (then one map after
    /// another), then the extra maps over the one map's layout. `watch` hears each stage and
    /// the maps' warnings.
    pub fn bake_maps(
        &self,
        maps: &Maps,
        transfer: Option<&Transfer<'_>>,
        watch: &dyn Watch,
    ) -> Result<BakedMaps, JobError> {
        let mut out = BakedMaps::default();
        if maps.plans.is_empty() {
            return Ok(out);
        }
        (out.maps, out.transfer) = self.bake_ao_maps(&maps.plans, transfer, watch)?;
        for (bake, plan) in out.maps.iter().zip(&maps.plans) {
            tell_about(&self.name, bake, plan, watch);
        }
        if let [one] = maps.plans.as_slice() {
            let products = &self.plan().request().products;
            let space = products.texture.map(|t| t.bent_normals_space);
            if let (true, Some(space)) = (products.bent_normals_map, space) {
                let map = TextureMap::BentNormals(space);
                out.bent = Some(self.bake_extra(one, map, "bent-normal texture", watch)?);
            }
            if products.thickness_map {
                let map = TextureMap::Thickness;
                out.thickness = Some(self.bake_extra(one, map, "thickness texture", watch)?);
            }
        }
        Ok(out)
    }

    /// The AO maps: every set under one stage, or from HIGH one after another.
    fn bake_ao_maps(
        &self,
        plans: &[MapPlan],
        transfer: Option<&Transfer<'_>>,
        watch: &dyn Watch,
    ) -> Result<(Vec<TextureBake>, Option<TransferCounts>), JobError> {
        let (mesh, options) = (&self.mesh, self.plan().options());
        let progress = |d, n| watch.progress(d, n);
        let failure = |plan: &MapPlan, e| map_error(&self.name, plan, e);
        let mut bakes = Vec::with_capacity(plans.len());
        let mut counts: Option<TransferCounts> = None;
        match transfer {
            // Every map (one or one per set) checked before the bake began.
            None => {
                let sets: Vec<FaceSet<'_>> = plans.iter().map(MapPlan::face_set).collect();
                watch.stage("texture");
                bakes = self
                    .pool()
                    .install(|| {
                        tx::bake_checked_texture_sets(
                            mesh,
                            &sets,
                            options,
                            TextureMap::Ao,
                            &progress,
                        )
                    })
                    .map_err(|e| failure(&plans[e.set], e.error))?;
                watch.finished();
            }
            // From HIGH: one map after another.
            Some(t) => {
                for plan in plans {
                    let stage = plan
                        .set
                        .as_ref()
                        .map_or("texture".to_string(), |s| format!("texture {}", s.name));
                    watch.stage(&stage);
                    let s = plan.face_set();
                    let (bake, c) = self
                        .pool()
                        .install(|| {
                            tx::bake_texture_transfer_of_faces(
                                mesh, s.faces, t, options, &s.options, &progress,
                            )
                        })
                        .map_err(|e| failure(plan, e))?;
                    *counts.get_or_insert_with(Default::default) += c;
                    bakes.push(bake);
                    watch.finished();
                }
            }
        }
        Ok((bakes, counts))
    }

    /// One extra map (bent normals or thickness) over `plan`'s layout, as the stage `stage`.
    fn bake_extra(
        &self,
        plan: &MapPlan,
        map: TextureMap,
        stage: &'static str,
        watch: &dyn Watch,
    ) -> Result<TextureBake, JobError> {
        let (mesh, options) = (&self.mesh, self.plan().options());
        let progress = |d, n| watch.progress(d, n);
        watch.stage(stage);
        let b = self
            .pool()
            .install(|| tx::bake_texture_map(mesh, options, &plan.options, map, &progress))
            .map_err(|e| match e {
                TextureError::Bake(crate::bake::BakeError::Cancelled) => JobError::Cancelled,
                e => JobError::Input(format!("{}: {e}", self.name)),
            })?;
        watch.finished();
        Ok(b)
    }
}

/// A map's bake error: cancelled, or the input's (named with the map).
fn map_error(input: &str, plan: &MapPlan, e: TextureError) -> JobError {
    match e {
        TextureError::Bake(crate::bake::BakeError::Cancelled) => JobError::Cancelled,
        e => JobError::Input(format!("{input}{}: {e}", plan.label())),
    }
}

/// The warnings of a map's bake, and a note on the corners a clamped sampler leaves out.
fn tell_about(input: &str, bake: &TextureBake, plan: &MapPlan, watch: &dyn Watch) {
    let map = plan.label();
    for w in &bake.warnings {
        watch.warning(&Warning::Map {
            input: input.to_string(),
            map: map.clone(),
            warning: w.clone(),
        });
    }
    let corners = bake.counts.corners_outside_unit_square;
    if corners > 0 && plan.options.layout.wrap.contains(&Wrap::ClampToEdge) {
        watch.warning(&Warning::CornersOutsideClamped {
            input: input.to_string(),
            map,
            corners,
        });
    }
}

/// The instances of a kept glTF scene that the atlas lays out: all (`new`), or those whose own
/// UVs cannot hold their AO (no UVs, flat ones) and, unless an overlap rule is given, those
/// whose UVs share texels with other surfaces (tiled, reused or mirrored shells, a mesh placed
/// by several nodes), counted in a note.
fn instances_to_lay_out(
    t: &TextureRequest,
    input: &str,
    mesh: &Mesh,
    source: &GltfSource,
    scope: AtlasScope,
    watch: &dyn Watch,
) -> Vec<bool> {
    let mut which = source.instances_to_lay_out(mesh, scope);
    if t.atlas != AtlasPolicy::Auto || t.overlap.is_some() {
        return which;
    }
    let texels = tx::shared::instance_texels(mesh, source, t.size.side_or_default());
    let mut instances = 0;
    for (laid, t) in which.iter_mut().zip(&texels) {
        if !*laid && t.overlaps() {
            *laid = true;
            instances += 1;
        }
    }
    if instances > 0 {
        watch.warning(&Warning::OverlapLaidOut {
            input: input.to_string(),
            instances,
        });
    }
    which
}

/// How the one texture over the whole mesh meets the UV layout: a glTF input's materials decide
/// the wrap modes (an error when they disagree; a bake per texture set follows each set's own),
/// other inputs follow the request's wrap (default repeat), a new atlas is clamped; shared
/// texels by the request's rule (over a new atlas nearest by default: a texel on the border of
/// two charts' triangles takes the nearer).
fn layout(
    t: &TextureRequest,
    input: &str,
    source: Option<&GltfSource>,
    atlas: bool,
) -> Result<UvLayout, JobError> {
    let wrap = match source {
        _ if atlas => [Wrap::ClampToEdge; 2],
        Some(source) => source
            .texture_wrap()
            .map_err(|e| JobError::Input(format!("{input}: {e}")))?,
        None => [t.wrap.unwrap_or(Wrap::Repeat); 2],
    };
    let overlap = match t.overlap {
        Some(rule) => rule,
        None if atlas => Overlap::Nearest,
        None => Overlap::default(),
    };
    Ok(UvLayout { wrap, overlap })
}

/// The texture options of a map of `width × height` over `layout`.
fn options(t: &TextureRequest, (width, height): (u32, u32), layout: UvLayout) -> TextureOptions {
    TextureOptions {
        width,
        height,
        dilate: t.dilate(),
        layout,
        refine: Refine::of_settings(t.texel_step, t.texel_agree),
    }
}

/// The maps: one per texture set of a glTF input (`source`, `None` under a new atlas over the
/// whole mesh), else one over the whole mesh. Each set follows its own materials' sampler, and
/// every map the overlap rule.
fn plan(
    t: &TextureRequest,
    input: &str,
    mesh: &Mesh,
    source: Option<&GltfSource>,
    atlas: bool,
) -> Result<Vec<MapPlan>, JobError> {
    let side = |largest: Option<(u32, u32)>| match t.size {
        MapSize::Side(n) => (n, n),
        // At most the largest SIZE --texture takes, a side.
        MapSize::Match => largest.map_or(
            (MapSize::MATCH_DEFAULT, MapSize::MATCH_DEFAULT),
            |(w, h)| (w.min(MapSize::MATCH_MOST), h.min(MapSize::MATCH_MOST)),
        ),
    };
    let mut sets = source.map_or_else(Vec::new, |s| s.texture_sets(mesh));
    if sets.len() <= 1 {
        let set = sets.pop();
        let new_atlas = atlas || set.as_ref().is_some_and(|s| s.new_atlas);
        let largest = set.and_then(|s| s.largest_image);
        let layout = layout(t, input, source, new_atlas)?;
        return Ok(vec![MapPlan {
            set: None,
            options: options(t, side(largest), layout),
        }]);
    }
    // Every set's own wrap modes replace the layout's; the new atlas's shared texels follow a
    // new atlas's rule.
    let overlap = layout(t, input, None, atlas)?.overlap;
    let atlas_overlap = layout(t, input, None, true)?.overlap;
    Ok(sets
        .into_iter()
        .map(|set| {
            let layout = UvLayout {
                wrap: set.wrap,
                overlap: if set.new_atlas {
                    atlas_overlap
                } else {
                    overlap
                },
            };
            MapPlan {
                options: options(t, side(set.largest_image), layout),
                set: Some(set),
            }
        })
        .collect())
}
