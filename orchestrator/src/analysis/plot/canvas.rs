//! A figure as a list of drawing operations in logical pixels, rendered by plotters twice:
//! to a PNG at [`PNG_SCALE`] times the logical size (plotters' bitmap backend, text
//! anti-aliased from the bundled font) and to an SVG of the logical size (plotters' SVG
//! backend, real text elements).
//!
//! Rendering is a pure function of the operations: no time stamps, no hash-map order, no
//! system font; the PNG is encoded here with fixed settings. Equal inputs give byte-identical
//! PNG and SVG files (the run folder's plots are compared byte for byte between equivalent
//! runs).

use super::chart::Chart;
use super::font;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// A colour, 8 bits a channel.
pub type Rgb = [u8; 3];

pub const WHITE: Rgb = [255, 255, 255];
pub const BLACK: Rgb = [0, 0, 0];

/// The PNG has this many pixels per logical pixel on each axis (the SVG has one).
pub const PNG_SCALE: u32 = 2;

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

#[derive(Debug, Clone, PartialEq)]
enum Op {
    Fill { r: Rect, c: Rgb, alpha: f64 },
    Outline { r: Rect, c: Rgb },
    Path { pts: Vec<(f64, f64)>, width: f64, c: Rgb, alpha: f64 },
    Disc { x: f64, y: f64, r: f64, c: Rgb, alpha: f64 },
    Ring { x: f64, y: f64, r: f64, width: f64, c: Rgb },
    Text { x: f64, y: f64, s: String, size: f64, c: Rgb, h: Align, middle: bool, up: bool },
    Chart { area: Rect, chart: Box<Chart> },
}

/// A figure: a white page of `w x h` logical pixels and what is drawn on it, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    w: u32,
    h: u32,
    ops: Vec<Op>,
}

/// The rendered PNG pixels (RGB, `PNG_SCALE` per logical pixel), for tests and checks.
#[derive(Debug, Clone)]
pub struct Raster {
    pub w: u32,
    pub h: u32,
    pub px: Vec<u8>,
}

impl Raster {
    /// The colour at logical pixel `(x, y)` (the middle of its block); None outside.
    pub fn get(&self, x: i32, y: i32) -> Option<Rgb> {
        let s = PNG_SCALE as i64;
        let (px, py) = (x as i64 * s + s / 2, y as i64 * s + s / 2);
        (x >= 0 && y >= 0 && px < self.w as i64 && py < self.h as i64).then(|| {
            let i = (py as usize * self.w as usize + px as usize) * 3;
            [self.px[i], self.px[i + 1], self.px[i + 2]]
        })
    }
}

pub(crate) fn colour(c: Rgb, alpha: f64) -> RGBAColor {
    RGBColor(c[0], c[1], c[2]).mix(alpha.clamp(0.0, 1.0))
}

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

type Fallible = Result<(), String>;

