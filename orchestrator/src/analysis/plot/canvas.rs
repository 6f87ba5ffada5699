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
use super::style::{colour, text_style, Align, Rect, Rgb};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The PNG has this many pixels per logical pixel on each axis (the SVG has one).
pub const PNG_SCALE: u32 = 2;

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
    use crate::analysis::plot::chart::{Axis, Legend, Series};
    use crate::analysis::plot::style::{size, BLACK, WHITE};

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

    /// Rows of the rendered chart with at least `min` pixels of colour `want` (within 60).
    fn rows_with(c: &Canvas, want: Rgb, min: usize) -> Vec<i32> {
        let r = c.raster().unwrap();
        (0..c.height() as i32)
            .filter(|&y| {
                (0..c.width() as i32)
                    .filter(|&x| r.get(x, y).is_some_and(|p| (0..3).all(|k| (p[k] as i32 - want[k] as i32).abs() < 60)))
                    .count()
                    >= min
            })
            .collect()
    }

    #[test]
    fn a_chart_draws_its_series_inside_the_plot() {
        let mut c = Canvas::new(400, 300);
        let mut ch = Chart::new("t", Axis::new("x"), Axis::new("y").range(0.0, 1.0));
        ch.add(Series::line("a", [255, 0, 0], vec![(0.0, 0.5), (10.0, 0.5)]));
        c.chart(Rect::new(0, 0, 400, 300), &ch);
        // the series is a red horizontal line across most of the width, about half-way down
        let rows = rows_with(&c, [255, 0, 0], 250);
        assert!(!rows.is_empty(), "no red line");
        assert!(rows.iter().all(|&y| y > 100 && y < 200), "{rows:?}");
        // the legend shows the name next to a short red sample; nothing red in the title band
        assert!(rows_with(&c, [255, 0, 0], 1).iter().all(|&y| y > 20), "red above the plot");
    }

    #[test]
    fn a_band_fills_between_its_edges() {
        let mut c = Canvas::new(300, 200);
        let mut ch = Chart::new("", Axis::new("").range(0.0, 10.0), Axis::new("").range(0.0, 10.0));
        ch.legend = Legend::Hidden;
        ch.add(Series::band("", [0, 0, 255], &[0.0, 10.0], &[2.0, 2.0], &[8.0, 8.0]).with_alpha(1.0));
        c.chart(Rect::new(0, 0, 300, 200), &ch);
        let rows = rows_with(&c, [0, 0, 255], 150);
        assert!(rows.len() > 60, "{} blue rows", rows.len());
        // filled between 2 and 8 of 0..10: not up to the top or bottom of the plot
        let (top, bottom) = (rows[0], rows[rows.len() - 1]);
        assert!(top > 25 && bottom < 160, "{top}..{bottom}");
    }
}
