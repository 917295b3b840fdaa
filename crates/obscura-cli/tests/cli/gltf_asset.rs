//! glTF as people ship it, end to end through `obscura bake`: a textured PBR asset
//! baked with `--texture` keeps its scene, materials, textures, skin, camera and animation and
//! gains an occlusion texture (or the AO in the red channel of its metallic-roughness image);
//! tiled UVs follow the material's sampler and texture transform; overlapping islands are
//! refused unless allowed; Draco and meshopt files bake to uncompressed output.

use obscura::testing::encode::{self, split_glb};
use obscura::testing::{path_str as s, run, stderr};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Output;

fn obscura(args: &[&str]) -> Output {
    run(Path::new(env!("CARGO_BIN_EXE_obscura")), args)
}

/// `obscura bake INPUT -o OUT --texture 32 EXTRA…`.
fn bake_32(input: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["bake", s(input), "-o", s(out), "--texture", "32"];
    args.extend_from_slice(extra);
    obscura(&args)
}

fn le_f32(items: &[f32]) -> Vec<u8> {
    items.iter().flat_map(|c| c.to_le_bytes()).collect()
}

/// An 8 × 8 RGB PNG of one colour.
fn rgb_png(rgb: [u8; 3]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, 8, 8);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(&rgb.repeat(64)).unwrap();
    writer.finish().unwrap();
    out
}

/// The asset: a floor (mesh 0, material 0, skinned by joint node 2) and a wall standing on
/// it (mesh 1, material 1), a camera node and an animation of the wall node. Both materials
/// have a base colour and a metallic-roughness texture (PNG, G = 128, B = 64) with a REPEAT
/// sampler. The floor's UVs lie in u ∈ [1, 1.5] (tiled: they show at [0, 0.5]); the wall's
/// in [0, 1]², mapped by material 1's KHR_texture_transform to u ∈ [0.5, 1] unless
/// `overlap`, which drops the transform so that the two islands overlap.
fn asset(overlap: bool) -> (Value, Vec<u8>) {
    let floor: [f32; 12] = [-1., 0., -1., 1., 0., -1., 1., 0., 1., -1., 0., 1.];
    let wall: [f32; 12] = [-1., 0., 0., 1., 0., 0., 1., 2., 0., -1., 2., 0.];
    let floor_uv: [f32; 8] = [1.0, 0.0, 1.5, 0.0, 1.5, 1.0, 1.0, 1.0];
    let wall_uv: [f32; 8] = [0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut add = |bytes: Vec<u8>, target: Option<u32>| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        bin.extend(bytes);
        views.push(v);
        views.len() - 1
    };
    let indices: Vec<u8> = [0u16, 2, 1, 0, 3, 2]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let wall_indices: Vec<u8> = [0u16, 1, 2, 0, 2, 3]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let v_floor = add(le_f32(&floor), Some(34962));
    let v_floor_uv = add(le_f32(&floor_uv), Some(34962));
    let v_wall = add(le_f32(&wall), Some(34962));
    let v_wall_uv = add(le_f32(&wall_uv), Some(34962));
    let v_idx = add(indices, Some(34963));
    let v_wall_idx = add(wall_indices, Some(34963));
    let v_joints = add(vec![0u8; 16], Some(34962));
    let v_weights = add(le_f32(&[1., 0., 0., 0.].repeat(4)), Some(34962));
    let identity: Vec<f32> = vec![
        1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
    ];
    let v_ibm = add(le_f32(&identity), None);
    let v_times = add(le_f32(&[0.0, 1.0]), None);
    let v_moves = add(le_f32(&[0., 0., 0., 0., 0.5, 0.]), None);
    let v_base = add(rgb_png([200, 180, 160]), None);
    let v_mr = add(rgb_png([0, 128, 64]), None);
    let transform = json!({"KHR_texture_transform": {"offset": [0.5, 0.0], "scale": [0.5, 1.0]}});
    let mut wall_material = json!({
        "name": "wall",
        "pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0, "extensions": transform},
            "metallicRoughnessTexture": {"index": 1, "extensions": transform}
        }
    });
    if overlap {
        wall_material = json!({
            "name": "wall",
            "pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0},
                "metallicRoughnessTexture": {"index": 1}
            }
        });
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"name": "floor", "mesh": 0, "skin": 0},
            {"name": "wall", "mesh": 1},
            {"name": "joint"},
            {"name": "eye", "camera": 0, "translation": [0.0, 1.0, 5.0]}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}}],
        "skins": [{"joints": [2], "inverseBindMatrices": 10}],
        "animations": [{
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}],
            "samplers": [{"input": 11, "output": 12}]
        }],
        "meshes": [
            {"name": "floor", "primitives": [{"attributes": {
                "POSITION": 0, "TEXCOORD_0": 1, "JOINTS_0": 8, "WEIGHTS_0": 9},
                "indices": 4, "material": 0}]},
            {"name": "wall", "primitives": [{"attributes": {"POSITION": 2, "TEXCOORD_0": 3},
                "indices": 5, "material": 1}]}
        ],
        "materials": [
            {"name": "floor", "pbrMetallicRoughness": {
                "baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 1}}},
            wall_material
        ],
        "samplers": [{"wrapS": 10497, "wrapT": 10497}],
        "textures": [{"sampler": 0, "source": 0}, {"sampler": 0, "source": 1}],
        "images": [
            {"bufferView": v_base, "mimeType": "image/png"},
            {"bufferView": v_mr, "mimeType": "image/png"}
        ],
        "accessors": [
            {"bufferView": v_floor, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1.0, 0.0, -1.0], "max": [1.0, 0.0, 1.0]},
            {"bufferView": v_floor_uv, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": v_wall, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1.0, 0.0, 0.0], "max": [1.0, 2.0, 0.0]},
            {"bufferView": v_wall_uv, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": v_idx, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": v_wall_idx, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": v_joints, "componentType": 5121, "count": 1, "type": "SCALAR"},
            {"bufferView": v_joints, "componentType": 5121, "count": 1, "type": "SCALAR"},
            {"bufferView": v_joints, "componentType": 5121, "count": 4, "type": "VEC4"},
            {"bufferView": v_weights, "componentType": 5126, "count": 4, "type": "VEC4"},
            {"bufferView": v_ibm, "componentType": 5126, "count": 1, "type": "MAT4"},
            {"bufferView": v_times, "componentType": 5126, "count": 2, "type": "SCALAR",
             "min": [0.0], "max": [1.0]},
            {"bufferView": v_moves, "componentType": 5126, "count": 2, "type": "VEC3"}
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}]
    });
    (doc, bin)
}

