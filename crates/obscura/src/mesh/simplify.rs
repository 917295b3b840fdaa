//! Mesh simplification: a decimated copy of a mesh (a "low-poly" for transfer bakes and for
//! tests of baking on coarse meshes).
//!
//! This work is based on meshoptimizer's simplifier (Arseny Kapoulkine,
//! <https://github.com/zeux/meshoptimizer>, through the `meshopt` crate): edge collapses
//! ordered by the quadric error metric of Garland and Heckbert ("Surface Simplification Using
//! Quadric Error Metrics", SIGGRAPH 1997), which keep the topology (borders and seams stay).

use super::Mesh;

/// A copy of `mesh` with about `keep_ratio` of its triangles (clamped to `[0, 1]`), by
/// meshoptimizer's edge collapses with no error limit.
///
/// The copy's vertices are the input vertices that its triangles still use, in their input
/// order, at exactly their input positions (collapses move no vertex); its faces are
/// triangles; it has no texture coordinates. A ratio of 1 keeps every triangle (the faces are
/// still fan-triangulated). A mesh without triangles gives an empty mesh.
pub fn decimate(mesh: &Mesh, keep_ratio: f32) -> Mesh {
    let ratio = if keep_ratio.is_nan() {
        1.0
    } else {
        keep_ratio.clamp(0.0, 1.0)
    };
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let kept: Vec<u32> = if ratio >= 1.0 || indices.is_empty() {
        indices
    } else {
        // Positions about the bounding-box centre as f32, meshoptimizer's input.
        let bytes: Vec<u8> = mesh
            .centred_f32()
            .into_iter()
            .flat_map(f32::to_le_bytes)
            .collect();
        let target = 3 * ((mesh.triangles.len() as f64 * ratio as f64).round() as usize).max(1);
        match meshopt::VertexDataAdapter::new(&bytes, 12, 0) {
            Ok(adapter) => meshopt::simplify(
                &indices,
                &adapter,
                target,
                f32::MAX,
                meshopt::SimplifyOptions::None,
                None,
            ),
            Err(_) => indices,
        }
    };
    // Keep the used vertices in input order.
    let mut new_index = vec![u32::MAX; mesh.positions.len()];
    for &i in &kept {
        new_index[i as usize] = 0;
    }
    let mut positions = Vec::new();
    for (i, slot) in new_index.iter_mut().enumerate() {
        if *slot == 0 {
            *slot = positions.len() as u32;
            positions.push(mesh.positions[i]);
        }
    }
    let triangles = kept
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]].map(|i| new_index[i as usize]));
    let mut out = Mesh::from_polygons(positions, triangles);
    out.info.format = mesh.info.format.clone();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_keeps_about_the_asked_share_of_its_triangles_on_its_own_vertices() {
        let m = crate::testing::uv_sphere(1.0, 24, 48, false);
        let low = decimate(&m, 0.25);
        let (n, k) = (m.triangles.len(), low.triangles.len());
        assert!(k <= n / 4 + 1 && k > n / 8, "{k} of {n}");
        assert!(low.validate().is_ok());
        // Every kept vertex is an input vertex, exactly.
        assert!(low.positions.iter().all(|p| m.positions.contains(p)));
        // Still a closed sphere of radius 1: every vertex on it.
        assert!(low
            .positions
            .iter()
            .all(|p| ((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 1.0).abs() < 1e-9));
        assert_eq!(decimate(&m, 1.0).triangles.len(), n);
    }
}
