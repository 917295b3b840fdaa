//! `obscura bake`: flags → library calls → files (textures in texture.rs).

use crate::cli::{BakeArgs, TextureFormat};
use crate::failure::Failure;
use crate::request;
use crate::summary::summarize;
use crate::texture::{map_paths, texture_path};
use obscura::job::{self, Loaded};
use obscura::mesh;
use obscura::output::{self, OutputError, OutputFormat, Transaction};
use obscura::report::{Report, TextureMapReport, TextureReport};
use obscura::texture::{PngDepth, TextureBake};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `obscura bake INPUT`: the checks that can refuse it, the load, the bake, the outputs (all
/// or nothing) and the report, in that order.
pub fn run(args: BakeArgs) -> Result<(), Failure> {
    let t_total = Instant::now();
    let gltf_output = args
        .output
        .as_deref()
        .and_then(output::gltf::Container::from_path);
    let gltf_input = gltf_input_without_wrap(&args)?;
    // A glTF output of a glTF input rebuilds the input (`preserve_gltf`) from this one load;
    // the source also gives a glTF input's texture spaces (the wrap modes a texture follows).
    let keep_gltf_source = gltf_output.is_some() || (args.texture.is_some() && gltf_input);
    let plan = request::plan(request::of_bake(&args, &args.input, keep_gltf_source))?;
    let texture_path = texture_path(&args)?;
    check_outputs(&args, texture_path.as_deref())?;
    let prep = prepare(&args, plan, gltf_input, texture_path.as_deref())?;
    let baked = bake_all(&args, &prep)?;
    let finished = Finished {
        args: &args,
        prep: &prep,
        baked: &baked,
    };
    let written = finished.write_outputs()?;
    let report = finished.report(&written, t_total);
    let mut outputs = written.outputs;
    if let Some(path) = &args.report {
        outputs
            .write_bytes(path, report.to_json().as_bytes())
            .map_err(output_failure)?;
    }
    outputs.commit();
    if !args.quiet {
        let maps: Vec<_> = baked
            .maps
            .maps
            .iter()
            .zip(prep.paths.iter().map(PathBuf::as_path))
            .collect();
        summarize(&args, &report, &maps);
    }
    Ok(())
}

/// INPUT as it is baked, with everything decided about it before the bake.
struct Prepared {
    /// The input read and oriented by the job (with HIGH).
    loaded: Loaded,
    gltf_input: bool,
    /// The `--texture` maps (none without --texture) and the new UV atlas, if one was made.
    maps: job::Maps,
    /// Each map's file.
    paths: Vec<PathBuf>,
}

/// Loads and orients INPUT (and HIGH) by `plan`, makes the atlas and plans the maps with the
/// job, which runs every check that can still refuse the bake: all before a ray is traced.
fn prepare(
    args: &BakeArgs,
    plan: job::Plan,
    gltf_input: bool,
    texture_path: Option<&Path>,
) -> Result<Prepared, Failure> {
    let mut loaded = plan.load().map_err(request::failure)?;
    request::print_warnings(loaded.warnings(), args.quiet);
    let maps = loaded
        .plan_maps(&request::BarWatch::new(args.quiet))
        .map_err(request::failure)?;
    let paths = map_paths(texture_path, &maps.plans);
    Ok(Prepared {
        loaded,
        gltf_input,
        maps,
        paths,
    })
}

/// Whether INPUT is glTF; such an input refuses --wrap (its materials' samplers decide).
fn gltf_input_without_wrap(args: &BakeArgs) -> Result<bool, Failure> {
    let gltf_input = matches!(
        mesh::Format::from_path(&args.input),
        Some(mesh::Format::Gltf | mesh::Format::Glb)
    );
    if args.wrap.is_some() && gltf_input {
        return Err(Failure::input(format!(
            "{}: --wrap sets the sampler of OBJ, PLY and STL inputs; a glTF input's texture \
             wraps as its materials' samplers say (leave --wrap out)",
            args.input.display()
        )));
    }
    Ok(gltf_input)
}

/// What the bake made, for the outputs and the report.
struct Baked<'h> {
    /// The job's per-vertex bake (and bent normals, thickness, the transfer from HIGH).
    job: job::Baked<'h>,
    /// The job's maps.
    maps: job::BakedMaps,
}

