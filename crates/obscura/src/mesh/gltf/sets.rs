//! Texture sets: which faces of a loaded glTF [`Mesh`] share one AO map.
//!
//! A material's AO is read in its texture space ([`super::material`]): the image its
//! deciding reference (the `occlusionTexture`, else its first other texture) samples, in the
//! UV set and with the sampler of that reference. Two materials whose deciding references
//! sample the same image with the same wrap modes lay their surfaces out in one texture, so
//! they share one map; every other material gets a map of its own, since its layout (often
//! the whole 0–1 square) has nothing to do with the others'. Hence:
//!
//! - a textured material joins the set of its deciding reference's image (the texture's
//!   `source`) and sampler wrap modes;
//! - a material without textures is a set of its own (TEXCOORD_0, clamped, as our own files
//!   sample it): nothing says that its layout and another untextured material's fit together;
//! - the primitives without a material form one set, named `default` (glTF's default
//!   material): no material can take its map, so it is written only as a texture file;
//! - the primitives given a new UV atlas ([`GltfSource::lay_out`]) form one set, named
//!   `atlas`, whatever their materials: they share the new layout.
//!
//! Overlaps, wrap modes and transforms are thus judged within one set only. Sets are listed in
//! the order of their first face; an asset with one set bakes exactly as a single map over
//! the whole mesh.

use super::document::{array, index};
use super::GltfSource;
use crate::mesh::wrap::Wrap;
use crate::mesh::Mesh;
use serde_json::Value;

/// The faces of a glTF mesh that share one AO map, and what the map follows.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureSet {
    /// A name for the map's image and file: the first material's name (letters, digits, `-`
    /// and `_` kept, other characters as `_`), `material<k>` where it has none, `default` for
    /// the primitives without a material; made unique with `_<k>` among the sets.
    pub name: String,
    /// The materials in the set (indices into the document's `materials`), ascending; empty
    /// for the primitives without a material.
    pub materials: Vec<usize>,
    /// The faces of the mesh in the set, ascending.
    pub faces: Vec<u32>,
    /// The sampler wrap modes (S, T) the set's materials read the AO with: those of the
    /// deciding reference, `CLAMP_TO_EDGE` without textures.
    pub wrap: [Wrap; 2],
    /// The image the set's materials share (the deciding reference's `source`), if any.
    pub image: Option<usize>,
    /// The size of the largest image (by texel count) any texture of the set's materials
    /// references, read from its PNG or JPEG header; `None` when there is none that can be read.
    pub largest_image: Option<(u32, u32)>,
    /// Whether the set is the primitives given a new UV atlas ([`GltfSource::lay_out`]).
    pub new_atlas: bool,
}

/// What puts a material in a set (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Key {
    Atlas,
    Image(usize, [Wrap; 2]),
    Material(usize),
    NoMaterial,
}

impl GltfSource {
    /// The texture sets of `mesh` (the mesh loaded with this source, its faces in load order;
    /// orientation may have flipped them, nothing else may have changed them). Every face is in
    /// exactly one set. Empty for a mesh without faces.
    pub fn texture_sets(&self, mesh: &Mesh) -> Vec<TextureSet> {
        let doc = &self.document;
        let key_of = |k: usize| -> Key {
            if self.is_laid_out(k) {
                return Key::Atlas;
            }
            let Some(m) = self.instance_material(k) else {
                return Key::NoMaterial;
            };
            match self.texture_spaces.get(k).copied().flatten() {
                Some(space) => {
                    let source = array(doc, "textures")
                        .get(space.texture)
                        .and_then(|t| index(t, "source"));
                    match source {
                        Some(image) => Key::Image(image, space.wrap),
                        None => Key::Material(m),
                    }
                }
                None => Key::Material(m),
            }
        };
        let keys: Vec<Key> = (0..self.instances.len()).map(key_of).collect();
        let mut sets: Vec<(Key, TextureSet)> = Vec::new();
        // The set of each instance (the last entry: faces past every instance), found on its
        // first face: what a face's set depends on is its instance's, looked up once.
        let mut set_of: Vec<Option<usize>> = vec![None; self.instances.len() + 1];
        for (f, k) in self.face_instances(mesh).into_iter().enumerate() {
            let at = *set_of[k].get_or_insert_with(|| {
                let key = keys.get(k).copied().unwrap_or(Key::NoMaterial);
                let at = match sets.iter().position(|(other, _)| *other == key) {
                    Some(at) => at,
                    None => {
                        let (image, wrap) = match key {
                            Key::Image(image, wrap) => (Some(image), wrap),
                            _ => (None, [Wrap::ClampToEdge; 2]),
                        };
                        sets.push((
                            key,
                            TextureSet {
                                name: String::new(),
                                materials: Vec::new(),
                                faces: Vec::new(),
                                wrap,
                                image,
                                largest_image: None,
                                new_atlas: key == Key::Atlas,
                            },
                        ));
                        sets.len() - 1
                    }
                };
                if let Some(m) = self.instance_material(k) {
                    let materials = &mut sets[at].1.materials;
                    if let Err(i) = materials.binary_search(&m) {
                        materials.insert(i, m);
                    }
                }
                at
            });
            sets[at].1.faces.push(f as u32);
        }
        let mut out: Vec<TextureSet> = sets.into_iter().map(|(_, s)| s).collect();
        let mut names: Vec<String> = Vec::new();
        for (k, set) in out.iter_mut().enumerate() {
            let base = match set.materials.first() {
                _ if set.new_atlas => "atlas".to_string(),
                Some(&m) => material_name(doc, m),
                None => "default".to_string(),
            };
            let name = if names.contains(&base) {
                format!("{base}_{k}")
            } else {
                base
            };
            names.push(name.clone());
            set.name = name;
            // A new atlas's size has nothing to do with its materials' images.
            let materials = if set.new_atlas {
                &[][..]
            } else {
                &set.materials
            };
            set.largest_image = materials
                .iter()
                .flat_map(|&m| material_images(doc, m))
                .filter_map(|i| self.image_size(i))
                .max_by_key(|&(w, h)| w as u64 * h as u64);
        }
        out
    }

