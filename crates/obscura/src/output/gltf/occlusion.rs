//! A baked AO texture put into a glTF input's own materials: the material of every baked
//! primitive gets an `occlusionTexture` reading the new AO image, or, in the ORM packing, the
//! AO goes into the red channel of a copy of its metallic-roughness image, which then serves
//! as both its `metallicRoughnessTexture` and its `occlusionTexture`.
//!
//! Implements, of the Khronos glTF 2.0 specification: materials' `occlusionTexture` (§3.9.3:
//! the red channel, `texCoord`, `strength`), `metallicRoughnessTexture` (§3.9.2: roughness in
//! G, metallic in B, so that R is free for occlusion, the "ORM" convention), textures,
//! samplers and images (§3.8), and `KHR_texture_transform` on texture references.
//!
//! The AO comes as one or more maps ([`OcclusionMap`]), each baked in the texture space of
//! its materials (`mesh::gltf::material`; one map per texture set, `mesh::gltf::sets`, or one
//! over the whole asset): their `KHR_texture_transform` was applied to the UVs before the
//! bake, so each `occlusionTexture` carries its material's transform and `texCoord` again, and
//! each map's new sampler has the wrap modes its bake followed. Overlaps are judged by each
//! map's bake, within its own materials.

use super::write::Builder;
use super::Container;
use crate::mesh::gltf::document::{array, index};
use crate::mesh::gltf::material::{reference_tex_coord, reference_transform};
use crate::mesh::gltf::GltfSource;
use crate::mesh::wrap::{UvTransform, Wrap};
use crate::mesh::Mesh;
use base64::engine::general_purpose::STANDARD as BASE64;
use base64::Engine as _;
use serde_json::{json, Value};
use std::collections::{BTreeSet, HashMap, HashSet};

/// Where the AO goes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AoInto {
    /// A new gray image as each baked material's `occlusionTexture`.
    #[default]
    Occlusion,
    /// The red channel of a copy of each baked material's metallic-roughness image (PNG),
    /// used as its `metallicRoughnessTexture` and `occlusionTexture`.
    Orm,
}

/// Given a metallic-roughness PNG, the same image with the AO in its red channel.
pub type PackIntoRed<'a> = dyn Fn(&[u8]) -> Result<Vec<u8>, String> + 'a;

/// The baked AO for [`super::encode_preserving_with`]: its maps and where they go.
#[derive(Clone, Copy)]
pub struct Occlusion<'a> {
    /// One map over every baked material, or one per texture set.
    pub maps: &'a [OcclusionMap<'a>],
    pub into: AoInto,
    /// The new UV atlas of the primitives that [`GltfSource::lay_out`] laid out, if any.
    pub atlas: Option<NewAtlas<'a>>,
}

/// The new UV atlas of the laid-out primitives ([`GltfSource::lay_out`]) and its map: the
/// writer adds the layout to each such primitive as a new `TEXCOORD_n` (the first free `n`;
/// a vertex on a chart seam is copied, as one `TEXCOORD_n` per vertex needs) and gives it a
/// material whose `occlusionTexture` reads the map: its own material where no other
/// primitive uses it, else a copy of it (a new material, glTF's default plus the AO, where it
/// has none).
#[derive(Clone, Copy)]
pub struct NewAtlas<'a> {
    /// The mesh loaded with the source, with the corner UVs [`GltfSource::lay_out`] gave it.
    pub mesh: &'a Mesh,
    /// Which of the maps is baked over the new atlas.
    pub map: usize,
}

/// One baked AO map and the materials that read it.
#[derive(Clone, Copy)]
pub struct OcclusionMap<'a> {
    /// The ORM packing: given a metallic-roughness PNG, the same image with the AO in its red
    /// channel (the texture layer's `Texture::pack_into_red`; passed in so that writing glTF
    /// does not depend on the texture baker above it).
    pub pack_into_red: &'a PackIntoRed<'a>,
    /// Its PNG (e.g. `Texture::encode_png`).
    pub png: &'a [u8],
    /// The wrap modes the bake followed (S, T).
    pub wrap: [Wrap; 2],
    /// The materials (indices into the input's `materials`) that read it; `None`: every baked
    /// material (one map over the whole asset).
    pub materials: Option<&'a [usize]>,
    /// The name of its image in the output (e.g. `<material>_ao`); `None` leaves it unnamed.
    pub name: Option<&'a str>,
}

