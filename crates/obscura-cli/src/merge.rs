//! `obscura merge INPUT PARTS… [-o OUT] [--raw OUT.f32] [--report R.json]`: joins tile parts
//! ([`obscura::tiles::merge`](mod@obscura::tiles::merge)) into the outputs of one bake.

use crate::bake::output_failure;
use crate::cli::MergeArgs;
use crate::failure::Failure;
use crate::tile::{input_hash, tile_failure};
use obscura::mesh::LoadOptions;
use obscura::output::{self, OutputFormat, Transaction};
use obscura::report::Report;
use obscura::tiles::{self, Part};

use std::time::Instant;

pub fn run(args: MergeArgs) -> Result<(), Failure> {
    let t = Instant::now();
    let outputs: Vec<&std::path::Path> = [&args.output, &args.raw, &args.report]
        .into_iter()
        .filter_map(|p| p.as_deref())
        .collect();
    if let Some(o) = &args.output {
        if !matches!(
            OutputFormat::from_path(o),
            Some(OutputFormat::Ply | OutputFormat::Obj | OutputFormat::Glb | OutputFormat::Gltf)
        ) {
            return Err(Failure::input(format!(
                "{}: unknown output extension (expected .ply, .obj, .glb or .gltf; use --raw \
                 for .f32)",
                o.display()
            )));
        }
    }
    Transaction::begin(&args.input, &outputs).map_err(output_failure)?;
    let hash = input_hash(&args.input)?;
    let parts = args
        .parts
        .iter()
        .map(|p| Part::read(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(tile_failure)?;
    let merged = tiles::merge(&parts, Some(&hash)).map_err(tile_failure)?;
    // The mesh only for -o and the report's counts.
    let mesh = if args.output.is_some() || args.report.is_some() {
        Some(merged_mesh(&args, &merged)?)
    } else {
        None
    };
    write_outputs(&args, &merged, mesh.as_ref(), t)?;
    if !args.quiet {
        eprintln!(
            "obscura: {} — merged {} tiles, {} vertices ({} {} range {}), {:.3} s",
            args.input.display(),
            merged.tiles,
            merged.result.accessibility.len(),
            merged.options.method,
            merged.options.knobs().passes,
            merged.options.range,
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// INPUT loaded and oriented as the tiles' bakes oriented it (as `bake -o` writes it); refused
/// when its vertices are not the parts'.
fn merged_mesh(args: &MergeArgs, merged: &tiles::Merged) -> Result<obscura::mesh::Mesh, Failure> {
    let load = LoadOptions {
        max_vertices: args.max_elements,
        ..LoadOptions::default()
    };
    // A context that does not parse (parts of another version) orients nothing.
    let orientation = match tiles::identity::parse_context(&merged.identity.context) {
        Some((flip_normals, policy)) => obscura::job::Orientation {
            flip_normals,
            policy,
        },
        None => obscura::job::Orientation {
            flip_normals: false,
            policy: obscura::mesh::orientation::Policy::Keep,
        },
    };
    let mesh = crate::request::load_oriented(&args.input, load, orientation)?.mesh;
    if mesh.positions.len() != merged.result.accessibility.len() {
        return Err(Failure::input(format!(
            "{}: {} vertices, the parts have {}",
            args.input.display(),
            mesh.positions.len(),
            merged.result.accessibility.len()
        )));
    }
    Ok(mesh)
}

/// Writes -o, --raw and --report, all or nothing (the report's time counts from `t`).
fn write_outputs(
    args: &MergeArgs,
    merged: &tiles::Merged,
    mesh: Option<&obscura::mesh::Mesh>,
    t: Instant,
) -> Result<(), Failure> {
    let values = &merged.result.accessibility;
    let mut tx = Transaction::default();
    if let (Some(path), Some(mesh)) = (&args.output, mesh) {
        let written = match OutputFormat::from_path(path) {
            Some(OutputFormat::Glb | OutputFormat::Gltf) => {
                let options = output::gltf::GltfOptions {
                    occlusion_png: None,
                    name: args.input.file_stem().and_then(|s| s.to_str()),
                    bent_normals: None,
                    ..Default::default()
                };
                output::gltf::write_file(path, mesh, values, &options)
            }
            _ => output::write_mesh_file(path, mesh, values),
        };
        tx.record(path, written).map_err(output_failure)?;
    }
    if let Some(path) = &args.raw {
        tx.write(path, |w| output::write_raw(w, values))
            .map_err(output_failure)?;
    }
    if let (Some(path), Some(mesh)) = (&args.report, mesh) {
        let mut report = Report::new(
            &args.input.display().to_string(),
            mesh,
            &merged.options,
            &merged.result,
        );
        report.seconds.total = t.elapsed().as_secs_f64();
        report.preset = format!("merged from {} tiles", merged.tiles);
        tx.write_bytes(path, report.to_json().as_bytes())
            .map_err(output_failure)?;
    }
    tx.commit();
    Ok(())
}
