//! Pictures of meshes and their per-vertex values, on the CPU: for the demo, the paper's
//! figures and error maps. No GPU, no window.
//!
//! One file per stage, in pipeline order:
//! - [`camera`]: where the picture is taken from ([`Camera::framing`], [`Camera::default_view`]);
//! - `raster`: triangles → visibility buffer (z-buffer, top-left fill rule, near clipping);
//! - [`shade`]: visible samples → colours ([`Shading`]: AO, diffuse, AO × diffuse, heat map),
//!   the value coming from per-vertex values ([`render`]) or from an AO texture over the mesh's
//!   UVs ([`render_textured`]);
//! - [`colormap`]: values → colours (diverging for signed errors, sequential for magnitudes);
//! - [`image`]: the RGB8 [`Image`] and PNG output;
//! - [`overlay`]: text labels and colour bars drawn on a finished image.
//!
//! The picture is supersampled (2 × 2 by default) and box-filtered down, so edges are clean.
//!
//! ```
//! use obscura::mesh::Mesh;
//! use obscura::render::{render_mesh, Shading};
//! let quad = Mesh::from_polygons(
//!     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
//!     [[0u32, 1, 2, 3]],
//! );
//! let image = render_mesh(&quad, None, Shading::Diffuse, 64, 48, None);
//! assert_eq!((image.width(), image.height()), (64, 48));
//! let png = image.encode_png();
//! assert_eq!(&png[1..4], b"PNG");
//! ```

pub mod camera;
pub mod colormap;
pub mod demo;
pub mod image;
pub mod overlay;
pub(crate) mod raster;
pub mod shade;
pub mod view;

pub use camera::{Aim, Camera, Projection};
pub use colormap::Colormap;
pub use image::Image;
pub use shade::Shading;

use crate::mesh::uv::UvTriangle;
use crate::mesh::Mesh;
use crate::texture::Texture;
use rayon::prelude::*;

/// What is behind the mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Background {
    Flat([u8; 3]),
    /// A vertical gradient from `top` to `bottom`.
    Gradient {
        top: [u8; 3],
        bottom: [u8; 3],
    },
}

impl Default for Background {
    /// A light neutral gray gradient, slightly darker at the bottom.
    fn default() -> Self {
        Background::Gradient {
            top: [224, 226, 230],
            bottom: [182, 186, 192],
        }
    }
}

impl Background {
    /// The background colour of row `y` of `height`.
    fn at(&self, y: u32, height: u32) -> [f32; 3] {
        match *self {
            Background::Flat(c) => c.map(|x| x as f32 / 255.0),
            Background::Gradient { top, bottom } => {
                let t = if height > 1 {
                    y as f32 / (height - 1) as f32
                } else {
                    0.0
                };
                [0, 1, 2].map(|k| (top[k] as f32 + t * (bottom[k] as f32 - top[k] as f32)) / 255.0)
            }
        }
    }
}

/// Everything that decides a picture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    pub shading: Shading,
    /// Image size in pixels (each clamped to 1..=[`Image::MAX_SIDE`]).
    pub width: u32,
    pub height: u32,
    /// `None`: [`Camera::default_fit`] of the mesh's vertices (the three-quarter view of
    /// [`Camera::default_view`], fitted to the silhouette). A given camera's aspect ratio is
    /// replaced by `width / height`, so pictures are never stretched.
    pub camera: Option<Camera>,
    /// Samples per pixel along each axis (1 = none, 2 = 2 × 2 …), clamped to 1..=4 and lowered
    /// (down to 1) while the sample grid would exceed [`MAX_SAMPLES`]. Memory: 16 bytes per
    /// sample plus 3 per pixel.
    pub supersampling: u32,
    pub background: Background,
}

/// The sample grid (width × height × supersampling²) above which supersampling is reduced:
/// 64 M samples, 1 GiB of visibility buffer.
pub const MAX_SAMPLES: u64 = 64 << 20;

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            shading: Shading::Diffuse,
            width: 800,
            height: 600,
            camera: None,
            supersampling: 2,
            background: Background::default(),
        }
    }
}

