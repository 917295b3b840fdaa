//! Coarse-to-fine texel baking: neighbouring texels share the work of one bake.
//!
//! A texel's AO is a smooth function of its surface point almost everywhere, and the texel
//! spacing of a 2048² map is far below the scale of AO's detail (about a mesh's vertex
//! spacing), so tracing every texel from scratch repeats nearly the same work. Instead the
//! bake traces the covered texels of a coarse lattice (every `step`-th texel across and down),
//! then judges each cell of the lattice (the `s × s` square between four lattice texels,
//! borders included):
//! - the cell is **filled** when all four corners are covered ([`MIN_CORNERS`]), every
//!   covered texel in it lies on one chart of the layout (UV triangles joined by corners with
//!   the same vertex and UV), none is a chart-border texel ([`Site::Border`]) or a texel of
//!   overlapping islands, every covered texel's surface normal is within
//!   [`MAX_ANGLE_DEGREES`] of the mean of the corners' normals, every surface point lies
//!   within [`MAX_OFF_PATCH`] of the cell's size of the bilinear patch of the corners' points,
//!   and the corners' values agree within `agree` (max − min, per channel): each covered
//!   texel in it that was not traced takes the bilinear interpolation of the corners'
//!   values, so a filled texel's value lies between its corners';
//! - otherwise the cell is split in four cells of half the spacing whose new lattice texels
//!   are traced, down to spacing 1, where every texel is traced.
//!
//! Chart borders, creases, contact shadows and overlapping islands are so traced at full
//! resolution and smooth regions from a sparse set (this is the adaptive refinement of image
//! space used by irradiance caches and progressive lightmappers; the tests here are ours). The
//! schedule depends only on the traced values, and a traced value only on its texel's
//! surface point (rays are seeded by position), so the map is the same for any thread count.
//! A texel filled by cells of two spacings (their shared border) takes the finer cell's
//! value. Measured against maps that trace every texel in docs/texture-sharing.md.

/// What the refinement needs to know of one texel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Site {
    /// No UV triangle covers the texel: nothing is baked there.
    Empty,
    /// Covered by one surface of this chart (an index of [`charts`]), its centre inside it.
    Chart(u32),
    /// Covered at the border of a chart, its centre outside the chart's UV triangles (sampled
    /// at the nearest point): charts end where the surface has a crease or a seam, so cells
    /// holding a border texel are traced to the finest spacing.
    Border,
    /// Several surfaces share the texel (overlapping islands): always traced.
    Shared,
}

/// The layout as the refinement sees it: texel sites and unit normals, row-major.
pub(crate) trait Lattice {
    /// Width and height in texels.
    fn size(&self) -> (usize, usize);
    fn site(&self, texel: usize) -> Site;
    /// The surface point and unit normal of the texel's sample (called only for covered
    /// texels).
    fn sample(&self, texel: usize) -> ([f64; 3], [f64; 3]);
}

/// Largest angle between a filled cell's normals and the mean of its corners' normals: a
/// crease or a fold inside a cell sends it to a finer spacing even when its corners agree.
pub(crate) const MAX_ANGLE_DEGREES: f64 = 25.0;

/// Largest distance of a filled cell's surface points from the bilinear patch of its corners'
/// points, as a fraction of the cell's longest side on the surface: a fold, a crevice or a
/// strip of the chart deep in a crack inside the cell sends it to a finer spacing. (An arc
/// that turns by θ leaves its chord by about θ/8 of the chord: 0.1 is a turn of 46°.) Of
/// 0.25 and 0.1, 0.1 gave the map of every texel traced its RMSE (docs/texture-sharing.md).
pub(crate) const MAX_OFF_PATCH: f64 = 0.1;

/// What a refinement traced and filled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Refined {
    /// Texels traced (their primary sample; the further samples of shared texels not counted).
    pub traced: usize,
    /// Covered texels that took their corners' interpolation.
    pub filled: usize,
}