/// Bakes what the flags ask for: the job's per-vertex bake (AO, bent normals, thickness), then
/// its texture maps and the extra maps over the one map's layout.
fn bake_all<'h>(args: &BakeArgs, prep: &'h Prepared) -> Result<Baked<'h>, Failure> {
    let watch = request::BarWatch::new(args.quiet);
    let job = prep.loaded.bake(&watch).map_err(request::failure)?;
    let maps = prep
        .loaded
        .bake_maps(&prep.maps, job.transfer.as_ref(), &watch)
        .map_err(request::failure)?;
    Ok(Baked { job, maps })
}

/// The outputs written so far, not yet committed, and how long writing them took.
struct Written {
    outputs: Transaction,
    seconds: f64,
}

/// A finished bake with its flags and input: what the outputs and the report are made of.
#[derive(Clone, Copy)]
struct Finished<'a> {
    args: &'a BakeArgs,
    prep: &'a Prepared,
    baked: &'a Baked<'a>,
}

impl Finished<'_> {
    /// Writes every output but the report through one transaction: all or nothing, a failed
    /// write removes what this run already wrote.
    fn write_outputs(&self) -> Result<Written, Failure> {
        let Finished { args, prep, baked } = *self;
        let t = Instant::now();
        let values = &baked.job.result.accessibility;
        let mut outputs = Transaction::default();
        let pngs = write_texture_files(&mut outputs, args, &baked.maps.maps, &prep.paths)?;
        if let Some(path) = &args.output {
            let written = self.write_mesh_output(&pngs, path)?;
            outputs.record(path, written).map_err(output_failure)?;
        }
        if let Some(path) = &args.raw {
            outputs
                .write(path, |w| output::write_raw(w, values))
                .map_err(output_failure)?;
        }
        if let (Some(path), Some(b)) = (&args.bent_normals_texture, &baked.maps.bent) {
            let png = obscura::texture::Texture::encode_rgb_png(&b.channels)
                .ok_or_else(|| Failure::runtime("the bent-normal texture could not be encoded"))?;
            outputs.write_bytes(path, &png).map_err(output_failure)?;
        }
        if let (Some(path), Some(b)) = (&args.thickness_texture, &baked.maps.thickness) {
            let png = b.texture().encode_png(PngDepth::Eight);
            outputs.write_bytes(path, &png).map_err(output_failure)?;
        }
        if let (Some(path), Some(b)) = (&args.bent_normals, &baked.job.bent) {
            let flat: Vec<f32> = b.directions.iter().flatten().copied().collect();
            outputs
                .write(path, |w| output::write_raw(w, &flat))
                .map_err(output_failure)?;
        }
        if let (Some(path), Some(t)) = (&args.thickness, &baked.job.thickness) {
            outputs
                .write(path, |w| output::write_raw(w, &t.values))
                .map_err(output_failure)?;
        }
        // Nothing written, no write time.
        let seconds = if outputs.written().is_empty() {
            0.0
        } else {
            t.elapsed().as_secs_f64()
        };
        Ok(Written { outputs, seconds })
    }

    /// Writes `-o` (at `path`): a glTF input rebuilt around the AO where it can be, else the
    /// one-node glTF file or the mesh file, with the maps' PNGs (`pngs`) in a glTF output.
    /// Returns the write's outcome for the transaction to record.
    fn write_mesh_output(
        &self,
        pngs: &[Vec<u8>],
        path: &Path,
    ) -> Result<std::io::Result<()>, Failure> {
        let Finished { args, prep, baked } = *self;
        let (mesh, values) = (&prep.loaded.mesh, &baked.job.result.accessibility);
        // Each map into its materials (the one map into all of them), its image named after its
        // set when there are several.
        let packers: Vec<Box<output::gltf::PackIntoRed<'_>>> = baked
            .maps
            .maps
            .iter()
            .map(|b| {
                Box::new(move |mr: &[u8]| b.texture().pack_into_red(mr))
                    as Box<output::gltf::PackIntoRed<'_>>
            })
            .collect();
        let image_names: Vec<Option<String>> = prep
            .maps
            .plans
            .iter()
            .map(|p| p.set.as_ref().map(|s| format!("{}_ao", s.name)))
            .collect();
        let maps: Vec<output::gltf::OcclusionMap<'_>> = prep
            .maps
            .plans
            .iter()
            .enumerate()
            .map(|(k, plan)| output::gltf::OcclusionMap {
                pack_into_red: &*packers[k],
                png: &pngs[k],
                wrap: plan.options.layout.wrap,
                materials: plan.set.as_ref().map(|s| s.materials.as_slice()),
                name: image_names[k].as_deref(),
            })
            .collect();
        let gltf = matches!(
            OutputFormat::from_path(path),
            Some(OutputFormat::Glb | OutputFormat::Gltf)
        );
        let occlusion = (!maps.is_empty()).then(|| output::gltf::Occlusion {
            maps: &maps,
            into: match args.ao_into {
                crate::cli::AoIntoArg::Occlusion => output::gltf::AoInto::Occlusion,
                crate::cli::AoIntoArg::Orm => output::gltf::AoInto::Orm,
            },
            atlas: prep
                .maps
                .scene_atlas_map()
                .map(|map| output::gltf::NewAtlas { mesh, map }),
        });
        self.output_notes(path, gltf);
        let bent = &baked.job.bent;
        // The preserving writer keeps each node's own frame, and the bent normals are in the
        // baked (world) frame: with them, a glTF input is written as our one-node file.
        let preserved = if gltf && bent.is_none() && !prep.maps.whole_atlas() {
            let source = prep.loaded.gltf_source.as_ref();
            preserve_gltf(args, source, path, values, occlusion.as_ref())?
        } else {
            None
        };
        let extras = output::Extras {
            bent_normals: bent.as_ref().map(|b| b.directions.as_slice()),
        };
        Ok(if let Some(bytes) = preserved {
            output::write_atomic(path, |w| std::io::Write::write_all(w, &bytes))
        } else if gltf {
            self.write_single_node_gltf(pngs, path)
        } else if prep.maps.atlas.is_some() {
            output::write_mesh_file_with_uvs(path, mesh, values)
        } else {
            output::write_mesh_file_with(path, mesh, values, &extras)
        })
    }

    /// The notes on what `-o` (at `path`, `gltf` or not) cannot hold or keep: bent normals in
    /// OBJ or beside a new atlas, a glTF input's scene with bent normals or a new atlas.
    fn output_notes(&self, path: &Path, gltf: bool) {
        let Finished { args, prep, baked } = *self;
        let bent = baked.job.bent.is_some();
        let atlas = prep.maps.atlas.is_some();
        let bent_path = args.bent_normals.as_deref().unwrap_or(path);
        if bent && !gltf && OutputFormat::from_path(path) == Some(OutputFormat::Obj) {
            note(
                args,
                format!(
                    "{}: OBJ has no place for bent normals; they are in {} only",
                    path.display(),
                    bent_path.display()
                ),
            );
        }
        if gltf && bent && prep.gltf_input {
            note(
                args,
                format!(
                    "{}: with --bent-normals the glTF input is written as one node with one \
                     mesh (bent normals are in the baked frame, not each node's)",
                    path.display()
                ),
            );
        }
        if gltf && prep.maps.whole_atlas() && prep.loaded.gltf_source.is_some() {
            note(
                args,
                format!(
                    "{}: the input's glTF scene is not kept with a new UV atlas (--atlas); \
                     writing one node with one mesh and the atlas's TEXCOORD_0",
                    path.display()
                ),
            );
        }
        if bent && atlas && !gltf {
            note(
                args,
                format!(
                    "{}: with a new UV atlas the bent normals are in {} only",
                    path.display(),
                    bent_path.display()
                ),
            );
        }
    }

    /// `-o` as our one-node glTF file (the input not rebuilt, or not glTF): one material, so at
    /// most one AO map embedded.
    fn write_single_node_gltf(&self, pngs: &[Vec<u8>], path: &Path) -> std::io::Result<()> {
        let Finished { args, prep, baked } = *self;
        let textures = &baked.maps.maps;
        if textures.len() > 1 {
            note(
                args,
                format!(
                    "{}: one node with one material cannot hold {} AO maps; they are in \
                     their texture files only",
                    path.display(),
                    textures.len()
                ),
            );
        }
        // One map over the whole mesh: what the single-node writer can take.
        let (png, layout) = match (pngs, prep.maps.plans.as_slice()) {
            ([png], [plan]) => (Some(png.as_slice()), Some(plan.options.layout)),
            _ => (None, None),
        };
        let options = output::gltf::GltfOptions {
            occlusion_png: png,
            name: args.input.file_stem().and_then(|s| s.to_str()),
            bent_normals: baked.job.bent.as_ref().map(|b| b.directions.as_slice()),
            // The bake's wrap modes where the layout reaches past [0, 1]; otherwise the
            // clamped sampler of our files (both read the same texels there).
            occlusion_wrap: match (textures.as_slice(), layout) {
                ([b], Some(layout)) if b.counts.corners_outside_unit_square > 0 => layout.wrap,
                _ => [obscura::texture::Wrap::ClampToEdge; 2],
            },
        };
        let values = &baked.job.result.accessibility;
        output::gltf::write_file(path, &prep.loaded.mesh, values, &options)
    }

    /// The run's report: the job's (what was baked, how, in what time and memory), with the
    /// maps, the atlas and what was written (the report itself included).
    fn report(&self, written: &Written, t_total: Instant) -> Report {
        let Finished { args, prep, baked } = *self;
        let mut report = prep.loaded.report(&baked.job);
        report.seconds.write = written.seconds;
        report.seconds.total = t_total.elapsed().as_secs_f64();
        report.texture = texture_report(args, &baked.maps.maps, &prep.maps.plans, &prep.paths);
        report.atlas = prep.maps.atlas.map(|a| a.stats);
        if let Some(t) = &mut report.transfer {
            t.texels = baked.maps.transfer;
        }
        report.written = written
            .outputs
            .written()
            .iter()
            .chain(args.report.as_ref())
            .map(|p| p.display().to_string())
            .collect();
        report
    }
}

