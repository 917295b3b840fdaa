//! Cameras: where a picture is taken from, and how a 3-D point maps to the image plane.
//!
//! A [`Camera`] is a look-at frame (eye, target, up) plus a [`Projection`] (pinhole perspective
//! or orthographic), the image aspect ratio and a near plane. Two ways to aim it at a mesh:
//! - [`Camera::framing`] places the eye so that a bounding box's circumscribed sphere fits the
//!   view with a small margin — the same distance from every direction (turntables);
//! - [`Camera::fit`] places it as close as the actual points allow, so the mesh fills the view.
//!
//! [`Camera::default_view`] / [`Camera::default_fit`] are the three-quarter view from the
//! front-right-above used when the caller has no opinion (y up; `_z_up` variants for z-up
//! meshes such as scanned busts). The math is the usual OpenGL-style look-at and projection (right-handed, the camera
//! looks along −z of its own frame), without the 4×4 matrices.
//!
//! Every constructor sanitizes its input (zero or non-finite directions, an `up` parallel to the
//! view direction, empty bounds, a bad aspect): the result is always a usable camera, never NaN.

use crate::math::{add, cross, dot, is_finite, length, normalize, scale, sub, V3};

/// How view-space points map onto the image plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Pinhole perspective with the given vertical field of view in degrees (used clamped to
    /// [1°, 170°]).
    Perspective { fov_y_deg: f64 },
    /// Parallel projection showing `half_height` mesh units above and below the view axis.
    Orthographic { half_height: f64 },
}

/// Which way a camera looks: the view direction (from the eye towards the scene) and roughly
/// up in the picture (only its part orthogonal to the view direction counts), as
/// [`Camera::framing`] and [`Camera::fit`] take it. A zero `view_dir` looks along −z; an `up`
/// parallel to it is replaced by another axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aim {
    pub view_dir: [f64; 3],
    pub up: [f64; 3],
}

impl Aim {
    /// The view of [`Camera::default_view`]: from 35° right of the front (+z) and 25° up, y up.
    pub fn three_quarter() -> Aim {
        let (az, el) = (35f64.to_radians(), 25f64.to_radians());
        Aim {
            view_dir: [-az.sin() * el.cos(), -el.sin(), -az.cos() * el.cos()],
            up: [0.0, 1.0, 0.0],
        }
    }

    /// The view of [`Camera::default_view_z_up`]: from 35° right of the front (−y) and 20° up,
    /// z up.
    pub fn three_quarter_z_up() -> Aim {
        let (az, el) = (35f64.to_radians(), 20f64.to_radians());
        Aim {
            view_dir: [-az.sin() * el.cos(), az.cos() * el.cos(), -el.sin()],
            up: [0.0, 0.0, 1.0],
        }
    }

    /// The view direction, unit length (−z for a zero or non-finite one).
    fn dir(self) -> V3 {
        normalize(self.view_dir).unwrap_or([0.0, 0.0, -1.0])
    }
}

/// A camera: a look-at frame, a projection, the image aspect ratio and the near plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    /// Roughly up in the picture; only its part orthogonal to the view direction counts.
    pub up: [f64; 3],
    pub projection: Projection,
    /// Image width / height.
    pub aspect: f64,
    /// Distance from the eye, along the view direction, below which geometry is clipped away.
    pub near: f64,
}

/// The fraction by which [`Camera::framing`] enlarges the bounding sphere (the margin).
pub const FRAMING_MARGIN: f64 = 1.06;

/// The fraction by which [`Camera::fit`] narrows the field of view it fits points into.
pub const FIT_MARGIN: f64 = 1.08;

/// Vertical field of view of [`Camera::default_view`], degrees.
pub const DEFAULT_FOV_DEG: f64 = 30.0;

impl Camera {
    /// A camera at `eye` looking at `target`. The near plane is 1/1000 of the eye–target
    /// distance (set [`Camera::near`] afterwards to change it).
    pub fn look_at(
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
        projection: Projection,
        aspect: f64,
    ) -> Camera {
        let distance = length(sub(target, eye));
        let near = if distance > 0.0 && distance.is_finite() {
            distance * 1e-3
        } else {
            1e-3
        };
        Camera {
            eye,
            target,
            up,
            projection,
            aspect,
            near,
        }
    }

