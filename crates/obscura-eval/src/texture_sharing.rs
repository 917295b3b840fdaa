//! `obscura-eval texture-sharing`: the coarse-to-fine texture bake
//! ([`obscura::texture::Refine`]) against tracing every texel, on meshes with their own UVs
//! (docs/texture-sharing.md).
//!
//! For every `.obj` of a folder that has texture coordinates, at `--texture` texels a side
//! with the command line's default bake (128 spiral rays, L/12; overlaps as the mean, no
//! dilation): a reference map tracing every texel with `--reference-rays` rays, then one map
//! per setting (every texel; the default; other steps, agreements and tolerances): its
//! seconds (the bake alone, in this process, fastest of `--runs`), the texels and rays it
//! traced, and its RMSE and largest |difference| over the baked texels against the
//! reference; and the seconds of the same bake per vertex, for the ratio.
//!
//! ```text
//! cargo run --release -p obscura-eval -- texture-sharing DIR [--texture 2048] [--reference-rays 1024]
//! ```

use crate::cli::TextureSharingArgs;
use crate::failure::Failure;
use crate::print::out;
use crate::shared::{load_named, obj_files};
use obscura::bake::compare::compare;
use obscura::bake::{self, BakeOptions, Preset, Range};
use obscura::texture::{self, Overlap, Refine, TextureBake, TextureOptions, UvLayout};
use std::time::Instant;

/// One setting of the table: its label, the refinement and the bake's tolerance.
struct Setting {
    label: &'static str,
    refine: Refine,
    tolerance: Option<f64>,
}

const SETTINGS: [Setting; 8] = [
    Setting {
        label: "every texel",
        refine: Refine::Every,
        tolerance: None,
    },
    Setting {
        label: "default (step 8, agree 0.03)",
        refine: Refine::Auto,
        tolerance: None,
    },
    Setting {
        label: "step 4",
        refine: Refine::Coarse {
            step: 4,
            agree: None,
        },
        tolerance: None,
    },
    Setting {
        label: "step 16",
        refine: Refine::Coarse {
            step: 16,
            agree: None,
        },
        tolerance: None,
    },
    Setting {
        label: "agree 0.015",
        refine: Refine::Coarse {
            step: 8,
            agree: Some(0.015),
        },
        tolerance: None,
    },
    Setting {
        label: "agree 0.06",
        refine: Refine::Coarse {
            step: 8,
            agree: Some(0.06),
        },
        tolerance: None,
    },
    Setting {
        label: "--tolerance 0.02",
        refine: Refine::Auto,
        tolerance: Some(0.02),
    },
    Setting {
        label: "--tolerance 0.01",
        refine: Refine::Auto,
        tolerance: Some(0.01),
    },
];

pub fn run(args: &TextureSharingArgs) -> Result<(), Failure> {
    let none = &|_: u64, _: u64| {};
    let fail = |e: String| Failure::runtime(e);
    out(&format!(
        "texture {t}×{t}, reference: every texel, {r} rays; seconds: the bake alone, fastest of {n}; \
         RMSE and max|d| over the baked texels against the reference",
        t = args.texture,
        r = args.reference_rays,
        n = args.runs
    ))?;
    out("| mesh | setting | seconds | ÷ per vertex | texels traced | of baked | rays (M) | RMSE | max abs |")?;
    out("|---|---|---:|---:|---:|---:|---:|---:|---:|")?;
    for path in obj_files(&args.meshes)? {
        let (name, mesh) = load_named(&path)?;
        if mesh.corner_uvs.is_none() {
            out(&format!("{name}: no texture coordinates, skipped"))?;
            continue;
        }
        let base = BakeOptions::from_preset(Preset::Default, Range::Relative(1.0 / 12.0));
        let fastest = |f: &dyn Fn() -> Result<f64, Failure>| -> Result<f64, Failure> {
            (0..args.runs.max(1)).try_fold(f64::INFINITY, |best, _| Ok(best.min(f()?)))
        };
        let vertex_s = fastest(&|| {
            let t = Instant::now();
            bake::bake(&mesh, &base).map_err(|e| fail(e.to_string()))?;
            Ok(t.elapsed().as_secs_f64())
        })?;
        let options = |refine| TextureOptions {
            width: args.texture,
            height: args.texture,
            dilate: 0,
            layout: UvLayout {
                overlap: Overlap::Mean,
                ..UvLayout::default()
            },
            refine,
        };
        let bake_map = |o: &BakeOptions, refine| -> Result<(TextureBake, f64), Failure> {
            let t = Instant::now();
            let b = texture::bake_texture(&mesh, o, &options(refine), none)
                .map_err(|e| fail(format!("{name}: {e}")))?;
            Ok((b, t.elapsed().as_secs_f64()))
        };
        let reference = bake_map(
            &base.with_tracer(|t| t.rays = args.reference_rays),
            Refine::Every,
        )?
        .0;
        let r = reference.texture();
        for s in &SETTINGS {
            let o = base.with_tracer(|t| t.tolerance = s.tolerance);
            let (b, first) = bake_map(&o, s.refine)?;
            let seconds = (1..args.runs.max(1)).try_fold(first, |best, _| {
                Ok::<_, Failure>(best.min(bake_map(&o, s.refine)?.1))
            })?;
            // Over the reference's baked texels.
            let (truth, candidate): (Vec<f32>, Vec<f32>) = (0..r.values().len())
                .filter(|&i| r.texels()[i].is_baked())
                .map(|i| (r.values()[i], b.texture().values()[i]))
                .unzip();
            let d = compare(&truth, &candidate).map_err(|e| fail(format!("{name}: {e}")))?;
            let baked = b.counts.texels_inside + b.counts.texels_edge;
            let traced = baked - b.counts.texels_interpolated;
            let rays = b.stats.rays.map_or(0, |r| r.rays_traced) as f64 / 1e6;
            out(&format!(
                "| {name} | {} | {seconds:.2} | {:.1} | {traced} | {:.1}% | {rays:.1} | {:.4} | {:.3} |",
                s.label,
                seconds / vertex_s,
                100.0 * traced as f64 / baked as f64,
                d.rmse,
                d.max_abs_error,
            ))?;
        }
        out(&format!(
            "| {name} | per vertex ({} vertices) | {vertex_s:.2} | 1.0 | | | | | |",
            mesh.positions.len()
        ))?;
    }
    Ok(())
}
