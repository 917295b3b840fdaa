//! Atlases and transfer baking on a shared mesh against its own decimated copy.

use obscura::bake::transfer::{bake_transfer, Cage, Transfer, TransferOptions};
use obscura::bake::{self, BakeOptions, Job, Quantity};
use obscura::mesh::atlas::{unwrap, AtlasOptions};
use obscura::mesh::simplify::decimate;
use obscura::mesh::Mesh;
use obscura::testing::shared_mesh;
use obscura::texture::{self, TextureOptions, UvLayout};

const NONE: &dyn obscura::progress::Monitor = &|_: u64, _: u64| {};

fn rmse(a: &[f32], b: &[f32]) -> f64 {
    let s: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
    (s / a.len() as f64).sqrt()
}

#[test]
fn a_decimated_teapot_takes_its_high_polys_ao_exactly_at_the_vertices_it_kept() {
    let high = shared_mesh("teapot");
    let low = decimate(&high, 0.2);
    assert!(low.triangles.len() * 4 < high.triangles.len());
    // Rays: each receiver's value depends only on it (position, normal, ray seed), so a LOW
    // vertex on a HIGH vertex gets exactly that vertex's direct bake.
    let rays = BakeOptions::default().with_method(obscura::bake::Method::Rays);
    let direct = bake::bake(&high, &rays).unwrap().accessibility;
    let t = bake_transfer(&low, &high, &rays, &TransferOptions::default(), NONE).unwrap();
    for (k, p) in low.positions.iter().enumerate() {
        let same = (0..high.positions.len()).filter(|&j| high.positions[j] == *p);
        assert!(
            same.into_iter()
                .any(|j| direct[j].to_bits() == t.accessibility[k].to_bits()),
            "rays: low vertex {k} is not bit for bit its HIGH vertex's bake"
        );
    }
    // The octree (the library's default options): the disk sum over a receiver group's emitter
    // spans, whose order depends on the group — octree leaves in a vertex bake, 32 Morton
    // neighbours for arbitrary receivers — so the f64 sum can differ in the last bit (measured:
    // 1 ulp at 45 of 853 vertices): bit for bit at almost all, within 1e-6 at all.
    let o = BakeOptions::default();
    let direct = bake::bake(&high, &o).unwrap().accessibility;
    let t = bake_transfer(&low, &high, &o, &TransferOptions::default(), NONE).unwrap();
    assert_eq!(t.accessibility.len(), low.positions.len());
    // Decimation keeps vertices where they were: every LOW vertex is on a HIGH vertex.
    assert_eq!(t.counts.on_high_vertices, t.counts.samples);
    let mut exact = 0;
    for (k, p) in low.positions.iter().enumerate() {
        let same: Vec<usize> = (0..high.positions.len())
            .filter(|&j| high.positions[j] == *p)
            .collect();
        let d = same
            .iter()
            .map(|&j| (direct[j] - t.accessibility[k]).abs())
            .fold(f32::INFINITY, f32::min);
        assert!(d <= 1e-6, "low vertex {k}: off by {d}");
        exact += (d == 0.0) as usize;
    }
    eprintln!(
        "decimated teapot: {exact} of {} vertices bit-identical",
        low.positions.len()
    );
    assert!(exact * 100 >= 90 * low.positions.len(), "{exact}");
}

/// LOW laid out in a new atlas, its texture baked from HIGH, against HIGH's direct bake at
/// HIGH's closest points to the texels' LOW points (the same ray seeds): they agree up to
/// where the segment along LOW's normal and the closest point find different places.
#[test]
fn a_transfer_texture_is_close_to_the_high_polys_direct_bake_at_the_same_points() {
    let high = shared_mesh("teapot");
    let low = decimate(&high, 0.2);
    let size = 256;
    let (low, stats) = unwrap(
        &low,
        &AtlasOptions {
            resolution: size,
            padding: 2,
        },
    )
    .unwrap();
    assert!(stats.charts > 1);
    let o = BakeOptions::default();
    let tex = TextureOptions {
        width: size,
        height: size,
        dilate: 2,
        layout: UvLayout {
            overlap: obscura::texture::Overlap::Nearest,
            ..UvLayout::default()
        },
        ..TextureOptions::default()
    };
    let transfer = Transfer::new(&high, Cage::Auto.distance(low.scene_length())).unwrap();
    let (baked, counts) = texture::bake_texture_transfer(&low, &transfer, &o, &tex, NONE).unwrap();
    let samples = texture::texel_samples(&low, &tex).unwrap();
    assert_eq!(counts.samples, samples.texels.len());
    assert!(counts.hits * 100 > 95 * counts.samples, "{counts:?}");
    let ids: Vec<u32> = (0..samples.points.len() as u32).collect();
    let r = transfer.closest_receivers(&samples.points, &ids);
    let job = Job::new(&high, &transfer.elements, &r, NONE);
    let direct = bake::bake_receivers_on_mesh(job, &o, Quantity::Ao)
        .unwrap()
        .values;
    let got: Vec<f32> = samples
        .texels
        .iter()
        .map(|&i| baked.texture().values()[i])
        .collect();
    let e = rmse(&got, &direct);
    assert!(e < 0.02, "RMSE {e}");
    // A wrong correspondence is far worse: the direct values of other texels.
    let mut shifted = direct.clone();
    shifted.rotate_left(direct.len() / 3);
    assert!(rmse(&got, &shifted) > 5.0 * e.max(0.005));
    // And the texture is not blank.
    let (lo, hi) = got
        .iter()
        .fold((1.0f32, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(lo < 0.5 && hi > 0.95, "{lo} {hi}");
}

/// A mesh with UVs transferred onto itself: texels find their own surface at distance 0, so
/// the texture is its direct texture bake up to rounding in the correspondence.
#[test]
fn a_textured_mesh_transferred_onto_itself_is_its_direct_texture_bake() {
    let m: Mesh = shared_mesh("spot");
    let o = BakeOptions::default();
    let tex = TextureOptions {
        width: 128,
        height: 128,
        dilate: 2,
        ..TextureOptions::default()
    };
    let direct = texture::bake_texture(&m, &o, &tex, NONE).unwrap();
    let transfer = Transfer::new(&m, Cage::Auto.distance(m.scene_length())).unwrap();
    let (t, counts) = texture::bake_texture_transfer(&m, &transfer, &o, &tex, NONE).unwrap();
    // A texel whose segments slip through the crack between two triangles by rounding falls
    // back to the closest point: the same place.
    assert!(counts.fallbacks * 1000 <= counts.samples, "{counts:?}");
    let (a, b) = (direct.texture().values(), t.texture().values());
    let same = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.to_bits() == y.to_bits())
        .count();
    let max = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    eprintln!(
        "self-transfer texture: {same} of {} texels bit-identical, max |d| {max}",
        a.len()
    );
    assert!(same * 100 >= 99 * a.len(), "{same} of {}", a.len());
    assert!(max <= 0.05, "{max}");
}
