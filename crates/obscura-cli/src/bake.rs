//! `obscura bake` and `obscura compare`: flags → library calls → files.

use crate::cli::{BakeArgs, CompareArgs};
use crate::progress::Bar;
use crate::{out, Failure};
use obscura::mesh::{self, LoadOptions};
use obscura::output::report::{Report, Seconds};
use obscura::output::{self, OutputFormat};
use obscura::solver::{self, BakeError, BakeOptions, Grouping};
use obscura::texture::{PngDepth, TextureError, TextureOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn run(args: BakeArgs) -> Result<(), Failure> {
    let t_total = Instant::now();
    check_outputs(&args)?;
    let texture_path = texture_path(&args)?;
    let pool = thread_pool(args.threads)?;

    let t = Instant::now();
    let load_options = LoadOptions {
        max_vertices: args.max_elements,
        ..LoadOptions::default()
    };
    // A glTF output of a glTF input rebuilds the input (`preserve_gltf`) from this one load.
    let gltf_output = args
        .output
        .as_deref()
        .and_then(output::gltf::Container::from_path);
    let keep_gltf_source = args.texture.is_none() && gltf_output.is_some();
    let (mut mesh, gltf_source) = load_input(&args.input, &load_options, keep_gltf_source)?;
    let orientation = fix_orientation(&mut mesh, &args);
    let load_seconds = t.elapsed().as_secs_f64();
    warn_about_load(&mesh.info, &args);
    if args.texture.is_some() && mesh.corner_uvs.is_none() {
        return Err(Failure::input(format!(
            "{}: {}",
            args.input.display(),
            TextureError::NoTextureCoordinates
        )));
    }

    let options = options_from_args(&args);
    if !args.quiet {
        for line in ignored_options(&args, &options) {
            eprintln!("obscura: note: {line}");
        }
    }
    let bar = Bar::new("baking", args.quiet);
    // The solve's own memory (elements, octree, all passes) above the loaded mesh.
    let solve_memory = obscura::bench::PhaseMemory::begin();
    let result = pool
        .install(|| solver::bake_with_progress(&mesh, &options, &|d, n| bar.update(d, n)))
        .map_err(|e| match e {
            BakeError::NoElements => Failure::input(format!("{}: {e}", args.input.display())),
            BakeError::InvalidOption(_) => Failure::input(e.to_string()),
        })?;
    let solve_usage = solve_memory.and_then(|m| m.usage());
    bar.finish();
    let texture = match (args.texture, &texture_path) {
        (Some(size), Some(_)) => Some(bake_texture(&mesh, &options, size, &args, &pool)?),
        _ => None,
    };

    let t = Instant::now();
    let values = &result.accessibility;
    let mut written: Vec<PathBuf> = Vec::new();
    let write_result = (|| {
        let mut png = None;
        if let (Some(bake), Some(path)) = (&texture, &texture_path) {
            let bytes = bake.texture.encode_png(PngDepth::Eight);
            output::write_atomic(path, |w| std::io::Write::write_all(w, &bytes))
                .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))?;
            written.push(path.clone());
            png = Some(bytes);
        }
        if let Some(path) = &args.output {
            let gltf = matches!(
                OutputFormat::from_path(path),
                Some(OutputFormat::Glb | OutputFormat::Gltf)
            );
            let preserved = if gltf {
                preserve_gltf(&args, gltf_source.as_ref(), path, values, png.is_some())
            } else {
                None
            };
            if let Some(bytes) = preserved {
                output::write_atomic(path, |w| std::io::Write::write_all(w, &bytes))
            } else if gltf {
                let options = output::gltf::GltfOptions {
                    occlusion_png: png.as_deref(),
                    name: args.input.file_stem().and_then(|s| s.to_str()),
                };
                output::gltf::write_file(path, &mesh, values, &options)
            } else {
                output::write_mesh_file(path, &mesh, values)
            }
            .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))?;
            written.push(path.clone());
        }
        if let Some(path) = &args.raw {
            output::write_atomic(path, |w| output::write_raw(w, values))
                .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))?;
            written.push(path.clone());
        }
        Ok::<(), Failure>(())
    })();
    if let Err(e) = write_result {
        // All or nothing: remove what this run already wrote.
        for p in &written {
            let _ = std::fs::remove_file(p);
        }
        return Err(e);
    }
    let write_seconds = t.elapsed().as_secs_f64();

    let finite: Vec<f64> = values
        .iter()
        .filter(|v| v.is_finite())
        .map(|&v| v as f64)
        .collect();
    let s = &result.stats;
    let report = Report {
        input: args.input.display().to_string(),
        format: mesh.info.format.clone(),
        vertices: mesh.positions.len(),
        elements: s.elements,
        triangles: mesh.triangles.len(),
        faces: mesh.face_count(),
        dropped_degenerate_triangles: mesh.info.dropped_degenerate_triangles,
        welded_vertices: mesh.info.welded_vertices,
        method: options.method.to_string(),
        range_spec: args.range.to_string(),
        range: s.range,
        scene_length: s.scene_length,
        leaf_size: args.leaf_size as usize,
        hemisphere_test: options.hemisphere_test,
        passes: options.passes,
        threads: pool.current_num_threads(),
        pairs_evaluated: s.traversal.pairs_evaluated,
        nodes_visited: s.traversal.nodes_visited,
        nodes_culled_range: s.traversal.nodes_culled_range,
        nodes_culled_hemisphere: s.traversal.nodes_culled_hemisphere,
        mean_accessibility: finite.iter().sum::<f64>() / finite.len().max(1) as f64,
        nan_vertices: values.len() - finite.len(),
        seconds: Seconds {
            load: load_seconds,
            build: s.build_seconds,
            solve: s.solve_seconds,
            write: write_seconds,
            total: t_total.elapsed().as_secs_f64(),
        },
        extra: Default::default(),
    };
    let mut report = report;
    report.extra.insert(
        "orientation".into(),
        serde_json::to_value(orientation.0).unwrap_or_default(),
    );
    report
        .extra
        .insert("flipped".into(), serde_json::Value::Bool(orientation.1));
    report
        .extra
        .insert("preset".into(), args.preset.clone().into());
    report.extra.insert(
        "emitter_side".into(),
        options.emitter_side.to_string().into(),
    );
    report
        .extra
        .insert("simd".into(), obscura::solver::simd::simd_level().into());
    if let Some(rs) = s.rays {
        report.extra.insert("rays".into(), options.rays.into());
        report
            .extra
            .insert("rays_traced".into(), rs.rays_traced.into());
        report.extra.insert(
            "vertices_skipped_open".into(),
            rs.vertices_skipped_open.into(),
        );
    }
    if let Some(ps) = s.point_based {
        report.extra.insert("splat".into(), options.splat.into());
        report.extra.insert(
            "point_based".into(),
            serde_json::to_value(ps).unwrap_or_default(),
        );
    }
    let process_peak =
        solve_memory.map_or_else(obscura::bench::peak_rss_bytes, |m| m.process_peak());
    if let Some(rss) = process_peak {
        report.extra.insert("peak_rss_bytes".into(), rss.into());
    }
    if let Some(u) = solve_usage {
        report
            .extra
            .insert("solve_peak_rss_bytes".into(), u.peak.into());
        report
            .extra
            .insert("solve_added_rss_bytes".into(), u.added.into());
    }
    if let (Some(bake), Some(path)) = (&texture, &texture_path) {
        report.extra.insert(
            "texture".into(),
            serde_json::json!({
                "png": path.display().to_string(),
                "width": bake.texture.width(),
                "height": bake.texture.height(),
                "dilate": args.dilate.unwrap_or(TextureOptions::default().dilate),
                "counts": bake.counts,
                "pairs_evaluated": bake.stats.traversal.pairs_evaluated,
                "solve_seconds": bake.stats.solve_seconds,
            }),
        );
    }
    if let Some(path) = &args.report {
        let json =
            serde_json::to_string_pretty(&report).map_err(|e| Failure::runtime(e.to_string()))?;
        if let Err(e) = output::write_atomic(path, |w| {
            use std::io::Write;
            w.write_all(json.as_bytes())?;
            w.write_all(b"\n")
        }) {
            for p in &written {
                let _ = std::fs::remove_file(p);
            }
            return Err(Failure::runtime(format!(
                "{}: cannot write: {e}",
                path.display()
            )));
        }
    }
    if !args.quiet {
        eprintln!(
            "obscura: {} — {} vertices, {} elements, {} {} (range {}), {} pairs, mean AO {:.4}, \
             solve {:.3} s, total {:.3} s",
            args.input.display(),
            report.vertices,
            report.elements,
            report.method,
            report.range_spec,
            s.range.map_or("none".to_string(), |r| format!("{r:.6}")),
            report.pairs_evaluated,
            report.mean_accessibility,
            report.seconds.solve,
            report.seconds.total,
        );
        if let (Some(bake), Some(path)) = (&texture, &texture_path) {
            let c = &bake.counts;
            eprintln!(
                "obscura: texture {} ({}×{}): {} texels baked ({} on island borders), {} \
                 dilated, solve {:.3} s",
                path.display(),
                bake.texture.width(),
                bake.texture.height(),
                c.texels_inside + c.texels_edge,
                c.texels_edge,
                c.texels_dilated,
                bake.stats.solve_seconds,
            );
        }
        if args.output.is_none() && args.raw.is_none() && args.report.is_none() {
            eprintln!("obscura: note: no output requested (use -o, --raw or --report)");
        }
    }
    Ok(())
}

