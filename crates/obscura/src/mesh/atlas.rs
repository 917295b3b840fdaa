//! UV atlas generation: texture coordinates for a mesh that has none, so that it can be baked
//! into a texture (`--atlas auto|new`).
//!
//! The unwrapper is the pure-Rust `uvunwrap` crate (0.3, <https://github.com/archonic/uvunwrap>,
//! MIT licence, which this project's MIT OR Apache-2.0 may include; `#![forbid(unsafe_code)]`).
//! It follows xatlas (Jonathan Young, <https://github.com/jpcy/xatlas>, MIT, our unwrapper
//! before), itself derived from NVIDIA's Texture Tools and thekla_atlas (Ignacio Castaño):
//! charts grown from the largest planar regions within a normal cone, as xatlas grows them
//! (after Sander, Wood, Gortler, Snyder, Hoppe, "Multi-Chart Geometry Images", SGP 2003), each
//! flattened by least squares conformal maps (Lévy, Petitjean, Ray, Maillot, "Least Squares
//! Conformal Maps for Automatic Texture Atlas Generation", SIGGRAPH 2002) refined by
//! as-rigid-as-possible iterations (Liu, Zhang, Xu, Gotsman, Gortler, "A Local/Global Approach
//! to Mesh Parameterization", SGP 2008); charts that fold, overlap or stretch too much are split
//! and flattened again; then all are packed into one square texture by their rasterized shapes
//! (into each other's concavities, with quarter turns), at the highest density that fits.
//!
//! It is built with its `direct-solver` feature (faer's sparse Cholesky factorization of the
//! least-squares systems; without it an iterative solver took about nine tenths of the atlas's
//! time on a 70k-triangle mesh): faer chooses its SIMD kernels at run time, yet the layouts were
//! bit-identical on AVX-512 and on AVX2 + FMA (whole bakes under an emulated CPU,
//! docs/atlas-transfer.md "The direct solver"); only a CPU without AVX2 moved a few UVs by one
//! f32 ulp. A layout is the same for every thread count. The mesh is handed over centred,
//! scaled to a unit box and rounded to a grid of 2⁻²⁰ of it, so that the layout depends on the
//! mesh's shape only: not
//! on its units (a 0.1-unit scan and the same × 100 get the same charts) nor on where it sits
//! (a translated copy gives bit-identical input, hence the same UVs).
//!
//! What [`unwrap`] returns: the same mesh, positions, vertex order and [`Mesh::triangles`]
//! untouched (so per-vertex results are unchanged), with its faces replaced by their fan
//! triangles (a chart border may run through a polygon, and a polygon corner has one UV) and
//! [`Mesh::corner_uvs`] set from the atlas. Writers that need one UV per vertex (glTF, PLY) copy
//! a vertex at each seam; see [`crate::output`].

use super::Mesh;

/// How the atlas is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtlasOptions {
    /// The side of the square texture the layout is packed into, in texels.
    pub resolution: u32,
    /// Empty texels kept around every chart (the texture bake's dilation, `--dilate`, grows
    /// each island this far without reaching its neighbours): charts are at least twice this
    /// far apart, and this far from the texture's edges.
    pub padding: u32,
}

/// What [`unwrap`] made.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct AtlasStats {
    pub charts: u32,
    /// Vertices a one-UV-per-vertex writer (glTF, PLY) needs: the mesh's vertices used by a
    /// triangle, plus a copy at each chart seam.
    pub uv_vertices: u32,
    /// Texels per mesh unit the charts were scaled to.
    pub texels_per_unit: f32,
    /// Layouts made: one per padding tried (each finds the highest density at which the
    /// charts fit the one texture).
    pub attempts: u32,
    /// The padding the charts were packed with: [`AtlasOptions::padding`], or half of it (and
    /// so on, down to 1) when the charts did not fit with it.
    pub padding: u32,
    /// The share of the texture's texels that the charts cover (0..1).
    pub utilization: f32,
    pub seconds: f64,
}

