//! Colours: a categorical palette for series and UAVs, and the viridis colour map for fields.

use super::style::Rgb;

/// Ten well-separated colours (the "tab10" palette), then six darker ones.
pub const PALETTE: [Rgb; 16] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
    [0, 0, 128],
    [128, 0, 0],
    [0, 110, 110],
    [110, 110, 0],
    [90, 0, 120],
    [0, 90, 30],
];

/// The `i`-th colour of [`PALETTE`], cycling.
pub fn series(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

pub const GRID: Rgb = [225, 225, 225];
pub const AXIS: Rgb = [60, 60, 60];
pub const TEXT: Rgb = [20, 20, 20];
pub const OBSTACLE: Rgb = [90, 90, 90];
pub const TARGET: Rgb = [220, 20, 60];
pub const REGION: Rgb = [30, 144, 255];
pub const FREE: Rgb = [250, 250, 250];

/// Viridis at nine evenly spaced points (from matplotlib's table).
const VIRIDIS: [Rgb; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Viridis at `t` in `[0, 1]` (clamped; NaN gives the low end), linearly interpolated.
pub fn viridis(t: f64) -> Rgb {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let pos = t * (VIRIDIS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(VIRIDIS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    [0, 1, 2].map(|k| (a[k] as f64 + (b[k] as f64 - a[k] as f64) * f).round() as u8)
}

/// `c` mixed with white: `amount` 0 leaves it, 1 gives white.
pub fn lighten(c: Rgb, amount: f64) -> Rgb {
    let a = amount.clamp(0.0, 1.0);
    c.map(|v| (v as f64 + (255.0 - v as f64) * a).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(0.5), [33, 144, 141]);
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        // half-way between the first two points
        assert_eq!(viridis(0.0625), [70, 23, 103]);
    }

    #[test]
    fn viridis_gets_brighter() {
        let lum = |c: Rgb| c[0] as u32 * 3 + c[1] as u32 * 6 + c[2] as u32;
        let v: Vec<u32> = (0..=20).map(|i| lum(viridis(i as f64 / 20.0))).collect();
        assert!(v.windows(2).all(|w| w[0] <= w[1]), "{v:?}");
    }

    #[test]
    fn palette_cycles_and_lighten_goes_to_white() {
        assert_eq!(series(0), series(16));
        assert_ne!(series(0), series(1));
        assert_eq!(lighten([0, 100, 200], 1.0), [255, 255, 255]);
        assert_eq!(lighten([0, 100, 200], 0.0), [0, 100, 200]);
    }
}
