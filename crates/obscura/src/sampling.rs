//! Direction sets shared by the visibility-correct methods ([`crate::rays`] traces them,
//! [`crate::pointbased`] draws into them), and where their rays start.
//!
//! The directions of one vertex: a randomly shifted Hammersley set mapped to the
//! cosine-weighted hemisphere about the vertex normal (the sampler of the reference README).
//!
//! - Points: the Hammersley set of `n` points, `(i/n, φ₂(i))` with φ₂ the base-2 radical
//!   inverse, as 32-bit binary fractions, each coordinate XORed with a random 32-bit *digital
//!   shift* (Owen 2003, "Quasi-Monte Carlo sampling", §3: a random digital shift keeps the
//!   point set's stratification and makes the estimator unbiased). The ray tracer's shift of
//!   a receiver is a hash of the seed and the f32 bit patterns of the receiver's position and
//!   normal in the normalized frame ([`receiver_key`]), so it depends on nothing but the point
//!   it is at: not on the thread that computes it, nor on the receiver's index, which a
//!   reordered or re-exported mesh changes. Point-based's micro-buffers keep the older hash of
//!   (seed, input vertex index) ([`vertex_shift`]).
//! - Disk: the polar map, radius `√u₀` and angle `2πu₁`. The first coordinate, `i/n` shifted,
//!   then stratifies `sin²θ` (the elevation, which occlusion depends on most) into `n` equal
//!   strata of the cosine-weighted measure. Shirley & Chiu's concentric map ("A Low Distortion
//!   Map Between Disk and Square", 1997), which keeps 2-D strata compact, was tried first and
//!   measured worse against the reference: RMSE of cow `inf` over seeds 1–6, 0.0157 (64 rays)
//!   and 0.00561 (256) with it, 0.0150 and 0.00548 with the polar map, which matches what the
//!   issue measured for the reference's own sampler (0.0150, 0.0054); the polar map was 1–7%
//!   better on spot, teapot, fandisk, suzanne and rocker-arm too.
//! - Hemisphere: Malley's method — lift the uniform disk point to `z = √(1 − x² − y²)`, which
//!   gives directions with density cos θ / π (pbrt-v4, §A.5.3).
//! - Frame: the branchless orthonormal basis of Duff et al., "Building an Orthonormal Basis,
//!   Revisited" (JCGT 2017).
//!
//! Everything is computed in f64 and rounded to f32 once, at the end. The unshifted point set
//! is shared by all vertices ([`HammersleySet`]); a vertex only XORs its shift in.

/// Ray origins sit this far along the normal, in units of the scene length L (the reference's
/// 1e-4·L): a vertex's rays start at `p + OFFSET·n` in the normalized frame of
/// [`crate::element::Elements`].
pub const OFFSET: f32 = 1e-4;

/// The default seed of the per-receiver shifts (the bytes of "obscura"), of rays and
/// point-based alike.
pub const DEFAULT_SEED: u64 = 0x006f_6273_6375_7261;

/// Point-based's shift of one vertex: two 32-bit masks from a hash of (seed, vertex index).
/// (The ray tracer seeds by position instead: [`receiver_key`].)
pub fn vertex_shift(seed: u64, vertex: u32) -> [u32; 2] {
    let h = splitmix64(seed ^ splitmix64(vertex as u64));
    [h as u32, (h >> 32) as u32]
}

/// The ray tracer's key of a receiver: a hash of `seed` and the bit patterns of its position
/// and normal as the tracer sees them (f32, in the normalized frame of
/// [`crate::element::Elements`]), with −0 taken as +0. Equal points with equal normals get
/// equal keys, whatever their index, so a mesh whose vertices are reordered, or whose unused
/// vertices are dropped without changing its bounding box, bakes to the same bits at the same
/// points; a tile or a chunk, which computes its elements in the whole mesh's frame, gets the
/// whole mesh's keys. (A change of the bounding box changes the frame, the ray offset and a
/// relative range, so the values are then those of another definition anyway.)
pub fn receiver_key(seed: u64, position: [f32; 3], normal: [f32; 3]) -> u64 {
    // `c + 0.0` is +0 for both zeros and `c` otherwise.
    let word = |a: f32, b: f32| (a + 0.0).to_bits() as u64 | ((b + 0.0).to_bits() as u64) << 32;
    let mut h = splitmix64(seed);
    for w in [
        word(position[0], position[1]),
        word(position[2], normal[0]),
        word(normal[1], normal[2]),
    ] {
        h = splitmix64(h ^ w);
    }
    h
}

