//! The disk-to-point form factor (Wassenius eq. 1, after Bunnell 2005) and the scalar kernel.
//!
//! For a receiver at `p_r` with normal `n_r` and an emitter disk at `p_e` with normal `n_e` and
//! area `A`, with `d = p_e − p_r` and `r² = d·d`:
//!
//! ```text
//!   F = A · cosθE · cosθR / (π r² + A),   cosθR = max(0, n_r·d)/r,  cosθE = max(0, −n_e·d)/r
//! ```
//!
//! No square root is needed: `cosθE·cosθR = max(0, n_r·d)·max(0, −n_e·d) / r²`. Pairs at the
//! same position (`r² = 0`: the receiver itself, or an unwelded duplicate vertex) contribute 0,
//! and so do pairs beyond the range (`r² > R²`). For a disk of radius R facing the receiver on its
//! axis the form factor is exactly R²/(r² + R²), the cosine-weighted fraction of the hemisphere
//! the disk covers.
//!
//! The scalar functions here are the *oracle*: every faster kernel is tested against them.

use crate::element::Element;
use std::f32::consts::PI;

/// Form factor of emitter `e` seen from receiver `r`, with squared range cutoff `range2`
/// (`f32::INFINITY` for none). Both cosines are clamped at 0 (front faces only).
#[cfg(any(test, feature = "internals"))]
#[inline]
pub fn form_factor(r: &Element, e: &Element, range2: f32) -> f32 {
    form_factor_weighted(r, e, e.area, range2)
}

/// As [`form_factor`], with the numerator's area replaced by `weighted_area` (the emitter's area
/// times its weight; Bunnell's later passes weight an emitter by its own accessibility).
#[inline]
pub fn form_factor_weighted(r: &Element, e: &Element, weighted_area: f32, range2: f32) -> f32 {
    let d = [
        e.position[0] - r.position[0],
        e.position[1] - r.position[1],
        e.position[2] - r.position[2],
    ];
    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if !(r2 > 0.0 && r2 <= range2) {
        return 0.0;
    }
    let cos_r = r.normal[0] * d[0] + r.normal[1] * d[1] + r.normal[2] * d[2];
    let cos_e = -(e.normal[0] * d[0] + e.normal[1] * d[1] + e.normal[2] * d[2]);
    if cos_r <= 0.0 || cos_e <= 0.0 {
        return 0.0;
    }
    weighted_area * cos_r * cos_e / (r2 * (PI * r2 + e.area))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn el(p: [f32; 3], n: [f32; 3], a: f32) -> Element {
        Element {
            position: p,
            normal: n,
            area: a,
        }
    }

    #[test]
    fn on_axis_facing_disk_is_r2_over_h2_plus_r2() {
        // A disk of radius R at height h, facing down at a receiver facing up.
        for (radius, h) in [(1.0f32, 1.0f32), (0.5, 2.0), (3.0, 0.25)] {
            let a = PI * radius * radius;
            let f = form_factor(
                &el([0.0; 3], [0.0, 0.0, 1.0], 0.0),
                &el([0.0, 0.0, h], [0.0, 0.0, -1.0], a),
                f32::INFINITY,
            );
            let expect = radius * radius / (h * h + radius * radius);
            assert!(
                (f - expect).abs() < 1e-6,
                "R={radius} h={h}: {f} vs {expect}"
            );
        }
    }

    #[test]
    fn hand_computed_oblique_pair() {
        // Receiver at origin facing +z; emitter at (1,0,1) facing (−1,0,0), area 0.5.
        // d = (1,0,1), r² = 2, n_r·d = 1, −n_e·d = 1 → F = 0.5·1·1/(2·(2π + 0.5)).
        let f = form_factor(
            &el([0.0; 3], [0.0, 0.0, 1.0], 1.0),
            &el([1.0, 0.0, 1.0], [-1.0, 0.0, 0.0], 0.5),
            f32::INFINITY,
        );
        let expect = 0.5 / (2.0 * (2.0 * PI + 0.5));
        assert!((f - expect).abs() < 1e-7, "{f} vs {expect}");
    }

    #[test]
    fn back_faces_below_horizon_coincident_and_out_of_range_are_zero() {
        let r = el([0.0; 3], [0.0, 0.0, 1.0], 1.0);
        // Emitter above, but facing away (its back is seen): 0 with the front-face convention.
        assert_eq!(
            form_factor(
                &r,
                &el([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], 1.0),
                f32::INFINITY
            ),
            0.0
        );
        // Emitter below the receiver's horizon.
        assert_eq!(
            form_factor(
                &r,
                &el([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], 1.0),
                f32::INFINITY
            ),
            0.0
        );
        // Coincident.
        assert_eq!(
            form_factor(&r, &el([0.0; 3], [0.0, 0.0, -1.0], 1.0), f32::INFINITY),
            0.0
        );
        // Beyond the range (r = 2 > 1.5), and exactly at it (counts).
        let e = el([0.0, 0.0, 2.0], [0.0, 0.0, -1.0], 1.0);
        assert_eq!(form_factor(&r, &e, 1.5 * 1.5), 0.0);
        assert!(form_factor(&r, &e, 4.0) > 0.0);
    }
}
