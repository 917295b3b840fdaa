//! Where a picture of a mesh is taken from when the caller names no camera: the mesh's up axis
//! (from its file's convention where it has one, else guessed from its shape) and a view around
//! it, by name (front, back, left, right, top, iso) or by azimuth and elevation.
//!
//! Frames: a y-up mesh faces +z (its right is +x), a z-up mesh faces −y (as scanned busts such
//! as nefertiti do; its right is +x). Azimuth turns the eye from the front towards the right,
//! elevation raises it towards the up axis; `iso`, the default, is the front three-quarter view
//! of [`super::Camera::default_view`] (35° round, 25° up).

use super::camera::{Aim, Camera, DEFAULT_FOV_DEG};
use crate::math::{cross, length, sub, V3};
use crate::mesh::Mesh;

/// The axis that points up in a mesh's own frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpAxis {
    Y,
    Z,
}

impl UpAxis {
    /// (up, front, right): the unit directions of the frame.
    fn frame(self) -> (V3, V3, V3) {
        match self {
            UpAxis::Y => ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
            UpAxis::Z => ([0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]),
        }
    }

    fn index(self) -> usize {
        match self {
            UpAxis::Y => 1,
            UpAxis::Z => 2,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            UpAxis::Y => "y",
            UpAxis::Z => "z",
        }
    }
}

/// A named view around the up axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewName {
    Front,
    Back,
    Left,
    Right,
    Top,
    /// The front three-quarter view from the right and above (the default).
    Iso,
}

impl ViewName {
    pub const ALL: [ViewName; 6] = [
        ViewName::Front,
        ViewName::Back,
        ViewName::Left,
        ViewName::Right,
        ViewName::Top,
        ViewName::Iso,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ViewName::Front => "front",
            ViewName::Back => "back",
            ViewName::Left => "left",
            ViewName::Right => "right",
            ViewName::Top => "top",
            ViewName::Iso => "iso",
        }
    }

    /// (azimuth, elevation) in degrees.
    pub fn angles(self) -> (f64, f64) {
        match self {
            ViewName::Front => (0.0, 0.0),
            ViewName::Back => (180.0, 0.0),
            ViewName::Left => (-90.0, 0.0),
            ViewName::Right => (90.0, 0.0),
            ViewName::Top => (0.0, 90.0),
            ViewName::Iso => (35.0, 25.0),
        }
    }
}

impl std::str::FromStr for ViewName {
    type Err = String;
    fn from_str(s: &str) -> Result<ViewName, String> {
        ViewName::ALL
            .into_iter()
            .find(|v| v.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                format!("unknown view {s:?} (expected front, back, left, right, top or iso)")
            })
    }
}

/// The up axis of `mesh` and why: glTF's is +y by the specification; for the other formats
/// (which have no convention) it is guessed by [`guess_up_axis`].
pub fn up_axis(mesh: &Mesh) -> (UpAxis, &'static str) {
    let format = mesh.info.format.to_ascii_lowercase();
    if format.contains("gltf") || format.contains("glb") {
        return (UpAxis::Y, "glTF is y-up");
    }
    guess_up_axis(mesh)
}