/// The shift of round `round` of the receiver with key `key`, for rounds of `2^log2_rays`
/// points. Round 0 (the only one of a bake with a fixed ray count) is the key's two halves.
/// Round `r` keeps the first coordinate's shift but XORs in `φ₂(r)/2^log2_rays` (the base-2
/// radical inverse of `r`, one stratum of the round's set wide), so that rounds 0..2ᵏ together
/// stratify `u₀` (the elevation) as finely as one set of all their points; its second
/// coordinate's shift is an independent hash of (key, round).
pub fn round_shift(key: u64, round: u32, log2_rays: u32) -> [u32; 2] {
    if round == 0 {
        return [key as u32, (key >> 32) as u32];
    }
    let h = splitmix64(key ^ splitmix64(round as u64));
    let stratum = round.reverse_bits() >> log2_rays.min(31);
    [key as u32 ^ stratum, (h >> 32) as u32]
}

/// SplitMix64's finalizer (Steele, Lea & Flood 2014): a bijective 64-bit mix.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
/// Point `i` (`i < n`) of the `n`-point Hammersley set, digitally shifted, in `[0, 1)²`.
pub fn hammersley(i: u32, n: u32, shift: [u32; 2]) -> [f64; 2] {
    debug_assert!(i < n);
    // floor(i / n · 2³²): exact for every n (i < n < 2³²).
    let a = (((i as u64) << 32) / n.max(1) as u64) as u32;
    let b = i.reverse_bits();
    const SCALE: f64 = 1.0 / 4_294_967_296.0;
    [(a ^ shift[0]) as f64 * SCALE, (b ^ shift[1]) as f64 * SCALE]
}

#[cfg(test)]
/// The polar map from `[0, 1)²` to the unit disk (area-preserving): radius `√u₀`, angle
/// `2π·u₁`. The sine and cosine come from [`sin_cos_quarter`] after reducing the angle to the
/// nearest quarter turn, exactly in `u₁` (`4u₁ = k + f`, `|f| ≤ ½`).
pub fn polar_disk(u: [f64; 2]) -> [f64; 2] {
    let r = u[0].sqrt();
    let (cos, sin) = cos_sin_turns(u[1]);
    [r * cos, r * sin]
}

/// `(sin φ, cos φ)` for `|φ| ≤ π/4` by Taylor polynomials (error below 1e-11, far under f32's
/// resolution), about five times faster than the library's general `sin_cos`.
pub fn sin_cos_quarter(phi: f64) -> (f64, f64) {
    debug_assert!(phi.abs() <= std::f64::consts::FRAC_PI_4 * (1.0 + 1e-12));
    let p2 = phi * phi;
    let s = phi
        * (1.0
            - p2 / 6.0
                * (1.0 - p2 / 20.0 * (1.0 - p2 / 42.0 * (1.0 - p2 / 72.0 * (1.0 - p2 / 110.0)))));
    let c = 1.0
        - p2 / 2.0
            * (1.0
                - p2 / 12.0
                    * (1.0
                        - p2 / 30.0 * (1.0 - p2 / 56.0 * (1.0 - p2 / 90.0 * (1.0 - p2 / 132.0)))));
    (s, c)
}

#[cfg(test)]
/// Malley's method: a cosine-weighted direction about +z from a point of `[0, 1)²`: the
/// uniform disk point of [`polar_disk`] lifted to the hemisphere, `z = √(1 − r²) = √(1 − u₀)`.
pub fn cosine_hemisphere(u: [f64; 2]) -> [f64; 3] {
    let [x, y] = polar_disk(u);
    [x, y, (1.0 - u[0]).max(0.0).sqrt()]
}

/// `(cos θ, sin θ, weight)` of [`Sampler::Spiral`] from `u₀`: density `∝ cos^⅓ θ` in solid
/// angle has the CDF `cos^{4/3} θ`, so with `s = √(1 − u₀)`, `cos θ = s^{3/2}` and the weight
/// `cos θ / density ∝ cos^{2/3} θ = s`: square roots only.
#[inline(always)]
pub fn spiral(u0: f64) -> (f64, f64, f64) {
    let s = (1.0 - u0).max(0.0).sqrt();
    let z = s * s.sqrt();
    let r = (1.0 - s * s * s).max(0.0).sqrt();
    (z, r, s)
}

