//! Colormaps: a scalar value → an sRGB colour, for heat maps of per-vertex values.
//!
//! - [`Colormap::Diverging`]: blue (negative) → white (zero) → red (positive) over a range
//!   symmetric about zero, for signed error maps (e.g. obscura minus ray-traced reference). The
//!   stops are those of ColorBrewer's RdBu scheme (Brewer, Harrower & Penn State, 2002) with a
//!   pure white centre.
//! - [`Colormap::Sequential`]: dark violet → blue → green → yellow over `lo..hi`, for magnitudes;
//!   9 stops approximating matplotlib's viridis (van der Walt & Smith, 2015).
//!
//! Values outside the range are clamped to its ends; NaN maps to [`NAN_COLOR`].

/// The colour of a NaN value (and of triangles touching a NaN vertex): a neutral mid gray.
pub const NAN_COLOR: [u8; 3] = [128, 128, 128];

/// A value → colour map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Colormap {
    /// Blue at `−limit`, white at 0, red at `+limit` (`limit` > 0; otherwise 1 is used).
    Diverging { limit: f32 },
    /// Viridis from `lo` (dark violet) to `hi` (yellow).
    Sequential { lo: f32, hi: f32 },
}

const DIVERGING: [[u8; 3]; 5] = [
    [5, 113, 176],   // −limit
    [146, 197, 222], // −limit / 2
    [255, 255, 255], // 0
    [244, 165, 130], // +limit / 2
    [202, 0, 32],    // +limit
];

const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 45, 123],
    [59, 82, 139],
    [44, 114, 142],
    [33, 145, 140],
    [40, 174, 128],
    [94, 201, 98],
    [173, 220, 48],
    [253, 231, 37],
];

impl Colormap {
    /// A diverging map whose range is the largest |value| among the finite `values` (1 if there
    /// is none, or it is zero).
    pub fn diverging_for(values: &[f32]) -> Colormap {
        let m = values
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f32, |m, v| m.max(v.abs()));
        Colormap::Diverging {
            limit: if m > 0.0 { m } else { 1.0 },
        }
    }

    /// A sequential map over the finite range of `values` (0..1 if there is none).
    pub fn sequential_for(values: &[f32]) -> Colormap {
        let (lo, hi) = values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        if lo <= hi {
            Colormap::Sequential { lo, hi }
        } else {
            Colormap::Sequential { lo: 0.0, hi: 1.0 }
        }
    }

    /// The value range `(min, max)` the colours span.
    pub fn range(&self) -> (f32, f32) {
        match *self {
            Colormap::Diverging { limit } => {
                let l = sanitize_limit(limit);
                (-l, l)
            }
            Colormap::Sequential { lo, hi } => sanitize_range(lo, hi),
        }
    }

    /// Where `value` lies along the map, in [0, 1] (NaN for NaN).
    pub fn position(&self, value: f32) -> f32 {
        if value.is_nan() {
            return f32::NAN;
        }
        let (lo, hi) = self.range();
        if hi > lo {
            ((value - lo) / (hi - lo)).clamp(0.0, 1.0)
        } else {
            0.5
        }
    }

    /// The sRGB colour of `value`.
    pub fn color(&self, value: f32) -> [u8; 3] {
        let t = self.position(value);
        if t.is_nan() {
            return NAN_COLOR;
        }
        self.color_at(t)
    }

    /// The colour at position `t` ∈ [0, 1] along the map (clamped).
    pub fn color_at(&self, t: f32) -> [u8; 3] {
        let stops: &[[u8; 3]] = match self {
            Colormap::Diverging { .. } => &DIVERGING,
            Colormap::Sequential { .. } => &VIRIDIS,
        };
        let t = if t.is_nan() { 0.5 } else { t.clamp(0.0, 1.0) };
        let x = t * (stops.len() - 1) as f32;
        let i = (x.floor() as usize).min(stops.len() - 2);
        let f = x - i as f32;
        let (a, b) = (stops[i], stops[i + 1]);
        [0, 1, 2].map(|k| (a[k] as f32 + f * (b[k] as f32 - a[k] as f32)).round() as u8)
    }
}

fn sanitize_limit(limit: f32) -> f32 {
    if limit > 0.0 && limit.is_finite() {
        limit
    } else {
        1.0
    }
}

fn sanitize_range(lo: f32, hi: f32) -> (f32, f32) {
    if lo.is_finite() && hi.is_finite() && lo <= hi {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diverging_endpoints_are_blue_white_red() {
        let m = Colormap::Diverging { limit: 0.25 };
        assert_eq!(m.color(-0.25), DIVERGING[0]);
        assert_eq!(m.color(0.0), [255, 255, 255]);
        assert_eq!(m.color(0.25), DIVERGING[4]);
        let blue = m.color(-0.25);
        let red = m.color(0.25);
        assert!(blue[2] > blue[0] && red[0] > red[2]);
        // Beyond the range: clamped.
        assert_eq!(m.color(-7.0), DIVERGING[0]);
        assert_eq!(m.color(f32::INFINITY), DIVERGING[4]);
    }

    #[test]
    fn diverging_is_symmetric_in_lightness() {
        let m = Colormap::Diverging { limit: 1.0 };
        for v in [0.1f32, 0.3, 0.5, 0.8] {
            let sum = |c: [u8; 3]| c.iter().map(|&x| x as i32).sum::<i32>();
            let (n, p) = (sum(m.color(-v)), sum(m.color(v)));
            // Not exact (the stops are ColorBrewer's), but neither side is much darker.
            assert!((n - p).abs() < 90, "{v}: {n} vs {p}");
        }
    }

    #[test]
    fn sequential_endpoints_are_viridis_ends() {
        let m = Colormap::Sequential { lo: 2.0, hi: 4.0 };
        assert_eq!(m.color(2.0), VIRIDIS[0]);
        assert_eq!(m.color(4.0), VIRIDIS[8]);
        assert_eq!(m.color(3.0), VIRIDIS[4]);
    }

    #[test]
    fn nan_is_mid_gray_and_bad_ranges_fall_back() {
        assert_eq!(
            Colormap::Diverging { limit: 1.0 }.color(f32::NAN),
            NAN_COLOR
        );
        assert_eq!(Colormap::Diverging { limit: f32::NAN }.range(), (-1.0, 1.0));
        assert_eq!(Colormap::Diverging { limit: 0.0 }.range(), (-1.0, 1.0));
        assert_eq!(
            Colormap::Sequential { lo: 3.0, hi: 1.0 }.range(),
            (0.0, 1.0)
        );
        // A zero-width range maps everything to the middle.
        let flat = Colormap::Sequential { lo: 1.0, hi: 1.0 };
        assert_eq!(flat.color(1.0), VIRIDIS[4]);
    }

    #[test]
    fn ranges_from_values_ignore_nan() {
        let v = [0.5, -2.0, f32::NAN, 1.0];
        assert_eq!(
            Colormap::diverging_for(&v),
            Colormap::Diverging { limit: 2.0 }
        );
        assert_eq!(
            Colormap::sequential_for(&v),
            Colormap::Sequential { lo: -2.0, hi: 1.0 }
        );
        assert_eq!(
            Colormap::diverging_for(&[f32::NAN]),
            Colormap::Diverging { limit: 1.0 }
        );
    }
}