/// Guesses whether `mesh` stands on y or on z, and says by what:
/// 1. a flat base: the area of the triangles lying in a thin slab (1% of the extent) at the
///    low or high end of y and of z with their normal along that axis; the axis with the
///    larger such area (at least 1% of the mesh's area) is up (a pedestal, a teapot's bottom);
/// 2. otherwise a flat extent: an axis at most half as long as each of the other two is up (a
///    terrain); merely the shortest is not enough — a cow's width is a third of its length but
///    over half its height, and a cow stands on y;
/// 3. otherwise y, the most common convention.
pub fn guess_up_axis(mesh: &Mesh) -> (UpAxis, &'static str) {
    let (lo, hi) = mesh.bounds();
    let extent = sub(hi, lo);
    if !extent.iter().all(|e| e.is_finite()) {
        return (UpAxis::Y, "default");
    }
    let mut total = 0.0f64;
    let mut base = [0.0f64; 3];
    for t in &mesh.triangles {
        let p = t.map(|i| mesh.positions[i as usize]);
        let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        let twice_area = length(n);
        if !(twice_area > 0.0 && twice_area.is_finite()) {
            continue;
        }
        total += twice_area;
        for axis in [1, 2] {
            let slab = 0.01 * extent[axis];
            let along = (n[axis] / twice_area).abs() > 0.95;
            let at = |end: f64| p.iter().all(|q| (q[axis] - end).abs() <= slab);
            if along && (at(lo[axis]) || at(hi[axis])) {
                base[axis] += twice_area;
            }
        }
    }
    let (y, z) = (base[1], base[2]);
    if y.max(z) >= 0.01 * total && y != z {
        return if z > y {
            (UpAxis::Z, "a flat base across z")
        } else {
            (UpAxis::Y, "a flat base across y")
        };
    }
    for up in [UpAxis::Z, UpAxis::Y] {
        let e = extent[up.index()];
        let mut other = (0..3).filter(|&a| a != up.index()).map(|a| extent[a]);
        if other.all(|o| e <= 0.5 * o) {
            return (up, "the flattest extent");
        }
    }
    (UpAxis::Y, "default")
}

