//! Texture coordinates per computation triangle: each face's fan triangles with the UVs of
//! their corners, from [`Mesh::corner_uvs`].
//!
//! Used by the texture bake (`texture`), the textured renderer (`render`) and the glTF writer
//! (`output`), which all need the UVs of the triangles the computation uses.

use super::Mesh;

/// One computation triangle with the texture coordinates of its corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTriangle {
    /// Vertex indices, in the face's winding.
    pub vertices: [u32; 3],
    /// `uvs[k]` belongs to `vertices[k]` (glTF convention, v down).
    pub uvs: [[f32; 2]; 3],
}

/// The fan triangles of every face with their corner UVs, or `None` when the mesh has no
/// [`Mesh::corner_uvs`]. Faces are fanned from their first corner and triangles with a repeated
/// index dropped, exactly as [`Mesh::push_polygon`] does, so the triangles are those of
/// `mesh.triangles` (as a set: their order can differ, e.g. after
/// [`crate::mesh::orientation::flip`]).
pub fn uv_triangles(mesh: &Mesh) -> Option<Vec<UvTriangle>> {
    uv_triangles_of(mesh, |_| true)
}

/// [`uv_triangles`] of the faces `keep(face)` accepts (`face` indexes the mesh's faces), in
/// the same order: what a texture bake over part of a mesh rasterizes.
pub(crate) fn uv_triangles_of(
    mesh: &Mesh,
    keep: impl Fn(usize) -> bool,
) -> Option<Vec<UvTriangle>> {
    uv_triangles_with(mesh, mesh.corner_uvs.as_ref()?, keep)
}

/// [`uv_triangles_of`] with the corner UVs `uvs` (parallel to `mesh.polygons`) in place of
/// the mesh's own.
pub(crate) fn uv_triangles_with(
    mesh: &Mesh,
    uvs: &[[f32; 2]],
    keep: impl Fn(usize) -> bool,
) -> Option<Vec<UvTriangle>> {
    if uvs.len() != mesh.polygons.len() {
        debug_assert!(false, "corner_uvs is not parallel to polygons");
        return None;
    }
    let mut out = Vec::with_capacity(mesh.triangles.len());
    for (face, w) in mesh.polygon_starts.windows(2).enumerate() {
        if !keep(face) {
            continue;
        }
        let (a, b) = (w[0] as usize, w[1] as usize);
        let (Some(face), Some(face_uvs)) = (mesh.polygons.get(a..b), uvs.get(a..b)) else {
            continue;
        };
        for k in 1..face.len().saturating_sub(1) {
            let v = [face[0], face[k], face[k + 1]];
            if v[0] == v[1] || v[1] == v[2] || v[0] == v[2] {
                continue;
            }
            out.push(UvTriangle {
                vertices: v,
                uvs: [face_uvs[0], face_uvs[k], face_uvs[k + 1]],
            });
        }
    }
    Some(out)
}

/// A mesh's vertices with one UV each, as formats without per-corner UVs (PLY, glTF) need them.
#[derive(Clone, Debug, PartialEq)]
pub struct SeamSplit {
    /// Output vertex `k` is mesh vertex `source[k]`: the mesh's vertices first, in their order
    /// and number, then a copy of a vertex for each further UV it has (at a seam), in order of
    /// first use.
    pub source: Vec<u32>,
    /// The UV of each output vertex (`[0, 0]` for a vertex no face uses).
    pub uvs: Vec<[f32; 2]>,
    /// Per face corner (parallel to [`Mesh::polygons`]), its output vertex.
    pub corners: Vec<u32>,
}

/// [`SeamSplit`] of a mesh with [`Mesh::corner_uvs`] (`None` without): a corner keeps its
/// vertex while the vertex's first UV matches (bit for bit), else it gets the copy for its UV.
pub fn split_at_seams(mesh: &Mesh) -> Option<SeamSplit> {
    let corner_uvs = mesh.corner_uvs.as_ref()?;
    let n = mesh.positions.len();
    let mut source: Vec<u32> = (0..n as u32).collect();
    let mut first: Vec<Option<[f32; 2]>> = vec![None; n];
    let mut copies: std::collections::HashMap<(u32, [u32; 2]), u32> = Default::default();
    let mut uvs = Vec::new();
    let mut corners = Vec::with_capacity(mesh.polygons.len());
    for (&v, &uv) in mesh.polygons.iter().zip(corner_uvs) {
        let bits = uv.map(f32::to_bits);
        let out = match first[v as usize] {
            None => {
                first[v as usize] = Some(uv);
                v
            }
            Some(f) if f.map(f32::to_bits) == bits => v,
            Some(_) => *copies.entry((v, bits)).or_insert_with(|| {
                source.push(v);
                uvs.push(uv);
                (source.len() - 1) as u32
            }),
        };
        corners.push(out);
    }
    let mut all: Vec<[f32; 2]> = first.into_iter().map(|u| u.unwrap_or([0.0; 2])).collect();
    all.extend(uvs);
    Some(SeamSplit {
        source,
        uvs: all,
        corners,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uv_triangles_fan_faces_and_drop_repeated_indices_like_the_mesh() {
        let mut m = Mesh::from_polygons(
            crate::testing::UNIT_SQUARE.to_vec(),
            [&[0u32, 1, 2, 3][..], &[0, 0, 1]],
        );
        m.corner_uvs = Some((0..7).map(|k| [k as f32, 0.0]).collect());
        let t = uv_triangles(&m).unwrap();
        assert_eq!(t.len(), m.triangles.len());
        assert_eq!(t[0].vertices, [0, 1, 2]);
        assert_eq!(t[1].vertices, [0, 2, 3]);
        assert_eq!(t[1].uvs, [[0.0, 0.0], [2.0, 0.0], [3.0, 0.0]]);
        assert!(uv_triangles(&Mesh::from_polygons(m.positions.clone(), [[0u32, 1, 2]])).is_none());
    }

    #[test]
    fn a_seam_copies_its_vertices_after_the_inputs_and_nowhere_else() {
        // Two triangles sharing the edge 1–2, with different UVs on it in the second.
        let mut m = Mesh::from_polygons(
            crate::testing::UNIT_SQUARE.to_vec(),
            [[0u32, 1, 2], [2, 1, 3]],
        );
        m.corner_uvs = Some(vec![
            [0.0, 0.0],
            [0.5, 0.0],
            [0.5, 0.5],
            [0.5, 0.5],
            [0.9, 0.0],
            [0.9, 0.9],
        ]);
        let s = split_at_seams(&m).unwrap();
        assert_eq!(s.source, [0, 1, 2, 3, 1]);
        assert_eq!(s.corners, [0, 1, 2, 2, 4, 3]);
        assert_eq!(s.uvs[4], [0.9, 0.0]);
        assert_eq!(s.uvs[3], [0.9, 0.9]);
    }
}
