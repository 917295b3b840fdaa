//! The texture variants of thickness and bent normals (see [`crate::bake::bake_with_bent_normals`]
//! and [`crate::bake::bake_thickness`]): the same texels as the AO texture (stages 1–4 of the
//! module docs), each evaluated as a receiver by the bake's method (thickness: rays).
//!
//! Bent normals are written as a normal map, `n·½ + ½` in RGB, in one of two spaces:
//! - **object**: the mesh's own frame, as the vertex outputs;
//! - **tangent** (the default): the frame `(T, B, N)` of each texel, from MikkTSpace tangents
//!   (Mikkelsen, "Simulation of Wrinkled Surfaces Revisited", 2008, through the `mikktspace`
//!   crate) computed on the mesh's UV triangles with v flipped up (`(u, 1 − v)` of glTF's
//!   v-down UVs, as MikkTSpace and Blender's bake take them) and obscura's vertex normals; per
//!   texel the corner tangents are interpolated barycentrically and made orthogonal to the
//!   texel's normal (Gram–Schmidt), and `B = w·(N × T)` with the tangent's sign `w`. So +X
//!   points along increasing u and +Y up the image (decreasing stored v): the "OpenGL" /
//!   glTF normal-map convention (glTF 2.0 §3.9.3: +X right, +Y up). An open texel is
//!   `(0, 0, 1)`, encoded `(128, 128, 255)`.

use super::{Texels, Texture, TextureCounts, TextureError, TextureOptions};
use crate::bake::{self, BakeOptions, BakeStats, Quantity};
use crate::element::Job;
use crate::mesh::Mesh;
use crate::progress::Progress;

/// The frame bent normals are written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum NormalSpace {
    /// The mesh's own frame.
    Object,
    /// Each texel's MikkTSpace tangent frame (see the module docs).
    #[default]
    Tangent,
}

/// Bent normals per texel by the bake's method, in `space`, encoded `c·½ + ½` (see the module
/// docs): the three channels x, y, z. In tangent space [`TextureError::NoTangents`] when
/// MikkTSpace cannot build tangents.
pub(super) fn bake(
    texels: &Texels<'_>,
    bake: &BakeOptions,
    options: &TextureOptions,
    space: NormalSpace,
    progress: Progress<'_>,
) -> Result<(Vec<Texture>, BakeStats, TextureCounts), TextureError> {
    let tangents = match space {
        NormalSpace::Object => None,
        NormalSpace::Tangent => {
            Some(corner_tangents(texels.mesh, texels).ok_or(TextureError::NoTangents)?)
        }
    };
    let emitter_work = super::emitter_work(&texels.elements, bake.knobs().passes);
    let (channels, stats, counts) =
        texels.bake::<3>(options, emitter_work, progress, None, |s| {
            let chunk = s.texels;
            let (receivers, progress) = texels.receivers(s);
            let job = Job::new(texels.mesh, &texels.elements, &receivers, progress);
            let b = bake::bake_receivers_on_mesh(job, bake, Quantity::BentNormals)?;
            let encoded = chunk
                .iter()
                .zip(b.bent)
                .map(|(&i, b)| {
                    let b = match &tangents {
                        None => b,
                        Some(t) => to_tangent_space(texels, t, i, b),
                    };
                    b.map(|c| c * 0.5 + 0.5)
                })
                .collect();
            Ok((encoded, b.stats))
        })?;
    // Dilation and the background mix neighbours' vectors, shorter than unit: normalized
    // again, as a normal map's texels must be (a texel without length keeps +Z).
    let mut channels = channels;
    for i in 0..channels[0].values.len() {
        let v: [f64; 3] = std::array::from_fn(|c| channels[c].values[i] as f64 * 2.0 - 1.0);
        let v = crate::math::normalize(v).unwrap_or([0.0, 0.0, 1.0]);
        for (c, ch) in channels.iter_mut().enumerate() {
            ch.values[i] = (v[c] * 0.5 + 0.5) as f32;
        }
    }
    Ok((channels.into(), stats, counts))
}

