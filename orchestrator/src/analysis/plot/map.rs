//! Map pictures: a grid map with its obstacles, targets and target region, UAV paths over
//! it, and heatmaps of a field with a colour bar. Map `y` grows to the north (up).

use super::canvas::Canvas;
use super::chart::{decimals, nice_step, tick_values};
use super::colour;
use super::font;
use super::style::{size, Align, Rect, Rgb, WHITE};

/// Where a `width x height` map sits on the canvas: cell `(x, y)` is the square of `cell`
/// pixels whose top-left corner is `(left + x*cell, top + (height-1-y)*cell)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapFrame {
    pub left: i32,
    pub top: i32,
    pub cell: i32,
    pub width: i32,
    pub height: i32,
}

impl MapFrame {
    /// The pixel rectangle of the whole map.
    pub fn rect(&self) -> Rect {
        Rect::new(self.left, self.top, self.width * self.cell, self.height * self.cell)
    }
    /// The pixel square of cell `(x, y)`.
    pub fn cell_rect(&self, x: i32, y: i32) -> Rect {
        Rect::new(self.left + x * self.cell, self.top + (self.height - 1 - y) * self.cell, self.cell, self.cell)
    }
    /// The pixel position of map coordinates `(x, y)`, integer coordinates at cell centres
    /// (so a continuous position `12.5` lies half-way between cells 12 and 13).
    pub fn point(&self, x: f64, y: f64) -> (f64, f64) {
        let s = self.cell as f64;
        (self.left as f64 + (x + 0.5) * s, self.top as f64 + (self.height as f64 - 0.5 - y) * s)
    }
}

/// What is drawn on a map besides the cells' colours.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MapLayer {
    pub width: i32,
    pub height: i32,
    /// Row-major (`y` outer) obstacle flags, `width * height` long.
    pub obstacles: Vec<bool>,
    /// `(id, x, y)` of every target.
    pub targets: Vec<(u32, i32, i32)>,
    /// The target region, if the run has one.
    pub region: Option<Region>,
}

/// A target region: cells `[x, x+w) x [y, y+h)` and its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
    pub centre: (f64, f64),
}

/// Space around the map of a panel: `(left, top, bottom)` in pixels, for a map `height`
/// cells tall, with or without a title.
fn margins(height: i32, title: bool) -> (i32, i32, i32) {
    let top = if title { (size::LABEL + 14.0) as i32 } else { 8 };
    let left = 8 + font::text_width(&height.to_string(), size::TICK).ceil() as i32 + 8;
    let bottom = (size::TICK + 14.0) as i32;
    (left, top, bottom)
}

/// The whole number of pixels a cell gets so that the longer side of a `width x height` map
/// is about `side` pixels (at least one pixel a cell).
pub fn cell_for(width: i32, height: i32, side: i32) -> i32 {
    (side / width.max(height).max(1)).max(1)
}

/// The size of a panel that holds a `width x height` map at `cell` pixels a cell exactly,
/// with `right` pixels on its right (a colour bar): panels follow the map's aspect ratio.
pub fn panel_size(width: i32, height: i32, cell: i32, title: bool, right: i32) -> (i32, i32) {
    let (left, top, bottom) = margins(height, title);
    (left + cell * width + right + 10, top + cell * height + bottom)
}

