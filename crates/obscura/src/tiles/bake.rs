//! Baking one tile: its receivers' values, bit-identical to a bake of the whole mesh, as a
//! [`Part`].

use super::halo::{self, Scope, TileMesh};
use super::identity::{Identity, OptionsRecord};
use super::part::{Part, PartHeader, PartStats};
use super::{plan, TileError, TileId};
use crate::bake::{self, BakeOptions, BakeStats, Quantity};
use crate::element::{Elements, Frame, Job};
use crate::mesh::Mesh;
use crate::progress::Progress;

/// What a tile bake is given besides its mesh: which tile, the options, the input's identity
/// (recorded in the part) and where its progress goes.
#[derive(Clone, Copy)]
pub struct TileTask<'a> {
    pub tile: TileId,
    pub options: &'a BakeOptions,
    pub identity: &'a Identity,
    pub progress: Progress<'a>,
}

impl TileTask<'_> {
    /// An error for a bad tile number or bad options.
    fn check(&self) -> Result<(), TileError> {
        self.tile.check()?;
        self.options.validate()?;
        Ok(())
    }
}

/// Bakes the receivers of tile `task.tile` of a whole mesh in memory: the tile is found by
/// [`plan::assign`], the task loads what [`halo::scope`] says (a halo for rays at a finite
/// range, the whole mesh otherwise).
pub fn bake_tile(mesh: &Mesh, task: TileTask<'_>) -> Result<Part, TileError> {
    task.check()?;
    let (tile, options) = (task.tile, task.options);
    let assignment = plan::assign(&mesh.positions, tile.count);
    match halo::scope(options, mesh.scene_length()) {
        Scope::Halo(reach) => {
            let tm = halo::extract(mesh, &assignment, tile.index, Some(reach));
            drop(assignment);
            bake_tile_mesh(&tm, task)
        }
        Scope::Whole => {
            let wanted: Vec<bool> = assignment
                .iter()
                .map(|&t| t as usize == tile.index)
                .collect();
            drop(assignment);
            let vertices: Vec<u32> = (0..mesh.positions.len() as u32)
                .filter(|&v| wanted[v as usize])
                .collect();
            let (values, stats) = if vertices.is_empty() {
                (Vec::new(), None)
            } else {
                let r = bake::bake_subset(mesh, options, &wanted, task.progress)?;
                let values = vertices
                    .iter()
                    .map(|&v| r.accessibility[v as usize])
                    .collect();
                (values, Some(r.stats))
            };
            let loaded = (mesh.triangles.len(), mesh.positions.len());
            let (lo, hi) = mesh.bounds();
            let frame = Frame::of_bounds(lo, hi, !mesh.positions.is_empty());
            Ok(part(
                task,
                (frame, mesh.positions.len()),
                vertices,
                values,
                stats,
                loaded,
            ))
        }
    }
}

/// [`bake_tile`] of a file, for drivers that hand a task a path: loads it, orients it as
/// `obscura bake` does ([`crate::mesh::orientation::orient`] with these flags) and records
/// [`Identity::of_file`], so that its part joins the CLI's parts of the same input.
pub fn bake_file_tile(
    path: &std::path::Path,
    tile: TileId,
    options: &BakeOptions,
    load: &crate::mesh::LoadOptions,
    (flip_normals, policy): (bool, crate::mesh::orientation::Policy),
    progress: Progress<'_>,
) -> Result<Part, TileError> {
    let identity = Identity::of_file(path, flip_normals, policy).map_err(TileError::io(path))?;
    let mut mesh = crate::mesh::load(path, load).map_err(|e| TileError::Load(e.to_string()))?;
    crate::mesh::orientation::orient(&mut mesh, flip_normals, policy);
    let task = TileTask {
        tile,
        options,
        identity: &identity,
        progress,
    };
    bake_tile(&mesh, task)
}

/// Bakes the receivers of a [`TileMesh`] (from [`halo::extract`] or a chunk file) with the ray
/// tracer, in the whole mesh's frame (which makes every receiver's position and normal, and
/// so its rays, the whole mesh's) and with the whole mesh's vertex indices.
/// Only for the options whose [`halo::scope`] is a halo or the tile mesh holds every triangle.
pub fn bake_tile_mesh(tm: &TileMesh, task: TileTask<'_>) -> Result<Part, TileError> {
    task.check()?;
    let mut elements = Elements::from_mesh_in(&tm.mesh, tm.frame);
    let order: Vec<u32> = (0..elements.len() as u32)
        .filter(|&k| tm.receiver[elements.vertex[k as usize] as usize])
        .collect();
    // Results by input vertex: local indices become the whole mesh's.
    for v in elements.vertex.iter_mut() {
        *v = tm.global[*v as usize];
    }
    elements.vertex_count = tm.vertex_count;
    let receivers = elements.permuted(&order);
    let vertices: Vec<u32> = tm
        .global
        .iter()
        .zip(&tm.receiver)
        .filter(|(_, &r)| r)
        .map(|(&g, _)| g)
        .collect();
    let mut values = vec![f32::NAN; vertices.len()];
    let stats = if receivers.is_empty() {
        None
    } else {
        let job = Job::new(&tm.mesh, &elements, &receivers, task.progress);
        let (v, stats) = bake::bake_receivers_on_mesh(job, task.options, Quantity::Ao)?.into_pair();
        for (&g, &a) in receivers.vertex.iter().zip(&v) {
            // `vertices` is ascending.
            let i = vertices
                .binary_search(&g)
                .expect("a receiver is a tile vertex");
            values[i] = a;
        }
        Some(stats)
    };
    let loaded = (tm.mesh.triangles.len(), tm.mesh.positions.len());
    Ok(part(
        task,
        (tm.frame, tm.vertex_count),
        vertices,
        values,
        stats,
        loaded,
    ))
}

fn part(
    task: TileTask<'_>,
    (frame, vertex_count): (Frame, usize),
    vertices: Vec<u32>,
    values: Vec<f32>,
    stats: Option<BakeStats>,
    (loaded_triangles, loaded_vertices): (usize, usize),
) -> Part {
    let options = task.options;
    let s = stats.unwrap_or_default();
    let t = s.traversal;
    let stats = PartStats {
        elements: values.iter().filter(|v| !v.is_nan()).count(),
        loaded_triangles,
        loaded_vertices,
        range: options.range.distance(frame.scale()),
        scene_length: frame.scale(),
        pairs_evaluated: t.pairs_evaluated,
        nodes_visited: t.nodes_visited,
        nodes_culled_range: t.nodes_culled_range,
        nodes_culled_hemisphere: t.nodes_culled_hemisphere,
        nodes_aggregated: t.nodes_aggregated,
        rays_traced: s.rays.map_or(0, |r| r.rays_traced),
        vertices_skipped_open: s.rays.map_or(0, |r| r.vertices_skipped_open),
        max_rays_per_receiver: s.rays.map(|r| r.max_rays_per_receiver),
        build_seconds: s.build_seconds,
        solve_seconds: s.solve_seconds,
    };
    Part {
        header: PartHeader {
            identity: task.identity.clone(),
            options: OptionsRecord::of(options),
            tile: task.tile,
            vertex_count,
            count: vertices.len(),
            stats,
        },
        vertices,
        values,
    }
}
