//! The texture side of `obscura bake`: the UV layout and its atlas, the `--texture` bake and
//! the extra maps (bent normals, thickness) over it, and where their PNGs go.

use crate::cli::{AtlasArg, BakeArgs};
use crate::failure::Failure;
use crate::progress::Bar;
use obscura::bake::transfer::{self, Transfer};
use obscura::bake::BakeOptions;
use obscura::mesh;
use obscura::mesh::atlas::{self, AtlasOptions, AtlasStats};
use obscura::output;
use obscura::texture::{PngDepth, TextureError, TextureOptions};
use std::path::PathBuf;

/// How the one texture over the whole mesh meets the UV layout: a glTF input's materials
/// decide the wrap modes (an error when they disagree; a bake per texture set follows each
/// set's own), other inputs follow --wrap (default repeat), a new atlas is clamped; shared texels per --overlap (--allow-overlap: nearest; over a new atlas the
/// default is nearest: a texel on the border of two charts' triangles takes the nearer).
fn texture_layout(
    args: &BakeArgs,
    source: Option<&mesh::gltf::GltfSource>,
    atlas: bool,
) -> Result<obscura::texture::UvLayout, Failure> {
    use obscura::texture::{Overlap, Wrap};
    let wrap = match (args.texture, source) {
        _ if atlas => [Wrap::ClampToEdge; 2],
        (Some(_), Some(source)) => source
            .texture_wrap()
            .map_err(|e| Failure::input(format!("{}: {e}", args.input.display())))?,
        _ => [args.wrap.unwrap_or_default().wrap(); 2],
    };
    let overlap = match args.overlap {
        Some(rule) => rule,
        None if args.allow_overlap || atlas => Overlap::Nearest,
        None => Overlap::default(),
    };
    Ok(obscura::texture::UvLayout { wrap, overlap })
}

/// `--dilate`, or the texture bake's default.
pub(crate) fn dilate(args: &BakeArgs) -> u32 {
    args.dilate.unwrap_or(TextureOptions::default().dilate)
}

/// The texture options of a `--texture` bake of `width × height` over `layout`.
pub(crate) fn texture_options(
    args: &BakeArgs,
    (width, height): (u32, u32),
    layout: obscura::texture::UvLayout,
) -> TextureOptions {
    TextureOptions {
        width,
        height,
        dilate: dilate(args),
        layout,
        refine: obscura::texture::Refine::of_settings(args.texel_step, args.texel_agree),
    }
}

/// One AO map of a `--texture` bake: the whole mesh's layout, or a texture set's.
pub(crate) struct MapPlan {
    /// `None`: one map over every face (inputs without glTF materials, an asset of one
    /// texture set, a new atlas).
    pub(crate) set: Option<mesh::gltf::TextureSet>,
    pub(crate) options: TextureOptions,
    /// Its file.
    pub(crate) path: PathBuf,
}

impl MapPlan {
    /// The faces and options of its bake.
    pub(crate) fn face_set(&self) -> obscura::texture::FaceSet<'_> {
        obscura::texture::FaceSet {
            faces: self.set.as_ref().map(|s| s.faces.as_slice()),
            options: self.options,
        }
    }

    /// The map's name in messages: empty for the one map over the whole mesh.
    pub(crate) fn label(&self) -> String {
        self.set
            .as_ref()
            .map_or(String::new(), |s| format!(" (map {})", s.name))
    }
}