impl OcclusionMap<'_> {
    fn reads(&self, material: usize) -> bool {
        self.materials.is_none_or(|m| m.contains(&material))
    }
}

/// The output's material, texture, sampler and image lists being built.
pub(super) struct Parts<'p> {
    pub(super) materials: &'p mut Option<Value>,
    pub(super) textures: &'p mut Option<Value>,
    pub(super) samplers: &'p mut Option<Value>,
    pub(super) images: &'p mut Vec<Value>,
}

const LINEAR: u32 = 9729;
const LINEAR_MIPMAP_LINEAR: u32 = 9987;

/// A copy of item `k` of the document's list (`what` names it in the error).
fn item(list: &Option<Value>, k: usize, what: &str) -> Result<Value, String> {
    list.as_ref()
        .and_then(|v| v.get(k))
        .cloned()
        .ok_or(format!("{what} {k} does not exist"))
}

fn push(list: &mut Option<Value>, v: Value) -> usize {
    let items = list.get_or_insert_with(|| Value::Array(Vec::new()));
    if !items.is_array() {
        *items = Value::Array(Vec::new());
    }
    let items = items.as_array_mut().expect("made an array just above");
    items.push(v);
    items.len() - 1
}

/// An image of `bytes` (PNG) in the output: a buffer view in `.glb`, a `data:` URI in
/// `.gltf`; returns its index.
fn add_image(
    parts: &mut Parts<'_>,
    b: &mut Builder,
    bytes: &[u8],
    container: Container,
    name: Option<&str>,
) -> usize {
    let mut image = match container {
        Container::Glb => json!({"bufferView": b.view(bytes, None), "mimeType": "image/png"}),
        Container::Embedded => {
            json!({"uri": format!("data:image/png;base64,{}", BASE64.encode(bytes))})
        }
    };
    if let Some(name) = name {
        image["name"] = json!(name);
    }
    parts.images.push(image);
    parts.images.len() - 1
}

/// The bytes of output image `i` (already put into the output by the preserving writer).
fn image_bytes(parts: &Parts<'_>, b: &Builder, i: usize) -> Result<Vec<u8>, String> {
    let image = parts
        .images
        .get(i)
        .ok_or(format!("image {i} does not exist"))?;
    if let Some(v) = index(image, "bufferView") {
        let view = b.views.get(v).ok_or(format!("image {i}'s bufferView"))?;
        let (o, l) = (index(view, "byteOffset"), index(view, "byteLength"));
        return o
            .zip(l)
            .and_then(|(o, l)| b.bin.get(o..o + l))
            .map(<[u8]>::to_vec)
            .ok_or(format!("image {i}'s bytes"));
    }
    let uri = image.get("uri").and_then(Value::as_str).unwrap_or_default();
    let data = uri
        .split_once(";base64,")
        .map(|(_, d)| d)
        .unwrap_or_default();
    BASE64
        .decode(data)
        .map_err(|_| format!("image {i} has no readable bytes"))
}

fn transform_json(t: &UvTransform) -> Value {
    json!({"offset": t.offset, "rotation": t.rotation, "scale": t.scale})
}

/// Where a baked material's AO is sampled: the UV set and the transform the bake used.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct BakedSpace {
    tex_coord: usize,
    transform: UvTransform,
}