/// `(cos, sin)` of `2π·u` for `u ∈ [0, 1)`, reduced to the nearest quarter turn (exactly in
/// `u`: `4u = k + f`, `|f| ≤ ½`; `k = ⌊4u + ½⌋`, which is `round` for `u ≥ 0`) and evaluated by
/// [`sin_cos_quarter`]: plain IEEE arithmetic, the same bits on every CPU.
#[inline(always)]
pub fn cos_sin_turns(u: f64) -> (f64, f64) {
    let turns = 4.0 * u;
    let k = (turns + 0.5).floor();
    let (s, c) = sin_cos_quarter((turns - k) * std::f64::consts::FRAC_PI_2);
    let q = k as i64 & 3;
    let (cs, sn) = if q & 1 == 1 { (s, c) } else { (c, s) };
    (
        if q == 1 || q == 2 { -cs } else { cs },
        if q >= 2 { -sn } else { sn },
    )
}

/// Two unit vectors `t`, `b` with `(t, b, n)` orthonormal and right-handed (`n` unit length).
pub fn frame(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let sign = 1.0f64.copysign(n[2]);
    let a = -1.0 / (sign + n[2]);
    let b = n[0] * n[1] * a;
    (
        [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]],
        [b, sign + n[1] * n[1] * a, -n[1]],
    )
}

/// Which point set a vertex's directions come from (before the polar map and Malley's lift,
/// which every set shares).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    /// The reference's: the Hammersley set `(i/n, φ₂(i))` with a random digital shift (XOR)
    /// per vertex.
    #[default]
    Hammersley,
    /// The Fibonacci (golden-ratio) lattice `(i/n, {i·φ⁻¹})` with a random rotation modulo 1
    /// per vertex (Cranley–Patterson), mapped to a spiral about the normal whose density is
    /// `∝ cos^⅓ θ` instead of `cos θ` (more rays toward the horizon, where most occluders of a
    /// surface point are), each ray weighted by `cos^⅔ θ` so the estimate `Σ w·open / Σ w` is
    /// still the cosine-weighted accessibility. Measured on the 8 shared meshes at both ranges:
    /// mean RMSE 0.90x that of [`Sampler::Hammersley`] at 64 rays, 0.87x at 128; density
    /// `√cos θ` gave 0.90x at 64, the uniform spiral (density 1) 0.97x, the same lattice with
    /// density `cos θ` 1.00x. It costs somewhat more trace time than Hammersley at equal rays
    /// (more grazing rays, which travel farther; docs/measured-choices.md). The default
    /// preset's sampler.
    Spiral,
}

/// The unshifted `n`-point set as 32-bit fractions, computed once per bake and shared by every
/// vertex, and how a vertex's shift applies to it (for Hammersley, `points[i]` XOR a vertex's
/// shift is [`hammersley`]`(i, n, shift)`).
#[derive(Clone, Debug)]
pub struct HammersleySet {
    points: Vec<[u32; 2]>,
    sampler: Sampler,
    /// [`Sampler::Spiral`]: `(cos, sin)` of each unshifted point's azimuth `2π·u₁`; a vertex's
    /// rotation is added to them by the angle-sum formulas.
    azimuths: Vec<[f64; 2]>,
}

impl HammersleySet {
    /// The Hammersley set of `n` points (`n` = 0 is taken as 1).
    #[cfg(test)]
    pub fn new(n: u32) -> HammersleySet {
        HammersleySet::of(Sampler::Hammersley, n)
    }

    /// The `n` points of `sampler` (`n` = 0 is taken as 1).
    pub fn of(sampler: Sampler, n: u32) -> HammersleySet {
        let n = n.max(1);
        let second = |i: u32| match sampler {
            Sampler::Hammersley => i.reverse_bits(),
            // {i·φ⁻¹} in 32-bit fixed point: φ⁻¹·2³² = 2654435769.5.
            Sampler::Spiral => i.wrapping_mul(0x9E37_79B9),
        };
        let points: Vec<[u32; 2]> = (0..n)
            .map(|i| [(((i as u64) << 32) / n as u64) as u32, second(i)])
            .collect();
        let azimuths = match sampler {
            Sampler::Spiral => points
                .iter()
                .map(|&[_, b]| {
                    let (c, s) = cos_sin_turns(b as f64 / 4_294_967_296.0);
                    [c, s]
                })
                .collect(),
            Sampler::Hammersley => Vec::new(),
        };
        HammersleySet {
            points,
            sampler,
            azimuths,
        }
    }

