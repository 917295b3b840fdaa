//! `obscura bake INPUT --tile K/N --part FILE`, `obscura bake CHUNK --part FILE` and
//! `obscura tile INPUT --tiles N -o DIR`: front ends of [`obscura::tiles`].

use crate::bake::thread_pool;
use crate::cli::{BakeArgs, TileArgs};
use crate::failure::Failure;
use crate::request;
use obscura::job::Warning;
use obscura::mesh::orientation::Policy;
use obscura::tiles::{self, Identity, TileError, TileTask};
use std::path::Path;
use std::time::Instant;

/// Whether `bake` was asked for a tile task.
pub fn wanted(args: &BakeArgs) -> bool {
    args.tile.part.is_some() || args.tile.tile.is_some()
}

/// Whether `input` names a generated scene rather than a file (the job's list of them).
pub use obscura::job::is_generated;

/// The hash recorded for an input: of its bytes, or of its name for a generated scene.
pub fn input_hash(input: &Path) -> Result<String, Failure> {
    if is_generated(input) {
        return Ok(tiles::hash_bytes(input.to_string_lossy().as_bytes()));
    }
    tiles::hash_file(input).map_err(|e| Failure::input(format!("{}: {e}", input.display())))
}

/// The front end's part of a part's identity: what else decided the mesh that was baked.
pub fn context(flip_normals: bool, orientation: Policy) -> String {
    tiles::context(flip_normals, orientation)
}

/// A tile error as a failure: bad files and mismatches are the user's (exit 2).
pub fn tile_failure(e: TileError) -> Failure {
    match e {
        TileError::Io { .. } => Failure::runtime(e.to_string()),
        TileError::Bake(obscura::BakeError::Cancelled) => Failure::runtime(e.to_string()),
        _ => Failure::input(e.to_string()),
    }
}

/// `bake INPUT --tile K/N --part FILE`, or `bake CHUNK --part FILE`.
pub fn bake_part(args: BakeArgs) -> Result<(), Failure> {
    let t = Instant::now();
    let part_path = check_part_flags(&args)?;
    let part = if crate::failure::has_extension(&args.input, "chunk") {
        bake_chunk(&args, &thread_pool(args.threads)?)?
    } else {
        bake_input_tile(&args)?
    };
    part.write(&part_path).map_err(tile_failure)?;
    if !args.quiet {
        let s = &part.header.stats;
        eprintln!(
            "obscura: {} tile {} — {} vertices ({} with an element), loaded {} vertices and {} \
             triangles, solve {:.3} s, total {:.3} s → {}",
            args.input.display(),
            part.header.tile,
            part.vertices.len(),
            s.elements,
            s.loaded_vertices,
            s.loaded_triangles,
            s.solve_seconds,
            t.elapsed().as_secs_f64(),
            part_path.display()
        );
    }
    Ok(())
}

/// The flags a tile task refuses, before anything is read; returns the `--part` path.
fn check_part_flags(args: &BakeArgs) -> Result<std::path::PathBuf, Failure> {
    let part_path = args
        .tile
        .part
        .clone()
        .ok_or_else(|| Failure::input("--tile needs --part FILE"))?;
    if args.output.is_some()
        || args.raw.is_some()
        || args.report.is_some()
        || args.texture.is_some()
    {
        return Err(Failure::input(
            "a tile task writes only its --part; -o, --raw, --report and --texture belong to \
             `obscura merge INPUT PARTS…`",
        ));
    }
    if args.from.is_some() {
        return Err(Failure::input(
            "--from (a transfer bake) is not split into tiles; bake the whole low-poly input",
        ));
    }
    if args.vertex_fit != obscura::bake::VertexFit::Sample {
        return Err(Failure::input(
            "--vertex-fit least-squares fits every vertex of the mesh at once; it does not \
             split into tile tasks",
        ));
    }
    Ok(part_path)
}

/// `bake CHUNK --part FILE`: the chunk's tile, with the options it was cut with.
fn bake_chunk(args: &BakeArgs, pool: &rayon::ThreadPool) -> Result<tiles::Part, Failure> {
    if !args.quiet {
        eprintln!(
            "obscura: note: {}: a chunk is baked with the options it was cut with (`obscura \
             tile`); bake flags other than --threads do not apply",
            args.input.display()
        );
    }
    let chunk = tiles::chunk::Chunk::read(&args.input).map_err(tile_failure)?;
    if let Some(t) = args.tile.tile.filter(|&t| t != chunk.header.tile) {
        return Err(Failure::input(format!(
            "{}: the chunk is tile {}, not {t}",
            args.input.display(),
            chunk.header.tile
        )));
    }
    pool.install(|| chunk.bake(&|_, _| {}))
        .map_err(tile_failure)
}

