//! What every drawing of a figure shares: colours, rectangles of logical pixels, text sizes
//! and alignment, and the plotters styles made of them. The [`canvas`](super::canvas) and the
//! [`chart`](super::chart)s drawn on it both use these; neither is needed to name them.

use super::font;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A colour, 8 bits a channel.
pub type Rgb = [u8; 3];

pub const WHITE: Rgb = [255, 255, 255];
pub const BLACK: Rgb = [0, 0, 0];

/// A rectangle of logical pixels `[x, x+w) x [y, y+h)`, `y` growing downwards.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rect {
    pub x: i32,
    pub y: i32,
    pub w: i32,
    pub h: i32,
}

impl Rect {
    pub const fn new(x: i32, y: i32, w: i32, h: i32) -> Rect {
        Rect { x, y, w, h }
    }
    pub fn right(&self) -> i32 {
        self.x + self.w
    }
    pub fn bottom(&self) -> i32 {
        self.y + self.h
    }
    /// The rectangle shrunk by `left, top, right, bottom` pixels (never below zero size).
    pub fn inset(&self, left: i32, top: i32, right: i32, bottom: i32) -> Rect {
        Rect::new(self.x + left, self.y + top, (self.w - left - right).max(0), (self.h - top - bottom).max(0))
    }
}

/// Where a text is anchored horizontally.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Centre,
    Right,
}

/// Text sizes in logical pixels: figures are laid out so that these stay readable when a
/// figure is scaled to a column width.
pub mod size {
    pub const TITLE: f64 = 17.0;
    pub const LABEL: f64 = 14.0;
    pub const TICK: f64 = 12.5;
}

/// `c` at opacity `alpha`, for plotters.
pub(crate) fn colour(c: Rgb, alpha: f64) -> RGBAColor {
    RGBColor(c[0], c[1], c[2]).mix(alpha.clamp(0.0, 1.0))
}

/// Text of `size` logical pixels at `s` device pixels per logical pixel, anchored as `h` says
/// (vertically at its middle or its top), reading upwards if `up`.
pub(crate) fn text_style(size: f64, c: Rgb, h: Align, middle: bool, up: bool, s: f64) -> TextStyle<'static> {
    let hp = match h {
        Align::Left => HPos::Left,
        Align::Centre => HPos::Center,
        Align::Right => HPos::Right,
    };
    let mut t = TextStyle::from((font::FAMILY, size * s).into_font());
    t.color = RGBColor(c[0], c[1], c[2]).to_backend_color();
    let t = t.pos(Pos::new(hp, if middle { VPos::Center } else { VPos::Top }));
    if up {
        t.transform(FontTransform::Rotate270)
    } else {
        t
    }
}
