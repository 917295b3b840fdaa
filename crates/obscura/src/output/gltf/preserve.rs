//! A glTF input rebuilt around its per-vertex AO: its own scene, nodes, meshes (one copy per
//! node), materials, textures, images and vertex attributes, with `_AO` (and `COLOR_0`) added
//! to each triangle primitive instance.
//!
//! Implements, of the Khronos glTF 2.0 specification: the scene and node hierarchy (§3.5),
//! meshes and primitives with morph targets (§3.7.2), buffers, buffer views and accessors
//! (§3.6: every vertex element padded to 4 bytes, §3.6.2.4), images (§3.8.2), and the rules
//! for `extensionsUsed` and `extensionsRequired` (§3.12). The input's accessors are read
//! with the reader's accessor ranges (`mesh::gltf::accessors`); what comes out passes
//! [`validate()`].

use super::elements::{normalize_weights, refresh_bounds, unit_normals, Usage};
use super::occlusion::Occlusion;
use super::relaid::Copier as _;
use super::write::{package, pad, Builder, GENERATOR};
use super::{
    component_size, validate, Container, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, PNG_SIGNATURE,
};
use crate::mesh::gltf::accessors::{self, component_count, LayoutError};
use crate::mesh::gltf::buffers::has_prefix_ignore_case;
use crate::mesh::gltf::document::{array, as_index, index};
use crate::mesh::gltf::sparse::{self, Sparse};
use crate::mesh::gltf::{GltfSource, PrimitiveInstance};
use base64::engine::general_purpose::STANDARD as BASE64;
use base64::Engine as _;
use serde_json::{json, Map, Value};
use std::collections::HashMap;

/// A glTF input rebuilt with per-vertex AO (see [`encode_preserving`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Preserved {
    /// The file's bytes; they pass [`validate()`].
    pub bytes: Vec<u8>,
    /// What the user should know about what was changed or left out, one line each.
    pub notes: Vec<String>,
}

/// Rebuilds the glTF file that `source` describes with the AO of each triangle primitive
/// instance added, as `.glb` or `.gltf` (self-contained either way).
///
/// `values` are per vertex of the mesh the loader returned with `source` (its order: the
/// instances' vertices back to back). What is kept:
/// - every node with its index, name, transform (`matrix` or TRS), children and extras, and
///   the scenes and default scene as they are;
/// - meshes, one copy per node that uses one (a mesh used by `k` nodes is written `k` times,
///   since each instance has its own AO); meshes no node uses are left out. Each copy keeps
///   its name, `weights`, extras and primitives with their `mode`, `material`, morph
///   `targets`, indices and every attribute (the accessor data is copied element by element,
///   each vertex element padded to 4 bytes as glTF requires);
/// - materials, textures and samplers as they are; images with their bytes (from a buffer
///   view, a `data:` URI, or an external file the loader read) put into the output;
/// - `extensionsUsed` entries still used by what is copied.
///
/// Added to each triangle primitive instance the loader read: `_AO` (float accessibility,
/// NaN written as 1 = open) and `COLOR_0` (gray, as [`encode`](super::encode) writes it) unless the
/// primitive has a `COLOR_0` already (a note says so); an existing `_AO` is replaced.
/// Points and lines are copied without AO.
///
/// Passed through: cameras (and nodes' `camera`), skins (with their inverse bind matrices;
/// nodes keep `skin`; the AO is baked in the bind pose, as the loader reads it), animations
/// (their sampler data copied; channels target the same node indices) and morph targets.
/// Extensions of the document, nodes, meshes, primitives and images are kept where nothing in
/// them points into renumbered data, the others left out with a note (see
/// `output/gltf/extensions.rs`); those still used stay in `extensionsUsed` and
/// `extensionsRequired`.
///
/// Errors (the caller falls back to [`encode`](super::encode)): a file that requires an extension
/// the writer does not keep, a file without nodes, invalid sparse accessors, buffers or images
/// that cannot be read, data out of range, values of the wrong length, or a result that fails
/// [`validate()`] (the message lists the first problems).
pub fn encode_preserving(
    source: &GltfSource,
    values: &[f32],
    container: Container,
) -> Result<Preserved, String> {
    encode_preserving_with(source, values, container, None)
}