    /// The material of instance `k`'s primitive, if it has one.
    pub fn instance_material(&self, k: usize) -> Option<usize> {
        let i = self.instances.get(k)?;
        let mesh = array(&self.document, "meshes").get(i.mesh)?;
        index(array(mesh, "primitives").get(i.primitive)?, "material")
    }

    /// The size of image `i` from its PNG or JPEG header: an external file, a buffer view or
    /// a `data:` URI; `None` when its bytes are not at hand or not one of those formats.
    pub fn image_size(&self, i: usize) -> Option<(u32, u32)> {
        let image = array(&self.document, "images").get(i)?;
        if let Some(Some(bytes)) = self.image_files.get(i) {
            return header_size(bytes);
        }
        if let Some(v) = index(image, "bufferView") {
            let view = array(&self.document, "bufferViews").get(v)?;
            let buffer = self.buffers.get(index(view, "buffer")?)?.as_deref()?;
            let offset = index(view, "byteOffset").unwrap_or(0);
            let length = index(view, "byteLength")?;
            return header_size(buffer.get(offset..offset.checked_add(length)?)?);
        }
        let uri = image.get("uri")?.as_str()?;
        let (_, data) = super::buffers::split_data_uri(uri)?;
        let bytes = super::buffers::decode_base64_canonical(data.as_bytes())?;
        header_size(&bytes)
    }
}

/// Material `m`'s name made safe for file and image names (see [`TextureSet::name`]).
fn material_name(doc: &Value, m: usize) -> String {
    let name = array(doc, "materials")
        .get(m)
        .and_then(|v| v.get("name"))
        .and_then(Value::as_str)
        .unwrap_or_default();
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if safe.is_empty() {
        format!("material{m}")
    } else {
        safe
    }
}

/// The images that material `m`'s texture references read.
fn material_images(doc: &Value, m: usize) -> Vec<usize> {
    let Some(material) = array(doc, "materials").get(m) else {
        return Vec::new();
    };
    super::material::REFERENCES
        .iter()
        .filter_map(|(pointer, _)| index(material.pointer(pointer)?, "index"))
        .filter_map(|t| index(array(doc, "textures").get(t)?, "source"))
        .collect()
}