/// The maps of a `--texture` bake written to `path` (see [`texture_path`]): one per texture
/// set of a glTF input (`source`, `None` under a new `atlas`), else one over the whole mesh
/// (laid out by [`texture_layout`]). Each set follows its own materials' sampler, and every
/// map the --overlap rule. With several maps each file is `path`'s stem, `_`, the set's name.
pub(crate) fn plan_maps(
    args: &BakeArgs,
    mesh: &obscura::mesh::Mesh,
    source: Option<&mesh::gltf::GltfSource>,
    atlas: bool,
    path: &std::path::Path,
) -> Result<Vec<MapPlan>, Failure> {
    let Some(size) = args.texture else {
        return Ok(Vec::new());
    };
    let side = |largest: Option<(u32, u32)>| match size {
        crate::cli::TextureSize::Side(n) => (n, n),
        // At most the largest SIZE --texture takes, a side.
        crate::cli::TextureSize::Match => largest.map_or(
            (
                crate::cli::TextureSize::MATCH_DEFAULT,
                crate::cli::TextureSize::MATCH_DEFAULT,
            ),
            |(w, h)| {
                let most = crate::cli::TextureSize::MATCH_MOST;
                (w.min(most), h.min(most))
            },
        ),
    };
    let mut sets = source.map_or_else(Vec::new, |s| s.texture_sets(mesh));
    if sets.len() <= 1 {
        let set = sets.pop();
        let new_atlas = atlas || set.as_ref().is_some_and(|s| s.new_atlas);
        let largest = set.and_then(|s| s.largest_image);
        let layout = texture_layout(args, source, new_atlas)?;
        return Ok(vec![MapPlan {
            set: None,
            options: texture_options(args, side(largest), layout),
            path: path.to_path_buf(),
        }]);
    }
    // Every set's own wrap modes replace the layout's; the new atlas's shared texels follow
    // a new atlas's rule.
    let layout = texture_layout(args, None, atlas)?;
    let atlas_overlap = texture_layout(args, None, true)?.overlap;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let extension = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    Ok(sets
        .into_iter()
        .map(|set| {
            let layout = obscura::texture::UvLayout {
                wrap: set.wrap,
                overlap: if set.new_atlas {
                    atlas_overlap
                } else {
                    layout.overlap
                },
            };
            MapPlan {
                options: texture_options(args, side(set.largest_image), layout),
                path: path.with_file_name(format!("{stem}_{}{extension}", set.name)),
                set: Some(set),
            }
        })
        .collect())
}

/// Bakes the `--texture` maps over the mesh's UVs (all of them, or each set's faces') with the
/// bake's own options: several sets by the library's per-set bake under one bar, from HIGH
/// when `transfer` is given (then one map after another), with how the texels found HIGH.
pub(crate) fn bake_textures(
    mesh: &obscura::mesh::Mesh,
    options: &BakeOptions,
    plans: &[MapPlan],
    args: &BakeArgs,
    transfer: Option<&Transfer<'_>>,
    pool: &rayon::ThreadPool,
) -> Result<
    (
        Vec<obscura::texture::TextureBake>,
        Option<transfer::TransferCounts>,
    ),
    Failure,
> {
    use obscura::texture as tx;
    let failure = |plan: &MapPlan, e: TextureError| {
        Failure::input(format!("{}{}: {e}", args.input.display(), plan.label()))
    };
    if plans.is_empty() {
        return Ok((Vec::new(), None));
    }
    let mut bakes = Vec::with_capacity(plans.len());
    let mut counts: Option<transfer::TransferCounts> = None;
    match transfer {
        // One map, checked before the bake began.
        None if plans.len() == 1 => {
            let set = plans[0].face_set();
            bakes.push(
                Bar::run("texture", args.quiet, pool, |progress| {
                    tx::bake_face_set(mesh, &set, options, tx::TextureMap::Ao, progress)
                })
                .map_err(|e| failure(&plans[0], e))?,
            );
        }
        // Every set checked before the bake began.
        None => {
            let sets: Vec<tx::FaceSet<'_>> = plans.iter().map(MapPlan::face_set).collect();
            bakes = Bar::run("texture", args.quiet, pool, |progress| {
                tx::bake_checked_texture_sets(mesh, &sets, options, tx::TextureMap::Ao, progress)
            })
            .map_err(|e| failure(&plans[e.set], e.error))?;
        }
        // From HIGH: one map after another.
        Some(t) => {
            for plan in plans {
                let bar = match &plan.set {
                    Some(s) => format!("texture {}", s.name),
                    None => "texture".to_string(),
                };
                let (bake, c) = Bar::run(&bar, args.quiet, pool, |progress| {
                    let s = plan.face_set();
                    tx::bake_texture_transfer_of_faces(
                        mesh, s.faces, t, options, &s.options, progress,
                    )
                })
                .map_err(|e| failure(plan, e))?;
                *counts.get_or_insert_with(Default::default) += c;
                bakes.push(bake);
            }
        }
    }
    for (bake, plan) in bakes.iter().zip(plans) {
        tell_about(bake, plan, args);
    }
    Ok((bakes, counts))
}