/// [`encode_preserving`], and with `occlusion` the baked AO texture put into the materials of
/// the baked primitives (see [`Occlusion`]); `COLOR_0` is then not added (the AO would be
/// applied twice).
pub fn encode_preserving_with(
    source: &GltfSource,
    values: &[f32],
    container: Container,
    occlusion: Option<&Occlusion<'_>>,
) -> Result<Preserved, String> {
    let doc = &source.document;
    // The new materials (of the laid-out primitives, of those without one), planned once: the
    // primitives' copies name them, and the occlusion step adds them.
    let atlas = occlusion
        .and_then(|o| o.atlas)
        .map(|a| super::relaid::AtlasPlan::new(source, a.mesh));
    let atlas_materials = atlas.as_ref().map(super::relaid::AtlasPlan::materials);
    let default =
        occlusion.and_then(|o| super::occlusion::default_material(source, o, atlas_materials));
    let baked = Baked {
        by_node: instances_by_node(source, values)?,
        values,
        color: occlusion.is_none(),
        default_material: default.map(|(_, m)| m),
        atlas,
    };
    let mut w = Rebuild {
        source,
        b: Builder::default(),
        copied: HashMap::new(),
        weight_sets: HashMap::new(),
        fixed_normals: 0,
        fixed_weights: 0,
        notes: Vec::new(),
        dropped_extensions: Default::default(),
    };
    let scene = w.scene(&baked)?;
    w.note_repairs(scene.color_kept);
    let images = array(doc, "images")
        .iter()
        .enumerate()
        .map(|(i, image)| w.image(i, image, container))
        .collect::<Result<Vec<_>, String>>()?;
    let skins = array(doc, "skins")
        .iter()
        .map(|skin| w.with_accessors(skin, &["inverseBindMatrices"]))
        .collect::<Result<Vec<_>, String>>()?;
    let animations = w.animations()?;
    let extensions = super::extensions::kept(doc, &mut w.dropped_extensions);
    let mut parts = Rebuilt {
        extensions,
        scene,
        skins,
        animations,
        materials: doc.get("materials").cloned(),
        textures: doc.get("textures").cloned(),
        samplers: doc.get("samplers").cloned(),
        images,
    };
    if let Some(occlusion) = occlusion {
        let added = super::occlusion::add(
            occlusion,
            source,
            &mut super::occlusion::Parts {
                materials: &mut parts.materials,
                textures: &mut parts.textures,
                samplers: &mut parts.samplers,
                images: &mut parts.images,
            },
            &mut w.b,
            container,
            (
                baked
                    .atlas
                    .as_ref()
                    .map(super::relaid::AtlasPlan::materials),
                default,
            ),
        )?;
        w.notes.extend(added);
    }
    if !w.dropped_extensions.is_empty() {
        let names: Vec<&str> = w.dropped_extensions.iter().map(String::as_str).collect();
        w.notes.push(format!(
            "not preserved: the extensions {} (they point into data the rebuilt file \
             renumbers)",
            names.join(", ")
        ));
    }
    pad(&mut w.b.bin, 0);
    let bytes = assemble(doc, parts, w.b, container)?;
    #[cfg(any(test, feature = "testing", debug_assertions))]
    super::sink::record(&bytes, container);
    Ok(Preserved {
        bytes,
        notes: w.notes,
    })
}

/// The primitive instances the loader read, by (node, primitive in the node's mesh), once
/// the source is found preservable and `values` has one value per instance vertex.
fn instances_by_node<'s>(source: &'s GltfSource, values: &[f32]) -> Result<ByNode<'s>, String> {
    check_preservable(source)?;
    let total: usize = source.instances.iter().map(|i| i.vertex_count).sum();
    if total != values.len() {
        return Err(format!(
            "{} AO values for {total} vertices of primitive instances",
            values.len()
        ));
    }
    let mut by_node: ByNode<'s> = HashMap::new();
    for (k, instance) in source.instances.iter().enumerate() {
        let node = instance
            .node
            .ok_or("the input has no nodes (its meshes were read as they stand)")?;
        by_node.insert((node, instance.primitive), (k, instance));
    }
    Ok(by_node)
}

/// The AO to add, and where: what each node's mesh copy is rebuilt with.
/// The primitive instances (their index and themselves), by (node, primitive).
type ByNode<'s> = HashMap<(usize, usize), (usize, &'s PrimitiveInstance)>;

struct Baked<'s> {
    /// The primitive instances, by (node, primitive).
    by_node: ByNode<'s>,
    /// The AO values, the instances' vertices back to back.
    values: &'s [f32],
    /// Whether `COLOR_0` is added (no occlusion texture is).
    color: bool,
    /// The laid-out primitives' new atlas, when there is one.
    atlas: Option<super::relaid::AtlasPlan<'s>>,
    /// The material that the baked primitives without one get (its output index), if any.
    default_material: Option<usize>,
}