/// Why no atlas was made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AtlasError {
    #[error("the mesh has no triangles to lay out")]
    NoTriangles,
    #[error("the atlas generator's layout does not match the mesh's faces (a bug in obscura: please report it)")]
    Mismatch,
    #[error("too many vertices or triangles for the atlas generator (at most 2^32 − 1 indices)")]
    TooLarge,
    #[error("invalid atlas size {0} (1..=16384 texels)")]
    InvalidSize(u32),
    #[error(
        "this build of obscura has no UV atlas generator (the library's `atlas` feature is off)"
    )]
    Unavailable,
    #[error("the atlas generator left {flat} of the mesh's {triangles} triangles without area in the layout, so the texture would not show them; nothing was baked (give the mesh UVs of its own, e.g. from Blender's Smart UV Project, and bake them with --atlas keep)")]
    Flat { flat: usize, triangles: usize },
    #[error("the atlas generator could not fit the mesh's charts into one {resolution} × {resolution} texture, with {padding} texels of padding or down to 1; use a larger --texture")]
    DoesNotFit { resolution: u32, padding: u32 },
    #[error("the atlas generator refused the mesh: {0} (give the mesh UVs of its own, e.g. from Blender's Smart UV Project, and bake them with --atlas keep; or bake per vertex, without --texture)")]
    Generator(String),
    #[error("the atlas generation was cancelled")]
    Cancelled,
}

/// Lays out `mesh`'s triangles in a new UV atlas (see the module docs for what changes).
///
/// Deterministic: the same mesh and options give the same UVs, whatever the thread count or
/// where the mesh sits (tests check this), and on every CPU with AVX2 + FMA (checked by
/// `bench/cpu-identity.sh`; see the module docs). Zero-area triangles are given the UV of one
/// chart corner (they cover no texel). Charts do not overlap; a texture bake over a generated
/// atlas still bakes a texel claimed by two triangles from one of them
/// ([`crate::texture::Overlap::Nearest`]), as the command line does.
/// Errors: no triangles, too large, charts that cannot be packed into one texture, or a mesh
/// the generator refuses (non-finite positions); a panic inside the generator is caught and
/// returned as [`AtlasError::Generator`].
pub fn unwrap(mesh: &Mesh, options: &AtlasOptions) -> Result<(Mesh, AtlasStats), AtlasError> {
    unwrap_with_progress(mesh, options, &|_, _| {})
}

/// [`unwrap`], reporting to `progress` out of 400: a hundred each for growing the charts,
/// flattening them, packing them and writing the layout, never going back (packing may run
/// again with less padding). When the monitor cancels, the generator stops and
/// [`AtlasError::Cancelled`] is returned.
pub fn unwrap_with_progress(
    mesh: &Mesh,
    options: &AtlasOptions,
    progress: crate::progress::Progress<'_>,
) -> Result<(Mesh, AtlasStats), AtlasError> {
    #[cfg(not(feature = "atlas"))]
    {
        let _ = (mesh, options, progress);
        Err(AtlasError::Unavailable)
    }
    #[cfg(feature = "atlas")]
    generate(mesh, options, progress)
}

/// What the generator's progress callback reports to.
#[cfg(feature = "atlas")]
struct Reporter<'a> {
    progress: crate::progress::Progress<'a>,
    done: std::sync::atomic::AtomicU64,
}