/// Reserve a map panel in `area`: a title above, coordinate ticks left and below, and
/// `right` pixels free on the right (for a colour bar). The cell size is the largest whole
/// number of pixels that fits (exactly the `cell` of [`panel_size`] for an area of that size).
pub fn frame(c: &mut Canvas, area: Rect, title: &str, width: i32, height: i32, right: i32) -> MapFrame {
    let (left, top, bottom) = margins(height, !title.is_empty());
    let avail = area.inset(left, top, right + 10, bottom);
    let cell = (avail.w / width.max(1)).min(avail.h / height.max(1)).max(1);
    let (mw, mh) = (cell * width, cell * height);
    let f = MapFrame { left: avail.x + (avail.w - mw).max(0) / 2, top: avail.y, cell, width, height };
    if !title.is_empty() {
        let cx = (f.left + mw / 2) as f64;
        let half = font::text_width(title, size::LABEL) / 2.0;
        let lo = area.x as f64 + half + 2.0;
        let hi = (area.right() as f64 - half - 2.0).max(lo);
        c.text(cx.clamp(lo, hi), (area.y + 6) as f64, title, size::LABEL, colour::TEXT, Align::Centre);
    }
    let step = nice_step(width.max(height) as f64, (width.max(height) * cell / 70).clamp(2, 8) as usize).max(1.0) as i32;
    for v in tick_values(0.0, (width - 1) as f64, step as f64) {
        let (x, _) = f.point(v, 0.0);
        c.fill_rect(Rect::new(x as i32, f.top + mh, 1, 4), colour::AXIS);
        c.text(x, (f.top + mh + 5) as f64, &(v as i32).to_string(), size::TICK, colour::TEXT, Align::Centre);
    }
    for v in tick_values(0.0, (height - 1) as f64, step as f64) {
        let (_, y) = f.point(0.0, v);
        c.fill_rect(Rect::new(f.left - 4, y as i32, 4, 1), colour::AXIS);
        c.text_middle((f.left - 6) as f64, y, &(v as i32).to_string(), size::TICK, colour::TEXT, Align::Right);
    }
    f
}

/// Free cells light, obstacle cells dark.
pub fn draw_cells(c: &mut Canvas, f: &MapFrame, layer: &MapLayer) {
    c.fill_rect(f.rect(), colour::FREE);
    for y in 0..layer.height {
        for x in 0..layer.width {
            if layer.obstacles.get((y * layer.width + x) as usize).copied().unwrap_or(false) {
                c.fill_rect(f.cell_rect(x, y), colour::OBSTACLE);
            }
        }
    }
}

/// The target region (outline and centre cross) and the targets (rings with their id).
pub fn draw_marks(c: &mut Canvas, f: &MapFrame, layer: &MapLayer, target_colour: Rgb, labels: bool) {
    if let Some(Region { x, y, w, h, centre: (cx, cy) }) = layer.region {
        let (x0, y1) = f.point(x - 0.5, y - 0.5);
        let (x1, y0) = f.point(x + w - 0.5, y + h - 0.5);
        let r = Rect::new(x0.round() as i32, y0.round() as i32, (x1 - x0).round() as i32, (y1 - y0).round() as i32);
        c.outline(r, colour::REGION);
        c.outline(r.inset(1, 1, 1, 1), colour::REGION);
        let (px, py) = f.point(cx, cy);
        let d = (2.0 * f.cell as f64).max(5.0);
        c.line((px - d, py), (px + d, py), 2.0, colour::REGION);
        c.line((px, py - d), (px, py + d), 2.0, colour::REGION);
    }
    let r = (f.cell as f64 * 0.9).max(3.5);
    for &(id, x, y) in &layer.targets {
        let (px, py) = f.point(x as f64, y as f64);
        c.ring(px, py, r, 2.0, target_colour);
        if labels {
            c.text(px + r + 1.0, py - r - size::TICK + 2.0, &id.to_string(), size::TICK, target_colour, Align::Left);
        }
    }
    c.outline(Rect::new(f.left - 1, f.top - 1, f.width * f.cell + 2, f.height * f.cell + 2), colour::AXIS);
}

/// The room a heatmap's colour bar takes right of the map.
pub const BAR: i32 = 84;

