//! The one font of the plots: the public-domain 8x8 bitmap glyphs of the `font8x8` crate,
//! compiled into the binary, so a plot looks the same on a machine with no fonts installed.
//!
//! Covered: ASCII, Latin-1 (e.g. `×`, `±`, `°`) and Greek (e.g. `τ`, `ε`, `σ`, `λ`); any
//! other character is drawn as `?`.

use font8x8::legacy::{BASIC_LEGACY, GREEK_LEGACY, LATIN_LEGACY};

/// Horizontal advance of one glyph at scale 1 (pixels).
pub const ADVANCE: i32 = 8;
/// Height of one glyph at scale 1 (pixels).
pub const HEIGHT: i32 = 8;

/// The 8 rows of `c`, top first; bit `i` of a row is column `i` from the left.
pub fn glyph(c: char) -> [u8; 8] {
    let u = c as u32;
    match u {
        0x20..=0x7e => BASIC_LEGACY[u as usize],
        0xa0..=0xff => LATIN_LEGACY[(u - 0xa0) as usize],
        0x390..=0x3c9 => GREEK_LEGACY[(u - 0x390) as usize],
        _ => BASIC_LEGACY[b'?' as usize],
    }
}

/// Width in pixels of `s` drawn at `scale`.
pub fn text_width(s: &str, scale: i32) -> i32 {
    s.chars().count() as i32 * ADVANCE * scale.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_for_ascii_latin_and_greek() {
        assert_eq!(glyph(' '), [0; 8]);
        assert_ne!(glyph('A'), [0; 8]);
        assert_ne!(glyph('A'), glyph('B'));
        assert_ne!(glyph('×'), [0; 8]);
        assert_ne!(glyph('τ'), [0; 8]);
        assert_ne!(glyph('σ'), glyph('τ'));
        assert_eq!(glyph('\u{4e00}'), glyph('?'));
    }

    #[test]
    fn width_counts_characters_not_bytes() {
        assert_eq!(text_width("abc", 1), 24);
        assert_eq!(text_width("τσ", 2), 32);
    }
}
