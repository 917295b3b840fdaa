//! `obscura paper`: the paper's tables and figures into one folder.

use crate::bake::thread_pool;
use crate::cli::PaperArgs;
use crate::{out, Failure};
use obscura::bake::Grouping;
use obscura::element::Elements;
use obscura::mesh::{self, LoadOptions, Mesh};
use obscura::paper::{markdown, reproduce, TableRow};
use std::io::Write;
use std::path::Path;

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
        let size = if args.quick { (240, 180) } else { (800, 600) };
        let made = pool.install(|| {
            figures(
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
        obscura::bench::cpu_name(),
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

/// The paper's figures for one mesh, plus error maps against the reference if it exists.
#[allow(clippy::too_many_arguments)]
fn figures(
    dir: &Path,
    name: &str,
    m: &Mesh,
    ao_inf: &[f32],
    ao_r12: &[f32],
    reference: &Path,
    up_z: bool,
    (w, h): (u32, u32),
) -> Result<Vec<String>, Failure> {
    use obscura::render::{render, Camera, Colormap, RenderOptions, Shading};
    let aspect = w as f64 / h as f64;
    let camera = if up_z {
        Camera::default_fit_z_up(&m.positions, aspect)
    } else {
        Camera::default_fit(&m.positions, aspect)
    };
    let draw = |values: Option<&[f32]>, shading: Shading| {
        render(
            m,
            values,
            &RenderOptions {
                shading,
                width: w,
                height: h,
                camera: Some(camera),
                ..RenderOptions::default()
            },
        )
    };
    let mut made = Vec::new();
    let mut save = |file: String, image: obscura::render::Image| -> Result<(), Failure> {
        let path = dir.join(&file);
        image
            .write_png(&path)
            .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))?;
        made.push(file);
        Ok(())
    };
    save(format!("{name}-diffuse.png"), draw(None, Shading::Diffuse))?;
    let mut img = draw(Some(ao_inf), Shading::Ao);
    img.draw_label(&format!("{name} AO, no range limit"));
    save(format!("{name}-ao-inf.png"), img)?;
    let mut img = draw(Some(ao_r12), Shading::Ao);
    img.draw_label(&format!("{name} AO, range L/12"));
    save(format!("{name}-ao-L12.png"), img)?;
    save(
        format!("{name}-ao-diffuse.png"),
        draw(Some(ao_r12), Shading::AoTimesDiffuse),
    )?;
    for (tag, ours) in [("inf", ao_inf), ("r12", ao_r12)] {
        let path = reference.join(format!("{name}.{tag}.f32"));
        let Ok(truth) = obscura::output::read_raw(&path) else {
            eprintln!(
                "obscura paper: note: no reference {}; skipping its error map",
                path.display()
            );
            continue;
        };
        if truth.len() != ours.len() {
            continue;
        }
        let c =
            obscura::compare::compare(&truth, ours).map_err(|e| Failure::input(e.to_string()))?;
        // reference − ours: negative (blue) where we are too open, positive (red) where too dark.
        let diff: Vec<f32> = truth.iter().zip(ours).map(|(t, o)| t - o).collect();
        // Scale to the 99th percentile so a few outliers do not wash the map out.
        let cmap = Colormap::Diverging {
            limit: (c.p99_abs_error as f32).max(0.01),
        };
        let mut img = draw(Some(&diff), Shading::Scalar { colormap: cmap });
        img.draw_color_bar(&cmap);
        img.draw_label(&format!("{name} {tag}: RMSE {:.4}", c.rmse));
        save(format!("{name}-error-{tag}.png"), img)?;
    }
    Ok(made)
}

pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    obscura::output::write_atomic(path, |w| w.write_all(bytes))
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))
}