/// Writes each map's file in --texture-format, and returns the 8-bit PNGs that a glTF output
/// embeds whatever the file's format (docs/texture-formats.md).
fn write_texture_files(
    outputs: &mut Transaction,
    args: &BakeArgs,
    textures: &[TextureBake],
    paths: &[PathBuf],
) -> Result<Vec<Vec<u8>>, Failure> {
    let mut pngs = Vec::with_capacity(textures.len());
    for (bake, path) in textures.iter().zip(paths) {
        let bytes = bake.texture().encode_png(PngDepth::Eight);
        let file = match args.texture_format {
            TextureFormat::Png8 => None,
            TextureFormat::Png16 => Some(bake.texture().encode_png(PngDepth::Sixteen)),
            TextureFormat::Exr => Some(bake.texture().encode_exr()),
        };
        outputs
            .write_bytes(path, file.as_deref().unwrap_or(&bytes))
            .map_err(output_failure)?;
        pngs.push(bytes);
    }
    Ok(pngs)
}

/// The report of the `--texture` maps: their counts summed, and each map's own when there are
/// several.
fn texture_report(
    args: &BakeArgs,
    textures: &[TextureBake],
    plans: &[job::MapPlan],
    paths: &[PathBuf],
) -> Option<TextureReport> {
    let (first, path) = (textures.first()?, paths.first()?);
    let mut counts = obscura::texture::TextureCounts::default();
    for b in textures {
        counts += b.counts;
    }
    let maps = if textures.len() > 1 {
        textures
            .iter()
            .zip(plans.iter().zip(paths))
            .map(|(b, (p, path))| TextureMapReport {
                name: p.set.as_ref().map_or(String::new(), |s| s.name.clone()),
                materials: p.set.as_ref().map_or(Vec::new(), |s| s.materials.clone()),
                png: path.display().to_string(),
                width: b.texture().width(),
                height: b.texture().height(),
                counts: b.counts,
                pairs_evaluated: b.stats.traversal.pairs_evaluated,
                solve_seconds: b.stats.solve_seconds,
            })
            .collect()
    } else {
        Vec::new()
    };
    Some(TextureReport {
        png: path.display().to_string(),
        format: match args.texture_format {
            TextureFormat::Png8 => "png8",
            TextureFormat::Png16 => "png16",
            TextureFormat::Exr => "exr",
        },
        width: first.texture().width(),
        height: first.texture().height(),
        dilate: plans.first()?.options.dilate,
        counts,
        pairs_evaluated: textures
            .iter()
            .map(|b| b.stats.traversal.pairs_evaluated)
            .sum(),
        solve_seconds: textures.iter().map(|b| b.stats.solve_seconds).sum(),
        maps,
    })
}

