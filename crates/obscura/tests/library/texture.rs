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
        let o = BakeOptions::default().with_method(method).with_tracer(|t| {
            t.rays = 256;
        });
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
        ..GltfOptions::default()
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
        o.knobs().passes = passes;
        o.knobs().combine = PassCombine::MeanOfLastTwo;
        o.tracer.rays = 16;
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

/// Spot's half on the +x side of its bounding box's middle and that half mirrored across it,
/// both with the half's UVs: a mirrored asset whose two shells share one UV island, as
/// symmetric game assets are laid out. With `wall`, a quad standing beside the +x side (UVs of
/// zero area: it occludes but covers no texel) makes the two sides' AO differ.
fn mirrored_spot(wall: bool) -> obscura::mesh::Mesh {
    let spot = shared_mesh("spot");
    let uvs = spot.corner_uvs.as_ref().unwrap();
    let (lo, hi) = spot.positions.iter().fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(lo, hi), p| {
            (
                std::array::from_fn(|a| lo[a].min(p[a])),
                std::array::from_fn(|a| hi[a].max(p[a])),
            )
        },
    );
    let mid = 0.5 * (lo[0] + hi[0]);
    let n = spot.positions.len() as u32;
    let mut positions = spot.positions.clone();
    positions.extend(
        spot.positions
            .iter()
            .map(|p| [2.0 * mid - p[0], p[1], p[2]]),
    );
    let mut faces: Vec<Vec<u32>> = Vec::new();
    let mut corner_uvs = Vec::new();
    for side in 0..2u32 {
        for w in spot.polygon_starts.windows(2) {
            let (a, b) = (w[0] as usize, w[1] as usize);
            let face = &spot.polygons[a..b];
            let cx = face
                .iter()
                .map(|&v| spot.positions[v as usize][0])
                .sum::<f64>()
                / face.len() as f64;
            if cx < mid {
                continue;
            }
            if side == 0 {
                faces.push(face.to_vec());
                corner_uvs.extend_from_slice(&uvs[a..b]);
            } else {
                // Mirrored, so wound the other way to keep facing out.
                faces.push(face.iter().rev().map(|&v| v + n).collect());
                corner_uvs.extend(uvs[a..b].iter().rev());
            }
        }
    }
    if wall {
        let d = 0.02 * (hi[0] - lo[0]);
        let base = positions.len() as u32;
        let (x, y0, y1, z0, z1) = (hi[0] + d, lo[1] - d, hi[1] + d, lo[2] - d, hi[2] + d);
        positions.extend([[x, y0, z0], [x, y1, z0], [x, y1, z1], [x, y0, z1]]);
        faces.push(vec![base, base + 1, base + 2, base + 3]);
        corner_uvs.extend([[0.0f32, 0.0]; 4]);
    }
    let mut m = obscura::mesh::Mesh::from_polygons(positions, faces);
    m.corner_uvs = Some(corner_uvs);
    m
}

/// The measurement behind the default overlap rule (docs/gltf-and-textures.md): on the
/// mirrored spot, the texture read bilinearly at every (vertex, UV) corner of both shells
/// against each vertex's own AO from the vertex bake, per rule; and what the overlap check
/// (one rasterization) costs against the bake. `--ignored --nocapture` prints the numbers.
#[test]
#[ignore = "measurement: prints the overlap rules' agreement and the check's cost"]
fn overlap_rules_measured_on_mirrored_spot() {
    use obscura::texture::{check_layout, Overlap, UvLayout};
    for wall in [false, true] {
        let mesh = mirrored_spot(wall);
        // The default bake (rays) at an unlimited range, so that the wall reaches the whole
        // +x shell (disk elements would put the wall's occlusion at its four corners).
        let o = BakeOptions::from_preset(
            obscura::bake::Preset::Default,
            obscura::bake::Range::Infinite,
        );
        let vertex = bake(&mesh, &o).unwrap().accessibility;
        let mut seen = HashSet::new();
        let corners: Vec<(usize, [f32; 2])> = uv_triangles(&mesh)
            .unwrap()
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t.vertices[k] as usize, t.uvs[k])))
            .filter(|&(v, uv)| {
                uv != [0.0, 0.0] && !vertex[v].is_nan() && seen.insert((v, uv.map(f32::to_bits)))
            })
            .collect();
        let mut nearest_values: Option<Vec<f32>> = None;
        for rule in [Overlap::Nearest, Overlap::Mean, Overlap::Open] {
            let opts = TextureOptions {
                layout: UvLayout {
                    overlap: rule,
                    ..UvLayout::default()
                },
                ..options_256()
            };
            let t0 = std::time::Instant::now();
            let counts = check_layout(&mesh, &opts).unwrap();
            let check = t0.elapsed().as_secs_f64();
            let t0 = std::time::Instant::now();
            let tex = bake_texture(&mesh, &o, &opts, &|_, _| {}).unwrap();
            let baked = t0.elapsed().as_secs_f64();
            let errors: Vec<f64> = corners
                .iter()
                .map(|&(v, uv)| (tex.texture().sample_bilinear(uv) - vertex[v]) as f64)
                .collect();
            let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
            let mae = errors.iter().map(|e| e.abs()).sum::<f64>() / errors.len() as f64;
            let max = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            let over = errors.iter().filter(|e| e.abs() > 0.05).count();
            let values = tex.texture().values().to_vec();
            let changed = nearest_values
                .as_ref()
                .map_or(0, |n| n.iter().zip(&values).filter(|(a, b)| a != b).count());
            println!(
                "wall {wall} {:>7}: {} corners, {} shared texels ({changed} differ from nearest): \
                 RMSE {rmse:.4} MAE {mae:.4} max {max:.4} >0.05: {over}; check {check:.3} s, \
                 bake {baked:.3} s",
                rule.name(),
                corners.len(),
                counts.overlapping_texels
            );
            nearest_values.get_or_insert(values);
        }
    }
}

