//! Line charts, drawn by plotters: axes, grid, lines, step lines, points, bands (mean and
//! spread), dashed reference lines and a legend, in a rectangle of a [`Canvas`]. The tick
//! helpers ([`nice_step`] ...) are also used by the colour bars of [`super::map`].

use super::colour;
use super::font;
use super::style::{self, size, Align, Rect, Rgb};
use plotters::coord::Shift;
use plotters::prelude::*;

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

fn data_range<'a>(values: impl Iterator<Item = f64> + 'a) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo, hi)
}

/// The range of an axis: fixed, or the data widened to whole tick steps.
fn resolve(axis: &Axis, data: (f64, f64), max_ticks: usize) -> (f64, f64) {
    match axis.range {
        Some((lo, hi)) if lo < hi => (lo, hi),
        _ => nice_range(data.0, data.1, max_ticks).0,
    }
}

/// A tick label without trailing zeros (`0.30000000000000004` is `0.3`, `1500.0` is `1500`).
pub fn short_number(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

fn style(c: Rgb, alpha: f64, width: f64, s: f64) -> ShapeStyle {
    ShapeStyle { color: style::colour(c, alpha), filled: false, stroke_width: ((width * s).round() as u32).max(1) }
}

impl Chart {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Chart {
        Chart { title: title.into(), x, y, series: Vec::new(), guides: Vec::new(), legend: Legend::TopLeft, note: None }
    }

    pub fn add(&mut self, s: Series) -> &mut Chart {
        self.series.push(s);
        self
    }

    /// The x and y ranges the chart shows.
    pub fn ranges(&self, area: Rect) -> ((f64, f64), (f64, f64)) {
        let xs = data_range(
            self.series.iter().flat_map(|s| s.extent().map(|p| p.0)).chain(self.guides.iter().filter(|g| g.vertical).map(|g| g.at)),
        );
        let ys = data_range(
            self.series.iter().flat_map(|s| s.extent().map(|p| p.1)).chain(self.guides.iter().filter(|g| !g.vertical).map(|g| g.at)),
        );
        (resolve(&self.x, xs, Self::max_ticks(area.w, 80)), resolve(&self.y, ys, Self::max_ticks(area.h, 45)))
    }

    fn max_ticks(pixels: i32, per: i32) -> usize {
        ((pixels - 80) / per).max(2) as usize
    }

    /// Draw with plotters into `area` (`s` device pixels per logical pixel): the frame, the
    /// fixed tick labels, the series, the guides and note, the legend.
    pub fn render<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, s: f64) -> Result<(), String> {
        let (w, h) = area.dim_in_pixel();
        let logical = Rect::new(0, 0, (w as f64 / s) as i32, (h as f64 / s) as i32);
        let (xr, yr) = self.ranges(logical);
        let mut ch = self.frame(area, s, logical, xr, yr)?;
        self.fixed_ticks(area, &ch, s, xr, yr)?;
        for series in &self.series {
            draw_series(&mut ch, series, s)?;
        }
        self.guides_and_note(&mut ch, s, xr, yr)?;
        self.legend(&mut ch, s)
    }

    /// The chart's frame: caption, label areas sized for the tick labels, the mesh.
    fn frame<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
        s: f64,
        logical: Rect,
        xr: (f64, f64),
        yr: (f64, f64),
    ) -> Result<Chart2d<'a, DB>, String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let px = |v: f64| (v * s).round() as i32;
        let tick_font = (font::FAMILY, size::TICK * s).into_font().color(&RGBColor(colour::TEXT[0], colour::TEXT[1], colour::TEXT[2]));
        // room for the y tick labels: the widest label plotters may print, at most 8 characters
        let (ylo, yhi) = yr;
        let ytick_w = [ylo, yhi, (ylo + yhi) / 2.0, ylo + (yhi - ylo) * 0.1]
            .iter()
            .map(|&v| {
                font::text_width(&short_number(v), size::TICK).max(font::text_width(&short_number(nice_step(yhi - ylo, 10)), size::TICK))
            })
            .fold(0.0, f64::max)
            + 10.0;
        let mut b = ChartBuilder::on(area);
        if !self.title.is_empty() {
            b.caption(&self.title, (font::FAMILY, size::TITLE * s).into_font());
        }
        b.margin(px(8.0)).margin_right(px(18.0));
        b.x_label_area_size(px(if self.x.label.is_empty() { 24.0 } else { 44.0 }));
        b.y_label_area_size(px(ytick_w + if self.y.label.is_empty() { 4.0 } else { 24.0 }));
        let mut ch = b.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(e)?;
        let grid = RGBColor(colour::GRID[0], colour::GRID[1], colour::GRID[2]);
        let axis = RGBColor(colour::AXIS[0], colour::AXIS[1], colour::AXIS[2]);
        let mut mesh = ch.configure_mesh();
        mesh.label_style(tick_font.clone())
            .axis_desc_style((font::FAMILY, size::LABEL * s).into_font())
            .bold_line_style(grid.stroke_width(1))
            .light_line_style(TRANSPARENT)
            .axis_style(axis.stroke_width(px(1.0).max(1) as u32))
            .set_all_tick_mark_size(px(4.0))
            .x_desc(self.x.label.as_str())
            .y_desc(self.y.label.as_str())
            .x_labels(if self.x.ticks.is_some() { 0 } else { Self::max_ticks(logical.w, 80) })
            .y_labels(if self.y.ticks.is_some() { 0 } else { Self::max_ticks(logical.h, 45) })
            .x_label_formatter(&|v| short_number(*v))
            .y_label_formatter(&|v| short_number(*v));
        if self.x.ticks.is_some() {
            mesh.disable_x_mesh();
        }
        if self.y.ticks.is_some() {
            mesh.disable_y_mesh();
        }
        mesh.draw().map_err(e)?;
        Ok(ch)
    }

    /// Fixed tick labels (categorical axes), drawn where the chart maps them.
    fn fixed_ticks<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        ch: &Chart2d<'_, DB>,
        s: f64,
        xr: (f64, f64),
        yr: (f64, f64),
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let px = |v: f64| (v * s).round() as i32;
        let axis = RGBColor(colour::AXIS[0], colour::AXIS[1], colour::AXIS[2]);
        let base = area.get_base_pixel();
        let to_area = |p: (i32, i32)| (p.0 - base.0, p.1 - base.1);
        for (v, l) in self.x.ticks.iter().flatten().filter(|(v, _)| *v >= xr.0 && *v <= xr.1) {
            let (x, y) = to_area(ch.backend_coord(&(*v, yr.0)));
            area.draw(&PathElement::new(vec![(x, y), (x, y + px(4.0))], axis)).map_err(e)?;
            let st = style::text_style(size::TICK, colour::TEXT, Align::Centre, false, false, s);
            area.draw(&Text::new(l.clone(), (x, y + px(6.0)), st)).map_err(e)?;
        }
        for (v, l) in self.y.ticks.iter().flatten().filter(|(v, _)| *v >= yr.0 && *v <= yr.1) {
            let (x, y) = to_area(ch.backend_coord(&(xr.0, *v)));
            area.draw(&PathElement::new(vec![(x - px(4.0), y), (x, y)], axis)).map_err(e)?;
            let st = style::text_style(size::TICK, colour::TEXT, Align::Right, true, false, s);
            area.draw(&Text::new(l.clone(), (x - px(6.0), y), st)).map_err(e)?;
        }
        Ok(())
    }

    /// The dashed guides with their labels, and the note in the middle.
    fn guides_and_note<DB: DrawingBackend>(&self, ch: &mut Chart2d<'_, DB>, s: f64, xr: (f64, f64), yr: (f64, f64)) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let px = |v: f64| (v * s).round() as i32;
        for g in self.guides.iter().filter(|g| if g.vertical { g.at >= xr.0 && g.at <= xr.1 } else { g.at >= yr.0 && g.at <= yr.1 }) {
            let (a, b) = if g.vertical { ((g.at, yr.1), (g.at, yr.0)) } else { ((xr.0, g.at), (xr.1, g.at)) };
            ch.draw_series(DashedLineSeries::new(vec![a, b], px(6.0), px(4.0), style(g.colour, 1.0, 1.2, s))).map_err(e)?;
            let (anchor, offset, align) =
                if g.vertical { (a, (px(3.0), px(3.0)), Align::Left) } else { (b, (-px(3.0), -px(size::TICK + 3.0)), Align::Right) };
            let st = style::text_style(size::TICK, g.colour, align, false, false, s);
            ch.plotting_area().draw(&(EmptyElement::at(anchor) + Text::new(g.label.clone(), offset, st))).map_err(e)?;
        }
        if let Some(n) = &self.note {
            let st = style::text_style(size::LABEL, colour::TEXT, Align::Centre, true, false, s);
            let mid = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
            ch.plotting_area().draw(&Text::new(n.clone(), mid, st)).map_err(e)?;
        }
        Ok(())
    }

    /// The legend box, if any series has a name.
    fn legend<'a, DB: DrawingBackend + 'a>(&self, ch: &mut Chart2d<'a, DB>, s: f64) -> Result<(), String> {
        if self.legend == Legend::Hidden || self.series.iter().all(|s| s.name.is_empty()) {
            return Ok(());
        }
        let px = |v: f64| (v * s).round() as i32;
        let pos = match self.legend {
            Legend::TopLeft => SeriesLabelPosition::UpperLeft,
            Legend::TopRight => SeriesLabelPosition::UpperRight,
            Legend::BottomLeft => SeriesLabelPosition::LowerLeft,
            Legend::BottomRight | Legend::Hidden => SeriesLabelPosition::LowerRight,
        };
        let grid = RGBColor(colour::GRID[0], colour::GRID[1], colour::GRID[2]);
        ch.configure_series_labels()
            .position(pos)
            .margin(px(8.0))
            .legend_area_size(px(24.0))
            .background_style(WHITE.mix(0.88))
            .border_style(grid)
            .label_font((font::FAMILY, size::LABEL * s).into_font())
            .draw()
            .map_err(|e| e.to_string())
    }
}

