//! `obscura bake A B C … --out-dir DIR`: many inputs (files, folders, quoted globs) baked into
//! one folder, with a manifest that makes the batch resumable.
//!
//! Each input is baked by the same code as a single `bake` (`crate::bake::run`), into
//! `DIR/<stem>.<format>` and `DIR/<stem>.report.json`. `DIR/manifest.json` records, per input,
//! its SHA-256, the options, the outputs, the status and the error if any; it is rewritten
//! atomically after every input, so an interrupted batch resumes where it stopped. A re-run skips
//! the inputs whose hash and options match an `ok` entry whose outputs still exist (`--force`
//! bakes them again). A failed input is reported and the others go on; the exit code is then
//! that of the worst failure (2 for bad input, 1 for a failure while working).
//!
//! `--jobs J` bakes J inputs at once with 1/J of the threads each (see docs/large-meshes.md for
//! when that is faster).

use crate::cli::{BakeArgs, BatchArgs};
use crate::failure::Failure;
use crate::tile::{context, input_hash};
use obscura::mesh::Format;
use obscura::tiles::OptionsRecord;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Whether `bake` was asked for a batch.
pub fn wanted(args: &BakeArgs) -> bool {
    !args.more_inputs.is_empty() || args.batch.out_dir.is_some()
}

/// `DIR/manifest.json`.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct Manifest {
    pub version: u32,
    /// By input path as given (after folder and glob expansion).
    pub inputs: BTreeMap<String, Entry>,
}

/// One input's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub sha256: String,
    pub options: BatchOptions,
    pub outputs: Vec<String>,
    /// `ok` or `failed`.
    pub status: String,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub error: Option<String>,
    pub seconds: f64,
}

/// Everything besides the input that decides a batch entry's outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatchOptions {
    pub bake: OptionsRecord,
    pub context: String,
    pub format: String,
    pub texture: Option<u32>,
    pub dilate: Option<u32>,
    pub obscura: String,
}

pub fn run(args: BakeArgs) -> Result<(), Failure> {
    let dir = check_batch_flags(&args)?;
    let inputs = expand(std::iter::once(&args.input).chain(&args.more_inputs))?;
    let jobs = plan_outputs(&inputs, &dir, &args.batch.format)?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| Failure::runtime(format!("{}: {e}", dir.display())))?;
    let manifest_path = dir.join("manifest.json");
    let manifest = read_manifest(&manifest_path, args.quiet);
    let options = BatchOptions {
        bake: OptionsRecord::of(
            crate::request::plan(crate::request::of_options(&args.input, &args.options, None))?
                .options(),
        ),
        context: context(args.options.flip_normals, args.options.orientation),
        format: args.batch.format.clone(),
        texture: args.texture.map(crate::cli::TextureSize::side_or_default),
        dilate: args.dilate,
        obscura: env!("CARGO_PKG_VERSION").to_string(),
    };
    let parallel = args.batch.jobs.unwrap_or(1).max(1) as usize;
    let threads = args
        .threads
        .map(|t| t as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let batch = Batch {
        args: &args,
        options,
        manifest: Mutex::new(manifest),
        manifest_path,
        per_job: (threads / parallel).max(1) as u32,
        failures: Mutex::new(Vec::new()),
        skipped: AtomicUsize::new(0),
    };
    let next = AtomicUsize::new(0);
    let worker = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        let Some(job) = jobs.get(i) else { break };
        batch.bake(job);
    };
    std::thread::scope(|s| {
        for _ in 0..parallel.min(jobs.len()).max(1) {
            s.spawn(worker);
        }
    });
    batch.finish(jobs.len())
}

/// The flags a batch refuses, before any input is looked at; returns DIR (`--out-dir`).
fn check_batch_flags(args: &BakeArgs) -> Result<PathBuf, Failure> {
    let dir = args
        .batch
        .out_dir
        .clone()
        .ok_or_else(|| Failure::input("several inputs need --out-dir DIR"))?;
    if args.output.is_some() || args.raw.is_some() || args.report.is_some() {
        return Err(Failure::input(
            "a batch writes DIR/<name>.<format> and DIR/<name>.report.json: use --out-dir and \
             --format instead of -o, --raw and --report",
        ));
    }
    if args.tile.tile.is_some() || args.tile.part.is_some() {
        return Err(Failure::input(
            "--tile and --part bake one input, not a batch",
        ));
    }
    if args.from.is_some() {
        return Err(Failure::input(
            "--from bakes one low-poly input from one high-poly mesh, not a batch",
        ));
    }
    // The manifest records neither, so it could not tell a changed one from an unchanged bake.
    if args.vertex_fit != obscura::bake::VertexFit::Sample
        || args.texture_format != crate::cli::TextureFormat::Png8
    {
        return Err(Failure::input(
            "--vertex-fit and --texture-format bake one input at a time (not in a batch yet)",
        ));
    }
    if args.texture == Some(crate::cli::TextureSize::Match) {
        return Err(Failure::input(
            "--texture match bakes one input at a time (not in a batch yet: the manifest \
             records one size)",
        ));
    }
    Ok(dir)
}