/// Renders `mesh` with per-vertex `values` (input vertex order; accessibility for the AO modes,
/// anything for [`Shading::Scalar`]) into a `width × height` picture, with 2 × 2 supersampling
/// and the default background. `camera: None` uses [`Camera::default_fit`] (y up).
///
/// Values may be missing (`None`, or shorter than the vertex list): those vertices count as NaN,
/// and the triangles touching them are drawn in [`colormap::NAN_COLOR`] by the modes that use
/// values. Never panics: bad triangles are skipped.
pub fn render_mesh(
    mesh: &Mesh,
    values: Option<&[f32]>,
    shading: Shading,
    width: u32,
    height: u32,
    camera: Option<Camera>,
) -> Image {
    render(
        mesh,
        values,
        &RenderOptions {
            shading,
            width,
            height,
            camera,
            ..RenderOptions::default()
        },
    )
}

/// Renders `mesh` as `options` say (see [`render_mesh`]).
pub fn render(mesh: &Mesh, values: Option<&[f32]>, options: &RenderOptions) -> Image {
    let surface = shade::Surface::new(&mesh.positions, &mesh.triangles, values);
    render_surface(&mesh.positions, &surface, options)
}

/// Renders `mesh` shaded by an AO `texture` instead of per-vertex values: every visible sample
/// reads the texture bilinearly (clamped to the edge) at its UV, interpolated
/// perspective-correctly across its triangle. The triangles drawn are `triangles` (usually
/// [`crate::mesh::uv::uv_triangles`] of `mesh`; the same set as `mesh.triangles`). The value
/// modes ([`Shading::Ao`], [`Shading::AoTimesDiffuse`], [`Shading::Scalar`]) use the texture;
/// [`Shading::Diffuse`] ignores it. Never panics: bad triangles are skipped.
pub fn render_textured(
    mesh: &Mesh,
    texture: &Texture,
    triangles: &[UvTriangle],
    options: &RenderOptions,
) -> Image {
    let indices: Vec<[u32; 3]> = triangles.iter().map(|t| t.vertices).collect();
    let mut surface = shade::Surface::new(&mesh.positions, &indices, None);
    surface.texture = Some((texture, triangles.iter().map(|t| t.uvs).collect()));
    render_surface(&mesh.positions, &surface, options)
}

