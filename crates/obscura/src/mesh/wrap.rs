//! Sampler-correct texture coordinates: where a UV triangle lands in a texture that a glTF
//! sampler wraps (`REPEAT`, `MIRRORED_REPEAT`, `CLAMP_TO_EDGE`), and the
//! `KHR_texture_transform` of a texture reference.
//!
//! Implements, of the Khronos glTF 2.0 specification, the sampler wrap modes (§3.8.4.2, with
//! OpenGL's definitions: `REPEAT` uses the fractional part, `MIRRORED_REPEAT` mirrors every
//! other tile, `CLAMP_TO_EDGE` holds the border texel), and the `KHR_texture_transform`
//! extension (`offset`, `rotation` counter-clockwise in radians, `scale`; uv' = T · R · S · uv).
//!
//! A triangle is not wrapped corner by corner (a triangle across a tile border would fold
//! over the whole texture): each tile it overlaps maps onto the texture by one affine map per
//! axis, `u ↦ u − n` (`REPEAT`, and even tiles of `MIRRORED_REPEAT`) or `u ↦ n + 1 − u` (odd
//! tiles of `MIRRORED_REPEAT`), and the rasterizer clips each mapped copy to the texture. So
//! every texel a viewer would sample from the triangle is baked from that triangle.
//! `CLAMP_TO_EDGE` keeps the triangle as it is: parts outside `[0, 1]` are not baked.

/// A glTF sampler's wrap mode along one axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// `CLAMP_TO_EDGE` (33071): coordinates outside `[0, 1]` hold the border texel.
    #[default]
    ClampToEdge,
    /// `REPEAT` (10497), glTF's default: the texture tiles the plane.
    Repeat,
    /// `MIRRORED_REPEAT` (33648): every other tile is mirrored.
    MirroredRepeat,
}

impl Wrap {
    /// The mode of a glTF sampler's `wrapS`/`wrapT` code; `None` for other codes.
    pub fn from_gltf(code: u64) -> Option<Wrap> {
        match code {
            33071 => Some(Wrap::ClampToEdge),
            10497 => Some(Wrap::Repeat),
            33648 => Some(Wrap::MirroredRepeat),
            _ => None,
        }
    }

    /// The glTF code of the mode.
    pub fn gltf_code(self) -> u64 {
        match self {
            Wrap::ClampToEdge => 33071,
            Wrap::Repeat => 10497,
            Wrap::MirroredRepeat => 33648,
        }
    }
}

/// A `KHR_texture_transform`: uv' = translation(offset) · rotation(rotation) · scale(scale) · uv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub offset: [f64; 2],
    /// Radians, counter-clockwise in UV space (as the extension defines it).
    pub rotation: f64,
    pub scale: [f64; 2],
}

impl Default for UvTransform {
    fn default() -> Self {
        UvTransform {
            offset: [0.0; 2],
            rotation: 0.0,
            scale: [1.0; 2],
        }
    }
}

impl UvTransform {
    /// The transformed coordinate, as the extension's matrix computes it.
    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        let x = f64::from(uv[0]) * self.scale[0];
        let y = f64::from(uv[1]) * self.scale[1];
        [
            (c * x + s * y + self.offset[0]) as f32,
            (-s * x + c * y + self.offset[1]) as f32,
        ]
    }

    /// Whether it changes nothing.
    pub fn is_identity(&self) -> bool {
        *self == UvTransform::default()
    }
}

/// More tiles than this along one axis are not followed for one triangle (a triangle that
/// spans thousands of repeats is a broken layout; its first tiles are baked).
pub const MAX_TILES_PER_AXIS: usize = 64;

/// The affine maps `u ↦ sign · u + offset` that bring the parts of the span `[lo, hi]` lying
/// in each tile onto `[0, 1]` under `wrap` (see the module docs).
fn axis_maps(lo: f32, hi: f32, wrap: Wrap) -> Vec<(f32, f32)> {
    if wrap == Wrap::ClampToEdge || !(lo.is_finite() && hi.is_finite()) {
        return vec![(1.0, 0.0)];
    }
    let first = lo.floor();
    // Tiles n with [n, n + 1] overlapping [lo, hi] with positive length (a triangle that ends
    // exactly on a tile border does not reach into the next tile).
    let last = (hi.ceil() - 1.0).max(first);
    let tiles = ((last - first) as usize + 1).min(MAX_TILES_PER_AXIS);
    (0..tiles)
        .map(|k| {
            let n = first + k as f32;
            let odd = n.rem_euclid(2.0) == 1.0;
            if wrap == Wrap::MirroredRepeat && odd {
                (-1.0, n + 1.0)
            } else {
                (1.0, -n)
            }
        })
        .collect()
}