/// A chart's plotting context over `f64` axes.
type Chart2d<'a, DB> = ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// One series in its style, with its legend entry if it has a name.
fn draw_series<'a, DB: DrawingBackend + 'a>(ch: &mut Chart2d<'a, DB>, series: &Series, s: f64) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let px = move |v: f64| (v * s).round() as i32;
    let st = match series.style {
        Style::Line { width } | Style::Steps { width } => style(series.colour, series.alpha, width, s),
        _ => style(series.colour, series.alpha, 1.0, s),
    };
    let finite: Vec<(f64, f64)> = series.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let anno = match &series.style {
        Style::Line { .. } => ch.draw_series(LineSeries::new(finite, st)).map_err(e)?,
        Style::Steps { .. } => {
            let mut pts = Vec::with_capacity(finite.len() * 2);
            for (i, &p) in finite.iter().enumerate() {
                if i > 0 {
                    pts.push((p.0, finite[i - 1].1));
                }
                pts.push(p);
            }
            ch.draw_series(LineSeries::new(pts, st)).map_err(e)?
        }
        Style::Points { radius } => {
            let r = ((radius * s).round() as i32).max(1);
            let fill = style::colour(series.colour, series.alpha).filled();
            ch.draw_series(finite.iter().map(|&p| Circle::new(p, r, fill))).map_err(e)?
        }
        Style::Band { upper } => {
            let mut poly: Vec<(f64, f64)> = Vec::new();
            let mut back: Vec<(f64, f64)> = Vec::new();
            for (p, u) in series.points.iter().zip(upper) {
                if p.0.is_finite() && p.1.is_finite() && u.is_finite() {
                    poly.push((p.0, *u));
                    back.push(*p);
                }
            }
            poly.extend(back.into_iter().rev());
            let fill = style::colour(series.colour, series.alpha).filled();
            ch.draw_series(std::iter::once(Polygon::new(poly, fill))).map_err(e)?
        }
    };
    if !series.name.is_empty() {
        let (c, a, kind) = (series.colour, series.alpha, series.style.clone());
        anno.label(series.name.as_str()).legend(move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
            match kind {
                Style::Points { .. } => Circle::new((x + px(9.0), y), px(3.5), style::colour(c, 1.0).filled()).into_dyn(),
                Style::Band { .. } => {
                    Rectangle::new([(x, y - px(5.0)), (x + px(18.0), y + px(5.0))], style::colour(c, a.max(0.3)).filled()).into_dyn()
                }
                _ => PathElement::new(vec![(x, y), (x + px(18.0), y)], style(c, 1.0, 2.0, s)).into_dyn(),
            }
        });
    }
    Ok(())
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
    fn short_numbers() {
        assert_eq!(short_number(0.30000000000000004), "0.3");
        assert_eq!(short_number(1500.0), "1500");
        assert_eq!(short_number(-0.0), "0");
        assert_eq!(short_number(0.25), "0.25");
    }
}
