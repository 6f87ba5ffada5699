//! Line charts: axes with "nice" ticks, grid, lines, step lines, points, bands (mean and
//! spread), dashed reference lines and a legend, drawn into a rectangle of a [`Canvas`].

use super::canvas::{Align, Canvas, Rect, Rgb, WHITE};
use super::colour;
use super::font;

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// Straight segments through the points.
    Line { width: f64 },
    /// A staircase: each value holds until the next point's x.
    Steps { width: f64 },
    /// A disc at each point.
    Points { radius: f64 },
    /// A filled band from each point's y (the lower edge) to `upper[i]`.
    Band { upper: Vec<f64> },
}

/// One series: its points `(x, y)` in data units, ordered by x for lines, steps and bands.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Shown in the legend unless empty.
    pub name: String,
    pub colour: Rgb,
    pub alpha: f64,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

impl Series {
    pub fn line(name: impl Into<String>, colour: Rgb, points: Vec<(f64, f64)>) -> Series {
        Series { name: name.into(), colour, alpha: 1.0, points, style: Style::Line { width: 1.6 } }
    }
    pub fn steps(name: impl Into<String>, colour: Rgb, points: Vec<(f64, f64)>) -> Series {
        Series { name: name.into(), colour, alpha: 1.0, points, style: Style::Steps { width: 1.6 } }
    }
    pub fn points(name: impl Into<String>, colour: Rgb, points: Vec<(f64, f64)>, radius: f64) -> Series {
        Series { name: name.into(), colour, alpha: 1.0, points, style: Style::Points { radius } }
    }
    /// A band between `lower` and `upper` over `xs` (all three of one length).
    pub fn band(name: impl Into<String>, colour: Rgb, xs: &[f64], lower: &[f64], upper: &[f64]) -> Series {
        debug_assert!(xs.len() == lower.len() && xs.len() == upper.len());
        Series {
            name: name.into(),
            colour,
            alpha: 0.25,
            points: xs.iter().copied().zip(lower.iter().copied()).collect(),
            style: Style::Band { upper: upper.to_vec() },
        }
    }
    pub fn with_alpha(mut self, alpha: f64) -> Series {
        self.alpha = alpha;
        self
    }
    pub fn with_width(mut self, w: f64) -> Series {
        match &mut self.style {
            Style::Line { width } | Style::Steps { width } => *width = w,
            Style::Points { radius } => *radius = w,
            Style::Band { .. } => {}
        }
        self
    }

    /// Every finite value of the series, for axis ranges.
    fn extent(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let uppers: &[f64] = match &self.style {
            Style::Band { upper } => upper,
            _ => &[],
        };
        self.points.iter().copied().chain(self.points.iter().zip(uppers).map(|(p, &u)| (p.0, u)))
    }
}

/// A dashed reference line at `at` on the x axis (`vertical`) or the y axis, labelled.
#[derive(Debug, Clone, PartialEq)]
pub struct Guide {
    pub vertical: bool,
    pub at: f64,
    pub label: String,
    pub colour: Rgb,
}

/// One axis: its label, an optional fixed range, optional fixed tick labels.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Axis {
    pub label: String,
    /// `None`: from the data, widened to whole tick steps.
    pub range: Option<(f64, f64)>,
    /// Fixed ticks `(value, label)`, e.g. for categorical values.
    pub ticks: Option<Vec<(f64, String)>>,
}

impl Axis {
    pub fn new(label: impl Into<String>) -> Axis {
        Axis { label: label.into(), range: None, ticks: None }
    }
    pub fn range(mut self, lo: f64, hi: f64) -> Axis {
        self.range = Some((lo, hi));
        self
    }
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    TopLeft,
    TopRight,
    BottomLeft,
    BottomRight,
    Hidden,
}

/// A chart: title, axes, series drawn in order (later on top), guides and a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    pub guides: Vec<Guide>,
    pub legend: Legend,
    /// A line of text in the middle of the plot (e.g. "no revisits in this run").
    pub note: Option<String>,
}