/// What the workers of a batch share: the flags, the manifest and the tally.
struct Batch<'a> {
    args: &'a BakeArgs,
    options: BatchOptions,
    manifest: Mutex<Manifest>,
    manifest_path: PathBuf,
    /// The threads of each input's bake.
    per_job: u32,
    /// The failed inputs, with their exit codes.
    failures: Mutex<Vec<(String, u8)>>,
    skipped: AtomicUsize,
}

impl Batch<'_> {
    /// Bakes one input unless it is up to date, and records it in the manifest (rewritten at
    /// once, so that an interrupted batch resumes after it).
    fn bake(&self, job: &Job) {
        let key = job.input.display().to_string();
        let t = Instant::now();
        let hash = input_hash(&job.input);
        let outputs: Vec<String> = job
            .outputs()
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        if let Ok(h) = &hash {
            if self.up_to_date(&key, h, &outputs) {
                return;
            }
        }
        let result = hash.and_then(|h| crate::bake::run(self.one(job)).map(|()| h));
        let entry = match result {
            Ok(h) => Entry {
                sha256: h,
                options: self.options.clone(),
                outputs,
                status: "ok".into(),
                error: None,
                seconds: t.elapsed().as_secs_f64(),
            },
            Err(f) => {
                eprintln!("obscura: error: {key}: {} (the batch goes on)", f.message);
                self.failures.lock().unwrap().push((key.clone(), f.code));
                Entry {
                    sha256: input_hash(&job.input).unwrap_or_default(),
                    options: self.options.clone(),
                    outputs: Vec::new(),
                    status: "failed".into(),
                    error: Some(f.message),
                    seconds: t.elapsed().as_secs_f64(),
                }
            }
        };
        let mut m = self.manifest.lock().unwrap();
        m.inputs.insert(key, entry);
        if let Err(e) = write_manifest(&self.manifest_path, &m) {
            eprintln!("obscura: error: {}: {e}", self.manifest_path.display());
        }
    }

    /// Whether the input `key` (of hash `h`) is skipped: an `ok` entry with the same hash,
    /// options and outputs, all of them still there, and no --force. Counts and says it.
    fn up_to_date(&self, key: &str, h: &str, outputs: &[String]) -> bool {
        let m = self.manifest.lock().unwrap();
        let fresh = m.inputs.get(key).is_some_and(|e| {
            e.status == "ok"
                && e.sha256 == h
                && e.options == self.options
                && e.outputs == outputs
                && e.outputs.iter().all(|o| Path::new(o).exists())
        });
        if fresh && !self.args.batch.force {
            self.skipped.fetch_add(1, Ordering::Relaxed);
            if !self.args.quiet {
                eprintln!(
                    "obscura: {key}: up to date (same hash and options; --force bakes it again)"
                );
            }
            return true;
        }
        false
    }

    /// The flags of one input's own bake: the batch's, with the job's input and outputs.
    fn one(&self, job: &Job) -> BakeArgs {
        let mut one = self.args.clone();
        one.input = job.input.clone();
        one.more_inputs.clear();
        one.batch = BatchArgs::default();
        one.threads = Some(self.per_job);
        if job.format == "f32" {
            one.raw = Some(job.output.clone());
        } else {
            one.output = Some(job.output.clone());
        }
        one.report = Some(job.report.clone());
        one
    }

    /// Writes the manifest a last time, says the tally, and fails with the worst exit code of
    /// the failed inputs.
    fn finish(self, jobs: usize) -> Result<(), Failure> {
        let manifest_path = self.manifest_path;
        let m = self.manifest.into_inner().unwrap();
        write_manifest(&manifest_path, &m)
            .map_err(|e| Failure::runtime(format!("{}: {e}", manifest_path.display())))?;
        let failures = self.failures.into_inner().unwrap();
        let skipped = self.skipped.into_inner();
        if !self.args.quiet {
            eprintln!(
                "obscura: batch — {} inputs: {} baked, {} up to date, {} failed; manifest {}",
                jobs,
                jobs - skipped - failures.len(),
                skipped,
                failures.len(),
                manifest_path.display()
            );
        }
        match failures.iter().map(|f| f.1).max() {
            None => Ok(()),
            Some(code) => Err(Failure {
                code,
                message: format!(
                    "{} of {} inputs failed ({}); see {}",
                    failures.len(),
                    jobs,
                    failures
                        .iter()
                        .map(|f| f.0.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                    manifest_path.display()
                ),
            }),
        }
    }
}

