//! A new UV atlas for some primitives of a glTF input, the others keeping their own UVs, so
//! that a texture bake keeps the asset's scene.
//!
//! A primitive without UVs in the set its material's AO is read with (or, with `--atlas new`,
//! every primitive) is laid out by the atlas generator ([`crate::mesh::atlas`]); every other
//! primitive keeps the UVs it has. The laid-out primitives' faces form one texture set of
//! their own (`atlas`, [`super::sets`]), whose map is baked over the new layout, while the
//! whole mesh occludes; the writer adds the layout to each such primitive as a new
//! `TEXCOORD_n` (the first free `n`) and points its material's `occlusionTexture` at the map
//! (`output::gltf`).
//!
//! A mesh used by several nodes is loaded once per node, so each instance is laid out on its
//! own: its charts are its own in the map, and its copy of the mesh (the preserving writer
//! writes one per node) carries its own `TEXCOORD_n`, so every instance keeps its own AO.

use super::GltfSource;
use crate::mesh::atlas::{self, AtlasError, AtlasOptions, AtlasStats};
use crate::mesh::Mesh;

/// Which primitives [`GltfSource::lay_out`] gives a new atlas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtlasScope {
    /// Those without usable UVs in their material's AO set (`--atlas auto`).
    Missing,
    /// Every primitive (`--atlas new`).
    All,
}

impl GltfSource {
    /// Which instances `scope` lays out (parallel to `instances`).
    pub fn instances_to_lay_out(&self, scope: AtlasScope) -> Vec<bool> {
        (0..self.instances.len())
            .map(|k| scope == AtlasScope::All || !self.uv_read.get(k).copied().unwrap_or(false))
            .collect()
    }

    /// The instance of each face of `mesh` (the mesh loaded with this source): the one whose
    /// vertex range holds the face's first vertex; `instances.len()` for a face past them.
    pub fn face_instances(&self, mesh: &Mesh) -> Vec<usize> {
        (0..mesh.face_count())
            .map(|f| {
                let first = mesh.face(f).first().copied().unwrap_or(0) as usize;
                // Instances are in append order: their vertex ranges ascend.
                self.instances
                    .partition_point(|i| i.first_vertex + i.vertex_count <= first)
            })
            .collect()
    }

    /// Lays out the instances of `mesh` that `scope` names in a new UV atlas, and gives
    /// `mesh` [`Mesh::corner_uvs`] for every face: the atlas's for those, their own for the
    /// others. Records the laid-out instances in [`GltfSource::laid_out`]. `Ok(None)` (and
    /// nothing changed) when no instance needs one.
    ///
    /// Errors as [`atlas::unwrap`]; also when an instance left out has no UVs of its own to
    /// keep (cannot happen with a mesh loaded with this source).
    pub fn lay_out(
        &mut self,
        mesh: &mut Mesh,
        scope: AtlasScope,
        options: &AtlasOptions,
        progress: crate::progress::Progress<'_>,
    ) -> Result<Option<AtlasStats>, AtlasError> {
        let which = self.instances_to_lay_out(scope);
        if !which.contains(&true) {
            return Ok(None);
        }
        let face_instance = self.face_instances(mesh);
        let chosen = |f: usize| which.get(face_instance[f]).copied().unwrap_or(false);
        // The chosen faces over their own vertices, in face order.
        let mut local = vec![u32::MAX; mesh.positions.len()];
        let mut positions = Vec::new();
        let mut faces: Vec<Vec<u32>> = Vec::new();
        for f in (0..mesh.face_count()).filter(|&f| chosen(f)) {
            let face = mesh.face(f).iter().map(|&v| {
                let slot = &mut local[v as usize];
                if *slot == u32::MAX {
                    *slot = positions.len() as u32;
                    positions.push(mesh.positions[v as usize]);
                }
                *slot
            });
            faces.push(face.collect());
        }
        let part = Mesh::from_polygons(positions, &faces);
        let (laid, stats) = atlas::unwrap_with_progress(&part, options, progress)?;
        let atlas_uvs = laid.corner_uvs.as_deref().unwrap_or_default();
        // The atlas's mesh has the part's triangles as its faces; a glTF face is a triangle.
        if laid.polygons.len() != part.polygons.len() || atlas_uvs.len() != laid.polygons.len() {
            return Err(AtlasError::Mismatch);
        }
        let own = mesh.corner_uvs.take();
        let mut uvs = Vec::with_capacity(mesh.polygons.len());
        let mut next = 0usize;
        for f in 0..mesh.face_count() {
            let start = mesh.polygon_starts[f] as usize;
            for (c, &v) in mesh.face(f).iter().enumerate() {
                let uv = if chosen(f) {
                    next += 1;
                    atlas_uvs[next - 1]
                } else {
                    match &own {
                        Some(own) => own[start + c],
                        None => self
                            .vertex_uvs
                            .get(v as usize)
                            .copied()
                            .ok_or(AtlasError::Mismatch)?,
                    }
                };
                uvs.push(uv);
            }
        }
        mesh.corner_uvs = Some(uvs);
        self.laid_out = which;
        Ok(Some(stats))
    }

    /// Whether instance `k` was given the new atlas by [`GltfSource::lay_out`].
    pub fn is_laid_out(&self, k: usize) -> bool {
        self.laid_out.get(k).copied().unwrap_or(false)
    }
}
