//! Which primitives of a glTF scene share texels of their own UV layout with other surfaces:
//! tiled UVs, reused shells (every face of a box on the whole square), mirrored halves, or one
//! mesh placed by several nodes. A map over such UVs can hold only one value where several
//! surfaces meet (the mean, by default), so `--atlas auto` lays those primitives out anew
//! (`mesh::gltf::layout`), each surface then keeping its own AO.
//!
//! Each texture set is rasterized as its map will be (`raster::rasterize_wrapped`, its
//! sampler's wrap modes): a texel whose centre lies strictly inside two triangles is shared,
//! and counts for the instances of both. An instance shares when at least [`SHARE`] of its
//! covered texels are shared; chart overlaps of a few texels, as atlas generators leave, do not
//! count.

use super::raster::{rasterize_wrapped, NO_TRIANGLE};
use crate::mesh::gltf::GltfSource;
use crate::mesh::uv::uv_triangles_with;
use crate::mesh::Mesh;

/// The share of an instance's covered texels that, shared with other triangles, makes it an
/// overlapping instance.
pub const SHARE: f64 = 0.05;

/// What each instance of a scene covers of its map (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InstanceTexels {
    /// Texels whose sample lies on the instance's triangles (a shared texel counts for each
    /// instance whose triangle holds its centre).
    pub covered: u64,
    /// Of those, texels whose centre another triangle's interior also holds.
    pub shared: u64,
}

impl InstanceTexels {
    /// Whether at least [`SHARE`] of the covered texels are shared.
    pub fn overlaps(self) -> bool {
        self.shared > 0 && self.shared as f64 >= SHARE * self.covered as f64
    }
}

/// For each instance of `source` (the source `mesh` was loaded with, before any new atlas),
/// what it covers of its texture set's `size × size` map over its own UVs; zero for instances
/// without UVs. Rasterizes each set once, in parallel bands.
pub fn instance_texels(mesh: &Mesh, source: &GltfSource, size: u32) -> Vec<InstanceTexels> {
    let mut out = vec![InstanceTexels::default(); source.instances.len()];
    let Some(uvs) = source.own_corner_uvs(mesh) else {
        return out;
    };
    let mut in_set = vec![false; mesh.face_count()];
    for set in source.texture_sets(mesh) {
        in_set.fill(false);
        for &f in &set.faces {
            in_set[f as usize] = true;
        }
        let Some(triangles) = uv_triangles_with(mesh, &uvs, |f| in_set[f]) else {
            continue;
        };
        // A fan triangle starts at its face's first vertex, which names the face's instance.
        let owner: Vec<usize> = triangles
            .iter()
            .map(|t| source.vertex_instance(t.vertices[0]))
            .collect();
        let coverage = rasterize_wrapped(&triangles, set.wrap, size, size);
        let mut add = |t: u32, covered: u64, shared: u64| {
            if let Some(slot) = owner.get(t as usize).and_then(|&k| out.get_mut(k)) {
                slot.covered += covered;
                slot.shared += shared;
            }
        };
        for &t in coverage.triangle.iter().filter(|&&t| t != NO_TRIANGLE) {
            add(t, 1, 0);
        }
        // Each further triangle holding a shared texel's centre covers it too; the texel's own
        // triangle shares it once, however many others hold it.
        let mut last = None;
        for s in &coverage.shared {
            add(s.triangle, 1, 1);
            if last != Some(s.texel) {
                add(coverage.triangle[s.texel as usize], 0, 1);
                last = Some(s.texel);
            }
        }
    }
    out
}
