//! Orientation: does a mesh's winding make its normals point out of the model?
//!
//! AO is computed on the side the normals point to, so a mesh wound inside-out bakes as if seen
//! from inside (nearly black). The evidence used is the signed volume Σ (a · (b × c)) / 6 over
//! the triangles, which is positive for an outward-wound closed surface and does not depend on
//! the origin for a closed one. It is trusted only when the surface is (nearly) closed and
//! consistently wound: at most 5% boundary edges, at most 1% edges used twice in the same
//! direction, and a vector area (Σ of the triangles' area vectors: zero for a closed surface,
//! the projected area for a sheet) at most 5% of the total area — a large open sheet has few
//! boundary edges but a large vector area. Otherwise the verdict is [`Verdict::Unclear`] and nothing is changed automatically.
//!
//! Edges are counted by sorting (8 bytes per triangle corner, about 48 per vertex of a
//! triangulated surface) rather than in a hash map, which took about 150 bytes per vertex
//! (0.58 GB at 4M vertices) and was the peak of a whole `obscura bake` at L/12.

use crate::math::{cross, length, sub};
use crate::mesh::Mesh;

/// What the evidence says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Outward,
    Inward,
    Unclear,
}

/// The evidence behind a verdict.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Orientation {
    pub verdict: Verdict,
    /// Signed volume divided by the bounding-box volume scale L³ (dimensionless).
    pub relative_volume: f64,
    /// Fraction of edges used by one triangle only.
    pub boundary_edge_fraction: f64,
    /// Fraction of edges used twice in the same direction (inconsistent winding).
    pub inconsistent_edge_fraction: f64,
    /// |Σ area vectors| / Σ areas: 0 for a closed surface, near 1 for a flat sheet.
    pub openness: f64,
}

/// Inspects the winding of `mesh` (see the module docs for the rule).
pub fn analyze(mesh: &Mesh) -> Orientation {
    let (lo, hi) = mesh.bounds();
    let mut e = Evidence::new(lo, hi);
    for t in &mesh.triangles {
        e.add(&mesh.positions, t);
    }
    e.verdict(edge_counts(&mesh.triangles))
}

/// The sums behind a verdict, added triangle by triangle in the mesh's order, so that a
/// caller that streams the triangles (the chunking pre-pass, `crate::tiles::stream`) reaches
/// the verdict [`analyze`] would, bit for bit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Evidence {
    centre: [f64; 3],
    inv: f64,
    volume: f64,
    /// Σ cross products: zero for a closed surface; about the projected area for a sheet.
    vector_area: [f64; 3],
    total_area: f64,
}

impl Evidence {
    /// Empty sums for a mesh whose vertices (all of them) lie in `lo..hi`.
    pub(crate) fn new(lo: [f64; 3], hi: [f64; 3]) -> Evidence {
        let l = crate::math::diagonal_length(lo, hi);
        Evidence {
            centre: [
                0.5 * (lo[0] + hi[0]),
                0.5 * (lo[1] + hi[1]),
                0.5 * (lo[2] + hi[2]),
            ],
            inv: if l > 0.0 && l.is_finite() {
                1.0 / l
            } else {
                1.0
            },
            volume: 0.0,
            vector_area: [0.0; 3],
            total_area: 0.0,
        }
    }

    /// Adds triangle `t` (indices into `positions`).
    pub(crate) fn add(&mut self, positions: &[[f64; 3]], t: &[u32; 3]) {
        let (c, inv) = (self.centre, self.inv);
        let p = |i: u32| {
            let q = positions[i as usize];
            [
                (q[0] - c[0]) * inv,
                (q[1] - c[1]) * inv,
                (q[2] - c[2]) * inv,
            ]
        };
        let (a, b, cc) = (p(t[0]), p(t[1]), p(t[2]));
        let cr = cross(b, cc);
        self.volume += (a[0] * cr[0] + a[1] * cr[1] + a[2] * cr[2]) / 6.0;
        let n = cross(sub(b, a), sub(cc, a));
        for (v, x) in self.vector_area.iter_mut().zip(n) {
            *v += x;
        }
        self.total_area += length(n);
    }

    /// An open surface's volume depends on the origin (by the vector area); a sliver of
    /// volume is no evidence either way.
    fn openness(&self) -> f64 {
        length(self.vector_area) / self.total_area.max(f64::MIN_POSITIVE)
    }

