//! Flags → the library's [`BakeRequest`], its errors → exit codes, its warnings → stderr, and
//! its stages → progress bars: all `bake`, `tile` and `batch` know of the job's rules is here,
//! the rules themselves are `obscura::job`'s.

use crate::cli::{BakeArgs, OptionArgs};
use crate::failure::Failure;
use crate::progress::Bar;
use obscura::bake::Grouping;
use obscura::job::{self, BakeRequest, Choices, FromHigh, Input, JobError, Orientation, Warning};
use obscura::mesh::LoadOptions;
use std::path::Path;
use std::sync::RwLock;

/// The options as the flags name them.
pub fn choices(o: &OptionArgs) -> Choices {
    Choices {
        preset: o.preset,
        method: o.method,
        range: o.range,
        rays: o.rays,
        sampler: o.sampler,
        tolerance: o.tolerance,
        theta: o.theta,
        splat: o.splat,
        leaf_size: o.leaf_size,
        hemisphere_test: !o.no_hemisphere_test,
        grouping: if o.per_receiver {
            Some(Grouping::PerReceiver)
        } else {
            o.group.map(Grouping::PerNode)
        },
        passes: o.passes,
        combine: o.combine,
        emitter_side: o.emitter_side,
    }
}

/// The loaders' limits of the flags.
pub fn load_options(o: &OptionArgs) -> LoadOptions {
    LoadOptions {
        max_vertices: o.max_elements,
        ..LoadOptions::default()
    }
}

/// The request of `obscura bake INPUT` with these flags (`keep_gltf_source`: the input's glTF
/// scene is needed, to be rebuilt or for its texture spaces).
pub fn of_bake(args: &BakeArgs, input: &Path, keep_gltf_source: bool) -> BakeRequest {
    let mut r = of_options(input, &args.options, args.threads);
    r.keep_gltf_source = keep_gltf_source;
    r.measure_memory = true;
    let p = &mut r.products;
    p.bent_normals = args.bent_normals.is_some();
    p.thickness = args.thickness.is_some();
    p.bent_normals_map = args.bent_normals_texture.is_some();
    p.thickness_map = args.thickness_texture.is_some();
    p.vertex_fit = args.vertex_fit;
    p.samples_per_area = args.samples_per_area;
    p.texture = crate::texture::request(args);
    p.from = args.from.as_ref().map(|high| FromHigh {
        input: Input::Path(high.clone()),
        cage: args.cage.unwrap_or_default(),
    });
    r
}

/// A per-vertex request for `input` with the option flags `o` and `threads`.
pub fn of_options(input: &Path, o: &OptionArgs, threads: Option<u32>) -> BakeRequest {
    let mut r = BakeRequest::new(Input::Path(input.to_path_buf()));
    r.load = load_options(o);
    r.orientation = Orientation {
        flip_normals: o.flip_normals,
        policy: o.orientation,
    };
    r.choices = choices(o);
    r.threads = threads.map(|n| n as usize);
    r
}

/// INPUT read and oriented by the job, for a command that bakes nothing itself (`merge`,
/// `compare`, `tile`); the job's warnings about it are the caller's to print.
pub fn load_oriented(
    input: &Path,
    load: LoadOptions,
    orientation: Orientation,
) -> Result<job::Loaded, Failure> {
    let mut r = BakeRequest::new(Input::Path(input.to_path_buf()));
    r.load = load;
    r.orientation = orientation;
    plan(r)?.load().map_err(failure)
}

/// The plan of a request, or the failure that refuses it.
pub fn plan(request: BakeRequest) -> Result<job::Plan, Failure> {
    job::Plan::try_from(request).map_err(failure)
}

/// A job's error as a failure: the request's or the input's fault is exit code 2.
pub fn failure(e: JobError) -> Failure {
    if e.is_usage() {
        Failure::input(e.to_string())
    } else {
        Failure::runtime(e.to_string())
    }
}

/// Prints `warnings` on stderr, each at its level (nothing under `--quiet`).
pub fn print_warnings(warnings: &[Warning], quiet: bool) {
    if !quiet {
        for w in warnings {
            eprintln!("{}", w.cli_line());
        }
    }
}

/// A progress bar for each stage of a job (none under `--quiet` or off a terminal).
pub struct BarWatch {
    quiet: bool,
    bar: RwLock<Option<Bar>>,
}

impl BarWatch {
    pub fn new(quiet: bool) -> BarWatch {
        BarWatch {
            quiet,
            bar: RwLock::new(None),
        }
    }
}

impl job::Watch for BarWatch {
    fn stage(&self, name: &str) {
        let mut bar = self.bar.write().unwrap_or_else(|e| e.into_inner());
        *bar = Some(Bar::new(name, self.quiet));
    }
    fn progress(&self, done: u64, total: u64) {
        if let Some(bar) = &*self.bar.read().unwrap_or_else(|e| e.into_inner()) {
            bar.update(done, total)
        }
    }
    fn finished(&self) {
        let mut bar = self.bar.write().unwrap_or_else(|e| e.into_inner());
        if let Some(bar) = bar.take() {
            bar.finish()
        }
    }
    fn warning(&self, warning: &Warning) {
        print_warnings(std::slice::from_ref(warning), self.quiet)
    }
}
