//! Writing results: per-vertex AO as PLY, OBJ, glTF/GLB ([`gltf`]) or raw f32 (the JSON report
//! is [`crate::report`]).
//!
//! Every file is written atomically: into a temporary file in the target's folder, flushed and
//! fsynced, then renamed over the target. A failed write leaves no file behind, and a reader
//! never sees half a file.
//!
//! Values are accessibility in [0, 1] in input vertex order; NaN (vertices without an element)
//! is written as NaN in raw and `ao` outputs, and as gray 255 (open) in vertex colours.

pub mod gltf;
mod io;
mod values;

pub use self::io::{check_destination, write_atomic, OutputError, Transaction};
pub use values::gray;

use crate::mesh::{self, Mesh};
use std::io::Write;
use std::path::Path;

/// The output formats, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    Ply,
    Obj,
    Raw,
    /// `.glb`: binary glTF (see [`gltf`]).
    Glb,
    /// `.gltf`: self-contained glTF JSON (see [`gltf`]).
    Gltf,
}

impl OutputFormat {
    pub fn from_path(path: &Path) -> Option<OutputFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "ply" => Some(OutputFormat::Ply),
            "obj" => Some(OutputFormat::Obj),
            "f32" | "raw" => Some(OutputFormat::Raw),
            "glb" => Some(OutputFormat::Glb),
            "gltf" => Some(OutputFormat::Gltf),
            _ => None,
        }
    }
}

/// Raw output: one little-endian f32 per input vertex.
pub fn write_raw(w: &mut impl Write, values: &[f32]) -> std::io::Result<()> {
    for v in values {
        w.write_all(&v.to_le_bytes())?;
    }
    Ok(())
}

/// Per-vertex results written beside the AO where a format has room for them (input-vertex
/// order and count, like the AO).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Extras<'a> {
    /// Unit bent normals ([`crate::bake::bake_with_bent_normals`]): PLY `float bnx, bny, bnz`
    /// (NaN where the AO is NaN), glTF `_BENT_NORMAL` (see [`gltf`]); OBJ has no place for
    /// them.
    pub bent_normals: Option<&'a [[f32; 3]]>,
}

/// Binary little-endian PLY with the original vertices and faces, `uchar red, green, blue` (gray
/// AO) and `float ao` per vertex. Corner counts are `uchar` unless a face has more than 255.
pub fn write_ply(w: &mut impl Write, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    write_ply_with(w, mesh, values, &Extras::default())
}

/// [`write_ply`], with the [`Extras`] as further vertex properties after `ao`.
pub fn write_ply_with(
    w: &mut impl Write,
    mesh: &Mesh,
    values: &[f32],
    extras: &Extras<'_>,
) -> std::io::Result<()> {
    debug_assert_eq!(values.len(), mesh.positions.len());
    let bent = extras.bent_normals;
    if bent.is_some_and(|b| b.len() != values.len()) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "bent normals of the wrong length",
        ));
    }
    let faces = mesh.face_count();
    // The common `uchar` corner count, unless a face has more than 255 corners.
    let wide = (0..faces).any(|k| mesh.face(k).len() > 255);
    let count_type = if wide { "int" } else { "uchar" };
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment ambient occlusion by obscura (ao = accessibility, 1 = open)\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float ao\n{}\
         element face {faces}\nproperty list {count_type} int vertex_indices\nend_header\n",
        mesh.positions.len(),
        if bent.is_some() {
            "property float bnx\nproperty float bny\nproperty float bnz\n"
        } else {
            ""
        }
    )?;
    for (k, (p, &a)) in mesh.positions.iter().zip(values).enumerate() {
        for c in p {
            w.write_all(&(*c as f32).to_le_bytes())?;
        }
        let g = gray(a);
        w.write_all(&[g, g, g])?;
        w.write_all(&a.to_le_bytes())?;
        if let Some(b) = bent {
            for c in b[k] {
                w.write_all(&c.to_le_bytes())?;
            }
        }
    }
    for k in 0..faces {
        let f = mesh.face(k);
        if wide {
            w.write_all(&(f.len() as i32).to_le_bytes())?;
        } else {
            w.write_all(&[f.len() as u8])?;
        }
        for &i in f {
            w.write_all(&(i as i32).to_le_bytes())?;
        }
    }
    Ok(())
}

