//! Polygon meshes and their loaders: one file per format, all returning the same [`Mesh`].
//!
//! Every loader reads untrusted bytes. It returns a [`LoadError`] that names the file and the
//! line, byte offset or element at fault, and never panics; counts read from a header are checked
//! against the size of the file before anything is allocated from them.
//!
//! Conventions (shared by every later stage, see the README):
//! - vertices keep the file's order and count; nothing is welded or reordered, except STL, which
//!   has no shared vertices: its exactly coincident positions are welded, in first-seen order;
//! - polygons are kept as they are in the file (for output) and fan-triangulated from their first
//!   vertex for the computation; triangles with a repeated index are dropped and counted.

pub mod atlas;
pub mod gltf;
pub(crate) mod normals;
pub mod notice;
pub(crate) mod obj;
pub mod orientation;
pub(crate) mod ply;
/// Decimation (meshoptimizer's simplifier, which comes with the `compressed-gltf` feature).
#[cfg(feature = "compressed-gltf")]
pub mod simplify;
pub(crate) mod stl;
pub mod subdivide;
pub mod synthetic;
#[cfg(test)]
mod tests;
pub mod uv;
pub mod wrap;

use std::fmt;
use std::path::{Path, PathBuf};

/// A polygon mesh as read from a file.
///
/// `positions` are in file order. `polygons` holds every face's vertex indices back to back,
/// `polygon_starts[k]..polygon_starts[k + 1]` being face `k` (so `polygon_starts.len()` is the
/// number of faces + 1). `triangles` is the fan triangulation used for the computation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f64; 3]>,
    pub polygons: Vec<u32>,
    pub polygon_starts: Vec<u32>,
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates per face corner, parallel to `polygons` (`corner_uvs[i]` belongs to
    /// corner `polygons[i]`), so a vertex may have different UVs in different faces (a seam).
    ///
    /// Convention: glTF's: `u` to the right, `v` downwards, `(0, 0)` the top-left corner of the
    /// image (the first row of a PNG). The OBJ loader converts `vt` (whose `v` points up) with
    /// `v = 1 − vt_v`; glTF's `TEXCOORD_n` is kept as it is.
    ///
    /// `Some` only when *every* face corner has a usable coordinate: in OBJ every corner names
    /// an existing, finite `vt` (the `t` of `i/t` or `i/t/n`); in glTF every triangle
    /// primitive has a readable UV set of its material's AO (`TEXCOORD_0` unless the
    /// material's `occlusionTexture`, or its first texture, reads another). Otherwise `None`: texture coordinates are not
    /// needed for vertex AO, so their absence or their problems never fail a load.
    /// [`Mesh::from_polygons`] and [`Mesh::push_polygon`] leave it alone (`None` for a new
    /// mesh); code that adds faces to a mesh with UVs must extend it too.
    pub corner_uvs: Option<Vec<[f32; 2]>>,
    /// What the loader noticed on the way (format, dropped triangles, welded vertices).
    pub info: LoadInfo,
}

/// Facts about a load worth telling the user.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LoadInfo {
    /// The format that was read, e.g. `"obj"`, `"ply (binary_little_endian)"`.
    pub format: String,
    /// Triangles dropped because two of their indices were equal.
    pub dropped_degenerate_triangles: usize,
    /// STL only: how many input corners were merged into an earlier identical position.
    pub welded_vertices: usize,
    /// glTF only: the compressed geometry decoded on load ("3 meshopt-compressed buffer views
    /// and 1 Draco-compressed primitives"); `None` for uncompressed files. A glTF output of
    /// such an input holds the geometry uncompressed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decoded_compression: Option<String>,
}

/// Limits that protect against hostile or accidental huge inputs.
#[derive(Clone, Copy, Debug)]
pub struct LoadOptions {
    /// Refuse meshes with more vertices than this (also bounds every allocation from a header).
    pub max_vertices: usize,
    /// Refuse meshes with more triangles than this.
    pub max_triangles: usize,
}