    /// A perspective camera looking along `aim` that shows the whole sphere circumscribing the
    /// box `lo..hi`, enlarged by [`FRAMING_MARGIN`], for a vertical field of view of `fov_deg`
    /// and an image of aspect `aspect` (width / height). The sphere's centre is at the image
    /// centre; the near plane sits just in front of it.
    ///
    /// Empty or non-finite bounds frame the unit sphere at the origin.
    pub fn framing(lo: [f64; 3], hi: [f64; 3], aim: Aim, fov_deg: f64, aspect: f64) -> Camera {
        let aspect = sanitize_aspect(aspect);
        let fov = clamp_fov(fov_deg);
        framed(lo, hi, aim, aspect, |r| {
            let half_v = 0.5 * fov.to_radians();
            let half_h = (half_v.tan() * aspect).atan();
            let distance = r / half_v.min(half_h).sin();
            let near = (distance - r).max(distance * 1e-3);
            (distance, Projection::Perspective { fov_y_deg: fov }, near)
        })
    }

    /// Like [`Camera::framing`], with an orthographic projection.
    pub fn framing_orthographic(lo: [f64; 3], hi: [f64; 3], aim: Aim, aspect: f64) -> Camera {
        let aspect = sanitize_aspect(aspect);
        framed(lo, hi, aim, aspect, |r| {
            let distance = 3.0 * r;
            let half_height = r * (1.0 / aspect).max(1.0);
            (
                distance,
                Projection::Orthographic { half_height },
                distance - 1.5 * r,
            )
        })
    }