/// The rebuilt nodes and their mesh copies.
struct Scene {
    /// Every node, in its order.
    nodes: Vec<Value>,
    /// One mesh copy per node with a mesh, in node order.
    meshes: Vec<Value>,
    /// Primitive instances whose own `COLOR_0` was kept.
    color_kept: usize,
}

/// Every part of the output document but the buffer data, ready to be assembled.
struct Rebuilt {
    /// The document's extensions that are kept.
    extensions: Option<Value>,
    /// The nodes and meshes.
    scene: Scene,
    /// The skins, their accessors copied.
    skins: Vec<Value>,
    /// The animations, their samplers' accessors copied.
    animations: Vec<Value>,
    /// The materials, textures and samplers (as they are, or with the occlusion texture).
    materials: Option<Value>,
    /// The textures, likewise.
    textures: Option<Value>,
    /// The samplers, likewise.
    samplers: Option<Value>,
    /// The images, their bytes in the output.
    images: Vec<Value>,
}

/// The output file: the document around `parts` (with the `extensionsUsed` and
/// `extensionsRequired` still used) and the buffer of `b`, packaged; a result that fails
/// [`validate()`] is an error listing the first problems.
fn assemble(
    doc: &Value,
    parts: Rebuilt,
    b: Builder,
    container: Container,
) -> Result<Vec<u8>, String> {
    let mut out = Map::new();
    let mut asset = json!({"version": "2.0", "generator": GENERATOR});
    if let Some(c) = doc.pointer("/asset/copyright") {
        asset["copyright"] = c.clone();
    }
    out.insert("asset".into(), asset);
    for key in ["scene", "scenes", "cameras"] {
        if let Some(v) = doc.get(key) {
            out.insert(key.into(), v.clone());
        }
    }
    for (key, v) in [
        ("materials", parts.materials),
        ("textures", parts.textures),
        ("samplers", parts.samplers),
    ] {
        if let Some(v) = v {
            out.insert(key.into(), v);
        }
    }
    if !parts.skins.is_empty() {
        out.insert("skins".into(), Value::Array(parts.skins));
    }
    if !parts.animations.is_empty() {
        out.insert("animations".into(), Value::Array(parts.animations));
    }
    out.insert("nodes".into(), Value::Array(parts.scene.nodes));
    out.insert("meshes".into(), Value::Array(parts.scene.meshes));
    if !parts.images.is_empty() {
        out.insert("images".into(), Value::Array(parts.images));
    }
    if let Some(e) = parts.extensions {
        out.insert("extensions".into(), e);
    }
    extension_lists(doc, &mut out);
    let buffer = b.buffer(container);
    out.insert("accessors".into(), Value::Array(b.accessors));
    out.insert("bufferViews".into(), Value::Array(b.views));
    out.insert("buffers".into(), json!([buffer]));
    let bytes = package(&Value::Object(out), b.bin, container).map_err(|e| e.to_string())?;
    if let Err(errors) = validate(&bytes) {
        let first: Vec<&str> = errors.iter().take(3).map(String::as_str).collect();
        return Err(format!(
            "the rebuilt file would not be valid glTF ({} problems: {})",
            errors.len(),
            first.join("; ")
        ));
    }
    Ok(bytes)
}

/// Adds to `out` the input's `extensionsUsed` and `extensionsRequired`, each keeping only
/// the extensions still used (by what is in `out`, and `KHR_mesh_quantization` where the
/// input used it), in their order.
fn extension_lists(doc: &Value, out: &mut Map<String, Value>) {
    let mut used = std::collections::BTreeSet::new();
    for v in out.values() {
        extension_names(v, &mut used);
    }
    if let Some(e) = out.get("extensions").and_then(Value::as_object) {
        used.extend(e.keys().cloned());
    }
    let quantized = array(doc, "extensionsUsed")
        .iter()
        .any(|e| e.as_str() == Some("KHR_mesh_quantization"));
    if quantized {
        used.insert("KHR_mesh_quantization".to_string());
    }
    for key in ["extensionsUsed", "extensionsRequired"] {
        let kept: Vec<&Value> = array(doc, key)
            .iter()
            .filter(|e| e.as_str().is_some_and(|e| used.contains(e)))
            .collect();
        if !kept.is_empty() {
            out.insert(key.into(), json!(kept));
        }
    }
}

/// Every key of every `extensions` object inside `v`.
fn extension_names(v: &Value, out: &mut std::collections::BTreeSet<String>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                if k == "extensions" {
                    if let Some(e) = child.as_object() {
                        out.extend(e.keys().cloned());
                    }
                }
                extension_names(child, out);
            }
        }
        Value::Array(items) => items.iter().for_each(|c| extension_names(c, out)),
        _ => {}
    }
}

