//! The one typeface of every figure: DejaVu Sans (`orchestrator/fonts/DejaVuSans.ttf`, from
//! Debian's `fonts-dejavu-core`, Bitstream Vera licence in
//! `orchestrator/fonts/DejaVuSans-LICENSE.txt`), compiled into the binary and registered with
//! plotters' `ab_glyph` renderer as `sans-serif`, so no font is looked up on the system. SVG
//! files name the family `sans-serif` and let the viewer typeset it.

use plotters::style::{FontDesc, FontFamily, FontStyle};
use std::sync::Once;

static TTF: &[u8] = include_bytes!("../../../fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// The family name figures use.
pub const FAMILY: &str = "sans-serif";

/// Register the bundled font (once per process). Every drawing and measuring entry point
/// calls this first.
pub fn ensure() {
    REGISTER.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, TTF).is_err() {
            panic!("the bundled DejaVuSans.ttf is not a valid font");
        }
    });
}

/// The width in pixels of `s` at `size` pixels (the advance widths of the bundled font).
pub fn text_width(s: &str, size: f64) -> f64 {
    ensure();
    FontDesc::new(FontFamily::Name(FAMILY), size, FontStyle::Normal).box_size(s).map_or(0.0, |(w, _)| w as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_font_measures_text() {
        let w = text_width("step", 14.0);
        assert!(w > 14.0 && w < 60.0, "{w}");
        assert!(text_width("stepstep", 14.0) > 1.8 * w);
        assert!(text_width("step", 28.0) > 1.8 * w);
        assert_eq!(text_width("", 14.0), 0.0);
    }
}