/// The materials of the baked primitives of `source` with the texture space the bake used for
/// each, and how many primitive instances have no material.
fn baked_materials(source: &GltfSource) -> (HashMap<usize, BakedSpace>, usize) {
    let mut baked: HashMap<usize, BakedSpace> = HashMap::new();
    let mut without = 0usize;
    for k in 0..source.instances.len() {
        if source.is_laid_out(k) {
            continue; // their AO goes through `atlas_materials`
        }
        match source.instance_material(k) {
            Some(m) => {
                let space = source.texture_spaces.get(k).copied().flatten();
                baked.insert(
                    m,
                    space.map_or_else(BakedSpace::default, |s| BakedSpace {
                        tex_coord: s.tex_coord,
                        transform: s.transform,
                    }),
                );
            }
            None => without += 1,
        }
    }
    (baked, without)
}

/// The metallic-roughness texture of `material` (index `m`) that `--ao-into orm` packs the AO
/// into, checked to be sampled in the texture space the AO was baked in (`baked`: UV set and
/// transform); `None` when it has none.
fn orm_source(material: &Value, m: usize, baked: BakedSpace) -> Result<Option<usize>, String> {
    let mr = material.pointer("/pbrMetallicRoughness/metallicRoughnessTexture");
    let Some(t) = mr.and_then(|i| index(i, "index")) else {
        return Ok(None);
    };
    let mr_transform = mr.map_or_else(UvTransform::default, reference_transform);
    let tex_coord = mr.map_or(0, reference_tex_coord);
    if mr_transform != baked.transform || tex_coord != baked.tex_coord {
        return Err(format!(
            "--ao-into orm: material {m}'s metallicRoughnessTexture is sampled in another \
             texture space (transform or texCoord) than the AO is baked in (use --ao-into \
             occlusion)"
        ));
    }
    Ok(Some(t))
}

/// Whether image `i` of the input is a PNG, by its bytes where the source has them (an
/// external file, a buffer view), else by its declared media type; `None` when unknown.
fn source_image_is_png(source: &GltfSource, i: usize) -> Option<bool> {
    let image = array(&source.document, "images").get(i)?;
    if let Some(Some(bytes)) = source.image_files.get(i) {
        return Some(bytes.starts_with(super::PNG_SIGNATURE));
    }
    if let Some(v) = index(image, "bufferView") {
        let view = array(&source.document, "bufferViews").get(v)?;
        let buffer = source.buffers.get(index(view, "buffer")?)?.as_deref()?;
        let offset = index(view, "byteOffset").unwrap_or(0);
        return Some(buffer.get(offset..)?.starts_with(super::PNG_SIGNATURE));
    }
    let media = image.get("mimeType").and_then(Value::as_str).or_else(|| {
        let uri = image.get("uri")?.as_str()?;
        let rest = uri.strip_prefix("data:")?;
        rest.split([';', ',']).next()
    })?;
    Some(media.eq_ignore_ascii_case("image/png"))
}

/// Checks, before anything is baked, what would make the preserving writer's occlusion step
/// refuse `source` with `into`:
/// under [`AoInto::Orm`], a baked material's metallic-roughness texture in another texture
/// space than the bake, or whose image is not a PNG (JPEG is not decoded). The messages name
/// the fix.
pub fn check(source: &GltfSource, into: AoInto) -> Result<(), String> {
    if into != AoInto::Orm {
        return Ok(());
    }
    let (baked, _) = baked_materials(source);
    let order: BTreeSet<usize> = baked.keys().copied().collect();
    let doc = &source.document;
    for m in order {
        let material = array(doc, "materials")
            .get(m)
            .ok_or(format!("material {m} does not exist"))?;
        let Some(t) = orm_source(material, m, baked[&m])? else {
            continue;
        };
        let texture = array(doc, "textures")
            .get(t)
            .ok_or(format!("texture {t} does not exist"))?;
        let image = index(texture, "source").ok_or(format!("texture {t} has no source image"))?;
        if source_image_is_png(source, image) == Some(false) {
            return Err(format!(
                "--ao-into orm: material {m}'s metallic-roughness image {image} is not a PNG \
                 (JPEG is not decoded, and the packed image would lose its quality): convert \
                 it to PNG, or use --ao-into occlusion"
            ));
        }
    }
    Ok(())
}

