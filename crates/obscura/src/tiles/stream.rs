//! The streaming pre-pass of `obscura tile`: chunk files cut from a binary PLY, an OBJ, a GLB
//! or a glTF without holding the mesh, byte for byte the chunks that [`super::chunk::write_chunks`] cuts from the mesh in
//! memory.
//!
//! Three passes, none of which holds the faces of the whole mesh:
//! 1. the vertices: their positions (3 × f64 each: the split of [`super::plan::assign`] is an
//!    exact k-d split by order statistics, so it needs every position, and the chunks hold
//!    them as f64), their bounding box (the frame and the scene length L) and the tile of
//!    each vertex;
//! 2. the faces, fan-triangulated as a load does: each triangle goes to the tiles of its
//!    corners and to every tile whose box grown by the halo reach ([`super::halo`]) meets its
//!    box (found through a coarse grid over the scene, then the same test as
//!    [`super::halo::extract`]), appended with global vertex indices, in the file's order, to
//!    one temporary file per tile; on the way the orientation sums of
//!    [`crate::mesh::orientation::analyze`] are added in the same order, so its verdict is the same;
//! 3. per tile: its temporary file becomes its chunk (the vertices it uses, ascending, then
//!    its triangles in local indices), flipped if `--orientation auto` decided so. When that
//!    decision needs the mesh's edge counts, they are counted first tile by tile: an edge is
//!    counted in the tile of its lower vertex, whose file holds every triangle around that
//!    vertex, so each edge is seen whole exactly once.
//!
//! Memory: 24 bytes per vertex for the positions and 4 for the tiles (plus 4 while splitting
//! and 4 for the per-tile vertex lists in pass 3), a 16 MB buffer of routed triangles, and in
//! pass 3 one chunk's triangles — against the mesh, its polygons and the orientation's edge
//! lists of an in-memory cut (about 120 bytes per vertex) or a whole bake (about 130 per
//! element). Disk: the temporary files hold each triangle once per tile it goes to, 12 bytes
//! each, beside the chunks, and are removed as each chunk is written (and on failure).
//!
//! Binary PLY (`crate::mesh::ply::stream`), OBJ (`crate::mesh::obj::stream`, read by
//! lines: passes 1 and 2 each read the file once more) and glTF (`crate::mesh::gltf::stream`:
//! a GLB, or a `.gltf` with its buffers in `.bin` files beside it or in `data:` URIs, read
//! accessor by accessor in 1 MiB pieces; its pass 1 is a whole load's walk, the triangles
//! counted and not kept, so that its checks and errors are a load's in a load's order, and
//! pass 2 reads the index accessors again) stream. [`write_chunks_streaming`] answers
//! [`Streaming::NotStreamed`], with the reason, for the other inputs — ascii PLY, STL, glTF
//! whose geometry is compressed (meshopt, Draco: decoded in memory by a load) — which the
//! caller cuts from memory.

use super::chunk::{chunk_name, needs_whole_mesh, write_chunk};
use super::halo::{self, Scope, TileMesh};
use super::identity::Identity;
use super::{plan, TileError, TileId};
use crate::bake::BakeOptions;
use crate::element::Frame;
use crate::mesh::gltf::stream::GltfStream;
use crate::mesh::obj::stream::ObjStream;
use crate::mesh::orientation::{self, EdgeCounts, Evidence, Oriented, Policy};
use crate::mesh::ply::stream::PlyStream;
use crate::mesh::ply::{Role, Sink};
use crate::mesh::{Format, LoadError, LoadErrorKind, LoadOptions, Mesh};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Routed triangles held before they are appended to their tiles' files (16 bytes each).
const BUFFERED: usize = 1 << 20;

/// What a streamed cut did.
#[derive(Clone, Debug)]
pub struct Streamed {
    /// The chunk files, in tile order.
    pub paths: Vec<PathBuf>,
    pub vertices: usize,
    pub triangles: usize,
    /// Degenerate triangles dropped (repeated index), as a load counts them.
    pub dropped_degenerate_triangles: usize,
    /// The orientation decision, made on the whole mesh. Its edge fractions are 0 when the
    /// verdict did not depend on them (an open sheet or no volume: unclear either way) and
    /// were therefore not counted.
    pub oriented: Oriented,
    /// The input's format, e.g. `ply (binary_little_endian)`.
    pub format: String,
}

