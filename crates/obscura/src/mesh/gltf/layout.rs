//! A new UV atlas for some primitives of a glTF input, the others keeping their own UVs, so
//! that a texture bake keeps the asset's scene.
//!
//! A primitive without usable UVs in the set its material's AO is read with (none, or flat
//! palette UVs whose triangles have no area), or with `--atlas new` every primitive, is laid
//! out by the atlas generator ([`crate::mesh::atlas`]); every other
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
use crate::mesh::wrap::Wrap;
use crate::mesh::Mesh;
use std::borrow::Cow;

/// Twice the UV area at or below which a triangle is flat in the layout.
const FLAT_AREA: f64 = 1e-12;

/// Which primitives [`GltfSource::lay_out`] gives a new atlas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtlasScope {
    /// Those without usable UVs in their material's AO set: none, or flat ones
    /// (`--atlas auto`).
    Missing,
    /// Every primitive (`--atlas new`).
    All,
}

impl GltfSource {
    /// Which instances of `mesh` (the mesh loaded with this source) `scope` lays out
    /// (parallel to `instances`): every one with [`AtlasScope::All`]; with
    /// [`AtlasScope::Missing`], those without usable UVs: none in their material's AO set, or
    /// ones that cover no texel ([`GltfSource::unusable_instances`]).
    ///
    /// An untextured material's UVs mean nothing to it, so when one of its primitives is laid
    /// out, all of them are (rather than some keeping UVs that mean nothing and the others
    /// taking a copy of the material).
    pub fn instances_to_lay_out(&self, mesh: &Mesh, scope: AtlasScope) -> Vec<bool> {
        let flat = self.unusable_instances(mesh);
        let mut which: Vec<bool> = (0..self.instances.len())
            .map(|k| {
                scope == AtlasScope::All
                    || !self.uv_read.get(k).copied().unwrap_or(false)
                    || flat[k]
            })
            .collect();
        let untextured = |k: usize| self.texture_spaces.get(k).copied().flatten().is_none();
        let promoted: Vec<usize> = (0..which.len())
            .filter(|&k| which[k] && untextured(k))
            .filter_map(|k| self.instance_material(k))
            .collect();
        for (k, laid) in which.iter_mut().enumerate() {
            let material = self.instance_material(k);
            if untextured(k) && material.is_some_and(|m| promoted.contains(&m)) {
                *laid = true;
            }
        }
        which
    }

    /// Which instances have UVs that can hold no AO: at least half of their triangles cover no
    /// texel of their map, being flat (no UV area: palette UVs put every corner of a triangle
    /// on one texel of a colour swatch) or, where the map is clamped on an axis (an untextured
    /// material's map, a `CLAMP_TO_EDGE` sampler), wholly outside `[0, 1]` on it (palette UVs
    /// of an untextured material).
    pub fn unusable_instances(&self, mesh: &Mesh) -> Vec<bool> {
        let n = self.instances.len();
        let (mut flat, mut all) = (vec![0usize; n], vec![0usize; n]);
        let Some(uvs) = self.own_corner_uvs(mesh) else {
            return vec![false; n];
        };
        for (f, k) in self.face_instances(mesh).into_iter().enumerate() {
            let start = mesh.polygon_starts[f] as usize;
            if k >= n || mesh.face(f).len() != 3 {
                continue;
            }
            let [a, b, c] = [uvs[start], uvs[start + 1], uvs[start + 2]];
            if !a.iter().chain(&b).chain(&c).all(|x| x.is_finite()) {
                continue;
            }
            let area2 = (f64::from(b[0]) - f64::from(a[0])) * (f64::from(c[1]) - f64::from(a[1]))
                - (f64::from(b[1]) - f64::from(a[1])) * (f64::from(c[0]) - f64::from(a[0]));
            all[k] += 1;
            let wrap = self
                .texture_spaces
                .get(k)
                .copied()
                .flatten()
                .map(|s| s.wrap);
            let clamped = wrap
                .unwrap_or([Wrap::ClampToEdge; 2])
                .map(|w| w == Wrap::ClampToEdge);
            let outside = (0..2).any(|axis| {
                let t = [a[axis], b[axis], c[axis]];
                clamped[axis] && (t.iter().all(|&x| x >= 1.0) || t.iter().all(|&x| x <= 0.0))
            });
            // Far below one texel of the largest texture (16384², 3.7e-9 of the square).
            if area2.abs() <= FLAT_AREA || outside {
                flat[k] += 1;
            }
        }
        (0..n)
            .map(|k| all[k] > 0 && 2 * flat[k] >= all[k])
            .collect()
    }

    /// The instance of each face of `mesh` (the mesh loaded with this source): the one whose
    /// vertex range holds the face's first vertex; `instances.len()` for a face past them.
    pub fn face_instances(&self, mesh: &Mesh) -> Vec<usize> {
        (0..mesh.face_count())
            .map(|f| self.vertex_instance(mesh.face(f).first().copied().unwrap_or(0)))
            .collect()
    }

    /// The instance whose vertex range holds vertex `v` of the loaded mesh;
    /// `instances.len()` past them.
    pub fn vertex_instance(&self, v: u32) -> usize {
        // Instances are in append order: their vertex ranges ascend.
        self.instances
            .partition_point(|i| i.first_vertex + i.vertex_count <= v as usize)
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
        let which = self.instances_to_lay_out(mesh, scope);
        self.lay_out_instances(mesh, which, options, progress)
    }

    /// [`GltfSource::lay_out`] of the instances `which` names (parallel to `instances`), e.g.
    /// [`GltfSource::instances_to_lay_out`] and more.
    pub fn lay_out_instances(
        &mut self,
        mesh: &mut Mesh,
        which: Vec<bool>,
        options: &AtlasOptions,
        progress: crate::progress::Progress<'_>,
    ) -> Result<Option<AtlasStats>, AtlasError> {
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
        // Every other face keeps its own UVs.
        let mut uvs = self
            .own_corner_uvs(mesh)
            .map_or_else(|| vec![[f32::NAN; 2]; mesh.polygons.len()], Cow::into_owned);
        let mut next = atlas_uvs.iter();
        for f in 0..mesh.face_count() {
            let corners = mesh.polygon_starts[f] as usize..mesh.polygon_starts[f + 1] as usize;
            for uv in &mut uvs[corners] {
                if chosen(f) {
                    *uv = *next.next().ok_or(AtlasError::Mismatch)?;
                } else if !uv.iter().all(|x| x.is_finite()) {
                    return Err(AtlasError::Mismatch);
                }
            }
        }
        mesh.corner_uvs = Some(uvs);
        self.laid_out = which;
        Ok(Some(stats))
    }

    /// The UVs the instances have of their own, per corner of `mesh`'s faces (NaN for the
    /// corners of instances without); `None` when no instance has any.
    pub fn own_corner_uvs<'m>(&self, mesh: &'m Mesh) -> Option<Cow<'m, [[f32; 2]]>> {
        if let Some(uvs) = &mesh.corner_uvs {
            return Some(Cow::Borrowed(uvs));
        }
        if self.vertex_uvs.is_empty() {
            return None;
        }
        let nan = [f32::NAN; 2];
        let uv = |&v: &u32| self.vertex_uvs.get(v as usize).copied().unwrap_or(nan);
        Some(Cow::Owned(mesh.polygons.iter().map(uv).collect()))
    }

    /// Whether instance `k` was given the new atlas by [`GltfSource::lay_out`].
    pub fn is_laid_out(&self, k: usize) -> bool {
        self.laid_out.get(k).copied().unwrap_or(false)
    }
}
