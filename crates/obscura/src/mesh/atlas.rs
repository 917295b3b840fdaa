//! UV atlas generation: texture coordinates for a mesh that has none, so that it can be baked
//! into a texture (`--atlas auto|new`).
//!
//! This work is based on xatlas (Jonathan Young, <https://github.com/jpcy/xatlas>, MIT), itself
//! derived from NVIDIA's Texture Tools and thekla_atlas (Ignacio Castaño): charts grown from
//! seed faces by a proxy-fit/roundness/straightness cost (Sander, Wood, Gortler, Snyder, Hoppe,
//! "Multi-Chart Geometry Images", SGP 2003), each flattened by least squares conformal maps
//! (Lévy, Petitjean, Ray, Maillot, "Least Squares Conformal Maps for Automatic Texture Atlas
//! Generation", SIGGRAPH 2002), then packed into one square texture by rasterized placement.
//!
//! The C++ library comes compiled by the `xatlas-rs` crate (0.1.3, which vendors the xatlas of
//! 2019). That crate's own Rust bindings name the functions by their MSVC-mangled symbols
//! (`?Create@xatlas@@…`) and so do not link on Linux or macOS; the functions used here are
//! declared below with both manglings (Itanium for GCC/Clang, MSVC for Windows), over the
//! layouts of the vendored `xatlas.h`.
//!
//! What [`unwrap`] returns: the same mesh, positions, vertex order and [`Mesh::triangles`]
//! untouched (so per-vertex results are unchanged), with its faces replaced by their fan
//! triangles (a chart border may run through a polygon, and a polygon corner has one UV) and
//! [`Mesh::corner_uvs`] set from the atlas. Writers that need one UV per vertex (glTF, PLY) copy
//! a vertex at each seam; see [`crate::output`].

use super::Mesh;
#[cfg(feature = "atlas")]
use std::os::raw::{c_char, c_int, c_void};

/// How the atlas is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtlasOptions {
    /// The side of the square texture the layout is packed into, in texels.
    pub resolution: u32,
    /// Empty texels kept around every chart (the texture bake's dilation, `--dilate`, grows
    /// each island this far without reaching its neighbours).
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
    /// Packing tries: the density is lowered by 15 % a try until every chart fits the one
    /// texture (16 tries per padding).
    pub attempts: u32,
    /// The padding the charts were packed with: [`AtlasOptions::padding`], or half of it (and
    /// so on, down to 1) when the charts did not fit with it.
    pub padding: u32,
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
}

/// Lays out `mesh`'s triangles in a new UV atlas (see the module docs for what changes).
///
/// Deterministic: the same mesh and options give the same UVs (xatlas's packer draws from a
/// fixed-seed generator, and its threads split work without changing results; tests check
/// this). Zero-area triangles are given the UV of one chart corner (they cover no texel).
/// xatlas's charts can overlap at a few texels (a chart that folds over itself in its
/// flattening: 30 texels of 1024² on cow); a texture bake over a generated atlas should bake
/// those texels from one chart ([`crate::texture::Overlap::Nearest`]), as the command line does.
/// Errors: no triangles, too large, or charts that cannot be packed into one texture.
pub fn unwrap(mesh: &Mesh, options: &AtlasOptions) -> Result<(Mesh, AtlasStats), AtlasError> {
    unwrap_with_progress(mesh, options, &|_, _| {})
}

/// [`unwrap`], reporting to `progress` as xatlas does (out of 400: a hundred each for growing
/// the charts, flattening them, packing them and writing the layout; it cannot be cancelled).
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

/// What xatlas's progress callback reports to (through its `userData` pointer).
#[cfg(feature = "atlas")]
struct Reporter<'a> {
    progress: crate::progress::Progress<'a>,
    done: std::sync::atomic::AtomicU64,
}