/// The bake options: the preset's choices, overridden by explicit flags.
pub fn options_from_args(args: &BakeArgs) -> BakeOptions {
    use obscura::solver::{EmitterSide, Method, Range};
    let unlimited = args.range == Range::Infinite;
    let (method, passes, side, rays) = match args.preset.as_str() {
        "paper" => (Method::Octree, 1, EmitterSide::Front, 64),
        "balanced" => (Method::Rays, 1, EmitterSide::Front, 64),
        // accurate: the RMSE of 256 rays; point-based gets it in 0.23–0.69x the time at a
        // finite range, but is slower and a little less accurate at unlimited range
        // (`obscura bench --visibility`, README).
        "accurate" if unlimited => (Method::Rays, 1, EmitterSide::Front, 256),
        "accurate" => (Method::PointBased, 1, EmitterSide::Front, 256),
        // fast: measured best disk settings for the range (see the README's accuracy table).
        _ if unlimited => (Method::Octree, 2, EmitterSide::Back, 64),
        _ => (Method::Octree, 1, EmitterSide::Front, 64),
    };
    let method = args.method.unwrap_or(method);
    BakeOptions {
        method,
        range: args.range,
        leaf_size: args.leaf_size as usize,
        hemisphere_test: !args.no_hemisphere_test,
        grouping: if args.per_receiver {
            Grouping::PerReceiver
        } else {
            args.group
                .map_or(Grouping::default_for(method), Grouping::PerNode)
        },
        passes: args.passes.unwrap_or(passes),
        combine: args.combine,
        emitter_side: args.emitter_side.unwrap_or(side),
        theta: args.theta,
        kernel: obscura::solver::Kernel::Simd,
        rays: args.rays.unwrap_or(rays),
        splat: args.splat,
    }
}

