//! Shading: the colour of a visible surface sample from its triangle, barycentrics and the
//! per-vertex data (smooth normals, an optional per-vertex value such as accessibility).
//!
//! - Normals are the mesh's vertex normals by obscura's convention (normalized sum of the
//!   unnormalized face normals `cross(b − a, c − a)`), interpolated across the triangle (Gouraud
//!   normals, Phong's interpolation, "Illumination for Computer Generated Pictures", 1975).
//! - Meshes may be open, so back faces are lit as front faces: when a triangle's geometric
//!   normal points away from the eye, its normals are flipped.
//! - The light is one directional light fixed to the camera (from the upper left, in front),
//!   so any view of any mesh is lit; diffuse is Lambert plus a small ambient term, converted to
//!   display values with a 2.2 gamma.
//! - Per-vertex values are interpolated with the same barycentrics. A triangle touching a NaN
//!   value (or a vertex beyond the end of `values`) is drawn in [`NAN_COLOR`]: exactly that in
//!   [`Shading::Ao`], under the mode's light in the lit modes.
//! - With a texture instead (see [`super::render_textured`]), the value is the texture read
//!   bilinearly at the UV interpolated with the same (perspective-correct) barycentrics.

use super::camera::View;
use super::colormap::{Colormap, NAN_COLOR};
use crate::math::{cross, dot, normalize, sub, V3};
use crate::mesh::normals::vertex_normals;
use crate::texture::Texture;

/// How a visible surface is coloured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shading {
    /// Gray = the per-vertex value (accessibility, 1 = white), no lighting: exactly the baked
    /// AO, as `output::gray` writes it into vertex colours.
    Ao,
    /// A light clay material under the camera's light: shape only, values ignored.
    Diffuse,
    /// [`Shading::Diffuse`] (in gray) multiplied by the accessibility.
    AoTimesDiffuse,
    /// The per-vertex value through a colormap, with a little light so the shape still reads
    /// (colour × (0.75 + 0.25 × Lambert)).
    Scalar { colormap: Colormap },
}

/// Ambient fraction of the diffuse light.
const AMBIENT: f64 = 0.12;
/// Albedo of the clay material of [`Shading::Diffuse`] (linear).
const CLAY: V3 = [0.80, 0.76, 0.70];
/// Direction towards the light in view space (x right, y up, z along the view direction).
const LIGHT_VIEW: V3 = [-0.45, 0.65, -0.62];

/// The per-vertex data of a mesh being shaded.
pub(crate) struct Surface<'a> {
    pub positions: &'a [[f64; 3]],
    pub triangles: &'a [[u32; 3]],
    pub normals: Vec<V3>,
    pub values: Option<&'a [f32]>,
    /// A texture and each triangle's corner UVs (parallel to `triangles`); when set, values
    /// come from it instead of `values`.
    pub texture: Option<(&'a Texture, Vec<[[f32; 2]; 3]>)>,
}

impl<'a> Surface<'a> {
    pub fn new(
        positions: &'a [[f64; 3]],
        triangles: &'a [[u32; 3]],
        values: Option<&'a [f32]>,
    ) -> Surface<'a> {
        Surface {
            positions,
            triangles,
            normals: vertex_normals(positions, triangles),
            values,
            texture: None,
        }
    }
}

/// Albedo of the gray material of [`Shading::AoTimesDiffuse`] (linear).
const GRAY: f64 = 0.85;

/// Lighting constants for one picture.
pub(crate) struct Light {
    /// Unit direction towards the light, world space.
    dir: V3,
    /// The albedos in display space.
    clay_display: [f32; 3],
    gray_display: f32,
}

impl Light {
    pub fn for_view(view: &View) -> Light {
        let dir = normalize(view.world_dir(LIGHT_VIEW)).unwrap_or([0.0, 1.0, 0.0]);
        Light {
            dir,
            clay_display: CLAY.map(gamma),
            gray_display: gamma(GRAY),
        }
    }
}