impl Default for LoadOptions {
    fn default() -> Self {
        // 50 M vertices is ~1.2 GB of f64 positions: generous for a desktop, far below what a
        // lying header could ask for.
        LoadOptions {
            max_vertices: 50_000_000,
            max_triangles: 100_000_000,
        }
    }
}

/// Where in a file a problem is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// 1-based line number in a text file.
    Line(usize),
    /// Byte offset from the start of a binary file.
    Byte(u64),
    /// An element of a structured file: e.g. `("face", 12)` or `("accessor", 3)`.
    Element(&'static str, usize),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(b) => write!(f, "byte {b}"),
            Location::Element(what, i) => write!(f, "{what} {i}"),
        }
    }
}

/// What went wrong, as a type a caller (or a test) can match on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LoadErrorKind {
    /// The file could not be read (the message is the OS error).
    Io(String),
    /// The file name's extension is not a format we read.
    UnknownExtension,
    /// The file holds no bytes (or nothing but whitespace and comments).
    Empty,
    /// The file parsed but has no face with three or more distinct vertices.
    NoFaces,
    /// The bytes are not the format the extension promises.
    WrongFormat(String),
    /// A malformed statement, header or value.
    Syntax(String),
    /// A vertex index outside the vertex list.
    IndexOutOfRange { index: i64, vertices: usize },
    /// A face with fewer than three vertices.
    FaceTooSmall(usize),
    /// A coordinate that is NaN or infinite.
    NonFinite,
    /// The file ends before the data its header promises.
    Truncated,
    /// More vertices or triangles than the configured limit.
    TooLarge {
        what: &'static str,
        count: u64,
        limit: u64,
    },
    /// glTF: a buffer URI that leaves the input's folder.
    UnsafeUri(String),
    /// Anything else a format reports.
    Other(String),
}

impl fmt::Display for LoadErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use LoadErrorKind::*;
        match self {
            Io(m) => write!(f, "cannot read: {m}"),
            UnknownExtension => write!(
                f,
                "unknown file extension (expected .obj, .ply, .stl, .gltf or .glb)"
            ),
            Empty => write!(f, "the file is empty"),
            NoFaces => write!(f, "the mesh has no faces with three distinct vertices"),
            WrongFormat(m) => write!(f, "not a valid file of this format: {m}"),
            Syntax(m) => write!(f, "{m}"),
            IndexOutOfRange { index, vertices } => write!(
                f,
                "vertex index {index} is out of range (the file has {vertices} vertices so far)"
            ),
            FaceTooSmall(n) => write!(f, "a face needs at least 3 vertices, this one has {n}"),
            NonFinite => write!(f, "a coordinate is NaN or infinite"),
            Truncated => write!(f, "the file ends before the data its header announces"),
            TooLarge { what, count, limit } => write!(
                f,
                "{count} {what} is more than the limit of {limit} (see --max-elements)"
            ),
            UnsafeUri(u) => write!(
                f,
                "buffer URI {u:?} points outside the input's folder; refusing to read it"
            ),
            Other(m) => write!(f, "{m}"),
        }
    }
}

/// An error from a loader: the file, where in it, and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadError {
    pub path: PathBuf,
    pub location: Option<Location>,
    pub kind: LoadErrorKind,
}

impl LoadError {
    pub fn new(path: &Path, location: Option<Location>, kind: LoadErrorKind) -> Self {
        LoadError {
            path: path.to_path_buf(),
            location,
            kind,
        }
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            Some(loc) => write!(f, "{}: {}: {}", self.path.display(), loc, self.kind),
            None => write!(f, "{}: {}", self.path.display(), self.kind),
        }
    }
}

impl std::error::Error for LoadError {}

/// The formats we read, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Obj,
    Ply,
    Stl,
    Gltf,
    Glb,
}