/// What [`write_chunks_streaming`] did: cut the chunks, or nothing because the input does not
/// stream (the reason, for a message), in which case the caller cuts it from memory.
#[derive(Clone, Debug)]
pub enum Streaming {
    Done(Streamed),
    NotStreamed(String),
}

impl Streaming {
    /// The cut, if the input streamed.
    pub fn done(self) -> Option<Streamed> {
        match self {
            Streaming::Done(s) => Some(s),
            Streaming::NotStreamed(_) => None,
        }
    }
}

/// Cuts the binary PLY, OBJ, GLB or glTF at `path` into `n` chunks in `dir` as
/// [`super::chunk::write_chunks`] cuts the mesh [`crate::mesh::load`] reads from it, oriented
/// by [`crate::mesh::orientation::orient`] with `flip_normals` and `policy`: the same bytes, without
/// holding the mesh. [`Streaming::NotStreamed`] when the input does not stream (an ascii PLY,
/// an STL, a glTF with compressed geometry, not a file): the caller then cuts it from memory.
pub fn write_chunks_streaming(
    path: &Path,
    n: usize,
    options: &BakeOptions,
    load: &LoadOptions,
    (flip_normals, policy): (bool, Policy),
    identity: &Identity,
    dir: &Path,
) -> Result<Streaming, TileError> {
    TileId { index: 0, count: n }.check()?;
    options.validate()?;
    let loaded = |e: LoadError| TileError::Load(e.to_string());
    let input = match Input::open(path, load).map_err(loaded)? {
        Ok(input) => input,
        Err(why) => return Ok(Streaming::NotStreamed(why)),
    };

    // Pass 1: positions, frame, split.
    let (vertices, counted) = input.positions().map_err(loaded)?;
    if counted == Some(0) {
        // A load's check, made now that it can be (rather than a halo of a mesh of nothing).
        return Err(loaded(LoadError::new(path, None, LoadErrorKind::NoFaces)));
    }
    let whole = Mesh {
        positions: vertices,
        ..Mesh::default()
    };
    let Scope::Halo(reach) = halo::scope(options, whole.scene_length()) else {
        return Err(needs_whole_mesh(options));
    };
    let (lo, hi) = whole.bounds();
    let frame = Frame::of_bounds(lo, hi, !whole.positions.is_empty());
    let positions = whole.positions;
    let tile = plan::assign(&positions, n);
    let grown = grown_boxes(&positions, &tile, n, reach);
    let grid = Grid::new(lo, hi, &grown);

    std::fs::create_dir_all(dir).map_err(TileError::io(dir))?;
    let scratch = Scratch::new(dir).map_err(TileError::io(dir))?;

    // Pass 2: faces routed to their tiles' files, orientation sums.
    let mut faces = Faces {
        positions: &positions,
        tile: &tile,
        grown: &grown,
        grid: &grid,
        flip: flip_normals,
        evidence: Evidence::new(lo, hi),
        triangles: 0,
        dropped: 0,
        buffer: Vec::with_capacity(BUFFERED),
        candidates: Vec::new(),
        scratch: &scratch,
        failed: None,
    };
    input.faces(positions.len(), &mut faces).map_err(loaded)?;
    faces.flush();
    if let Some(e) = faces.failed.take() {
        return Err(TileError::io(&scratch.dir)(e));
    }
    let (evidence, triangles, dropped) = (faces.evidence, faces.triangles, faces.dropped);
    if triangles == 0 {
        return Err(loaded(LoadError::new(path, None, LoadErrorKind::NoFaces)));
    }

    // The orientation, on the whole mesh.
    let needs_edges = policy != Policy::Keep && !evidence.unclear_without_edges();
    let mut edges = EdgeCounts::default();
    if needs_edges {
        for k in 0..n {
            let f = scratch.file(k);
            let tris = read_triangles(&f).map_err(TileError::io(&f))?;
            let mine = |u: u32, v: u32| tile[u.min(v) as usize] as usize == k;
            let directed = tris
                .iter()
                .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
                .filter(|&(u, v)| mine(u, v));
            edges += orientation::edge_counts_of(directed, 3 * tris.len());
        }
    }
    let oriented = orientation::decide(evidence.verdict(edges), flip_normals, policy);

    // Pass 3: one chunk per tile.
    let by_tile = vertices_by_tile(&tile, n);
    let mut paths = Vec::with_capacity(n);
    for k in 0..n {
        let f = scratch.file(k);
        let mut tris = read_triangles(&f).map_err(TileError::io(&f))?;
        let mine = &by_tile.1[by_tile.0[k]..by_tile.0[k + 1]];
        let mut global: Vec<u32> = mine.to_vec();
        global.extend(tris.iter().flatten());
        global.sort_unstable();
        global.dedup();
        let local = |v: u32| {
            global
                .binary_search(&v)
                .expect("a triangle's vertex is loaded") as u32
        };
        for t in tris.iter_mut() {
            *t = t.map(local);
            if oriented.auto_flipped {
                t.swap(1, 2);
            }
        }
        let tm = TileMesh {
            frame,
            vertex_count: positions.len(),
            mesh: Mesh {
                positions: global.iter().map(|&v| positions[v as usize]).collect(),
                triangles: tris,
                ..Mesh::default()
            },
            receiver: global
                .iter()
                .map(|&v| tile[v as usize] as usize == k)
                .collect(),
            global,
        };
        let t = TileId { index: k, count: n };
        let out = dir.join(chunk_name(t));
        crate::output::write_atomic(&out, |w| write_chunk(w, &tm, t, options, identity))
            .map_err(TileError::io(&out))?;
        let _ = std::fs::remove_file(&f);
        paths.push(out);
    }
    Ok(Streaming::Done(Streamed {
        paths,
        vertices: positions.len(),
        triangles,
        dropped_degenerate_triangles: dropped,
        oriented,
        format: input.format(),
    }))
}