/// A cell: its top-left lattice texel and its spacing.
#[derive(Clone, Copy, Debug)]
struct Cell {
    x: usize,
    y: usize,
    s: usize,
}

/// The chart of each UV triangle: triangles joined by a corner with the same vertex and the
/// same UV (bit for bit) share a chart. Indices are dense, in the order charts first appear.
pub(crate) fn charts(triangles: &[crate::mesh::uv::UvTriangle]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..triangles.len() as u32).collect();
    fn root(parent: &mut [u32], mut t: u32) -> u32 {
        while parent[t as usize] != t {
            let up = parent[parent[t as usize] as usize];
            parent[t as usize] = up;
            t = up;
        }
        t
    }
    let mut first = std::collections::HashMap::with_capacity(triangles.len() * 2);
    for (t, tri) in triangles.iter().enumerate() {
        for (v, uv) in tri.vertices.iter().zip(tri.uvs) {
            let key = (*v, uv[0].to_bits(), uv[1].to_bits());
            let other = *first.entry(key).or_insert(t as u32);
            let (a, b) = (root(&mut parent, t as u32), root(&mut parent, other));
            parent[a.max(b) as usize] = a.min(b);
        }
    }
    let mut dense = vec![u32::MAX; triangles.len()];
    let mut next = 0;
    (0..triangles.len() as u32)
        .map(|t| {
            let r = root(&mut parent, t) as usize;
            if dense[r] == u32::MAX {
                dense[r] = next;
                next += 1;
            }
            dense[r]
        })
        .collect()
}

/// Bakes `C` channels over `lattice` coarse to fine from spacing `step` (a power of two): the
/// values of the traced and filled texels go into `values` (one row-major vector per
/// channel; other texels are left as they are). `trace(texels)` gives the values of a batch
/// of covered texels (row-major order), `resolved(n)` is told of `n` more texels settled (for
/// progress). Errors are `trace`'s.
pub(crate) fn refine<const C: usize, E>(
    lattice: &impl Lattice,
    step: usize,
    agree: f32,
    values: &mut [&mut [f32]; C],
    mut trace: impl FnMut(&[usize]) -> Result<Vec<[f32; C]>, E>,
    mut resolved: impl FnMut(usize),
) -> Result<Refined, E> {
    debug_assert!(step.is_power_of_two());
    let (w, h) = lattice.size();
    let mut traced = vec![false; w * h];
    let mut out = Refined::default();
    let mut run = |batch: Vec<usize>,
                   values: &mut [&mut [f32]; C],
                   traced: &mut [bool],
                   out: &mut Refined|
     -> Result<(), E> {
        if batch.is_empty() {
            return Ok(());
        }
        let v = trace(&batch)?;
        for (&i, v) in batch.iter().zip(v) {
            traced[i] = true;
            for (c, v) in v.into_iter().enumerate() {
                values[c][i] = v;
            }
        }
        out.traced += batch.len();
        Ok(())
    };
    // The coarsest lattice, then each failing cell's finer lattice texels.
    let lattice_texels = (0..h)
        .step_by(step)
        .flat_map(|y| (0..w).step_by(step).map(move |x| y * w + x))
        .filter(|&i| lattice.site(i) != Site::Empty)
        .collect();
    run(lattice_texels, values, &mut traced, &mut out)?;
    let mut cells: Vec<Cell> = (0..h)
        .step_by(step)
        .flat_map(|y| (0..w).step_by(step).map(move |x| Cell { x, y, s: step }))
        .filter(|c| opens(c.x, w) && opens(c.y, h))
        .collect();
    let mut filled: Vec<Cell> = Vec::new();
    while let Some(s) = cells.first().map(|c| c.s).filter(|&s| s >= 2) {
        let mut split = Vec::new();
        for cell in cells {
            let untraced = untraced_in(lattice, &traced, cell);
            // A cell with nothing to settle (e.g. in the background) is not split further.
            if untraced == 0 && corners(lattice, cell).iter().all(Option::is_none) {
                continue;
            }
            if fills(lattice, &traced, values, cell, agree) {
                filled.push(cell);
                resolved(untraced);
            } else {
                split.push(cell);
            }
        }
        let half = s / 2;
        let mut batch: Vec<usize> = split
            .iter()
            .flat_map(|c| texels_of(c, half, w, h))
            .filter(|&i| !traced[i] && lattice.site(i) != Site::Empty)
            .collect();
        batch.sort_unstable();
        batch.dedup();
        run(batch, values, &mut traced, &mut out)?;
        cells = if half >= 2 {
            split
                .iter()
                .flat_map(|c| {
                    [(0, 0), (half, 0), (0, half), (half, half)].map(|(dx, dy)| Cell {
                        x: c.x + dx,
                        y: c.y + dy,
                        s: half,
                    })
                })
                .filter(|c| opens(c.x, w) && opens(c.y, h))
                .collect()
        } else {
            Vec::new()
        };
    }
    // Coarse cells first, so a texel on the border of a finer filled cell takes its value.
    let mut filled_texels = vec![false; w * h];
    for cell in filled {
        for i in texels_of(&cell, 1, w, h) {
            if !traced[i] && lattice.site(i) != Site::Empty {
                let v = interpolate(lattice, values, cell, i % w, i / w);
                for (c, v) in v.into_iter().enumerate() {
                    values[c][i] = v;
                }
                filled_texels[i] = true;
            }
        }
    }
    out.filled = filled_texels.iter().filter(|&&f| f).count();
    Ok(out)
}