/// An output error as a failure: bad paths are the user's (exit 2), failed writes are not.
pub(crate) fn output_failure(e: OutputError) -> Failure {
    if e.is_usage() {
        Failure::input(e.to_string())
    } else {
        Failure::runtime(e.to_string())
    }
}

/// For a glTF input written as glTF: the input rebuilt around the AO, its nodes, meshes,
/// materials and attributes kept (see `obscura::output::gltf::encode_preserving`). `None`,
/// with a warning on stderr, when the input is glTF but cannot be rebuilt (the caller then
/// writes the single-node file); `None` silently for other inputs.
fn preserve_gltf(
    args: &BakeArgs,
    source: Option<&mesh::gltf::GltfSource>,
    path: &Path,
    values: &[f32],
    occlusion: Option<&output::gltf::Occlusion<'_>>,
) -> Result<Option<Vec<u8>>, Failure> {
    let Some(format) = mesh::Format::from_path(&args.input) else {
        return Ok(None);
    };
    if !matches!(format, mesh::Format::Gltf | mesh::Format::Glb) {
        return Ok(None);
    }
    let Some(container) = output::gltf::Container::from_path(path) else {
        return Ok(None);
    };
    let rebuilt = match source {
        Some(source) => output::gltf::encode_preserving_with(source, values, container, occlusion),
        // `run` keeps the source of every glTF input written as glTF.
        None => Err("the input's glTF source was not kept".to_string()),
    };
    // --ao-into orm asks for the asset's own images: not doing it is a failure, not a
    // fallback.
    if let (Err(why), Some(o)) = (&rebuilt, occlusion) {
        if o.into == output::gltf::AoInto::Orm {
            return Err(Failure::input(format!("{}: {why}", args.input.display())));
        }
    }
    Ok(match rebuilt {
        Ok(preserved) => {
            if !args.quiet {
                for note in &preserved.notes {
                    eprintln!("obscura: note: {}: {note}", path.display());
                }
            }
            Some(preserved.bytes)
        }
        Err(why) => {
            if !args.quiet {
                eprintln!(
                    "obscura: warning: {}: the input's glTF scene is not preserved ({why}); \
                     writing one node with one mesh instead, with the same AO (to keep the \
                     scene, mend what is named in {}, or write the AO alone with --raw or a \
                     .ply/.obj -o)",
                    path.display(),
                    args.input.display()
                );
            }
            None
        }
    })
}