/// The display colour (sRGB components in [0, 1]) of triangle `tri` at barycentrics `bary`
/// (weights of its 2nd and 3rd vertex).
pub(crate) fn shade(
    surface: &Surface<'_>,
    shading: &Shading,
    view: &View,
    light: &Light,
    tri: u32,
    bary: [f32; 2],
) -> [f32; 3] {
    let Some(t) = surface.triangles.get(tri as usize) else {
        return NAN_COLOR.map(|c| c as f32 / 255.0);
    };
    let w = [
        1.0 - bary[0] as f64 - bary[1] as f64,
        bary[0] as f64,
        bary[1] as f64,
    ];
    let (Some(&p0), Some(&p1), Some(&p2)) = (
        surface.positions.get(t[0] as usize),
        surface.positions.get(t[1] as usize),
        surface.positions.get(t[2] as usize),
    ) else {
        return NAN_COLOR.map(|c| c as f32 / 255.0);
    };
    let p = [p0, p1, p2];
    let point = [0, 1, 2].map(|k| w[0] * p[0][k] + w[1] * p[1][k] + w[2] * p[2][k]);
    let to_eye = view.toward_eye(point);
    let face = cross(sub(p[1], p[0]), sub(p[2], p[0]));
    let flip = if dot(face, to_eye) < 0.0 { -1.0 } else { 1.0 };
    let n = t.map(|i| surface.normals.get(i as usize).copied().unwrap_or([0.0; 3]));
    let smooth = [0, 1, 2].map(|k| flip * (w[0] * n[0][k] + w[1] * n[1][k] + w[2] * n[2][k]));
    let normal = normalize(smooth)
        .or_else(|| normalize([face[0] * flip, face[1] * flip, face[2] * flip]))
        .unwrap_or(to_eye);
    let lambert = dot(normal, light.dir).max(0.0);
    let radiance = AMBIENT + (1.0 - AMBIENT) * lambert;

    let value = || -> f32 {
        if let Some((texture, uvs)) = &surface.texture {
            let Some(uv) = uvs.get(tri as usize) else {
                return f32::NAN;
            };
            let at = |a: usize| {
                (w[0] * uv[0][a] as f64 + w[1] * uv[1][a] as f64 + w[2] * uv[2][a] as f64) as f32
            };
            return texture.sample_bilinear([at(0), at(1)]);
        }
        let Some(values) = surface.values else {
            return f32::NAN;
        };
        let v = t.map(|i| values.get(i as usize).copied().unwrap_or(f32::NAN));
        if v.iter().any(|x| x.is_nan()) {
            return f32::NAN;
        }
        (w[0] * v[0] as f64 + w[1] * v[1] as f64 + w[2] * v[2] as f64) as f32
    };
    let nan_color = |light: f64| NAN_COLOR.map(|c| c as f32 / 255.0 * light as f32);
    match shading {
        // (a·r)^(1/2.2) = a^(1/2.2) · r^(1/2.2): one power per sample.
        Shading::Diffuse => {
            let g = gamma(radiance);
            light.clay_display.map(|a| a * g)
        }
        Shading::Ao => {
            let a = value();
            if a.is_nan() {
                nan_color(1.0)
            } else {
                [a.clamp(0.0, 1.0); 3]
            }
        }
        Shading::AoTimesDiffuse => {
            let g = gamma(radiance);
            let a = value();
            if a.is_nan() {
                nan_color(g as f64)
            } else {
                [a.clamp(0.0, 1.0) * light.gray_display * g; 3]
            }
        }
        Shading::Scalar { colormap } => {
            let relief = 0.75 + 0.25 * lambert;
            let c = colormap.color(value());
            c.map(|x| x as f32 / 255.0 * relief as f32)
        }
    }
}

/// Linear → display (gamma 2.2), clamped to [0, 1].
#[inline]
fn gamma(x: f64) -> f32 {
    x.clamp(0.0, 1.0).powf(1.0 / 2.2) as f32
}