/// Loads INPUT: a mesh file, or `synthetic:N` / `terrain:N` (generated scenes of about N
/// vertices, for scaling benchmarks: 512 spheres, or a bumpy height field). With
/// `keep_gltf_source`, a glTF input's [`mesh::gltf::GltfSource`] comes with it (for
/// `preserve_gltf`, so that the input is read and parsed once).
pub fn load_input(
    input: &Path,
    options: &LoadOptions,
    keep_gltf_source: bool,
) -> Result<(obscura::mesh::Mesh, Option<mesh::gltf::GltfSource>), Failure> {
    let text = input.to_str().unwrap_or("");
    let generated = text
        .strip_prefix("synthetic:")
        .map(|n| {
            (
                n,
                obscura::synthetic::spheres as fn(usize) -> obscura::mesh::Mesh,
            )
        })
        .or_else(|| {
            text.strip_prefix("terrain:").map(|n| {
                (
                    n,
                    obscura::synthetic::terrain as fn(usize) -> obscura::mesh::Mesh,
                )
            })
        });
    if let Some((n, make)) = generated {
        let n: usize = n.parse().map_err(|_| {
            Failure::input(format!(
                "{}: expected synthetic:<vertices>",
                input.display()
            ))
        })?;
        if n > options.max_vertices {
            return Err(Failure::input(format!(
                "{}: {n} vertices is more than the limit of {} (see --max-elements)",
                input.display(),
                options.max_vertices
            )));
        }
        return Ok((make(n), None));
    }
    if keep_gltf_source {
        mesh::load_with_source(input, options)
    } else {
        mesh::load(input, options).map(|m| (m, None))
    }
    .map_err(|e| Failure::input(e.to_string()))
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
    texture: bool,
) -> Option<Vec<u8>> {
    let format = mesh::Format::from_path(&args.input)?;
    if !matches!(format, mesh::Format::Gltf | mesh::Format::Glb) {
        return None;
    }
    let container = output::gltf::Container::from_path(path)?;
    let rebuilt = match (texture, source) {
        (true, _) => Err("--texture writes its own AO material".to_string()),
        (false, Some(source)) => output::gltf::encode_preserving(source, values, container),
        // `run` keeps the source of every glTF input written as glTF without --texture.
        (false, None) => Err("the input's glTF source was not kept".to_string()),
    };
    match rebuilt {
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
                     writing one node with one mesh instead",
                    path.display()
                );
            }
            None
        }
    }
}