/// The cost of the overlap check on big layouts: 20 copies of spot side by side sharing one UV
/// layout (117k triangles, every island reused 20 times), and spot's UVs tiled 8 × 8 under
/// REPEAT; rasterization (the check) against the whole bake at 512².
#[test]
#[ignore = "measurement: prints the overlap check's cost"]
fn overlap_check_cost_on_big_and_tiled_layouts() {
    use obscura::texture::{check_layout, UvLayout, Wrap};
    let spot = shared_mesh("spot");
    let copies = 20;
    let n = spot.positions.len() as u32;
    let mut positions = Vec::new();
    let mut faces: Vec<Vec<u32>> = Vec::new();
    let mut uvs = Vec::new();
    for c in 0..copies {
        positions.extend(
            spot.positions
                .iter()
                .map(|p| [p[0] + 2.0 * c as f64, p[1], p[2]]),
        );
        for w in spot.polygon_starts.windows(2) {
            let (a, b) = (w[0] as usize, w[1] as usize);
            faces.push(spot.polygons[a..b].iter().map(|&v| v + c * n).collect());
            uvs.extend_from_slice(&spot.corner_uvs.as_ref().unwrap()[a..b]);
        }
    }
    let mut reused = obscura::mesh::Mesh::from_polygons(positions, faces);
    reused.corner_uvs = Some(uvs);
    let mut tiled = spot.clone();
    for uv in tiled.corner_uvs.as_mut().unwrap() {
        *uv = uv.map(|c| c * 8.0);
    }
    for (name, mesh, wrap) in [
        ("reused x20", &reused, Wrap::ClampToEdge),
        ("tiled 8x8", &tiled, Wrap::Repeat),
    ] {
        let opts = TextureOptions {
            width: 512,
            height: 512,
            layout: UvLayout {
                wrap: [wrap; 2],
                ..UvLayout::default()
            },
            ..TextureOptions::default()
        };
        let t0 = std::time::Instant::now();
        let counts = check_layout(mesh, &opts).unwrap();
        let check = t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let tex = bake_texture(mesh, &BakeOptions::default(), &opts, &|_, _| {}).unwrap();
        let baked = t0.elapsed().as_secs_f64();
        println!(
            "{name}: {} triangles, {} shared texels; check {check:.3} s, whole texture bake {baked:.3} s ({} inside)",
            mesh.triangles.len(),
            counts.overlapping_texels,
            tex.counts.texels_inside
        );
    }
}

