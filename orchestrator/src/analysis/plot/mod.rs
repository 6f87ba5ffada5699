//! Figures with nothing from the system, drawn by plotters: a [`canvas`] (a figure as a list
//! of drawing operations, rendered to PNG and SVG), the bundled [`font`], [`chart`]s (lines,
//! steps, points, bands, guides, legend), [`map`]s (obstacles, targets, paths, heatmaps with
//! a colour bar, panels sized to the map) and [`colour`]s, all in the terms of [`style`]
//! (colours, rectangles, text sizes).
//!
//! The output is a pure function of the drawing calls: no time stamps, no font lookup, no
//! hash-map order, so equal inputs give byte-identical PNG and SVG files.

pub mod canvas;
pub mod chart;
pub mod colour;
pub mod font;
pub mod map;
pub mod style;

pub use canvas::{Canvas, Raster, SaveError};
pub use chart::{Axis, Chart, Guide, Legend, Series, Style};
pub use style::{size, Align, Rect, Rgb};
