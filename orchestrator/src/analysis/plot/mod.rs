//! Drawing PNG pictures with nothing from the system: a raster [`canvas`], the bitmap
//! [`font`] compiled in, [`chart`]s (lines, steps, points, bands, legend), [`map`]s
//! (obstacles, targets, paths, heatmaps with a colour bar) and [`colour`]s.
//!
//! The output is a pure function of the drawing calls: no time stamps, no font lookup, no
//! floating-point functions whose last bits vary (only `+ - * / sqrt`), so equal inputs give
//! byte-identical PNG files.

pub mod canvas;
pub mod chart;
pub mod colour;
pub mod font;
pub mod map;

pub use canvas::{Align, Canvas, Rect, Rgb};
pub use chart::{Axis, Chart, Guide, Legend, Series, Style};