#[cfg(feature = "atlas")]
impl Reporter<'_> {
    /// Reports `done` of 400 if it is more than reported so far.
    fn report(&self, done: u64) {
        use std::sync::atomic::Ordering;
        let done = done.min(400);
        if self.done.fetch_max(done, Ordering::Relaxed) < done {
            self.progress.progress(done, 400);
        }
    }

    /// uvunwrap's callback: its stage and count as work done out of 400 (segmenting, counted
    /// in meshes, 0–100; flattening, counted in faces, 100–200; packing, counted in trials of
    /// unknown number, about 30 for one texture, 200–300; the output, in meshes, 300–400),
    /// then whether to go on.
    fn uvunwrap(&self, p: uvunwrap::Progress) -> bool {
        use uvunwrap::Stage;
        let part = |base: u64| {
            let total = p.total.unwrap_or(0).max(1) as u64;
            base + 100 * (p.done as u64).min(total) / total
        };
        let done = match p.stage {
            Stage::Segmenting => part(0),
            Stage::Parameterizing => part(100),
            Stage::Packing => 200 + 99 * (p.done as u64).min(32) / 32,
            Stage::Output => part(300),
            _ => 0,
        };
        self.report(done);
        !self.progress.cancelled()
    }
}

/// The area of each of the mesh's triangles.
#[cfg(feature = "atlas")]
fn triangle_areas(mesh: &Mesh) -> Vec<f64> {
    use crate::math::{cross, length, sub};
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.positions[v as usize]);
            0.5 * length(cross(sub(b, a), sub(c, a)))
        })
        .collect()
}

/// [`unwrap_with_progress`] with the generator: the input checked and normalized, laid out
/// (again with less padding while the charts do not fit one texture) and read back as the
/// mesh's corner UVs.
#[cfg(feature = "atlas")]
fn generate(
    mesh: &Mesh,
    options: &AtlasOptions,
    progress: crate::progress::Progress<'_>,
) -> Result<(Mesh, AtlasStats), AtlasError> {
    let t0 = std::time::Instant::now();
    let input = Input::new(mesh, options)?;
    let reporter = Reporter {
        progress,
        done: std::sync::atomic::AtomicU64::new(0),
    };

    // uvunwrap finds the highest density at which the charts fit one texture; when even the
    // lowest does not (many small charts, whose padding does not shrink with the density), it
    // spreads them over several pages. Then lay out again with half the padding, down to 1
    // texel; only then is the layout given up.
    let mut paddings = vec![options.padding];
    while let Some(&p) = paddings.last().filter(|&&p| p > 1) {
        paddings.push(p / 2);
    }
    let last = paddings.len() - 1;
    // A padding at which the charts cannot fit at any density is skipped rather than tried
    // (each try segments, flattens and packs again): every chart covers a texel, and its
    // texels grown by the padding (charts are twice the padding apart, the padding from the
    // edges) are disjoint squares of side 1 + 2·padding inside the texture, so n charts need
    // n·(1 + 2p)² ≤ resolution² texels. Only hopeless paddings are skipped, so the layout is
    // the same; the last one is always tried. uvunwrap also needs a texture wider than twice
    // the padding.
    let side = u64::from(options.resolution);
    let fits = |charts: u64, p: u32| {
        let p = u64::from(p);
        charts * (1 + 2 * p) * (1 + 2 * p) <= side * side
    };
    let mut charts = None;
    let mut attempts = 0;
    for (k, &padding) in paddings.iter().enumerate() {
        if side <= 2 * u64::from(padding)
            || (k != last && charts.is_some_and(|n| !fits(n, padding)))
        {
            continue;
        }
        attempts += 1;
        let atlas = input.lay_out(padding, &reporter)?;
        charts = Some(u64::from(atlas.chart_count));
        if atlas.page_count != 1 || atlas.meshes.len() != 1 {
            continue;
        }
        let uvs = layout_uvs(&atlas, &input.indices, options.resolution)?;
        input.check_flat(&uvs)?;
        let mut result = Mesh::from_polygons(mesh.positions.clone(), mesh.triangles.iter());
        result.info = mesh.info.clone();
        result.corner_uvs = Some(uvs);
        debug_assert_eq!(result.triangles, mesh.triangles);
        // The page may be cropped to the rows used: utilization over the whole texture.
        let page = f64::from(atlas.width) * f64::from(atlas.height);
        let texture = (side * side) as f64;
        let stats = AtlasStats {
            charts: atlas.chart_count,
            uv_vertices: atlas.meshes[0].vertices.len() as u32,
            texels_per_unit: (f64::from(atlas.texels_per_unit) / input.scale) as f32,
            attempts,
            padding,
            utilization: (f64::from(atlas.utilization) * page / texture) as f32,
            seconds: t0.elapsed().as_secs_f64(),
        };
        reporter.report(400);
        return Ok((result, stats));
    }
    Err(AtlasError::DoesNotFit {
        resolution: options.resolution,
        padding: options.padding,
    })
}