/// The MikkTSpace tangent `(x, y, z, w)` of every corner of the layout's UV triangles
/// (`3·t + k` for corner `k` of triangle `t`), or `None` when the algorithm fails.
fn corner_tangents(mesh: &Mesh, texels: &Texels<'_>) -> Option<Vec<[f32; 4]>> {
    struct Geometry<'a> {
        mesh: &'a Mesh,
        texels: &'a Texels<'a>,
        out: Vec<[f32; 4]>,
    }
    impl mikktspace::Geometry for Geometry<'_> {
        fn num_faces(&self) -> usize {
            self.texels.triangles.len()
        }
        fn num_vertices_of_face(&self, _: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            let v = self.texels.triangles[face].vertices[vert] as usize;
            self.mesh.positions[v].map(|c| c as f32)
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            let t = &self.texels.triangles[face];
            let n = self.texels.normals[t.vertices[vert] as usize];
            let n = if n == [0.0; 3] {
                let p = t.vertices.map(|v| self.mesh.positions[v as usize]);
                crate::math::cross(crate::math::sub(p[1], p[0]), crate::math::sub(p[2], p[0]))
            } else {
                n
            };
            let l = crate::math::length(n);
            if l > 0.0 {
                n.map(|c| (c / l) as f32)
            } else {
                [0.0, 0.0, 1.0]
            }
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            // v up, as MikkTSpace (and Blender's bake) take it: the bitangent then points up
            // the image.
            let [u, v] = self.texels.triangles[face].uvs[vert];
            [u, 1.0 - v]
        }
        fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
            self.out[3 * face + vert] = tangent;
        }
    }
    let mut g = Geometry {
        mesh,
        texels,
        out: vec![[1.0, 0.0, 0.0, 1.0]; 3 * texels.triangles.len()],
    };
    mikktspace::generate_tangents(&mut g).then_some(g.out)
}

/// The object-space unit vector `b` at covered texel `i` in that texel's tangent frame.
fn to_tangent_space(texels: &Texels<'_>, tangents: &[[f32; 4]], i: usize, b: [f32; 3]) -> [f32; 3] {
    let t = texels.coverage.triangle[i] as usize;
    let w = texels.weights(i);
    let (_, n) = texels.sample(i);
    let n = crate::math::normalize(n).unwrap_or([0.0, 0.0, 1.0]);
    let corner = |k: usize| tangents[3 * t + k];
    let tan: [f64; 3] = std::array::from_fn(|a| (0..3).map(|k| w[k] * corner(k)[a] as f64).sum());
    let along = crate::math::dot(tan, n);
    let tan = crate::math::normalize(std::array::from_fn(|a| tan[a] - along * n[a]));
    let b64 = b.map(|c| c as f64);
    let Some(tan) = tan else {
        // No tangent direction here: only the normal component is known.
        return [0.0, 0.0, crate::math::dot(b64, n).signum() as f32];
    };
    let sign = if corner(0)[3] < 0.0 { -1.0 } else { 1.0 };
    let bit = crate::math::cross(n, tan).map(|c| sign * c);
    [
        crate::math::dot(b64, tan) as f32,
        crate::math::dot(b64, bit) as f32,
        crate::math::dot(b64, n) as f32,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{Method, Range};
    use crate::texture::{bake_texture_map, TextureMap};

    fn opts(method: Method) -> BakeOptions {
        BakeOptions {
            range: Range::Infinite,
            ..BakeOptions::of(method)
        }
        .with_tracer(|t| t.rays = 16)
    }

    #[test]
    fn an_open_square_is_the_flat_normal_in_both_spaces() {
        let mesh = crate::testing::unit_square_with_uvs();
        let o = TextureOptions {
            width: 8,
            height: 8,
            dilate: 1,
            ..TextureOptions::default()
        };
        for method in [Method::Rays, Method::Octree] {
            for (space, want) in [
                (NormalSpace::Object, [0.5, 0.5, 1.0]),
                (NormalSpace::Tangent, [0.5, 0.5, 1.0]),
            ] {
                let map = TextureMap::BentNormals(space);
                let b = bake_texture_map(&mesh, &opts(method), &o, map, &|_, _| {}).unwrap();
                for (c, ch) in b.channels.iter().enumerate() {
                    for &v in ch.values() {
                        assert!((v - want[c]).abs() < 2e-2, "{method} {space:?} {c}: {v}");
                    }
                }
            }
        }
        let map = TextureMap::Thickness;
        let t = bake_texture_map(&mesh, &opts(Method::Octree), &o, map, &|_, _| {}).unwrap();
        assert!(t.texture().values().iter().all(|&v| v == 1.0));
    }

    #[test]
    fn tangent_space_follows_the_uv_directions() {
        // The unit square's u runs along +x: MikkTSpace's tangent is +x there,
        // so an object-space direction tilted toward +x has a positive x in tangent space too.
        let mesh = crate::testing::unit_square_with_uvs();
        let texels = Texels::new(
            &mesh,
            &TextureOptions {
                width: 4,
                height: 4,
                dilate: 0,
                ..TextureOptions::default()
            },
            false,
        )
        .unwrap();
        let t = corner_tangents(&mesh, &texels).unwrap();
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let got = to_tangent_space(&texels, &t, 5, [s, 0.0, s]);
        assert!(
            (got[0] - s).abs() < 1e-5 && got[1].abs() < 1e-5 && (got[2] - s).abs() < 1e-5,
            "{got:?}"
        );
        // Stored v runs along −y (v down), so up the image is +y: tangent-space +Y.
        let got = to_tangent_space(&texels, &t, 5, [0.0, s, s]);
        assert!(got[0].abs() < 1e-5 && (got[1] - s).abs() < 1e-5, "{got:?}");
    }
}