/// A heatmap of `values` (row-major, `y` outer) from their smallest to their largest value
/// with viridis, and a colour bar to the right of the map.
pub fn heatmap(c: &mut Canvas, area: Rect, title: &str, layer: &MapLayer, values: &[f64]) -> MapFrame {
    let (lo, hi) = finite_range(values);
    let f = frame(c, area, title, layer.width, layer.height, BAR);
    let span = if hi > lo { hi - lo } else { 1.0 };
    for y in 0..layer.height {
        // one rectangle per run of cells of equal colour in a row (smaller SVG files)
        let mut run: Option<(i32, Rgb)> = None;
        for x in 0..=layer.width {
            let col = (x < layer.width).then(|| {
                let v = values.get((y * layer.width + x) as usize).copied().unwrap_or(f64::NAN);
                colour::viridis(if hi > lo { (v - lo) / span } else { 0.5 })
            });
            match (run, col) {
                (Some((_, a)), Some(b)) if a == b => {}
                _ => {
                    if let Some((x0, a)) = run {
                        let r = f.cell_rect(x0, y);
                        c.fill_rect(Rect::new(r.x, r.y, (x - x0) * f.cell, f.cell), a);
                    }
                    run = col.map(|b| (x, b));
                }
            }
        }
    }
    draw_marks(c, &f, layer, WHITE, false);
    colour_bar(c, Rect::new(f.left + f.width * f.cell + 12, f.top, 14, f.height * f.cell), lo, hi);
    f
}