/// The warnings of a map's bake, and a note on the corners a clamped sampler leaves out.
fn tell_about(bake: &obscura::texture::TextureBake, plan: &MapPlan, args: &BakeArgs) {
    let label = plan.label();
    let outside = bake.counts.corners_outside_unit_square;
    let clamped = plan
        .options
        .layout
        .wrap
        .contains(&obscura::texture::Wrap::ClampToEdge);
    if !args.quiet {
        for w in &bake.warnings {
            eprintln!("obscura: warning: {}{label}: {w}", args.input.display());
        }
    }
    if outside > 0 && clamped && !args.quiet {
        eprintln!(
            "obscura: note: {}{label}: {outside} triangle corners have texture coordinates outside \
             [0, 1]; the parts of the layout outside the texture are not baked (its edge texels \
             stand in there; --wrap repeat bakes a tiled layout of an OBJ, PLY or STL input)",
            args.input.display()
        );
    }
}

/// `--atlas`: a new UV layout for the texture when the mesh has none (`auto`) or always
/// (`new`); `keep` refuses a mesh without UVs. Returns what was made, if anything.
pub(crate) fn atlas_for_texture(
    args: &BakeArgs,
    mesh: &mut obscura::mesh::Mesh,
    source: Option<&mut mesh::gltf::GltfSource>,
) -> Result<Option<NewAtlas>, Failure> {
    let Some(size) = args.texture.map(crate::cli::TextureSize::side_or_default) else {
        return Ok(None);
    };
    // A glTF scene that can be written back keeps its primitives' own UVs: only those without
    // usable ones (or, with --atlas new, all) are laid out, and the writer adds the layout.
    // With --bent-normals the glTF output is our one-node file, which holds one map: the
    // whole mesh gets the atlas then.
    let in_scene = source
        .filter(|s| output::gltf::check_preservable(s).is_ok())
        .filter(|_| args.bent_normals.is_none());
    let scope = match args.atlas {
        AtlasArg::New => mesh::gltf::AtlasScope::All,
        _ => mesh::gltf::AtlasScope::Missing,
    };
    let which = in_scene
        .as_deref()
        .map(|s| scene_instances_to_lay_out(args, mesh, s, scope, size));
    let needed = match (args.atlas, &which) {
        (AtlasArg::Keep, _) | (AtlasArg::Auto, None) => mesh.corner_uvs.is_none(),
        (AtlasArg::Auto, Some(which)) => which.contains(&true),
        (AtlasArg::New, _) => true,
    };
    if !needed {
        return Ok(None);
    }
    if args.atlas == AtlasArg::Keep {
        return Err(Failure::input(format!(
            "{}: {} (--atlas keep; --atlas auto makes one)",
            args.input.display(),
            TextureError::NoTextureCoordinates
        )));
    }
    if args.ao_into == crate::cli::AoIntoArg::Orm {
        return Err(Failure::input(format!(
            "{}: --ao-into orm writes into the asset's own metallic-roughness images over its \
             own UVs; it cannot be used with a new UV atlas (give the mesh UVs, or use \
             --ao-into occlusion)",
            args.input.display()
        )));
    }
    // Charts padded by the dilation, but never by more than SIZE/256 (4 texels at 1024², at
    // least 1): the padding does not shrink with the charts, and 16 texels around each of
    // nefertiti's 458 charts left them 8.5 % of a 1024² texture (44 % on the bunny's 53), 4
    // texels 56 % (docs/atlas-transfer.md). Dilation only fills empty texels, so margins that
    // meet between charts never overwrite baked texels; 2 × SIZE/256 texels between charts
    // keep them apart in the mipmaps down to 128².
    let options = AtlasOptions {
        resolution: size,
        padding: dilate(args).min((size / 256).max(1)),
    };
    let failure = |e| Failure::input(format!("{}: --atlas: {e}", args.input.display()));
    let bar = Bar::new("atlas", args.quiet);
    let progress = |d, n| bar.update(d, n);
    let made = match (in_scene, which) {
        (Some(source), Some(which)) => {
            let stats = source
                .lay_out_instances(mesh, which, &options, &progress)
                .map_err(failure)?;
            stats.map(|stats| NewAtlas {
                stats,
                in_scene: true,
            })
        }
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
    bar.finish();
    Ok(made)
}

/// The instances of a kept glTF scene that `--atlas` lays out: all (`new`), or those whose
/// own UVs cannot hold their AO (no UVs, flat ones) and, unless an `--overlap` rule is given,
/// those whose UVs share texels with other surfaces (tiled, reused or mirrored shells, a mesh
/// placed by several nodes), each named in a note.
fn scene_instances_to_lay_out(
    args: &BakeArgs,
    mesh: &obscura::mesh::Mesh,
    source: &mesh::gltf::GltfSource,
    scope: mesh::gltf::AtlasScope,
    size: u32,
) -> Vec<bool> {
    let mut which = source.instances_to_lay_out(mesh, scope);
    if args.atlas != AtlasArg::Auto || args.overlap.is_some() || args.allow_overlap {
        return which;
    }
    let texels = obscura::texture::shared::instance_texels(mesh, source, size);
    let mut overlapping = 0;
    for (laid, t) in which.iter_mut().zip(&texels) {
        if !*laid && t.overlaps() {
            *laid = true;
            overlapping += 1;
        }
    }
    if overlapping > 0 && !args.quiet {
        eprintln!(
            "obscura: note: {}: the UVs of {overlapping} primitive instances share texels \
             with other surfaces (tiled, reused or mirrored shells, or one mesh placed by \
             several nodes), so one map could hold only a mean there; they get a new UV \
             atlas, each surface its own AO (--overlap mean keeps their UVs)",
            args.input.display()
        );
    }
    which
}

/// A new UV atlas (`--atlas`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NewAtlas {
    pub(crate) stats: AtlasStats,
    /// Whether it was made for some primitives of a glTF scene that is kept
    /// ([`mesh::gltf::GltfSource::lay_out`]), rather than over the whole mesh.
    pub(crate) in_scene: bool,
}

