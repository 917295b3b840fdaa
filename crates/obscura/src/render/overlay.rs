//! Overlays drawn on a finished picture: one-line text labels in an embedded 5×7 bitmap font,
//! and a vertical colour bar with its range written beside it.
//!
//! The font is our own, drawn for this file: digits, upper- and lower-case ASCII letters and
//! the punctuation that captions need (`. , - + = : / ( ) % _ < > * ? |` and space). Any other
//! character is drawn as `?`. Glyphs are 5 pixels wide and 7 tall, scaled by an integer factor;
//! each row is a 5-bit mask, the high bit leftmost.

use super::colormap::Colormap;
use super::image::Image;

/// Glyph cell: 5 columns of ink plus 1 of spacing, 7 rows.
const GLYPH_W: u32 = 5;
const GLYPH_H: u32 = 7;
const ADVANCE: u32 = GLYPH_W + 1;

#[rustfmt::skip]
const FONT: &[(char, [u8; 7])] = &[
    (' ', [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000]),
    ('0', [0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110]),
    ('1', [0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('2', [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111]),
    ('3', [0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110]),
    ('4', [0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010]),
    ('5', [0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110]),
    ('6', [0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110]),
    ('7', [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000]),
    ('8', [0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110]),
    ('9', [0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100]),
    ('A', [0b01110, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001]),
    ('B', [0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110]),
    ('C', [0b01110, 0b10001, 0b10000, 0b10000, 0b10000, 0b10001, 0b01110]),
    ('D', [0b11100, 0b10010, 0b10001, 0b10001, 0b10001, 0b10010, 0b11100]),
    ('E', [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111]),
    ('F', [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b10000]),
    ('G', [0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111]),
    ('H', [0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001]),
    ('I', [0b01110, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('J', [0b00111, 0b00010, 0b00010, 0b00010, 0b00010, 0b10010, 0b01100]),
    ('K', [0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001]),
    ('L', [0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b10000, 0b11111]),
    ('M', [0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001]),
    ('N', [0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001]),
    ('O', [0b01110, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110]),
    ('P', [0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000, 0b10000]),
    ('Q', [0b01110, 0b10001, 0b10001, 0b10001, 0b10101, 0b10010, 0b01101]),
    ('R', [0b11110, 0b10001, 0b10001, 0b11110, 0b10100, 0b10010, 0b10001]),
    ('S', [0b01111, 0b10000, 0b10000, 0b01110, 0b00001, 0b00001, 0b11110]),
    ('T', [0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100]),
    ('U', [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01110]),
    ('V', [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100]),
    ('W', [0b10001, 0b10001, 0b10001, 0b10101, 0b10101, 0b10101, 0b01010]),
    ('X', [0b10001, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001, 0b10001]),
    ('Y', [0b10001, 0b10001, 0b10001, 0b01010, 0b00100, 0b00100, 0b00100]),
    ('Z', [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b11111]),
    ('a', [0b00000, 0b00000, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111]),
    ('b', [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b11110]),
    ('c', [0b00000, 0b00000, 0b01110, 0b10000, 0b10000, 0b10001, 0b01110]),
    ('d', [0b00001, 0b00001, 0b01101, 0b10011, 0b10001, 0b10001, 0b01111]),
    ('e', [0b00000, 0b00000, 0b01110, 0b10001, 0b11111, 0b10000, 0b01110]),
    ('f', [0b00110, 0b01001, 0b01000, 0b11100, 0b01000, 0b01000, 0b01000]),
    ('g', [0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110]),
    ('h', [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001]),
    ('i', [0b00100, 0b00000, 0b01100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('j', [0b00010, 0b00000, 0b00110, 0b00010, 0b00010, 0b10010, 0b01100]),
    ('k', [0b10000, 0b10000, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010]),
    ('l', [0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110]),
    ('m', [0b00000, 0b00000, 0b11010, 0b10101, 0b10101, 0b10001, 0b10001]),
    ('n', [0b00000, 0b00000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001]),
    ('o', [0b00000, 0b00000, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110]),
    ('p', [0b00000, 0b00000, 0b11110, 0b10001, 0b11110, 0b10000, 0b10000]),
    ('q', [0b00000, 0b00000, 0b01101, 0b10011, 0b01111, 0b00001, 0b00001]),
    ('r', [0b00000, 0b00000, 0b10110, 0b11001, 0b10000, 0b10000, 0b10000]),
    ('s', [0b00000, 0b00000, 0b01110, 0b10000, 0b01110, 0b00001, 0b11110]),
    ('t', [0b01000, 0b01000, 0b11100, 0b01000, 0b01000, 0b01001, 0b00110]),
    ('u', [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b10011, 0b01101]),
    ('v', [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100]),
    ('w', [0b00000, 0b00000, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010]),
    ('x', [0b00000, 0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001]),
    ('y', [0b00000, 0b00000, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110]),
    ('z', [0b00000, 0b00000, 0b11111, 0b00010, 0b00100, 0b01000, 0b11111]),
    ('.', [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b01100]),
    (',', [0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b00100, 0b01000]),
    ('-', [0b00000, 0b00000, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000]),
    ('+', [0b00000, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0b00000]),
    ('=', [0b00000, 0b00000, 0b11111, 0b00000, 0b11111, 0b00000, 0b00000]),
    (':', [0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b01100, 0b00000]),
    ('/', [0b00001, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b10000]),
    ('(', [0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010]),
    (')', [0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000]),
    ('%', [0b11000, 0b11001, 0b00010, 0b00100, 0b01000, 0b10011, 0b00011]),
    ('_', [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b11111]),
    ('<', [0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010]),
    ('>', [0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000]),
    ('*', [0b00000, 0b00100, 0b10101, 0b01110, 0b10101, 0b00100, 0b00000]),
    ('?', [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b00000, 0b00100]),
    ('|', [0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100]),
];

/// The rows of `c`'s glyph (`?` for characters the font lacks).
fn glyph(c: char) -> [u8; 7] {
    let find = |c: char| FONT.iter().find(|(g, _)| *g == c).map(|(_, rows)| *rows);
    find(c).or_else(|| find('?')).unwrap_or([0; 7])
}

/// The width in pixels of `text` drawn at `scale` (no trailing spacing).
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    (n * ADVANCE).saturating_sub(1) * scale.max(1)
}

/// The height in pixels of a line of text drawn at `scale`.
pub fn text_height(scale: u32) -> u32 {
    GLYPH_H * scale.max(1)
}

/// A value written compactly for a label: about 3 significant digits, scientific notation for
/// very small or large magnitudes, `-0` written as `0`.
pub fn format_value(v: f32) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let decimals = (2 - a.log10().floor() as i32).clamp(0, 4) as usize;
    format!("{v:.decimals$}")
}

impl Image {
    /// Draws `text` with its top-left corner at `(x, y)`, each font pixel a `scale × scale`
    /// block of `color`. Parts outside the image are clipped.
    pub fn draw_text(&mut self, x: i64, y: i64, text: &str, scale: u32, color: [u8; 3]) {
        let s = scale.clamp(1, 64) as i64;
        for (k, c) in text.chars().enumerate() {
            let gx = x + k as i64 * ADVANCE as i64 * s;
            if gx >= self.width() as i64 {
                break;
            }
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..GLYPH_W as i64 {
                    if bits & (1 << (GLYPH_W as i64 - 1 - col)) != 0 {
                        self.fill_rect(gx + col * s, y + row as i64 * s, s, s, color, 1.0);
                    }
                }
            }
        }
    }

    /// Writes a one-line caption in the top-left corner, dark on a light translucent plate,
    /// at a size that suits the image (font scale = height / 200, at least 1).
    pub fn draw_label(&mut self, text: &str) {
        let s = label_scale(self.height());
        let pad = 3 * s as i64;
        let (w, h) = (text_width(text, s) as i64, text_height(s) as i64);
        self.fill_rect(pad, pad, w + 2 * pad, h + 2 * pad, [255, 255, 255], 0.75);
        self.draw_text(2 * pad, 2 * pad, text, s, [20, 20, 20]);
    }

    /// Draws a vertical colour bar for `colormap` near the right edge, the maximum written at
    /// its top, the minimum at its bottom (and 0 at its middle for a diverging map).
    pub fn draw_color_bar(&mut self, colormap: &Colormap) {
        let s = label_scale(self.height()) as i64;
        let (w, h) = (self.width() as i64, self.height() as i64);
        let (lo, hi) = colormap.range();
        let labels = [format_value(hi), format_value(lo)];
        let label_w = labels
            .iter()
            .map(|l| text_width(l, s as u32) as i64)
            .max()
            .unwrap_or(0);
        let bar_w = 6 * s;
        let bar_h = (h * 3 / 5).max(2);
        let margin = 4 * s;
        let x0 = w - margin - label_w - 2 * s - bar_w;
        let y0 = (h - bar_h) / 2;
        let text_h = text_height(s as u32) as i64;
        // Plate behind bar and labels.
        self.fill_rect(
            x0 - 2 * s,
            y0 - text_h / 2 - 2 * s,
            bar_w + label_w + 6 * s,
            bar_h + text_h + 4 * s,
            [255, 255, 255],
            0.6,
        );
        for row in 0..bar_h {
            let t = 1.0 - row as f32 / (bar_h - 1) as f32;
            let c = colormap.color_at(t);
            self.fill_rect(x0, y0 + row, bar_w, 1, c, 1.0);
        }
        // Thin dark frame.
        let frame = [60, 60, 60];
        self.fill_rect(x0 - 1, y0 - 1, bar_w + 2, 1, frame, 1.0);
        self.fill_rect(x0 - 1, y0 + bar_h, bar_w + 2, 1, frame, 1.0);
        self.fill_rect(x0 - 1, y0, 1, bar_h, frame, 1.0);
        self.fill_rect(x0 + bar_w, y0, 1, bar_h, frame, 1.0);
        let tx = x0 + bar_w + 2 * s;
        let ink = [20, 20, 20];
        self.draw_text(tx, y0 - text_h / 2, &labels[0], s as u32, ink);
        self.draw_text(tx, y0 + bar_h - text_h / 2, &labels[1], s as u32, ink);
        if matches!(colormap, Colormap::Diverging { .. }) {
            self.draw_text(tx, y0 + bar_h / 2 - text_h / 2, "0", s as u32, ink);
        }
    }
}

fn label_scale(height: u32) -> u32 {
    (height / 200).clamp(1, 16)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ink_count(img: &Image, bg: [u8; 3]) -> usize {
        (0..img.height())
            .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get(x, y) != Some(bg))
            .count()
    }

    #[test]
    fn font_has_every_character_a_caption_needs_and_no_duplicates() {
        for c in "RMSE 0.0123 teapot L/12 =:-+()%_,<>*?|"
            .chars()
            .chain('a'..='z')
            .chain('A'..='Z')
            .chain('0'..='9')
        {
            assert!(FONT.iter().any(|(g, _)| *g == c), "missing {c:?}");
        }
        for (i, (c, rows)) in FONT.iter().enumerate() {
            assert!(FONT[i + 1..].iter().all(|(d, _)| d != c), "duplicate {c:?}");
            assert!(rows.iter().all(|&r| r < 32), "{c:?} is wider than 5");
            if *c != ' ' {
                assert!(rows.iter().any(|&r| r != 0), "{c:?} is blank");
            }
        }
    }

    #[test]
    fn text_is_drawn_at_the_requested_scale() {
        let bg = [255; 3];
        let mut img = Image::new(40, 20, bg);
        img.draw_text(1, 1, "1", 1, [0; 3]);
        // '1' has 4 + 1 + 1 + 1 + 1 + 1 + 3 ... = 12 lit pixels; at scale 2, four times as many.
        let lit: u32 = glyph('1').iter().map(|r| r.count_ones()).sum();
        assert_eq!(ink_count(&img, bg), lit as usize);
        let mut img2 = Image::new(40, 20, bg);
        img2.draw_text(1, 1, "1", 2, [0; 3]);
        assert_eq!(ink_count(&img2, bg), 4 * lit as usize);
        assert_eq!(text_width("RMSE", 2), (4 * 6 - 1) * 2);
    }

    #[test]
    fn unknown_characters_draw_as_question_marks_and_clipping_is_safe() {
        let bg = [255; 3];
        let mut a = Image::new(20, 10, bg);
        a.draw_text(0, 0, "é", 1, [0; 3]);
        let mut b = Image::new(20, 10, bg);
        b.draw_text(0, 0, "?", 1, [0; 3]);
        assert_eq!(a, b);
        a.draw_text(-100, -100, "far away", 3, [0; 3]);
        a.draw_text(15, 8, "clipped", 5, [0; 3]);
    }

    #[test]
    fn color_bar_shows_both_ends_of_the_map() {
        let mut img = Image::new(400, 300, [255; 3]);
        let map = Colormap::Diverging { limit: 0.05 };
        img.draw_color_bar(&map);
        let has = |c: [u8; 3]| (0..300).any(|y| (0..400).any(|x| img.get(x, y) == Some(c)));
        assert!(has(map.color_at(0.0)) && has(map.color_at(1.0)));
    }

    #[test]
    fn values_are_formatted_compactly() {
        assert_eq!(format_value(0.0123), "0.0123");
        assert_eq!(format_value(-0.05), "-0.0500");
        assert_eq!(format_value(1.0), "1.00");
        assert_eq!(format_value(123.4), "123");
        assert_eq!(format_value(0.0), "0");
        assert_eq!(format_value(2.5e-5), "2.50e-5");
        assert_eq!(format_value(f32::NAN), "NaN");
    }
}
