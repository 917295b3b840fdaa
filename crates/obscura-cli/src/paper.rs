//! `obscura paper`: the paper's tables and figures into one folder.

use crate::bake::thread_pool;
use crate::cli::PaperArgs;
use crate::{out, Failure};
use obscura::element::Elements;
use obscura::mesh::{self, LoadOptions, Mesh};
use obscura::paper::{markdown, reproduce, TableRow};
use obscura::solver::Grouping;
use std::io::Write;
use std::path::{Path, PathBuf};

pub fn run(args: PaperArgs) -> Result<(), Failure> {
    let pool = thread_pool(args.threads)?;
    let load = |p: &Path| {
        mesh::load(p, &LoadOptions::default()).map_err(|e| Failure::input(e.to_string()))
    };
    let teapot = load(&args.teapot)?;
    let head = if args.quick {
        None
    } else {
        Some(load(&args.head)?)
    };
    std::fs::create_dir_all(&args.output)
        .map_err(|e| Failure::runtime(format!("{}: cannot create: {e}", args.output.display())))?;
    let grouping = if args.traversal == "leaf" {
        Grouping::PerLeaf
    } else {
        Grouping::PerReceiver
    };
    let runs = if args.quick { 1 } else { args.runs };

    let mut scenes: Vec<(String, Mesh, Option<&str>)> =
        vec![("teapot".into(), teapot.clone(), Some("teapot"))];
    if let Some(n) = args.subdivide.filter(|&n| n > 0) {
        scenes.push((
            format!("teapot-subdivided-{n}"),
            mesh::subdivide::subdivide(&teapot, n),
            Some("teapot"),
        ));
    }
    if let Some(h) = &head {
        let name = args
            .head
            .file_stem()
            .map_or("head".into(), |s| s.to_string_lossy().into_owned());
        scenes.push((name, h.clone(), Some("head model")));
    }

    let mut rows: Vec<TableRow> = Vec::new();
    for (name, m, paper_scene) in &scenes {
        eprintln!(
            "obscura paper: timing {name} ({} vertices) …",
            m.positions.len()
        );
        let e = Elements::from_mesh(m);
        let r = pool
            .install(|| reproduce(name, &e, *paper_scene, grouping, runs))
            .map_err(|e| Failure::input(format!("{name}: {e}")))?;
        rows.extend(r);
    }
    let table = markdown(&rows);
    out(&table)?;
    write_file(&args.output.join("tables.md"), table.as_bytes())?;
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "cpu": obscura::bench::cpu_name(),
        "threads": pool.current_num_threads(),
        "traversal": args.traversal,
        "runs": runs,
        "rows": rows,
        "paper": obscura::paper::PAPER_ROWS,
    }))
    .map_err(|e| Failure::runtime(e.to_string()))?;
    write_file(&args.output.join("tables.json"), json.as_bytes())?;
    let _ = figures_placeholder(&args, &scenes);
    Ok(())
}

fn figures_placeholder(
    _args: &PaperArgs,
    _scenes: &[(String, Mesh, Option<&str>)],
) -> Vec<PathBuf> {
    Vec::new()
}

pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    obscura::output::write_atomic(path, |w| w.write_all(bytes))
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))
}
