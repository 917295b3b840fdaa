//! The work of a range-limited disk sum, estimated before it runs, for progress and its ETA.
//!
//! With the paper's range cutoff (Wassenius, section 3: only emitters within the range `R`
//! count) the pairs a receiver costs are the emitters within `R` of it: many in a dense
//! neighbourhood, few on a sparse one, so counting finished receivers misjudges the time left
//! whenever density varies over the mesh (the first chunks in Morton order may be the slow
//! ones). This counts the emitters on a grid of cells of side `R/2` and gives each receiver
//! the emitters in the 33 cells whose centres lie within `R` of its cell's centre (a ball of
//! 33·(R/2)³ ≈ 1.01 × the ball of radius `R`), plus one for the receiver's own traversal. A
//! fixed factor between estimate and pairs (the hemisphere test, the octree's node tests)
//! cancels in the ETA, which is a ratio of work done to work left.
//!
//! Cost: one hash lookup per element to count, one per occupied cell's stencil, one per
//! finished receiver; memory: one entry per occupied cell (at `R = L/12` at most a few
//! thousand). Infinite range: every receiver meets every emitter, so the estimate is even and
//! [`Work::new`] answers `None` (count receivers).

use crate::element::Elements;
use std::collections::HashMap;

/// Cell offsets `(dx, dy, dz)` with `dx² + dy² + dz² ≤ 4`: centres within `2h = R`.
const STENCIL: [[i32; 3]; 33] = {
    let mut out = [[0; 3]; 33];
    let mut k = 0;
    let mut dx = -2;
    while dx <= 2 {
        let mut dy = -2;
        while dy <= 2 {
            let mut dz = -2;
            while dz <= 2 {
                if dx * dx + dy * dy + dz * dz <= 4 {
                    out[k] = [dx, dy, dz];
                    k += 1;
                }
                dz += 1;
            }
            dy += 1;
        }
        dx += 1;
    }
    out
};

/// Cells of side at least this (in the normalized frame, where the scene is about 1 across):
/// a tinier range gives an estimate from a coarser grid rather than one cell per element.
const MIN_CELL: f32 = 1.0 / 4096.0;

/// Estimated pairs per receiver, from the emitters' cells.
pub(crate) struct Work {
    inverse_cell: f32,
    /// Per occupied cell: (emitters in it, emitters in its stencil).
    cells: HashMap<[i32; 3], (u32, u64)>,
}

impl Work {
    /// The estimate for emitters `emitters` and squared range `range2` (normalized frame);
    /// `None` for an infinite range (even work per receiver).
    pub(crate) fn new(emitters: &Elements, range2: f32) -> Option<Work> {
        if !range2.is_finite() || emitters.is_empty() {
            return None;
        }
        let cell = (range2.sqrt() * 0.5).max(MIN_CELL);
        let mut work = Work {
            inverse_cell: 1.0 / cell,
            cells: HashMap::new(),
        };
        for k in 0..emitters.len() {
            let key = work.key(emitters, k);
            work.cells.entry(key).or_insert((0, 0)).0 += 1;
        }
        let sums: Vec<([i32; 3], u64)> = work
            .cells
            .keys()
            .map(|&key| (key, work.stencil_sum(key)))
            .collect();
        for (key, sum) in sums {
            if let Some(entry) = work.cells.get_mut(&key) {
                entry.1 = sum;
            }
        }
        Some(work)
    }

    fn key(&self, elements: &Elements, k: usize) -> [i32; 3] {
        let f = |v: f32| (v * self.inverse_cell).floor() as i32;
        [f(elements.x[k]), f(elements.y[k]), f(elements.z[k])]
    }

    fn stencil_sum(&self, key: [i32; 3]) -> u64 {
        STENCIL
            .iter()
            .filter_map(|d| {
                let at = [key[0] + d[0], key[1] + d[1], key[2] + d[2]];
                self.cells.get(&at).map(|c| c.0 as u64)
            })
            .sum()
    }

    /// The estimated work of receivers `first..end` of `receivers`: emitters near each, plus
    /// one each.
    pub(crate) fn of(&self, receivers: &Elements, first: usize, end: usize) -> u64 {
        (first..end)
            .map(|k| {
                let key = self.key(receivers, k);
                1 + self
                    .cells
                    .get(&key)
                    .map_or_else(|| self.stencil_sum(key), |c| c.1)
            })
            .sum()
    }
}