/// The width and height in a PNG (IHDR) or baseline/progressive JPEG (SOFn) header.
pub fn header_size(bytes: &[u8]) -> Option<(u32, u32)> {
    let be32 = |at: usize| -> Option<u32> {
        Some(u32::from_be_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
    };
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") && bytes.get(12..16) == Some(b"IHDR") {
        return Some((be32(16)?, be32(20)?)).filter(|&(w, h)| w > 0 && h > 0);
    }
    if !bytes.starts_with(&[0xFF, 0xD8]) {
        return None;
    }
    let be16 = |at: usize| -> Option<u32> {
        Some(u16::from_be_bytes(bytes.get(at..at + 2)?.try_into().ok()?) as u32)
    };
    let mut at = 2;
    loop {
        if *bytes.get(at)? != 0xFF {
            return None;
        }
        let marker = *bytes.get(at + 1)?;
        match marker {
            // Fill bytes, and markers without a length.
            0xFF => at += 1,
            0x01 | 0xD0..=0xD7 => at += 2,
            // Start of frame (not DHT C4, JPG C8, DAC CC): height, then width.
            0xC0..=0xCF if !matches!(marker, 0xC4 | 0xC8 | 0xCC) => {
                let (h, w) = (be16(at + 5)?, be16(at + 7)?);
                return (w > 0 && h > 0).then_some((w, h));
            }
            0xD9 | 0xDA => return None,
            _ => at += 2 + be16(at + 2)? as usize,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::gltf::material::TextureSpace;
    use crate::mesh::gltf::PrimitiveInstance;
    use serde_json::json;

    /// A source of one-triangle primitives, primitive `k` of material `materials[k]`, and its
    /// mesh.
    fn source(doc: Value, materials: &[Option<usize>]) -> (GltfSource, Mesh) {
        let n = materials.len();
        let mut doc = doc;
        doc["meshes"] = json!([{"primitives": materials.iter().map(|m| match m {
            Some(m) => json!({"attributes": {}, "material": m}),
            None => json!({"attributes": {}}),
        }).collect::<Vec<_>>()}]);
        let instances = (0..n)
            .map(|p| PrimitiveInstance {
                node: None,
                mesh: 0,
                primitive: p,
                first_vertex: 3 * p,
                vertex_count: 3,
            })
            .collect();
        let texture_spaces = materials
            .iter()
            .map(|m| m.and_then(|m| super::super::material::texture_space(&doc, m)))
            .collect::<Vec<Option<TextureSpace>>>();
        let positions = (0..3 * n)
            .map(|i| [i as f64, (i % 3) as f64, 0.0])
            .collect();
        let mesh = Mesh::from_polygons(
            positions,
            (0..n as u32).map(|p| [3 * p, 3 * p + 1, 3 * p + 2]),
        );
        let source = GltfSource {
            document: doc,
            instances,
            texture_spaces,
            ..GltfSource::default()
        };
        (source, mesh)
    }

    #[test]
    fn materials_sharing_an_image_share_a_set_and_others_get_their_own() {
        let doc = json!({
            "materials": [
                {"name": "a b", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                {"name": "c", "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}},
                {"name": "a b", "pbrMetallicRoughness": {"baseColorTexture": {"index": 2}}},
                {}
            ],
            "textures": [{"source": 0}, {"source": 0, "sampler": 0}, {"source": 1}],
            "samplers": [{"wrapS": 33071, "wrapT": 33071}],
            "images": [{"uri": "a.png"}, {"uri": "b.png"}]
        });
        // Materials 0 and 1 read image 0 but with other samplers: two sets.
        let (s, mesh) = source(doc, &[Some(0), Some(2), Some(0), Some(1), None, Some(3)]);
        let sets = s.texture_sets(&mesh);
        type Summary<'s> = (&'s str, &'s [usize], &'s [u32], Option<usize>);
        let summary: Vec<Summary<'_>> = sets
            .iter()
            .map(|t| {
                (
                    t.name.as_str(),
                    t.materials.as_slice(),
                    t.faces.as_slice(),
                    t.image,
                )
            })
            .collect();
        assert_eq!(
            summary,
            [
                ("a_b", &[0][..], &[0, 2][..], Some(0)),
                ("a_b_1", &[2][..], &[1][..], Some(1)),
                ("c", &[1][..], &[3][..], Some(0)),
                ("default", &[][..], &[4][..], None),
                ("material3", &[3][..], &[5][..], None),
            ]
        );
        assert_eq!(sets[0].wrap, [Wrap::Repeat; 2]);
        assert_eq!(sets[2].wrap, [Wrap::ClampToEdge; 2]);
        assert_eq!(sets[4].wrap, [Wrap::ClampToEdge; 2]);
    }

    #[test]
    fn one_material_is_one_set_of_every_face() {
        let doc = json!({"materials": [{"name": "m"}]});
        let (s, mesh) = source(doc, &[Some(0), Some(0), Some(0)]);
        let sets = s.texture_sets(&mesh);
        assert_eq!(sets.len(), 1);
        assert_eq!(sets[0].faces, [0, 1, 2]);
    }

    #[test]
    fn image_sizes_come_from_png_and_jpeg_headers() {
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
        png.extend_from_slice(&300u32.to_be_bytes());
        png.extend_from_slice(&200u32.to_be_bytes());
        assert_eq!(header_size(&png), Some((300, 200)));
        // SOI, an APP0 of 4 bytes, SOF0: length 17, precision 8, height 48, width 64.
        let jpeg = [
            0xFF, 0xD8, 0xFF, 0xE0, 0, 4, 0, 0, 0xFF, 0xC0, 0, 17, 8, 0, 48, 0, 64, 3,
        ];
        assert_eq!(header_size(&jpeg), Some((64, 48)));
        assert_eq!(header_size(b"GIF89a"), None);
        assert_eq!(header_size(&png[..20]), None);
        let doc = json!({
            "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                "metallicRoughnessTexture": {"index": 1}}}],
            "textures": [{"source": 0}, {"source": 1}],
            "images": [{"uri": crate::testing::encode::data_uri(&jpeg)},
                       {"uri": crate::testing::encode::data_uri(&png)}]
        });
        let (s, mesh) = source(doc, &[Some(0)]);
        assert_eq!(s.texture_sets(&mesh)[0].largest_image, Some((300, 200)));
    }
}