/// One input's outputs.
struct Job {
    input: PathBuf,
    output: PathBuf,
    report: PathBuf,
    format: String,
}

impl Job {
    fn outputs(&self) -> Vec<PathBuf> {
        vec![self.output.clone(), self.report.clone()]
    }
}

/// Inputs as given, folders (recursively, files of the formats we read, sorted) and globs
/// expanded; duplicates dropped.
fn expand<'a>(given: impl Iterator<Item = &'a PathBuf>) -> Result<Vec<PathBuf>, Failure> {
    let mut out: Vec<PathBuf> = Vec::new();
    for g in given {
        let text = g.to_string_lossy();
        let generated = crate::tile::is_generated(g);
        if g.is_dir() {
            let mut found = Vec::new();
            walk(g, &mut found)?;
            found.sort();
            if found.is_empty() {
                return Err(Failure::input(format!(
                    "{}: no mesh files in this folder",
                    g.display()
                )));
            }
            out.extend(found);
        } else if !g.exists() && !generated && text.contains(['*', '?', '[']) {
            let paths = glob::glob(&text)
                .map_err(|e| Failure::input(format!("{text}: bad pattern: {e}")))?;
            let mut found: Vec<PathBuf> = paths
                .filter_map(Result::ok)
                .filter(|p| p.is_file())
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(Failure::input(format!("{text}: no file matches")));
            }
            out.extend(found);
        } else {
            // Missing files are reported by their bake, as failures of the batch.
            out.push(g.clone());
        }
    }
    let mut seen = std::collections::HashSet::new();
    out.retain(|p| seen.insert(p.clone()));
    Ok(out)
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), Failure> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| Failure::input(format!("{}: {e}", dir.display())))?;
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, out)?;
        } else if Format::from_path(&p).is_some() {
            out.push(p);
        }
    }
    Ok(())
}

/// `DIR/<stem>.<format>` and `DIR/<stem>.report.json` per input; two inputs with one name are
/// refused (nothing is baked).
fn plan_outputs(inputs: &[PathBuf], dir: &Path, format: &str) -> Result<Vec<Job>, Failure> {
    let mut by_name: BTreeMap<String, &Path> = BTreeMap::new();
    let mut jobs = Vec::new();
    for input in inputs {
        let text = input.to_string_lossy();
        let stem = if crate::tile::is_generated(input) {
            text.replace(':', "-")
        } else {
            input
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .ok_or_else(|| Failure::input(format!("{}: no file name", input.display())))?
        };
        if let Some(other) = by_name.insert(stem.clone(), input) {
            return Err(Failure::input(format!(
                "{} and {} would both write {}/{stem}.{format}: rename one or bake them into \
                 different folders",
                other.display(),
                input.display(),
                dir.display()
            )));
        }
        jobs.push(Job {
            input: input.clone(),
            output: dir.join(format!("{stem}.{format}")),
            report: dir.join(format!("{stem}.report.json")),
            format: format.to_string(),
        });
    }
    Ok(jobs)
}

fn read_manifest(path: &Path, quiet: bool) -> Manifest {
    match std::fs::read(path) {
        Err(_) => Manifest {
            version: 1,
            ..Manifest::default()
        },
        Ok(bytes) => serde_json::from_slice(&bytes).unwrap_or_else(|e| {
            if !quiet {
                eprintln!(
                    "obscura: warning: {}: not a manifest we read ({e}); every input is baked again",
                    path.display()
                );
            }
            Manifest {
                version: 1,
                ..Manifest::default()
            }
        }),
    }
}

fn write_manifest(path: &Path, m: &Manifest) -> std::io::Result<()> {
    let mut json = serde_json::to_vec_pretty(m).expect("a manifest always serializes");
    json.push(b'\n');
    obscura::output::write_atomic(path, |w| std::io::Write::write_all(w, &json))
}
