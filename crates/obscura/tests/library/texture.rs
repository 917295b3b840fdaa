//! Texture baking and glTF output on a real mesh with UVs (spot, Keenan Crane's cow): the
//! texture agrees with the vertex bake where they meet, every island texel is baked, and the
//! GLB that carries it is valid and loads back.

use obscura::bake::{bake, BakeOptions};
use obscura::mesh::uv::uv_triangles;
use obscura::output::gltf::{self, Container, GltfOptions};
use obscura::testing::shared_mesh;
use obscura::texture::{bake_texture, PngDepth, Texel, TextureOptions};
use std::collections::HashSet;

fn options_256() -> TextureOptions {
    TextureOptions {
        width: 256,
        height: 256,
        dilate: 16,
        ..TextureOptions::default()
    }
}

/// RMSE between the texture read bilinearly at every distinct (vertex, UV) corner and the
/// vertex bake at that vertex; same method and range (the defaults: octree, L/12).
fn texture_vs_vertex_rmse(size: u32) -> (f64, usize) {
    texture_vs_vertex_rmse_with(size, &BakeOptions::default())
}

fn texture_vs_vertex_rmse_with(size: u32, o: &BakeOptions) -> (f64, usize) {
    let mesh = shared_mesh("spot");
    let o = *o;
    let vertex = bake(&mesh, &o).unwrap().accessibility;
    let tex = bake_texture(
        &mesh,
        &o,
        &TextureOptions {
            width: size,
            height: size,
            dilate: 16,
            ..TextureOptions::default()
        },
        &|_, _| {},
    )
    .unwrap();
    let uvs = mesh.corner_uvs.as_ref().expect("spot has vt");
    let mut seen = HashSet::new();
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (&v, uv) in mesh.polygons.iter().zip(uvs) {
        if !seen.insert((v, uv[0].to_bits(), uv[1].to_bits())) || vertex[v as usize].is_nan() {
            continue;
        }
        let d = tex.texture().sample_bilinear(*uv) as f64 - vertex[v as usize] as f64;
        sum += d * d;
        n += 1;
    }
    ((sum / n as f64).sqrt(), n)
}

#[test]
fn spot_texture_agrees_with_the_vertex_bake_at_the_vertices() {
    let (rmse, corners) = texture_vs_vertex_rmse(256);
    eprintln!("spot 256² texture vs vertex bake (octree L/12): RMSE {rmse:.5} over {corners} (vertex, uv) pairs");
    assert!(corners > 2900, "{corners}");
    assert!(rmse <= 0.02, "RMSE {rmse}");
}

/// The visibility-correct methods bake textures too (texel points as receivers of their own
/// rays or micro-buffers): same agreement bar; their per-texel noise (256 directions) adds a
/// little.
#[test]
fn spot_texture_agrees_with_the_vertex_bake_for_rays_and_point_based() {
    use obscura::bake::Method;
    for method in [Method::PointBased, Method::Rays] {
        let o = BakeOptions {
            method,
            rays: 256,
            ..BakeOptions::default()
        };
        let (rmse, corners) = texture_vs_vertex_rmse_with(256, &o);
        eprintln!("spot 256² texture vs vertex bake ({method} L/12): RMSE {rmse:.5}");
        assert!(corners > 2900, "{corners}");
        assert!(rmse <= 0.02, "{method}: RMSE {rmse}");
    }
}

/// The agreement improves with the texture's size: the RMSE about halves with each doubling
/// of the side (measured ×0.56 each time). Measured (the octree bake is deterministic, so the
/// machine does not matter): 128² 0.01509, 256² 0.00843, 512² 0.00473,
/// 1024² 0.00265, over 3225 (vertex, UV) pairs; the bounds are 25% above, and each size must
/// be below 0.7 of the previous one. All four sizes take about half a second.
#[test]
fn spot_texture_agreement_improves_with_size() {
    let mut last = f64::INFINITY;
    for (size, measured) in [
        (128, 0.01509),
        (256, 0.00843),
        (512, 0.00473),
        (1024, 0.00265),
    ] {
        let (rmse, n) = texture_vs_vertex_rmse(size);
        eprintln!("spot {size}²: RMSE {rmse:.5} over {n} pairs");
        assert!(n > 2900, "{size}²: {n} pairs");
        assert!(
            rmse <= 1.25 * measured,
            "{size}²: RMSE {rmse:.5}, measured {measured}"
        );
        assert!(
            rmse < 0.7 * last,
            "{size}²: RMSE {rmse:.5} is not below 0.7 × {last:.5} (the next smaller size)"
        );
        last = rmse;
    }
}

