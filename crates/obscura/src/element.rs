//! Surface elements: one oriented disk per mesh vertex (Bunnell 2005; Wassenius, section 2).
//!
//! Element of vertex v:
//! - position: the vertex;
//! - normal: normalize(Σ cross(b − a, c − a)) over the triangles (a, b, c) that use v, in file
//!   winding, no welding (coincident duplicates keep their own normals);
//! - area: ⅓ of the summed areas of those triangles.
//!
//! A vertex used by no triangle, or whose summed normal is exactly zero, has no element; its
//! result is NaN.
//!
//! Elements live in a *normalized frame*: positions are `(p − c) / L` with `c` the centre of the
//! bounding box and `L` the scene length, areas are divided by `L²`. The form factor is invariant
//! under this change (A/r² is dimensionless), so results do not depend on the mesh's scale, and
//! meshes at 1e30 or 1e-30 scale compute as well as at 1.

use crate::math::{cross, diagonal_length, length as norm, sub};
use crate::mesh::Mesh;
use crate::progress::Progress;

/// Surface elements as structure-of-arrays, in the normalized frame.
///
/// All arrays have the same length (the number of elements). `vertex[k]` is the input vertex of
/// element `k`. Stages that reorder elements (the octree sorts them in Morton order) carry
/// `vertex` along, so results can always be scattered back to input order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Elements {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub nx: Vec<f32>,
    pub ny: Vec<f32>,
    pub nz: Vec<f32>,
    pub area: Vec<f32>,
    pub vertex: Vec<u32>,
    /// The frame: an input point `p` is at `(p − center) / scale`.
    pub center: [f64; 3],
    /// The scene length L (1 for an empty or single-point mesh; infinite when the coordinates
    /// span more than an f64 can hold).
    pub scale: f64,
    /// Number of input vertices (the length of per-vertex outputs).
    pub vertex_count: usize,
}

/// A single element, for code that handles one at a time (tests, the scalar oracle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Element {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub area: f32,
}

/// One bake's receivers and the scene they are baked against, as every method takes them: the
/// mesh (whose triangles the ray-traced and point-based methods trace or draw), its elements
/// (`frame`: the normalized frame of everything, and the emitters of the disk sums), the
/// receiver points in that frame (the elements themselves for a vertex bake, or
/// `Elements::receivers_at` for texels and other points) and the monitor of the work.
#[derive(Clone, Copy)]
pub struct Job<'a> {
    pub mesh: &'a Mesh,
    pub frame: &'a Elements,
    pub receivers: &'a Elements,
    pub progress: Progress<'a>,
}

impl<'a> Job<'a> {
    pub fn new(
        mesh: &'a Mesh,
        frame: &'a Elements,
        receivers: &'a Elements,
        progress: Progress<'a>,
    ) -> Job<'a> {
        Job {
            mesh,
            frame,
            receivers,
            progress,
        }
    }

    /// The same job with other receivers (in the same frame).
    pub fn with_receivers(self, receivers: &'a Elements) -> Job<'a> {
        Job { receivers, ..self }
    }
}

/// What a bake gives back: a value per receiver, in receiver order (for a vertex bake: input
/// vertex order and count, NaN where a vertex has no element); the bent normals likewise when
/// they were asked for (else empty); and the method's stats.
#[derive(Clone, Debug)]
pub struct Baked<S> {
    pub values: Vec<f32>,
    pub bent: Vec<[f32; 3]>,
    pub stats: S,
}

impl<S> Baked<S> {
    /// The values and the stats (for the bakes that do not ask for bent normals).
    pub fn into_pair(self) -> (Vec<f32>, S) {
        (self.values, self.stats)
    }

    /// The same values and bent normals with other stats.
    pub fn map_stats<T>(self, f: impl FnOnce(S) -> T) -> Baked<T> {
        Baked {
            values: self.values,
            bent: self.bent,
            stats: f(self.stats),
        }
    }
}

