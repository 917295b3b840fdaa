//! The ray tracer seeds each receiver from its position and normal, not its index: a mesh
//! whose vertices are reordered, or whose unused vertices are dropped, bakes to the same bits
//! at the same points (AO, bent normals, thickness, with or without a tolerance).

use obscura::bake::{bake_thickness, bake_with_bent_normals, BakeOptions, Preset, Range};
use obscura::mesh::Mesh;
use obscura::testing::shared_mesh;

/// `mesh` with its vertices renumbered: `new[v]` is vertex `v`'s new index, or `None` to drop
/// it (only for vertices no face uses). Faces keep their order and their corners' order, so
/// the triangles and every vertex normal are the same.
fn renumbered(mesh: &Mesh, new: &[Option<u32>]) -> Mesh {
    let count = new.iter().flatten().count();
    let mut positions = vec![[0.0; 3]; count];
    for (v, n) in new.iter().enumerate() {
        if let Some(n) = n {
            positions[*n as usize] = mesh.positions[v];
        }
    }
    let faces: Vec<Vec<u32>> = (0..mesh.face_count())
        .map(|f| {
            mesh.face(f)
                .iter()
                .map(|&v| new[v as usize].expect("a used vertex is kept"))
                .collect()
        })
        .collect();
    let m = Mesh::from_polygons(positions, faces);
    assert_eq!(m.triangles.len(), mesh.triangles.len());
    m
}

/// A random permutation of `n` (Fisher–Yates with a fixed LCG).
fn shuffled(n: usize, seed: u64) -> Vec<Option<u32>> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut x = seed;
    for i in (1..n).rev() {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        order.swap(i, (x >> 33) as usize % (i + 1));
    }
    order.into_iter().map(Some).collect()
}

/// Vertex `v`'s value of the original bake equals its renumbered vertex's, bit for bit.
fn same_at_the_same_points<T: Copy + PartialEq + std::fmt::Debug>(
    what: &str,
    a: &[T],
    b: &[T],
    new: &[Option<u32>],
    bits: impl Fn(T) -> Vec<u32>,
) {
    let mut compared = 0;
    for (v, n) in new.iter().enumerate() {
        if let Some(n) = n {
            assert_eq!(
                bits(a[v]),
                bits(b[*n as usize]),
                "{what}: vertex {v} (now {n}): {:?} vs {:?}",
                a[v],
                b[*n as usize]
            );
            compared += 1;
        }
    }
    assert!(compared > 0);
}

fn f32_bits(x: f32) -> Vec<u32> {
    vec![x.to_bits()]
}

fn vec_bits(x: [f32; 3]) -> Vec<u32> {
    x.map(f32::to_bits).to_vec()
}

/// The default preset (rays, spiral, 128), a Hammersley one and a tolerance bake.
fn ray_options() -> Vec<BakeOptions> {
    let mut v = Vec::new();
    for range in [Range::PAPER, Range::Infinite] {
        v.push(BakeOptions::from_preset(Preset::Default, range));
        v.push(BakeOptions::from_preset(Preset::Balanced, range));
        v.push(
            BakeOptions::from_preset(Preset::Default, range).with_tracer(|t| {
                t.tolerance = Some(0.02);
            }),
        );
    }
    v
}

#[test]
fn shuffled_vertices_bake_to_the_same_values_at_the_same_points() {
    for name in ["teapot", "suzanne", "cow"] {
        let mesh = shared_mesh(name);
        let new = shuffled(mesh.positions.len(), 7);
        let other = renumbered(&mesh, &new);
        for o in ray_options() {
            let a = obscura::bake(&mesh, &o).unwrap().accessibility;
            let b = obscura::bake(&other, &o).unwrap().accessibility;
            let what = format!(
                "{name} {} {:?} {:?}",
                o.range, o.tracer.sampler, o.tracer.tolerance
            );
            same_at_the_same_points(&what, &a, &b, &new, f32_bits);
        }
    }
}

#[test]
fn dropping_unused_vertices_keeps_the_values_of_the_others() {
    // The bunny's 1,113 unused vertices lie inside the bounding box of the used ones, so the
    // frame, and with it every receiver's position and normal, is unchanged.
    let mesh = shared_mesh("stanford-bunny");
    let mut used = vec![false; mesh.positions.len()];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    assert_eq!(used.iter().filter(|&&u| !u).count(), 1113);
    let mut next = 0;
    let new: Vec<Option<u32>> = used
        .iter()
        .map(|&u| {
            u.then(|| {
                next += 1;
                next - 1
            })
        })
        .collect();
    let other = renumbered(&mesh, &new);
    assert_eq!(other.bounds(), mesh.bounds());
    for range in [Range::PAPER, Range::Infinite] {
        let o = BakeOptions::from_preset(Preset::Default, range);
        let a = obscura::bake(&mesh, &o).unwrap().accessibility;
        let b = obscura::bake(&other, &o).unwrap().accessibility;
        same_at_the_same_points(&format!("bunny {range}"), &a, &b, &new, f32_bits);
    }
}

#[test]
fn bent_normals_and_thickness_follow_the_points_too() {
    let mesh = shared_mesh("teapot");
    let new = shuffled(mesh.positions.len(), 11);
    let other = renumbered(&mesh, &new);
    for o in ray_options() {
        let what = format!(
            "teapot {} {:?} {:?}",
            o.range, o.tracer.sampler, o.tracer.tolerance
        );
        let (ra, ba) = bake_with_bent_normals(&mesh, &o, &|_, _| {}).unwrap();
        let (rb, bb) = bake_with_bent_normals(&other, &o, &|_, _| {}).unwrap();
        same_at_the_same_points(&what, &ra.accessibility, &rb.accessibility, &new, f32_bits);
        same_at_the_same_points(&what, &ba.directions, &bb.directions, &new, vec_bits);
        let ta = bake_thickness(&mesh, &o, &|_, _| {}).unwrap().values;
        let tb = bake_thickness(&other, &o, &|_, _| {}).unwrap().values;
        same_at_the_same_points(&what, &ta, &tb, &new, f32_bits);
    }
}

#[test]
fn coincident_vertices_with_equal_normals_get_equal_values() {
    // The suzanne mesh twice over, the copy's vertices after the original's (as an unwelded
    // export may hold them): each vertex and its copy have the same position and normal, so
    // the same rays and the same value (under seeding by index they differed).
    let mesh = shared_mesh("suzanne");
    let n = mesh.positions.len() as u32;
    let mut positions = mesh.positions.clone();
    positions.extend_from_slice(&mesh.positions);
    let faces: Vec<Vec<u32>> = (0..mesh.face_count())
        .map(|f| mesh.face(f).to_vec())
        .chain((0..mesh.face_count()).map(|f| mesh.face(f).iter().map(|&v| v + n).collect()))
        .collect();
    let twice = Mesh::from_polygons(positions, faces);
    let o = BakeOptions::from_preset(Preset::Default, Range::PAPER);
    let v = obscura::bake(&twice, &o).unwrap().accessibility;
    let (a, b) = v.split_at(n as usize);
    assert_eq!(
        a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert!(a.iter().any(|&x| x < 0.5));
}
