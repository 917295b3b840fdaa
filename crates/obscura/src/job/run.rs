//! Running a [`Plan`]: the input read and oriented ([`Plan::load`], whose warnings a front end
//! shows before any work), then the per-vertex bake the products choose ([`Loaded::bake`]:
//! from HIGH, with bent normals, by the least-squares fit, or the plain bake; and thickness),
//! and the report of both ([`Loaded::report`]).

use super::request::{Input, Products};
use super::warning::Warning;
use super::{JobError, Plan, Watch};
use crate::bake::transfer::{self, Transfer, TransferCounts};
use crate::bake::{
    self, BakeError, BakeOptions, BakeResult, BentNormals, FitOptions, FitStats, Thickness,
    VertexFit,
};
use crate::mesh::gltf::GltfSource;
use crate::mesh::orientation::Oriented;
use crate::mesh::{self, notice, LoadOptions, Mesh};
use crate::progress::Monitor;
use crate::report::memory::{PhaseMemory, PhaseUsage};
use crate::report::{Report, TransferReport};
use std::time::Instant;

/// The input as it is baked: read, oriented, with HIGH when there is one.
pub struct Loaded {
    plan: Plan,
    /// How messages and the report name the input.
    pub name: String,
    pub mesh: Mesh,
    /// A glTF input's source, when the request kept it.
    pub gltf_source: Option<GltfSource>,
    /// What the orientation step found and did.
    pub oriented: Oriented,
    /// `--from HIGH` (its name and mesh), read and oriented by the same policy.
    pub high: Option<(String, Mesh)>,
    /// Seconds to read and orient the input.
    pub load_seconds: f64,
    warnings: Vec<Warning>,
    pool: rayon::ThreadPool,
}

/// The per-vertex bake of a [`Loaded`] input.
pub struct Baked<'l> {
    pub result: BakeResult,
    pub bent: Option<BentNormals>,
    pub thickness: Option<Thickness>,
    pub fit: Option<FitStats>,
    /// The transfer from HIGH (for the front end's texel bakes too).
    pub transfer: Option<Transfer<'l>>,
    /// How the vertices found HIGH.
    pub vertex_transfer: Option<TransferCounts>,
    solve_memory: Option<PhaseMemory>,
    solve_usage: Option<PhaseUsage>,
}

/// A monitor of one stage, reporting to the job's [`Watch`].
struct Stage<'a>(&'a dyn Watch);

impl Monitor for Stage<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.progress(done, total)
    }
    fn cancelled(&self) -> bool {
        self.0.cancelled()
    }
}

impl Plan {
    /// Reads and orients the input (and HIGH): everything before the bake. The warnings about
    /// the meshes are then in [`Loaded::warnings`], after the plan's own.
    pub fn load(self) -> Result<Loaded, JobError> {
        let t = Instant::now();
        let pool = self.thread_pool()?;
        let mut plan = self;
        let request = &mut plan.request;
        let (load, o) = (request.load, request.orientation);
        let input = std::mem::replace(&mut request.input, Input::Path(Default::default()));
        let ReadMesh {
            name,
            mesh,
            source: gltf_source,
            oriented,
            warnings: notices,
        } = read_oriented(input, &load, request.keep_gltf_source, o)?;
        let load_seconds = t.elapsed().as_secs_f64();
        let mut warnings = plan.warnings.clone();
        warnings.extend(notices);
        // HIGH's input is taken too; its cage stays in the plan.
        let high = match &mut plan.request.products.from {
            Some(from) => {
                let input = std::mem::replace(&mut from.input, Input::Path(Default::default()));
                let high = read_oriented(input, &load, false, o)?;
                warnings.extend(high.warnings);
                Some((high.name, high.mesh))
            }
            None => None,
        };
        Ok(Loaded {
            plan,
            name,
            mesh,
            gltf_source,
            oriented,
            high,
            load_seconds,
            warnings,
            pool,
        })
    }
}

/// What makes a generated scene of about N vertices.
type MakeScene = fn(usize) -> Mesh;

/// The generated scenes an input path can name, by prefix, and what makes them.
const GENERATED: [(&str, MakeScene); 2] = [
    ("synthetic:", mesh::synthetic::spheres),
    ("terrain:", mesh::synthetic::terrain),
];