/// OBJ with `v x y z r g b` (gray AO in [0, 1]) and the original faces.
pub fn write_obj(w: &mut impl Write, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    write_obj_vertices(w, mesh, values)?;
    for k in 0..mesh.face_count() {
        w.write_all(b"f")?;
        for &i in mesh.face(k) {
            write!(w, " {}", i + 1)?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// The OBJ header comment and one `v x y z r g b` line per vertex (gray AO in [0, 1], white
/// where NaN), shared by [`write_obj`] and [`write_obj_with_uvs`].
fn write_obj_vertices(w: &mut impl Write, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    writeln!(
        w,
        "# ambient occlusion by obscura: vertex colour = accessibility (1 = open)"
    )?;
    for (p, &a) in mesh.positions.iter().zip(values) {
        let g = if a.is_nan() { 1.0 } else { a.clamp(0.0, 1.0) };
        writeln!(w, "v {} {} {} {g:.6} {g:.6} {g:.6}", p[0], p[1], p[2])?;
    }
    Ok(())
}

/// [`write_ply`] with texture coordinates: `property float u`, `property float v` per vertex
/// (OpenGL's convention, v up: `v = 1 − ` the mesh's glTF-convention v). PLY holds one UV per
/// vertex, so the vertices are split at seams ([`mesh::uv::split_at_seams`]): the input's
/// vertices first, in their order, then a copy of a vertex for each further UV, carrying its
/// vertex's position and AO; faces index the copies. Without [`Mesh::corner_uvs`] it is
/// [`write_ply`].
pub fn write_ply_with_uvs(w: &mut impl Write, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    debug_assert_eq!(values.len(), mesh.positions.len());
    let Some(split) = mesh::uv::split_at_seams(mesh) else {
        return write_ply(w, mesh, values);
    };
    let faces = mesh.face_count();
    let wide = (0..faces).any(|k| mesh.face(k).len() > 255);
    let count_type = if wide { "int" } else { "uchar" };
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment ambient occlusion by obscura (ao = accessibility, 1 = open)\n\
         comment vertices after the input's are copies at UV seams\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float ao\n\
         property float u\nproperty float v\n\
         element face {faces}\nproperty list {count_type} int vertex_indices\nend_header\n",
        split.source.len()
    )?;
    for (&s, uv) in split.source.iter().zip(&split.uvs) {
        let (p, a) = (mesh.positions[s as usize], values[s as usize]);
        for c in p {
            w.write_all(&(c as f32).to_le_bytes())?;
        }
        let g = gray(a);
        w.write_all(&[g, g, g])?;
        w.write_all(&a.to_le_bytes())?;
        w.write_all(&uv[0].to_le_bytes())?;
        w.write_all(&(1.0 - uv[1]).to_le_bytes())?;
    }
    for k in 0..faces {
        let (a, b) = (
            mesh.polygon_starts[k] as usize,
            mesh.polygon_starts[k + 1] as usize,
        );
        if wide {
            w.write_all(&((b - a) as i32).to_le_bytes())?;
        } else {
            w.write_all(&[(b - a) as u8])?;
        }
        for &i in &split.corners[a..b] {
            w.write_all(&(i as i32).to_le_bytes())?;
        }
    }
    Ok(())
}

/// [`write_obj`] with texture coordinates: `vt u v` (OBJ's convention, v up) and faces
/// `f v/vt …`. OBJ indexes UVs per corner, so the vertices stay the input's, in order and
/// number; each distinct UV is one `vt`, in order of first use. Without [`Mesh::corner_uvs`]
/// it is [`write_obj`].
pub fn write_obj_with_uvs(w: &mut impl Write, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    let Some(corner_uvs) = &mesh.corner_uvs else {
        return write_obj(w, mesh, values);
    };
    write_obj_vertices(w, mesh, values)?;
    let mut index: std::collections::HashMap<[u32; 2], usize> = Default::default();
    let mut corner_vt = Vec::with_capacity(corner_uvs.len());
    for uv in corner_uvs {
        let next = index.len();
        let k = *index.entry(uv.map(f32::to_bits)).or_insert_with(|| next);
        if k == next {
            // Shortest round-trip decimal: the f32 read back is this one.
            writeln!(w, "vt {} {}", uv[0], 1.0 - uv[1])?;
        }
        corner_vt.push(k);
    }
    for k in 0..mesh.face_count() {
        w.write_all(b"f")?;
        let start = mesh.polygon_starts[k] as usize;
        for (j, &i) in mesh.face(k).iter().enumerate() {
            write!(w, " {}/{}", i + 1, corner_vt[start + j] + 1)?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// [`write_mesh_file`], writing the mesh's texture coordinates too (`uvs`): OBJ `vt`, PLY
/// `u v` with vertices split at seams, glTF `TEXCOORD_0` (which [`gltf::encode`] always writes
/// when the mesh has them). For meshes whose UVs obscura made (`--atlas`).
pub fn write_mesh_file_with_uvs(path: &Path, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    match OutputFormat::from_path(path) {
        Some(OutputFormat::Ply) => write_atomic(path, |w| write_ply_with_uvs(w, mesh, values)),
        Some(OutputFormat::Obj) => write_atomic(path, |w| write_obj_with_uvs(w, mesh, values)),
        _ => write_mesh_file(path, mesh, values),
    }
}

/// Writes `values` for `mesh` to `path` in the format its extension names (glTF with
/// per-vertex AO only; for a texture see [`gltf::write_file`]).
pub fn write_mesh_file(path: &Path, mesh: &Mesh, values: &[f32]) -> std::io::Result<()> {
    write_mesh_file_with(path, mesh, values, &Extras::default())
}

/// [`write_mesh_file`], with the [`Extras`] where the format has room for them (PLY, glTF).
pub fn write_mesh_file_with(
    path: &Path,
    mesh: &Mesh,
    values: &[f32],
    extras: &Extras<'_>,
) -> std::io::Result<()> {
    let format = OutputFormat::from_path(path).ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "unknown output extension (expected .ply, .obj, .glb, .gltf or .f32)",
        )
    })?;
    write_atomic(path, |w| match format {
        OutputFormat::Ply => write_ply_with(w, mesh, values, extras),
        OutputFormat::Obj => write_obj(w, mesh, values),
        OutputFormat::Raw => write_raw(w, values),
        OutputFormat::Glb | OutputFormat::Gltf => {
            let container = match format {
                OutputFormat::Glb => gltf::Container::Glb,
                _ => gltf::Container::Embedded,
            };
            let name = path.file_stem().and_then(|s| s.to_str());
            let options = gltf::GltfOptions {
                name,
                bent_normals: extras.bent_normals,
                ..gltf::GltfOptions::default()
            };
            w.write_all(&gltf::encode(mesh, values, container, &options)?)
        }
    })
}

/// Reads a whole file; the error names the file (the OS error alone does not).
fn read_named(path: &Path) -> std::io::Result<Vec<u8>> {
    std::fs::read(path)
        .map_err(|e| std::io::Error::new(e.kind(), format!("{}: cannot read: {e}", path.display())))
}

/// Reads a raw f32 file (as written by [`write_raw`]). Errors name the file.
pub fn read_raw(path: &Path) -> std::io::Result<Vec<f32>> {
    let bytes = read_named(path)?;
    if bytes.len() % 4 != 0 {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "{}: size {} is not a multiple of 4",
                path.display(),
                bytes.len()
            ),
        ));
    }
    Ok(bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect())
}