/// A streamed input.
enum Input {
    Ply(PlyStream),
    Obj(ObjStream),
    Gltf(GltfStream),
}

impl Input {
    /// `Err(why)` for an input that does not stream.
    fn open(path: &Path, load: &LoadOptions) -> Result<Result<Input, String>, LoadError> {
        Ok(match Format::from_path(path) {
            Some(Format::Ply) => PlyStream::open(path, load)?
                .map(Input::Ply)
                .ok_or_else(|| "an ascii PLY is not streamed".to_string()),
            Some(Format::Obj) => Ok(Input::Obj(ObjStream::open(path, load)?)),
            Some(f @ (Format::Glb | Format::Gltf)) => {
                GltfStream::open(path, f == Format::Glb, load)?.map(Input::Gltf)
            }
            Some(Format::Stl) => Err("an STL is not streamed".into()),
            None => Err("not a mesh file that streams".into()),
        })
    }

    /// Pass 1: every position, in the file's order, and for a glTF the number of triangles
    /// (its pass 1 makes every check of a load, so its triangles are read and counted too).
    fn positions(&self) -> Result<(Vec<[f64; 3]>, Option<usize>), LoadError> {
        match self {
            Input::Ply(ply) => {
                let mut vertices = Positions(vec![[0.0; 3]; ply.vertex_count()], 0);
                ply.read(&mut vertices)?;
                Ok((vertices.0, None))
            }
            Input::Obj(obj) => {
                let mut vertices = Positions(Vec::new(), 0);
                obj.read_vertices(&mut vertices)?;
                Ok((vertices.0, None))
            }
            Input::Gltf(gltf) => {
                let mut vertices = Positions(Vec::new(), 0);
                gltf.read(&mut vertices)?;
                Ok((vertices.0, Some(vertices.1)))
            }
        }
    }

    /// Pass 2: the faces of a file of `vertices` vertices.
    fn faces(&self, vertices: usize, sink: &mut Faces<'_>) -> Result<(), LoadError> {
        match self {
            Input::Ply(ply) => ply.read(sink),
            Input::Obj(obj) => obj.read_faces(vertices, sink),
            Input::Gltf(gltf) => gltf.read(sink),
        }
    }

    /// The format, as a load's [`crate::mesh::LoadInfo::format`] names it.
    fn format(&self) -> String {
        match self {
            Input::Ply(ply) => ply.format(),
            Input::Obj(_) => "obj".into(),
            Input::Gltf(gltf) => gltf.format().into(),
        }
    }
}

/// Pass 1's sink: the positions (into their slots, or appended in order when the count is not
/// known ahead, as for an OBJ or a glTF), and the triangles it is given counted, not kept (a
/// glTF's: their checks, the limit among them, are made as a load makes them).
struct Positions(Vec<[f64; 3]>, usize);