/// Whether a cell starting at `x` spans texels of its own along an axis of `n` texels: a cell
/// at the last texel is only the border of the cell before it.
fn opens(x: usize, n: usize) -> bool {
    x + 1 < n || x == 0
}

/// The texels of `cell`'s closed square (borders included) on the lattice of spacing
/// `spacing`, inside the `w × h` texture.
fn texels_of(cell: &Cell, spacing: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let Cell { x, y, s } = *cell;
    (y..=(y + s).min(h - 1))
        .step_by(spacing)
        .flat_map(move |yy| {
            (x..=(x + s).min(w - 1))
                .step_by(spacing)
                .map(move |xx| yy * w + xx)
        })
}

/// The covered texels of `cell`'s half-open square not traced: what filling it settles.
fn untraced_in(lattice: &impl Lattice, traced: &[bool], cell: Cell) -> usize {
    let (w, h) = lattice.size();
    let (x1, y1) = ((cell.x + cell.s).min(w), (cell.y + cell.s).min(h));
    (cell.y..y1)
        .flat_map(|y| (cell.x..x1).map(move |x| y * w + x))
        .filter(|&i| !traced[i] && lattice.site(i) != Site::Empty)
        .count()
}

/// The corners of `cell` (top-left, top-right, bottom-left, bottom-right) that lie in the
/// texture and are covered, as texel indices.
fn corners(lattice: &impl Lattice, cell: Cell) -> [Option<usize>; 4] {
    let (w, h) = lattice.size();
    let Cell { x, y, s } = cell;
    [(x, y), (x + s, y), (x, y + s), (x + s, y + s)].map(|(cx, cy)| {
        let i = cy * w + cx;
        (cx < w && cy < h && lattice.site(i) != Site::Empty).then_some(i)
    })
}

/// The bilinear weights of `cell`'s four corners at texel `(x, y)`.
fn weights(cell: Cell, x: usize, y: usize) -> [f64; 4] {
    let fx = (x - cell.x) as f64 / cell.s as f64;
    let fy = (y - cell.y) as f64 / cell.s as f64;
    [
        (1.0 - fx) * (1.0 - fy),
        fx * (1.0 - fy),
        (1.0 - fx) * fy,
        fx * fy,
    ]
}