    /// Whether the verdict is [`Verdict::Unclear`] whatever the edges are (an open sheet or
    /// no volume), so that a streaming caller can skip counting them.
    pub(crate) fn unclear_without_edges(&self) -> bool {
        self.openness() > 0.05 || self.volume.abs() < 1e-6
    }

    /// The verdict, with the mesh's edge counts (asked for by every caller, also when
    /// [`Evidence::unclear_without_edges`]: the analysis reports them).
    pub(crate) fn verdict(&self, edges: EdgeCounts) -> Orientation {
        let total = edges.edges.max(1) as f64;
        let boundary = edges.boundary as f64 / total;
        let inconsistent = edges.inconsistent as f64 / total;
        let openness = self.openness();
        let volume = self.volume;
        let verdict = if boundary > 0.05 || inconsistent > 0.01 || self.unclear_without_edges() {
            Verdict::Unclear
        } else if volume > 0.0 {
            Verdict::Outward
        } else {
            Verdict::Inward
        };
        Orientation {
            verdict,
            relative_volume: volume,
            boundary_edge_fraction: boundary,
            inconsistent_edge_fraction: inconsistent,
            openness,
        }
    }
}

/// How the triangles' edges are shared.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct EdgeCounts {
    /// Distinct undirected edges.
    pub(crate) edges: usize,
    /// Edges used once (by one triangle, in one direction).
    pub(crate) boundary: usize,
    /// Edges used at least twice in the same direction.
    pub(crate) inconsistent: usize,
}

// `+=`: the counts of two sets of edges that share no undirected edge.
crate::counts::add_fields!(EdgeCounts {
    edges,
    boundary,
    inconsistent
});

/// Counts the edges of `triangles` by sorting. Each directed edge u→v of a triangle becomes
/// the undirected key `min(u, v) << 32 | max(u, v)`, in the "forward" list if u < v and in the
/// "backward" one otherwise (u = v included). Sorted, equal keys are adjacent, and a merge of
/// the two lists sees each undirected edge once with both of its counts: 8 bytes per triangle
/// corner in all.
fn edge_counts(triangles: &[[u32; 3]]) -> EdgeCounts {
    let directed = |t: &[u32; 3]| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
    edge_counts_of(triangles.iter().flat_map(directed), 3 * triangles.len())
}

/// [`edge_counts`] of directed edges (`corners` of them, for the lists' capacity). A caller
/// may split a mesh's edges into sets by any function of the undirected edge, count each set
/// and add the counts.
pub(crate) fn edge_counts_of(
    directed: impl Iterator<Item = (u32, u32)>,
    corners: usize,
) -> EdgeCounts {
    let key = |(u, v): (u32, u32)| (u64::from(u.min(v)) << 32) | u64::from(u.max(v));
    // A consistently wound surface uses each edge once each way: half the corners per list.
    let half = corners / 2 + 1;
    let (mut forward, mut backward) = (Vec::with_capacity(half), Vec::with_capacity(half));
    for (u, v) in directed {
        if u < v { &mut forward } else { &mut backward }.push(key((u, v)));
    }
    forward.sort_unstable();
    backward.sort_unstable();
    // The length of the run of `k` at the start of `list`, which is then moved past it.
    let take = |list: &mut &[u64], k: u64| {
        let n = list.iter().take_while(|&&x| x == k).count();
        *list = &list[n..];
        n
    };
    let (mut f, mut b) = (&forward[..], &backward[..]);
    let mut counts = EdgeCounts::default();
    while let Some(k) = match (f.first(), b.first()) {
        (Some(&x), Some(&y)) => Some(x.min(y)),
        (x, y) => x.or(y).copied(),
    } {
        let (nf, nb) = (take(&mut f, k), take(&mut b, k));
        counts.edges += 1;
        counts.boundary += usize::from(nf + nb == 1);
        counts.inconsistent += usize::from(nf >= 2 || nb >= 2);
    }
    counts
}

/// What to do with a mesh whose winding looks inside-out ([`Verdict::Inward`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// Say so (the caller warns) and bake it as it is.
    Warn,
    /// Flip it when the evidence is clear (a closed, consistently wound mesh with negative
    /// volume; see the module docs), and say so. The default: an inside-out mesh baked as it
    /// is comes out wrong (dark where it is open), and the evidence needed is strict enough
    /// that open sheets and badly wound meshes are left alone.
    #[default]
    Auto,
    /// Bake it as it is and say nothing.
    Keep,
}