/// The mesh as the generator is given it, with what judging its layout needs.
#[cfg(feature = "atlas")]
struct Input {
    /// The triangles' vertex indices, three a triangle.
    indices: Vec<u32>,
    /// Each triangle's area in the mesh.
    areas: Vec<f64>,
    /// Their sum.
    total: f64,
    /// The length of one unit of the normalized positions in mesh units (half the largest
    /// side of the bounding box).
    scale: f64,
    /// Positions relative to the bounding-box centre, over `scale`, on a grid of 2⁻²⁰.
    positions: Vec<[f32; 3]>,
    /// The page side.
    resolution: u32,
}

#[cfg(feature = "atlas")]
impl Input {
    /// Checks the options and the mesh (a valid size, triangles, indices that fit u32), then
    /// makes the generator's input.
    fn new(mesh: &Mesh, options: &AtlasOptions) -> Result<Input, AtlasError> {
        if !(1..=16_384).contains(&options.resolution) {
            return Err(AtlasError::InvalidSize(options.resolution));
        }
        if mesh.triangles.is_empty() {
            return Err(AtlasError::NoTriangles);
        }
        let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        if mesh.positions.len() >= u32::MAX as usize || indices.len() >= u32::MAX as usize {
            return Err(AtlasError::TooLarge);
        }
        let areas = triangle_areas(mesh);
        let total: f64 = areas.iter().sum();
        // Centred on the bounding box and scaled to [-1, 1]: the layout depends on shapes, not
        // on units (uvunwrap's thresholds are absolute: a 0.1-unit scan would otherwise be
        // drawn differently from the same scan in millimetres). Then rounded to a grid of
        // 2⁻²⁰, exact in f32: a translated or rescaled copy of the mesh differs from it after
        // centring by rounding errors near 1e-16 of its size and offset, which the grid
        // absorbs (but for a coordinate within such an error of a rounding boundary: a chance
        // near 5·10⁻¹⁰ per coordinate and per half-size of offset), so the generator gets
        // bit-identical input. uvunwrap welds bit-identical positions only; the grid also
        // welds vertices closer than a millionth of the half-size (16 times f32's spacing at
        // the box's edge).
        let (lo, hi) = mesh.bounds();
        let centre: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
        let half = (0..3).map(|a| 0.5 * (hi[a] - lo[a])).fold(0.0, f64::max);
        let scale = if half > 0.0 && half.is_finite() {
            half
        } else {
            1.0
        };
        const GRID: f64 = (1u64 << 20) as f64;
        let positions = mesh
            .positions
            .iter()
            .map(|p| {
                std::array::from_fn(|a| (((p[a] - centre[a]) / scale * GRID).round() / GRID) as f32)
            })
            .collect();
        Ok(Input {
            indices,
            areas,
            total,
            scale,
            positions,
            resolution: options.resolution,
        })
    }

