//! `obscura paper` (and `obscura-eval paper`): the paper's tables ([`tables`]) and figures
//! ([`figures`]) into one folder, with a README that says machine, date and command.

pub mod figures;
pub mod tables;

use crate::cli::PaperArgs;
use crate::failure::Failure;
use crate::print::{out, write_file};
use crate::shared::load_mesh;
use crate::shared::thread_pool;
use obscura::bake::Grouping;
use obscura::element::Elements;
use obscura::mesh::{self, Mesh};
use obscura::progress::Monitor;
use tables::{markdown, reproduce, TableRow};

/// What shows the progress of one step of the reproduction: called with the step's label
/// (`"3/6"`) when it starts; the monitor it returns is dropped when the step ends (the CLI's
/// progress bar; [`no_bars`] for none).
pub type Steps<'a> = &'a (dyn Fn(&str) -> Box<dyn Monitor + 'a> + Sync);

/// Steps that show nothing beyond the step lines on stderr.
pub fn no_bars(_: &str) -> Box<dyn Monitor> {
    Box::new(|_: u64, _: u64| {})
}

/// Runs the reproduction that `args` describe; the tables also go to stdout, progress to stderr
/// (a line per step, and what `steps` shows).
pub fn run(args: &PaperArgs, steps: Steps<'_>) -> Result<(), Failure> {
    let pool = thread_pool(args.threads)?;
    let teapot = load_mesh(&args.teapot)?;
    let head = if args.quick {
        None
    } else {
        Some(load_mesh(&args.head)?)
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
            .install(|| reproduce(name, &e, *paper_scene, grouping, runs, steps))
            .map_err(|e| Failure::input(format!("{name}: {e}")))?;
        rows.extend(r);
    }
    let table = markdown(&rows);
    out(&table)?;
    write_file(&args.output.join("tables.md"), table.as_bytes())?;
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "cpu": crate::measure::cpu_name(),
        "threads": pool.current_num_threads(),
        "traversal": args.traversal,
        "runs": runs,
        "rows": rows,
        "paper": tables::PAPER_ROWS,
    }))
    .map_err(|e| Failure::runtime(e.to_string()))?;
    write_file(&args.output.join("tables.json"), json.as_bytes())?;
    let mut files = vec!["tables.md".to_string(), "tables.json".to_string()];
    for (name, m, _) in &scenes {
        if name.contains("subdivided") {
            continue;
        }
        let ours = |range: &str| {
            rows.iter()
                .find(|r| r.ours.mesh == *name && r.ours.range == range && r.ours.hemisphere_test)
                .map(|r| r.ours.accessibility.clone())
                .unwrap_or_default()
        };
        let up_z = name != "teapot";
        eprintln!("obscura paper: {name}: figures …");
        let size = if args.quick { (240, 180) } else { (800, 600) };
        let made = pool.install(|| {
            figures::write(
                &args.output,
                name,
                m,
                &ours("inf"),
                &ours("L/12"),
                &args.reference,
                up_z,
                size,
            )
        })?;
        files.extend(made);
    }
    let readme = format!(
        "# Reproduction of Wassenius, \"Accelerated Ambient Occlusion Using Spatial Subdivision Structures\"\n\n\
         - machine: {} ({} threads)\n- date: {}\n- command: `{}`\n- traversal: {} (the paper traverses once per receiver)\n- runs per configuration: {} (median)\n\n\
         ## Files\n\n\
         - `tables.md`, `tables.json`: the paper's figures five and six beside ours (solve seconds, speed-ups, pairs evaluated, nodes visited and culled, brute force at the same cutoff and the max difference from it).\n\
         - `<mesh>-diffuse.png`: Lambert shading, fixed light (the paper's figures seven and ten).\n\
         - `<mesh>-ao-inf.png`: AO with no range limit (figures eight and eleven).\n\
         - `<mesh>-ao-L12.png`: AO with the range limited to L/12 (figures nine and twelve).\n\
         - `<mesh>-ao-diffuse.png`: AO (L/12) × diffuse (figure one).\n\
         - `<mesh>-error-inf.png`, `<mesh>-error-r12.png`: reference minus our AO (blue = ours too open, red = ours too dark), with the RMSE written on the image.\n\n\
         ## Table\n\n{}",
        crate::measure::cpu_name(),
        pool.current_num_threads(),
        today(),
        std::env::args().collect::<Vec<_>>().join(" "),
        args.traversal,
        runs,
        table
    );
    write_file(&args.output.join("README.md"), readme.as_bytes())?;
    files.push("README.md".into());
    eprintln!(
        "obscura paper: wrote {} files to {}",
        files.len(),
        args.output.display()
    );
    Ok(())
}

/// Today's date (UTC) as YYYY-MM-DD.
fn today() -> String {
    let days = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Civil-from-days (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!("{y:04}-{m:02}-{d:02}")
}