/// Covered corners a filled cell needs. With fewer, the far texels of a cell at a chart's
/// edge are extrapolated from corners that do not surround them (on nefertiti's 2048² map,
/// two corners gave an RMSE of 0.0089 against 0.0039 with four: docs/texture-sharing.md);
/// the interpolation is written for any number (the weights of uncovered corners dropped).
pub(crate) const MIN_CORNERS: usize = 4;

/// Below this sum of covered corners' weights a texel cannot be interpolated (it lies on the
/// border between two uncovered corners).
const MIN_WEIGHT: f64 = 1e-9;

/// Whether `cell` is filled from its corners (see the module docs).
fn fills<const C: usize>(
    lattice: &impl Lattice,
    traced: &[bool],
    values: &[&mut [f32]; C],
    cell: Cell,
    agree: f32,
) -> bool {
    let corners = corners(lattice, cell);
    let covered: Vec<usize> = corners.iter().flatten().copied().collect();
    if covered.len() < MIN_CORNERS {
        return false;
    }
    let chart = lattice.site(covered[0]);
    if !matches!(chart, Site::Chart(_)) || covered.iter().any(|&i| lattice.site(i) != chart) {
        return false;
    }
    for v in values.iter() {
        let corner_values = covered.iter().map(|&i| v[i]);
        if corner_values.clone().any(f32::is_nan) {
            return false;
        }
        let lo = corner_values.clone().fold(f32::INFINITY, f32::min);
        let hi = corner_values.fold(f32::NEG_INFINITY, f32::max);
        if hi - lo > agree {
            return false;
        }
    }
    let samples = corners.map(|c| c.map(|i| lattice.sample(i)));
    let mut mean = [0.0; 3];
    for (_, n) in samples.iter().flatten() {
        (0..3).for_each(|a| mean[a] += n[a]);
    }
    let Some(mean) = crate::math::normalize(mean) else {
        return false;
    };
    // The cell's size on the surface: its longest side between covered corners.
    let side = [(0, 1), (0, 2), (1, 3), (2, 3)]
        .iter()
        .filter_map(|&(a, b)| {
            Some(crate::math::length(crate::math::sub(
                samples[a]?.0,
                samples[b]?.0,
            )))
        })
        .fold(0.0, f64::max);
    let min_cos = MAX_ANGLE_DEGREES.to_radians().cos();
    let (w, h) = lattice.size();
    texels_of(&cell, 1, w, h).all(|i| match lattice.site(i) {
        Site::Empty => true,
        Site::Shared | Site::Border => false,
        site if site != chart => false,
        _ => {
            let (p, n) = lattice.sample(i);
            let wts = weights(cell, i % w, i / w);
            let sum: f64 = (0..4)
                .filter(|&k| samples[k].is_some())
                .map(|k| wts[k])
                .sum();
            if crate::math::dot(n, mean) < min_cos || sum <= MIN_WEIGHT {
                return false;
            }
            // Where the surface leaves the corners' bilinear patch (a fold, a crevice, a thin
            // strip of the chart deep in a crack) the corners do not see what the texel sees.
            let mut q = [0.0; 3];
            for (k, s) in samples.iter().enumerate() {
                if let Some((c, _)) = s {
                    (0..3).for_each(|a| q[a] += wts[k] / sum * c[a]);
                }
            }
            traced[i] || crate::math::length(crate::math::sub(p, q)) <= MAX_OFF_PATCH * side
        }
    })
}

