//! `obscura-eval real-assets`: texture bakes of every glTF asset of a folder, checked as the
//! CLI's `real_assets` test checks the committed corpus (`obscura::testing::assets`), one
//! Markdown row per asset (docs/real-assets.md).
//!
//! Each `.glb` and `.gltf` below the folder (in path order) is baked by the given `obscura`
//! binary as a user would, `obscura bake ASSET -o OUT.glb --texture SIZE` plus `--flag`s, with a
//! `--report`: its exit, wall seconds (this process's clock around the child), peak RSS and
//! texels (from the report), the number of maps, the warnings and notes it printed, then the
//! checks `counts`, `materials`, `occlusion` and `ao-map` (the largest mean |map − `_AO`| of a
//! material), ✓ or ✗ each.
//!
//! ```text
//! cargo run --release -p obscura-eval -- real-assets DIR --obscura target/release/obscura [--texture 512]
//! ```

use crate::cli::RealAssetsArgs;
use crate::failure::Failure;
use crate::print::out;
use obscura::testing::assets::{check_ao_map, check_counts, check_materials, check_occlusion};
use obscura::testing::encode::split_glb;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub fn run(a: &RealAssetsArgs) -> Result<(), Failure> {
    let mut assets = Vec::new();
    collect(&a.assets, &mut assets)
        .map_err(|e| Failure::input(format!("{}: {e}", a.assets.display())))?;
    assets.sort();
    if assets.is_empty() {
        return Err(Failure::input(format!(
            "{}: no .glb or .gltf files",
            a.assets.display()
        )));
    }
    let dir = std::env::temp_dir().join(format!("obscura-real-assets-{}", std::process::id()));
    std::fs::create_dir_all(&dir)
        .map_err(|e| Failure::runtime(format!("{}: {e}", dir.display())))?;
    out("| file | triangles | materials | maps | texels | wall (s) | peak RSS (MB) | warnings and notes | exit | counts | materials | occlusion | ao-map |")?;
    out("|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (k, asset) in assets.iter().enumerate() {
        let row = bake_and_check(a, asset, &dir.join(format!("{k}")));
        let name = asset.strip_prefix(&a.assets).unwrap_or(asset);
        out(&format!("| `{}` | {row} |", name.display()))?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// Every `.glb` and `.gltf` file below `p`.
fn collect(p: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(p)? {
        let path = entry?.path();
        if path.is_dir() {
            collect(&path, out)?;
        } else if path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("glb") || e.eq_ignore_ascii_case("gltf"))
        {
            out.push(path);
        }
    }
    Ok(())
}

/// The input's JSON document: a `.gltf` file's, or a `.glb`'s JSON chunk.
fn document(path: &Path) -> Result<Value, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    if bytes.starts_with(b"glTF") {
        return Ok(split_glb(&bytes).0);
    }
    serde_json::from_slice(&bytes).map_err(|e| e.to_string())
}

/// One asset's row (after its file name).
fn bake_and_check(a: &RealAssetsArgs, asset: &Path, dir: &Path) -> String {
    let _ = std::fs::create_dir_all(dir);
    let (out_path, report_path) = (dir.join("out.glb"), dir.join("report.json"));
    let side = a.texture.to_string();
    let mut command = std::process::Command::new(&a.obscura);
    command.arg("bake").arg(asset).arg("-o").arg(&out_path);
    command
        .args(["--texture", &side, "--report"])
        .arg(&report_path);
    command.args(&a.flags);
    let t = Instant::now();
    let output = command.output();
    let wall = t.elapsed().as_secs_f64();
    let (status, stderr) = match output {
        Ok(o) => (o.status, String::from_utf8_lossy(&o.stderr).into_owned()),
        Err(e) => return format!("– | – | – | – | – | – | could not run: {e} | ✗ | – | – | – | –"),
    };
    let said = said(&stderr);
    let input = document(asset);
    let report: Option<Value> = std::fs::read(&report_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    let triangles = report.as_ref().and_then(|r| r["triangles"].as_u64());
    let materials = input
        .as_ref()
        .ok()
        .map(|d| obscura::testing::assets::len(d, "materials"));
    let show = |v: Option<u64>| v.map_or("–".to_string(), |v| v.to_string());
    let texture = report.as_ref().map(|r| &r["texture"]);
    let maps = texture.map(|t| t["maps"].as_array().map_or(1, Vec::len) as u64);
    let texels = texture.and_then(|t| t["counts"]["texels_inside"].as_u64());
    let rss = report
        .as_ref()
        .and_then(|r| r["peak_rss_bytes"].as_f64())
        .map_or("–".to_string(), |b| format!("{:.0}", b / 1e6));
    let head = format!(
        "{} | {} | {} | {} | {wall:.1} | {rss} | {said}",
        show(triangles),
        show(materials.map(|m| m as u64)),
        show(maps),
        show(texels),
    );
    if !status.success() {
        return format!("{head} | ✗ ({:?}) | – | – | – | –", status.code());
    }
    let (input, output) = match (input, std::fs::read(&out_path)) {
        (Ok(input), Ok(bytes)) => (input, split_glb(&bytes)),
        (Err(e), _) => return format!("{head} | ✓ | input: {e} | – | – | –"),
        (_, Err(e)) => return format!("{head} | ✓ | output: {e} | – | – | –"),
    };
    // A table cell: no `|` inside.
    let mark = |r: Result<(), String>| match r {
        Ok(()) => "✓".to_string(),
        Err(e) => format!("✗ ({})", e.replace('|', "")),
    };
    let ao = match check_ao_map(&output.0, &output.1) {
        Ok(means) => match means.iter().map(|m| m.1).reduce(f64::max) {
            Some(worst) => format!("✓ ({worst:.3})"),
            None => "✓ (no map)".to_string(),
        },
        Err(e) => format!("✗ ({})", e.replace("mean |map - _AO| ", "")),
    };
    format!(
        "{head} | ✓ | {} | {} | {} | {ao}",
        mark(check_counts(&input, &output.0)),
        mark(check_materials(&input, &output.0)),
        mark(check_occlusion(&input, &output.0)),
    )
}

/// The warnings and notes of a bake's stderr, shortened, `–` when none.
fn said(stderr: &str) -> String {
    let lines: Vec<String> = stderr
        .lines()
        .filter_map(|l| {
            let l = l.strip_prefix("obscura: ")?;
            let kind = ["warning: ", "note: ", "error: "]
                .into_iter()
                .find(|k| l.starts_with(k))?;
            let text = l[kind.len()..].replace('|', "/");
            // The path before the first ": " says nothing the row does not.
            let text = text
                .split_once(": ")
                .map_or(text.as_str(), |(_, t)| t)
                .to_string();
            let short: String = text.chars().take(90).collect();
            Some(format!("{kind}{short}"))
        })
        .collect();
    if lines.is_empty() {
        "–".to_string()
    } else {
        lines.join("; ")
    }
}