/// Applies `--flip-normals` and `--orientation`; returns the analysis and whether it flipped.
fn fix_orientation(
    mesh: &mut obscura::mesh::Mesh,
    args: &BakeArgs,
) -> (obscura::orientation::Orientation, bool) {
    use obscura::orientation::{analyze, flip, Verdict};
    if args.flip_normals {
        flip(mesh);
    }
    let o = analyze(mesh);
    let inward = o.verdict == Verdict::Inward;
    match args.orientation.as_str() {
        "auto" if inward => {
            flip(mesh);
            if !args.quiet {
                eprintln!(
                    "obscura: note: {}: the mesh is closed and wound inside-out (volume < 0); \
                     flipped its normals (--orientation auto)",
                    args.input.display()
                );
            }
            (o, true)
        }
        "warn" if inward && !args.quiet => {
            eprintln!(
                "obscura: warning: {}: the mesh is closed and wound inside-out (volume < 0), so \
                 its AO is baked from inside; use --flip-normals or --orientation auto",
                args.input.display()
            );
            (o, args.flip_normals)
        }
        _ => (o, args.flip_normals),
    }
}

/// Bakes the `--texture` over the mesh's UVs with the bake's own options.
fn bake_texture(
    mesh: &obscura::mesh::Mesh,
    options: &BakeOptions,
    size: u32,
    args: &BakeArgs,
    pool: &rayon::ThreadPool,
) -> Result<obscura::texture::TextureBake, Failure> {
    let texture_options = TextureOptions {
        width: size,
        height: size,
        dilate: args.dilate.unwrap_or(TextureOptions::default().dilate),
    };
    let bar = Bar::new("texture", args.quiet);
    let bake = pool
        .install(|| {
            obscura::texture::bake_texture(mesh, options, &texture_options, &|d, n| {
                bar.update(d, n)
            })
        })
        .map_err(|e| Failure::input(format!("{}: {e}", args.input.display())))?;
    bar.finish();
    let outside = bake.counts.corners_outside_unit_square;
    if outside > 0 && !args.quiet {
        eprintln!(
            "obscura: note: {}: {outside} triangle corners have texture coordinates outside \
             [0, 1]; the parts of the layout outside the texture are not baked (its edge texels \
             stand in there)",
            args.input.display()
        );
    }
    Ok(bake)
}

