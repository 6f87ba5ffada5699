//! Straight segments against cells: what a UAV's move passes through and what its sensor
//! sees. Cell `(x, y)` is the closed unit square centred on the point `(x, y)`, so a segment
//! that grazes a corner meets the cell.

use crate::{Cell, DVec2};

/// Whether the segment `a -> b` meets the closed unit square of cell `c` (Liang-Barsky).
pub fn segment_meets_cell(a: DVec2, b: DVec2, c: Cell) -> bool {
    let d = b - a;
    let (x0, x1) = (c.x as f64 - 0.5, c.x as f64 + 0.5);
    let (y0, y1) = (c.y as f64 - 0.5, c.y as f64 + 0.5);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pp, qq) in [(-d.x, a.x - x0), (d.x, x1 - a.x), (-d.y, a.y - y0), (d.y, y1 - a.y)] {
        if pp == 0.0 {
            if qq < 0.0 {
                return false;
            }
        } else {
            let r = qq / pp;
            if pp < 0.0 {
                if r > t1 {
                    return false;
                }
                t0 = t0.max(r);
            } else {
                if r < t0 {
                    return false;
                }
                t1 = t1.min(r);
            }
        }
    }
    true
}

/// Whether the segment `a -> b` meets no blocked cell.
pub fn segment_clear(a: DVec2, b: DVec2, blocked: &impl Fn(Cell) -> bool) -> bool {
    let lo = a.min(b);
    let hi = a.max(b);
    let (x0, x1) = ((lo.x - 0.5).floor() as i32, (hi.x + 0.5).ceil() as i32);
    let (y0, y1) = ((lo.y - 0.5).floor() as i32, (hi.y + 0.5).ceil() as i32);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let c = Cell::new(x, y);
            if blocked(c) && segment_meets_cell(a, b, c) {
                return false;
            }
        }
    }
    true
}