    /// One layout at `padding`, the highest density that fits one page (several pages when
    /// none does). A panic in the generator is an error, not the end of the process.
    fn lay_out(
        &self,
        padding: u32,
        reporter: &Reporter<'_>,
    ) -> Result<uvunwrap::Atlas, AtlasError> {
        let mesh = uvunwrap::MeshInput::new(&self.positions, &self.indices);
        let options = uvunwrap::Options {
            padding,
            density: uvunwrap::Density::Auto {
                page_size: self.resolution,
            },
            ..uvunwrap::Options::default()
        };
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            uvunwrap::generate_with_progress(&[mesh], &options, |p| reporter.uvunwrap(p))
        }));
        match run {
            Ok(Ok(atlas)) => Ok(atlas),
            Ok(Err(uvunwrap::Error::Cancelled)) => Err(AtlasError::Cancelled),
            Ok(Err(e)) => Err(AtlasError::Generator(e.to_string())),
            Err(panic) => {
                let message = (panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                Err(AtlasError::Generator(format!("it failed ({message})")))
            }
        }
    }

    /// Never a broken layout reported as a success: triangles with area in the mesh (above a
    /// millionth of the mean) but none in the layout (`uvs`, three a triangle) are at most 1 %.
    fn check_flat(&self, uvs: &[[f32; 2]]) -> Result<(), AtlasError> {
        let areas = &self.areas;
        let flat = areas
            .iter()
            .zip(uvs.chunks_exact(3))
            .filter(|&(&area, uv)| {
                let (a, b, c) = (uv[0], uv[1], uv[2]);
                let uv_area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                area * areas.len() as f64 > 1e-6 * self.total && uv_area == 0.0
            })
            .count();
        if flat * 100 > areas.len() {
            return Err(AtlasError::Flat {
                flat,
                triangles: areas.len(),
            });
        }
        Ok(())
    }
}

/// The corner UVs of a one-page layout, in the unit square of the `resolution`² texture:
/// output triangle k is input triangle k (uvunwrap keeps the order) and its corners are
/// output vertices whose `xref` is the input vertex (`indices`). The page is `resolution`
/// wide and may be cropped in height, so its coordinates are scaled to the whole texture.
#[cfg(feature = "atlas")]
fn layout_uvs(
    atlas: &uvunwrap::Atlas,
    indices: &[u32],
    resolution: u32,
) -> Result<Vec<[f32; 2]>, AtlasError> {
    let out = &atlas.meshes[0];
    if out.indices.len() != indices.len() {
        return Err(AtlasError::Mismatch);
    }
    let size = [atlas.width, atlas.height].map(|s| s as f32 / resolution.max(1) as f32);
    // uvunwrap places charts on the texel grid's corners; half a texel over (right, and down
    // in the image: our v points up) puts them on texel centres, as xatlas did: a chart corner
    // then lies on the centre of the texel that holds it, which is baked at that corner
    // (a quad's corner vertex read from a texel half a texel off its corner reads the AO
    // beside it, or a neighbour's dilation). Charts stay inside their padding (≥ 1 texel).
    let half = 0.5 / resolution.max(1) as f32;
    out.indices
        .iter()
        .zip(indices)
        .map(|(&o, &i)| {
            let v = out.vertices.get(o as usize).ok_or(AtlasError::Mismatch)?;
            if v.xref != i {
                return Err(AtlasError::Mismatch);
            }
            let uv = [v.uv[0] * size[0] + half, v.uv[1] * size[1] - half];
            Ok(uv.map(|c| {
                if c.is_finite() {
                    c.clamp(0.0, 1.0)
                } else {
                    0.0
                }
            }))
        })
        .collect()
}

#[cfg(all(test, feature = "atlas"))]
mod tests {
    use super::*;
    use crate::mesh::uv::uv_triangles;

    fn options() -> AtlasOptions {
        AtlasOptions {
            resolution: 256,
            padding: 2,
        }
    }

    #[test]
    fn a_sphere_gets_a_layout_inside_the_unit_square_that_keeps_its_triangles_and_vertices() {
        let m = crate::testing::uv_sphere(1.0, 12, 24, false);
        let (a, stats) = unwrap(&m, &options()).unwrap();
        assert_eq!(a.positions, m.positions);
        assert_eq!(a.triangles, m.triangles);
        assert!(a.validate().is_ok());
        let t = uv_triangles(&a).unwrap();
        assert_eq!(t.len(), m.triangles.len());
        assert!(t
            .iter()
            .flat_map(|t| t.uvs)
            .all(|uv| uv.iter().all(|c| (0.0..=1.0).contains(c))));
        // A closed sphere cannot be flattened in one piece: at least one seam.
        assert!(stats.charts >= 1);
        assert!(stats.uv_vertices as usize > m.positions.len());
        // Almost every triangle gets area in the layout.
        let flat = t
            .iter()
            .filter(|t| {
                let [a, b, c] = t.uvs;
                ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs() < 1e-12
            })
            .count();
        assert!(flat * 100 < t.len(), "{flat} flat UV triangles");
    }