/// Where `--texture` writes its PNG: `--texture-out`, else `<-o's stem>_ao.png` beside -o.
fn texture_path(args: &BakeArgs) -> Result<Option<PathBuf>, Failure> {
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
        Some((o, stem)) => Ok(Some(o.with_file_name(format!("{stem}_ao.png")))),
        None => Err(Failure::input(
            "--texture needs --texture-out FILE.png or -o (the PNG is then written beside it)",
        )),
    }
}

/// Output paths must have a known extension and must not be the input.
fn check_outputs(args: &BakeArgs) -> Result<(), Failure> {
    if let Some(o) = &args.output {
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
    let texture = texture_path(args)?;
    if let Some(t) = &texture {
        let png = t
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !png {
            return Err(Failure::input(format!(
                "{}: the texture is written as PNG; give it the extension .png",
                t.display()
            )));
        }
    }
    let outputs = [&args.output, &args.raw, &args.report, &texture];
    for (i, p) in outputs.iter().enumerate() {
        let Some(p) = p else { continue };
        if same_file(p, &args.input) {
            return Err(Failure::input(format!(
                "{}: refusing to overwrite the input",
                p.display()
            )));
        }
        for q in outputs.iter().skip(i + 1).filter_map(|q| q.as_ref()) {
            if p == q || same_file(p, q) {
                return Err(Failure::input(format!(
                    "{}: given for two outputs",
                    p.display()
                )));
            }
        }
    }
    Ok(())
}

/// True if both paths name the same existing file (or are textually the same path).
fn same_file(a: &Path, b: &Path) -> bool {
    if a == b {
        return true;
    }
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Flags given that the chosen method does not use (said, not refused: a preset or a script
/// may pass them for every method).
fn ignored_options(args: &BakeArgs, options: &BakeOptions) -> Vec<String> {
    use obscura::solver::Method;
    let m = options.method;
    let visibility = matches!(m, Method::Rays | Method::PointBased);
    let mut notes = Vec::new();
    let mut say = |flag: &str, who: &str| {
        notes.push(format!(
            "{flag} has no effect with --method {m} (it applies to {who})"
        ))
    };
    if args.rays.is_some() && m != Method::Rays {
        say("--rays", "rays");
    }
    if args.splat != obscura::pointbased::DEFAULT_SPLAT && m != Method::PointBased {
        say("--splat", "point-based");
    }
    if args.theta != BakeOptions::default().theta && m != Method::Hierarchy {
        say("--theta", "hierarchy");
    }
    if visibility {
        if args.passes.is_some_and(|p| p > 1) {
            say(
                "--passes",
                "the disk methods: rays and point-based see visibility directly",
            );
        }
        if args.emitter_side.is_some() {
            say("--emitter-side", "the disk methods");
        }
        if args.group.is_some() || args.per_receiver {
            say("--group/--per-receiver", "the octree methods");
        }
    }
    notes
}

fn warn_about_load(info: &obscura::mesh::LoadInfo, args: &BakeArgs) {
    if args.quiet {
        return;
    }
    if info.dropped_degenerate_triangles > 0 {
        eprintln!(
            "obscura: warning: {}: dropped {} degenerate triangles (repeated vertex index)",
            args.input.display(),
            info.dropped_degenerate_triangles
        );
    }
    if info.welded_vertices > 0 {
        eprintln!(
            "obscura: note: {}: welded {} coincident STL corners into shared vertices",
            args.input.display(),
            info.welded_vertices
        );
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

pub fn compare(args: CompareArgs) -> Result<(), Failure> {
    let read = |p: &Path| output::read_values(p).map_err(|e| Failure::input(e.to_string()));
    let truth = read(&args.truth)?;
    let cand = read(&args.candidate)?;
    let c = obscura::compare::compare(&truth, &cand).map_err(|e| {
        Failure::input(format!(
            "{} vs {}: {e}",
            args.truth.display(),
            args.candidate.display()
        ))
    })?;
    if args.json {
        let json = serde_json::to_string_pretty(&c).map_err(|e| Failure::runtime(e.to_string()))?;
        out(&json)
    } else {
        out(&c.to_string())
    }
}