/// Writes the asset as `asset.glb` in `dir`; returns its path.
fn write_asset(dir: &Path, overlap: bool) -> PathBuf {
    write_glb(dir, "asset.glb", asset(overlap))
}

/// Writes a document and its BIN chunk as the GLB `name` in `dir`; returns its path.
fn write_glb(dir: &Path, name: &str, (doc, bin): (Value, Vec<u8>)) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, encode::glb(&doc, &bin)).unwrap();
    path
}

/// The texture that material `m`'s `occlusionTexture` references in `doc`.
fn occlusion_texture(doc: &Value, m: usize) -> &Value {
    let t = doc["materials"][m]["occlusionTexture"]["index"]
        .as_u64()
        .unwrap() as usize;
    &doc["textures"][t]
}

/// Image `i`'s bytes in a GLB.
fn image(doc: &Value, bin: &[u8], i: usize) -> Vec<u8> {
    let v = doc["images"][i]["bufferView"].as_u64().unwrap() as usize;
    let view = &doc["bufferViews"][v];
    let o = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    let l = view["byteLength"].as_u64().unwrap() as usize;
    bin[o..o + l].to_vec()
}

fn decode_rgb(png_bytes: &[u8]) -> (png::ColorType, Vec<u8>) {
    let decoder = png::Decoder::new(png_bytes);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.color_type, buf)
}