    /// A perspective camera looking along `aim` that fits `points` tightly: every point
    /// lies inside the view, the outermost ones [`FIT_MARGIN`] of the half field of view from
    /// its edge along the tighter axis, and the points' extents are centred in the picture.
    /// Non-finite points are ignored. Unlike [`Camera::framing`], the distance depends on the
    /// actual silhouette, so the mesh fills the picture; with fewer than two distinct points it
    /// falls back to [`Camera::framing`] of their bounds.
    ///
    /// (For each side of the view frustum, the tightest eye position is where that side's plane
    /// touches the outermost point; the eye takes the farther of the horizontal and vertical
    /// solutions, so both fit.)
    pub fn fit(points: &[[f64; 3]], aim: Aim, fov_deg: f64, aspect: f64) -> Camera {
        let aspect = sanitize_aspect(aspect);
        let fov = clamp_fov(fov_deg);
        let dir = aim.dir();
        let up = aim.up;
        // The camera frame (independent of the eye position).
        let frame = Camera::look_at(
            [0.0; 3],
            dir,
            up,
            Projection::Perspective { fov_y_deg: fov },
            aspect,
        )
        .view();
        let tv = (0.5 * fov.to_radians()).tan() / FIT_MARGIN;
        let th = tv * aspect;
        // min(x + t z), max(x − t z) per axis, and the depth range.
        let mut ext = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let (mut z_lo, mut z_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &p in points.iter().filter(|p| is_finite(**p)) {
            let (x, y, z) = (dot(p, frame.right), dot(p, frame.up), dot(p, frame.forward));
            ext[0] = ext[0].min(x + th * z);
            ext[1] = ext[1].max(x - th * z);
            ext[2] = ext[2].min(y + tv * z);
            ext[3] = ext[3].max(y - tv * z);
            z_lo = z_lo.min(z);
            z_hi = z_hi.max(z);
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let ex = 0.5 * (ext[0] + ext[1]);
        let ey = 0.5 * (ext[2] + ext[3]);
        let ez = ((ext[0] - ext[1]) / (2.0 * th)).min((ext[2] - ext[3]) / (2.0 * tv));
        let size = length(sub(hi, lo));
        // Distance from the eye to the nearest and to the middle of the points.
        let (near, mid) = (z_lo - ez, 0.5 * (z_lo + z_hi) - ez);
        if !(size > 0.0 && ez.is_finite() && ex.is_finite() && ey.is_finite() && near > 1e-9 * size)
        {
            let aim = Aim { view_dir: dir, up };
            return Camera::framing(lo, hi, aim, fov, aspect);
        }
        let eye = frame.world_dir([ex, ey, ez]);
        Camera {
            eye,
            target: add(eye, scale(frame.forward, mid)),
            up,
            projection: Projection::Perspective { fov_y_deg: fov },
            aspect,
            near: 0.5 * near,
        }
    }

    /// The direction of [`Camera::default_view`], fitted tightly to `points` with
    /// [`Camera::fit`]: what [`crate::render::render_mesh`] uses when given no camera.
    pub fn default_fit(points: &[[f64; 3]], aspect: f64) -> Camera {
        Camera::fit(points, Aim::three_quarter(), DEFAULT_FOV_DEG, aspect)
    }

    /// The direction of [`Camera::default_view_z_up`], fitted tightly to `points`.
    pub fn default_fit_z_up(points: &[[f64; 3]], aspect: f64) -> Camera {
        Camera::fit(points, Aim::three_quarter_z_up(), DEFAULT_FOV_DEG, aspect)
    }

    /// The default picture of a mesh with bounds `lo..hi`: a perspective three-quarter view
    /// from the front (+z), right (+x) and above (+y), 35° round and 25° up, y up, framed by
    /// [`Camera::framing`] with a [`DEFAULT_FOV_DEG`] field of view.
    ///
    /// Most meshes (the teapot, the bunny, the cows) are y-up and face +z; for a z-up mesh use
    /// [`Camera::default_view_z_up`].
    pub fn default_view(lo: [f64; 3], hi: [f64; 3], aspect: f64) -> Camera {
        Camera::framing(lo, hi, Aim::three_quarter(), DEFAULT_FOV_DEG, aspect)
    }

    /// The three-quarter view of [`Camera::default_view`] for a z-up mesh that faces −y (as
    /// scanned busts such as nefertiti are): from the front (−y), right (+x) and above (+z).
    pub fn default_view_z_up(lo: [f64; 3], hi: [f64; 3], aspect: f64) -> Camera {
        Camera::framing(lo, hi, Aim::three_quarter_z_up(), DEFAULT_FOV_DEG, aspect)
    }

    /// This camera for an image of another aspect ratio (the vertical extent is kept).
    pub fn with_aspect(mut self, aspect: f64) -> Camera {
        self.aspect = sanitize_aspect(aspect);
        self
    }

    /// The camera's orthonormal frame and projection constants, ready to transform points.
    pub(crate) fn view(&self) -> View {
        let forward = normalize(sub(self.target, self.eye)).unwrap_or([0.0, 0.0, -1.0]);
        let right = normalize(cross(forward, self.up))
            .or_else(|| {
                // `up` is parallel to the view direction (or zero): use the world axis least
                // aligned with it.
                let axis = least_aligned_axis(forward);
                normalize(cross(forward, axis))
            })
            .unwrap_or([1.0, 0.0, 0.0]);
        let up = cross(right, forward);
        let aspect = sanitize_aspect(self.aspect);
        let (perspective, half_h) = match self.projection {
            Projection::Perspective { fov_y_deg } => {
                (true, (0.5 * clamp_fov(fov_y_deg).to_radians()).tan())
            }
            Projection::Orthographic { half_height } => (
                false,
                if half_height > 0.0 && half_height.is_finite() {
                    half_height
                } else {
                    1.0
                },
            ),
        };
        let eye = if is_finite(self.eye) {
            self.eye
        } else {
            [0.0; 3]
        };
        let near = if self.near > 0.0 && self.near.is_finite() {
            self.near
        } else {
            1e-6
        };
        View {
            eye,
            right,
            up,
            forward,
            perspective,
            half_w: half_h * aspect,
            half_h,
            near,
        }
    }
}

/// A camera frame ready for use: view space is (right, up, depth along the view direction).
#[derive(Clone, Copy, Debug)]
pub(crate) struct View {
    pub eye: V3,
    pub right: V3,
    pub up: V3,
    pub forward: V3,
    pub perspective: bool,
    /// Half extents of the image plane: at depth 1 for perspective, in mesh units for ortho.
    pub half_w: f64,
    pub half_h: f64,
    pub near: f64,
}

impl View {
    /// World point → view space `(x right, y up, depth)`.
    #[inline]
    pub fn view_point(&self, p: V3) -> V3 {
        let d = sub(p, self.eye);
        [dot(d, self.right), dot(d, self.up), dot(d, self.forward)]
    }

    /// View-space point (depth ≥ near) → normalized device coordinates, x right and y up in
    /// [−1, 1] inside the image.
    #[inline]
    pub fn ndc(&self, v: V3) -> [f64; 2] {
        if self.perspective {
            [v[0] / (v[2] * self.half_w), v[1] / (v[2] * self.half_h)]
        } else {
            [v[0] / self.half_w, v[1] / self.half_h]
        }
    }

    /// The unit vector from a world point towards the eye.
    #[inline]
    pub fn toward_eye(&self, p: V3) -> V3 {
        if self.perspective {
            normalize(sub(self.eye, p)).unwrap_or(scale(self.forward, -1.0))
        } else {
            scale(self.forward, -1.0)
        }
    }

    /// A world direction from a view-space one.
    #[inline]
    pub fn world_dir(&self, d: V3) -> V3 {
        add(
            add(scale(self.right, d[0]), scale(self.up, d[1])),
            scale(self.forward, d[2]),
        )
    }
}

/// The camera of [`Camera::framing`] and [`Camera::framing_orthographic`]: looking along `aim`
/// at the centre of the sphere around `lo..hi` enlarged by [`FRAMING_MARGIN`] (radius `r`),
/// from the distance, with the projection and the near plane that `lens(r)` gives for it.
fn framed(
    lo: V3,
    hi: V3,
    aim: Aim,
    aspect: f64,
    lens: impl FnOnce(f64) -> (f64, Projection, f64),
) -> Camera {
    let (center, radius) = bounding_sphere(lo, hi);
    let r = radius * FRAMING_MARGIN;
    let (distance, projection, near) = lens(r);
    Camera {
        eye: sub(center, scale(aim.dir(), distance)),
        target: center,
        up: aim.up,
        projection,
        aspect,
        near,
    }
}

/// Centre and radius of the sphere through the corners of `lo..hi` (unit sphere at the origin
/// for empty or non-finite bounds, radius ≥ a tiny positive value).
fn bounding_sphere(lo: V3, hi: V3) -> (V3, f64) {
    if !(is_finite(lo) && is_finite(hi)) || (0..3).any(|a| lo[a] > hi[a]) {
        return ([0.0; 3], 1.0);
    }
    let center = scale(add(lo, hi), 0.5);
    let radius = 0.5 * length(sub(hi, lo));
    if radius > 0.0 && radius.is_finite() {
        (center, radius)
    } else {
        // A single point: a unit-ish sphere around it, scaled to its magnitude.
        let m = center.iter().fold(1.0f64, |m, c| m.max(c.abs()));
        (center, 1e-3 * m)
    }
}

fn sanitize_aspect(aspect: f64) -> f64 {
    if aspect > 0.0 && aspect.is_finite() {
        aspect.clamp(1e-3, 1e3)
    } else {
        1.0
    }
}

fn clamp_fov(fov_deg: f64) -> f64 {
    if fov_deg.is_finite() {
        fov_deg.clamp(1.0, 170.0)
    } else {
        DEFAULT_FOV_DEG
    }
}

fn least_aligned_axis(d: V3) -> V3 {
    let a = [d[0].abs(), d[1].abs(), d[2].abs()];
    if a[0] <= a[1] && a[0] <= a[2] {
        [1.0, 0.0, 0.0]
    } else if a[1] <= a[2] {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Looking along `view_dir`, y up.
    fn aim(view_dir: V3) -> Aim {
        Aim {
            view_dir,
            up: [0.0, 1.0, 0.0],
        }
    }

    /// Looking along `d` with `d` as up too.
    fn parallel(d: V3) -> Aim {
        Aim { view_dir: d, up: d }
    }

    fn corners(lo: V3, hi: V3) -> Vec<V3> {
        (0..8)
            .map(|k| {
                [
                    if k & 1 == 0 { lo[0] } else { hi[0] },
                    if k & 2 == 0 { lo[1] } else { hi[1] },
                    if k & 4 == 0 { lo[2] } else { hi[2] },
                ]
            })
            .collect()
    }

    #[test]
    fn framing_keeps_every_bounding_box_corner_inside_the_image() {
        let (lo, hi) = ([-1.0, 2.0, -3.0], [4.0, 3.0, 0.5]);
        for aspect in [0.5, 1.0, 4.0 / 3.0, 2.5] {
            for dir in [[0.0, 0.0, -1.0], [1.0, -1.0, 0.3], [0.0, -1.0, 0.0]] {
                let cam = Camera::framing(lo, hi, aim(dir), 40.0, aspect);
                let view = cam.view();
                for c in corners(lo, hi) {
                    let v = view.view_point(c);
                    assert!(v[2] > view.near, "corner behind the near plane");
                    let [x, y] = view.ndc(v);
                    assert!(x.abs() < 1.0 && y.abs() < 1.0, "{x} {y} {aspect} {dir:?}");
                }
            }
        }
    }

    #[test]
    fn framing_touches_the_margin_sphere_in_the_tighter_direction() {
        // A sphere of radius r seen at distance D subtends asin(r / D): framing must make that
        // exactly the half field of view (vertical here, since the image is wide).
        let cam = Camera::framing([-1.0; 3], [1.0; 3], aim([0.0, 0.0, -1.0]), 30.0, 2.0);
        let d = length(sub(cam.eye, cam.target));
        let r = 3f64.sqrt() * FRAMING_MARGIN;
        assert!(((r / d).asin() - 15f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn orthographic_framing_keeps_corners_inside() {
        let (lo, hi) = ([0.0; 3], [10.0, 1.0, 1.0]);
        for aspect in [0.5, 2.0] {
            let cam = Camera::framing_orthographic(lo, hi, aim([1.0, -0.5, -1.0]), aspect);
            let view = cam.view();
            for c in corners(lo, hi) {
                let v = view.view_point(c);
                assert!(v[2] > view.near);
                let [x, y] = view.ndc(v);
                assert!(x.abs() < 1.0 && y.abs() < 1.0);
            }
        }
    }

    #[test]
    fn fit_keeps_every_point_inside_and_touches_the_margin() {
        // Points of a lopsided cloud: a long bar plus an offset blob.
        let mut pts: Vec<V3> = (0..50).map(|i| [i as f64 * 0.2, 0.0, 0.0]).collect();
        pts.extend((0..20).map(|i| [3.0, 1.0 + 0.1 * i as f64, -2.0]));
        pts.push([f64::NAN, 0.0, 0.0]);
        for aspect in [0.5, 1.0, 2.0] {
            for dir in [[0.0, 0.0, -1.0], [-1.0, -0.5, -1.0], [0.3, -1.0, 0.1]] {
                let cam = Camera::fit(&pts, aim(dir), 30.0, aspect);
                let view = cam.view();
                let mut widest: f64 = 0.0;
                for &p in pts.iter().filter(|p| is_finite(**p)) {
                    let v = view.view_point(p);
                    assert!(v[2] > view.near);
                    let [x, y] = view.ndc(v);
                    assert!(
                        x.abs() <= 1.0 / FIT_MARGIN + 1e-9 && y.abs() <= 1.0 / FIT_MARGIN + 1e-9
                    );
                    widest = widest.max(x.abs()).max(y.abs());
                }
                // Tight: the outermost point sits on the margin.
                assert!((widest - 1.0 / FIT_MARGIN).abs() < 1e-9, "{widest}");
            }
        }
    }

    #[test]
    fn fit_is_tighter_than_sphere_framing_and_falls_back_for_one_point() {
        let pts = corners([-3.0, 0.0, -2.0], [3.4, 3.1, 2.0]);
        let (lo, hi) = ([-3.0, 0.0, -2.0], [3.4, 3.1, 2.0]);
        let view = Aim::three_quarter();
        let fit = Camera::fit(&pts, view, 30.0, 4.0 / 3.0);
        let sphere = Camera::framing(lo, hi, view, 30.0, 4.0 / 3.0);
        let c = [0.2, 1.55, 0.0];
        assert!(length(sub(fit.eye, c)) < length(sub(sphere.eye, c)));
        let one = Camera::fit(&[[1.0, 2.0, 3.0]], view, 30.0, 1.0);
        assert!(is_finite(one.eye) && one.near > 0.0);
        assert_eq!(one.target, [1.0, 2.0, 3.0]);
        let none = Camera::fit(&[], view, 30.0, 1.0);
        assert!(is_finite(none.eye));
    }

    #[test]
    fn degenerate_inputs_give_a_finite_camera() {
        let nan = [f64::NAN; 3];
        let cams = [
            Camera::framing(
                nan,
                nan,
                Aim {
                    view_dir: [0.0; 3],
                    up: [0.0; 3],
                },
                f64::NAN,
                0.0,
            ),
            Camera::framing([1.0; 3], [1.0; 3], parallel([0.0, 1.0, 0.0]), 30.0, 1.0),
            Camera::framing(
                [f64::INFINITY; 3],
                [f64::NEG_INFINITY; 3],
                parallel([1.0, 0.0, 0.0]),
                30.0,
                f64::INFINITY,
            ),
        ];
        for cam in cams {
            let v = cam.view();
            for x in [v.eye, v.right, v.up, v.forward] {
                assert!(is_finite(x), "{cam:?}");
            }
            assert!(v.half_w > 0.0 && v.half_h > 0.0 && v.near > 0.0);
            assert!((length(v.right) - 1.0).abs() < 1e-12);
            assert!(dot(v.right, v.forward).abs() < 1e-12);
        }
    }

    #[test]
    fn default_view_looks_from_front_right_above() {
        let cam = Camera::default_view([-1.0; 3], [1.0; 3], 1.0);
        assert!(cam.eye[0] > 0.0 && cam.eye[1] > 0.0 && cam.eye[2] > 0.0);
        let v = cam.view();
        // World +y points up in the picture.
        assert!(v.up[1] > 0.8);
        let cam = Camera::default_view_z_up([-1.0; 3], [1.0; 3], 1.0);
        assert!(cam.eye[0] > 0.0 && cam.eye[1] < 0.0 && cam.eye[2] > 0.0);
        assert!(cam.view().up[2] > 0.8);
    }
}
