//! A new UV atlas for some primitives of a glTF scene (`GltfSource::lay_out`): those without
//! UVs of their own, or all of them, laid out while every other primitive keeps its UVs, and
//! the laid-out ones a texture set of their own.

use obscura::mesh::atlas::AtlasOptions;
use obscura::mesh::gltf::{AtlasScope, GltfSource};
use obscura::mesh::{self, LoadOptions, Mesh};
use obscura::testing::data::repository_root;

fn load(name: &str) -> (Mesh, GltfSource) {
    let path = repository_root().join("data/gltf/kinds").join(name);
    let (mesh, source) = mesh::load_with_source(&path, &LoadOptions::default()).unwrap();
    (mesh, source.expect("a glTF file has a source"))
}

const OPTIONS: AtlasOptions = AtlasOptions {
    resolution: 256,
    padding: 4,
};

#[test]
fn the_primitives_without_uvs_are_laid_out_and_the_others_keep_theirs() {
    // glass.glb: one mesh of a textured table (instance 0) and a glass without UVs (1).
    let (mut m, mut source) = load("glass.glb");
    assert_eq!(m.corner_uvs, None, "one primitive has no UVs");
    assert_eq!(source.uv_read, [true, false]);
    let own = source.vertex_uvs.clone();
    assert_eq!(own.len(), m.positions.len());
    let glass = source.instances[1];
    let glass_vertices = glass.first_vertex..glass.first_vertex + glass.vertex_count;
    for (v, uv) in own.iter().enumerate() {
        assert_eq!(glass_vertices.contains(&v), uv[0].is_nan(), "vertex {v}");
    }
    let stats = source
        .lay_out(&mut m, AtlasScope::Missing, &OPTIONS, &|_, _| {})
        .unwrap()
        .expect("the glass needs an atlas");
    assert!(stats.charts > 0);
    assert_eq!(source.laid_out, [false, true]);
    let uvs = m.corner_uvs.as_ref().expect("every face has UVs now");
    let instance_of = source.face_instances(&m);
    let mut glass_faces = Vec::new();
    for f in 0..m.face_count() {
        for (c, &v) in m.face(f).iter().enumerate() {
            let uv = uvs[m.polygon_starts[f] as usize + c];
            match instance_of[f] {
                0 => assert_eq!(uv, own[v as usize], "face {f}: the table keeps its UVs"),
                _ => assert!(
                    uv.iter().all(|x| (0.0..=1.0).contains(x)),
                    "face {f}: {uv:?}"
                ),
            }
        }
        if instance_of[f] == 1 {
            glass_faces.push(f as u32);
        }
    }
    let sets = source.texture_sets(&m);
    let names: Vec<&str> = sets.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["wood", "atlas"]);
    assert!(!sets[0].new_atlas && sets[1].new_atlas);
    assert_eq!(sets[1].faces, glass_faces);
    assert_eq!(sets[1].materials, [1], "the glass material");
    assert_eq!(
        sets[1].largest_image, None,
        "a new atlas's size is not its images'"
    );
}

#[test]
fn a_new_atlas_for_all_lays_out_every_primitive_as_one_set() {
    let (mut m, mut source) = load("own-images.glb");
    assert!(m.corner_uvs.is_some());
    let before = m.corner_uvs.clone();
    // Every primitive has UVs: nothing to lay out unless all are asked for.
    let none = source.lay_out(&mut m, AtlasScope::Missing, &OPTIONS, &|_, _| {});
    assert_eq!(none.unwrap(), None);
    assert_eq!(m.corner_uvs, before);
    assert!(source.laid_out.is_empty());
    source
        .lay_out(&mut m, AtlasScope::All, &OPTIONS, &|_, _| {})
        .unwrap()
        .expect("every primitive is laid out");
    assert!(source.laid_out.iter().all(|&l| l));
    assert_ne!(m.corner_uvs, before);
    let sets = source.texture_sets(&m);
    assert_eq!(sets.len(), 1);
    assert!(sets[0].new_atlas);
    assert_eq!(sets[0].faces.len(), m.face_count());
}

#[test]
fn instances_whose_uvs_share_texels_are_found() {
    use obscura::texture::shared::instance_texels;
    // mirrored.glb: the plane's halves share one island (about half of its texels twice);
    // the box has its own.
    let (m, source) = load("mirrored.glb");
    let texels = instance_texels(&m, &source, 256);
    assert_eq!(texels.len(), 1, "one primitive: the plane and the box");
    assert!(texels[0].overlaps(), "{texels:?}");
    // instanced.glb: one box mesh placed by four nodes shares every texel of its island.
    let (m, source) = load("instanced.glb");
    let texels = instance_texels(&m, &source, 256);
    let overlapping: Vec<bool> = texels.iter().map(|t| t.overlaps()).collect();
    assert_eq!(overlapping, [false, true, true, true, true], "{texels:?}");
    // own-images.glb: each material's island over its own image: nothing shared.
    let (m, source) = load("own-images.glb");
    assert!(instance_texels(&m, &source, 256)
        .iter()
        .all(|t| !t.overlaps() && t.covered > 0));
}
