//! An RGB raster with anti-aliased strokes, discs and bitmap text, encoded as PNG.
//!
//! Everything is integer or plain `f64` arithmetic in a fixed order, so the same drawing
//! calls give the same bytes on every run (the run folder's PNGs are compared byte for
//! byte between equivalent runs).

use super::font;
use std::path::Path;

/// A colour, 8 bits a channel.
pub type Rgb = [u8; 3];

pub const WHITE: Rgb = [255, 255, 255];
pub const BLACK: Rgb = [0, 0, 0];

/// A rectangle of pixels `[x, x+w) x [y, y+h)`, `y` growing downwards.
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

/// An RGB image.
#[derive(Debug, Clone)]
pub struct Canvas {
    w: u32,
    h: u32,
    px: Vec<u8>,
    /// Coverage of the stroke being drawn (see [`Canvas::stroke`]), and the pixels it touched.
    mask: Vec<f32>,
    touched: Vec<u32>,
}

/// Blend `c` over `old` with opacity `a` in 0..=255, rounding to nearest.
fn mix(old: u8, c: u8, a: u32) -> u8 {
    ((old as u32 * (255 - a) + c as u32 * a + 127) / 255) as u8
}

/// Opacity 0..=1 as 0..=255.
fn alpha8(a: f64) -> u32 {
    (a.clamp(0.0, 1.0) * 255.0).round() as u32
}