/// The step between ticks: 1, 2 or 5 times a power of ten, giving at most about `max`
/// intervals over `span`. Powers of ten come from repeated multiplication (no `powf`), so
/// the value is the same everywhere.
pub fn nice_step(span: f64, max: usize) -> f64 {
    let raw = if span.is_finite() && span > 0.0 { span / max.max(1) as f64 } else { 1.0 };
    let mut mag = 1.0;
    while mag * 10.0 <= raw {
        mag *= 10.0;
    }
    while mag > raw {
        mag /= 10.0;
    }
    let f = raw / mag;
    let nice = if f <= 1.0 + 1e-9 {
        1.0
    } else if f <= 2.0 + 1e-9 {
        2.0
    } else if f <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// The multiples of `step` within `[lo, hi]` (with a little slack for rounding).
pub fn tick_values(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let eps = step * 1e-6;
    let first = ((lo - eps) / step).ceil() as i64;
    let last = ((hi + eps) / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// Decimals needed to print multiples of `step` exactly: 0 for 1, 10, ...; 1 for 0.5 ...
pub fn decimals(step: f64) -> usize {
    let mut d = 0;
    let mut s = step;
    while d < 15 && (s - s.round()).abs() > 1e-6 * s.abs() {
        s *= 10.0;
        d += 1;
    }
    d
}

/// A tick label: `v` with `decimals(step)` decimals, never `-0`.
pub fn format_tick(v: f64, step: f64) -> String {
    let s = format!("{:.*}", decimals(step), v);
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// `[lo, hi]` widened to whole steps of a nice tick step; a point or empty range becomes a
/// unit-wide one. Returns the range and the step.
pub fn nice_range(lo: f64, hi: f64, max_ticks: usize) -> ((f64, f64), f64) {
    let (mut lo, mut hi) = if lo.is_finite() && hi.is_finite() && lo <= hi { (lo, hi) } else { (0.0, 1.0) };
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        lo -= 0.5;
        hi += 0.5;
    }
    let step = nice_step(hi - lo, max_ticks);
    let lo2 = (lo / step).floor() * step;
    let hi2 = (hi / step).ceil() * step;
    ((lo2, hi2), step)
}

/// Maps data coordinates into a plot rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub plot: Rect,
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Frame {
    pub fn px(&self, x: f64) -> f64 {
        self.plot.x as f64 + (x - self.x.0) / (self.x.1 - self.x.0) * self.plot.w as f64
    }
    pub fn py(&self, y: f64) -> f64 {
        self.plot.bottom() as f64 - (y - self.y.0) / (self.y.1 - self.y.0) * self.plot.h as f64
    }
    /// A data point in pixels, held to within one pixel of the plot.
    pub fn point(&self, p: (f64, f64)) -> (f64, f64) {
        let r = self.plot;
        (self.px(p.0).clamp(r.x as f64 - 1.0, r.right() as f64 + 1.0), self.py(p.1).clamp(r.y as f64 - 1.0, r.bottom() as f64 + 1.0))
    }
}

fn data_range<'a>(values: impl Iterator<Item = f64> + 'a) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo, hi)
}

/// The range and the labelled ticks of an axis.
fn resolve(axis: &Axis, data: (f64, f64), max_ticks: usize) -> ((f64, f64), Vec<(f64, String)>) {
    let (range, step) = match axis.range {
        Some((lo, hi)) if lo < hi => ((lo, hi), nice_step(hi - lo, max_ticks)),
        _ => nice_range(data.0, data.1, max_ticks),
    };
    let ticks = match &axis.ticks {
        Some(t) => t.iter().filter(|(v, _)| *v >= range.0 && *v <= range.1).cloned().collect(),
        None => tick_values(range.0, range.1, step).into_iter().map(|v| (v, format_tick(v, step))).collect(),
    };
    (range, ticks)
}

impl Chart {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Chart {
        Chart { title: title.into(), x, y, series: Vec::new(), guides: Vec::new(), legend: Legend::TopLeft, note: None }
    }

    pub fn add(&mut self, s: Series) -> &mut Chart {
        self.series.push(s);
        self
    }