/// Checks, before anything is baked, what makes [`encode_preserving`] refuse `source` whatever
/// the values: a required extension whose data cannot be kept (any but
/// `KHR_mesh_quantization` and `KHR_texture_transform`, which are copied as they are), or a
/// file without nodes.
pub fn check_preservable(source: &GltfSource) -> Result<(), String> {
    // Any other required extension may change what the copy means.
    if let Some(e) = array(&source.document, "extensionsRequired")
        .iter()
        .find(|e| {
            e.as_str()
                .is_none_or(|e| !super::extensions::may_require(e))
        })
    {
        return Err(format!("the input requires the glTF extension {e}"));
    }
    if source.instances.iter().any(|i| i.node.is_none()) {
        return Err("the input has no nodes (its meshes were read as they stand)".into());
    }
    Ok(())
}

struct Rebuild<'s> {
    source: &'s GltfSource,
    b: Builder,
    /// Input accessor (and use) → output accessor, so shared data is written once.
    copied: HashMap<(usize, Usage), usize>,
    /// A primitive's `WEIGHTS_n` input accessors (in set order) → their output accessors.
    weight_sets: HashMap<Vec<usize>, Vec<usize>>,
    /// Normals rescaled to unit length, and vertices whose weights were renormalized.
    fixed_normals: usize,
    fixed_weights: usize,
    notes: Vec<String>,
    /// Extensions left out (see `extensions`).
    dropped_extensions: std::collections::BTreeSet<String>,
}

impl super::relaid::Copier for Rebuild<'_> {
    fn input_elements(&self, i: usize) -> Result<(Value, usize, Vec<u8>), String> {
        self.elements(i)
    }
    fn push(&mut self, a: Value, element: usize, bytes: &[u8], usage: Usage) -> usize {
        self.push_accessor(a, element, bytes, usage)
    }
    fn builder(&mut self) -> &mut Builder {
        &mut self.b
    }
    fn repaired(&mut self, normals: usize, weights: usize) {
        self.fixed_normals += normals;
        self.fixed_weights += weights;
    }
    fn dropped_extensions(&mut self) -> &mut std::collections::BTreeSet<String> {
        &mut self.dropped_extensions
    }
}

/// The bytes of file `k` of the input's `files` (buffers or images), or an error naming it as
/// `what` where it could not be read.
fn read(
    files: &[Option<Vec<u8>>],
    k: usize,
    what: impl FnOnce() -> String,
) -> Result<&[u8], String> {
    files
        .get(k)
        .and_then(Option::as_deref)
        .ok_or_else(|| format!("{} cannot be read", what()))
}