/// The PNGs of --bent-normals-texture and --thickness-texture.
#[derive(Default)]
pub(crate) struct ExtraTextures {
    pub(crate) bent: Option<Vec<u8>>,
    pub(crate) thickness: Option<Vec<u8>>,
}

/// Bakes --bent-normals-texture and --thickness-texture over the --texture layout.
pub(crate) fn bake_extra_textures(
    mesh: &obscura::mesh::Mesh,
    options: &BakeOptions,
    texture_options: &TextureOptions,
    args: &BakeArgs,
    pool: &rayon::ThreadPool,
) -> Result<ExtraTextures, Failure> {
    use obscura::texture::TextureMap;
    let mut out = ExtraTextures::default();
    let failure = |e: TextureError| Failure::input(format!("{}: {e}", args.input.display()));
    let maps = [
        (
            args.bent_normals_texture.is_some(),
            "bent-normal texture",
            TextureMap::BentNormals(args.bent_normals_space),
            &mut out.bent,
        ),
        (
            args.thickness_texture.is_some(),
            "thickness texture",
            TextureMap::Thickness,
            &mut out.thickness,
        ),
    ];
    for (wanted, name, map, png) in maps {
        if !wanted {
            continue;
        }
        let b = Bar::run(name, args.quiet, pool, |progress| {
            obscura::texture::bake_texture_map(mesh, options, texture_options, map, progress)
        })
        .map_err(failure)?;
        *png = Some(match map {
            TextureMap::BentNormals(_) => obscura::texture::Texture::encode_rgb_png(&b.channels)
                .ok_or_else(|| Failure::runtime("the bent-normal texture could not be encoded"))?,
            _ => b.texture().encode_png(PngDepth::Eight),
        });
    }
    Ok(out)
}

/// Where `--texture` writes its PNG: `--texture-out`, else `<-o's stem>_ao.png` beside -o.
pub(crate) fn texture_path(args: &BakeArgs) -> Result<Option<PathBuf>, Failure> {
    if args.texture.is_none() {
        return Ok(None);
    }
    if let Some(p) = &args.texture_out {
        return Ok(Some(p.clone()));
    }
    let stem = args
        .output
        .as_ref()
        .and_then(|o| o.file_stem().map(|s| (o, s.to_string_lossy().into_owned())));
    match stem {
        Some((o, stem)) => Ok(Some(
            o.with_file_name(format!("{stem}_ao.{}", args.texture_format.extension())),
        )),
        None => Err(Failure::input(
            "--texture needs --texture-out FILE or -o (the texture is then written beside it)",
        )),
    }
}
