//! Mesh decimation: the triangle count reduced by edge collapses with meshoptimizer's
//! simplifier (Garland & Heckbert, *Surface Simplification Using Quadric Error Metrics*,
//! SIGGRAPH 1997, as implemented in zeux/meshoptimizer's `meshopt_simplify`), through the
//! `meshopt` crate that the `compressed-gltf` feature already brings for its decoders.
//!
//! For making coarse copies of meshes (the low-poly side of asset workflows, and the coarse
//! meshes the least-squares vertex fit is measured on, `docs/vertex-fit.md`).

use super::Mesh;

/// A copy of `mesh` with about `keep_ratio` of its triangles (clamped to [0, 1], NaN as 1;
/// at least one triangle is asked for), simplified with meshoptimizer's quadric edge
/// collapse (no error limit: the target count decides). The result holds only the vertices
/// its triangles use, in their input order (positions unchanged: a collapse keeps one of its
/// edge's vertices), one triangle per face, and no texture coordinates (they are per face
/// corner here and do not survive collapses). The simplifier may stop above the target where
/// further collapses would flip triangles or break the topology. An empty mesh gives an empty
/// mesh.
pub fn decimate(mesh: &Mesh, keep_ratio: f32) -> Mesh {
    let ratio = if keep_ratio.is_nan() {
        1.0
    } else {
        keep_ratio.clamp(0.0, 1.0)
    };
    if mesh.triangles.is_empty() {
        return Mesh::from_polygons(Vec::new(), Vec::<[u32; 3]>::new());
    }
    // Single precision in the normalized frame (meshoptimizer reads f32 positions): the
    // collapses only choose which vertices stay, so the kept positions are the f64 inputs.
    let frame = crate::element::Elements::from_mesh(&Mesh {
        positions: mesh.positions.clone(),
        ..Mesh::default()
    });
    let (c, l) = (frame.center, frame.scale);
    let local: Vec<[f32; 3]> = mesh
        .positions
        .iter()
        .map(|p| std::array::from_fn(|a| ((p[a] - c[a]) / l) as f32))
        .collect();
    let bytes = meshopt::typed_to_bytes(&local);
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let target = ((mesh.triangles.len() as f64 * ratio as f64).round() as usize).max(1) * 3;
    let kept = match meshopt::VertexDataAdapter::new(bytes, 12, 0) {
        Ok(adapter) => meshopt::simplify(
            &indices,
            &adapter,
            target,
            1.0,
            meshopt::SimplifyOptions::None,
            None,
        ),
        // 12-byte strides over a whole number of [f32; 3]: cannot fail.
        Err(_) => indices.clone(),
    };
    let mut new_index = vec![u32::MAX; mesh.positions.len()];
    for &v in &kept {
        new_index[v as usize] = 0;
    }
    let mut positions = Vec::new();
    for (v, slot) in new_index.iter_mut().enumerate() {
        if *slot == 0 {
            *slot = positions.len() as u32;
            positions.push(mesh.positions[v]);
        }
    }
    let triangles: Vec<[u32; 3]> = kept
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]].map(|v| new_index[v as usize]))
        .collect();
    let mut out = Mesh::from_polygons(positions, triangles);
    out.info.format = mesh.info.format.clone();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_about_the_asked_share_of_triangles_and_the_shape() {
        let mesh = crate::testing::uv_sphere(1.0, 40, 80, false);
        let coarse = decimate(&mesh, 0.1);
        let (n, m) = (mesh.triangles.len() as f64, coarse.triangles.len() as f64);
        assert!(m <= 0.12 * n && m >= 0.05 * n, "{m} of {n}");
        assert!(coarse.validate().is_ok());
        assert!(coarse.positions.len() < mesh.positions.len());
        // Every kept vertex is an input vertex, still on the sphere.
        for p in &coarse.positions {
            assert!(mesh.positions.contains(p));
            assert!((crate::math::length(*p) - 1.0).abs() < 1e-9);
        }
        // Ratio 1 keeps everything; NaN counts as 1.
        assert_eq!(decimate(&mesh, 1.0).triangles.len(), mesh.triangles.len());
        assert_eq!(
            decimate(&mesh, f32::NAN).triangles.len(),
            mesh.triangles.len()
        );
        assert!(decimate(&Mesh::default(), 0.5).triangles.is_empty());
    }
}