/// Puts the AO into the materials of the baked primitives of `source`; returns notes for
/// the user. Errors: `--ao-into orm` on a material whose metallic-roughness image is not a
/// PNG or lies in another texture space than the bake ([`check`] finds them before a bake).
///
/// `atlas` and `default` are what the primitives' copies were written with: the laid-out
/// primitives' materials ([`atlas_materials`]) and the material of those without one
/// ([`default_material`]).
pub(super) fn add(
    occlusion: &Occlusion<'_>,
    source: &GltfSource,
    parts: &mut Parts<'_>,
    b: &mut Builder,
    container: Container,
    (atlas_plan, default): (Option<&AtlasMaterials>, Option<(usize, usize)>),
) -> Result<Vec<String>, String> {
    let mut notes = Vec::new();
    // The baked materials, with their texture transform; instances without a material.
    let (baked, without) = baked_materials(source);
    if without > 0 && default.is_none() {
        notes.push(format!(
            "{without} primitive instances have no material to take an occlusionTexture; \
             their AO is in _AO only"
        ));
    }
    let order: BTreeSet<usize> = baked.keys().copied().collect();

    // Each map's gray texture, made when its first material needs it; each (map, texture)
    // pair's ORM copy.
    let mut gray_texture: Vec<Option<usize>> = vec![None; occlusion.maps.len()];
    let mut orm_of: HashMap<(usize, usize), usize> = HashMap::new();
    let mut replaced = Vec::new();
    for m in order {
        let atlas_map = occlusion.atlas.map(|a| a.map);
        let Some(k) =
            (0..occlusion.maps.len()).find(|&k| Some(k) != atlas_map && occlusion.maps[k].reads(m))
        else {
            continue;
        };
        let map = &occlusion.maps[k];
        let space = baked[&m];
        let transform = space.transform;
        let material = item(parts.materials, m, "material")?;
        let mr = match occlusion.into {
            AoInto::Orm => orm_source(&material, m, space)?,
            AoInto::Occlusion => None,
        };
        let texture = match (occlusion.into, mr) {
            (AoInto::Orm, Some(t)) => match orm_of.get(&(k, t)) {
                Some(&new) => new,
                None => {
                    let new = orm_texture(map, parts, b, container, t)
                        .map_err(|e| format!("--ao-into orm: material {m}: {e}"))?;
                    orm_of.insert((k, t), new);
                    new
                }
            },
            (AoInto::Orm, None) | (AoInto::Occlusion, _) => {
                if occlusion.into == AoInto::Orm {
                    notes.push(format!(
                        "material {m} has no metallicRoughnessTexture to pack the AO into; it \
                         gets a separate occlusionTexture"
                    ));
                }
                *gray_texture[k].get_or_insert_with(|| gray(map, parts, b, container))
            }
        };
        let mut info = json!({"index": texture, "texCoord": space.tex_coord});
        if !transform.is_identity() {
            info["extensions"] = json!({"KHR_texture_transform": transform_json(&transform)});
        }
        if material.get("occlusionTexture").is_some() {
            replaced.push(m.to_string());
        }
        let target = &mut parts.materials.as_mut().expect("material exists")[m];
        if let Some(strength) = material.pointer("/occlusionTexture/strength") {
            info["strength"] = strength.clone();
        }
        target["occlusionTexture"] = info;
        if occlusion.into == AoInto::Orm && orm_of.values().any(|&t| t == texture) {
            target["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"] = json!(texture);
        }
    }
    if let (Some(atlas), Some(plan)) = (occlusion.atlas, atlas_plan) {
        let texture = *gray_texture[atlas.map]
            .get_or_insert_with(|| gray(&occlusion.maps[atlas.map], parts, b, container));
        add_atlas(plan, texture, parts, &mut replaced, &mut notes)?;
    }
    if let Some((k, index)) = default {
        let texture =
            *gray_texture[k].get_or_insert_with(|| gray(&occlusion.maps[k], parts, b, container));
        let material = json!({"name": "obscura AO",
            "occlusionTexture": {"index": texture, "texCoord": 0}});
        let pushed = push(parts.materials, material);
        debug_assert_eq!(pushed, index);
        notes.push(format!(
            "{without} primitive instances without a material got one, \"obscura AO\" (glTF's \
             default material with the AO map on TEXCOORD_0)"
        ));
    }
    if !replaced.is_empty() {
        notes.push(format!(
            "the occlusionTexture of materials {} was replaced by the baked AO",
            replaced.join(", ")
        ));
    }
    Ok(notes)
}