impl Canvas {
    /// A `w x h` white figure. Panics on a zero or absurd size (a caller bug).
    pub fn new(w: u32, h: u32) -> Canvas {
        assert!(w > 0 && h > 0 && (w as u64) * (h as u64) <= 16 << 20, "canvas size {w}x{h}");
        Canvas { w, h, ops: Vec::new() }
    }
    pub fn width(&self) -> u32 {
        self.w
    }
    pub fn height(&self) -> u32 {
        self.h
    }
    /// The whole canvas as a rectangle.
    pub fn rect(&self) -> Rect {
        Rect::new(0, 0, self.w as i32, self.h as i32)
    }
    pub fn fill_rect(&mut self, r: Rect, c: Rgb) {
        self.fill_rect_alpha(r, c, 1.0);
    }
    pub fn fill_rect_alpha(&mut self, r: Rect, c: Rgb, alpha: f64) {
        if r.w > 0 && r.h > 0 {
            self.ops.push(Op::Fill { r, c, alpha });
        }
    }
    /// A one-pixel frame just inside `r`.
    pub fn outline(&mut self, r: Rect, c: Rgb) {
        self.ops.push(Op::Outline { r, c });
    }
    /// A polyline through `points`, `width` pixels wide.
    pub fn stroke(&mut self, points: &[(f64, f64)], width: f64, c: Rgb, alpha: f64) {
        if !points.is_empty() {
            self.ops.push(Op::Path { pts: points.to_vec(), width, c, alpha });
        }
    }
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: Rgb) {
        self.stroke(&[a, b], width, c, 1.0);
    }
    pub fn disc(&mut self, x: f64, y: f64, r: f64, c: Rgb, alpha: f64) {
        self.ops.push(Op::Disc { x, y, r, c, alpha });
    }
    pub fn ring(&mut self, x: f64, y: f64, r: f64, width: f64, c: Rgb) {
        self.ops.push(Op::Ring { x, y, r, width, c });
    }
    /// Text whose top edge is at `y`, anchored at `x` as `align` says.
    pub fn text(&mut self, x: f64, y: f64, s: &str, size: f64, c: Rgb, align: Align) {
        self.ops.push(Op::Text { x, y, s: s.to_string(), size, c, h: align, middle: false, up: false });
    }
    /// Text centred vertically on `y`.
    pub fn text_middle(&mut self, x: f64, y: f64, s: &str, size: f64, c: Rgb, align: Align) {
        self.ops.push(Op::Text { x, y, s: s.to_string(), size, c, h: align, middle: true, up: false });
    }
    /// Text reading upwards, centred on `(x, y)`.
    pub fn text_up(&mut self, x: f64, y: f64, s: &str, size: f64, c: Rgb) {
        self.ops.push(Op::Text { x, y, s: s.to_string(), size, c, h: Align::Centre, middle: true, up: true });
    }
    /// A chart drawn by plotters into `area`.
    pub fn chart(&mut self, area: Rect, chart: &Chart) {
        self.ops.push(Op::Chart { area, chart: Box::new(chart.clone()) });
    }

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, s: f64) -> Fallible {
        font::ensure();
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE_RGB).map_err(e)?;
        let p = |v: f64| (v * s).round() as i32;
        for op in &self.ops {
            match op {
                Op::Fill { r, c, alpha } => {
                    let rect = Rectangle::new(
                        [(p(r.x as f64), p(r.y as f64)), (p(r.right() as f64), p(r.bottom() as f64))],
                        colour(*c, *alpha).filled(),
                    );
                    root.draw(&rect).map_err(e)?;
                }
                Op::Outline { r, c } => {
                    let (x0, y0, x1, y1) = (p(r.x as f64), p(r.y as f64), p(r.right() as f64), p(r.bottom() as f64));
                    let w = PNG_SCALE.min(s as u32).max(1) as i32;
                    for band in [[(x0, y0), (x1, y0 + w)], [(x0, y1 - w), (x1, y1)], [(x0, y0), (x0 + w, y1)], [(x1 - w, y0), (x1, y1)]] {
                        root.draw(&Rectangle::new(band, colour(*c, 1.0).filled())).map_err(e)?;
                    }
                }
                Op::Path { pts, width, c, alpha } => {
                    let px: Vec<(i32, i32)> = pts.iter().map(|&(x, y)| (p(x), p(y))).collect();
                    let style = ShapeStyle { color: colour(*c, *alpha), filled: false, stroke_width: ((width * s).round() as u32).max(1) };
                    root.draw(&PathElement::new(px, style)).map_err(e)?;
                }
                Op::Disc { x, y, r, c, alpha } => {
                    root.draw(&Circle::new((p(*x), p(*y)), ((r * s).round() as i32).max(1), colour(*c, *alpha).filled())).map_err(e)?;
                }
                Op::Ring { x, y, r, width, c } => {
                    let style = ShapeStyle { color: colour(*c, 1.0), filled: false, stroke_width: ((width * s).round() as u32).max(1) };
                    root.draw(&Circle::new((p(*x), p(*y)), ((r * s).round() as i32).max(1), style)).map_err(e)?;
                }
                Op::Text { x, y, s: text, size, c, h, middle, up } => {
                    root.draw(&Text::new(text.clone(), (p(*x), p(*y)), text_style(*size, *c, *h, *middle, *up, s))).map_err(e)?;
                }
                Op::Chart { area, chart } => {
                    let sub = root.clone().shrink((p(area.x as f64), p(area.y as f64)), (p(area.w as f64) as u32, p(area.h as f64) as u32));
                    chart.render(&sub, s)?;
                }
            }
        }
        root.present().map_err(e)
    }

    /// The rendered pixels of the PNG.
    pub fn raster(&self) -> Result<Raster, String> {
        let (w, h) = (self.w * PNG_SCALE, self.h * PNG_SCALE);
        let mut px = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut px, (w, h)).into_drawing_area();
            self.render(&root, PNG_SCALE as f64)?;
        }
        Ok(Raster { w, h, px })
    }

    /// The figure as PNG bytes (8-bit RGB, no time stamp or other varying chunk).
    pub fn encode_png(&self) -> Result<Vec<u8>, String> {
        let r = self.raster()?;
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, r.w, r.h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Default);
            enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
            let mut wr = enc.write_header().map_err(|e| e.to_string())?;
            wr.write_image_data(&r.px).map_err(|e| e.to_string())?;
        }
        Ok(out)
    }

    /// The figure as an SVG document.
    pub fn encode_svg(&self) -> Result<String, String> {
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, (self.w, self.h)).into_drawing_area();
            self.render(&root, 1.0)?;
        }
        Ok(out)
    }

    /// Write `dir/stem.png` and `dir/stem.svg`; returns both paths.
    pub fn save(&self, dir: &Path, stem: &str) -> Result<[PathBuf; 2], SaveError> {
        let png = dir.join(format!("{stem}.png"));
        let svg = dir.join(format!("{stem}.svg"));
        let bytes = self.encode_png().map_err(|m| SaveError::Draw { path: png.clone(), message: m })?;
        std::fs::write(&png, bytes).map_err(|e| SaveError::Write { path: png.clone(), source: e })?;
        let text = self.encode_svg().map_err(|m| SaveError::Draw { path: svg.clone(), message: m })?;
        std::fs::write(&svg, text).map_err(|e| SaveError::Write { path: svg.clone(), source: e })?;
        Ok([png, svg])
    }
}

