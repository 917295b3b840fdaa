//! Joining parts: every tile of one plan exactly once, all baked from the same input with the
//! same options, into the per-vertex result of a whole bake.

use super::identity::Identity;
use super::part::Part;
use super::TileError;
use crate::bake::{BakeOptions, BakeResult, BakeStats, Method};
use crate::octree::traverse::TraversalStats;

/// The joined result, with the identity and options the parts agree on.
#[derive(Clone, Debug)]
pub struct Merged {
    pub result: BakeResult,
    pub identity: Identity,
    pub options: BakeOptions,
    /// Seconds of build and solve summed over the tiles, and the largest tile's share.
    pub tiles: usize,
}

/// Joins `parts` (any order). Refused, naming the part at fault: no parts, parts of different
/// inputs, options, contexts, vertex counts or tile counts, a tile missing or given twice, a
/// vertex in two tiles or in none. `expected_hash`, when given, must be every part's input
/// hash (the merge's input file).
pub fn merge(parts: &[Part], expected_hash: Option<&str>) -> Result<Merged, TileError> {
    let first = parts
        .first()
        .ok_or_else(|| TileError::Mismatch("no parts to merge".into()))?;
    let h = &first.header;
    if let Some(hash) = expected_hash {
        if h.identity.input_hash != hash {
            return Err(TileError::Mismatch(format!(
                "tile {} was baked from another input (hash {}, the input's is {hash})",
                h.tile, h.identity.input_hash
            )));
        }
    }
    let n = h.tile.count;
    let mut seen = vec![false; n];
    let mut values = vec![f32::NAN; h.vertex_count];
    let mut covered = vec![false; h.vertex_count];
    for p in parts {
        let q = &p.header;
        let differ = |what: &str| {
            TileError::Mismatch(format!(
                "tile {} differs from tile {} in its {what}: the parts come from different bakes",
                q.tile, h.tile
            ))
        };
        if q.identity.input_hash != h.identity.input_hash {
            return Err(differ("input (hash)"));
        }
        if q.identity.context != h.identity.context {
            return Err(differ("mesh preparation (orientation)"));
        }
        if q.options != h.options {
            return Err(differ("options"));
        }
        if q.vertex_count != h.vertex_count {
            return Err(differ("vertex count"));
        }
        if q.tile.count != n {
            return Err(differ("tile count"));
        }
        if std::mem::replace(&mut seen[q.tile.index], true) {
            return Err(TileError::Mismatch(format!("tile {} given twice", q.tile)));
        }
        for (&v, &a) in p.vertices.iter().zip(&p.values) {
            if std::mem::replace(&mut covered[v as usize], true) {
                return Err(TileError::Mismatch(format!(
                    "vertex {v} is in tile {} and in another tile",
                    q.tile
                )));
            }
            values[v as usize] = a;
        }
    }
    if let Some(k) = seen.iter().position(|&s| !s) {
        let missing = seen.iter().filter(|&&s| !s).count();
        return Err(TileError::Mismatch(format!(
            "{missing} of {n} tiles missing (the first: tile {k}/{n})"
        )));
    }
    if let Some(v) = covered.iter().position(|&c| !c) {
        return Err(TileError::Mismatch(format!(
            "vertex {v} is in no part (the parts are not one plan's)"
        )));
    }
    let options = h
        .options
        .options()
        .map_err(|e| TileError::Mismatch(format!("tile {}: {e}", h.tile)))?;
    Ok(Merged {
        result: BakeResult {
            accessibility: values,
            stats: summed(parts, &options),
        },
        identity: h.identity.clone(),
        options,
        tiles: n,
    })
}

/// The stats of the parts as one bake's: counts and seconds summed.
fn summed(parts: &[Part], options: &BakeOptions) -> BakeStats {
    let mut s = BakeStats::default();
    let (mut rays_traced, mut vertices_skipped_open) = (0, 0);
    let mut max_rays = 0;
    for p in parts {
        let q = &p.header.stats;
        s.elements += q.elements;
        s.range = q.range;
        s.scene_length = q.scene_length;
        s.traversal += TraversalStats {
            pairs_evaluated: q.pairs_evaluated,
            nodes_visited: q.nodes_visited,
            nodes_culled_range: q.nodes_culled_range,
            nodes_culled_hemisphere: q.nodes_culled_hemisphere,
            nodes_aggregated: q.nodes_aggregated,
        };
        s.build_seconds += q.build_seconds;
        s.solve_seconds += q.solve_seconds;
        rays_traced += q.rays_traced;
        vertices_skipped_open += q.vertices_skipped_open;
        max_rays = max_rays.max(q.max_rays_per_receiver.unwrap_or(0));
    }
    if options.kind() == Method::Rays {
        // A ray bake's build and solve are the BVH's build and the trace.
        s.rays = Some(crate::rays::RayStats {
            rays_traced,
            vertices_skipped_open,
            // A vertex receiver always has a normal: every element traced.
            receivers_traced: s.elements as u64,
            max_rays_per_receiver: max_rays,
            build_seconds: s.build_seconds,
            trace_seconds: s.solve_seconds,
            ..Default::default()
        });
    }
    if options.kind() == Method::PointBased {
        s.point_based = Some(crate::pointbased::PointStats::default());
    }
    s
}