/// Whether `path` names a generated scene (`synthetic:N`, `terrain:N`) rather than a file.
pub fn is_generated(path: &std::path::Path) -> bool {
    let text = path.to_string_lossy();
    GENERATED.iter().any(|(prefix, _)| text.starts_with(prefix))
}

/// Reads and orients `input`: its name, the mesh, its glTF source (with `keep_gltf_source`),
/// what orientation did and the warnings about it.
fn read_oriented(
    input: Input,
    load: &LoadOptions,
    keep_gltf_source: bool,
    o: super::Orientation,
) -> Result<ReadMesh, JobError> {
    let name = input.name();
    let (mut mesh, source) = read(input, load, keep_gltf_source)?;
    let (oriented, notices) = notice::orient(&mut mesh, o.flip_normals, o.policy);
    let warnings = notices
        .into_iter()
        .map(|notice| Warning::Mesh {
            input: name.clone(),
            notice,
        })
        .collect();
    Ok(ReadMesh {
        name,
        mesh,
        source,
        oriented,
        warnings,
    })
}

/// A mesh read and oriented ([`read_oriented`]).
struct ReadMesh {
    name: String,
    mesh: Mesh,
    source: Option<GltfSource>,
    oriented: Oriented,
    warnings: Vec<Warning>,
}

/// Reads an input: a mesh file, a generated scene (`synthetic:N`, `terrain:N`) or the mesh
/// given; with `keep_gltf_source`, a glTF file's source comes with it. (Not oriented: the
/// front ends' other commands, `compare` and `merge`, read meshes through it too.)
pub fn read(
    input: Input,
    load: &LoadOptions,
    keep_gltf_source: bool,
) -> Result<(Mesh, Option<GltfSource>), JobError> {
    let path = match input {
        Input::Mesh { mesh, .. } => return Ok((*mesh, None)),
        Input::Path(path) => path,
    };
    let text = path.to_str().unwrap_or("");
    let generated = GENERATED
        .into_iter()
        .find_map(|(prefix, make)| text.strip_prefix(prefix).map(|n| (prefix, n, make)));
    if let Some((prefix, n, make)) = generated {
        let n: usize = n
            .parse()
            .map_err(|_| JobError::Request(format!("{text}: expected {prefix}<vertices>")))?;
        if n > load.max_vertices {
            return Err(JobError::Request(format!(
                "{text}: {n} vertices is more than the limit of {} (see --max-elements)",
                load.max_vertices
            )));
        }
        return Ok((make(n), None));
    }
    Ok(if keep_gltf_source {
        mesh::load_with_source(&path, load)?
    } else {
        (mesh::load(&path, load)?, None)
    })
}

/// A bake error of the mesh named `name`; a mesh without elements says why.
pub(super) fn bake_error(name: &str, mesh: &Mesh, e: BakeError) -> JobError {
    match e {
        BakeError::NoElements => {
            JobError::Input(format!("{name}: {e}: {}", bake::why_no_elements(mesh)))
        }
        BakeError::InvalidOption(_) => JobError::Request(e.to_string()),
        BakeError::Cancelled => JobError::Cancelled,
    }
}

impl Loaded {
    /// The plan's warnings and those about the meshes read, in that order.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The plan this input was loaded by.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The pool of the request's worker threads, for the front end's own stages (texture maps).
    pub fn pool(&self) -> &rayon::ThreadPool {
        &self.pool
    }