/// The work of receivers `first..end`: `work`'s estimate, or their count without one.
pub(crate) fn units(work: Option<&Work>, receivers: &Elements, first: usize, end: usize) -> u64 {
    work.map_or((end - first) as u64, |w| w.of(receivers, first, end))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::Element;

    fn cloud(points: &[[f32; 3]]) -> Elements {
        let mut e = Elements::default();
        for (k, &position) in points.iter().enumerate() {
            let normal = [0.0, 0.0, 1.0];
            e.push(
                Element {
                    position,
                    normal,
                    area: 1.0,
                },
                k as u32,
            );
        }
        e
    }

    /// Exact emitters within `r` of receiver `k`, itself included.
    fn within(e: &Elements, k: usize, r: f32) -> u64 {
        (0..e.len())
            .filter(|&j| {
                let d = [e.x[j] - e.x[k], e.y[j] - e.y[k], e.z[j] - e.z[k]];
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r * r
            })
            .count() as u64
    }

    #[test]
    fn the_stencil_is_the_ball_of_two_cells() {
        assert_eq!(STENCIL.len(), 33);
        assert!(STENCIL.contains(&[0, 0, 0]) && STENCIL.contains(&[0, -2, 0]));
        assert!(!STENCIL.contains(&[1, 1, -2]));
    }

    #[test]
    fn a_plane_of_even_density_costs_pi_r_squared_per_receiver() {
        // A 201 × 201 grid of spacing 0.005 on z = 0.0001 (off the cell boundary); R = 0.05:
        // πR²/spacing² ≈ 314 emitters within range of an inner receiver.
        let pts: Vec<[f32; 3]> = (0..201 * 201)
            .map(|i| [(i % 201) as f32 * 0.005, (i / 201) as f32 * 0.005, 1e-4])
            .collect();
        let e = cloud(&pts);
        let r = 0.05f32;
        let work = Work::new(&e, r * r).unwrap();
        let inner = 100 * 201 + 100;
        let exact = within(&e, inner, r) as f64;
        let estimate = work.of(&e, inner, inner + 1) as f64;
        assert!((exact - 317.0).abs() < 8.0, "{exact}");
        assert!(
            (estimate / exact - 1.0).abs() < 0.15,
            "{estimate} vs {exact}"
        );
    }

    #[test]
    fn a_dense_patch_weighs_what_its_pairs_weigh() {
        // Two patches far apart: 1600 points on 0.1 × 0.1 and 400 points on 0.4 × 0.4. The
        // dense patch is 80% of the receivers but ~98% of the pairs within R = 0.05; the
        // estimate must give it that share, not the receivers' 80%.
        let mut pts: Vec<[f32; 3]> = (0..1600)
            .map(|i| [(i % 40) as f32 * 0.0025, (i / 40) as f32 * 0.0025, 1e-4])
            .collect();
        pts.extend((0..400).map(|i| [5.0 + (i % 20) as f32 * 0.02, (i / 20) as f32 * 0.02, 1e-4]));
        let e = cloud(&pts);
        let r = 0.05f32;
        let work = Work::new(&e, r * r).unwrap();
        let exact_dense: u64 = (0..1600).map(|k| within(&e, k, r)).sum();
        let exact_all: u64 = exact_dense + (1600..2000).map(|k| within(&e, k, r)).sum::<u64>();
        let exact_share = exact_dense as f64 / exact_all as f64;
        let share = work.of(&e, 0, 1600) as f64 / work.of(&e, 0, 2000) as f64;
        assert!(exact_share > 0.95, "{exact_share}");
        assert!(
            (share - exact_share).abs() < 0.02,
            "{share} vs {exact_share}"
        );
        // Without an estimate the share is the receivers'.
        assert_eq!(units(None, &e, 0, 1600), 1600);
    }

    #[test]
    fn infinite_range_means_even_work() {
        let e = cloud(&[[0.0; 3], [1.0, 0.0, 0.0]]);
        assert!(Work::new(&e, f32::INFINITY).is_none());
        assert_eq!(units(None, &e, 0, 2), 2);
    }
}