    /// Draw into `area`; returns the frame of the plot (for drawing more on top).
    pub fn draw(&self, c: &mut Canvas, area: Rect) -> Frame {
        c.fill_rect(area, WHITE);
        let xs = data_range(
            self.series.iter().flat_map(|s| s.extent().map(|p| p.0)).chain(self.guides.iter().filter(|g| g.vertical).map(|g| g.at)),
        );
        let ys = data_range(
            self.series.iter().flat_map(|s| s.extent().map(|p| p.1)).chain(self.guides.iter().filter(|g| !g.vertical).map(|g| g.at)),
        );
        let (xr, xticks) = resolve(&self.x, xs, ((area.w - 80) / 70).max(2) as usize);
        let (yr, yticks) = resolve(&self.y, ys, ((area.h - 60) / 40).max(2) as usize);
        let ytick_w = yticks.iter().map(|(_, l)| font::text_width(l, 1)).max().unwrap_or(0);
        let title_h = if self.title.is_empty() { 4 } else { 2 * font::HEIGHT + 10 };
        let left = 8 + if self.y.label.is_empty() { 0 } else { font::HEIGHT + 6 } + ytick_w + 6;
        let bottom = 6 + font::HEIGHT + 6 + if self.x.label.is_empty() { 0 } else { font::HEIGHT + 6 };
        let plot = area.inset(left, title_h, 16, bottom);
        let f = Frame { plot, x: xr, y: yr };
        if plot.w < 4 || plot.h < 4 {
            return f;
        }
        // title and axis labels
        if !self.title.is_empty() {
            let scale = if font::text_width(&self.title, 2) <= area.w - 8 { 2 } else { 1 };
            c.text_aligned(area.x + area.w / 2, area.y + 4, &self.title, scale, colour::TEXT, Align::Centre);
        }
        if !self.x.label.is_empty() {
            c.text_aligned(plot.x + plot.w / 2, area.bottom() - font::HEIGHT - 4, &self.x.label, 1, colour::TEXT, Align::Centre);
        }
        if !self.y.label.is_empty() {
            c.text_up(area.x + 6, plot.y + plot.h / 2, &self.y.label, 1, colour::TEXT);
        }
        // grid and ticks
        for (v, l) in &xticks {
            let x = f.px(*v).round() as i32;
            c.fill_rect(Rect::new(x, plot.y, 1, plot.h), colour::GRID);
            c.fill_rect(Rect::new(x, plot.bottom(), 1, 4), colour::AXIS);
            c.text_aligned(x, plot.bottom() + 6, l, 1, colour::TEXT, Align::Centre);
        }
        for (v, l) in &yticks {
            let y = f.py(*v).round() as i32;
            c.fill_rect(Rect::new(plot.x, y, plot.w, 1), colour::GRID);
            c.fill_rect(Rect::new(plot.x - 4, y, 4, 1), colour::AXIS);
            c.text_aligned(plot.x - 6, y - font::HEIGHT / 2, l, 1, colour::TEXT, Align::Right);
        }
        for s in &self.series {
            draw_series(c, &f, s);
        }
        for g in &self.guides {
            let (a, b, lx, ly) = if g.vertical {
                let x = f.px(g.at);
                ((x, plot.y as f64), (x, plot.bottom() as f64), x as i32 + 3, plot.y + 3)
            } else {
                let y = f.py(g.at);
                (
                    (plot.x as f64, y),
                    (plot.right() as f64, y),
                    plot.right() - 3 - font::text_width(&g.label, 1),
                    y as i32 - font::HEIGHT - 2,
                )
            };
            if g.at >= if g.vertical { xr.0 } else { yr.0 } && g.at <= if g.vertical { xr.1 } else { yr.1 } {
                c.dashed_line(a, b, 1.2, 6.0, 4.0, g.colour);
                c.text(lx, ly, &g.label, 1, g.colour);
            }
        }
        c.outline(Rect::new(plot.x - 1, plot.y - 1, plot.w + 2, plot.h + 2), colour::AXIS);
        if let Some(n) = &self.note {
            c.text_aligned(plot.x + plot.w / 2, plot.y + plot.h / 2 - font::HEIGHT / 2, n, 1, colour::TEXT, Align::Centre);
        }
        draw_legend(c, plot, &self.series, self.legend);
        f
    }
}

