//! The split of a mesh into tiles: a deterministic k-d split of its vertices, balanced by
//! vertex count.
//!
//! Tile `k` of `n` is found by splitting the vertices (all of them, used by a triangle or not)
//! recursively: a set meant for `m` tiles is cut across the longest axis of its bounding box
//! so that the first ⌊m/2⌋/m of its vertices (ordered by that coordinate, ties by vertex index)
//! go to the first ⌊m/2⌋ tiles. The order is total, so the split depends only on the positions
//! and `n`, never on the machine, the thread count or the order of work; tile sizes differ by
//! at most one vertex per level of the split.

/// The tile of every vertex (`0..n`), for `n ≥ 1` tiles.
pub fn assign(positions: &[[f64; 3]], n: usize) -> Vec<u32> {
    assert!(n >= 1, "at least one tile");
    let mut tile = vec![0u32; positions.len()];
    let mut ids: Vec<u32> = (0..positions.len() as u32).collect();
    split(positions, &mut ids, 0, n, &mut tile);
    tile
}

/// Assigns `ids` to tiles `first..first + count`.
fn split(positions: &[[f64; 3]], ids: &mut [u32], first: usize, count: usize, tile: &mut [u32]) {
    if count == 1 || ids.len() <= 1 {
        for &v in ids.iter() {
            tile[v as usize] = first as u32;
        }
        return;
    }
    let axis = longest_axis(positions, ids);
    let left = count / 2;
    let pivot = ids.len() * left / count;
    let key = |v: &u32| (positions[*v as usize][axis], *v);
    if pivot > 0 && pivot < ids.len() {
        ids.select_nth_unstable_by(pivot, |a, b| {
            let (ka, ia) = key(a);
            let (kb, ib) = key(b);
            ka.total_cmp(&kb).then(ia.cmp(&ib))
        });
    }
    let (lo, hi) = ids.split_at_mut(pivot);
    split(positions, lo, first, left, tile);
    split(positions, hi, first + left, count - left, tile);
}

/// The axis along which the positions of `ids` spread most (NaN coordinates are ignored;
/// ties go to the lower axis).
fn longest_axis(positions: &[[f64; 3]], ids: &[u32]) -> usize {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &v in ids {
        let p = positions[v as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = |a: usize| {
        let e = hi[a] - lo[a];
        if e.is_finite() {
            e
        } else {
            0.0
        }
    };
    let mut best = 0;
    for a in 1..3 {
        if extent(a) > extent(best) {
            best = a;
        }
    }
    best
}

/// The bounding box of the positions of the vertices assigned to tile `k` (`None` when the
/// tile is empty).
pub fn tile_bounds(positions: &[[f64; 3]], tile: &[u32], k: usize) -> Option<([f64; 3], [f64; 3])> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut any = false;
    for (p, _) in positions.iter().zip(tile).filter(|(_, &t)| t as usize == k) {
        any = true;
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    any.then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_are_balanced_and_cover_every_vertex_once() {
        let mesh = crate::mesh::synthetic::terrain(10_000);
        for n in [1, 2, 3, 7, 8] {
            let tile = assign(&mesh.positions, n);
            let mut counts = vec![0usize; n];
            for &t in &tile {
                counts[t as usize] += 1;
            }
            let (min, max) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
            assert!(max - min <= 3, "n = {n}: {counts:?}");
            assert_eq!(counts.iter().sum::<usize>(), mesh.positions.len());
        }
    }

    #[test]
    fn the_split_is_deterministic_and_spatial() {
        let mesh = crate::mesh::synthetic::terrain(5_000);
        let a = assign(&mesh.positions, 7);
        assert_eq!(a, assign(&mesh.positions, 7));
        // Two tiles of a height field: one side of a plane each.
        let two = assign(&mesh.positions, 2);
        let (lo0, hi0) = tile_bounds(&mesh.positions, &two, 0).unwrap();
        let (lo1, hi1) = tile_bounds(&mesh.positions, &two, 1).unwrap();
        let separated = (0..3).any(|a| hi0[a] <= lo1[a] || hi1[a] <= lo0[a]);
        assert!(separated, "{lo0:?}..{hi0:?} and {lo1:?}..{hi1:?} overlap");
    }

    #[test]
    fn coincident_and_nan_positions_still_split_by_index() {
        let positions = vec![[1.0, 1.0, 1.0]; 10]
            .into_iter()
            .chain([[f64::NAN, 0.0, 0.0]])
            .collect::<Vec<_>>();
        let tile = assign(&positions, 4);
        let mut counts = [0; 4];
        for &t in &tile {
            counts[t as usize] += 1;
        }
        assert_eq!(counts.iter().sum::<i32>(), 11);
        assert!(counts.iter().all(|&c| c >= 2), "{counts:?}");
    }
}