/// A perspective camera fitted to `points` ([`Camera::fit`]), looking from `azimuth_deg`
/// (from the front towards the right) and `elevation_deg` (towards `up`) at the mesh.
pub fn camera_around(
    points: &[[f64; 3]],
    up: UpAxis,
    azimuth_deg: f64,
    elevation_deg: f64,
    aspect: f64,
) -> Camera {
    let (u, front, right) = up.frame();
    let (az, el) = (
        azimuth_deg.to_radians(),
        elevation_deg.clamp(-90.0, 90.0).to_radians(),
    );
    let horizontal: V3 = std::array::from_fn(|a| az.sin() * right[a] + az.cos() * front[a]);
    // From the target towards the eye, then the view direction the other way.
    let toward_eye: V3 = std::array::from_fn(|a| el.cos() * horizontal[a] + el.sin() * u[a]);
    // Looking (nearly) straight down or up, the picture's up is the far side of the mesh.
    let image_up = if el.cos() < 0.2 {
        horizontal.map(|c| -c * el.sin().signum())
    } else {
        u
    };
    let aim = Aim {
        view_dir: toward_eye.map(|c| -c),
        up: image_up,
    };
    Camera::fit(points, aim, DEFAULT_FOV_DEG, aspect)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{dot, normalize};

    fn view_dir(c: &Camera) -> V3 {
        normalize(sub(c.target, c.eye)).unwrap()
    }

    #[test]
    fn iso_is_the_default_three_quarter_view() {
        let points = crate::testing::uv_sphere(1.0, 8, 16, false).positions;
        let (az, el) = ViewName::Iso.angles();
        let ours = camera_around(&points, UpAxis::Y, az, el, 4.0 / 3.0);
        let default = Camera::default_fit(&points, 4.0 / 3.0);
        assert!(dot(view_dir(&ours), view_dir(&default)) > 1.0 - 1e-9);
    }

    #[test]
    fn named_views_look_from_where_they_say() {
        let points = crate::testing::uv_sphere(1.0, 8, 16, false).positions;
        let at = |up, v: ViewName| {
            let (az, el) = v.angles();
            view_dir(&camera_around(&points, up, az, el, 1.0))
        };
        let close = |a: V3, b: V3| dot(a, b) > 1.0 - 1e-9;
        // y up: the front is +z, so the front view looks along −z.
        assert!(close(at(UpAxis::Y, ViewName::Front), [0.0, 0.0, -1.0]));
        assert!(close(at(UpAxis::Y, ViewName::Back), [0.0, 0.0, 1.0]));
        assert!(close(at(UpAxis::Y, ViewName::Right), [-1.0, 0.0, 0.0]));
        assert!(close(at(UpAxis::Y, ViewName::Left), [1.0, 0.0, 0.0]));
        assert!(close(at(UpAxis::Y, ViewName::Top), [0.0, -1.0, 0.0]));
        // z up: the front is −y; top looks down −z.
        assert!(close(at(UpAxis::Z, ViewName::Front), [0.0, 1.0, 0.0]));
        assert!(close(at(UpAxis::Z, ViewName::Top), [0.0, 0.0, -1.0]));
        for v in ViewName::ALL {
            assert_eq!(v.name().parse::<ViewName>(), Ok(v));
            let c = camera_around(&points, UpAxis::Z, v.angles().0, v.angles().1, 1.0);
            assert!(crate::math::is_finite(c.eye), "{v:?}");
        }
        assert!("sideways".parse::<ViewName>().is_err());
    }

    /// An axis-aligned box, wound outwards.
    fn cuboid(lo: V3, hi: V3) -> Mesh {
        let p = (0..8)
            .map(|i| {
                let pick = |bit: usize, a: usize| if i >> bit & 1 == 1 { hi[a] } else { lo[a] };
                [pick(0, 0), pick(1, 1), pick(2, 2)]
            })
            .collect();
        let quads = vec![
            [0u32, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        Mesh::from_polygons(p, quads)
    }

    /// A tall box on a thin, wide pedestal, standing on `up`.
    fn pedestal(up: UpAxis) -> Mesh {
        let mut m = crate::testing::merge(
            &cuboid([-1.0, -0.05, -1.0], [1.0, 0.0, 1.0]),
            &cuboid([-0.3, 0.0, -0.3], [0.3, 2.0, 0.3]),
        );
        if up == UpAxis::Z {
            // (x, y, z) → (x, −z, y): y-up becomes z-up, still right-handed.
            for p in &mut m.positions {
                *p = [p[0], -p[2], p[1]];
            }
        }
        m
    }

    #[test]
    fn a_mesh_standing_on_a_flat_base_is_guessed_upright() {
        assert_eq!(guess_up_axis(&pedestal(UpAxis::Y)).0, UpAxis::Y);
        assert_eq!(guess_up_axis(&pedestal(UpAxis::Z)).0, UpAxis::Z);
        // A bumpy terrain in the xy plane has no flat base: its flattest extent is z.
        let mut t = crate::mesh::synthetic::terrain(2_500);
        let (lo, hi) = t.bounds();
        let flat = (0..3)
            .min_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap();
        if flat != 2 {
            for p in &mut t.positions {
                p.swap(flat, 2);
            }
        }
        assert_eq!(guess_up_axis(&t).0, UpAxis::Z);
        // A long body, narrower than it is tall (a cow's proportions): shortest is not flat.
        let mut body = crate::testing::uv_sphere(1.0, 12, 24, false);
        for p in &mut body.positions {
            *p = [p[0], 0.6 * p[1], 0.33 * p[2]];
        }
        assert_eq!(guess_up_axis(&body), (UpAxis::Y, "default"));
        // A glTF mesh is y-up whatever its shape.
        let mut z = pedestal(UpAxis::Z);
        z.info.format = "glb".into();
        assert_eq!(up_axis(&z), (UpAxis::Y, "glTF is y-up"));
    }

    #[test]
    fn the_shared_teapot_is_y_up_and_nefertiti_z_up() {
        for name in ["teapot", "cow"] {
            assert_eq!(
                guess_up_axis(&crate::testing::shared_mesh(name)).0,
                UpAxis::Y,
                "{name}"
            );
        }
        assert_eq!(
            guess_up_axis(&crate::testing::shared_mesh("nefertiti")).0,
            UpAxis::Z
        );
    }
}