fn draw_series(c: &mut Canvas, f: &Frame, s: &Series) {
    match &s.style {
        Style::Line { width } => {
            let pts: Vec<(f64, f64)> = s.points.iter().map(|&p| f.point(p)).collect();
            c.stroke(&pts, *width, s.colour, s.alpha);
        }
        Style::Steps { width } => {
            let mut pts = Vec::with_capacity(s.points.len() * 2);
            for (i, &p) in s.points.iter().enumerate() {
                if i > 0 {
                    pts.push(f.point((p.0, s.points[i - 1].1)));
                }
                pts.push(f.point(p));
            }
            c.stroke(&pts, *width, s.colour, s.alpha);
        }
        Style::Points { radius } => {
            for &p in s.points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
                let (x, y) = f.point(p);
                c.disc(x, y, *radius, s.colour, s.alpha);
            }
        }
        Style::Band { upper } => draw_band(c, f, &s.points, upper, s.colour, s.alpha),
    }
}

/// Fill between the lower points and `upper`, one blend per pixel column.
fn draw_band(c: &mut Canvas, f: &Frame, lower: &[(f64, f64)], upper: &[f64], colour: Rgb, alpha: f64) {
    let plot = f.plot;
    let mut span: Vec<Option<(f64, f64)>> = vec![None; plot.w as usize];
    let pts: Vec<((f64, f64), (f64, f64))> = lower
        .iter()
        .zip(upper)
        .filter(|(p, u)| p.0.is_finite() && p.1.is_finite() && u.is_finite())
        .map(|(&p, &u)| (f.point(p), f.point((p.0, u))))
        .collect();
    let mut put = |col: i64, a: f64, b: f64| {
        if col >= plot.x as i64 && col < plot.right() as i64 {
            let e = &mut span[(col - plot.x as i64) as usize];
            let (lo, hi) = (a.min(b), a.max(b));
            *e = Some(match *e {
                Some((l, h)) => (l.min(lo), h.max(hi)),
                None => (lo, hi),
            });
        }
    };
    for (i, &(lo, hi)) in pts.iter().enumerate() {
        put(lo.0.floor() as i64, lo.1, hi.1);
        if let Some(&(lo2, hi2)) = pts.get(i + 1) {
            let (xa, xb) = (lo.0, lo2.0);
            if xb > xa {
                let mut col = xa.floor() as i64;
                while (col as f64) < xb {
                    let t = ((col as f64 + 0.5 - xa) / (xb - xa)).clamp(0.0, 1.0);
                    put(col, lo.1 + (lo2.1 - lo.1) * t, hi.1 + (hi2.1 - hi.1) * t);
                    col += 1;
                }
            }
        }
    }
    for (i, s) in span.iter().enumerate() {
        if let Some((a, b)) = s {
            c.vspan(plot.x + i as i32, *a, *b, colour, alpha);
        }
    }
}