/// What [`orient`] found and did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Oriented {
    /// The analysis of the mesh as baked (after an explicit flip, before an automatic one).
    pub analysis: Orientation,
    /// Whether the mesh was flipped, explicitly or by [`Policy::Auto`].
    pub flipped: bool,
    /// Whether [`Policy::Auto`] flipped it because it looked inside-out.
    pub auto_flipped: bool,
    /// Whether the mesh looks inside-out and was left so under [`Policy::Warn`].
    pub warn_inside_out: bool,
}

/// Applies an explicit flip (`flip_normals`, e.g. `--flip-normals`), analyses the result and
/// applies `policy` to it.
pub fn orient(mesh: &mut Mesh, flip_normals: bool, policy: Policy) -> Oriented {
    if flip_normals {
        flip(mesh);
    }
    let oriented = decide(analyze(mesh), flip_normals, policy);
    if oriented.auto_flipped {
        flip(mesh);
    }
    oriented
}

/// What [`orient`] does with the analysis of a mesh (after the explicit flip): whether
/// `policy` flips it too. For callers that analyse a mesh they do not hold (the streaming
/// pre-pass of `crate::tiles::stream`) and flip its triangles themselves.
pub fn decide(analysis: Orientation, flip_normals: bool, policy: Policy) -> Oriented {
    let inward = analysis.verdict == Verdict::Inward;
    let auto_flipped = inward && policy == Policy::Auto;
    Oriented {
        analysis,
        flipped: flip_normals || auto_flipped,
        auto_flipped,
        warn_inside_out: inward && policy == Policy::Warn,
    }
}