/// A texture of `map`'s gray image, with a new sampler of its wrap modes; returns its index.
fn gray(
    map: &OcclusionMap<'_>,
    parts: &mut Parts<'_>,
    b: &mut Builder,
    container: Container,
) -> usize {
    let image = add_image(parts, b, map.png, container, map.name);
    let sampler = json!({
        "magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR,
        "wrapS": map.wrap[0].gltf_code(), "wrapT": map.wrap[1].gltf_code(),
    });
    let s = push(parts.samplers, sampler);
    push(parts.textures, json!({"sampler": s, "source": image}))
}

/// The first `TEXCOORD_n` that `primitive` does not have: the laid-out UVs' set.
pub(super) fn free_tex_coord(primitive: &Value) -> usize {
    let has = |n: usize| {
        primitive
            .pointer(&format!("/attributes/TEXCOORD_{n}"))
            .is_some()
    };
    (0..).find(|&n| !has(n)).unwrap_or_default()
}

/// The map that the baked primitives without a material read (those keeping their UVs: the
/// one map over everything, or the map of the set without materials) and the output index of
/// the material they get, appended after the input's and the new atlas's; `None` when no such
/// primitive or map exists.
pub(super) fn default_material(
    source: &GltfSource,
    occlusion: &Occlusion<'_>,
    atlas: Option<&AtlasMaterials>,
) -> Option<(usize, usize)> {
    let doc = &source.document;
    let without = (0..source.instances.len())
        .any(|k| !source.is_laid_out(k) && source.instance_material(k).is_none());
    if !without {
        return None;
    }
    let atlas_map = occlusion.atlas.map(|a| a.map);
    let map = (0..occlusion.maps.len()).find(|&k| {
        Some(k) != atlas_map && occlusion.maps[k].materials.is_none_or(<[usize]>::is_empty)
    })?;
    let added = atlas.map_or(0, |a| a.added.len());
    Some((map, array(doc, "materials").len() + added))
}

/// Which output material each laid-out primitive takes (see [`NewAtlas`]).
#[derive(Clone, Debug, Default)]
pub(super) struct AtlasMaterials {
    /// (input material, the primitive's new `TEXCOORD_n`) → output material.
    pub(super) of: HashMap<(Option<usize>, usize), usize>,
    /// Input materials that read the atlas's map in place, each with its `n`.
    in_place: Vec<(usize, usize)>,
    /// Materials appended after the input's, in order: a copy of an input material (`None`:
    /// a new one), each with its `n`.
    added: Vec<(Option<usize>, usize)>,
    /// Primitives (of the document's meshes) laid out.
    primitives: usize,
}