fn draw_legend(c: &mut Canvas, plot: Rect, series: &[Series], pos: Legend) {
    let named: Vec<&Series> = series.iter().filter(|s| !s.name.is_empty()).collect();
    if named.is_empty() || pos == Legend::Hidden {
        return;
    }
    let row = font::HEIGHT + 6;
    let w = 8 + 22 + named.iter().map(|s| font::text_width(&s.name, 1)).max().unwrap_or(0) + 8;
    let h = 6 + row * named.len() as i32;
    let (x, y) = match pos {
        Legend::TopLeft => (plot.x + 8, plot.y + 8),
        Legend::TopRight => (plot.right() - w - 8, plot.y + 8),
        Legend::BottomLeft => (plot.x + 8, plot.bottom() - h - 8),
        Legend::BottomRight | Legend::Hidden => (plot.right() - w - 8, plot.bottom() - h - 8),
    };
    let r = Rect::new(x, y, w, h);
    c.fill_rect_alpha(r, WHITE, 0.88);
    c.outline(r, colour::GRID);
    for (i, s) in named.iter().enumerate() {
        let cy = (y + 6 + row * i as i32 + font::HEIGHT / 2) as f64;
        let sx = (x + 8) as f64;
        match s.style {
            Style::Points { .. } => c.disc(sx + 9.0, cy, 3.0, s.colour, 1.0),
            Style::Band { .. } => c.fill_rect_alpha(Rect::new(x + 8, cy as i32 - 4, 18, 9), s.colour, s.alpha.max(0.3)),
            _ => c.line((sx, cy), (sx + 18.0, cy), 2.0, s.colour),
        }
        c.text(x + 8 + 22, y + 6 + row * i as i32, &s.name, 1, colour::TEXT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_one_two_five() {
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(3000.0, 6), 500.0);
        assert_eq!(nice_step(1.0, 5), 0.2);
        assert_eq!(nice_step(1.0, 10), 0.1);
        assert_eq!(nice_step(7.0, 2), 5.0);
        assert_eq!(nice_step(0.0, 5), 1.0);
        assert!((nice_step(0.003, 3) - 0.001).abs() < 1e-15);
    }

    #[test]
    fn ticks_and_their_labels() {
        assert_eq!(tick_values(0.0, 1.0, 0.25), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(tick_values(-3.0, 3.0, 2.0), vec![-2.0, 0.0, 2.0]);
        assert_eq!(decimals(1.0), 0);
        assert_eq!(decimals(500.0), 0);
        assert_eq!(decimals(0.2), 1);
        assert_eq!(decimals(0.25), 2);
        assert_eq!(decimals(5e-12), 12);
        assert_eq!(format_tick(0.30000000000000004, 0.1), "0.3");
        assert_eq!(format_tick(-0.0, 0.1), "0.0");
        assert_eq!(format_tick(1500.0, 500.0), "1500");
    }

    #[test]
    fn nice_range_widens_to_whole_steps() {
        assert_eq!(nice_range(3.0, 97.0, 5), ((0.0, 100.0), 20.0));
        assert_eq!(nice_range(5.0, 5.0, 4), ((4.5, 5.5), 0.5));
        assert_eq!(nice_range(f64::INFINITY, f64::NEG_INFINITY, 5), ((0.0, 1.0), 0.2));
    }

    #[test]
    fn frame_maps_corners() {
        let f = Frame { plot: Rect::new(10, 20, 100, 50), x: (0.0, 10.0), y: (0.0, 1.0) };
        assert_eq!((f.px(0.0), f.py(0.0)), (10.0, 70.0));
        assert_eq!((f.px(10.0), f.py(1.0)), (110.0, 20.0));
        assert_eq!(f.point((1e9, -1e9)), (111.0, 71.0));
    }

    #[test]
    fn a_chart_draws_its_series_inside_the_plot() {
        let mut c = Canvas::new(400, 300, WHITE);
        let mut ch = Chart::new("t", Axis::new("x"), Axis::new("y").range(0.0, 1.0));
        ch.add(Series::line("a", [255, 0, 0], vec![(0.0, 0.5), (10.0, 0.5)]));
        let r = c.rect();
        let f = ch.draw(&mut c, r);
        // the series is a red horizontal line across the middle of the plot
        let y = f.py(0.5).floor() as i32;
        let red = (f.plot.x + 20..f.plot.right() - 20).filter(|&x| c.get(x, y).is_some_and(|p| p[0] > 200 && p[1] < 80)).count();
        assert!(red as i32 >= f.plot.w - 60, "{red} red pixels of {}", f.plot.w);
        // nothing red far outside the plot
        assert!((0..400).all(|x| c.get(x, 2).is_some_and(|p| !(p[0] > 200 && p[1] < 80))));
    }

    #[test]
    fn a_band_fills_between_its_edges() {
        let mut c = Canvas::new(300, 200, WHITE);
        let mut ch = Chart::new("", Axis::new("").range(0.0, 10.0), Axis::new("").range(0.0, 10.0));
        ch.legend = Legend::Hidden;
        ch.add(Series::band("", [0, 0, 255], &[0.0, 10.0], &[2.0, 2.0], &[8.0, 8.0]).with_alpha(1.0));
        let r = c.rect();
        let f = ch.draw(&mut c, r);
        let x = f.px(5.0) as i32;
        assert_eq!(c.get(x, f.py(5.0) as i32), Some([0, 0, 255]));
        assert_ne!(c.get(x + 3, f.py(9.5) as i32), Some([0, 0, 255]));
        assert_ne!(c.get(x + 3, f.py(0.5) as i32), Some([0, 0, 255]));
    }
}