    /// Point `i` moved by a vertex's `shift`.
    #[inline(always)]
    fn shifted(&self, i: usize, shift: [u32; 2]) -> [u32; 2] {
        let [a, b] = self.points[i];
        match self.sampler {
            Sampler::Hammersley => [a ^ shift[0], b ^ shift[1]],
            Sampler::Spiral => [a.wrapping_add(shift[0]), b.wrapping_add(shift[1])],
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }
}

/// The ray directions of one vertex: cosine-weighted unit directions about its normal.
#[derive(Clone, Copy, Debug)]
pub struct VertexSampler<'a> {
    set: &'a HammersleySet,
    n: [f64; 3],
    t: [f64; 3],
    b: [f64; 3],
    shift: [u32; 2],
    /// [`Sampler::Spiral`]: `(cos, sin)` of the azimuth shift `2π·shift₁/2³²`.
    rotation: [f64; 2],
}

impl<'a> VertexSampler<'a> {
    /// The sampler of a receiver with (unit, up to f32 rounding) `normal` whose points are
    /// moved by `shift` ([`round_shift`] or [`vertex_shift`]).
    pub fn new(set: &'a HammersleySet, normal: [f32; 3], shift: [u32; 2]) -> Self {
        let n = normal.map(|c| c as f64);
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let n = n.map(|c| c / len);
        let (t, b) = frame(n);
        let (c, s) = cos_sin_turns(shift[1] as f64 / 4_294_967_296.0);
        VertexSampler {
            set,
            n,
            t,
            b,
            shift,
            rotation: [c, s],
        }
    }

    /// The unit normal (normalized in f64) the directions are about.
    pub fn normal(&self) -> [f64; 3] {
        self.n
    }

    /// Number of directions.
    pub fn len(&self) -> usize {
        self.set.len()
    }

    /// Whether the directions have weights other than 1 (see [`VertexSampler::weight`]).
    pub fn is_weighted(&self) -> bool {
        self.set.sampler != Sampler::Hammersley
    }

    /// Which of 8 cells of the hemisphere direction `i` falls in: 2 bands of elevation (the
    /// top bit of the shifted `u₀`) × 4 quadrants of azimuth (the top 2 bits of the shifted
    /// `u₁`). A Hammersley set of `n ≥ 8` points (a power of two) has exactly `n/8` points in
    /// each, since the cells are elementary intervals of the net; the lattice has about as
    /// many.
    pub fn cell(&self, i: usize) -> usize {
        let [a, b] = self.set.shifted(i, self.shift);
        (((a >> 31) << 2) | (b >> 30)) as usize
    }

    /// Directions `idx[k]` into `out[k]` and their weights (see [`Sampler`]) into `weights[k]`,
    /// four at a time in branch-free lanes the compiler vectorizes (the scalar form took
    /// 16–20% of a 64-ray bake). Each direction is unit length and `normal · dir ≥ 0` up to
    /// its rounding to f32 (the frame is orthonormal in f64, so no normalization is needed).
    #[inline(always)]
    pub fn directions(&self, idx: &[usize], out: &mut [[f32; 3]], weights: &mut [f64]) {
        const SCALE: f64 = 1.0 / 4_294_967_296.0;
        const W: usize = 4;
        debug_assert!(idx.len() == out.len() && idx.len() == weights.len());
        for (k0, chunk) in idx.chunks(W).enumerate() {
            let m = chunk.len();
            let mut u0 = [0.0f64; W];
            let mut u1 = [0.0f64; W];
            for j in 0..m {
                let [a, b] = self.set.shifted(chunk[j], self.shift);
                u0[j] = a as f64 * SCALE;
                u1[j] = b as f64 * SCALE;
            }
            // (cos, sin) of the azimuth, the radius in the disk, the height and the weight.
            let mut cos = [0.0f64; W];
            let mut sin = [0.0f64; W];
            let mut r = [0.0f64; W];
            let mut z = [0.0f64; W];
            let mut w = [1.0f64; W];
            match self.set.sampler {
                Sampler::Hammersley => {
                    // Malley's method on the polar map (see the module docs).
                    for j in 0..W {
                        (cos[j], sin[j]) = cos_sin_turns(u1[j]);
                        r[j] = u0[j].sqrt();
                        z[j] = (1.0 - u0[j]).max(0.0).sqrt();
                    }
                }
                Sampler::Spiral => {
                    // The point's own azimuth turned by the vertex's shift (angle sums).
                    let [cr, sr] = self.rotation;
                    for j in 0..m {
                        let [ca, sa] = self.set.azimuths[chunk[j]];
                        cos[j] = ca * cr - sa * sr;
                        sin[j] = sa * cr + ca * sr;
                    }
                    for j in 0..W {
                        (z[j], r[j], w[j]) = spiral(u0[j]);
                    }
                }
            }
            for j in 0..m {
                let (x, y) = (r[j] * cos[j], r[j] * sin[j]);
                out[k0 * W + j] = std::array::from_fn(|a| {
                    (x * self.t[a] + y * self.b[a] + z[j] * self.n[a]) as f32
                });
                weights[k0 * W + j] = w[j];
            }
        }
    }

