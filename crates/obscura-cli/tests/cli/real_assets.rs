//! The asset-kinds corpus (`data/gltf/kinds`, README there): small scenes this project makes
//! (`data/gltf/kinds/make.mjs`) of the kinds of glTF asset people ship (several texture sets,
//! a shared image, skin, morph targets, instancing, a UV-less primitive, texCoord 1 over tiled
//! UVs, mirrored UVs, wrap modes, texture transforms, a camera, Draco and meshopt), each baked
//! with `obscura bake ASSET -o OUT.glb --texture 512` and no other flag, then compared with its
//! input and its AO map compared with its own `_AO`.
//!
//! The checks, in order (an asset's result is the first that fails): `exit` (the bake exits
//! 0), then `counts`, `materials`, `occlusion` and `ao-map` of `obscura::testing::assets`
//! (its module docs say what each compares).
//!
//! Assets that fail today for a known gap of the texture bake are listed in [`ASSETS`] with
//! the check they fail and why; the test fails when one of them fails another check or passes
//! (then the gap is fixed: remove the entry), and when any other asset fails.

use obscura::testing::assets::{
    check_ao_map, check_counts, check_materials, check_occlusion, index, len,
};
use obscura::testing::encode::split_glb;
use obscura::testing::{path_str as s, run, stderr};
use serde_json::Value;
use std::path::Path;

/// Each asset and, for those that fail today, the check they fail and the gap that explains it.
const ASSETS: &[(&str, Option<(&str, &str)>)] = &[
    ("glass.glb", None),
    ("instanced.glb", None),
    ("mirrored.glb", None),
    ("morph.glb", None),
    ("morph.meshopt.glb", None),
    ("own-images.glb", None),
    ("shared-image.glb", None),
    ("skinned.draco.glb", None),
    ("skinned.glb", None),
    ("texcoord1.glb", None),
    ("texture-transform.glb", None),
    ("untextured.glb", None),
    ("wrap-modes.glb", None),
];

/// Bakes one asset (`--texture 512`) and runs every check; each check's result, in order (only
/// `exit` when the bake failed).
fn bake_and_check(input_path: &Path, dir: &Path) -> Vec<(&'static str, Result<(), String>)> {
    bake_and_check_with(input_path, dir, &["--texture", "512"])
}

/// [`bake_and_check`] with the bake's flags `flags`.
fn bake_and_check_with(
    input_path: &Path,
    dir: &Path,
    flags: &[&str],
) -> Vec<(&'static str, Result<(), String>)> {
    let name = input_path.file_stem().unwrap().to_str().unwrap();
    let out = dir.join(format!("{name}.out.glb"));
    let mut args = vec!["bake", s(input_path), "-o", s(&out)];
    args.extend_from_slice(flags);
    let o = run(Path::new(env!("CARGO_BIN_EXE_obscura")), &args);
    if !o.status.success() {
        let e = format!("{:?}: {}", o.status.code(), stderr(&o).trim());
        return vec![("exit", Err(e))];
    }
    let (input, _) = split_glb(&std::fs::read(input_path).unwrap());
    let (output, bin) = split_glb(&std::fs::read(&out).unwrap());
    vec![
        ("exit", Ok(())),
        ("counts", check_counts(&input, &output)),
        ("materials", check_materials(&input, &output)),
        ("occlusion", check_occlusion(&input, &output)),
        ("ao-map", check_ao_map(&output, &bin).map(|_| ())),
    ]
}

/// The asset-kinds corpus folder.
fn kinds() -> std::path::PathBuf {
    obscura::testing::data::repository_root().join("data/gltf/kinds")
}