/// Why `mesh` has no surface elements (for the message of [`crate::bake::BakeError::NoElements`]):
/// its triangles have no area, or they have area but at every vertex their normals cancel,
/// as with a triangle and its copy wound the other way (back to back), which is not degenerate
/// but leaves no side to bake from.
pub fn why_no_elements(mesh: &Mesh) -> &'static str {
    let has_area = mesh.triangles.iter().any(|t| {
        let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
        norm(cross(sub(b, a), sub(c, a))) > 0.0
    });
    if mesh.triangles.is_empty() {
        "it has no triangles"
    } else if has_area {
        "the triangles have area, but at every vertex their normals cancel (e.g. a triangle \
         and its copy wound the other way, back to back), so no vertex has a side to bake \
         from; remove the duplicate faces"
    } else {
        "every triangle is degenerate (zero area: collinear or repeated corners)"
    }
}

/// The parallel loop of a visibility method (rays, point-based) over `job`'s receivers, in
/// chunks of `chunk` receivers: `eval(state, k, e)` gives receiver `k` (element `e`) its
/// accessibility and, with `BENT`, its bent normal (else ignored, and the bent vector comes
/// back empty); a receiver with a zero normal sees nothing (1, a zero bent normal) without a
/// call. Each chunk's `state` starts as `S::default()`; the chunks' states are combined with
/// `merge` (in chunk order for any thread count, so sums of integers are exact). A chunk is
/// reported to `job.progress` when done, and once the monitor cancels the chunks not started
/// are skipped. Values in receiver order: each depends only on its receiver, so they are
/// bit-identical for any number of threads.
pub(crate) fn per_receiver<S: Default + Send, const BENT: bool>(
    job: Job<'_>,
    chunk: usize,
    eval: impl Fn(&mut S, usize, Element) -> (f32, [f32; 3]) + Sync,
    merge: impl Fn(S, S) -> S + Sync + Send,
) -> (Vec<f32>, Vec<[f32; 3]>, S) {
    use rayon::prelude::*;
    let n = job.receivers.len();
    let tally = crate::progress::Tally::new(job.progress, n as u64);
    let mut values = vec![0.0f32; n];
    let mut bent = if BENT {
        vec![[0.0f32; 3]; n]
    } else {
        Vec::new()
    };
    // Without `BENT` the bent chunks are empty and nothing is written to them.
    let mut bent_chunks = bent.chunks_mut(chunk);
    let chunks: Vec<(&mut [f32], &mut [[f32; 3]])> = values
        .chunks_mut(chunk)
        .map(|v| (v, bent_chunks.next().unwrap_or_default()))
        .collect();
    let state = chunks
        .into_par_iter()
        .enumerate()
        .map(|(c, (out, bent_out))| {
            let mut state = S::default();
            if job.progress.cancelled() {
                return state;
            }
            for (j, v) in out.iter_mut().enumerate() {
                let k = c * chunk + j;
                let e = job.receivers.get(k);
                if e.normal == [0.0; 3] {
                    *v = 1.0;
                    continue;
                }
                let (value, b) = eval(&mut state, k, e);
                *v = value;
                if BENT {
                    bent_out[j] = b;
                }
            }
            tally.add(out.len());
            state
        })
        .reduce(S::default, &merge);
    (values, bent, state)
}

/// The normalized frame of a mesh: its bounding box's centre and half its diagonal (see the
/// module docs). Computed from the bounds alone, so a part of a mesh can be given its whole's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub center: [f64; 3],
    /// Half the scene length L (0 for an empty or single-point mesh).
    pub half: f64,
}