/// The interpolation at texel `(x, y)` of `cell`'s covered corners' values.
fn interpolate<const C: usize>(
    lattice: &impl Lattice,
    values: &[&mut [f32]; C],
    cell: Cell,
    x: usize,
    y: usize,
) -> [f32; C] {
    let corners = corners(lattice, cell);
    let wts = weights(cell, x, y);
    let sum: f64 = (0..4)
        .filter(|&k| corners[k].is_some())
        .map(|k| wts[k])
        .sum();
    std::array::from_fn(|c| {
        let v: f64 = (0..4)
            .filter_map(|k| corners[k].map(|i| wts[k] * values[c][i] as f64))
            .sum();
        (v / sum) as f32
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic layout: `sites` and normals given per texel.
    struct Grid {
        w: usize,
        h: usize,
        sites: Vec<Site>,
        normals: Vec<[f64; 3]>,
    }

    impl Lattice for Grid {
        fn size(&self) -> (usize, usize) {
            (self.w, self.h)
        }
        fn site(&self, i: usize) -> Site {
            self.sites[i]
        }
        fn sample(&self, i: usize) -> ([f64; 3], [f64; 3]) {
            (
                [(i % self.w) as f64, (i / self.w) as f64, 0.0],
                self.normals[i],
            )
        }
    }

    fn flat(w: usize, h: usize) -> Grid {
        Grid {
            w,
            h,
            sites: vec![Site::Chart(0); w * h],
            normals: vec![[0.0, 0.0, 1.0]; w * h],
        }
    }

    /// Refines `f` (a function of the texel) over `grid`: the values and the counts, and which
    /// texels were traced.
    fn run(
        grid: &Grid,
        step: usize,
        agree: f32,
        f: impl Fn(usize, usize) -> f32,
    ) -> (Vec<f32>, Refined, Vec<usize>) {
        let mut v = vec![-1.0; grid.w * grid.h];
        let mut seen = Vec::new();
        let r = refine::<1, ()>(
            grid,
            step,
            agree,
            &mut [&mut v],
            |batch| {
                seen.extend_from_slice(batch);
                Ok(batch.iter().map(|&i| [f(i % grid.w, i / grid.w)]).collect())
            },
            |_| {},
        )
        .unwrap();
        (v, r, seen)
    }

    #[test]
    fn a_linear_field_is_filled_exactly_from_the_coarse_lattice() {
        let g = flat(33, 17);
        let f = |x: usize, y: usize| 0.5 + 0.01 * x as f32 / 32.0 + 0.004 * y as f32 / 16.0;
        let (v, r, seen) = run(&g, 8, 0.05, f);
        // 5 × 3 lattice texels, nothing else traced, everything else filled.
        assert_eq!(r.traced, 15);
        assert_eq!(seen.len(), 15);
        assert!(seen.iter().all(|&i| (i % 33) % 8 == 0 && (i / 33) % 8 == 0));
        assert_eq!(r.filled, 33 * 17 - 15);
        for y in 0..17 {
            for x in 0..33 {
                assert!((v[y * 33 + x] - f(x, y)).abs() < 1e-6, "{x},{y}");
            }
        }
    }

    #[test]
    fn every_texel_is_traced_where_corners_disagree_and_traced_once() {
        let g = flat(32, 32);
        // A step at x = 13: the cells across it refine down to spacing 1.
        let f = |x: usize, _: usize| if x < 13 { 0.2 } else { 0.9 };
        let (v, r, seen) = run(&g, 8, 0.05, f);
        let mut sorted = seen.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), seen.len(), "a texel traced twice");
        assert_eq!(r.traced + r.filled, 32 * 32);
        for y in 0..32 {
            for x in 0..32 {
                assert_eq!(v[y * 32 + x], f(x, y), "{x},{y}");
            }
            // Columns 12 and 13, on both sides of the step, are traced in every row.
            assert!(seen.contains(&(y * 32 + 12)) && seen.contains(&(y * 32 + 13)));
        }
        assert!(r.traced < 32 * 32 / 2, "{r:?}");
    }

    #[test]
    fn charts_creases_shared_and_empty_texels_are_respected() {
        let mut g = flat(16, 16);
        // Left half chart 0, right half chart 1 with the same (constant) values: the cells
        // straddling the border refine and no texel takes the other chart's corners.
        for y in 0..16 {
            for x in 9..16 {
                g.sites[y * 16 + x] = Site::Chart(1);
            }
        }
        let (_, r, seen) = run(&g, 8, 0.05, |_, _| 0.5);
        assert!(seen.contains(&(3 * 16 + 9)) && seen.contains(&(3 * 16 + 8)));
        assert_eq!(r.traced + r.filled, 256);
        // A crease: normals turn 90° at x = 5 within one chart; the cell must not fill.
        let mut g = flat(16, 16);
        for y in 0..16 {
            for x in 5..16 {
                g.normals[y * 16 + x] = [1.0, 0.0, 0.0];
            }
        }
        let (_, _, seen) = run(&g, 8, 0.05, |_, _| 0.5);
        assert!(seen.contains(&(2 * 16 + 4)) && seen.contains(&(2 * 16 + 5)));
        // A shared texel is always traced, and an empty one never.
        let mut g = flat(16, 16);
        g.sites[5 * 16 + 5] = Site::Shared;
        g.sites[3 * 16 + 3] = Site::Empty;
        let (v, r, seen) = run(&g, 8, 0.05, |_, _| 0.5);
        assert!(seen.contains(&(5 * 16 + 5)));
        assert!(!seen.contains(&(3 * 16 + 3)));
        assert_eq!(v[3 * 16 + 3], -1.0);
        assert_eq!(r.traced + r.filled, 255);
    }

    #[test]
    fn a_cell_with_an_uncovered_corner_is_split_not_extrapolated() {
        let mut g = flat(9, 9);
        // The bottom-right corner and its neighbourhood uncovered.
        for y in 6..9 {
            for x in 6..9 {
                g.sites[y * 9 + x] = Site::Empty;
            }
        }
        let f = |x: usize, y: usize| 0.5 + 0.001 * (x + y) as f32;
        let (v, r, seen) = run(&g, 8, 0.05, f);
        assert_eq!(r.traced + r.filled, 81 - 9);
        // The 4-spaced lattice inside the split cell is traced; its four cells with four
        // covered corners fill, the bottom-right one refines again.
        for i in [0, 4, 8, 36, 40, 44, 72, 76] {
            assert!(seen.contains(&i), "{i}");
        }
        assert!(!seen.contains(&(2 * 9 + 2)));
        for (i, &x) in v.iter().enumerate() {
            if g.sites[i] != Site::Empty {
                assert!((x - f(i % 9, i / 9)).abs() < 1e-6, "{i}");
            }
        }
    }

    #[test]
    fn a_nan_corner_never_fills_a_cell() {
        let g = flat(9, 9);
        let (v, r, seen) = run(
            &g,
            8,
            1.0,
            |x, y| if (x, y) == (8, 8) { f32::NAN } else { 0.5 },
        );
        // The cells at the NaN refine to every texel; the others fill; no texel takes a NaN
        // from interpolation.
        assert!(r.filled > 0);
        assert!(seen.contains(&(7 * 9 + 7)) && seen.contains(&(6 * 9 + 7)));
        assert_eq!(v.iter().filter(|x| x.is_nan()).count(), 1);
    }

    #[test]
    fn charts_join_triangles_by_shared_corners_with_the_same_uv() {
        use crate::mesh::uv::UvTriangle;
        let t = |vertices, uvs| UvTriangle { vertices, uvs };
        let tris = [
            t([0, 1, 2], [[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]]),
            t([1, 3, 2], [[0.5, 0.0], [0.5, 0.5], [0.0, 0.5]]),
            // Vertex 1 again, with another UV: a seam, another chart.
            t([1, 4, 5], [[0.9, 0.9], [1.0, 0.9], [0.9, 1.0]]),
        ];
        assert_eq!(charts(&tris), vec![0, 0, 1]);
    }
}