/// Output paths must have a known extension, must not be the input, must differ, and each
/// folder must exist and be writable: checked before the mesh is loaded.
fn check_outputs(args: &BakeArgs, texture: Option<&Path>) -> Result<(), Failure> {
    if let Some(o) = &args.output {
        // A folder first: `-o outdir/` is a folder, not an unknown extension.
        output::check_destination(o).map_err(output_failure)?;
        match OutputFormat::from_path(o) {
            Some(
                OutputFormat::Ply | OutputFormat::Obj | OutputFormat::Glb | OutputFormat::Gltf,
            ) => {}
            _ => {
                return Err(Failure::input(format!(
                    "{}: unknown output extension (expected .ply, .obj, .glb or .gltf; use \
                     --raw for .f32)",
                    o.display()
                )))
            }
        }
    }
    for t in args
        .bent_normals_texture
        .as_deref()
        .into_iter()
        .chain(args.thickness_texture.as_deref())
    {
        if !crate::failure::has_extension(t, "png") {
            return Err(Failure::input(format!(
                "{}: the texture is written as PNG; give it the extension .png",
                t.display()
            )));
        }
    }
    if let Some(t) = texture {
        let want = args.texture_format.extension();
        if !crate::failure::has_extension(t, want) {
            let (format, name) = match args.texture_format {
                TextureFormat::Png8 => ("png8", "PNG"),
                TextureFormat::Png16 => ("png16", "PNG"),
                TextureFormat::Exr => ("exr", "OpenEXR"),
            };
            return Err(Failure::input(format!(
                "{}: the texture is written as {name} (--texture-format {format}); give it \
                 the extension .{want}",
                t.display()
            )));
        }
    }
    let outputs = [
        &args.output,
        &args.raw,
        &args.report,
        &args.bent_normals,
        &args.thickness,
        &args.bent_normals_texture,
        &args.thickness_texture,
    ];
    let outputs: Vec<&Path> = outputs
        .into_iter()
        .filter_map(|p| p.as_deref())
        .chain(texture)
        .collect();
    if outputs.is_empty() {
        // Refused before the mesh is read: a bake whose result goes nowhere is a mistake, and
        // finding it out after the whole bake wastes the bake.
        return Err(Failure::input(format!(
            "{}: no output requested, nothing baked: give -o FILE (.ply, .obj, .glb or \
             .gltf), --raw FILE.f32 or --report FILE.json",
            args.input.display()
        )));
    }
    Transaction::begin(&args.input, &outputs).map_err(output_failure)?;
    if let Some(high) = &args.from {
        // HIGH is an input too: never overwritten.
        Transaction::begin(high, &outputs).map_err(output_failure)?;
    }
    Ok(())
}

/// A note on stderr unless --quiet.
fn note(args: &BakeArgs, line: String) {
    if !args.quiet {
        eprintln!("obscura: note: {line}");
    }
}

pub fn thread_pool(threads: Option<u32>) -> Result<rayon::ThreadPool, Failure> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n as usize);
    }
    b.build()
        .map_err(|e| Failure::runtime(format!("cannot start threads: {e}")))
}