    /// Triangles of `t` with no area in the layout.
    fn flat_uv_triangles(t: &[crate::mesh::uv::UvTriangle]) -> usize {
        t.iter()
            .filter(|t| {
                let [a, b, c] = t.uvs;
                ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs() < 1e-12
            })
            .count()
    }

    #[test]
    fn tiny_and_huge_meshes_get_a_layout_as_a_unit_sized_one_does() {
        // Radius 1e-4 with 992 triangles: each about 1e-10 in area, which an unwrapper with
        // absolute thresholds (xatlas's FLT_EPSILON) would leave without UV area.
        let unit = crate::testing::uv_sphere(1.0, 16, 32, false);
        let (u, unit_stats) = unwrap(&unit, &options()).unwrap();
        for r in [1e-4, 1e4] {
            let m = crate::testing::uv_sphere(r, 16, 32, false);
            let (a, stats) = unwrap(&m, &options()).unwrap();
            let t = uv_triangles(&a).unwrap();
            let flat = flat_uv_triangles(&t);
            assert!(
                flat * 100 < t.len(),
                "radius {r}: {flat} of {} flat",
                t.len()
            );
            assert_eq!(stats.charts, unit_stats.charts, "radius {r}");
            // The mesh is normalized before it is laid out: the very same layout.
            assert_eq!(a.corner_uvs, u.corner_uvs, "radius {r}");
            // Texels per mesh unit follow the mesh's size.
            let ratio = stats.texels_per_unit as f64 * r / unit_stats.texels_per_unit as f64;
            assert!((ratio - 1.0).abs() < 0.01, "radius {r}: {ratio}");
        }
    }

    #[test]
    fn the_layout_does_not_depend_on_the_run_or_on_where_the_mesh_sits() {
        let m = crate::testing::uv_sphere(1.0, 10, 20, false);
        let (a, _) = unwrap(&m, &options()).unwrap();
        let (b, _) = unwrap(&m, &options()).unwrap();
        assert_eq!(a.corner_uvs, b.corner_uvs);
        // Translations whose sums round the positions differently from the original ones.
        for t in [[0.5, -2.0, 4.0], [0.1, 0.2, 0.3], [-1234.567, 89.01, 3e3]] {
            let mut moved = m.clone();
            for p in &mut moved.positions {
                *p = [p[0] + t[0], p[1] + t[1], p[2] + t[2]];
            }
            // Centred in f64 and rounded to f32 (as xatlas was given them), they differ.
            let centred = |m: &Mesh| {
                let (lo, hi) = m.bounds();
                (m.positions.iter())
                    .flat_map(|p| [0, 1, 2].map(|a| (p[a] - 0.5 * (lo[a] + hi[a])) as f32))
                    .collect::<Vec<f32>>()
            };
            assert_ne!(centred(&moved), centred(&m), "{t:?}");
            let (c, _) = unwrap(&moved, &options()).unwrap();
            assert_eq!(a.corner_uvs, c.corner_uvs, "{t:?}");
        }
    }

    #[test]
    fn the_layout_does_not_depend_on_the_thread_count() {
        let m = crate::testing::uv_sphere(1.0, 24, 48, false);
        let one = crate::testing::on_threads(1, || unwrap(&m, &options()).unwrap());
        let four = crate::testing::on_threads(4, || unwrap(&m, &options()).unwrap());
        assert_eq!(one.0.corner_uvs, four.0.corner_uvs);
        assert_eq!(one.1.charts, four.1.charts);
    }