/// The copies of a triangle's UVs that the texture shows, one per tile it overlaps (see the
/// module docs); a triangle inside `[0, 1]²` (or clamped) gives itself.
pub fn wrapped_copies(uvs: [[f32; 2]; 3], wrap: [Wrap; 2]) -> Vec<[[f32; 2]; 3]> {
    let span = |a: usize| {
        let lo = uvs.iter().map(|uv| uv[a]).fold(f32::INFINITY, f32::min);
        let hi = uvs.iter().map(|uv| uv[a]).fold(f32::NEG_INFINITY, f32::max);
        axis_maps(lo, hi, wrap[a])
    };
    let (us, vs) = (span(0), span(1));
    let mut out = Vec::with_capacity(us.len() * vs.len());
    for &(su, ou) in &us {
        for &(sv, ov) in &vs {
            out.push(uvs.map(|[u, v]| [su * u + ou, sv * v + ov]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gltf_codes_round_trip() {
        for w in [Wrap::ClampToEdge, Wrap::Repeat, Wrap::MirroredRepeat] {
            assert_eq!(Wrap::from_gltf(w.gltf_code()), Some(w));
        }
        assert_eq!(Wrap::from_gltf(9729), None);
    }

    #[test]
    fn repeat_moves_a_triangle_of_another_tile_onto_the_texture() {
        let t = [[0.25, 1.25], [0.75, 1.25], [0.5, 1.75]];
        let c = wrapped_copies(t, [Wrap::Repeat; 2]);
        assert_eq!(c, vec![[[0.25, 0.25], [0.75, 0.25], [0.5, 0.75]]]);
        // Clamped, it stays where it is (and is clipped away by the rasterizer).
        assert_eq!(wrapped_copies(t, [Wrap::ClampToEdge; 2]), vec![t]);
    }

    #[test]
    fn repeat_splits_a_triangle_across_a_tile_border() {
        let t = [[0.75, 0.25], [1.25, 0.25], [1.0, 0.5]];
        let c = wrapped_copies(t, [Wrap::Repeat, Wrap::ClampToEdge]);
        assert_eq!(
            c,
            vec![t, [[-0.25, 0.25], [0.25, 0.25], [0.0, 0.5]]],
            "the part past u = 1 shows at u = 0"
        );
    }

    #[test]
    fn mirrored_repeat_mirrors_odd_tiles_only() {
        let t = [[1.25, 0.25], [1.75, 0.25], [1.5, 0.5]];
        let c = wrapped_copies(t, [Wrap::MirroredRepeat, Wrap::ClampToEdge]);
        assert_eq!(c, vec![[[0.75, 0.25], [0.25, 0.25], [0.5, 0.5]]]);
        let t = [[2.25, 0.25], [2.75, 0.25], [2.5, 0.5]];
        let c = wrapped_copies(t, [Wrap::MirroredRepeat, Wrap::ClampToEdge]);
        assert_eq!(c, vec![[[0.25, 0.25], [0.75, 0.25], [0.5, 0.5]]]);
        let t = [[-0.75, 0.25], [-0.25, 0.25], [-0.5, 0.5]];
        let c = wrapped_copies(t, [Wrap::MirroredRepeat, Wrap::ClampToEdge]);
        assert_eq!(c, vec![[[0.75, 0.25], [0.25, 0.25], [0.5, 0.5]]]);
    }

    #[test]
    fn a_triangle_ending_on_a_tile_border_stays_in_its_tile() {
        let t = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(wrapped_copies(t, [Wrap::Repeat; 2]), vec![t]);
    }

    #[test]
    fn texture_transform_matches_the_extension_matrix() {
        let t = UvTransform {
            offset: [0.5, 0.25],
            rotation: std::f64::consts::FRAC_PI_2,
            scale: [2.0, 3.0],
        };
        // S: (1, 1) → (2, 3); R(90°): (x, y) → (y, −x) = (3, −2); T: (3.5, −1.75).
        let [u, v] = t.apply([1.0, 1.0]);
        assert!((u - 3.5).abs() < 1e-6 && (v + 1.75).abs() < 1e-6, "{u} {v}");
        assert!(UvTransform::default().is_identity());
        assert_eq!(UvTransform::default().apply([0.3, 0.7]), [0.3, 0.7]);
    }
}
