//! How accessibility values become other encodings: 8-bit gray.

/// The 8-bit gray of an accessibility value (NaN → 255, fully open).
pub fn gray(a: f32) -> u8 {
    if a.is_nan() {
        255
    } else {
        (a.clamp(0.0, 1.0) * 255.0).round() as u8
    }
}