/// The output materials of the laid-out primitives of `source`: a material that only
/// laid-out primitives use, with one `n`, takes the map in place; any other (one that a
/// primitive keeping its own UVs uses, or a second `n`) is copied, and a primitive without a
/// material gets a new one.
pub(super) fn atlas_materials(source: &GltfSource) -> AtlasMaterials {
    let doc = &source.document;
    let count = array(doc, "materials").len();
    let mut laid: Vec<(usize, usize)> = Vec::new();
    for (k, i) in source.instances.iter().enumerate() {
        if source.is_laid_out(k) && !laid.contains(&(i.mesh, i.primitive)) {
            laid.push((i.mesh, i.primitive));
        }
    }
    let primitive = |m: usize, p: usize| {
        array(doc, "meshes")
            .get(m)
            .and_then(|d| array(d, "primitives").get(p))
    };
    let mut elsewhere = HashSet::new();
    for (m, def) in array(doc, "meshes").iter().enumerate() {
        for (p, prim) in array(def, "primitives").iter().enumerate() {
            if !laid.contains(&(m, p)) {
                elsewhere.extend(index(prim, "material"));
            }
        }
    }
    let mut plan = AtlasMaterials {
        primitives: laid.len(),
        ..AtlasMaterials::default()
    };
    for (m, p) in laid {
        let Some(prim) = primitive(m, p) else {
            continue;
        };
        let key = (index(prim, "material"), free_tex_coord(prim));
        if plan.of.contains_key(&key) {
            continue;
        }
        let out = match key.0 {
            Some(material)
                if !elsewhere.contains(&material)
                    && !plan.in_place.iter().any(|&(x, _)| x == material) =>
            {
                plan.in_place.push((material, key.1));
                material
            }
            _ => {
                plan.added.push(key);
                count + plan.added.len() - 1
            }
        };
        plan.of.insert(key, out);
    }
    plan
}

/// Points the materials of the laid-out primitives at the atlas's `texture` (see
/// [`atlas_materials`]): in place, in copies, or in new materials appended to the list.
fn add_atlas(
    plan: &AtlasMaterials,
    texture: usize,
    parts: &mut Parts<'_>,
    replaced: &mut Vec<String>,
    notes: &mut Vec<String>,
) -> Result<(), String> {
    let info = |material: &Value, n: usize| {
        let mut info = json!({"index": texture, "texCoord": n});
        if let Some(strength) = material.pointer("/occlusionTexture/strength") {
            info["strength"] = strength.clone();
        }
        info
    };
    for &(m, n) in &plan.in_place {
        let material = item(parts.materials, m, "material")?;
        if material.get("occlusionTexture").is_some() {
            replaced.push(m.to_string());
        }
        parts.materials.as_mut().expect("material exists")[m]["occlusionTexture"] =
            info(&material, n);
    }
    let mut copied = Vec::new();
    for &(m, n) in &plan.added {
        let mut material = match m {
            Some(m) => {
                copied.push(m.to_string());
                item(parts.materials, m, "material")?
            }
            None => json!({"name": "obscura AO"}),
        };
        material["occlusionTexture"] = info(&material, n);
        push(parts.materials, material);
    }
    notes.push(format!(
        "{} primitives got a new UV atlas, as a new TEXCOORD_n beside their own UVs, and its AO \
         map",
        plan.primitives
    ));
    if !copied.is_empty() {
        notes.push(format!(
            "materials {} are also used by primitives that keep their own UVs; the laid-out \
             primitives got copies of them that read the new map",
            copied.join(", ")
        ));
    }
    Ok(())
}

/// A texture whose image is a copy of texture `t`'s (PNG) with the AO in its red channel,
/// with `t`'s sampler; returns its index.
fn orm_texture(
    map: &OcclusionMap<'_>,
    parts: &mut Parts<'_>,
    b: &mut Builder,
    container: Container,
    t: usize,
) -> Result<usize, String> {
    let texture = item(parts.textures, t, "texture")?;
    let image = index(&texture, "source").ok_or(format!("texture {t} has no source image"))?;
    let bytes = image_bytes(parts, b, image)?;
    if !bytes.starts_with(super::PNG_SIGNATURE) {
        return Err(format!(
            "its metallic-roughness image {image} is not a PNG (JPEG is not decoded; convert \
             it to PNG, or use --ao-into occlusion)"
        ));
    }
    let packed = (map.pack_into_red)(&bytes).map_err(|e| format!("image {image}: {e}"))?;
    let new_image = add_image(parts, b, &packed, container, None);
    let mut copy = json!({"source": new_image});
    if let Some(s) = texture.get("sampler") {
        copy["sampler"] = s.clone();
    }
    Ok(push(parts.textures, copy))
}
