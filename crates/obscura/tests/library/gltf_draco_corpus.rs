//! The committed Draco corpus (`data/gltf/draco`, see its README): each file decoded by
//! obscura's loader against Google's decoder's reading of it (`google.json`, written by
//! `data/gltf/draco/reference.mjs` with draco3dgltf): the same vertex count, the same
//! triangles as sets of their corners' positions and texture coordinates, and (as the
//! loader assigns points the way Google's decoder does) the same vertices in the same order.

use obscura::mesh::{self, LoadOptions, Mesh};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/gltf/draco")
}

/// Google's reading of one file (its one Draco primitive): points, triangles, and per point
/// its POSITION and TEXCOORD_0.
struct Reference {
    points: usize,
    triangles: Vec<[usize; 3]>,
    positions: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
}

fn references() -> Vec<(String, Reference)> {
    let text = std::fs::read_to_string(corpus().join("google.json")).unwrap();
    let doc: Value = serde_json::from_str(&text).unwrap();
    let floats = |v: &Value| -> Vec<f32> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect()
    };
    doc["files"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(name, primitives)| {
            let [p] = &primitives.as_array().unwrap()[..] else {
                panic!("{name}: one primitive expected");
            };
            let positions = floats(&p["POSITION"]);
            let uvs = floats(&p["TEXCOORD_0"]);
            let reference = Reference {
                points: p["points"].as_u64().unwrap() as usize,
                triangles: p["triangles"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|t| std::array::from_fn(|k| t[k].as_u64().unwrap() as usize))
                    .collect(),
                positions: positions.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
                uvs: uvs.chunks(2).map(|c| [c[0], c[1]]).collect(),
            };
            (name.clone(), reference)
        })
        .collect()
}

/// A triangle as its corners' (position, UV) bits, rotated to start at its smallest corner.
type Corner = [u32; 5];

fn canonical(mut t: [Corner; 3]) -> [Corner; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
    t.rotate_left(k);
    t
}

fn corner(p: [f32; 3], uv: [f32; 2]) -> Corner {
    [
        p[0].to_bits(),
        p[1].to_bits(),
        p[2].to_bits(),
        uv[0].to_bits(),
        uv[1].to_bits(),
    ]
}

fn ours(m: &Mesh) -> Vec<[Corner; 3]> {
    let uvs = m.corner_uvs.as_deref().expect("TEXCOORD_0 read");
    let mut out: Vec<[Corner; 3]> = (0..m.polygon_starts.len() - 1)
        .map(|f| {
            let start = m.polygon_starts[f] as usize;
            assert_eq!(m.polygon_starts[f + 1] as usize - start, 3);
            canonical(std::array::from_fn(|k| {
                let p = m.positions[m.polygons[start + k] as usize].map(|c| c as f32);
                corner(p, uvs[start + k])
            }))
        })
        .collect();
    out.sort_unstable();
    out
}

fn google(r: &Reference) -> Vec<[Corner; 3]> {
    let mut out: Vec<[Corner; 3]> = r
        .triangles
        .iter()
        .map(|t| canonical(t.map(|i| corner(r.positions[i], r.uvs[i]))))
        .collect();
    out.sort_unstable();
    out
}

#[test]
fn every_committed_draco_file_decodes_as_googles_decoder_reads_it() {
    let references = references();
    assert_eq!(references.len(), 6, "google.json names the six files");
    for (name, r) in &references {
        let path = corpus().join(name);
        let m =
            mesh::load(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(r.positions.len(), r.points, "{name}: google.json");
        assert_eq!(m.positions.len(), r.points, "{name}: vertex count");
        assert_eq!(m.face_count(), r.triangles.len(), "{name}: triangle count");
        assert_eq!(ours(&m), google(r), "{name}: triangles (order aside)");
        // The same order too: vertex k is Google's point k, face f its face f.
        let positions: Vec<[f32; 3]> = m.positions.iter().map(|p| p.map(|c| c as f32)).collect();
        assert_eq!(positions, r.positions, "{name}: vertex order");
        let faces: Vec<[usize; 3]> = m
            .polygons
            .chunks(3)
            .map(|f| [f[0] as usize, f[1] as usize, f[2] as usize])
            .collect();
        assert_eq!(faces, r.triangles, "{name}: face order");
    }
}