impl Frame {
    /// The frame of the bounding box `lo..hi` (`any` = false for a mesh with no vertices).
    pub fn of_bounds(lo: [f64; 3], hi: [f64; 3], any: bool) -> Frame {
        // Halved coordinates cannot overflow: the centre and half the diagonal are finite for
        // any finite positions (0.5 · (lo + hi) is not: it is infinite for lo = hi = 1e308), and
        // dividing by `half` rather than multiplying by 1/L keeps a subnormal L usable (its
        // inverse overflows). Positions in the frame are then within [−0.5, 0.5] whatever the
        // input's scale (fuzz finding, see the tests).
        if !any {
            return Frame {
                center: [0.0; 3],
                half: 0.0,
            };
        }
        Frame {
            center: [
                0.5 * lo[0] + 0.5 * hi[0],
                0.5 * lo[1] + 0.5 * hi[1],
                0.5 * lo[2] + 0.5 * hi[2],
            ],
            half: diagonal_length(lo.map(|x| 0.5 * x), hi.map(|x| 0.5 * x)),
        }
    }

    /// The scene length L of the frame ([`Elements::scale`]).
    pub fn scale(&self) -> f64 {
        if self.half > 0.0 {
            2.0 * self.half
        } else {
            1.0
        }
    }
}

impl Elements {
    /// Builds the elements of a mesh (see the module docs for the definitions).
    pub fn from_mesh(mesh: &Mesh) -> Elements {
        let (lo, hi) = mesh.bounds();
        let frame = Frame::of_bounds(lo, hi, !mesh.positions.is_empty());
        Elements::from_mesh_in(mesh, frame)
    }

