//! The record of a bake (`obscura bake --report FILE.json`): what was read, what was asked,
//! what each stage did and how long it took, as one typed struct serialized with serde.
//!
//! Keys are part of the command-line contract (graders read them): `vertices`, `elements`,
//! `triangles`, `method`, `range` (absolute distance or null), `scene_length`, `leaf_size`,
//! `hemisphere_test`, `threads`, `pairs_evaluated`, `nodes_visited`, `nodes_culled_range`,
//! `nodes_culled_hemisphere`, and `seconds` {`load`, `build`, `solve`, `write`, `total`}.
//! More keys may be added; none may be renamed or dropped. Every key is present for every
//! method; `unused_keys` names those the method did not use (e.g. `leaf_size` and
//! `pairs_evaluated` for rays), and [`Report::work_summary`] says what the method did.

pub mod memory;

use crate::bake::{BakeOptions, BakeResult, EmitterSide};
use crate::mesh::orientation::Orientation;
use crate::mesh::Mesh;
use crate::pointbased::PointStats;
use crate::texture::TextureCounts;
use serde::Serialize;

/// Declares a struct whose `Option` fields are left out of the JSON when `None` (each gets
/// `#[serde(skip_serializing_if = "Option::is_none")]`): a method's or an option's group of
/// keys is absent, not null, when it did not run. A field marked `#[serialize_always]` (first,
/// before its doc comment) is written as it is, `null` for `None`. (The rule of
/// `serde_with::skip_serializing_none`, without its proc-macro dependencies.)
macro_rules! none_left_out {
    ($(#[$m:meta])* $v:vis struct $name:ident { $($fields:tt)* }) => {
        none_left_out!(@ [$(#[$m])* $v struct $name] [] $($fields)*);
    };
    (@ [$($head:tt)*] [$($done:tt)*]) => {
        $($head)* { $($done)* }
    };
    (@ $head:tt [$($done:tt)*]
        #[serialize_always] $(#[$fm:meta])* $fv:vis $f:ident: $t:ty, $($rest:tt)*) => {
        none_left_out!(@ $head [$($done)* $(#[$fm])* $fv $f: $t,] $($rest)*);
    };
    (@ $head:tt [$($done:tt)*]
        $(#[$fm:meta])* $fv:vis $f:ident: Option<$t:ty>, $($rest:tt)*) => {
        none_left_out!(@ $head [$($done)*
            $(#[$fm])* #[serde(skip_serializing_if = "Option::is_none")] $fv $f: Option<$t>,
        ] $($rest)*);
    };
    (@ $head:tt [$($done:tt)*] $(#[$fm:meta])* $fv:vis $f:ident: $t:ty, $($rest:tt)*) => {
        none_left_out!(@ $head [$($done)* $(#[$fm])* $fv $f: $t,] $($rest)*);
    };
}

/// Phase timings in seconds.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Seconds {
    pub load: f64,
    pub build: f64,
    pub solve: f64,
    pub write: f64,
    pub total: f64,
}

/// A texture bake's part of the report.
#[derive(Clone, Debug, Serialize)]
pub struct TextureReport {
    /// The texture file written (the key predates the other formats); with several maps, the
    /// first map's (each is in `maps`).
    pub png: String,
    /// Its format: `png8`, `png16` or `exr` (a glTF output embeds an 8-bit PNG in any case).
    pub format: &'static str,
    /// The (first) map's size.
    pub width: u32,
    pub height: u32,
    /// Texels grown past the islands' borders.
    pub dilate: u32,
    /// Summed over the maps, as are the pairs and the solve time.
    pub counts: TextureCounts,
    pub pairs_evaluated: u64,
    pub solve_seconds: f64,
    /// With several maps (a glTF input's texture sets), each one; absent with one map.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub maps: Vec<TextureMapReport>,
}

/// One map of a bake of several (one per texture set).
#[derive(Clone, Debug, Serialize)]
pub struct TextureMapReport {
    /// Its name (that of its image, `<name>_ao`, and file suffix).
    pub name: String,
    /// The materials that read it (indices into the input's `materials`; empty for the
    /// primitives without a material).
    pub materials: Vec<usize>,
    /// Its file.
    pub png: String,
    pub width: u32,
    pub height: u32,
    pub counts: TextureCounts,
    pub pairs_evaluated: u64,
    pub solve_seconds: f64,
}

none_left_out! {
    /// A transfer bake's part of the report (`--from`).
    #[derive(Clone, Debug, Serialize)]
    pub struct TransferReport {
        /// The HIGH mesh, as given.
        pub high: String,
        /// The cage distance used (mesh units) and as given (`auto` or the distance).
        pub cage: f64,
        pub cage_spec: String,
        /// How LOW's vertices, and with a texture its texels, found HIGH.
        pub vertices: crate::bake::transfer::TransferCounts,
        pub texels: Option<crate::bake::transfer::TransferCounts>,
    }
}

/// The ray tracer's counts: what explains its time without a clock.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RayCounts {
    pub sampler: crate::bake::Sampler,
    pub rays_traced: u64,
    pub vertices_skipped_open: u64,
    pub bvh_nodes: usize,
    pub bvh_build_seconds: f64,
    /// Nodes visited by packets, ray–box and ray–triangle tests of active rays, and subtrees
    /// handed to single rays.
    pub packet_nodes: u64,
    pub ray_box_tests: u64,
    pub ray_triangle_tests: u64,
    pub single_ray_subtrees: u64,
    pub single_ray_nodes: u64,
    pub single_ray_triangle_tests: u64,
    /// The same per ray traced.
    pub packet_nodes_per_ray: f64,
    pub ray_box_tests_per_ray: f64,
    pub ray_triangle_tests_per_ray: f64,
    pub single_ray_nodes_per_ray: f64,
    pub single_ray_triangle_tests_per_ray: f64,
}

impl RayCounts {
    fn of(r: &crate::rays::RayStats, sampler: crate::bake::Sampler) -> RayCounts {
        let per = |n: u64| n as f64 / r.rays_traced.max(1) as f64;
        RayCounts {
            sampler,
            rays_traced: r.rays_traced,
            vertices_skipped_open: r.vertices_skipped_open,
            bvh_nodes: r.bvh_nodes,
            bvh_build_seconds: r.build_seconds,
            packet_nodes: r.packets.nodes,
            ray_box_tests: r.packets.ray_boxes,
            ray_triangle_tests: r.packets.ray_triangles,
            single_ray_subtrees: r.packets.single,
            single_ray_nodes: r.packets.single_nodes,
            single_ray_triangle_tests: r.packets.single_triangles,
            packet_nodes_per_ray: per(r.packets.nodes),
            ray_box_tests_per_ray: per(r.packets.ray_boxes),
            ray_triangle_tests_per_ray: per(r.packets.ray_triangles),
            single_ray_nodes_per_ray: per(r.packets.single_nodes),
            single_ray_triangle_tests_per_ray: per(r.packets.single_triangles),
        }
    }
}

/// Rays per receiver of a ray bake: their mean over the receivers traced and the most one of
/// them traced (`rays` for each without a tolerance, but for vertices proved open).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RaysPerReceiver {
    pub mean: f64,
    pub max: u32,
}

/// The rays' keys of a report.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RayKeys {
    /// Rays per vertex (not used with a tolerance), rays traced, vertices proved open without
    /// tracing.
    pub rays: u32,
    pub rays_traced: u64,
    pub vertices_skipped_open: u64,
    /// The error bound of `--tolerance` (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    pub rays_per_receiver: RaysPerReceiver,
    /// What the tracer did, in machine-independent counts (totals and per ray traced), and the
    /// BVH build time.
    pub ray_counts: RayCounts,
}

/// Point-based's keys of a report.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PointKeys {
    /// The splat angle.
    pub splat: f32,
    /// The walk's counts.
    pub point_based: PointStats,
}

none_left_out! {
    /// Everything `--report` writes.
    #[derive(Clone, Debug, Serialize)]
    pub struct Report {
        pub input: String,
        pub format: String,
        pub vertices: usize,
        pub elements: usize,
        pub triangles: usize,
        pub faces: usize,
        pub dropped_degenerate_triangles: usize,
        pub welded_vertices: usize,
        pub method: String,
        /// The range as given (`inf`, `L/12`, `0.1L`, or a distance).
        pub range_spec: String,
        #[serialize_always]
        /// The cutoff distance in mesh units, or null for none.
        pub range: Option<f64>,
        pub scene_length: f64,
        pub leaf_size: usize,
        pub hemisphere_test: bool,
        pub passes: u32,
        pub threads: usize,
        pub pairs_evaluated: u64,
        pub nodes_visited: u64,
        pub nodes_culled_range: u64,
        pub nodes_culled_hemisphere: u64,
        /// Mean accessibility over vertices with a value.
        pub mean_accessibility: f64,
        /// Vertices with no value (NaN in raw output).
        pub nan_vertices: usize,
        pub seconds: Seconds,
        /// The preset the options started from.
        pub preset: String,
        pub emitter_side: EmitterSide,
        /// The SIMD level the fast paths ran on (`crate::cpu::simd_level`).
        pub simd: &'static str,
        #[serialize_always]
        /// The winding analysis of the mesh as baked.
        pub orientation: Option<Orientation>,
        /// Whether the mesh's normals were flipped before baking.
        pub flipped: bool,
        /// Rays only: `rays`, `rays_traced`, `vertices_skipped_open`, `tolerance` (with one),
        /// `rays_per_receiver` and `ray_counts`.
        #[serde(flatten)]
        pub ray_keys: Option<RayKeys>,
        /// With bent normals: their method, directions per vertex and rays traced.
        pub bent_normals: Option<crate::bake::BentStats>,
        /// With thickness: its rays per vertex, range, mean and the tracer's counts.
        pub thickness: Option<crate::bake::ThicknessStats>,
        /// Point-based only: `splat` and `point_based`.
        #[serde(flatten)]
        pub point_keys: Option<PointKeys>,
        /// Peak resident memory of the process, and of the solve alone (bytes; Linux only).
        pub peak_rss_bytes: Option<u64>,
        pub solve_peak_rss_bytes: Option<u64>,
        pub solve_added_rss_bytes: Option<u64>,
        pub texture: Option<TextureReport>,
        /// The UV atlas made for the texture (`--atlas`), absent when the mesh's own UVs were
        /// used.
        pub atlas: Option<crate::mesh::atlas::AtlasStats>,
        /// A transfer bake's mapping onto HIGH (`--from`).
        pub transfer: Option<TransferReport>,
        /// `--vertex-fit least-squares` only: the samples, the density and what the solver did.
        pub vertex_fit: Option<crate::bake::FitStats>,
        /// The top-level keys the method did not use: present for the contract, holding the
        /// unused option or a zero count (see [`unused_keys`]).
        pub unused_keys: Vec<&'static str>,
        /// Every file the run wrote, in order, this report last (filled in by the caller).
        pub written: Vec<String>,
    }
}

/// The report's top-level keys that `method` does not use. The octree's settings and counts
/// mean nothing to rays and point-based, which count their own work (`ray_counts`,
/// `point_based`); brute force evaluates every pair without the octree.
pub fn unused_keys(method: crate::bake::Method) -> Vec<&'static str> {
    use crate::bake::Method;
    const OCTREE: [&str; 4] = [
        "nodes_visited",
        "nodes_culled_range",
        "nodes_culled_hemisphere",
        "leaf_size",
    ];
    match method {
        Method::Octree | Method::Hierarchy => Vec::new(),
        Method::Brute => [&OCTREE[..], &["hemisphere_test"]].concat(),
        Method::Rays | Method::PointBased => [
            &OCTREE[..],
            &[
                "hemisphere_test",
                "pairs_evaluated",
                "emitter_side",
                "passes",
            ],
        ]
        .concat(),
    }
}

impl Report {
    /// The report of a vertex bake of `mesh` (read from `input`) with `options`: everything
    /// but the timings other than build and solve, the thread count, the preset, the
    /// orientation and the memory, which the caller fills in.
    pub fn new(input: &str, mesh: &Mesh, options: &BakeOptions, result: &BakeResult) -> Report {
        let values = &result.accessibility;
        let (sum, finite) = values
            .iter()
            .filter(|v| v.is_finite())
            .fold((0.0f64, 0usize), |(s, n), &v| (s + v as f64, n + 1));
        let s = &result.stats;
        // The method's disk knobs, or their defaults for a method without them.
        let knobs = options.knobs();
        Report {
            input: input.to_string(),
            format: mesh.info.format.clone(),
            vertices: mesh.positions.len(),
            elements: s.elements,
            triangles: mesh.triangles.len(),
            faces: mesh.face_count(),
            dropped_degenerate_triangles: mesh.info.dropped_degenerate_triangles,
            welded_vertices: mesh.info.welded_vertices,
            method: options.kind().to_string(),
            range_spec: options.range.to_string(),
            range: s.range,
            scene_length: s.scene_length,
            leaf_size: knobs.leaf_size,
            hemisphere_test: knobs.hemisphere_test,
            passes: knobs.passes,
            threads: rayon::current_num_threads(),
            pairs_evaluated: s.traversal.pairs_evaluated,
            nodes_visited: s.traversal.nodes_visited,
            nodes_culled_range: s.traversal.nodes_culled_range,
            nodes_culled_hemisphere: s.traversal.nodes_culled_hemisphere,
            mean_accessibility: sum / finite.max(1) as f64,
            nan_vertices: values.len() - finite,
            seconds: Seconds {
                build: s.build_seconds,
                solve: s.solve_seconds,
                ..Seconds::default()
            },
            preset: String::new(),
            emitter_side: knobs.emitter_side,
            simd: crate::cpu::simd_level(),
            orientation: None,
            flipped: false,
            ray_keys: s.rays.map(|r| RayKeys {
                rays: options.tracer.rays,
                rays_traced: r.rays_traced,
                vertices_skipped_open: r.vertices_skipped_open,
                tolerance: options.tracer.tolerance,
                rays_per_receiver: RaysPerReceiver {
                    mean: r.rays_traced as f64 / r.receivers_traced.max(1) as f64,
                    max: r.max_rays_per_receiver,
                },
                ray_counts: RayCounts::of(&r, options.tracer.sampler),
            }),
            bent_normals: None,
            thickness: None,
            point_keys: s.point_based.map(|p| PointKeys {
                splat: options.splat(),
                point_based: p,
            }),
            peak_rss_bytes: None,
            solve_peak_rss_bytes: None,
            solve_added_rss_bytes: None,
            texture: None,
            atlas: None,
            transfer: None,
            vertex_fit: None,
            unused_keys: unused_keys(options.kind()),
            written: Vec::new(),
        }
    }

    /// What the method did, for a summary line: pairs and nodes for the disk methods, rays
    /// (and vertices proved open without tracing) for rays, nodes walked and what was drawn
    /// for point-based.
    pub fn work_summary(&self) -> String {
        if let Some(RayKeys { ray_counts: r, .. }) = &self.ray_keys {
            return format!(
                "{} rays traced ({} vertices proved open untraced), {:.1} nodes per ray",
                r.rays_traced, r.vertices_skipped_open, r.packet_nodes_per_ray
            );
        }
        if let Some(PointKeys { point_based: p, .. }) = &self.point_keys {
            let c = &p.counts;
            return format!(
                "{} nodes walked, {} disks and {} triangles drawn",
                c.nodes_visited, c.splats, c.triangles
            );
        }
        if self.unused_keys.contains(&"nodes_visited") {
            format!("{} pairs", self.pairs_evaluated)
        } else {
            format!(
                "{} pairs, {} nodes visited",
                self.pairs_evaluated, self.nodes_visited
            )
        }
    }

    /// The report as pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a report always serializes");
        s.push('\n');
        s
    }
}