impl Format {
    /// The format of a path by its extension (case-insensitive), if we read it.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "obj" => Format::Obj,
            "ply" => Format::Ply,
            "stl" => Format::Stl,
            "gltf" => Format::Gltf,
            "glb" => Format::Glb,
            _ => return None,
        })
    }
}

/// Reads a mesh file, choosing the loader by extension.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    let (format, bytes) = read_file(path)?;
    load_bytes(&bytes, format, path, options)
}

/// [`load`], and for a glTF file (`.gltf`, `.glb`) also its [`gltf::GltfSource`]: its
/// document, buffers and where each vertex came from, which the preserving glTF writer needs,
/// so that the file is read and parsed once. The source is `None` for the other formats.
pub fn load_with_source(
    path: &Path,
    options: &LoadOptions,
) -> Result<(Mesh, Option<gltf::GltfSource>), LoadError> {
    let (format, bytes) = read_file(path)?;
    match format {
        Format::Gltf | Format::Glb => {
            let binary = format == Format::Glb;
            let (mesh, source) = gltf::parse_with_source(&bytes, path, binary, options)?;
            Ok((finish(mesh, path, options)?, Some(source)))
        }
        _ => Ok((load_bytes(&bytes, format, path, options)?, None)),
    }
}

/// The format a path's extension names, and the file's bytes.
fn read_file(path: &Path) -> Result<(Format, Vec<u8>), LoadError> {
    if path.is_dir() {
        return Err(LoadError::new(
            path,
            None,
            LoadErrorKind::Other(
                "is a folder, not a mesh file (give a .obj, .ply, .stl, .gltf or .glb file)".into(),
            ),
        ));
    }
    let format = Format::from_path(path)
        .ok_or_else(|| LoadError::new(path, None, LoadErrorKind::UnknownExtension))?;
    let bytes = std::fs::read(path)
        .map_err(|e| LoadError::new(path, None, LoadErrorKind::Io(e.to_string())))?;
    Ok((format, bytes))
}

/// Parses mesh bytes of a known format. `path` names the file in errors and, for glTF, is where
/// external buffers are looked up (they must lie in its folder).
pub fn load_bytes(
    bytes: &[u8],
    format: Format,
    path: &Path,
    options: &LoadOptions,
) -> Result<Mesh, LoadError> {
    let mesh = match format {
        Format::Obj => obj::parse(bytes, path, options)?,
        Format::Ply => ply::parse(bytes, path, options)?,
        Format::Stl => stl::parse(bytes, path, options)?,
        Format::Gltf => gltf::parse(bytes, path, false, options)?,
        Format::Glb => gltf::parse(bytes, path, true, options)?,
    };
    finish(mesh, path, options)
}

/// The positions of triangle `t`'s corners; `None` when an index is out of range.
pub(crate) fn triangle_corners(positions: &[[f64; 3]], t: &[u32; 3]) -> Option<[[f64; 3]; 3]> {
    Some([
        *positions.get(t[0] as usize)?,
        *positions.get(t[1] as usize)?,
        *positions.get(t[2] as usize)?,
    ])
}

/// Checks that every loader's result obeys the [`Mesh`] invariants and the limits.
fn finish(mesh: Mesh, path: &Path, options: &LoadOptions) -> Result<Mesh, LoadError> {
    if mesh.positions.len() > options.max_vertices {
        return Err(LoadError::new(
            path,
            None,
            LoadErrorKind::TooLarge {
                what: "vertices",
                count: mesh.positions.len() as u64,
                limit: options.max_vertices as u64,
            },
        ));
    }
    if mesh.triangles.is_empty() {
        return Err(LoadError::new(path, None, LoadErrorKind::NoFaces));
    }
    debug_assert!(mesh.validate().is_ok(), "{:?}", mesh.validate());
    Ok(mesh)
}