    /// Direction `i` and its weight, one at a time (for tests).
    #[cfg(test)]
    pub fn direction(&self, i: usize) -> ([f32; 3], f64) {
        let mut d = [[0.0f32; 3]];
        let mut w = [0.0f64];
        self.directions(&[i], &mut d, &mut w);
        (d[0], w[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spiral's directions against their definition in plain f64 (the batch turns the
    /// azimuth by angle sums, so the bits may differ in the last place before the rounding to
    /// f32), its weights, and that the weighted mean of cos θ is the cosine-weighted 2/3.
    #[test]
    fn spiral_directions_follow_their_definition() {
        for n in [1u32, 7, 64, 4096] {
            let set = HammersleySet::of(Sampler::Spiral, n);
            let s = VertexSampler::new(&set, [0.0, 0.0, 1.0], vertex_shift(1, 3));
            let (mut wc, mut ws) = (0.0, 0.0);
            for i in 0..n as usize {
                let (d, w) = s.direction(i);
                let [a, b] = set.shifted(i, s.shift);
                let (u0, u1) = (a as f64 / 4_294_967_296.0, b as f64 / 4_294_967_296.0);
                let v = (1.0 - u0).sqrt();
                let (z, phi) = (v.powf(1.5), std::f64::consts::TAU * u1);
                let r = (1.0 - z * z).sqrt();
                let want = [r * phi.cos(), r * phi.sin(), z];
                for k in 0..3 {
                    assert!(
                        (d[k] as f64 - want[k]).abs() < 1e-6,
                        "n {n} i {i}: {d:?} vs {want:?}"
                    );
                }
                assert!((w - v).abs() < 1e-12);
                wc += w * d[2] as f64;
                ws += w;
            }
            if n == 4096 {
                assert!((wc / ws - 2.0 / 3.0).abs() < 1e-3, "{}", wc / ws);
            }
        }
    }

    #[test]
    fn hammersley_without_shift_is_the_classic_set() {
        let pts: Vec<[f64; 2]> = (0..4).map(|i| hammersley(i, 4, [0, 0])).collect();
        assert_eq!(
            pts,
            vec![[0.0, 0.0], [0.25, 0.5], [0.5, 0.25], [0.75, 0.75]]
        );
    }

    #[test]
    fn shifted_hammersley_keeps_one_point_per_stratum() {
        // A digital shift permutes the n elementary intervals of each coordinate.
        let n = 64;
        let shift = vertex_shift(7, 3);
        let mut rows = vec![0; n as usize];
        let mut cols = vec![0; n as usize];
        for i in 0..n {
            let [u, v] = hammersley(i, n, shift);
            assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
            rows[(u * n as f64) as usize] += 1;
            cols[(v * n as f64) as usize] += 1;
        }
        assert!(rows.iter().all(|&c| c == 1) && cols.iter().all(|&c| c == 1));
    }

    #[test]
    fn shifts_differ_between_vertices_and_seeds() {
        assert_ne!(vertex_shift(1, 0), vertex_shift(1, 1));
        assert_ne!(vertex_shift(1, 0), vertex_shift(2, 0));
        assert_eq!(vertex_shift(5, 9), vertex_shift(5, 9));
    }

    #[test]
    fn receiver_keys_follow_the_point_not_the_index() {
        let (p, n) = ([0.25f32, -0.125, 0.0], [0.0f32, 0.6, 0.8]);
        let k = receiver_key(7, p, n);
        assert_eq!(k, receiver_key(7, p, n));
        // Signed zeros are one point.
        assert_eq!(k, receiver_key(7, [0.25, -0.125, -0.0], n));
        // Any other bit of the seed, the position or the normal moves the key.
        assert_ne!(k, receiver_key(8, p, n));
        for a in 0..3 {
            let mut q = p;
            q[a] = f32::from_bits(q[a].to_bits() + 1);
            assert_ne!(k, receiver_key(7, q, n), "position {a}");
            let mut m = n;
            m[a] = f32::from_bits(m[a].to_bits() ^ 1);
            assert_ne!(k, receiver_key(7, p, m), "normal {a}");
        }
        // Round 0 is the key itself; later rounds differ.
        assert_eq!(round_shift(k, 0, 5), [k as u32, (k >> 32) as u32]);
        assert_ne!(round_shift(k, 1, 5), round_shift(k, 0, 5));
        assert_ne!(round_shift(k, 1, 5), round_shift(k, 2, 5));
    }

    #[test]
    fn rounds_together_stratify_the_elevation() {
        // Rounds 0..2ᵏ of a 32-point set: their first coordinates fall one per stratum of
        // width 1/(32·2ᵏ), for either sampler's way of applying a shift.
        for sampler in [Sampler::Spiral, Sampler::Hammersley] {
            let set = HammersleySet::of(sampler, 32);
            let key = receiver_key(3, [0.1, 0.2, 0.3], [0.0, 0.0, 1.0]);
            for k in 0..=4u32 {
                let n = 32usize << k;
                let mut strata = vec![0; n];
                for r in 0..1u32 << k {
                    let shift = round_shift(key, r, 5);
                    for i in 0..32 {
                        let [a, _] = set.shifted(i, shift);
                        strata[((a as u64 * n as u64) >> 32) as usize] += 1;
                    }
                }
                assert!(strata.iter().all(|&c| c == 1), "{sampler:?} 2^{k} rounds");
            }
        }
    }

    #[test]
    fn polar_map_matches_the_library_and_lands_in_the_disk() {
        for i in 0..=64 {
            for &r2 in &[0.0, 0.3, 0.999] {
                let v = i as f64 / 64.0 * 0.999_999;
                let [x, y] = polar_disk([r2, v]);
                let phi = 2.0 * std::f64::consts::PI * v;
                let r = f64::sqrt(r2);
                assert!((x - r * phi.cos()).abs() < 1e-11 && (y - r * phi.sin()).abs() < 1e-11);
                assert!(x * x + y * y <= 1.0);
            }
        }
    }

    #[test]
    fn cosine_directions_have_mean_cosine_two_thirds() {
        // E[cos θ] under density cos θ / π is 2/3; a 4096-point stratified set gets it closely.
        let n = 4096;
        let set = HammersleySet::new(n);
        let s = VertexSampler::new(&set, [0.0, 0.6, 0.8], vertex_shift(1, 0));
        let mean: f64 = (0..n as usize)
            .map(|i| {
                let (d, _) = s.direction(i);
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) as f64;
                assert!((len - 1.0).abs() < 1e-6);
                (0.6 * d[1] + 0.8 * d[2]) as f64
            })
            .sum::<f64>()
            / n as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
    }

    #[test]
    fn shared_set_with_shift_is_the_shifted_hammersley_set() {
        let set = HammersleySet::new(48);
        let shift = vertex_shift(3, 17);
        let s = VertexSampler::new(&set, [0.0, 0.0, 1.0], shift);
        for i in 0..48 {
            let [x, y, z] = cosine_hemisphere(hammersley(i, 48, shift));
            assert_eq!(
                s.direction(i as usize),
                ([x as f32, y as f32, z as f32], 1.0)
            );
        }
    }

    #[test]
    fn quarter_sin_cos_matches_the_library() {
        for k in -1000..=1000 {
            let phi = std::f64::consts::FRAC_PI_4 * k as f64 / 1000.0;
            let (s, c) = sin_cos_quarter(phi);
            assert!(
                (s - phi.sin()).abs() < 1e-11 && (c - phi.cos()).abs() < 1e-11,
                "{phi}"
            );
        }
    }

    #[test]
    fn frame_is_orthonormal_for_every_normal() {
        for n in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.48, -0.6, 0.64],
            [0.6, 0.0, -0.8],
        ] {
            let (t, b) = frame(n);
            let d = |x: [f64; 3], y: [f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
            for (x, y, want) in [
                (t, t, 1.0),
                (b, b, 1.0),
                (t, b, 0.0),
                (t, n, 0.0),
                (b, n, 0.0),
            ] {
                assert!((d(x, y) - want).abs() < 1e-12, "{n:?}");
            }
        }
    }
}