impl Sink for Positions {
    fn wants(&self, role: Role) -> bool {
        matches!(role, Role::Vertex(_))
    }
    fn vertex(&mut self, k: usize, p: [f64; 3]) {
        if let Some(slot) = self.0.get_mut(k) {
            *slot = p;
        } else if k == self.0.len() {
            self.0.push(p);
        }
    }
    fn reserve_vertices(&mut self, n: usize) {
        self.0.reserve(n);
    }
    fn polygon(&mut self, poly: &[u32]) {
        self.1 += poly.len() - 2;
    }
    fn dropped(&mut self) {}
    fn triangle_count(&self) -> usize {
        self.1
    }
}

/// Each tile's box grown by `reach` (`None` for an empty tile), as [`halo::extract`] grows it.
fn grown_boxes(
    positions: &[[f64; 3]],
    tile: &[u32],
    n: usize,
    reach: f64,
) -> Vec<Option<([f64; 3], [f64; 3])>> {
    let mut boxes = vec![None::<([f64; 3], [f64; 3])>; n];
    for (p, &t) in positions.iter().zip(tile) {
        let b = boxes[t as usize].get_or_insert(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]));
        for (a, &x) in p.iter().enumerate() {
            b.0[a] = b.0[a].min(x);
            b.1[a] = b.1[a].max(x);
        }
    }
    boxes
        .into_iter()
        .map(|b| b.map(|(lo, hi)| (lo.map(|x| x - reach), hi.map(|x| x + reach))))
        .collect()
}

/// A coarse grid over the scene's box listing the tiles whose grown box meets each cell: a
/// conservative filter (cells are found by a monotone function of the coordinate, so two
/// boxes that meet share a cell) before the exact test.
struct Grid {
    lo: [f64; 3],
    scale: [f64; 3],
    size: usize,
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(lo: [f64; 3], hi: [f64; 3], grown: &[Option<([f64; 3], [f64; 3])>]) -> Grid {
        let size = ((grown.len() as f64).cbrt().ceil() as usize * 2).clamp(1, 32);
        let scale = std::array::from_fn(|a| {
            let e = hi[a] - lo[a];
            if e > 0.0 && e.is_finite() {
                size as f64 / e
            } else {
                0.0
            }
        });
        let mut grid = Grid {
            lo,
            scale,
            size,
            cells: vec![Vec::new(); size * size * size],
        };
        for (k, b) in grown.iter().enumerate() {
            if let Some((glo, ghi)) = b {
                grid.visit(*glo, *ghi, |cell| cell.push(k as u32));
            }
        }
        grid
    }

    fn cell(&self, a: usize, x: f64) -> usize {
        let c = ((x - self.lo[a]) * self.scale[a]).floor();
        if c >= 0.0 {
            (c as usize).min(self.size - 1)
        } else {
            0
        }
    }

    fn range(&self, lo: [f64; 3], hi: [f64; 3]) -> [std::ops::RangeInclusive<usize>; 3] {
        std::array::from_fn(|a| self.cell(a, lo[a])..=self.cell(a, hi[a]))
    }

    fn visit(&mut self, lo: [f64; 3], hi: [f64; 3], mut f: impl FnMut(&mut Vec<u32>)) {
        let [x, y, z] = self.range(lo, hi);
        let s = self.size;
        for i in x {
            for j in y.clone() {
                for k in z.clone() {
                    f(&mut self.cells[(i * s + j) * s + k]);
                }
            }
        }
    }
}

/// Pass 2's sink: each triangle to its tiles.
struct Faces<'a> {
    positions: &'a [[f64; 3]],
    tile: &'a [u32],
    grown: &'a [Option<([f64; 3], [f64; 3])>],
    grid: &'a Grid,
    flip: bool,
    evidence: Evidence,
    triangles: usize,
    dropped: usize,
    /// (tile, triangle in global indices), in the mesh's order.
    buffer: Vec<(u32, [u32; 3])>,
    candidates: Vec<u32>,
    scratch: &'a Scratch,
    failed: Option<std::io::Error>,
}