    /// The per-vertex bake the products choose, then thickness when asked for; `watch` hears
    /// each stage (`baking`, `thickness`).
    pub fn bake(&self, watch: &dyn Watch) -> Result<Baked<'_>, JobError> {
        let (mesh, options) = (&self.mesh, self.plan.options());
        let products = &self.plan.request().products;
        let fail = |e| bake_error(&self.name, mesh, e);
        watch.stage("baking");
        let solve_memory = if self.plan.request().measure_memory {
            PhaseMemory::begin()
        } else {
            None
        };
        let transfer = self.transfer()?;
        let stage = Stage(watch);
        let mut baked = self
            .pool
            .install(|| solve(mesh, options, products, transfer, &stage))
            .map_err(fail)?;
        baked.solve_usage = solve_memory.as_ref().and_then(|m| m.usage());
        baked.solve_memory = solve_memory;
        watch.finished();
        if products.thickness {
            watch.stage("thickness");
            let t = self
                .pool
                .install(|| bake::bake_thickness(mesh, options, &stage))
                .map_err(fail)?;
            baked.thickness = Some(t);
            watch.finished();
        }
        Ok(baked)
    }

    /// The transfer from HIGH within the cage, when there is one.
    fn transfer(&self) -> Result<Option<Transfer<'_>>, JobError> {
        let (Some((high_name, high)), Some(from)) =
            (&self.high, &self.plan.request().products.from)
        else {
            return Ok(None);
        };
        let cage = from.cage.distance(self.mesh.scene_length());
        Transfer::new(high, cage).map(Some).map_err(|e| match e {
            BakeError::NoElements => bake_error(high_name, high, e),
            e => JobError::Input(format!("{high_name}: {e}")),
        })
    }

    /// The report of the bake: the input, options, counts, times and memory of the load and
    /// the per-vertex bake; the front end adds its outputs (textures, written files, times).
    pub fn report(&self, baked: &Baked<'_>) -> Report {
        let options = self.plan.options();
        let mut report = Report::new(&self.name, &self.mesh, options, &baked.result);
        report.threads = self.pool.current_num_threads();
        report.seconds.load = self.load_seconds;
        report.preset = self.plan.preset().to_string();
        report.orientation = Some(self.oriented.analysis);
        report.flipped = self.oriented.flipped;
        report.peak_rss_bytes = baked
            .solve_memory
            .as_ref()
            .map_or_else(crate::report::memory::peak_rss_bytes, |m| m.process_peak());
        report.solve_peak_rss_bytes = baked.solve_usage.map(|u| u.peak);
        report.solve_added_rss_bytes = baked.solve_usage.map(|u| u.added);
        report.vertex_fit = baked.fit;
        report.bent_normals = baked.bent.as_ref().map(|b| b.stats);
        report.thickness = baked.thickness.as_ref().map(|t| t.stats);
        if let (Some(t), Some(from)) = (&baked.transfer, &self.plan.request().products.from) {
            report.transfer = Some(TransferReport {
                high: self.high.as_ref().map_or_else(String::new, |h| h.0.clone()),
                cage: t.cage,
                cage_spec: match from.cage {
                    transfer::Cage::Auto => "auto".to_string(),
                    transfer::Cage::Distance(d) => d.to_string(),
                },
                vertices: baked.vertex_transfer.unwrap_or_default(),
                texels: None,
            });
        }
        report
    }
}

/// The vertex bake the products choose: from HIGH, with bent normals, by the least-squares
/// fit, or the plain bake.
fn solve<'l>(
    mesh: &Mesh,
    options: &BakeOptions,
    products: &Products,
    transfer: Option<Transfer<'l>>,
    progress: &dyn Monitor,
) -> Result<Baked<'l>, BakeError> {
    let of = |result| Baked {
        result,
        bent: None,
        thickness: None,
        fit: None,
        transfer: None,
        vertex_transfer: None,
        solve_memory: None,
        solve_usage: None,
    };
    Ok(if let Some(t) = transfer {
        let r = transfer::bake_transfer_with(mesh, &t, options, progress)?;
        Baked {
            vertex_transfer: Some(r.counts),
            transfer: Some(t),
            ..of(BakeResult {
                accessibility: r.accessibility,
                stats: r.stats,
            })
        }
    } else if products.bent_normals {
        let (r, b) = bake::bake_with_bent_normals(mesh, options, progress)?;
        Baked {
            bent: Some(b),
            ..of(r)
        }
    } else if products.vertex_fit == VertexFit::LeastSquares {
        let fit = FitOptions {
            samples_per_area: products.samples_per_area,
            ..FitOptions::default()
        };
        let (r, stats) = bake::fit::bake_least_squares(mesh, options, &fit, progress)?;
        Baked {
            fit: Some(stats),
            ..of(r)
        }
    } else {
        of(bake::bake_with_progress(mesh, options, progress)?)
    })
}