/// The smallest and largest finite value (0, 0 if none).
pub fn finite_range(values: &[f64]) -> (f64, f64) {
    let mut it = values.iter().copied().filter(|v| v.is_finite());
    let Some(first) = it.next() else { return (0.0, 0.0) };
    it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// A colour-bar label: fixed decimals for ordinary steps, scientific for tiny ones.
fn bar_tick(v: f64, step: f64) -> String {
    let d = decimals(step);
    if v == 0.0 {
        "0".to_string()
    } else if d > 4 {
        format!("{v:.1e}")
    } else {
        super::chart::format_tick(v, step)
    }
}

/// A vertical viridis bar over `r` for `[lo, hi]`, ticks on its right.
pub fn colour_bar(c: &mut Canvas, r: Rect, lo: f64, hi: f64) {
    for i in (0..r.h).step_by(2) {
        let t = 1.0 - (i as f64 + 1.0) / r.h as f64;
        c.fill_rect(Rect::new(r.x, r.y + i, r.w, 2.min(r.h - i)), colour::viridis(t));
    }
    c.outline(Rect::new(r.x - 1, r.y - 1, r.w + 2, r.h + 2), colour::AXIS);
    let y_of = |v: f64| if hi > lo { r.bottom() as f64 - (v - lo) / (hi - lo) * r.h as f64 } else { (r.y + r.h / 2) as f64 };
    let mut ticks: Vec<(f64, String)> = if hi > lo {
        let step = nice_step(hi - lo, 5);
        tick_values(lo, hi, step).into_iter().map(|v| (v, bar_tick(v, step))).collect()
    } else {
        vec![(lo, format!("{lo}"))]
    };
    if ticks.len() < 2 && hi > lo {
        ticks = vec![(lo, format!("{lo:.3e}")), (hi, format!("{hi:.3e}"))];
    }
    for (v, l) in ticks {
        let y = y_of(v).round() as i32;
        c.fill_rect(Rect::new(r.right(), y, 4, 1), colour::AXIS);
        c.text_middle((r.right() + 8) as f64, y as f64, &l, size::TICK, colour::TEXT, Align::Left);
    }
}

/// One UAV's path: `points` in map coordinates, drawn as a translucent line; a square at
/// the start and a disc at the end.
pub fn path(c: &mut Canvas, f: &MapFrame, points: &[(f64, f64)], colour: Rgb, width: f64, alpha: f64) {
    if points.is_empty() {
        return;
    }
    let px: Vec<(f64, f64)> = points.iter().map(|&(x, y)| f.point(x, y)).collect();
    c.stroke(&px, width, colour, alpha);
    let m = (f.cell as f64 * 0.45).max(2.5);
    let s = px[0];
    c.fill_rect(Rect::new((s.0 - m).round() as i32, (s.1 - m).round() as i32, (2.0 * m).round() as i32, (2.0 * m).round() as i32), colour);
    let e = px[px.len() - 1];
    c.disc(e.0, e.1, m + 0.5, WHITE, 1.0);
    c.disc(e.0, e.1, m, colour, 1.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_puts_north_up() {
        let f = MapFrame { left: 10, top: 20, cell: 4, width: 5, height: 3 };
        assert_eq!(f.cell_rect(0, 0), Rect::new(10, 28, 4, 4));
        assert_eq!(f.cell_rect(4, 2), Rect::new(26, 20, 4, 4));
        assert_eq!(f.point(0.0, 0.0), (12.0, 30.0));
        assert_eq!(f.point(0.5, 2.0), (14.0, 22.0));
    }

    #[test]
    fn heatmap_colours_follow_the_values() {
        let layer = MapLayer { width: 4, height: 2, obstacles: vec![false; 8], targets: vec![], region: None };
        let values = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let mut c = Canvas::new(300, 200);
        let r = c.rect();
        let f = heatmap(&mut c, r, "h", &layer, &values);
        let raster = c.raster().unwrap();
        let centre = |x, y| {
            let r = f.cell_rect(x, y);
            raster.get(r.x + r.w / 2, r.y + r.h / 2).unwrap()
        };
        assert_eq!(centre(0, 0), colour::viridis(0.0));
        assert_eq!(centre(3, 1), colour::viridis(1.0));
        assert_eq!(centre(1, 1), colour::viridis(5.0 / 7.0));
    }

    #[test]
    fn a_constant_field_is_one_colour() {
        let layer = MapLayer { width: 3, height: 3, obstacles: vec![false; 9], targets: vec![], region: None };
        let mut c = Canvas::new(200, 200);
        let r = c.rect();
        let f = heatmap(&mut c, r, "", &layer, &[2.0; 9]);
        let r = f.cell_rect(1, 1);
        assert_eq!(c.raster().unwrap().get(r.x + 1, r.y + 1), Some(colour::viridis(0.5)));
    }

    #[test]
    fn obstacles_are_dark() {
        let mut obstacles = vec![false; 6];
        obstacles[4] = true; // (1, 1)
        let layer = MapLayer { width: 3, height: 2, obstacles, targets: vec![], region: None };
        let mut c = Canvas::new(200, 160);
        let r = c.rect();
        let f = frame(&mut c, r, "", 3, 2, 0);
        draw_cells(&mut c, &f, &layer);
        let raster = c.raster().unwrap();
        let r = f.cell_rect(1, 1);
        assert_eq!(raster.get(r.x + 1, r.y + 1), Some(colour::OBSTACLE));
        let r = f.cell_rect(1, 0);
        assert_eq!(raster.get(r.x + 1, r.y + 1), Some(colour::FREE));
    }

    #[test]
    fn a_panel_of_its_own_size_fits_the_map_without_empty_bands() {
        for (w, h) in [(67, 41), (50, 50), (100, 100), (41, 67), (900, 300)] {
            let cell = cell_for(w, h, 320);
            let (pw, ph) = panel_size(w, h, cell, true, BAR);
            let mut c = Canvas::new(pw as u32, ph as u32);
            let f = frame(&mut c, Rect::new(0, 0, pw, ph), "a title", w, h, BAR);
            assert_eq!(f.cell, cell, "{w}x{h}");
            let (left, top, bottom) = margins(h, true);
            assert_eq!((f.left, f.top), (left, top), "{w}x{h}");
            assert_eq!(ph - (f.top + h * cell), bottom, "{w}x{h}: band under the map");
            assert_eq!(pw - (f.left + w * cell), BAR + 10, "{w}x{h}: band right of the map");
        }
    }

    #[test]
    fn finite_range_skips_nan() {
        assert_eq!(finite_range(&[f64::NAN, 3.0, -1.0, f64::INFINITY]), (-1.0, 3.0));
        assert_eq!(finite_range(&[]), (0.0, 0.0));
    }
}