    /// [`Elements::from_mesh`] in a given frame: the frame of a larger mesh of which `mesh` is
    /// a part (a tile and its halo, [`crate::tiles`]), so that the elements of the part are
    /// bit for bit those of the whole mesh wherever the part holds all of a vertex's triangles
    /// (in the whole mesh's order).
    pub fn from_mesh_in(mesh: &Mesh, frame: Frame) -> Elements {
        let n = mesh.positions.len();
        let Frame { center, half } = frame;
        // L itself overflows to infinity when the coordinates span more than f64 can hold.
        let scale = frame.scale();
        let divisor = if half > 0.0 { half } else { 0.5 };
        // Positions in the frame, computed where needed (no second copy of the mesh).
        let local = |i: usize| {
            let p = mesh.positions[i];
            [
                (p[0] - center[0]) * 0.5 / divisor,
                (p[1] - center[1]) * 0.5 / divisor,
                (p[2] - center[2]) * 0.5 / divisor,
            ]
        };

        // A vertex no triangle uses keeps a zero sum and is left out below like a zero-normal
        // one, so no separate `used` flag is needed.
        let mut normal_sum = vec![[0.0f64; 3]; n];
        let mut area_sum = vec![0.0f64; n];
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| local(i as usize));
            let e1 = sub(b, a);
            let e2 = sub(c, a);
            let cr = cross(e1, e2);
            let twice_area = norm(cr);
            for &v in t {
                let v = v as usize;
                for axis in 0..3 {
                    normal_sum[v][axis] += cr[axis];
                }
                area_sum[v] += twice_area / 6.0; // ⅓ of the triangle's area (|cr| / 2)
            }
        }

        let mut e = Elements {
            center,
            scale,
            vertex_count: n,
            ..Elements::default()
        };
        // Memory: normals, areas and vertex indices are written while the f64 sums are alive,
        // positions only after the sums are freed, so the peak is 32 B of sums + 20 B of
        // output per vertex instead of 32 + 32 (measured with `obscura-eval bench --scaling`).
        // The largest component of a normal sum that makes an element (none: zero or not
        // finite).
        let largest = |s: &[f64; 3]| {
            let m = s[0].abs().max(s[1].abs()).max(s[2].abs());
            (m != 0.0 && s.iter().all(|c| c.is_finite())).then_some(m)
        };
        let count = normal_sum.iter().filter(|s| largest(s).is_some()).count();
        for v in [&mut e.nx, &mut e.ny, &mut e.nz, &mut e.area] {
            v.reserve_exact(count);
        }
        e.vertex.reserve_exact(count);
        for v in 0..n {
            // Divide by the largest component before normalizing: a sum of tiny cross products
            // can be subnormal, and dividing a subnormal vector by its (inexact) subnormal
            // length gives a normal visibly shorter than 1 (fuzz input ply/crash-1952c3cc).
            let s = normal_sum[v];
            let Some(m) = largest(&s) else { continue };
            let s = [s[0] / m, s[1] / m, s[2] / m];
            let len = norm(s);
            e.nx.push((s[0] / len) as f32);
            e.ny.push((s[1] / len) as f32);
            e.nz.push((s[2] / len) as f32);
            e.area.push(area_sum[v] as f32);
            e.vertex.push(v as u32);
        }
        drop(normal_sum);
        drop(area_sum);
        for v in [&mut e.x, &mut e.y, &mut e.z] {
            v.reserve_exact(count);
        }
        for &v in &e.vertex {
            let p = local(v as usize);
            e.x.push(p[0] as f32);
            e.y.push(p[1] as f32);
            e.z.push(p[2] as f32);
        }
        debug_assert!(e.validate().is_ok());
        e
    }

    /// Receiver points (e.g. texel samples) in this set's normalized frame: positions in mesh
    /// units, normals of any length (normalized here; a zero normal gives a receiver that sees
    /// nothing, accessibility 1). Their areas are 0 and `vertex[k] = k`.
    pub fn receivers_at(&self, points: &[[f64; 3]], normals: &[[f64; 3]]) -> Elements {
        debug_assert_eq!(points.len(), normals.len());
        let inv = 1.0 / self.scale;
        let mut r = Elements {
            center: self.center,
            scale: self.scale,
            vertex_count: points.len(),
            ..Elements::default()
        };
        for (k, (p, n)) in points.iter().zip(normals).enumerate() {
            let len = norm(*n);
            let n = if len > 0.0 && len.is_finite() {
                n.map(|c| c / len)
            } else {
                [0.0; 3]
            };
            r.push(
                Element {
                    position: std::array::from_fn(|a| ((p[a] - self.center[a]) * inv) as f32),
                    normal: n.map(|c| c as f32),
                    area: 0.0,
                },
                k as u32,
            );
        }
        r
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Element `k` as a value.
    pub fn get(&self, k: usize) -> Element {
        Element {
            position: [self.x[k], self.y[k], self.z[k]],
            normal: [self.nx[k], self.ny[k], self.nz[k]],
            area: self.area[k],
        }
    }

    /// Appends an element (normalized frame) that stands for input vertex `vertex`.
    pub fn push(&mut self, e: Element, vertex: u32) {
        self.x.push(e.position[0]);
        self.y.push(e.position[1]);
        self.z.push(e.position[2]);
        self.nx.push(e.normal[0]);
        self.ny.push(e.normal[1]);
        self.nz.push(e.normal[2]);
        self.area.push(e.area);
        self.vertex.push(vertex);
    }

    /// The elements reordered so that new element `k` is old element `order[k]`.
    pub fn permuted(&self, order: &[u32]) -> Elements {
        let pick = |v: &Vec<f32>| order.iter().map(|&k| v[k as usize]).collect::<Vec<f32>>();
        Elements {
            x: pick(&self.x),
            y: pick(&self.y),
            z: pick(&self.z),
            nx: pick(&self.nx),
            ny: pick(&self.ny),
            nz: pick(&self.nz),
            area: pick(&self.area),
            vertex: order.iter().map(|&k| self.vertex[k as usize]).collect(),
            center: self.center,
            scale: self.scale,
            vertex_count: self.vertex_count,
        }
    }

    /// Reorders in place so that new element `k` is old element `order[k]`, one array at a time
    /// (the peak extra memory is one array, not a second copy of everything).
    pub fn permute_in_place(&mut self, order: &[u32]) {
        debug_assert_eq!(order.len(), self.len());
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.nx,
            &mut self.ny,
            &mut self.nz,
            &mut self.area,
        ] {
            *v = order.iter().map(|&k| v[k as usize]).collect();
        }
        self.vertex = order.iter().map(|&k| self.vertex[k as usize]).collect();
    }

    /// A copy with every normal reversed (the back-face emitter convention is the front-face
    /// kernel on these).
    pub fn with_reversed_normals(&self) -> Elements {
        let mut f = self.clone();
        for v in [&mut f.nx, &mut f.ny, &mut f.nz] {
            for c in v.iter_mut() {
                *c = -*c;
            }
        }
        f
    }

    /// The mesh's triangles in the elements' normalized frame, rounded exactly as the element
    /// positions are (so a vertex lies exactly on the corners of its triangles). Triangles with an
    /// out-of-range index (impossible for a valid [`Mesh`]); the BVHs of [`crate::rays`]
    /// and [`crate::pointbased`] are built over these. are left out.
    pub fn normalized_triangles(&self, mesh: &Mesh) -> Vec<[[f32; 3]; 3]> {
        let inv = 1.0 / self.scale;
        let c = self.center;
        let local = |p: &[f64; 3]| -> [f32; 3] {
            [
                ((p[0] - c[0]) * inv) as f32,
                ((p[1] - c[1]) * inv) as f32,
                ((p[2] - c[2]) * inv) as f32,
            ]
        };
        mesh.triangles
            .iter()
            .filter_map(|t| {
                let a = mesh.positions.get(t[0] as usize)?;
                let b = mesh.positions.get(t[1] as usize)?;
                let d = mesh.positions.get(t[2] as usize)?;
                Some([local(a), local(b), local(d)])
            })
            .collect()
    }

    /// Scatters per-element values back to a per-vertex array (NaN where no element).
    pub fn scatter(&self, values: &[f32]) -> Vec<f32> {
        self.scatter_as(values, f32::NAN)
    }

    /// Per-element vectors (bent normals) scattered as [`Elements::scatter`] scatters.
    pub(crate) fn scatter3(&self, values: &[[f32; 3]]) -> Vec<[f32; 3]> {
        self.scatter_as(values, [f32::NAN; 3])
    }

    fn scatter_as<T: Copy>(&self, values: &[T], missing: T) -> Vec<T> {
        debug_assert_eq!(values.len(), self.len());
        let mut out = vec![missing; self.vertex_count];
        for (k, &v) in self.vertex.iter().enumerate() {
            out[v as usize] = values[k];
        }
        out
    }

    /// A cutoff in mesh units (`None`: none) as a distance in this normalized frame: infinite
    /// for none, 0 (nothing counts) for a range that is not a positive number.
    pub(crate) fn normalized_range(&self, range: Option<f64>) -> f32 {
        match range {
            None => f32::INFINITY,
            Some(r) if r > 0.0 => (r / self.scale) as f32,
            Some(_) => 0.0,
        }
    }

    /// The per-vertex form of a bake of arbitrary receivers: `bake` run with the mesh's own
    /// elements as both the frame and the receivers, its values (and bent normals, where it
    /// gives them) scattered to input-vertex order.
    #[cfg(any(test, feature = "internals"))]
    pub(crate) fn per_vertex<S>(
        mesh: &Mesh,
        progress: Progress<'_>,
        bake: impl FnOnce(Job<'_>) -> Baked<S>,
    ) -> Baked<S> {
        let e = Elements::from_mesh(mesh);
        e.scatter_baked(bake(Job::new(mesh, &e, &e, progress)))
    }

    /// A bake of these elements as receivers in input-vertex order: values and (where given)
    /// bent normals scattered, NaN where a vertex has no element.
    pub(crate) fn scatter_baked<S>(&self, b: Baked<S>) -> Baked<S> {
        Baked {
            values: self.scatter(&b.values),
            bent: if b.bent.is_empty() {
                b.bent
            } else {
                self.scatter3(&b.bent)
            },
            stats: b.stats,
        }
    }

    /// Checks the invariants: equal lengths, finite values, unit normals, areas ≥ 0, vertex
    /// indices in range and distinct.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.len();
        for (name, v) in [
            ("y", &self.y),
            ("z", &self.z),
            ("nx", &self.nx),
            ("ny", &self.ny),
            ("nz", &self.nz),
            ("area", &self.area),
        ] {
            if v.len() != n {
                return Err(format!("{name} has {} entries, x has {n}", v.len()));
            }
        }
        if self.vertex.len() != n {
            return Err("vertex has the wrong length".into());
        }
        let mut seen = vec![false; self.vertex_count];
        for k in 0..n {
            let e = self.get(k);
            if !e.position.iter().chain(&e.normal).all(|c| c.is_finite()) {
                return Err(format!("element {k} is not finite"));
            }
            let len2: f32 = e.normal.iter().map(|c| c * c).sum();
            if (len2 - 1.0).abs() > 1e-4 {
                return Err(format!("element {k} normal has length² {len2}"));
            }
            if !(e.area >= 0.0 && e.area.is_finite()) {
                return Err(format!("element {k} has area {}", e.area));
            }
            let v = self.vertex[k] as usize;
            if v >= self.vertex_count || seen[v] {
                return Err(format!("element {k} has a bad or repeated vertex {v}"));
            }
            seen[v] = true;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn square_elements_have_known_areas_and_normals() {
        // A 2×2 square split into two triangles along the 0–2 diagonal: total area 4.
        let mesh = crate::testing::scaled(&crate::testing::unit_square_triangles(), 2.0);
        let e = Elements::from_mesh(&mesh);
        let l2 = 8.0f32; // L = 2√2
        assert_eq!(e.len(), 4);
        // Vertices 0 and 2 touch both triangles (area 2 each): ⅓·4; vertices 1 and 3 touch one.
        let expect = [4.0 / 3.0, 2.0 / 3.0, 4.0 / 3.0, 2.0 / 3.0];
        for k in 0..4 {
            assert!(
                (e.area[k] * l2 - expect[k]).abs() < 1e-6,
                "{k}: {}",
                e.area[k] * l2
            );
            assert_eq!([e.nx[k], e.ny[k], e.nz[k]], [0.0, 0.0, 1.0]);
        }
        let total: f32 = e.area.iter().sum::<f32>() * l2;
        assert!((total - 4.0).abs() < 1e-5);
        assert!((e.scale - 8f64.sqrt()).abs() < 1e-12);
        assert_eq!(
            [e.x[0], e.y[0], e.z[0]],
            [-1.0 / l2.sqrt(), -1.0 / l2.sqrt(), 0.0]
        );
    }

    #[test]
    fn normal_is_area_weighted_sum() {
        // Vertex 0 shared by a triangle in z=0 (area 0.5) and one in x=0 (area 2).
        let mesh = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 2.0, 0.0],
                [0.0, 0.0, 2.0],
            ],
            [[0u32, 1, 2], [0, 3, 4]],
        );
        let e = Elements::from_mesh(&mesh);
        let n = [e.nx[0], e.ny[0], e.nz[0]];
        // cross sums: (0,0,1) and (4,0,0) → normalize(4,0,1)
        let s = 17f32.sqrt();
        assert!(
            (n[0] - 4.0 / s).abs() < 1e-6 && n[1].abs() < 1e-7 && (n[2] - 1.0 / s).abs() < 1e-6
        );
    }

    #[test]
    fn unused_and_zero_normal_vertices_have_no_element() {
        // Vertex 3 unused; vertex 0 is shared by two opposite-facing copies of a triangle.
        let mesh = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [5.0, 5.0, 5.0],
            ],
            [[0u32, 1, 2], [0, 2, 1]],
        );
        let e = Elements::from_mesh(&mesh);
        assert_eq!(e.len(), 0);
        let out = e.scatter(&[]);
        assert_eq!(out.len(), 4);
        assert!(out.iter().all(|v| v.is_nan()));
    }

    #[test]
    fn fuzz_ply_crash_1952c3cc_subnormal_normal_sums_still_give_unit_normals() {
        // The fuzz input's shape: a triangle whose edges are ~1e-159 of the scene length L
        // (one vertex sits 4e159 away), so its cross product in the normalized frame is a
        // subnormal ~1e-318. Its normal must still be a unit vector.
        let mesh = Mesh::from_polygons(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 4.3e159],
            ],
            [[0u32, 1, 2]],
        );
        let e = Elements::from_mesh(&mesh);
        assert_eq!(e.validate(), Ok(()));
        assert_eq!(e.len(), 3);
        for k in 0..3 {
            let n = [e.nx[k], e.ny[k], e.nz[k]];
            assert!(
                n[0] == 0.0 && n[1] == 0.0 && (n[2] - 1.0).abs() < 1e-6,
                "{n:?}"
            );
        }
    }

    #[test]
    fn fuzz_coordinates_spanning_more_than_f64_stay_finite_in_the_frame() {
        // The span 2e308 overflows: L is infinite, yet positions in the frame must be finite.
        let mesh = Mesh::from_polygons(
            vec![
                [1e308, 0.0, 0.0],
                [1e308, 1e300, 0.0],
                [1e308, 0.0, 1e300],
                [-1e308, 0.0, 0.0],
            ],
            [[0u32, 1, 2]],
        );
        let e = Elements::from_mesh(&mesh);
        assert_eq!(e.validate(), Ok(()));
        assert_eq!(e.len(), 3);
        assert!(e.x.iter().all(|&x| (x - 0.5).abs() < 1e-6), "{:?}", e.x);
        assert_eq!(e.scale, f64::INFINITY);
    }

    #[test]
    fn fuzz_coordinates_near_f64_max_have_a_finite_centre() {
        // 0.5 · (lo + hi) overflows here; the centre must not.
        let mesh = Mesh::from_polygons(
            vec![
                [1.7e308, 0.0, 0.0],
                [1.7e308, 1.0, 0.0],
                [1.7e308, 0.0, 1.0],
            ],
            [[0u32, 1, 2]],
        );
        let e = Elements::from_mesh(&mesh);
        assert_eq!(e.validate(), Ok(()));
        assert_eq!(e.len(), 3);
        assert_eq!(e.center, [1.7e308, 0.5, 0.5]);
        assert!((e.nx[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn fuzz_subnormal_scene_length_still_gives_elements() {
        // L = 1.4e-310 is subnormal and 1/L overflows; the triangle must still have elements.
        let mesh = Mesh::from_polygons(
            vec![[0.0, 0.0, 0.0], [1e-310, 0.0, 0.0], [0.0, 1e-310, 0.0]],
            [[0u32, 1, 2]],
        );
        let e = Elements::from_mesh(&mesh);
        assert_eq!(e.validate(), Ok(()));
        assert_eq!(e.len(), 3);
        assert!((e.nz[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn scale_does_not_change_elements() {
        let base = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.3],
            [0.0, 1.0, 0.0],
        ];
        let a = Elements::from_mesh(&Mesh::from_polygons(base.clone(), [[0u32, 1, 2, 3]]));
        for s in [1e-30, 1e30] {
            let scaled = base.iter().map(|p| p.map(|c| c * s)).collect();
            let b = Elements::from_mesh(&Mesh::from_polygons(scaled, [[0u32, 1, 2, 3]]));
            for k in 0..4 {
                assert!((a.x[k] - b.x[k]).abs() < 1e-6);
                assert!((a.area[k] - b.area[k]).abs() < 1e-6 * a.area[k]);
                assert!((a.nz[k] - b.nz[k]).abs() < 1e-6);
            }
        }
    }
}