const WHITE_RGB: RGBColor = RGBColor(255, 255, 255);

/// Why a figure could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    #[error("drawing {}: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    #[error("writing {}: {source}", path.display())]
    Write { path: PathBuf, source: std::io::Error },
}

impl SaveError {
    pub fn path(&self) -> &Path {
        match self {
            SaveError::Draw { path, .. } | SaveError::Write { path, .. } => path,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let mut r = png::Decoder::new(bytes).read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    #[test]
    fn png_holds_the_drawn_pixels_at_the_png_scale() {
        let mut c = Canvas::new(7, 5);
        c.fill_rect(Rect::new(2, 1, 2, 2), [9, 9, 9]);
        let bytes = c.encode_png().unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let (info, px) = decode(&bytes);
        assert_eq!((info.width, info.height), (7 * PNG_SCALE, 5 * PNG_SCALE));
        let r = c.raster().unwrap();
        assert_eq!(r.px, px);
        assert_eq!(r.get(2, 1), Some([9, 9, 9]));
        assert_eq!(r.get(3, 2), Some([9, 9, 9]));
        assert_eq!(r.get(4, 2), Some(WHITE));
        assert_eq!(r.get(1, 1), Some(WHITE));
        assert_eq!(r.get(7, 0), None);
    }

    #[test]
    fn text_is_anti_aliased() {
        let mut c = Canvas::new(120, 40);
        c.text(4.0, 4.0, "Swarm 42", size::TITLE, BLACK, Align::Left);
        let r = c.raster().unwrap();
        let mut greys: Vec<u8> = r.px.chunks(3).filter(|p| p[0] == p[1] && p[1] == p[2]).map(|p| p[0]).collect();
        greys.sort_unstable();
        greys.dedup();
        // black, white and many shades between: glyph edges are blended, not 1-bit
        assert!(greys.len() > 20, "{} grey levels", greys.len());
        assert!(greys.contains(&0) || greys[0] < 40, "no dark ink: {greys:?}");
    }

    #[test]
    fn svg_has_the_logical_size_and_real_text() {
        let mut c = Canvas::new(200, 100);
        c.text(10.0, 10.0, "coverage & step", size::LABEL, BLACK, Align::Left);
        c.fill_rect(Rect::new(0, 50, 20, 10), [255, 0, 0]);
        let svg = c.encode_svg().unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{svg}");
        assert!(svg.contains(r#"width="200""#) && svg.contains(r#"height="100""#), "{svg}");
        assert!(svg.contains("coverage &amp; step") && svg.contains("sans-serif"), "{svg}");
        assert!(svg.contains("#FF0000"), "{svg}");
    }

    #[test]
    fn equal_figures_render_equal_bytes() {
        let draw = || {
            let mut c = Canvas::new(90, 60);
            c.stroke(&[(3.0, 3.0), (80.0, 50.0), (10.0, 55.0)], 1.5, [0, 0, 200], 0.6);
            c.disc(40.0, 30.0, 6.0, [200, 0, 0], 0.5);
            c.text_up(8.0, 30.0, "y", size::TICK, BLACK);
            c
        };
        assert_eq!(draw().encode_png().unwrap(), draw().encode_png().unwrap());
        assert_eq!(draw().encode_svg().unwrap(), draw().encode_svg().unwrap());
    }
}