impl Faces<'_> {
    fn triangle(&mut self, mut t: [u32; 3]) {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            self.dropped += 1;
            return;
        }
        if self.flip {
            t.swap(1, 2);
        }
        self.triangles += 1;
        self.evidence.add(self.positions, &t);
        let c = t.map(|v| self.positions[v as usize]);
        let tlo: [f64; 3] = std::array::from_fn(|a| c[0][a].min(c[1][a]).min(c[2][a]));
        let thi: [f64; 3] = std::array::from_fn(|a| c[0][a].max(c[1][a]).max(c[2][a]));
        self.candidates.clear();
        self.candidates.extend(t.map(|v| self.tile[v as usize]));
        let [x, y, z] = self.grid.range(tlo, thi);
        let s = self.grid.size;
        for i in x {
            for j in y.clone() {
                for k in z.clone() {
                    for &tk in &self.grid.cells[(i * s + j) * s + k] {
                        // The test of `halo::extract`.
                        if let Some((glo, ghi)) = self.grown[tk as usize] {
                            if (0..3).all(|a| thi[a] >= glo[a] && tlo[a] <= ghi[a]) {
                                self.candidates.push(tk);
                            }
                        }
                    }
                }
            }
        }
        self.candidates.sort_unstable();
        self.candidates.dedup();
        for &k in &self.candidates {
            self.buffer.push((k, t));
        }
        if self.buffer.len() >= BUFFERED {
            self.flush();
        }
    }

    /// Appends the buffered triangles to their tiles' files (stable by tile: each file keeps
    /// the mesh's order).
    fn flush(&mut self) {
        self.buffer.sort_by_key(|&(k, _)| k);
        let mut rest = &self.buffer[..];
        while let Some(&(k, _)) = rest.first() {
            let n = rest.iter().take_while(|e| e.0 == k).count();
            let (run, after) = rest.split_at(n);
            rest = after;
            if self.failed.is_some() {
                continue;
            }
            let bytes: Vec<u8> = run
                .iter()
                .flat_map(|(_, t)| t.iter().flat_map(|v| v.to_le_bytes()))
                .collect();
            let written = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(self.scratch.file(k as usize))
                .and_then(|mut f| f.write_all(&bytes));
            if let Err(e) = written {
                self.failed = Some(e);
            }
        }
        self.buffer.clear();
    }
}

impl Sink for Faces<'_> {
    fn wants(&self, role: Role) -> bool {
        matches!(role, Role::Face(_) | Role::Strips(_))
    }
    fn vertex(&mut self, _: usize, _: [f64; 3]) {}
    /// The fan of [`Mesh::push_polygon`].
    fn polygon(&mut self, poly: &[u32]) {
        for k in 1..poly.len() - 1 {
            self.triangle([poly[0], poly[k], poly[k + 1]]);
        }
    }
    fn dropped(&mut self) {
        self.dropped += 1;
    }
    fn triangle_count(&self) -> usize {
        self.triangles
    }
}

/// The folder of the temporary per-tile files, removed with what is left in it when dropped.
struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    fn new(parent: &Path) -> std::io::Result<Scratch> {
        let dir = parent.join(format!(".obscura-tile-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        Ok(Scratch { dir })
    }

    fn file(&self, k: usize) -> PathBuf {
        self.dir.join(format!("{k}.tri"))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A tile's temporary file (empty when it got no triangle).
fn read_triangles(path: &Path) -> std::io::Result<Vec<[u32; 3]>> {
    let mut bytes = Vec::new();
    match std::fs::File::open(path) {
        Ok(mut f) => {
            f.read_to_end(&mut bytes)?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    let u = |b: &[u8]| u32::from_le_bytes(b.try_into().unwrap());
    Ok(bytes
        .chunks_exact(12)
        .map(|c| [u(&c[0..4]), u(&c[4..8]), u(&c[8..12])])
        .collect())
}

/// The vertices of each tile, ascending: `(starts, ids)`, tile `k`'s being
/// `ids[starts[k]..starts[k + 1]]`.
fn vertices_by_tile(tile: &[u32], n: usize) -> (Vec<usize>, Vec<u32>) {
    let mut starts = vec![0usize; n + 1];
    for &t in tile {
        starts[t as usize + 1] += 1;
    }
    for k in 0..n {
        starts[k + 1] += starts[k];
    }
    let mut next = starts.clone();
    let mut ids = vec![0u32; tile.len()];
    for (v, &t) in tile.iter().enumerate() {
        ids[next[t as usize]] = v as u32;
        next[t as usize] += 1;
    }
    (starts, ids)
}