/// `bake INPUT --tile K/N --part FILE`: INPUT loaded and oriented whole by the job (its
/// warnings are `obscura tile`'s and a whole bake's to give, not every tile's), tile K of N
/// baked.
fn bake_input_tile(args: &BakeArgs) -> Result<tiles::Part, Failure> {
    let tile = args
        .tile
        .tile
        .ok_or_else(|| Failure::input("--part needs --tile K/N (or a .chunk input)"))?;
    let identity = Identity {
        input_hash: input_hash(&args.input)?,
        context: context(args.options.flip_normals, args.options.orientation),
    };
    let plan = request::plan(request::of_options(
        &args.input,
        &args.options,
        args.threads,
    ))?;
    let loaded = plan.load().map_err(request::failure)?;
    let task = TileTask {
        tile,
        options: loaded.plan().options(),
        identity: &identity,
        progress: &|_, _| {},
    };
    loaded
        .pool()
        .install(|| tiles::bake_tile(&loaded.mesh, task))
        .map_err(|e| match e {
            TileError::Bake(b) => Failure::input(format!("{}: {b}", args.input.display())),
            e => tile_failure(e),
        })
}

/// `obscura tile INPUT --tiles N -o DIR`: a binary PLY, an OBJ, a GLB or a glTF (unless its
/// geometry is compressed) is streamed ([`tiles::stream::write_chunks_streaming`]), anything
/// else loaded.
pub fn run(args: TileArgs) -> Result<(), Failure> {
    let t = Instant::now();
    let o = &args.options;
    let identity = Identity {
        input_hash: input_hash(&args.input)?,
        context: context(o.flip_normals, o.orientation),
    };
    let load = request::load_options(o);
    let plan = request::plan(request::of_options(&args.input, o, None))?;
    let options = *plan.options();
    let n = args.tiles as usize;
    let streamed = tiles::stream::write_chunks_streaming(
        &args.input,
        n,
        &options,
        &load,
        (o.flip_normals, o.orientation),
        &identity,
        &args.output,
    )
    .map_err(tile_failure)?;
    let (paths, vertices, oriented, how) = match streamed {
        tiles::stream::Streaming::Done(s) => (s.paths, s.vertices, s.oriented, "streamed"),
        tiles::stream::Streaming::NotStreamed(why) => {
            if !args.quiet && !is_generated(&args.input) {
                eprintln!(
                    "obscura: note: {}: {why}, so it is loaded into memory to be cut (binary \
                     PLY, OBJ, GLB and glTF without compressed geometry are cut without \
                     loading the whole mesh; for a mesh larger than memory, convert it to one \
                     of those first)",
                    args.input.display()
                );
            }
            let loaded = plan.load().map_err(request::failure)?;
            let (mesh, oriented) = (&loaded.mesh, loaded.oriented);
            let paths = tiles::chunk::write_chunks(mesh, n, &options, &identity, &args.output)
                .map_err(tile_failure)?;
            (paths, mesh.positions.len(), oriented, "loaded")
        }
    };
    if !args.quiet {
        // Decided on the whole mesh: the chunks hold it as oriented.
        let input = args.input.display().to_string();
        let notices: Vec<_> = obscura::mesh::notice::of_orientation(&oriented)
            .into_iter()
            .map(|notice| Warning::Mesh {
                input: input.clone(),
                notice,
            })
            .collect();
        request::print_warnings(&notices, false);
        let bytes: u64 = paths
            .iter()
            .filter_map(|p| std::fs::metadata(p).ok())
            .map(|m| m.len())
            .sum();
        eprintln!(
            "obscura: {} — {} vertices ({how}) cut into {} chunks in {} ({:.1} MB), {:.3} s; \
             bake each with `obscura bake {}/tile-K-of-{}.chunk --part K.part`",
            args.input.display(),
            vertices,
            paths.len(),
            args.output.display(),
            bytes as f64 / 1e6,
            t.elapsed().as_secs_f64(),
            args.output.display(),
            args.tiles
        );
    }
    Ok(())
}