#[test]
fn real_assets_bake_keep_their_scene_and_their_maps_match_their_ao() {
    let folder = kinds();
    let mut on_disk: Vec<String> = std::fs::read_dir(&folder)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (the asset-kinds corpus, data/gltf/kinds)",
                folder.display()
            )
        })
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".glb"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = ASSETS.iter().map(|a| a.0.to_string()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "every asset in data/gltf/kinds is listed in ASSETS, and only those"
    );
    let dir = tempfile::tempdir().unwrap();
    let mut problems = Vec::new();
    for (file, known) in ASSETS {
        let results = bake_and_check(&folder.join(file), dir.path());
        // Every check's outcome, for the log (`cargo test -- --nocapture`) and
        // docs/real-assets.md.
        let line: Vec<String> = results
            .iter()
            .map(|(check, r)| match r {
                Ok(()) => format!("{check} ok"),
                Err(e) => format!("{check} FAILS ({e})"),
            })
            .collect();
        eprintln!("real asset {file}: {}", line.join("; "));
        let first = results
            .into_iter()
            .find_map(|(check, r)| r.err().map(|e| (check, e)));
        match (known, first) {
            (None, None) => {}
            (None, Some((check, e))) => problems.push(format!("{file}: fails `{check}`: {e}")),
            (Some((check, why)), None) => problems.push(format!(
                "{file}: passes every check, though listed as failing `{check}` ({why}): \
                 the gap is fixed, remove the entry"
            )),
            (Some((check, _)), Some((got, e))) if got != *check => problems.push(format!(
                "{file}: listed as failing `{check}` first, fails `{got}` first instead: {e}"
            )),
            (Some(_), Some(_)) => {}
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// `--atlas new` lays every primitive out anew, each instance of a mesh used by several nodes
/// and each half of a mirrored layout on its own charts, as a new `TEXCOORD_n` beside the
/// asset's own UVs: every asset keeps its scene, and every map matches its `_AO` — the
/// instanced and mirrored assets included, whose shared UVs can hold only a mean.
#[test]
fn a_new_atlas_keeps_every_scene_and_gives_every_instance_its_own_charts() {
    let dir = tempfile::tempdir().unwrap();
    let mut problems = Vec::new();
    for (file, _) in ASSETS {
        let flags = ["--texture", "256", "--atlas", "new"];
        for (check, result) in bake_and_check_with(&kinds().join(file), dir.path(), &flags) {
            if let Err(e) = result {
                problems.push(format!("{file}: fails `{check}`: {e}"));
                break;
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A primitive without UVs whose material a textured primitive also uses: the textured one
/// keeps the material (its map on its own UVs), the laid-out one gets a copy reading the new
/// atlas's map; nothing else changes, and a note says so.
#[test]
fn a_laid_out_primitive_sharing_a_material_gets_a_copy_of_it() {
    let (mut doc, bin) = split_glb(&std::fs::read(kinds().join("glass.glb")).unwrap());
    // The glass primitive (no UVs) takes the wood material of the table.
    let primitives = doc["meshes"][0]["primitives"].as_array_mut().unwrap();
    assert!(primitives[1]["attributes"].get("TEXCOORD_0").is_none());
    primitives[1]["material"] = serde_json::json!(0);
    let (output, obin, said) = bake_edited(&doc, &bin, &["--texture", "256"]);
    assert!(
        said.contains("materials 0 are also used by primitives that keep their own UVs"),
        "{said}"
    );
    assert_eq!(len(&output, "materials"), len(&doc, "materials") + 1);
    assert_eq!(len(&output, "nodes"), len(&doc, "nodes"));
    let out_primitives = output["meshes"][0]["primitives"].as_array().unwrap();
    assert_eq!(index(&out_primitives[0]["material"]), Some(0));
    let copy = index(&out_primitives[1]["material"]).unwrap();
    assert_eq!(copy, len(&doc, "materials"));
    let (own, new) = (
        &output["materials"][0]["occlusionTexture"],
        &output["materials"][copy]["occlusionTexture"],
    );
    assert_ne!(
        own["index"], new["index"],
        "two maps: the wood's and the atlas's"
    );
    assert_eq!(new["texCoord"], 0, "the glass's first free TEXCOORD_n");
    // The copy is the wood material but for its occlusionTexture.
    let strip = |m: &Value| {
        let mut m = m.clone();
        m.as_object_mut().unwrap().remove("occlusionTexture");
        m
    };
    assert_eq!(
        strip(&output["materials"][copy]),
        strip(&doc["materials"][0])
    );
    check_ao_map(&output, &obin).unwrap();
}

/// Appends float `VEC2` elements to a GLB's buffer as a new accessor; returns its index.
fn push_vec2_accessor(doc: &mut Value, bin: &mut Vec<u8>, items: &[[f32; 2]]) -> usize {
    let bytes: Vec<u8> = items
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let view = crate::gltf_asset::push_view(doc, bin, &bytes, None);
    let accessors = doc["accessors"].as_array_mut().unwrap();
    accessors.push(
        serde_json::json!({"bufferView": view, "componentType": 5126,
        "type": "VEC2", "count": items.len()}),
    );
    accessors.len() - 1
}

/// Bakes `doc` and `bin` (written as a GLB) with `flags`; the output's document and buffer,
/// and the bake's stderr.
fn bake_edited(doc: &Value, bin: &[u8], flags: &[&str]) -> (Value, Vec<u8>, String) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("edited.glb");
    std::fs::write(&input, obscura::testing::encode::glb(doc, bin)).unwrap();
    let out = dir.path().join("out.glb");
    let mut args = vec!["bake", s(&input), "-o", s(&out)];
    args.extend_from_slice(flags);
    let o = run(Path::new(env!("CARGO_BIN_EXE_obscura")), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let (output, obin) = split_glb(&std::fs::read(&out).unwrap());
    (output, obin, stderr(&o))
}

/// Palette UVs of untextured materials (every corner on a colour swatch far outside the
/// clamped 0–1 square, as kit assets have) cover no texel: those primitives are laid out anew
/// (the whole material's, so that no copy is needed), keeping their own `TEXCOORD_0`.
#[test]
fn primitives_whose_uvs_cover_no_texel_are_laid_out_anew() {
    // Outside the clamped square, and flat inside it.
    for palette in [[5.5, 0.25], [0.25, 0.75]] {
        palette_uvs_are_laid_out_anew(palette);
    }
}

/// Every primitive of `untextured.glb` with every `TEXCOORD_0` at `palette`.
fn palette_uvs_are_laid_out_anew(palette: [f32; 2]) {
    let (mut doc, mut bin) = split_glb(&std::fs::read(kinds().join("untextured.glb")).unwrap());
    let meshes = doc["meshes"].as_array().unwrap().clone();
    for (m, mesh) in meshes.iter().enumerate() {
        for (p, primitive) in mesh["primitives"].as_array().unwrap().iter().enumerate() {
            let position = index(&primitive["attributes"]["POSITION"]).unwrap();
            let count = doc["accessors"][position]["count"].as_u64().unwrap() as usize;
            let palette = push_vec2_accessor(&mut doc, &mut bin, &vec![palette; count]);
            doc["meshes"][m]["primitives"][p]["attributes"]["TEXCOORD_0"] =
                serde_json::json!(palette);
        }
    }
    let (output, obin, said) = bake_edited(&doc, &bin, &["--texture", "256"]);
    assert!(said.contains("got a new UV atlas"), "{said}");
    assert!(!said.contains("copies"), "{said}");
    check_counts(&doc, &output).unwrap();
    check_materials(&doc, &output).unwrap();
    assert_eq!(len(&output, "materials"), len(&doc, "materials"));
    for mesh in output["meshes"].as_array().unwrap() {
        for primitive in mesh["primitives"].as_array().unwrap() {
            assert!(
                primitive["attributes"].get("TEXCOORD_1").is_some(),
                "{primitive}"
            );
            let m = index(&primitive["material"]).unwrap();
            assert_eq!(output["materials"][m]["occlusionTexture"]["texCoord"], 1);
        }
    }
    check_ao_map(&output, &obin).unwrap();
}

/// A baked primitive without a material (which keeps its UVs) gets one, glTF's default
/// material with the AO map, so that its map is used.
#[test]
fn a_primitive_without_a_material_gets_one_with_its_map() {
    let (mut doc, bin) = split_glb(&std::fs::read(kinds().join("glass.glb")).unwrap());
    let table = &mut doc["meshes"][0]["primitives"][0];
    assert!(table["attributes"].get("TEXCOORD_0").is_some());
    table.as_object_mut().unwrap().remove("material");
    let (output, obin, said) = bake_edited(&doc, &bin, &["--texture", "256"]);
    assert!(said.contains("without a material got one"), "{said}");
    let new = index(&output["meshes"][0]["primitives"][0]["material"]).unwrap();
    assert!(new >= len(&doc, "materials"));
    assert_eq!(output["materials"][new]["name"], "obscura AO");
    assert_eq!(output["materials"][new]["occlusionTexture"]["texCoord"], 0);
    check_occlusion(&doc, &output).unwrap();
    check_ao_map(&output, &obin).unwrap();
}

/// By default the mirrored plane (whose halves share one UV island) gets a new atlas, each
/// half its own AO; with an `--overlap` rule its own UVs are kept and the shared texels hold
/// the rule's value (the mean), counted on stderr.
#[test]
fn an_overlap_rule_keeps_shared_uvs_and_the_default_lays_them_out() {
    let dir = tempfile::tempdir().unwrap();
    let bake = |flags: &[&str]| {
        let out = dir.path().join("out.glb");
        let input = kinds().join("mirrored.glb");
        let mut args = vec!["bake", s(&input), "-o", s(&out), "--texture", "256"];
        args.extend_from_slice(flags);
        let o = run(Path::new(env!("CARGO_BIN_EXE_obscura")), &args);
        assert!(o.status.success(), "{}", stderr(&o));
        let (doc, bin) = split_glb(&std::fs::read(&out).unwrap());
        (doc, bin, stderr(&o))
    };
    let (laid, bin, said) = bake(&[]);
    assert!(said.contains("share texels with other surfaces"), "{said}");
    let attributes = &laid["meshes"][0]["primitives"][0]["attributes"];
    assert!(attributes.get("TEXCOORD_1").is_some(), "{attributes}");
    check_ao_map(&laid, &bin).unwrap();
    let (kept, bin, said) = bake(&["--overlap", "mean"]);
    assert!(said.contains("overlapping UV islands"), "{said}");
    assert!(!said.contains("share texels with other surfaces"), "{said}");
    let attributes = &kept["meshes"][0]["primitives"][0]["attributes"];
    assert!(attributes.get("TEXCOORD_1").is_none(), "{attributes}");
    assert!(
        check_ao_map(&kept, &bin).is_err(),
        "a mean of both halves is on neither"
    );
}

/// A laid-out primitive's triangles keep the input's winding, also under a mirroring node
/// (where the loader reverses each triangle to keep its front side): the same triangles of
/// the same positions, each in the same cyclic order.
#[test]
fn a_laid_out_primitive_keeps_its_winding_under_a_mirroring_node() {
    use obscura::testing::assets::read_accessor;
    let (mut doc, bin) = split_glb(&std::fs::read(kinds().join("glass.glb")).unwrap());
    doc["nodes"][0]["scale"] = serde_json::json!([-1.0, 1.0, 1.0]);
    let flags = ["--texture", "128", "--atlas", "new"];
    let (output, obin, _) = bake_edited(&doc, &bin, &flags);
    // Each triangle as its corners' positions, rotated to start at the smallest.
    let triangles = |doc: &Value, bin: &[u8], p: &Value| -> Vec<[[u64; 3]; 3]> {
        let positions =
            read_accessor(doc, bin, index(&p["attributes"]["POSITION"]).unwrap()).unwrap();
        let indices = read_accessor(doc, bin, index(&p["indices"]).unwrap()).unwrap();
        let key = |i: &Vec<f64>| -> [u64; 3] {
            let v = &positions[i[0] as usize];
            [v[0].to_bits(), v[1].to_bits(), v[2].to_bits()]
        };
        let mut out: Vec<[[u64; 3]; 3]> = indices
            .chunks_exact(3)
            .map(|t| {
                let c = [key(&t[0]), key(&t[1]), key(&t[2])];
                let first = (0..3).min_by_key(|&k| c[k]).unwrap();
                [c[first], c[(first + 1) % 3], c[(first + 2) % 3]]
            })
            .filter(|c| c[0] != c[1] && c[1] != c[2] && c[0] != c[2])
            .collect();
        out.sort_unstable();
        out
    };
    let before = triangles(&doc, &bin, &doc["meshes"][0]["primitives"][0]);
    let after = triangles(&output, &obin, &output["meshes"][0]["primitives"][0]);
    assert!(!before.is_empty());
    assert_eq!(before, after);
}