impl Mesh {
    /// Builds a mesh from positions and polygons (each at least 3 indices), triangulating them.
    /// Indices must be in range (checked by the caller; asserted here in debug builds).
    pub fn from_polygons<I, P>(positions: Vec<[f64; 3]>, polygons: I) -> Mesh
    where
        I: IntoIterator<Item = P>,
        P: AsRef<[u32]>,
    {
        let mut mesh = Mesh {
            positions,
            polygon_starts: vec![0],
            ..Mesh::default()
        };
        for p in polygons {
            mesh.push_polygon(p.as_ref());
        }
        mesh
    }

    /// Appends one polygon (≥ 3 in-range indices) and its fan triangles.
    pub fn push_polygon(&mut self, poly: &[u32]) {
        debug_assert!(poly.len() >= 3);
        debug_assert!(poly.iter().all(|&i| (i as usize) < self.positions.len()));
        if self.polygon_starts.is_empty() {
            self.polygon_starts.push(0);
        }
        self.polygons.extend_from_slice(poly);
        self.polygon_starts.push(self.polygons.len() as u32);
        for k in 1..poly.len() - 1 {
            self.push_triangle([poly[0], poly[k], poly[k + 1]]);
        }
    }

    /// Appends a computation triangle (not a face), dropping it if two indices are equal.
    pub fn push_triangle(&mut self, t: [u32; 3]) {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            self.info.dropped_degenerate_triangles += 1;
        } else {
            self.triangles.push(t);
        }
    }

    /// Number of faces (polygons) as in the file.
    pub fn face_count(&self) -> usize {
        self.polygon_starts.len().saturating_sub(1)
    }

    /// Face `k`'s vertex indices.
    pub fn face(&self, k: usize) -> &[u32] {
        &self.polygons[self.polygon_starts[k] as usize..self.polygon_starts[k + 1] as usize]
    }

    /// Checks the structural invariants: indices in range, finite positions, consistent faces.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if let Some(p) = self
            .positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(format!("position {p} is not finite"));
        }
        for (k, t) in self.triangles.iter().enumerate() {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(format!("triangle {k} has an index out of range"));
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(format!("triangle {k} repeats an index"));
            }
        }
        if !self.polygon_starts.is_empty() {
            if self.polygon_starts[0] != 0
                || *self.polygon_starts.last().unwrap() as usize != self.polygons.len()
                || self.polygon_starts.windows(2).any(|w| w[1] < w[0] + 3)
            {
                return Err("polygon_starts is inconsistent".into());
            }
            if self.polygons.iter().any(|&i| i as usize >= n) {
                return Err("a polygon has an index out of range".into());
            }
        }
        if let Some(uvs) = &self.corner_uvs {
            if uvs.len() != self.polygons.len() {
                return Err(format!(
                    "corner_uvs has {} entries for {} face corners",
                    uvs.len(),
                    self.polygons.len()
                ));
            }
            if !uvs.iter().flatten().all(|c| c.is_finite()) {
                return Err("a texture coordinate is not finite".into());
            }
        }
        Ok(())
    }

    /// Axis-aligned bounds of all vertices (used or not): `(min, max)`.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.positions {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        (lo, hi)
    }

    /// Every vertex relative to the bounding-box centre, as f32 `x y z` in a row: the input of
    /// the C++ meshoptimizer, whose results then depend on shapes, not on where the mesh sits,
    /// with the precision f32 keeps near the origin.
    #[cfg(feature = "compressed-gltf")]
    pub(crate) fn centred_f32(&self) -> Vec<f32> {
        let (lo, hi) = self.bounds();
        let center: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
        self.positions
            .iter()
            .flat_map(|p| [0, 1, 2].map(|a| (p[a] - center[a]) as f32))
            .collect()
    }

    /// The scene length L: the length of the bounding-box diagonal of all vertices.
    pub fn scene_length(&self) -> f64 {
        let (lo, hi) = self.bounds();
        if self.positions.is_empty() {
            return 0.0;
        }
        ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
    }
}