fn report(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

#[test]
fn texture_keeps_the_asset_and_adds_occlusion_to_every_material() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_asset(dir.path(), false);
    let out = dir.path().join("out.glb");
    let rep = dir.path().join("report.json");
    let o = obscura(&[
        "bake",
        s(&input),
        "-o",
        s(&out),
        "--texture",
        "64",
        "--preset",
        "balanced",
        "--range",
        "inf",
        "--report",
        s(&rep),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, bin) = split_glb(&std::fs::read(&out).unwrap());
    obscura::output::gltf::validate(&std::fs::read(&out).unwrap())
        .unwrap_or_else(|e| panic!("{e:?}"));
    let (input_doc, _) = asset(false);
    assert_eq!(doc["materials"].as_array().unwrap().len(), 2);
    assert_eq!(
        doc["textures"].as_array().unwrap().len(),
        3,
        "two kept, one AO"
    );
    assert_eq!(doc["images"].as_array().unwrap().len(), 3);
    for (m, material) in doc["materials"].as_array().unwrap().iter().enumerate() {
        let input_pbr = &input_doc["materials"][m]["pbrMetallicRoughness"];
        assert_eq!(
            material["pbrMetallicRoughness"], *input_pbr,
            "material {m} kept"
        );
        assert_eq!(
            material["occlusionTexture"]["index"],
            json!(2),
            "material {m}"
        );
        assert_eq!(material["occlusionTexture"]["texCoord"], json!(0));
    }
    // The wall's AO is read through the same transform as its other textures.
    assert_eq!(
        doc["materials"][1]["occlusionTexture"]["extensions"]["KHR_texture_transform"],
        json!({"offset": [0.5, 0.0], "rotation": 0.0, "scale": [0.5, 1.0]})
    );
    assert_eq!(
        doc["materials"][0]["occlusionTexture"].get("extensions"),
        None
    );
    // The AO texture's sampler repeats, as the bake did.
    let sampler = doc["textures"][2]["sampler"].as_u64().unwrap() as usize;
    assert_eq!(doc["samplers"][sampler]["wrapS"], json!(10497));
    // Skin, camera and animation pass through.
    assert_eq!(doc["skins"][0]["joints"], json!([2]));
    assert_eq!(doc["nodes"][0]["skin"], json!(0));
    assert_eq!(doc["nodes"][3]["camera"], json!(0));
    assert_eq!(doc["cameras"], input_doc["cameras"]);
    assert_eq!(
        doc["animations"][0]["channels"],
        input_doc["animations"][0]["channels"]
    );
    // No COLOR_0 beside the occlusion texture (the AO would be applied twice).
    assert!(doc["meshes"][0]["primitives"][0]["attributes"]
        .get("COLOR_0")
        .is_none());
    // Both islands are baked: the floor's tiled half (u ∈ [1, 1.5] → [0, 0.5]) too.
    let texture = &report(&rep)["texture"]["counts"];
    let inside = texture["texels_inside"].as_u64().unwrap();
    assert!(inside >= 64 * 64 - 2 * 64, "{texture}");
    assert_eq!(texture["overlapping_texels"], json!(0));
    // The floor next to the wall (v = 0.5, texel row 32) is darker than at its far edges.
    let (_, ao) = decode_rgb(&image(&doc, &bin, 2));
    let at = |x: usize, y: usize| ao[y * 64 + x];
    assert!(
        at(16, 1) > at(16, 30),
        "near {} far {}",
        at(16, 30),
        at(16, 1)
    );
    assert!(
        at(16, 62) > at(16, 34),
        "near {} far {}",
        at(16, 34),
        at(16, 62)
    );
}

#[test]
fn ao_into_orm_packs_the_ao_into_red_and_keeps_green_and_blue() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_asset(dir.path(), false);
    let out = dir.path().join("out.glb");
    let o = obscura(&[
        "bake",
        s(&input),
        "-o",
        s(&out),
        "--texture",
        "64",
        "--preset",
        "balanced",
        "--range",
        "inf",
        "--ao-into",
        "orm",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, bin) = split_glb(&std::fs::read(&out).unwrap());
    for material in doc["materials"].as_array().unwrap() {
        let mr = &material["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"];
        assert_eq!(material["occlusionTexture"]["index"], *mr, "{material}");
        let source = doc["textures"][mr.as_u64().unwrap() as usize]["source"].as_u64();
        let (color, pixels) = decode_rgb(&image(&doc, &bin, source.unwrap() as usize));
        assert_eq!(color, png::ColorType::Rgb);
        let reds: Vec<u8> = pixels.chunks(3).map(|p| p[0]).collect();
        assert!(pixels.chunks(3).all(|p| p[1] == 128 && p[2] == 64));
        assert!(
            reds.iter().min() < reds.iter().max(),
            "the AO varies: {reds:?}"
        );
    }
    // Both materials share one metallic-roughness texture: one ORM copy.
    assert_eq!(doc["textures"].as_array().unwrap().len(), 3);
}

#[test]
fn overlapping_islands_are_laid_out_or_baked_by_the_rule_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_asset(dir.path(), true);
    let out = dir.path().join("out.glb");
    let bake = |extra: &[&str]| bake_32(&input, &out, extra);
    let o = bake(&["--overlap", "refuse"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("overlaps itself") && e.contains("--overlap mean"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(!out.exists(), "nothing is written");
    // By default a glTF scene's overlapping primitives get a new atlas instead (each surface
    // its own AO): nothing is shared.
    let o = bake(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("share texels with other surfaces"), "{err}");
    assert!(!err.contains("overlapping UV islands"), "{err}");
    std::fs::remove_file(&out).unwrap();
    for (extra, rule) in [
        (&["--overlap", "mean"][..], "--overlap mean"),
        (&["--overlap", "open"][..], "--overlap open"),
        (&["--allow-overlap"][..], "--overlap nearest"),
    ] {
        let o = bake(extra);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        let err = stderr(&o);
        let warnings: Vec<&str> = err
            .lines()
            .filter(|l| l.contains("overlapping UV islands"))
            .collect();
        assert_eq!(warnings.len(), 1, "{extra:?}: {}", stderr(&o));
        assert!(warnings[0].contains(rule), "{extra:?}: {}", warnings[0]);
        std::fs::remove_file(&out).unwrap();
    }
    let o = bake(&["--allow-overlap", "--overlap", "mean"]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "the two flags conflict: {}",
        stderr(&o)
    );
}

/// Appends `bytes` to the asset's buffer (4-byte aligned) as a new buffer view; returns its
/// index.
pub(crate) fn push_view(
    doc: &mut Value,
    bin: &mut Vec<u8>,
    bytes: &[u8],
    target: Option<u32>,
) -> usize {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut view = json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()});
    if let Some(t) = target {
        view["target"] = json!(t);
    }
    bin.extend_from_slice(bytes);
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    let views = doc["bufferViews"].as_array_mut().unwrap();
    views.push(view);
    views.len() - 1
}

/// The asset with the floor's occlusion slot on a clean `TEXCOORD_1` (its layout as before)
/// while its `TEXCOORD_0` tiles the floor 4 × 4 times (under REPEAT every tile folds onto the
/// others: a layout that overlaps itself everywhere).
fn write_asset_with_ao_on_texcoord_1(dir: &Path) -> PathBuf {
    let (mut doc, mut bin) = asset(false);
    let tiled: [f32; 8] = [0.0, 0.0, 4.0, 0.0, 4.0, 4.0, 0.0, 4.0];
    let view = push_view(&mut doc, &mut bin, &le_f32(&tiled), Some(34962));
    let accessor = doc["accessors"].as_array().unwrap().len();
    doc["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": view, "componentType": 5126, "count": 4, "type": "VEC2"}));
    let floor = &mut doc["meshes"][0]["primitives"][0]["attributes"];
    floor["TEXCOORD_1"] = floor["TEXCOORD_0"].clone();
    floor["TEXCOORD_0"] = json!(accessor);
    doc["materials"][0]["occlusionTexture"] = json!({"index": 1, "texCoord": 1});
    write_glb(dir, "texcoord1.glb", (doc, bin))
}