/// xatlas's progress callback: `category` (0 charts, 1 flattening, 2 packing, 3 the output)
/// and its percentage, as work done out of 400, never going back (packing may run several
/// times). Called under xatlas's own lock, possibly from its worker threads.
///
/// # Safety
/// `user` points to a live [`Reporter`].
#[cfg(feature = "atlas")]
unsafe extern "C" fn report(category: c_int, percent: c_int, user: *mut c_void) {
    use std::sync::atomic::Ordering;
    // SAFETY: the caller's contract.
    let r = unsafe { &*(user as *const Reporter<'_>) };
    let done = category.clamp(0, 3) as u64 * 100 + percent.clamp(0, 100) as u64;
    if r.done.fetch_max(done, Ordering::Relaxed) < done {
        // No unwinding into C++.
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            r.progress.progress(done, 400)
        }));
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

/// [`unwrap_with_progress`] with the generator: the input checked and scaled, charts grown
/// and flattened once, then packed (at lower densities and paddings until they fit) and read
/// back as the mesh's corner UVs.
#[cfg(feature = "atlas")]
fn generate(
    mesh: &Mesh,
    options: &AtlasOptions,
    progress: crate::progress::Progress<'_>,
) -> Result<(Mesh, AtlasStats), AtlasError> {
    let t0 = std::time::Instant::now();
    let input = Input::new(mesh, options)?;
    silence();

    let atlas = Atlas::new();
    input.add_to(&atlas, mesh)?;
    let reporter = Reporter {
        progress,
        done: std::sync::atomic::AtomicU64::new(0),
    };
    let user = &reporter as *const Reporter<'_> as *mut c_void;
    // SAFETY: a live atlas with one mesh; the progress callback gets `user`, which points to
    // `reporter`, alive until the end of this function (after the last xatlas call). Charts
    // are computed and flattened once; only the packing is repeated below.
    unsafe {
        ffi::ComputeCharts(atlas.0, ffi::ChartOptions::default(), Some(report), user);
        ffi::ParameterizeCharts(atlas.0, None, Some(report), user);
    }

    // xatlas picks the density for the resolution by an estimate of 75 % use; when its charts
    // then need a second texture, pack again at a lower density (each try 15 % fewer texels
    // per unit) until they fit one. Padding does not shrink with the density: many small
    // charts with wide margins never fit, however small the charts become, so after 16 tries
    // (a fourteenth of the first density) the padding is halved and the tries begin again,
    // down to 1 texel; only then is the layout given up.
    let mut paddings = vec![options.padding];
    while let Some(&p) = paddings.last().filter(|&&p| p > 1) {
        paddings.push(p / 2);
    }
    // A padding at which the charts cannot fit at any density is skipped rather than tried 16
    // times (each try packs every chart): every chart covers a texel, and charts at least
    // `padding` apart claim disjoint squares of side 1 + padding, which can stick out of the
    // texture by half a padding. So n charts need n·(1 + p)² ≤ (resolution + p)² texels.
    // Only hopeless paddings are skipped, so the layout is the same; the last one (1) is
    // always tried.
    // SAFETY: a live atlas whose charts are computed and parameterized.
    let charts = u64::from(unsafe { (*atlas.0).chart_count });
    let fits = |p: u32| {
        let (p, side) = (u64::from(p), u64::from(options.resolution));
        charts * (1 + p) * (1 + p) <= (side + p) * (side + p)
    };
    let last = paddings.len() - 1;
    let paddings: Vec<u32> = (paddings.iter().enumerate())
        .filter(|&(k, &p)| k == last || fits(p))
        .map(|(_, &p)| p)
        .collect();
    let mut attempts = 0;
    for padding in paddings {
        let mut texels_per_unit = 0.0f32;
        for _ in 1..=16 {
            attempts += 1;
            let pack = ffi::PackOptions {
                attempts: 4096,
                texels_per_unit,
                resolution: options.resolution,
                max_chart_size: options.resolution,
                block_align: false,
                conservative: padding > 0,
                padding,
            };
            // SAFETY: a live atlas whose charts are parameterized; `user` as above.
            unsafe { ffi::PackCharts(atlas.0, pack, Some(report), user) };
            // SAFETY: after packing the atlas holds `meshCount` meshes with the arrays it owns.
            let a = unsafe { &*atlas.0 };
            if a.atlas_count > 1 || a.mesh_count != 1 {
                texels_per_unit = 0.85 * a.texels_per_unit;
                if texels_per_unit.is_nan() || texels_per_unit <= 0.0 {
                    break;
                }
                continue;
            }
            // SAFETY: `meshCount == 1`: `meshes` points to one mesh, whose arrays hold the counts
            // it states; all live until the atlas is destroyed (after their last use below).
            let out = unsafe { &*a.meshes };
            // SAFETY: as above.
            let Some(uvs) = (unsafe { layout_uvs(a, out, &input.indices) }) else {
                break;
            };
            input.check_flat(&uvs)?;
            let mut result = Mesh::from_polygons(mesh.positions.clone(), mesh.triangles.iter());
            result.info = mesh.info.clone();
            result.corner_uvs = Some(uvs);
            debug_assert_eq!(result.triangles, mesh.triangles);
            let stats = AtlasStats {
                charts: a.chart_count,
                uv_vertices: out.vertex_count,
                texels_per_unit: (a.texels_per_unit as f64 * input.scale) as f32,
                attempts,
                padding,
                seconds: t0.elapsed().as_secs_f64(),
            };
            return Ok((result, stats));
        }
    }
    Err(AtlasError::DoesNotFit {
        resolution: options.resolution,
        padding: options.padding,
    })
}

/// The mesh as xatlas is given it, with what judging its layout needs.
#[cfg(feature = "atlas")]
struct Input {
    /// The triangles' vertex indices, three a triangle.
    indices: Vec<u32>,
    /// Each triangle's area in the mesh.
    areas: Vec<f64>,
    /// Their sum.
    total: f64,
    /// The factor the positions were scaled by (mean triangle area 1).
    scale: f64,
    /// Positions relative to the bounding-box centre, scaled, as f32, three a vertex.
    positions: Vec<f32>,
}

#[cfg(feature = "atlas")]
impl Input {
    /// Checks the options and the mesh (a valid size, triangles, indices that fit u32), then
    /// makes xatlas's input.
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
        // Positions relative to the bounding-box centre, as f32 (xatlas's input type), scaled
        // so that the mean triangle has area 1: the layout depends on shapes, not on where the
        // mesh sits or on its units. xatlas tests areas against FLT_EPSILON, so a small scan
        // (0.1 units across, 269k triangles: areas near 4e-8) came out with almost every
        // triangle flat at UV (0, 0).
        let areas = triangle_areas(mesh);
        let total: f64 = areas.iter().sum();
        let scale = if total > 0.0 && total.is_finite() {
            (areas.len() as f64 / total).sqrt()
        } else {
            1.0
        };
        let positions: Vec<f32> = mesh
            .centred_f32()
            .iter()
            .map(|&c| (c as f64 * scale) as f32)
            .collect();
        Ok(Input {
            indices,
            areas,
            total,
            scale,
            positions,
        })
    }

    /// Adds the mesh (`mesh`'s vertex count, this input's positions and indices) to `atlas`.
    fn add_to(&self, atlas: &Atlas, mesh: &Mesh) -> Result<(), AtlasError> {
        let decl = ffi::MeshDecl {
            vertex_count: mesh.positions.len() as u32,
            vertex_position_data: self.positions.as_ptr() as *const c_void,
            vertex_position_stride: 12,
            vertex_normal_data: std::ptr::null(),
            vertex_normal_stride: 0,
            vertex_uv_data: std::ptr::null(),
            vertex_uv_stride: 0,
            index_count: self.indices.len() as u32,
            index_data: self.indices.as_ptr() as *const c_void,
            index_offset: 0,
            index_format: ffi::INDEX_UINT32,
            face_ignore_data: std::ptr::null(),
        };
        // SAFETY: `decl` points into `positions` and `indices`, alive for the call (xatlas
        // copies them); every index is below `vertex_count` (a `Mesh` invariant).
        if unsafe { ffi::AddMesh(atlas.0, &decl) } != 0 {
            return Err(AtlasError::TooLarge);
        }
        Ok(())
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

/// The corner UVs of a packed layout, in the unit square: output triangle k is input
/// triangle k (xatlas keeps the order) and its corners are output vertices whose `xref` is
/// the input vertex (`indices`). `None` when the layout has another number of corners.
///
/// # Safety
/// `out` is `a`'s one mesh, whose arrays hold the counts it states.
#[cfg(feature = "atlas")]
unsafe fn layout_uvs(a: &ffi::Atlas, out: &ffi::Mesh, indices: &[u32]) -> Option<Vec<[f32; 2]>> {
    // SAFETY: the caller's contract.
    let vertices = unsafe { slice(out.vertex_array, out.vertex_count) };
    // SAFETY: as above.
    let out_indices = unsafe { slice(out.index_array, out.index_count) };
    if out_indices.len() != indices.len() {
        return None;
    }
    let size = [a.width.max(1) as f32, a.height.max(1) as f32];
    let mut uvs = Vec::with_capacity(indices.len());
    for (k, &o) in out_indices.iter().enumerate() {
        let v = vertices.get(o as usize);
        debug_assert!(v.is_none_or(|v| v.xref == indices[k]));
        let uv = v.map_or([0.0; 2], |v| {
            if v.atlas_index < 0 {
                [0.0; 2]
            } else {
                [v.uv[0] / size[0], v.uv[1] / size[1]]
            }
        });
        uvs.push(uv.map(|c| if c.is_finite() { c } else { 0.0 }));
    }
    Some(uvs)
}

#[cfg(feature = "atlas")]
/// # Safety
/// `ptr` points to `len` initialized items (or `len` is 0).
unsafe fn slice<'a, T>(ptr: *const T, len: u32) -> &'a [T] {
    if len == 0 || ptr.is_null() {
        &[]
    } else {
        // SAFETY: the caller's promise.
        unsafe { std::slice::from_raw_parts(ptr, len as usize) }
    }
}

#[cfg(feature = "atlas")]
/// xatlas prints its warnings with `printf` (onto our stdout); turn its printing off, once.
fn silence() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    // SAFETY: a null print function is xatlas's documented "no printing".
    ONCE.call_once(|| unsafe { ffi::SetPrint(None, false) });
}

#[cfg(feature = "atlas")]
/// An `xatlas::Atlas`, destroyed on drop.
struct Atlas(*mut ffi::Atlas);

#[cfg(feature = "atlas")]
impl Atlas {
    fn new() -> Atlas {
        // SAFETY: Create has no preconditions.
        Atlas(unsafe { ffi::Create() })
    }
}

#[cfg(feature = "atlas")]
impl Drop for Atlas {
    fn drop(&mut self) {
        // SAFETY: created by Create, destroyed once.
        unsafe { ffi::Destroy(self.0) }
    }
}

#[cfg(feature = "atlas")]
/// The C++ API of the vendored `xatlas.h` (xatlas-rs 0.1.3), as far as it is used.
#[allow(non_snake_case)]
mod ffi {
    use super::*;

    pub const INDEX_UINT32: c_int = 1;

    #[repr(C)]
    pub struct Vertex {
        pub atlas_index: i32,
        pub uv: [f32; 2],
        pub xref: u32,
    }

    #[repr(C)]
    pub struct Mesh {
        pub chart_array: *mut c_void,
        pub chart_count: u32,
        pub index_array: *mut u32,
        pub index_count: u32,
        pub vertex_array: *mut Vertex,
        pub vertex_count: u32,
    }

    #[repr(C)]
    pub struct Atlas {
        pub width: u32,
        pub height: u32,
        pub atlas_count: u32,
        pub chart_count: u32,
        pub mesh_count: u32,
        pub meshes: *mut Mesh,
        pub utilization: *mut f32,
        pub texels_per_unit: f32,
    }

    #[repr(C)]
    pub struct MeshDecl {
        pub vertex_count: u32,
        pub vertex_position_data: *const c_void,
        pub vertex_position_stride: u32,
        pub vertex_normal_data: *const c_void,
        pub vertex_normal_stride: u32,
        pub vertex_uv_data: *const c_void,
        pub vertex_uv_stride: u32,
        pub index_count: u32,
        pub index_data: *const c_void,
        pub index_offset: i32,
        pub index_format: c_int,
        pub face_ignore_data: *const bool,
    }

    /// xatlas's defaults (`xatlas.h`).
    #[repr(C)]
    pub struct ChartOptions {
        pub max_chart_area: f32,
        pub max_boundary_length: f32,
        pub proxy_fit_metric_weight: f32,
        pub roundness_metric_weight: f32,
        pub straightness_metric_weight: f32,
        pub normal_seam_metric_weight: f32,
        pub texture_seam_metric_weight: f32,
        pub max_threshold: f32,
        pub grow_face_count: u32,
        pub max_iterations: u32,
    }

    impl Default for ChartOptions {
        fn default() -> Self {
            ChartOptions {
                max_chart_area: 0.0,
                max_boundary_length: 0.0,
                proxy_fit_metric_weight: 2.0,
                roundness_metric_weight: 0.01,
                straightness_metric_weight: 6.0,
                normal_seam_metric_weight: 4.0,
                texture_seam_metric_weight: 0.5,
                max_threshold: 2.0,
                grow_face_count: 32,
                max_iterations: 1,
            }
        }
    }

    #[repr(C)]
    pub struct PackOptions {
        pub attempts: c_int,
        pub texels_per_unit: f32,
        pub resolution: u32,
        pub max_chart_size: u32,
        pub block_align: bool,
        pub conservative: bool,
        pub padding: u32,
    }

    pub type ParameterizeFunc =
        Option<unsafe extern "C" fn(*const f32, *mut f32, u32, *const u32, u32, bool)>;
    pub type ProgressFunc = Option<unsafe extern "C" fn(c_int, c_int, *mut c_void)>;
    pub type PrintFunc = Option<unsafe extern "C" fn(*const c_char, ...) -> c_int>;

    // Resolved from the static library that xatlas-rs's build script compiles and bundles into
    // its rlib (linked because of the `use` below).
    use xatlas_rs as _;
    /// Declares xatlas's functions, each by its mangled names: Itanium (GCC, Clang), then MSVC.
    macro_rules! xatlas {
        ($($itanium:literal $msvc:literal fn $name:ident($($arg:ident: $ty:ty),*) $(-> $ret:ty)?;)*) => {
            unsafe extern "C" {
                $(
                    #[cfg_attr(not(target_env = "msvc"), link_name = $itanium)]
                    #[cfg_attr(target_env = "msvc", link_name = $msvc)]
                    pub fn $name($($arg: $ty),*) $(-> $ret)?;
                )*
            }
        };
    }

    xatlas! {
        "_ZN6xatlas6CreateEv"
        "\u{1}?Create@xatlas@@YAPEAUAtlas@1@XZ"
        fn Create() -> *mut Atlas;

        "_ZN6xatlas7DestroyEPNS_5AtlasE"
        "\u{1}?Destroy@xatlas@@YAXPEAUAtlas@1@@Z"
        fn Destroy(atlas: *mut Atlas);

        "_ZN6xatlas7AddMeshEPNS_5AtlasERKNS_8MeshDeclE"
        "\u{1}?AddMesh@xatlas@@YA?AW4Enum@AddMeshError@1@PEAUAtlas@1@AEBUMeshDecl@1@@Z"
        fn AddMesh(atlas: *mut Atlas, decl: *const MeshDecl) -> c_int;

        "_ZN6xatlas13ComputeChartsEPNS_5AtlasENS_12ChartOptionsEPFvNS_16ProgressCategory4EnumEiPvES5_"
        "\u{1}?ComputeCharts@xatlas@@YAXPEAUAtlas@1@UChartOptions@1@P6AXW4Enum@ProgressCategory@1@HPEAX@Z3@Z"
        fn ComputeCharts(atlas: *mut Atlas, chart: ChartOptions, progress: ProgressFunc, user: *mut c_void);

        "_ZN6xatlas18ParameterizeChartsEPNS_5AtlasEPFvPKfPfjPKjjbEPFvNS_16ProgressCategory4EnumEiPvESB_"
        "\u{1}?ParameterizeCharts@xatlas@@YAXPEAUAtlas@1@P6AXPEBMPEAMIPEBII_N@ZP6AXW4Enum@ProgressCategory@1@HPEAX@Z7@Z"
        fn ParameterizeCharts(atlas: *mut Atlas, parameterize: ParameterizeFunc, progress: ProgressFunc, user: *mut c_void);

        "_ZN6xatlas10PackChartsEPNS_5AtlasENS_11PackOptionsEPFvNS_16ProgressCategory4EnumEiPvES5_"
        "\u{1}?PackCharts@xatlas@@YAXPEAUAtlas@1@UPackOptions@1@P6AXW4Enum@ProgressCategory@1@HPEAX@Z3@Z"
        fn PackCharts(atlas: *mut Atlas, pack: PackOptions, progress: ProgressFunc, user: *mut c_void);

        "_ZN6xatlas8SetPrintEPFiPKczEb"
        "\u{1}?SetPrint@xatlas@@YAXP6AHPEBDZZ_N@Z"
        fn SetPrint(print: PrintFunc, verbose: bool);
    }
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
        // Radius 1e-4 with 992 triangles: each about 1e-10 in area, below xatlas's own area
        // epsilon (FLT_EPSILON), which would leave them without UV area.
        let unit = crate::testing::uv_sphere(1.0, 16, 32, false);
        let (_, unit_stats) = unwrap(&unit, &options()).unwrap();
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
        let mut moved = m.clone();
        for p in &mut moved.positions {
            *p = [p[0] + 0.5, p[1] - 2.0, p[2] + 4.0];
        }
        let (c, _) = unwrap(&moved, &options()).unwrap();
        assert_eq!(a.corner_uvs, c.corner_uvs);
    }

    #[test]
    fn charts_that_do_not_fit_with_their_padding_are_packed_with_less() {
        // 400 separate triangles, 400 charts: with 4 texels of padding around each they do
        // not fit one 128² texture however small they are drawn (xatlas gives up after 16
        // tries), with less they do.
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
        assert!(stats.padding < 4 && stats.padding >= 1, "{stats:?}");
        assert!(stats.attempts > 16, "{stats:?}");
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
        assert!(seen.last().unwrap().0 >= 300, "{seen:?}");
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
}