/// A glTF asset of one material (our own spot GLB) is one texture set of every face, and the
/// bake of that set is the single map over the whole mesh, bit for bit: the per-set path
/// leaves a one-set asset's texture as it was.
#[test]
fn a_one_material_gltf_is_one_texture_set_baked_as_the_whole_map() {
    let mesh = shared_mesh("spot");
    let o = BakeOptions::default();
    let vertex = bake(&mesh, &o).unwrap().accessibility;
    let small = TextureOptions {
        width: 64,
        height: 64,
        dilate: 4,
        ..TextureOptions::default()
    };
    let png = bake_texture(&mesh, &o, &small, &|_, _| {})
        .unwrap()
        .texture()
        .encode_png(PngDepth::Eight);
    let options = GltfOptions {
        occlusion_png: Some(&png),
        name: Some("spot"),
        ..GltfOptions::default()
    };
    let bytes = gltf::encode(&mesh, &vertex, Container::Glb, &options).unwrap();
    let (loaded, source) = obscura::mesh::gltf::parse_with_source(
        &bytes,
        std::path::Path::new("spot.glb"),
        true,
        &Default::default(),
    )
    .unwrap();
    let sets = source.texture_sets(&loaded);
    assert_eq!(sets.len(), 1);
    let all: Vec<u32> = (0..loaded.face_count() as u32).collect();
    assert_eq!(sets[0].faces, all);
    assert_eq!(sets[0].largest_image, Some((64, 64)), "the occlusion image");
    let whole = bake_texture(&loaded, &o, &small, &|_, _| {}).unwrap();
    let set = obscura::texture::bake_texture_of_faces(
        &loaded,
        &sets[0].faces,
        &o,
        &small,
        obscura::texture::TextureMap::Ao,
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(set.counts, whole.counts);
    assert_eq!(
        obscura::testing::bits(set.texture().values()),
        obscura::testing::bits(whole.texture().values())
    );
}

/// Coarse to fine (the default with the ray tracer, `Refine::Auto`) against every texel
/// traced, on spot at 512²: most texels are interpolated, every traced texel holds exactly
/// its value in the map of every texel (rays seeded by position), the map is the same on one
/// thread and two, and it stays within the two maps' noise of the map of every texel.
#[test]
fn coarse_to_fine_traces_few_texels_and_keeps_the_map() {
    use obscura::testing::scenes::on_threads;
    use obscura::texture::Refine;
    let mesh = shared_mesh("spot");
    // The command line's default bake: 128 spiral rays at L/12.
    let o = BakeOptions::from_preset(
        obscura::bake::Preset::Default,
        obscura::bake::Range::Relative(1.0 / 12.0),
    );
    let none = &|_: u64, _: u64| {};
    let opts = |refine| TextureOptions {
        width: 512,
        height: 512,
        dilate: 0,
        refine,
        ..TextureOptions::default()
    };
    let every = bake_texture(&mesh, &o, &opts(Refine::Every), none).unwrap();
    let coarse = on_threads(1, || bake_texture(&mesh, &o, &opts(Refine::Auto), none)).unwrap();
    let coarse2 = on_threads(2, || bake_texture(&mesh, &o, &opts(Refine::Auto), none)).unwrap();
    let (e, c) = (every.texture(), coarse.texture());
    assert_eq!(
        obscura::testing::scenes::bits(c.values()),
        obscura::testing::scenes::bits(coarse2.texture().values())
    );
    let baked = coarse.counts.texels_inside + coarse.counts.texels_edge;
    assert_eq!(every.counts.texels_interpolated, 0);
    assert_eq!(every.counts.texels_inside + every.counts.texels_edge, baked);
    let interpolated = coarse.counts.texels_interpolated;
    let (mut same, mut sum, mut n) = (0usize, 0.0f64, 0usize);
    for i in 0..e.values().len() {
        if e.texels()[i].is_baked() {
            same += (e.values()[i].to_bits() == c.values()[i].to_bits()) as usize;
            let d = (e.values()[i] - c.values()[i]) as f64;
            sum += d * d;
            n += 1;
        }
    }
    let rmse = (sum / n as f64).sqrt();
    eprintln!("spot 512²: {interpolated} of {baked} texels interpolated, RMSE {rmse:.4} against every texel traced");
    assert!(interpolated * 2 > baked, "{interpolated} of {baked}");
    assert!(
        same >= baked - interpolated,
        "{same} {baked} {interpolated}"
    );
    assert!(rmse < 0.01, "{rmse}");
}

/// With the disk methods `Refine::Auto` traces every texel: their maps are those of
/// `Refine::Every`, bit for bit.
#[test]
fn coarse_to_fine_leaves_the_disk_methods_maps_alone() {
    use obscura::bake::Method;
    use obscura::texture::Refine;
    let mesh = shared_mesh("spot");
    let o = BakeOptions::default().with_method(Method::Octree);
    let none = &|_: u64, _: u64| {};
    let opts = |refine| TextureOptions {
        width: 64,
        height: 64,
        refine,
        ..TextureOptions::default()
    };
    let every = bake_texture(&mesh, &o, &opts(Refine::Every), none).unwrap();
    let auto = bake_texture(&mesh, &o, &opts(Refine::Auto), none).unwrap();
    assert_eq!(auto.counts.texels_interpolated, 0);
    assert_eq!(
        obscura::testing::scenes::bits(auto.texture().values()),
        obscura::testing::scenes::bits(every.texture().values())
    );
}