/// Distance from `(px, py)` to the segment `(ax, ay)-(bx, by)`.
fn segment_distance(px: f64, py: f64, ax: f64, ay: f64, bx: f64, by: f64) -> f64 {
    let (dx, dy) = (bx - ax, by - ay);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((px - ax) * dx + (py - ay) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (qx, qy) = (ax + t * dx - px, ay + t * dy - py);
    (qx * qx + qy * qy).sqrt()
}

impl Canvas {
    /// A `w x h` image filled with `bg`. Panics on a zero or absurd size (a caller bug).
    pub fn new(w: u32, h: u32, bg: Rgb) -> Canvas {
        assert!(w > 0 && h > 0 && (w as u64) * (h as u64) <= 64 << 20, "canvas size {w}x{h}");
        let mut px = Vec::with_capacity(w as usize * h as usize * 3);
        for _ in 0..w as usize * h as usize {
            px.extend_from_slice(&bg);
        }
        Canvas { w, h, px, mask: Vec::new(), touched: Vec::new() }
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

    fn index(&self, x: i64, y: i64) -> Option<usize> {
        (x >= 0 && y >= 0 && x < self.w as i64 && y < self.h as i64).then(|| (y as usize * self.w as usize + x as usize) * 3)
    }

    /// The colour at `(x, y)`; None outside.
    pub fn get(&self, x: i32, y: i32) -> Option<Rgb> {
        self.index(x as i64, y as i64).map(|i| [self.px[i], self.px[i + 1], self.px[i + 2]])
    }

    /// Set one pixel (ignored outside).
    pub fn set(&mut self, x: i32, y: i32, c: Rgb) {
        if let Some(i) = self.index(x as i64, y as i64) {
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    fn blend_index(&mut self, i: usize, c: Rgb, a: u32) {
        for (p, &v) in self.px[i..i + 3].iter_mut().zip(&c) {
            *p = mix(*p, v, a);
        }
    }

    /// Blend `c` with opacity `alpha` (0..=1) over one pixel.
    pub fn blend(&mut self, x: i32, y: i32, c: Rgb, alpha: f64) {
        if let Some(i) = self.index(x as i64, y as i64) {
            self.blend_index(i, c, alpha8(alpha));
        }
    }

    /// Fill `r` (clipped) with `c`.
    pub fn fill_rect(&mut self, r: Rect, c: Rgb) {
        self.fill_rect_alpha(r, c, 1.0);
    }

    /// Fill `r` (clipped) with `c` at opacity `alpha`.
    pub fn fill_rect_alpha(&mut self, r: Rect, c: Rgb, alpha: f64) {
        let a = alpha8(alpha);
        let (x0, x1) = (r.x.max(0), r.right().min(self.w as i32));
        let (y0, y1) = (r.y.max(0), r.bottom().min(self.h as i32));
        for y in y0..y1 {
            for x in x0..x1 {
                let i = (y as usize * self.w as usize + x as usize) * 3;
                if a == 255 {
                    self.px[i..i + 3].copy_from_slice(&c);
                } else {
                    self.blend_index(i, c, a);
                }
            }
        }
    }

    /// A one-pixel outline just inside `r`.
    pub fn outline(&mut self, r: Rect, c: Rgb) {
        if r.w <= 0 || r.h <= 0 {
            return;
        }
        self.fill_rect(Rect::new(r.x, r.y, r.w, 1), c);
        self.fill_rect(Rect::new(r.x, r.bottom() - 1, r.w, 1), c);
        self.fill_rect(Rect::new(r.x, r.y, 1, r.h), c);
        self.fill_rect(Rect::new(r.right() - 1, r.y, 1, r.h), c);
    }

    /// Fill the vertical interval `[y0, y1)` (pixel coordinates, in either order) of column
    /// `x` at opacity `alpha`; pixels the interval covers in part get that part of `alpha`.
    pub fn vspan(&mut self, x: i32, y0: f64, y1: f64, c: Rgb, alpha: f64) {
        let (lo, hi) = if y0 <= y1 { (y0, y1) } else { (y1, y0) };
        if !(lo.is_finite() && hi.is_finite()) {
            return;
        }
        for y in lo.floor() as i64..hi.ceil() as i64 {
            let cover = ((y + 1) as f64).min(hi) - (y as f64).max(lo);
            if cover > 0.0 {
                if let Some(i) = self.index(x as i64, y) {
                    self.blend_index(i, c, alpha8(alpha * cover.min(1.0)));
                }
            }
        }
    }

    fn mask_put(&mut self, x: i64, y: i64, cov: f64) {
        if cov <= 0.0 || x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
            return;
        }
        let i = y as usize * self.w as usize + x as usize;
        let cov = cov.min(1.0) as f32;
        if self.mask[i] == 0.0 {
            self.touched.push(i as u32);
        }
        if cov > self.mask[i] {
            self.mask[i] = cov;
        }
    }

    fn mask_segment(&mut self, a: (f64, f64), b: (f64, f64), width: f64) {
        let hw = width / 2.0;
        let reach = hw + 1.0;
        let x0 = (a.0.min(b.0) - reach).floor().max(-1.0) as i64;
        let x1 = (a.0.max(b.0) + reach).ceil().min(self.w as f64) as i64;
        let y0 = (a.1.min(b.1) - reach).floor().max(-1.0) as i64;
        let y1 = (a.1.max(b.1) + reach).ceil().min(self.h as f64) as i64;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = segment_distance(x as f64 + 0.5, y as f64 + 0.5, a.0, a.1, b.0, b.1);
                self.mask_put(x, y, hw + 0.5 - d);
            }
        }
    }

    /// Blend the coverage gathered in the mask with `c` at `alpha`, once per pixel, and clear it.
    fn mask_flush(&mut self, c: Rgb, alpha: f64) {
        let touched = std::mem::take(&mut self.touched);
        for &i in &touched {
            let cov = self.mask[i as usize] as f64;
            self.mask[i as usize] = 0.0;
            self.blend_index(i as usize * 3, c, alpha8(alpha * cov));
        }
        self.touched = touched;
        self.touched.clear();
    }

    fn mask_ready(&mut self) {
        let n = self.w as usize * self.h as usize;
        if self.mask.len() != n {
            self.mask = vec![0.0; n];
        }
    }

    /// An anti-aliased polyline through `points` (pixel coordinates, `(0, 0)` the top-left
    /// corner of the top-left pixel), `width` pixels wide, at opacity `alpha`. Every pixel is
    /// blended once, so joints of a translucent line are not darker. Non-finite points break
    /// the line.
    pub fn stroke(&mut self, points: &[(f64, f64)], width: f64, c: Rgb, alpha: f64) {
        if points.is_empty() {
            return;
        }
        self.mask_ready();
        let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
        if points.len() == 1 && finite(&points[0]) {
            self.mask_segment(points[0], points[0], width);
        }
        for w in points.windows(2) {
            if finite(&w[0]) && finite(&w[1]) {
                self.mask_segment(w[0], w[1], width);
            }
        }
        self.mask_flush(c, alpha);
    }

    /// A straight line, `width` pixels wide.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: Rgb) {
        self.stroke(&[a, b], width, c, 1.0);
    }

    /// A dashed straight line: `dash` pixels drawn, `gap` pixels left out.
    pub fn dashed_line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, dash: f64, gap: f64, c: Rgb) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        if len <= 0.0 || dash <= 0.0 {
            return;
        }
        self.mask_ready();
        let (ux, uy) = ((b.0 - a.0) / len, (b.1 - a.1) / len);
        let mut s = 0.0;
        while s < len {
            let e = (s + dash).min(len);
            self.mask_segment((a.0 + ux * s, a.1 + uy * s), (a.0 + ux * e, a.1 + uy * e), width);
            s = e + gap;
        }
        self.mask_flush(c, 1.0);
    }

    /// A filled anti-aliased disc of radius `r` centred on `(cx, cy)`.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb, alpha: f64) {
        self.mask_ready();
        self.mask_segment((cx, cy), (cx, cy), 2.0 * r);
        self.mask_flush(c, alpha);
    }

    /// A ring (circle outline) of radius `r`, `width` pixels wide.
    pub fn ring(&mut self, cx: f64, cy: f64, r: f64, width: f64, c: Rgb) {
        self.mask_ready();
        let reach = r + width / 2.0 + 1.0;
        for y in (cy - reach).floor() as i64..=(cy + reach).ceil() as i64 {
            for x in (cx - reach).floor() as i64..=(cx + reach).ceil() as i64 {
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                self.mask_put(x, y, width / 2.0 + 0.5 - (d - r).abs());
            }
        }
        self.mask_flush(c, 1.0);
    }

    /// Draw `s` with its top-left corner at `(x, y)`, each glyph pixel `scale` pixels square.
    pub fn text(&mut self, x: i32, y: i32, s: &str, scale: i32, c: Rgb) {
        let scale = scale.max(1);
        for (n, ch) in s.chars().enumerate() {
            let g = font::glyph(ch);
            let gx = x + n as i32 * font::ADVANCE * scale;
            for (row, bits) in g.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.fill_rect(Rect::new(gx + col * scale, y + row as i32 * scale, scale, scale), c);
                    }
                }
            }
        }
    }

    /// Draw `s` anchored at `(x, y)`: `y` is the top, `x` the left, centre or right end.
    pub fn text_aligned(&mut self, x: i32, y: i32, s: &str, scale: i32, c: Rgb, align: Align) {
        let w = font::text_width(s, scale);
        let x = match align {
            Align::Left => x,
            Align::Centre => x - w / 2,
            Align::Right => x - w,
        };
        self.text(x, y, s, scale, c);
    }

    /// Draw `s` turned 90 degrees counter-clockwise (reading upwards), centred vertically
    /// on `cy`, its glyph tops at column `x`.
    pub fn text_up(&mut self, x: i32, cy: i32, s: &str, scale: i32, c: Rgb) {
        let scale = scale.max(1);
        let w = font::text_width(s, scale);
        let bottom = cy + w / 2;
        for (n, ch) in s.chars().enumerate() {
            let g = font::glyph(ch);
            let gy = bottom - (n as i32 + 1) * font::ADVANCE * scale;
            for (row, bits) in g.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        // glyph (col, row) -> (row, 7 - col): turned counter-clockwise
                        self.fill_rect(Rect::new(x + row as i32 * scale, gy + (7 - col) * scale, scale, scale), c);
                    }
                }
            }
        }
    }

    /// The image as PNG bytes (8-bit RGB, no time stamp or other varying chunk).
    pub fn encode_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w, self.h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Default);
            enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
            let mut wr = enc.write_header().expect("writing PNG to memory cannot fail");
            wr.write_image_data(&self.px).expect("the buffer has the size of the image");
        }
        out
    }

    /// Write the image as a PNG file.
    pub fn save_png(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.encode_png())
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
    fn png_round_trips_every_pixel() {
        let mut c = Canvas::new(7, 5, WHITE);
        c.set(0, 0, [1, 2, 3]);
        c.set(6, 4, [200, 100, 50]);
        c.fill_rect(Rect::new(2, 1, 2, 2), [9, 9, 9]);
        let bytes = c.encode_png();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let (info, px) = decode(&bytes);
        assert_eq!((info.width, info.height, info.color_type), (7, 5, png::ColorType::Rgb));
        assert_eq!(px, c.px);
    }

    #[test]
    fn the_same_drawing_gives_the_same_bytes() {
        let draw = || {
            let mut c = Canvas::new(60, 40, WHITE);
            c.stroke(&[(1.0, 1.0), (30.5, 20.2), (59.0, 3.0)], 1.7, [200, 0, 0], 0.6);
            c.disc(20.0, 20.0, 5.5, [0, 0, 200], 0.5);
            c.text(2, 30, "ab12", 1, BLACK);
            c.encode_png()
        };
        assert_eq!(draw(), draw());
    }

    #[test]
    fn fill_rect_is_clipped() {
        let mut c = Canvas::new(4, 4, WHITE);
        c.fill_rect(Rect::new(-2, -2, 4, 4), BLACK);
        assert_eq!(c.get(0, 0), Some(BLACK));
        assert_eq!(c.get(1, 1), Some(BLACK));
        assert_eq!(c.get(2, 2), Some(WHITE));
        assert_eq!(c.get(4, 0), None);
    }

    #[test]
    fn a_line_covers_its_pixels_and_not_others() {
        let mut c = Canvas::new(20, 10, WHITE);
        c.line((2.0, 5.5), (18.0, 5.5), 1.0, BLACK);
        for x in 3..17 {
            assert_eq!(c.get(x, 5), Some(BLACK), "pixel {x},5");
        }
        assert_eq!(c.get(10, 2), Some(WHITE));
        assert_eq!(c.get(10, 8), Some(WHITE));
    }

    #[test]
    fn translucent_joints_are_blended_once() {
        let mut c = Canvas::new(20, 20, WHITE);
        // a path that doubles back over itself: every pixel still gets one blend
        c.stroke(&[(2.0, 10.5), (18.0, 10.5), (2.0, 10.5)], 1.0, BLACK, 0.5);
        let v = c.get(10, 10).unwrap()[0];
        assert!((126..=129).contains(&v), "half-blended white over black gives {v}");
    }

    #[test]
    fn blending_rounds_to_nearest() {
        assert_eq!(mix(255, 0, 255), 0);
        assert_eq!(mix(0, 255, 0), 0);
        assert_eq!(mix(0, 255, 128), 128);
        assert_eq!(mix(100, 100, 77), 100);
    }

    #[test]
    fn text_draws_ink_within_its_box() {
        let mut c = Canvas::new(40, 12, WHITE);
        c.text(1, 1, "Hi", 1, BLACK);
        let ink: Vec<(i32, i32)> =
            (0..40).flat_map(|x| (0..12).map(move |y| (x, y))).filter(|&(x, y)| c.get(x, y) == Some(BLACK)).collect();
        assert!(!ink.is_empty());
        assert!(ink.iter().all(|&(x, y)| (1..17).contains(&x) && (1..9).contains(&y)), "{ink:?}");
    }

    #[test]
    fn upward_text_is_the_transpose_of_the_glyph() {
        let mut c = Canvas::new(10, 10, WHITE);
        c.text_up(1, 5, "L", 1, BLACK);
        let mut h = Canvas::new(10, 10, WHITE);
        h.text(1, 1, "L", 1, BLACK);
        let count = |c: &Canvas| (0..10).flat_map(|x| (0..10).map(move |y| (x, y))).filter(|&(x, y)| c.get(x, y) == Some(BLACK)).count();
        assert_eq!(count(&c), count(&h));
        // the foot of the L (bottom row of the glyph, left column) ends up on the right, at the bottom
        let g = font::glyph('L');
        let last_row = (0..8).rev().find(|&r| g[r] != 0).unwrap() as i32;
        assert!((0..10).any(|y| c.get(1 + last_row, y) == Some(BLACK)));
    }

    #[test]
    fn vspan_fills_between_its_ends() {
        let mut c = Canvas::new(3, 10, WHITE);
        c.vspan(1, 5.0, 2.0, BLACK, 1.0);
        for y in 2..5 {
            assert_eq!(c.get(1, y), Some(BLACK), "y {y}");
        }
        assert_eq!(c.get(1, 1), Some(WHITE));
        assert_eq!(c.get(1, 5), Some(WHITE));
        c.vspan(2, 1.5, 2.0, BLACK, 1.0);
        assert_eq!(c.get(2, 1), Some([127, 127, 127]));
        assert_eq!(c.get(0, 3), Some(WHITE));
    }
}