#[test]
fn an_occlusion_slot_on_texcoord_1_is_baked_in_that_uv_set() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_asset_with_ao_on_texcoord_1(dir.path());
    let out = dir.path().join("out.glb");
    // Nothing overlaps in TEXCOORD_1 (the tiled TEXCOORD_0 would everywhere).
    let o = bake_32(&input, &out, &["--overlap", "refuse"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, _) = split_glb(&std::fs::read(&out).unwrap());
    let floor = &doc["materials"][0];
    assert_eq!(floor["occlusionTexture"]["texCoord"], 1, "{floor}");
    assert_eq!(
        floor["pbrMetallicRoughness"],
        asset(false).0["materials"][0]["pbrMetallicRoughness"]
    );
    assert_eq!(doc["materials"][1]["occlusionTexture"]["texCoord"], 0);
    let attributes = &doc["meshes"][0]["primitives"][0]["attributes"];
    assert!(attributes.get("TEXCOORD_1").is_some(), "{attributes}");
}

/// A baseline JPEG of one gray pixel: one quantization table, one DC and one AC Huffman table
/// of a single one-bit code each (DC difference 0, end of block), so the scan is the two bits
/// `00` padded with ones.
fn tiny_jpeg() -> Vec<u8> {
    let mut j = vec![0xFF, 0xD8, 0xFF, 0xDB, 0x00, 0x43, 0x00];
    j.extend([1u8; 64]);
    j.extend([
        0xFF, 0xC0, 0x00, 0x0B, 0x08, 0x00, 0x01, 0x00, 0x01, 0x01, 0x01, 0x11, 0x00,
    ]);
    for class in [0x00u8, 0x10] {
        j.extend([0xFF, 0xC4, 0x00, 0x14, class, 0x01]);
        j.extend([0u8; 15]);
        j.push(0x00);
    }
    j.extend([
        0xFF, 0xDA, 0x00, 0x08, 0x01, 0x01, 0x00, 0x00, 0x3F, 0x00, 0x3F, 0xFF, 0xD9,
    ]);
    j
}

/// The asset with its metallic-roughness image replaced by a JPEG: a whole baseline 1 × 1 gray
/// one (so that the outputs that pass it through stay valid for the Khronos validator).
fn write_asset_with_jpeg(dir: &Path) -> PathBuf {
    let (mut doc, mut bin) = asset(false);
    let view = push_view(&mut doc, &mut bin, &tiny_jpeg(), None);
    doc["images"][1] = json!({"bufferView": view, "mimeType": "image/jpeg"});
    write_glb(dir, "jpeg.glb", (doc, bin))
}

