//! The texture side of `obscura bake` that is the command line's: the flags as the job's
//! texture request, and where each map's file goes (the maps themselves are the job's:
//! `obscura::job::Loaded::plan_maps` and `bake_maps`).

use crate::cli::{AoIntoArg, AtlasArg, BakeArgs};
use crate::failure::Failure;
use obscura::job::{AtlasPolicy, MapPlan, TextureRequest};
use obscura::output::OutputFormat;
use obscura::texture::Overlap;
use std::path::{Path, PathBuf};

/// The job's texture request of the flags (`None` without `--texture`).
pub(crate) fn request(args: &BakeArgs) -> Option<TextureRequest> {
    Some(TextureRequest {
        size: args.texture?,
        atlas: match args.atlas {
            AtlasArg::Auto => AtlasPolicy::Auto,
            AtlasArg::Keep => AtlasPolicy::Keep,
            AtlasArg::New => AtlasPolicy::New,
        },
        // --allow-overlap is the nearest surface's rule.
        overlap: args
            .overlap
            .or(args.allow_overlap.then_some(Overlap::Nearest)),
        wrap: args.wrap.map(crate::cli::WrapArg::wrap),
        dilate: args.dilate,
        texel_step: args.texel_step,
        texel_agree: args.texel_agree,
        into_orm: args.ao_into == AoIntoArg::Orm,
        gltf_output: args.output.as_deref().is_some_and(|o| {
            matches!(
                OutputFormat::from_path(o),
                Some(OutputFormat::Glb | OutputFormat::Gltf)
            )
        }),
        bent_normals_space: args.bent_normals_space,
    })
}

/// Each map's file: `path` for one map; with several, `path`'s stem, `_`, the set's name.
pub(crate) fn map_paths(path: Option<&Path>, plans: &[MapPlan]) -> Vec<PathBuf> {
    let Some(path) = path else {
        return Vec::new();
    };
    if let [_] = plans {
        return vec![path.to_path_buf()];
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let extension = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    plans
        .iter()
        .map(|p| {
            let name = p.set.as_ref().map_or("", |s| s.name.as_str());
            path.with_file_name(format!("{stem}_{name}{extension}"))
        })
        .collect()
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