impl Rebuild<'_> {
    /// The bytes of buffer view `v` of the input, checked against its buffer.
    fn view_bytes(&self, v: usize) -> Result<(&[u8], &Value), String> {
        let view = array(&self.source.document, "bufferViews")
            .get(v)
            .ok_or(format!("bufferView {v} does not exist"))?;
        let b = index(view, "buffer").ok_or(format!("bufferView {v} has no buffer"))?;
        let data = read(&self.source.buffers, b, || format!("buffer {b}"))?;
        let offset = view.get("byteOffset").map_or(Some(0), Value::as_u64);
        let length = view.get("byteLength").and_then(Value::as_u64);
        let bytes = offset
            .zip(length)
            .and_then(|(o, l)| accessors::view_bytes(data, o, l))
            .ok_or(format!("bufferView {v} runs past buffer {b}"))?;
        Ok((bytes, view))
    }

    /// Copies input accessor `i` into the output, tightly packed (vertex elements padded to
    /// a multiple of 4 bytes); returns its output index.
    fn accessor(&mut self, i: usize, usage: Usage) -> Result<usize, String> {
        if let Some(&out) = self.copied.get(&(i, usage)) {
            return Ok(out);
        }
        let (a, element, bytes) = self.elements(i)?;
        let index = self.push_accessor(a, element, &bytes, usage);
        self.copied.insert((i, usage), index);
        Ok(index)
    }

    /// Input accessor `i` (its JSON, without `sparse`), the size of one of its elements, and
    /// its elements back to back: one without a bufferView as its zeros, a sparse one made
    /// dense (its base with its substitutions applied), so that the copy reads the same values.
    /// The loader's [`sparse::dense`] makes them so (glTF 2.0 §3.6.2.3).
    fn elements(&self, i: usize) -> Result<(Value, usize, Vec<u8>), String> {
        let a = array(&self.source.document, "accessors")
            .get(i)
            .ok_or(format!("accessor {i} does not exist"))?;
        let ct = a.get("componentType").and_then(Value::as_u64).unwrap_or(0);
        let kind = a.get("type").and_then(Value::as_str).unwrap_or_default();
        let (Some(size), Some(components)) = (component_size(ct), component_count(kind)) else {
            return Err(format!("accessor {i} has an invalid componentType or type"));
        };
        let element = size * components;
        let count = index(a, "count").ok_or(format!("accessor {i} has no count"))?;
        let sparse = a
            .get("sparse")
            .map(|s| Sparse::parse(s, count as u64))
            .transpose()
            .map_err(|e| e.message(i))?;
        let base = match index(a, "bufferView") {
            Some(v) => Some(self.base_elements(i, a, v, element, count)?),
            None => None,
        };
        let arrays = match &sparse {
            Some(s) => {
                let (indices, _) = self.view_bytes(s.indices_view)?;
                let (values, _) = self.view_bytes(s.values_view)?;
                Some(
                    s.parts(element, indices, values)
                        .map_err(|e| e.message(i))?,
                )
            }
            None => None,
        };
        let substitutions = sparse
            .as_ref()
            .zip(arrays)
            .map(|(s, (indices, values))| (s, indices, values));
        let base = base.as_ref().map(|e| move |k| e.element(k));
        let bytes =
            sparse::dense(count as u64, element, base, substitutions).map_err(|e| e.message(i))?;
        let mut out = a.clone();
        if let Some(map) = out.as_object_mut() {
            map.remove("sparse");
        }
        Ok((out, element, bytes))
    }

    /// The `count` elements (`element` bytes each) of accessor `i` (JSON `a`) in bufferView
    /// `v`, checked against the view.
    fn base_elements(
        &self,
        i: usize,
        a: &Value,
        v: usize,
        element: usize,
        count: usize,
    ) -> Result<accessors::Elements<'_>, String> {
        let offset = a
            .get("byteOffset")
            .map_or(Some(0), Value::as_u64)
            .ok_or(format!("accessor {i} has an invalid byteOffset"))?;
        let (data, view) = self.view_bytes(v)?;
        let invalid_stride = || format!("bufferView {v} has an invalid byteStride");
        let stride = view
            .get("byteStride")
            .map_or(Some(element as u64), Value::as_u64)
            .ok_or_else(invalid_stride)?;
        accessors::elements(data, offset, count as u64, element, Some(stride)).map_err(
            |e| match e {
                LayoutError::StrideTooSmall(_) => invalid_stride(),
                LayoutError::PastView { .. } => format!("accessor {i} runs past bufferView {v}"),
            },
        )
    }

    /// Appends accessor `a` (an input accessor's JSON) with the elements `bytes` (`element`
    /// bytes each, back to back) in a buffer view of its own; returns its output index.
    fn push_accessor(&mut self, a: Value, element: usize, bytes: &[u8], usage: Usage) -> usize {
        let padded = match usage {
            Usage::Vertex | Usage::Normal => element.next_multiple_of(4),
            Usage::Index | Usage::Other => element,
        };
        let bytes = if padded == element {
            bytes.to_vec()
        } else {
            let mut out = Vec::with_capacity(bytes.len() / element.max(1) * padded);
            for e in bytes.chunks_exact(element) {
                out.extend_from_slice(e);
                out.resize(out.len() + padded - element, 0);
            }
            out
        };
        let target = match usage {
            Usage::Vertex | Usage::Normal => Some(ARRAY_BUFFER),
            Usage::Index => Some(ELEMENT_ARRAY_BUFFER),
            Usage::Other => None,
        };
        let new_view = self.b.view(&bytes, target);
        if padded != element {
            self.b.views[new_view]["byteStride"] = json!(padded);
        }
        let mut out = a;
        if let Some(map) = out.as_object_mut() {
            map.remove("byteOffset");
            map.remove("extensions");
            map.insert("bufferView".into(), json!(new_view));
        }
        self.b.accessors.push(out);
        self.b.accessors.len() - 1
    }

    /// A `NORMAL` accessor's copy (see [`Rebuild::accessor`]), its float normals that are not
    /// of unit length (off by more than [`UNIT_TOLERANCE`]) rescaled to unit length and its
    /// `min`/`max` recomputed where it has them. Normals within the tolerance, zero or
    /// non-finite ones, and integer (quantized) normals are copied as they are, so an
    /// accessor that was valid comes out bit for bit.
    fn normal_accessor(&mut self, i: usize) -> Result<usize, String> {
        if let Some(&out) = self.copied.get(&(i, Usage::Normal)) {
            return Ok(out);
        }
        let (mut a, element, mut bytes) = self.elements(i)?;
        let float_vec3 = a.get("componentType").and_then(Value::as_u64) == Some(5126)
            && a.get("type").and_then(Value::as_str) == Some("VEC3");
        let fixed = if float_vec3 {
            unit_normals(&mut bytes)
        } else {
            0
        };
        if fixed == 0 {
            let out = self.accessor(i, Usage::Vertex)?;
            self.copied.insert((i, Usage::Normal), out);
            return Ok(out);
        }
        self.fixed_normals += fixed;
        refresh_bounds(&mut a, &bytes, 3);
        let out = self.push_accessor(a, element, &bytes, Usage::Vertex);
        self.copied.insert((i, Usage::Normal), out);
        Ok(out)
    }

    /// The copies of a primitive's `WEIGHTS_n` accessors `sets` (in set order), the float
    /// weights of each vertex whose sum is not 1 (as the Khronos validator sums them, see
    /// [`weights_normalized`]) divided by their sum, `min`/`max` recomputed where present.
    /// Vertices whose weights already sum to 1 are copied as they are, and so is everything
    /// when one set is not float `VEC4` or a vertex needs no change.
    fn weight_accessors(&mut self, sets: &[usize]) -> Result<Vec<usize>, String> {
        if let Some(out) = self.weight_sets.get(sets) {
            return Ok(out.clone());
        }
        let mut copies = Vec::with_capacity(sets.len());
        for &i in sets {
            copies.push(self.elements(i)?);
        }
        let float_vec4 = copies.iter().all(|(a, _, _)| {
            a.get("componentType").and_then(Value::as_u64) == Some(5126)
                && a.get("type").and_then(Value::as_str) == Some("VEC4")
        });
        let count = copies
            .iter()
            .map(|(_, _, b)| b.len() / 16)
            .min()
            .unwrap_or(0);
        let same_count = copies.iter().all(|(_, _, b)| b.len() == count * 16);
        let mut fixed = 0;
        if float_vec4 && same_count {
            let mut sets_bytes: Vec<&mut Vec<u8>> = copies.iter_mut().map(|(_, _, b)| b).collect();
            fixed = normalize_weights(&mut sets_bytes, count);
        }
        let out = if fixed == 0 {
            sets.iter()
                .map(|&i| self.accessor(i, Usage::Vertex))
                .collect::<Result<Vec<_>, String>>()?
        } else {
            self.fixed_weights += fixed;
            copies
                .into_iter()
                .map(|(mut a, element, bytes)| {
                    refresh_bounds(&mut a, &bytes, 4);
                    self.push_accessor(a, element, &bytes, Usage::Vertex)
                })
                .collect()
        };
        self.weight_sets.insert(sets.to_vec(), out.clone());
        Ok(out)
    }

    /// Every node of the input, with what it keeps (name, transform, children, extras,
    /// camera, skin) and, where it has a mesh, its own copy of the mesh with `baked`'s AO.
    fn scene(&mut self, baked: &Baked<'_>) -> Result<Scene, String> {
        let source = self.source;
        let doc = &source.document;
        let mut scene = Scene {
            nodes: Vec::new(),
            meshes: Vec::new(),
            color_kept: 0,
        };
        for (n, node) in array(doc, "nodes").iter().enumerate() {
            let mut out = Map::new();
            for key in [
                "name",
                "children",
                "matrix",
                "translation",
                "rotation",
                "scale",
                "weights",
                "extras",
                "camera",
                "skin",
            ] {
                if let Some(v) = node.get(key) {
                    out.insert(key.into(), v.clone());
                }
            }
            super::extensions::copy_kept(node, &mut out, &mut self.dropped_extensions);
            if let Some(m) = node.get("mesh") {
                let def = m
                    .as_u64()
                    .and_then(|m| array(doc, "meshes").get(m as usize))
                    .ok_or(format!("node {n}: mesh {m} does not exist"))?;
                let (mesh, kept) = self.mesh(n, def, baked)?;
                scene.color_kept += kept;
                out.insert("mesh".into(), json!(scene.meshes.len()));
                scene.meshes.push(mesh);
            }
            scene.nodes.push(Value::Object(out));
        }
        Ok(scene)
    }

    /// Node `n`'s copy of mesh `def` (its name, weights, extras and primitives, with the AO
    /// of the node's instances); also how many primitives kept a `COLOR_0` of their own.
    fn mesh(&mut self, n: usize, def: &Value, baked: &Baked<'_>) -> Result<(Value, usize), String> {
        let mut mesh = Map::new();
        for key in ["name", "weights", "extras"] {
            if let Some(v) = def.get(key) {
                mesh.insert(key.into(), v.clone());
            }
        }
        super::extensions::copy_kept(def, &mut mesh, &mut self.dropped_extensions);
        mesh.entry("extras").or_insert_with(|| {
            json!({"obscura": "_AO (and COLOR_0 when obscura added it) = ambient occlusion as accessibility, 1 = open"})
        });
        let mut color_kept = 0;
        let mut primitives = Vec::new();
        for (p, primitive) in array(def, "primitives").iter().enumerate() {
            let instance = baked.by_node.get(&(n, p)).copied();
            let (primitive, kept) = match (instance, &baked.atlas) {
                (Some((k, instance)), Some(atlas)) if self.source.is_laid_out(k) => {
                    let ao = (baked.values, baked.color);
                    self.relaid_primitive(primitive, k, instance, atlas, ao)?
                }
                _ => {
                    let (mut copy, kept) = self.primitive(
                        primitive,
                        instance.map(|(_, i)| i),
                        baked.values,
                        baked.color,
                    )?;
                    if let (Some(m), Some(_), None) =
                        (baked.default_material, instance, primitive.get("material"))
                    {
                        copy["material"] = json!(m);
                    }
                    (copy, kept)
                }
            };
            color_kept += usize::from(kept);
            primitives.push(primitive);
        }
        mesh.insert("primitives".into(), Value::Array(primitives));
        Ok((Value::Object(mesh), color_kept))
    }

    /// The notes on what the copy repaired (normals rescaled, skin weights renormalized) and
    /// on the `color_kept` instances whose own `COLOR_0` was kept.
    fn note_repairs(&mut self, color_kept: usize) {
        if self.fixed_normals > 0 {
            self.notes.push(format!(
                "{} normals that were not of unit length were rescaled to unit length, as glTF \
                 requires",
                self.fixed_normals
            ));
        }
        if self.fixed_weights > 0 {
            self.notes.push(format!(
                "the skin weights of {} vertices did not sum to 1 and were divided by their sum, \
                 as glTF requires",
                self.fixed_weights
            ));
        }
        if color_kept > 0 {
            self.notes.push(format!(
                "{color_kept} primitive instances have a COLOR_0 of their own, kept as it is; \
                 their AO is in _AO only"
            ));
        }
    }

    /// The input's animations, each with its samplers' accessors copied.
    fn animations(&mut self) -> Result<Vec<Value>, String> {
        let source = self.source;
        array(&source.document, "animations")
            .iter()
            .map(|animation| {
                let mut copy = animation.clone();
                let samplers = array(animation, "samplers")
                    .iter()
                    .map(|s| self.with_accessors(s, &["input", "output"]))
                    .collect::<Result<Vec<_>, String>>()?;
                if !samplers.is_empty() {
                    copy["samplers"] = Value::Array(samplers);
                }
                Ok(copy)
            })
            .collect()
    }

    /// A copy of `v` (a skin, an animation sampler) with its accessors `keys` copied.
    fn with_accessors(&mut self, v: &Value, keys: &[&str]) -> Result<Value, String> {
        let mut copy = v.clone();
        for key in keys {
            if let Some(a) = v.get(*key) {
                let a = as_index(a).ok_or(format!("{key} is not an index"))?;
                copy[*key] = json!(self.accessor(a, Usage::Other)?);
            }
        }
        Ok(copy)
    }

    /// A primitive's copy, with the AO of `instance` added (`COLOR_0` too when `color` and the
    /// primitive has none); also whether an existing `COLOR_0` was kept.
    fn primitive(
        &mut self,
        primitive: &Value,
        instance: Option<&PrimitiveInstance>,
        values: &[f32],
        color: bool,
    ) -> Result<(Value, bool), String> {
        let mut out = Map::new();
        for key in ["mode", "material", "extras"] {
            if let Some(v) = primitive.get(key) {
                out.insert(key.into(), v.clone());
            }
        }
        super::extensions::copy_kept(primitive, &mut out, &mut self.dropped_extensions);
        let mut attributes = Map::new();
        let input = primitive.get("attributes").and_then(Value::as_object);
        // WEIGHTS_n are renormalized together: the sum over every set must be 1.
        let mut weights: Vec<(u32, &String, usize)> = Vec::new();
        for (name, a) in input.into_iter().flatten() {
            if name == "_AO" && instance.is_some() {
                continue; // replaced below
            }
            let i = as_index(a).ok_or(format!("attribute {name} is not an index"))?;
            if let Some(set) = name.strip_prefix("WEIGHTS_").and_then(|n| n.parse().ok()) {
                weights.push((set, name, i));
                continue;
            }
            let out = match name.as_str() {
                "NORMAL" => self.normal_accessor(i)?,
                _ => self.accessor(i, Usage::Vertex)?,
            };
            attributes.insert(name.clone(), json!(out));
        }
        weights.sort_unstable();
        let sets: Vec<usize> = weights.iter().map(|w| w.2).collect();
        for ((_, name, _), out) in weights.iter().zip(self.weight_accessors(&sets)?) {
            attributes.insert((*name).clone(), json!(out));
        }
        if let Some(targets) = primitive.get("targets").and_then(Value::as_array) {
            let mut copies = Vec::new();
            for target in targets {
                let mut copy = Map::new();
                for (name, a) in target.as_object().into_iter().flatten() {
                    let i = as_index(a).ok_or(format!("morph target {name} is not an index"))?;
                    copy.insert(name.clone(), json!(self.accessor(i, Usage::Vertex)?));
                }
                copies.push(Value::Object(copy));
            }
            out.insert("targets".into(), Value::Array(copies));
        }
        if let Some(i) = primitive.get("indices") {
            let i = as_index(i).ok_or("indices is not an index")?;
            out.insert("indices".into(), json!(self.accessor(i, Usage::Index)?));
        }
        let mut kept_color = false;
        if let Some(instance) = instance {
            let instance_values = values
                .get(instance.first_vertex..instance.first_vertex + instance.vertex_count)
                .ok_or("a primitive instance lies outside the AO values")?;
            kept_color = color && attributes.contains_key("COLOR_0");
            let add_color = color && !attributes.contains_key("COLOR_0");
            self.b
                .ao_attributes(instance_values, add_color, &mut attributes);
        }
        out.insert("attributes".into(), Value::Object(attributes));
        Ok((Value::Object(out), kept_color))
    }

    /// Image `i`'s copy, its bytes inside the output (a buffer view in `.glb`, a buffer view
    /// or `data:` URI in `.gltf`).
    fn image(&mut self, i: usize, image: &Value, container: Container) -> Result<Value, String> {
        let mut out = image.clone();
        let Some(map) = out.as_object_mut() else {
            return Err(format!("image {i} is not an object"));
        };
        map.remove("extensions");
        if let Some(e) = super::extensions::kept(image, &mut self.dropped_extensions) {
            map.insert("extensions".into(), e);
        }
        if let Some(v) = image.get("bufferView") {
            let v = as_index(v).ok_or(format!("image {i}: bufferView is not an index"))?;
            let bytes = self.view_bytes(v)?.0.to_vec();
            map.insert("bufferView".into(), json!(self.b.view(&bytes, None)));
            return Ok(out);
        }
        let uri = image
            .get("uri")
            .and_then(Value::as_str)
            .ok_or(format!("image {i} has neither uri nor bufferView"))?;
        if has_prefix_ignore_case(uri, "data:") {
            return Ok(out);
        }
        let bytes = read(&self.source.image_files, i, || {
            format!("image {i} ({uri:?})")
        })?;
        let mime = match image.get("mimeType").and_then(Value::as_str) {
            Some(m) => m.to_string(),
            None if bytes.starts_with(PNG_SIGNATURE) => "image/png".into(),
            None if bytes.starts_with(b"\xFF\xD8\xFF") => "image/jpeg".into(),
            None if bytes.starts_with(b"\xABKTX 20\xBB\r\n\x1A\n") => "image/ktx2".into(),
            None if bytes.starts_with(b"RIFF") && bytes.get(8..12) == Some(b"WEBP") => {
                "image/webp".into()
            }
            None => {
                return Err(format!(
                    "image {i} ({uri:?}) has no mimeType and is neither PNG, JPEG, KTX2 nor WebP"
                ))
            }
        };
        map.remove("uri");
        match container {
            Container::Glb => {
                let v = self.b.view(bytes, None);
                map.insert("bufferView".into(), json!(v));
                map.insert("mimeType".into(), json!(mime));
            }
            Container::Embedded => {
                map.insert(
                    "uri".into(),
                    json!(format!("data:{mime};base64,{}", BASE64.encode(bytes))),
                );
            }
        }
        Ok(out)
    }
}