#[test]
fn spot_texels_inside_islands_are_all_baked() {
    let mesh = shared_mesh("spot");
    let tex = bake_texture(&mesh, &BakeOptions::default(), &options_256(), &|_, _| {}).unwrap();
    let texels = tex.texture().texels();
    let (w, h) = (256usize, 256usize);
    let mut checked = 0;
    for t in uv_triangles(&mesh).unwrap() {
        let p = t
            .uvs
            .map(|uv| [uv[0] as f64 * w as f64, uv[1] as f64 * h as f64]);
        let area =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]);
        if area == 0.0 {
            continue;
        }
        let lo = [0, 1].map(|a| p[0][a].min(p[1][a]).min(p[2][a]).floor().max(0.0) as usize);
        let hi = [0, 1].map(|a| p[0][a].max(p[1][a]).max(p[2][a]).ceil() as usize);
        for y in lo[1]..hi[1].min(h) {
            for x in lo[0]..hi[0].min(w) {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                // Strictly inside: all three edge functions of one sign, none zero.
                let e: Vec<f64> = (0..3)
                    .map(|k| {
                        let (a, b) = (p[k], p[(k + 1) % 3]);
                        ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
                            * area.signum()
                    })
                    .collect();
                if e.iter().all(|&v| v > 0.0) {
                    let texel = texels[y * w + x];
                    assert_eq!(texel, Texel::Inside, "texel {x} {y}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 10_000, "{checked}");
    let c = tex.counts;
    eprintln!("spot 256²: {c:?}");
    assert_eq!(
        c.texels_inside + c.texels_edge + c.texels_dilated + c.texels_background,
        w * h
    );
    assert!(c.texels_dilated > 0 && c.texels_edge > 0);
    // Baked values are accessibilities; the background is their mean.
    assert!(tex
        .texture()
        .values()
        .iter()
        .all(|v| (0.0..=1.0).contains(v)));
}

#[test]
fn spot_glb_with_occlusion_texture_is_valid_and_round_trips() {
    let mesh = shared_mesh("spot");
    let o = BakeOptions::default();
    let vertex = bake(&mesh, &o).unwrap().accessibility;
    let tex = bake_texture(&mesh, &o, &options_256(), &|_, _| {}).unwrap();
    let png = tex.texture().encode_png(PngDepth::Eight);
    let options = GltfOptions {
        occlusion_png: Some(&png),
        name: Some("spot"),
        bent_normals: None,
    };
    for container in [Container::Glb, Container::Embedded] {
        let bytes = gltf::encode(&mesh, &vertex, container, &options).unwrap();
        gltf::validate(&bytes).unwrap_or_else(|e| panic!("{container:?}: {e:#?}"));
        let (format, name) = match container {
            Container::Glb => (obscura::mesh::Format::Glb, "spot.glb"),
            Container::Embedded => (obscura::mesh::Format::Gltf, "spot.gltf"),
        };
        let back = obscura::mesh::load_bytes(
            &bytes,
            format,
            std::path::Path::new(name),
            &Default::default(),
        )
        .unwrap();
        let n = mesh.positions.len();
        // The input's vertices first, in order (as f32), then the seam copies.
        assert!(back.positions.len() >= n);
        for (a, b) in back.positions.iter().zip(&mesh.positions) {
            for k in 0..3 {
                assert_eq!(a[k], b[k] as f32 as f64);
            }
        }
        assert_eq!(back.triangles.len(), mesh.triangles.len());
        let ao =
            obscura::mesh::gltf::read_float_attribute(&bytes, std::path::Path::new(name), "_AO")
                .unwrap()
                .expect("an _AO attribute");
        assert_eq!(ao.len(), back.positions.len());
        assert_eq!(&ao[..n], &vertex[..]);
        // Same triangles by position and the same UV at every corner.
        let (a_uv, b_uv) = (
            mesh.corner_uvs.as_ref().unwrap(),
            back.corner_uvs.as_ref().unwrap(),
        );
        for (k, (ta, tb)) in uv_triangles(&mesh)
            .unwrap()
            .iter()
            .zip(uv_triangles(&back).unwrap())
            .enumerate()
        {
            assert_eq!(ta.uvs, tb.uvs, "triangle {k}");
            for c in 0..3 {
                assert_eq!(
                    back.positions[tb.vertices[c] as usize],
                    mesh.positions[ta.vertices[c] as usize].map(|x| x as f32 as f64)
                );
            }
        }
        assert_eq!(a_uv.len(), b_uv.len());
    }
}

#[test]
fn a_texture_bake_reports_its_work_to_exactly_its_total() {
    // The texel chunks count estimated pairs under the octree at L/12 and receivers under
    // rays; each chunk is scaled to its share of the whole, which ends exactly at its total
    // and never goes past it, with one or two passes.
    use obscura::bake::{Method, PassCombine};
    use std::sync::Mutex;
    let mesh = shared_mesh("spot");
    let size = TextureOptions {
        width: 64,
        height: 64,
        dilate: 2,
        ..TextureOptions::default()
    };
    for (method, passes) in [(Method::Octree, 1), (Method::Octree, 2), (Method::Rays, 1)] {
        let mut o = BakeOptions::default().with_method(method);
        o.passes = passes;
        o.combine = PassCombine::MeanOfLastTwo;
        o.rays = 16;
        let seen = Mutex::new(Vec::new());
        bake_texture(&mesh, &o, &size, &|d: u64, t: u64| {
            seen.lock().unwrap().push((d, t))
        })
        .unwrap();
        let seen = seen.into_inner().unwrap();
        let total = seen[0].1;
        assert!(
            seen.iter().all(|&(d, t)| t == total && d <= total),
            "{method} {passes}"
        );
        assert_eq!(
            seen.iter().map(|s| s.0).max(),
            Some(total),
            "{method} {passes}"
        );
    }
}