#[test]
fn ao_into_orm_with_a_jpeg_is_refused_before_baking_and_occlusion_still_works() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_asset_with_jpeg(dir.path());
    let out = dir.path().join("out.glb");
    let args = ["bake", s(&input), "-o", s(&out), "--texture", "32"];
    let o = obscura(&[&args[..], &["--ao-into", "orm"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("not a PNG") && e.contains("--ao-into occlusion") && e.lines().count() == 1,
        "{e}"
    );
    assert!(!out.exists(), "nothing is written");
    let o = obscura(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn obj_inputs_with_tiled_uvs_bake_under_wrap_repeat_by_default() {
    let dir = tempfile::tempdir().unwrap();
    // A floor quad with a box standing on it; every UV one tile to the right and up (vt in
    // [1, 2]: OBJ's v points up).
    let input = dir.path().join("tiled.obj");
    std::fs::write(
        &input,
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -0.2 0 -0.2\nv 0.2 0 -0.2\nv 0 0.5 0\n\
         vt 1.05 1.05\nvt 1.5 1.05\nvt 1.5 1.95\nvt 1.05 1.95\nvt 1.6 1.4\nvt 1.9 1.4\nvt 1.75 1.7\n\
         f 1/1 4/4 3/3 2/2\nf 5/5 6/6 7/7\n",
    )
    .unwrap();
    let out = dir.path().join("out.glb");
    let o = bake_32(&input, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, _) = split_glb(&std::fs::read(&out).unwrap());
    assert_eq!(
        doc["samplers"][0]["wrapS"], 10497,
        "REPEAT: {}",
        doc["samplers"]
    );
    std::fs::remove_file(&out).unwrap();
    let o = bake_32(&input, &out, &["--wrap", "clamp"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--wrap repeat"), "{}", stderr(&o));
    assert!(!out.exists());
    let o = bake_32(&input, &out, &["--wrap", "mirror"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, _) = split_glb(&std::fs::read(&out).unwrap());
    assert_eq!(doc["samplers"][0]["wrapS"], 33648, "MIRRORED_REPEAT");
    // A glTF input wraps as its samplers say: --wrap is refused there.
    let gltf = write_asset(dir.path(), false);
    let o = obscura(&[
        "bake",
        s(&gltf),
        "-o",
        s(&dir.path().join("g.glb")),
        "--texture",
        "32",
        "--wrap",
        "repeat",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--wrap"), "{}", stderr(&o));
}

/// The compressed corpus of `.ci/gltf-corpus.sh` (made when missing; failing to make it fails).
fn corpus() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let status = std::process::Command::new("bash")
        .arg(root.join(".ci/gltf-corpus.sh"))
        .status()
        .expect("cannot run bash .ci/gltf-corpus.sh");
    assert!(
        status.success(),
        "`bash .ci/gltf-corpus.sh` failed: no compressed corpus"
    );
    root.join("target/gltf-corpus")
}

#[test]
fn draco_and_meshopt_files_bake_to_uncompressed_output() {
    let corpus = corpus();
    let dir = tempfile::tempdir().unwrap();
    for (file, decoded, required) in [
        ("spot.draco.glb", "1 Draco-compressed primitives", None),
        (
            "spot.meshopt-cc.glb",
            "meshopt-compressed buffer views",
            Some(json!(["KHR_mesh_quantization"])),
        ),
    ] {
        let out = dir.path().join(format!("{file}.out.glb"));
        let input = corpus.join(file);
        let o = obscura(&["bake", s(&input), "-o", s(&out)]);
        assert!(o.status.success(), "{file}: {}", stderr(&o));
        assert!(stderr(&o).contains(decoded), "{file}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("uncompressed"),
            "{file}: {}",
            stderr(&o)
        );
        let bytes = std::fs::read(&out).unwrap();
        obscura::output::gltf::validate(&bytes).unwrap_or_else(|e| panic!("{file}: {e:?}"));
        let (doc, _) = split_glb(&bytes);
        assert_eq!(doc.get("extensionsRequired").cloned(), required, "{file}");
        let text = doc.to_string();
        assert!(
            !text.contains("draco") && !text.contains("meshopt"),
            "{file}: {text}"
        );
        let ao = obscura::output::read_values(&out).unwrap();
        let vertices = obscura::mesh::load(&input, &Default::default())
            .unwrap()
            .positions
            .len();
        assert_eq!(ao.len(), vertices, "{file}: one AO value per vertex");
        assert!(ao.iter().any(|&a| a < 0.9), "{file}: some occlusion");
    }
}

/// The asset with a texture set per material: the floor's UVs moved onto the whole 0–1 square
/// (as the wall's already are, without its transform), and the wall's material reading images
/// of its own (an 8 × 8 base colour, a 16 × 16 metallic-roughness) through a sampler with
/// wrap mode `wall_wrap`. In one map the two layouts would overlap everywhere.
fn two_set_asset(wall_wrap: u32) -> (Value, Vec<u8>) {
    let (mut doc, mut bin) = asset(true);
    let full: [f32; 8] = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let view = push_view(&mut doc, &mut bin, &le_f32(&full), Some(34962));
    doc["accessors"][1]["bufferView"] = json!(view);
    // The wall a little above the floor: no vertex on another surface, where a vertex's AO
    // and that of the texel beside it part.
    let wall: [f32; 12] = [-1., 0.1, 0., 1., 0.1, 0., 1., 2.1, 0., -1., 2.1, 0.];
    let view = push_view(&mut doc, &mut bin, &le_f32(&wall), Some(34962));
    doc["accessors"][2]["bufferView"] = json!(view);
    doc["accessors"][2]["min"] = json!([-1.0, 0.1, 0.0]);
    doc["accessors"][2]["max"] = json!([1.0, 2.1, 0.0]);
    let base = push_view(&mut doc, &mut bin, &rgb_png([90, 90, 200]), None);
    let mut mr = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut mr, 16, 16);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().unwrap();
        writer
            .write_image_data(&[0u8, 128, 64].repeat(256))
            .unwrap();
        writer.finish().unwrap();
    }
    let mr = push_view(&mut doc, &mut bin, &mr, None);
    let images = doc["images"].as_array_mut().unwrap();
    images.push(json!({"bufferView": base, "mimeType": "image/png"}));
    images.push(json!({"bufferView": mr, "mimeType": "image/png"}));
    doc["samplers"]
        .as_array_mut()
        .unwrap()
        .push(json!({"wrapS": wall_wrap, "wrapT": wall_wrap}));
    let textures = doc["textures"].as_array_mut().unwrap();
    textures.push(json!({"sampler": 1, "source": 2}));
    textures.push(json!({"sampler": 1, "source": 3}));
    doc["materials"][1]["pbrMetallicRoughness"] = json!({
        "baseColorTexture": {"index": 2}, "metallicRoughnessTexture": {"index": 3}
    });
    (doc, bin)
}

/// For each vertex of a preserved output: its `_AO` and the value of its material's
/// occlusion map (bilinear, at the vertex's UV in the map's texture space); returns the mean
/// |difference| over the vertices and the least `_AO`.
fn map_vs_vertex_ao(out: &Path) -> (f64, f32) {
    let bytes = std::fs::read(out).unwrap();
    let options = obscura::mesh::LoadOptions::default();
    let (mesh, source) = obscura::mesh::load_with_source(out, &options).unwrap();
    let source = source.unwrap();
    let ao = obscura::mesh::gltf::read_vertex_floats(&bytes, out, "_AO", &options)
        .unwrap()
        .unwrap();
    let (doc, bin) = split_glb(&bytes);
    let uvs = mesh.corner_uvs.as_ref().unwrap();
    let mut sum = 0.0;
    let mut n = 0;
    for set in source.texture_sets(&mesh) {
        let m = set.materials[0];
        let image_index = occlusion_texture(&doc, m)["source"].as_u64().unwrap() as usize;
        let map = obscura::texture::Texture::decode_png(&image(&doc, &bin, image_index)).unwrap();
        for &f in &set.faces {
            let start = mesh.polygon_starts[f as usize] as usize;
            for (c, &v) in mesh.face(f as usize).iter().enumerate() {
                let at_map = map.sample_bilinear(uvs[start + c]);
                sum += (at_map - ao[v as usize]).abs() as f64;
                n += 1;
            }
        }
    }
    (sum / n as f64, ao.iter().copied().fold(1.0, f32::min))
}

#[test]
fn materials_with_their_own_images_get_their_own_maps_without_overlap() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_glb(dir.path(), "sets.glb", two_set_asset(10497));
    let out = dir.path().join("out.glb");
    let rep = dir.path().join("report.json");
    let o = bake_32(
        &input,
        &out,
        &[
            "--texture-out",
            s(&dir.path().join("ao.png")),
            "--report",
            s(&rep),
            "--overlap",
            "refuse",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("overlapping"), "{}", stderr(&o));
    let bytes = std::fs::read(&out).unwrap();
    obscura::output::gltf::validate(&bytes).unwrap_or_else(|e| panic!("{e:?}"));
    let (out_doc, _) = split_glb(&bytes);
    assert_eq!(
        out_doc["images"].as_array().unwrap().len(),
        4 + 2,
        "one map per set"
    );
    let source_of = |m: usize| occlusion_texture(&out_doc, m)["source"].as_u64().unwrap() as usize;
    let (floor, wall) = (source_of(0), source_of(1));
    assert_ne!(floor, wall);
    assert_eq!(out_doc["images"][floor]["name"], json!("floor_ao"));
    assert_eq!(out_doc["images"][wall]["name"], json!("wall_ao"));
    // A file per map beside the named one, each the image its material reads, and the
    // report lists both.
    let (_, out_bin) = split_glb(&bytes);
    for (name, i) in [("ao_floor.png", floor), ("ao_wall.png", wall)] {
        let file = std::fs::read(dir.path().join(name)).unwrap();
        assert_eq!(file, image(&out_doc, &out_bin, i), "{name}");
    }
    assert!(!dir.path().join("ao.png").exists());
    let report = report(&rep);
    let maps = report["texture"]["maps"].as_array().unwrap();
    assert_eq!(maps.len(), 2);
    assert_eq!(maps[0]["materials"], json!([0]));
    assert_eq!(maps[1]["materials"], json!([1]));
    for map in maps {
        assert_eq!(
            (map["width"].as_u64(), map["height"].as_u64()),
            (Some(32), Some(32))
        );
        // Each map covers its whole square: nothing is shared.
        assert_eq!(map["counts"]["texels_inside"], json!(32 * 32), "{map}");
        assert_eq!(map["counts"]["overlapping_texels"], json!(0));
    }
    assert_eq!(
        report["texture"]["counts"]["texels_inside"],
        json!(2 * 32 * 32)
    );
    // Each map, read where its vertices are, agrees with their per-vertex AO.
    let (d, least) = map_vs_vertex_ao(&out);
    assert!(d <= 0.06, "mean |map − _AO| = {d}");
    // Not an open scene, where any map would agree: the surfaces shade each other.
    assert!(least < 0.9, "least _AO {least}");
}

#[test]
fn texture_sets_with_different_wrap_modes_bake_each_with_its_own_sampler() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_glb(dir.path(), "wraps.glb", two_set_asset(33071));
    let out = dir.path().join("out.glb");
    let o = bake_32(&input, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&out).unwrap();
    obscura::output::gltf::validate(&bytes).unwrap_or_else(|e| panic!("{e:?}"));
    let (out_doc, _) = split_glb(&bytes);
    let wrap_of = |m: usize| {
        let s = occlusion_texture(&out_doc, m)["sampler"].as_u64().unwrap() as usize;
        (
            out_doc["samplers"][s]["wrapS"].clone(),
            out_doc["samplers"][s]["wrapT"].clone(),
        )
    };
    assert_eq!(wrap_of(0), (json!(10497), json!(10497)));
    assert_eq!(wrap_of(1), (json!(33071), json!(33071)));
}

#[test]
fn materials_sharing_an_image_share_one_map_and_keep_the_one_map_report() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_asset(dir.path(), false);
    let out = dir.path().join("out.glb");
    let rep = dir.path().join("report.json");
    let o = bake_32(&input, &out, &["--report", s(&rep)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (doc, _) = split_glb(&std::fs::read(&out).unwrap());
    assert_eq!(
        doc["images"].as_array().unwrap().len(),
        3,
        "two kept, one AO"
    );
    assert_eq!(
        doc["materials"][0]["occlusionTexture"]["index"],
        doc["materials"][1]["occlusionTexture"]["index"]
    );
    assert!(doc["images"][2].get("name").is_none());
    let texture = &report(&rep)["texture"];
    assert!(texture.get("maps").is_none(), "{texture}");
    assert!(texture["png"].as_str().unwrap().ends_with("out_ao.png"));
    assert!(dir.path().join("out_ao.png").exists());
}

#[test]
fn texture_match_bakes_each_map_at_its_materials_image_size() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_glb(dir.path(), "sets.glb", two_set_asset(10497));
    let out = dir.path().join("out.glb");
    let rep = dir.path().join("report.json");
    let o = obscura(&[
        "bake",
        s(&input),
        "-o",
        s(&out),
        "--texture",
        "match",
        "--report",
        s(&rep),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    obscura::output::gltf::validate(&std::fs::read(&out).unwrap())
        .unwrap_or_else(|e| panic!("{e:?}"));
    let report = report(&rep);
    let maps = report["texture"]["maps"].as_array().unwrap();
    // The floor's images are 8 × 8; the wall's largest is its 16 × 16 metallic-roughness.
    let sizes: Vec<(u64, u64)> = maps
        .iter()
        .map(|m| (m["width"].as_u64().unwrap(), m["height"].as_u64().unwrap()))
        .collect();
    assert_eq!(sizes, [(8, 8), (16, 16)]);
    let png = obscura::texture::Texture::decode_png(
        &std::fs::read(dir.path().join("out_ao_wall.png")).unwrap(),
    )
    .unwrap();
    assert_eq!((png.width(), png.height()), (16, 16));
    // Neither a size nor `match`: a usage error.
    let o = obscura(&["bake", s(&input), "-o", s(&out), "--texture", "matching"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn ao_into_orm_packs_each_materials_own_map() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_glb(dir.path(), "sets.glb", two_set_asset(10497));
    let out = dir.path().join("out.glb");
    let o = bake_32(&input, &out, &["--ao-into", "orm", "--range", "inf"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&out).unwrap();
    obscura::output::gltf::validate(&bytes).unwrap_or_else(|e| panic!("{e:?}"));
    let (doc, bin) = split_glb(&bytes);
    let mut packed_sources = Vec::new();
    for (m, name) in [(0, "floor"), (1, "wall")] {
        let material = &doc["materials"][m];
        let mr = &material["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"];
        assert_eq!(material["occlusionTexture"]["index"], *mr, "{material}");
        let source = doc["textures"][mr.as_u64().unwrap() as usize]["source"]
            .as_u64()
            .unwrap() as usize;
        packed_sources.push(source);
        let (_, pixels) = decode_rgb(&image(&doc, &bin, source));
        // The red channel is this material's own map, read at each pixel's centre.
        let map = obscura::texture::Texture::decode_png(
            &std::fs::read(dir.path().join(format!("out_ao_{name}.png"))).unwrap(),
        )
        .unwrap();
        let side = if m == 0 { 8 } else { 16 };
        assert_eq!(pixels.len(), side * side * 3, "{name}");
        for y in 0..side {
            for x in 0..side {
                let uv = [
                    (x as f32 + 0.5) / side as f32,
                    (y as f32 + 0.5) / side as f32,
                ];
                let want = map.sample_bilinear(uv);
                let red = pixels[(y * side + x) * 3] as f32 / 255.0;
                assert!(
                    (red - want).abs() <= 2.0 / 255.0,
                    "{name} ({x}, {y}): {red} vs {want}"
                );
            }
        }
    }
    assert_ne!(packed_sources[0], packed_sources[1]);
}

#[test]
fn outputs_that_hold_one_map_are_refused_before_baking_an_asset_of_several_sets() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_glb(dir.path(), "sets.glb", two_set_asset(10497));
    let out = dir.path().join("out.glb");
    let thickness = dir.path().join("thick.png");
    let bent = dir.path().join("bent.f32");
    for extra in [
        &["--thickness-texture", s(&thickness)][..],
        &["--bent-normals", s(&bent)][..],
    ] {
        let o = bake_32(&input, &out, extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("2 texture sets"), "{}", stderr(&o));
        assert!(!stderr(&o).contains("baking"), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the input"
    );
}

#[test]
fn a_transfer_bake_from_the_asset_itself_gives_each_set_its_own_map() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_glb(dir.path(), "sets.glb", two_set_asset(10497));
    let (plain, from) = (dir.path().join("plain.glb"), dir.path().join("from.glb"));
    let rep = dir.path().join("report.json");
    let o = bake_32(&input, &plain, &["--range", "inf"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bake_32(
        &input,
        &from,
        &["--range", "inf", "--from", s(&input), "--report", s(&rep)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = report(&rep);
    let baked: u64 = r["texture"]["maps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            m["counts"]["texels_inside"].as_u64().unwrap()
                + m["counts"]["texels_edge"].as_u64().unwrap()
        })
        .sum();
    // The texels traced are mapped onto HIGH; the interpolated ones are not.
    let interpolated: u64 = r["texture"]["maps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["counts"]["texels_interpolated"].as_u64().unwrap())
        .sum();
    assert!(interpolated > 0);
    assert_eq!(
        r["transfer"]["texels"]["samples"].as_u64(),
        Some(baked - interpolated)
    );
    // HIGH is the asset itself: each set's transferred map is its own bake's.
    for name in ["floor", "wall"] {
        let read = |p: &str| {
            obscura::texture::Texture::decode_png(
                &std::fs::read(dir.path().join(format!("{p}_ao_{name}.png"))).unwrap(),
            )
            .unwrap()
        };
        let (a, b) = (read("plain"), read("from"));
        let mean = a
            .values()
            .iter()
            .zip(b.values())
            .map(|(x, y)| (x - y).abs() as f64)
            .sum::<f64>()
            / a.values().len() as f64;
        assert!(mean <= 0.02, "{name}: mean |plain − from| = {mean}");
    }
}

#[test]
fn texture_match_without_images_falls_back_to_1024() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("quad.obj");
    std::fs::write(
        &input,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    let png = dir.path().join("quad_ao.png");
    let o = obscura(&[
        "bake",
        s(&input),
        "--texture",
        "match",
        "--texture-out",
        s(&png),
        "--dilate",
        "0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = obscura::texture::Texture::decode_png(&std::fs::read(&png).unwrap()).unwrap();
    assert_eq!((t.width(), t.height()), (1024, 1024));
}
