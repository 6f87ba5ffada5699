//! What every section of the report uses: markdown tables and figure links, and the
//! charts' common parts.

use crate::analysis::plot::chart::nice_step;
use crate::analysis::plot::{Canvas, Chart, Series};
use crate::analysis::report::stats::{self};
use crate::analysis::report::Group;
use crate::analysis::run_plots;
use std::fmt::Write;

/// Each figure's file stem (`figures/STEM.png` and `figures/STEM.svg`) and canvas.
pub(super) type Figures = Vec<(String, Canvas)>;

/// The markdown of a figure: the SVG shown, the PNG linked beside it.
pub(super) fn figure_md(alt: &str, stem: &str) -> String {
    format!("![{alt}](figures/{stem}.svg)\n\n[PNG](figures/{stem}.png)\n")
}

pub(super) const NOT_RUN: &str = "**Not run**: ";

/// A markdown table.
pub(super) fn table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|{}\n", head.join(" | "), "---|".repeat(head.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// "1 UAV", "3 UAVs".
pub(super) fn uavs(k: u32) -> String {
    format!("{k} UAV{}", if k == 1 { "" } else { "s" })
}

pub(super) fn pct(part: usize, whole: usize) -> String {
    if whole == 0 {
        "–".into()
    } else {
        format!("{:.0} %", 100.0 * part as f64 / whole as f64)
    }
}

/// A mean line over a min–max band.
pub(super) fn band_series(ch: &mut Chart, b: &stats::Band, col: crate::analysis::plot::Rgb, name: &str) {
    ch.add(Series::band("", col, &b.x, &b.min, &b.max).with_alpha(0.22));
    ch.add(Series::line(name, col, b.x.iter().copied().zip(b.mean.iter().copied()).collect()).with_width(2.0));
}

/// Where to end a curve's x axis: a nice round step past `last` (the last step at which
/// anything changes), at most `steps`.
pub(super) fn x_limit(last: u32, steps: u32) -> f64 {
    let want = (last as f64 * 1.3).max(10.0);
    let step = nice_step(want, 6);
    ((want / step).ceil() * step).min(steps as f64)
}

pub(super) fn canvas(ch: &Chart) -> Canvas {
    let mut c = Canvas::new(run_plots::CHART.0, run_plots::CHART.1);
    let r = c.rect();
    c.chart(r, ch);
    c
}

pub(super) fn map_label(m: &str, g: &Group) -> String {
    format!("{m} ({} targets, {} UAVs)", g.runs[0].summary.targets, g.runs[0].summary.uavs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_percentages() {
        assert_eq!(table(&["a", "b"], &[vec!["1".into(), "2".into()]]), "| a | b |\n|---|---|\n| 1 | 2 |\n");
        assert_eq!(pct(1, 3), "33 %");
        assert_eq!(pct(0, 0), "–");
    }

    #[test]
    fn x_limit_rounds_up_and_caps() {
        assert_eq!(x_limit(185, 3000), 250.0);
        assert_eq!(x_limit(2900, 3000), 3000.0);
        assert_eq!(x_limit(0, 3000), 10.0);
    }
}