/// Reading values back checks the file as loading it does, but imposes no size limit: the file
/// was written from a mesh that was loaded.
const UNLIMITED: mesh::LoadOptions = mesh::LoadOptions {
    max_vertices: usize::MAX,
    max_triangles: usize::MAX,
};

fn invalid_data(e: mesh::LoadError) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string())
}

/// Reads per-vertex AO back from a raw `.f32` file or from one of our `.ply` (`ao` property,
/// read by `mesh::ply`), `.obj` (`v x y z r g b`: the red channel) or `.glb`/`.gltf` (the
/// `_AO` attribute of every triangle primitive instance, read by
/// [`mesh::gltf::read_vertex_floats`] in the order the glTF loader appends their vertices, so
/// that value `k` is that of vertex `k` of the mesh loaded from the same file; this includes
/// the vertex copies at UV seams after the input's vertices) outputs. Every error names the
/// file.
pub fn read_values(path: &Path) -> std::io::Result<Vec<f32>> {
    let bad = |m: String| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{}: {m}", path.display()),
        )
    };
    match OutputFormat::from_path(path) {
        Some(OutputFormat::Raw) => read_raw(path),
        Some(OutputFormat::Obj) => {
            let text = read_named(path)?;
            let mut out = Vec::new();
            for (n, line) in text.split(|&b| b == b'\n').enumerate() {
                let line = String::from_utf8_lossy(line);
                let mut t = line.split_whitespace();
                if t.next() != Some("v") {
                    continue;
                }
                let fields: Vec<&str> = t.collect();
                let v = fields
                    .get(3)
                    .and_then(|s| s.parse::<f32>().ok())
                    .ok_or_else(|| bad(format!("line {}: vertex has no colour", n + 1)))?;
                out.push(v);
            }
            Ok(out)
        }
        Some(OutputFormat::Ply) => {
            let bytes = read_named(path)?;
            let (_, ao) = mesh::ply::parse_with_vertex_property(&bytes, path, &UNLIMITED, "ao")
                .map_err(invalid_data)?;
            ao.ok_or_else(|| bad("no ao property".into()))
        }
        Some(OutputFormat::Glb | OutputFormat::Gltf) => {
            let bytes = read_named(path)?;
            mesh::gltf::read_vertex_floats(&bytes, path, "_AO", &UNLIMITED)
                .map_err(invalid_data)?
                .ok_or_else(|| {
                    bad("no primitive has an _AO attribute (not an obscura glTF file?)".into())
                })
        }
        None => Err(bad(
            "unknown extension (expected .f32, .ply, .obj, .glb or .gltf)".into(),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_leaves_nothing_on_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.f32");
        let r = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        write_atomic(&path, |w| write_raw(w, &[1.0, f32::NAN])).unwrap();
        let back = read_raw(&path).unwrap();
        assert_eq!(back[0], 1.0);
        assert!(back[1].is_nan());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    /// Our PLY writer's output, read back by the PLY reader: positions as f32, the faces as
    /// they were, and the `ao` values bit for bit (NaN included), directly and through
    /// [`read_values`].
    #[test]
    fn teapot_round_trips_through_our_ply_writer_and_the_ply_reader() {
        let obj = crate::testing::shared_mesh("teapot");
        assert_eq!(obj.positions.len(), 3644);
        let n = obj.positions.len();
        let values: Vec<f32> = (0..n)
            .map(|k| {
                if k % 7 == 0 {
                    f32::NAN
                } else {
                    k as f32 / n as f32
                }
            })
            .collect();
        let mut bytes = Vec::new();
        write_ply(&mut bytes, &obj, &values).unwrap();
        let (m, ao) = mesh::ply::parse_with_vertex_property(
            &bytes,
            Path::new("t.ply"),
            &mesh::LoadOptions::default(),
            "ao",
        )
        .unwrap();
        assert_eq!(m.info.format, "ply (binary_little_endian)");
        let rounded: Vec<[f64; 3]> = obj
            .positions
            .iter()
            .map(|p| p.map(|c| c as f32 as f64))
            .collect();
        assert_eq!(m.positions, rounded);
        assert_eq!(m.triangles, obj.triangles);
        assert_eq!(m.polygons, obj.polygons);
        assert_eq!(m.polygon_starts, obj.polygon_starts);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&ao.unwrap()), bits(&values));

        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("teapot.ply");
        write_mesh_file(&file, &obj, &values).unwrap();
        assert_eq!(bits(&read_values(&file).unwrap()), bits(&values));
        let glb = dir.path().join("teapot.glb");
        write_mesh_file(&glb, &obj, &values).unwrap();
        let open: Vec<f32> = values
            .iter()
            .map(|&v| if v.is_nan() { 1.0 } else { v })
            .collect();
        // The input's vertices first (then any copies at UV seams); NaN is written as open.
        assert_eq!(read_values(&glb).unwrap()[..n], open[..]);
    }

    #[test]
    fn reading_values_from_files_without_them_names_what_is_missing() {
        let dir = tempfile::tempdir().unwrap();
        let ply = dir.path().join("plain.ply");
        let quad = crate::testing::plane(1, 0.0);
        let header = format!(
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
             property float z\nelement face 0\nproperty list uchar int vertex_indices\n\
             end_header\n",
            quad.positions.len()
        );
        let body: String = quad
            .positions
            .iter()
            .map(|p| format!("{} {} {}\n", p[0], p[1], p[2]))
            .collect();
        std::fs::write(&ply, header + &body).unwrap();
        let e = read_values(&ply).unwrap_err().to_string();
        assert_eq!(e, format!("{}: no ao property", ply.display()));

        let file = dir.path().join("plain.gltf");
        let values = vec![0.5; quad.positions.len()];
        let options = gltf::GltfOptions::default();
        let bytes = gltf::encode(&quad, &values, gltf::Container::Embedded, &options).unwrap();
        // The attribute renamed: a glTF file that is not ours.
        let text = String::from_utf8(bytes)
            .unwrap()
            .replace("\"_AO\"", "\"_XY\"");
        std::fs::write(&file, text).unwrap();
        let e = read_values(&file).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "{}: no primitive has an _AO attribute (not an obscura glTF file?)",
                file.display()
            )
        );
    }

    #[test]
    fn gray_maps_nan_to_open() {
        assert_eq!(gray(f32::NAN), 255);
        assert_eq!(gray(0.0), 0);
        assert_eq!(gray(1.0), 255);
        assert_eq!(gray(0.5), 128);
    }
}
