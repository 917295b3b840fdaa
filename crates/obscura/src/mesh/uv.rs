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
/// [`crate::orientation::flip`]).
pub fn uv_triangles(mesh: &Mesh) -> Option<Vec<UvTriangle>> {
    let uvs = mesh.corner_uvs.as_ref()?;
    if uvs.len() != mesh.polygons.len() {
        debug_assert!(false, "corner_uvs is not parallel to polygons");
        return None;
    }
    let mut out = Vec::with_capacity(mesh.triangles.len());
    for w in mesh.polygon_starts.windows(2) {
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
}