fn render_surface(
    positions: &[[f64; 3]],
    surface: &shade::Surface<'_>,
    options: &RenderOptions,
) -> Image {
    let image = Image::new(options.width, options.height, [0; 3]);
    let (width, height) = (image.width(), image.height());
    let mut ss = options.supersampling.clamp(1, 4);
    while ss > 1 && (width as u64 * height as u64 * (ss * ss) as u64) > MAX_SAMPLES {
        ss -= 1;
    }
    let aspect = width as f64 / height as f64;
    let camera = match options.camera {
        Some(c) => c.with_aspect(aspect),
        None => Camera::default_fit(positions, aspect),
    };
    let vis = raster::rasterize(
        positions,
        surface.triangles,
        &camera,
        width * ss,
        height * ss,
    );
    let view = camera.view();
    let light = shade::Light::for_view(&view);

    // Resolve: shade every sample of a pixel and average (a box filter).
    let row_bytes = 3 * width as usize;
    let mut pixels = vec![0u8; row_bytes * height as usize];
    let sample_w = (width * ss) as usize;
    let norm = 1.0 / (ss * ss) as f32;
    pixels
        .par_chunks_mut(row_bytes)
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..width as usize {
                let mut acc = [0.0f32; 3];
                for sy in 0..ss as usize {
                    let srow = (y * ss as usize + sy) * sample_w;
                    let bg = options
                        .background
                        .at((y * ss as usize + sy) as u32, height * ss);
                    for sx in 0..ss as usize {
                        let i = srow + x * ss as usize + sx;
                        let tri = vis.triangle[i];
                        let c = if tri == raster::NO_TRIANGLE {
                            bg
                        } else {
                            shade::shade(surface, &options.shading, &view, &light, tri, vis.bary[i])
                        };
                        for k in 0..3 {
                            acc[k] += c[k];
                        }
                    }
                }
                for k in 0..3 {
                    row[3 * x + k] = (acc[k] * norm * 255.0).round().clamp(0.0, 255.0) as u8;
                }
            }
        });
    Image::from_rgb(width, height, pixels).unwrap_or(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square in the z = 0 plane facing +z, seen head-on by an orthographic camera that
    /// shows [-1, 1]² exactly: the square covers the middle half of the picture.
    fn square_scene() -> (Mesh, Camera) {
        let mut mesh = crate::testing::unit_square();
        for p in &mut mesh.positions {
            (p[0], p[1]) = (p[0] - 0.5, p[1] - 0.5);
        }
        let cam = Camera {
            eye: [0.0, 0.0, 5.0],
            target: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            projection: Projection::Orthographic { half_height: 1.0 },
            aspect: 1.0,
            near: 0.1,
        };
        (mesh, cam)
    }

    fn options(shading: Shading, cam: Camera, ss: u32) -> RenderOptions {
        RenderOptions {
            shading,
            width: 40,
            height: 40,
            camera: Some(cam),
            supersampling: ss,
            background: Background::Flat([0, 0, 0]),
        }
    }

    #[test]
    fn ao_mode_draws_the_value_as_gray_over_exactly_the_covered_pixels() {
        let (mesh, cam) = square_scene();
        let values = [0.5f32; 4];
        let img = render(&mesh, Some(&values), &options(Shading::Ao, cam, 1));
        let mut covered = 0;
        for y in 0..40 {
            for x in 0..40 {
                let p = img.get(x, y).unwrap();
                let inside = (10..30).contains(&x) && (10..30).contains(&y);
                assert_eq!(p, if inside { [128; 3] } else { [0; 3] }, "{x} {y}");
                covered += inside as u32;
            }
        }
        assert_eq!(covered, 400);
    }

    #[test]
    fn supersampling_averages_partial_coverage_on_edges() {
        let (mut mesh, cam) = square_scene();
        // Move the square by half a pixel (1 pixel = 0.05 units): its edge pixels then hold
        // exactly one covered column of 2 × 2 samples.
        for p in &mut mesh.positions {
            p[0] += 0.025;
        }
        let img = render(&mesh, Some(&[1.0; 4]), &options(Shading::Ao, cam, 2));
        assert_eq!(img.get(20, 20), Some([255; 3]));
        // Column 10 (x ∈ [−0.5, −0.45]) is covered from x = −0.475: its right sample column.
        assert_eq!(img.get(10, 20), Some([128; 3]));
        assert_eq!(img.get(30, 20), Some([128; 3]));
        assert_eq!(img.get(9, 20), Some([0; 3]));
    }

    #[test]
    fn nan_values_draw_neutral_gray_without_panicking() {
        let (mesh, cam) = square_scene();
        let values = [f32::NAN, 0.2, 0.3, 0.4];
        for shading in [
            Shading::Ao,
            Shading::AoTimesDiffuse,
            Shading::Scalar {
                colormap: Colormap::Diverging { limit: 1.0 },
            },
        ] {
            let img = render(&mesh, Some(&values), &options(shading, cam, 2));
            // Both fan triangles use vertex 0, so the whole square is the NaN gray (lit).
            let p = img.get(20, 20).unwrap();
            assert!(
                p[0] == p[1] && p[1] == p[2] && p[0] > 40,
                "{shading:?} {p:?}"
            );
        }
        // Too few values and no values: the same, no panic.
        let short = render(&mesh, Some(&[0.5]), &options(Shading::Ao, cam, 1));
        assert_eq!(short.get(20, 20), Some(colormap::NAN_COLOR));
        let none = render(&mesh, None, &options(Shading::Ao, cam, 1));
        assert_eq!(none.get(20, 20), Some(colormap::NAN_COLOR));
    }

    #[test]
    fn textured_ao_reads_the_texture_at_the_interpolated_uv() {
        // The square's UVs map it onto the whole 2 × 1 texture [0.2 | 0.8]; the camera shows
        // the left half of the square dark and the right half light (x right, v down = y up).
        let (mesh, cam) = square_scene();
        let tris = [[0u32, 1, 2], [0, 2, 3]];
        let uv = [[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
        let triangles: Vec<UvTriangle> = tris
            .iter()
            .map(|t| UvTriangle {
                vertices: *t,
                uvs: t.map(|i| uv[i as usize]),
            })
            .collect();
        let texture = Texture::from_values(2, 1, vec![0.2, 0.8]).unwrap();
        let img = render_textured(&mesh, &texture, &triangles, &options(Shading::Ao, cam, 1));
        // Pixel columns 10..30 cover u ∈ [0, 1]: u < ¼ reads 0.2, u > ¾ reads 0.8, linear between.
        assert_eq!(img.get(11, 20), Some([51; 3]));
        assert_eq!(img.get(28, 20), Some([204; 3]));
        // Column 20's centre is at u = 0.525: 0.2 + 0.6 · (2 · 0.525 − ½) = 0.53 → 135.
        assert_eq!(img.get(20, 20), Some([135; 3]));
        assert_eq!(img.get(5, 20), Some([0; 3]));
        // The per-vertex path is unchanged: without values it draws the NaN gray.
        let plain = render(&mesh, None, &options(Shading::Ao, cam, 1));
        assert_eq!(plain.get(20, 20), Some(colormap::NAN_COLOR));
    }

    #[test]
    fn back_faces_are_lit_like_front_faces() {
        let (mesh, cam) = square_scene();
        let mut flipped = mesh.clone();
        for t in &mut flipped.triangles {
            t.swap(1, 2);
        }
        let a = render(&mesh, None, &options(Shading::Diffuse, cam, 1));
        let b = render(&flipped, None, &options(Shading::Diffuse, cam, 1));
        assert_eq!(a.get(20, 20), b.get(20, 20));
        assert!(a.get(20, 20).unwrap()[0] > 100);
    }

    #[test]
    fn scalar_mode_colors_follow_the_diverging_map() {
        let (mesh, cam) = square_scene();
        let neg = render(
            &mesh,
            Some(&[-1.0; 4]),
            &options(
                Shading::Scalar {
                    colormap: Colormap::Diverging { limit: 1.0 },
                },
                cam,
                1,
            ),
        );
        let pos = render(
            &mesh,
            Some(&[1.0; 4]),
            &options(
                Shading::Scalar {
                    colormap: Colormap::Diverging { limit: 1.0 },
                },
                cam,
                1,
            ),
        );
        let (n, p) = (neg.get(20, 20).unwrap(), pos.get(20, 20).unwrap());
        assert!(n[2] > n[0], "negative is blue: {n:?}");
        assert!(p[0] > p[2], "positive is red: {p:?}");
    }

    #[test]
    fn empty_or_behind_camera_meshes_give_just_the_background() {
        let (mut mesh, cam) = square_scene();
        for p in &mut mesh.positions {
            p[2] = 10.0; // behind the eye at z = 5
        }
        let img = render(&mesh, None, &options(Shading::Diffuse, cam, 2));
        assert!(img.pixels().iter().all(|&b| b == 0));
        let empty = Mesh::default();
        let img = render_mesh(&empty, None, Shading::Diffuse, 16, 9, None);
        assert_eq!((img.width(), img.height()), (16, 9));
    }

    #[test]
    fn default_camera_frames_the_whole_mesh() {
        let (mesh, _) = square_scene();
        let img = render(
            &mesh,
            None,
            &RenderOptions {
                width: 64,
                height: 48,
                background: Background::Flat([0, 0, 0]),
                ..RenderOptions::default()
            },
        );
        // Nothing touches the border; something is drawn.
        let border = (0..64)
            .flat_map(|x| [(x, 0), (x, 47)])
            .chain((0..48).flat_map(|y| [(0, y), (63, y)]));
        for (x, y) in border {
            assert_eq!(img.get(x, y), Some([0; 3]));
        }
        assert!(img.pixels().iter().any(|&b| b > 0));
    }
}