    #[test]
    fn charts_that_do_not_fit_with_their_padding_are_packed_with_less() {
        // 400 separate triangles, 400 charts: with 4 texels of padding around each (each
        // chart's texels grown by 4 claim at least 9² = 81 texels of their own) they do not fit
        // one 128² texture however small they are drawn (uvunwrap spreads them over several
        // pages), with 2 (5² = 25 texels each, 10 000 of 16 384) they do.
        let positions: Vec<[f64; 3]> = (0..400)
            .flat_map(|k| {
                let (x, y) = ((k % 20) as f64 * 2.0, (k / 20) as f64 * 2.0);
                [[x, y, 0.0], [x + 1.0, y, 0.0], [x, y + 1.0, 0.0]]
            })
            .collect();
        let faces: Vec<[u32; 3]> = (0..400u32).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
        let m = Mesh::from_polygons(positions, faces.iter());
        let o = AtlasOptions {
            resolution: 128,
            padding: 4,
        };
        let (a, stats) = unwrap(&m, &o).unwrap();
        assert_eq!(stats.charts, 400);
        assert_eq!(stats.padding, 2, "{stats:?}");
        // A layout at padding 4 that did not fit, then one at 2.
        assert_eq!(stats.attempts, 2, "{stats:?}");
        assert!(
            stats.utilization > 0.0 && stats.utilization <= 1.0,
            "{stats:?}"
        );
        let t = uv_triangles(&a).unwrap();
        assert_eq!(flat_uv_triangles(&t), 0);
    }

    #[test]
    fn progress_rises_to_the_whole_and_never_goes_back() {
        let m = crate::testing::uv_sphere(1.0, 10, 20, false);
        let seen = std::sync::Mutex::new(Vec::new());
        let (a, _) =
            unwrap_with_progress(&m, &options(), &|d, n| seen.lock().unwrap().push((d, n)))
                .unwrap();
        assert_eq!(a.corner_uvs, unwrap(&m, &options()).unwrap().0.corner_uvs);
        let seen = seen.into_inner().unwrap();
        assert!(seen.len() > 3, "{seen:?}");
        assert!(seen.iter().all(|&(_, n)| n == 400));
        assert!(seen.windows(2).all(|w| w[0].0 < w[1].0), "{seen:?}");
        assert_eq!(seen.last().unwrap().0, 400, "{seen:?}");
    }

    #[test]
    fn quads_become_triangles_and_bad_sizes_are_errors() {
        let m = crate::testing::plane(3, 0.0);
        assert!(m.face_count() < m.triangles.len(), "quads");
        let (a, _) = unwrap(&m, &options()).unwrap();
        assert_eq!(a.face_count(), m.triangles.len());
        assert_eq!(a.triangles, m.triangles);
        assert_eq!(
            unwrap(
                &m,
                &AtlasOptions {
                    resolution: 0,
                    padding: 0
                }
            )
            .unwrap_err(),
            AtlasError::InvalidSize(0)
        );
        assert_eq!(
            unwrap(&Mesh::default(), &options()).unwrap_err(),
            AtlasError::NoTriangles
        );
    }

    #[test]
    fn a_non_finite_position_is_an_error_not_a_crash() {
        let mut m = crate::testing::plane(3, 0.0);
        m.positions[0][1] = f64::NAN;
        assert!(matches!(
            unwrap(&m, &options()).unwrap_err(),
            AtlasError::Generator(_)
        ));
    }

    #[test]
    fn a_monitor_that_cancels_stops_the_layout() {
        struct Stop;
        impl crate::progress::Monitor for Stop {
            fn progress(&self, _: u64, _: u64) {}
            fn cancelled(&self) -> bool {
                true
            }
        }
        let m = crate::testing::uv_sphere(1.0, 10, 20, false);
        assert_eq!(
            unwrap_with_progress(&m, &options(), &Stop).unwrap_err(),
            AtlasError::Cancelled
        );
    }
}