/// Reverses the winding of every face and triangle (so every normal flips).
pub fn flip(mesh: &mut Mesh) {
    for t in &mut mesh.triangles {
        t.swap(1, 2);
    }
    for k in 0..mesh.face_count() {
        let (a, b) = (
            mesh.polygon_starts[k] as usize,
            mesh.polygon_starts[k + 1] as usize,
        );
        // Keep the first corner first (the fan's apex) and reverse the rest.
        mesh.polygons[a + 1..b].reverse();
        if let Some(uvs) = mesh.corner_uvs.as_mut().and_then(|u| u.get_mut(a + 1..b)) {
            uvs.reverse(); // the UVs stay with their corners
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashMap;

    /// The edge count this module used before [`edge_counts`]: a hash map from each undirected
    /// edge to (uses a→b with a < b, uses b→a). Kept as the oracle.
    fn edge_counts_by_hash_map(triangles: &[[u32; 3]]) -> EdgeCounts {
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        for t in triangles {
            for (u, v) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let e = edges.entry((u.min(v), u.max(v))).or_insert((0, 0));
                if u < v {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
        }
        EdgeCounts {
            edges: edges.len(),
            boundary: edges.values().filter(|(f, b)| f + b == 1).count(),
            inconsistent: edges.values().filter(|(f, b)| *f >= 2 || *b >= 2).count(),
        }
    }

    fn assert_counts_match_the_hash_map(triangles: &[[u32; 3]]) -> EdgeCounts {
        let c = edge_counts(triangles);
        assert_eq!(c, edge_counts_by_hash_map(triangles));
        c
    }

    #[test]
    fn edge_counts_of_a_closed_cube_have_no_boundary_or_inconsistent_edge() {
        // 6 quads → 12 triangles: 12 cube edges + 6 diagonals.
        let c = assert_counts_match_the_hash_map(&cube(false).triangles);
        let expected = EdgeCounts {
            edges: 18,
            boundary: 0,
            inconsistent: 0,
        };
        assert_eq!(c, expected);
        assert_eq!(
            assert_counts_match_the_hash_map(&cube(true).triangles),
            expected
        );
    }

    #[test]
    fn edge_counts_of_an_empty_mesh_are_zero() {
        assert_eq!(assert_counts_match_the_hash_map(&[]), EdgeCounts::default());
    }

    #[test]
    fn edge_counts_of_one_triangle_are_three_boundary_edges() {
        let c = assert_counts_match_the_hash_map(&[[0, 1, 2]]);
        assert_eq!((c.edges, c.boundary, c.inconsistent), (3, 3, 0));
        // The largest indices pack into the key without collisions.
        let m = u32::MAX;
        let c = assert_counts_match_the_hash_map(&[[m, m - 1, 0], [m - 1, m, 0]]);
        assert_eq!((c.edges, c.boundary, c.inconsistent), (3, 0, 0));
    }

    #[test]
    fn edge_counts_see_a_flipped_neighbour_as_inconsistent() {
        // Two triangles over the edge 0–2, both using it as 2→0 (the second is wound wrong).
        let c = assert_counts_match_the_hash_map(&[[0, 1, 2], [0, 3, 2]]);
        assert_eq!((c.edges, c.boundary, c.inconsistent), (5, 4, 1));
    }

    #[test]
    fn edge_counts_of_a_non_manifold_fin_count_the_shared_edge_once() {
        // Three triangles on the edge 0–1: used 0→1 twice and 1→0 once.
        let c = assert_counts_match_the_hash_map(&[[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
        assert_eq!((c.edges, c.boundary, c.inconsistent), (7, 6, 1));
    }

    #[test]
    fn edge_counts_of_repeated_indices_match_the_hash_map() {
        // `Mesh::push_triangle` drops these, but the fields are public.
        assert_counts_match_the_hash_map(&[[0, 0, 1], [1, 1, 1], [2, 1, 1], [0, 1, 2]]);
    }

    #[test]
    fn edge_counts_of_the_generated_scenes_match_the_hash_map() {
        let c =
            assert_counts_match_the_hash_map(&crate::mesh::synthetic::spheres(20_000).triangles);
        assert_eq!((c.boundary, c.inconsistent), (0, 0));
        let t = crate::mesh::synthetic::terrain(2_500);
        let c = assert_counts_match_the_hash_map(&t.triangles);
        // A 50 × 50 grid: 4 · 49 boundary edges.
        assert_eq!((c.boundary, c.inconsistent), (4 * 49, 0));
    }

    #[test]
    fn edge_counts_of_a_cube_with_one_face_reversed_match_the_hash_map() {
        let mut m = cube(false);
        m.triangles[0].swap(1, 2);
        m.triangles[1].swap(1, 2);
        let c = assert_counts_match_the_hash_map(&m.triangles);
        assert!(c.inconsistent > 0 && c.boundary == 0, "{c:?}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Random triangle soups over few vertices: shared, repeated, reversed and
        /// non-manifold edges of every kind.
        #[test]
        fn edge_counts_of_random_soups_match_the_hash_map(
            triangles in proptest::collection::vec(proptest::array::uniform3(0u32..6), 0..40)
        ) {
            prop_assert_eq!(edge_counts(&triangles), edge_counts_by_hash_map(&triangles));
        }
    }

    fn cube(inward: bool) -> Mesh {
        let p = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let mut quads = vec![
            [0u32, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        if inward {
            for q in &mut quads {
                q.reverse();
            }
        }
        Mesh::from_polygons(p, quads)
    }

    #[test]
    fn a_closed_cube_is_outward_and_its_reverse_inward() {
        let out = analyze(&cube(false));
        assert_eq!(out.verdict, Verdict::Outward);
        assert_eq!(out.boundary_edge_fraction, 0.0);
        assert!((out.relative_volume - 1.0 / 3f64.powf(1.5)).abs() < 1e-9);
        assert_eq!(analyze(&cube(true)).verdict, Verdict::Inward);
    }

    #[test]
    fn flipping_reverses_the_verdict_and_keeps_faces() {
        let mut m = cube(true);
        let faces = m.face_count();
        flip(&mut m);
        assert_eq!(analyze(&m).verdict, Verdict::Outward);
        assert_eq!(m.face_count(), faces);
        m.validate().unwrap();
    }

    #[test]
    fn a_large_open_terrain_is_unclear_despite_few_boundary_edges() {
        let o = analyze(&crate::mesh::synthetic::terrain(40_000));
        assert!(o.boundary_edge_fraction < 0.05);
        assert!(o.openness > 0.5, "{}", o.openness);
        assert_eq!(o.verdict, Verdict::Unclear);
    }

    #[test]
    fn flipping_keeps_each_texture_coordinate_with_its_corner() {
        let mut m = cube(false);
        // UV of a corner = a code of its vertex, so the pairing is easy to check.
        m.corner_uvs = Some(m.polygons.iter().map(|&v| [v as f32, 0.5]).collect());
        flip(&mut m);
        m.validate().unwrap();
        for (&v, uv) in m.polygons.iter().zip(m.corner_uvs.as_ref().unwrap()) {
            assert_eq!(uv[0], v as f32);
        }
    }

    #[test]
    fn an_open_sheet_is_unclear() {
        let m = crate::testing::unit_square();
        assert_eq!(analyze(&m).verdict, Verdict::Unclear);
    }
}
