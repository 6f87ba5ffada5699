//! Grid geometry shared by every agent: cells, compass headings, rectangles and tilings.
//!
//! Conventions (MODEL-NOTES, "Grid"): the map is `W x H` cells, `y` grows to the north,
//! headings are the 8 compass names with `E = +x`, `N = +y`, and *left* is counter-clockwise.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A cell of the lattice map. Coordinates are signed so that offsets and out-of-map
/// neighbours can be expressed without casts; a cell *in* the map has `0 <= x < W`, `0 <= y < H`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    pub x: i32,
    pub y: i32,
}

impl Cell {
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }

    /// Squared Euclidean distance, exact in integers.
    pub fn dist2(self, other: Cell) -> i64 {
        let dx = (self.x - other.x) as i64;
        let dy = (self.y - other.y) as i64;
        dx * dx + dy * dy
    }

    pub fn offset(self, dx: i32, dy: i32) -> Cell {
        Cell::new(self.x + dx, self.y + dy)
    }

    /// The neighbour one step along `h`.
    pub fn step(self, h: Heading) -> Cell {
        let (dx, dy) = h.delta();
        self.offset(dx, dy)
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// The 8 compass headings, numbered counter-clockwise from east: `E NE N NW W SW S SE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Heading {
    E = 0,
    NE = 1,
    N = 2,
    NW = 3,
    W = 4,
    SW = 5,
    S = 6,
    SE = 7,
}

impl Heading {
    pub const ALL: [Heading; 8] = [Heading::E, Heading::NE, Heading::N, Heading::NW, Heading::W, Heading::SW, Heading::S, Heading::SE];

    pub fn index(self) -> u8 {
        self as u8
    }

    pub fn from_index(i: i32) -> Heading {
        Heading::ALL[i.rem_euclid(8) as usize]
    }

    /// Turn by `eighths` * 45 degrees; positive is left (counter-clockwise).
    pub fn turn(self, eighths: i32) -> Heading {
        Heading::from_index(self as i32 + eighths)
    }

    /// The unit lattice step of this heading.
    pub fn delta(self) -> (i32, i32) {
        match self {
            Heading::E => (1, 0),
            Heading::NE => (1, 1),
            Heading::N => (0, 1),
            Heading::NW => (-1, 1),
            Heading::W => (-1, 0),
            Heading::SW => (-1, -1),
            Heading::S => (0, -1),
            Heading::SE => (1, -1),
        }
    }

    /// Whether this heading moves along an axis (step length 1) rather than a diagonal.
    pub fn is_axis(self) -> bool {
        (self as u8).is_multiple_of(2)
    }

    pub fn name(self) -> &'static str {
        match self {
            Heading::E => "E",
            Heading::NE => "NE",
            Heading::N => "N",
            Heading::NW => "NW",
            Heading::W => "W",
            Heading::SW => "SW",
            Heading::S => "S",
            Heading::SE => "SE",
        }
    }

    pub fn parse(s: &str) -> Option<Heading> {
        Heading::ALL.into_iter().find(|h| h.name() == s)
    }
}

impl fmt::Display for Heading {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A half-open axis-aligned rectangle of cells `[x0, x0+w) x [y0, y0+h)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub w: i32,
    pub h: i32,
}

impl Rect {
    pub const fn new(x0: i32, y0: i32, w: i32, h: i32) -> Self {
        Self { x0, y0, w, h }
    }

    pub fn contains(&self, c: Cell) -> bool {
        // in 64 bits: `x0 + w` of any two `i32`s does not overflow
        let (x, y, x0, y0) = (i64::from(c.x), i64::from(c.y), i64::from(self.x0), i64::from(self.y0));
        x >= x0 && x < x0 + i64::from(self.w) && y >= y0 && y < y0 + i64::from(self.h)
    }

    pub fn area(&self) -> usize {
        (self.w.max(0) as usize) * (self.h.max(0) as usize)
    }

    /// Grow by `r` cells on every side and clip to `bounds`.
    pub fn grow_clipped(&self, r: i32, bounds: &Rect) -> Rect {
        let x0 = (self.x0 - r).max(bounds.x0);
        let y0 = (self.y0 - r).max(bounds.y0);
        let x1 = (self.x0 + self.w + r).min(bounds.x0 + bounds.w);
        let y1 = (self.y0 + self.h + r).min(bounds.y0 + bounds.h);
        Rect::new(x0, y0, (x1 - x0).max(0), (y1 - y0).max(0))
    }

    /// The smallest rectangle holding both (an empty one adds nothing).
    pub fn hull(&self, other: &Rect) -> Rect {
        if other.area() == 0 {
            return *self;
        }
        if self.area() == 0 {
            return *other;
        }
        let (x0, y0) = (self.x0.min(other.x0), self.y0.min(other.y0));
        let x1 = (self.x0 + self.w).max(other.x0 + other.w);
        let y1 = (self.y0 + self.h).max(other.y0 + other.h);
        Rect::new(x0, y0, x1 - x0, y1 - y0)
    }

    /// Squared distance from `c` to the nearest cell of the rectangle (0 inside).
    pub fn dist2_to(&self, c: Cell) -> i64 {
        let dx = if c.x < self.x0 {
            self.x0 - c.x
        } else if c.x >= self.x0 + self.w {
            c.x - (self.x0 + self.w - 1)
        } else {
            0
        } as i64;
        let dy = if c.y < self.y0 {
            self.y0 - c.y
        } else if c.y >= self.y0 + self.h {
            c.y - (self.y0 + self.h - 1)
        } else {
            0
        } as i64;
        dx * dx + dy * dy
    }

    /// Index of `c` in row-major order (`y` outer, `x` inner). `c` must be inside.
    pub fn index(&self, c: Cell) -> usize {
        debug_assert!(self.contains(c), "{c} outside {self:?}");
        ((c.y - self.y0) * self.w + (c.x - self.x0)) as usize
    }

    /// Cells in row-major order (`y` outer, `x` inner).
    pub fn cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (self.y0..self.y0 + self.h).flat_map(move |y| (self.x0..self.x0 + self.w).map(move |x| Cell::new(x, y)))
    }
}

/// Tile coordinates `(tx, ty)` in a tiling.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct TileId {
    pub tx: u16,
    pub ty: u16,
}

impl TileId {
    pub const fn new(tx: u16, ty: u16) -> Self {
        Self { tx, ty }
    }
}

impl fmt::Display for TileId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}_{}", self.tx, self.ty)
    }
}

/// The most tiles a UAV keeps its ports to (`uav-agent`, `Links`): the last ones it used, so
/// that crossing borders back and forth opens nothing. Older ones are closed, so that a
/// tile's server has only nearby UAVs as clients on a large tiling and shared memory stays
/// bounded however long the run.
pub const LINKED_TILES: usize = 16;

/// A cut of the map into `nx x ny` rectangles along column and row boundaries.
/// Cuts may be uneven; `xs` and `ys` hold the boundaries, `xs[0] = 0`, `xs[nx] = W`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tiling {
    pub xs: Vec<i32>,
    pub ys: Vec<i32>,
}

/// Why a tiling cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TilingError {
    #[error("tiling {0}: counts must be at least 1")]
    ZeroCount(String),
    #[error("tiling {spec}: {axis} cut of {len} cells into {n} tiles leaves a tile narrower than {min} cells")]
    TooNarrow { spec: String, axis: &'static str, len: i32, n: i32, min: i32 },
    #[error("tiling `{0}`: expected AxB, for example 2x2")]
    Syntax(String),
    #[error("tile {tile} is outside the {nx}x{ny} tiling")]
    OutOfRange { tile: String, nx: usize, ny: usize },
}

impl Tiling {
    /// One tile holding the whole map.
    pub fn single(w: i32, h: i32) -> Tiling {
        Tiling { xs: vec![0, w], ys: vec![0, h] }
    }

    /// `nx x ny` tiles as even as integer division allows (the remainder goes to the
    /// first tiles). Every tile must be at least `min` cells wide and high.
    pub fn even(w: i32, h: i32, nx: i32, ny: i32, min: i32) -> Result<Tiling, TilingError> {
        let spec = format!("{nx}x{ny}");
        if nx < 1 || ny < 1 {
            return Err(TilingError::ZeroCount(spec));
        }
        let cut = |len: i32, n: i32, axis: &'static str| -> Result<Vec<i32>, TilingError> {
            if len / n < min {
                return Err(TilingError::TooNarrow { spec: spec.clone(), axis, len, n, min });
            }
            let (base, rem) = (len / n, len % n);
            let mut v = vec![0];
            for i in 0..n {
                let last = *v.last().unwrap();
                v.push(last + base + i32::from(i < rem));
            }
            Ok(v)
        };
        Ok(Tiling { xs: cut(w, nx, "x")?, ys: cut(h, ny, "y")? })
    }

    /// Parse `AxB` into `(A, B)`.
    pub fn parse_spec(s: &str) -> Result<(i32, i32), TilingError> {
        let (a, b) = s.split_once(['x', 'X']).ok_or_else(|| TilingError::Syntax(s.to_string()))?;
        let a: i32 = a.trim().parse().map_err(|_| TilingError::Syntax(s.to_string()))?;
        let b: i32 = b.trim().parse().map_err(|_| TilingError::Syntax(s.to_string()))?;
        if a < 1 || b < 1 {
            return Err(TilingError::ZeroCount(s.to_string()));
        }
        Ok((a, b))
    }

    pub fn nx(&self) -> usize {
        self.xs.len() - 1
    }

    pub fn ny(&self) -> usize {
        self.ys.len() - 1
    }

    /// The number of tiles.
    pub fn count(&self) -> usize {
        self.nx() * self.ny()
    }

    /// Whether every UAV links every tile, and every tile opens a notifier to every UAV,
    /// before the clock: on a tiling of at most [`LINKED_TILES`] tiles, the most a UAV keeps
    /// linked. A UAV then never opens ports during the run (opening them costs both sides
    /// about a millisecond of files and mappings), and a tile's server has the clients a
    /// long run would give it anyway.
    pub fn links_all(&self) -> bool {
        self.count() <= LINKED_TILES
    }

    /// Tile `t`'s place in [`Self::tiles`]'s order (row by row), `0..count()`.
    pub fn slot(&self, t: TileId) -> usize {
        t.ty as usize * self.nx() + t.tx as usize
    }

    pub fn tiles(&self) -> impl Iterator<Item = TileId> + '_ {
        (0..self.ny()).flat_map(move |ty| (0..self.nx()).map(move |tx| TileId::new(tx as u16, ty as u16)))
    }

    pub fn check(&self, t: TileId) -> Result<(), TilingError> {
        if (t.tx as usize) < self.nx() && (t.ty as usize) < self.ny() {
            Ok(())
        } else {
            Err(TilingError::OutOfRange { tile: t.to_string(), nx: self.nx(), ny: self.ny() })
        }
    }

    pub fn rect(&self, t: TileId) -> Rect {
        let (i, j) = (t.tx as usize, t.ty as usize);
        Rect::new(self.xs[i], self.ys[j], self.xs[i + 1] - self.xs[i], self.ys[j + 1] - self.ys[j])
    }

    /// The tile that owns cell `c` (which must be in the map).
    pub fn owner(&self, c: Cell) -> TileId {
        let find = |bounds: &[i32], v: i32| -> u16 {
            // bounds is sorted; the tile index is the last boundary <= v.
            let i = bounds.partition_point(|&b| b <= v);
            (i.saturating_sub(1)).min(bounds.len() - 2) as u16
        };
        TileId::new(find(&self.xs, c.x), find(&self.ys, c.y))
    }

    /// The up to 8 tiles adjacent to `t` (sharing an edge or a corner), in row-major order.
    pub fn neighbours(&self, t: TileId) -> Vec<TileId> {
        let mut v = Vec::with_capacity(8);
        for dy in -1i32..=1 {
            for dx in -1i32..=1 {
                if dx == 0 && dy == 0 {
                    continue;
                }
                let (x, y) = (t.tx as i32 + dx, t.ty as i32 + dy);
                if x >= 0 && y >= 0 && (x as usize) < self.nx() && (y as usize) < self.ny() {
                    v.push(TileId::new(x as u16, y as u16));
                }
            }
        }
        v
    }

    /// The narrowest tile side of this tiling.
    pub fn min_side(&self) -> i32 {
        let m = |b: &[i32]| b.windows(2).map(|w| w[1] - w[0]).min().unwrap_or(0);
        m(&self.xs).min(m(&self.ys))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tile_slot_is_its_place_in_the_tile_order() {
        let t = Tiling::even(30, 20, 3, 2, 1).unwrap();
        assert_eq!(t.count(), 6);
        let slots: Vec<usize> = t.tiles().map(|id| t.slot(id)).collect();
        assert_eq!(slots, (0..6).collect::<Vec<_>>());
        assert_eq!(t.slot(TileId::new(1, 1)), 4);
    }

    #[test]
    fn heading_turns_and_deltas() {
        assert_eq!(Heading::N.turn(1), Heading::NW);
        assert_eq!(Heading::N.turn(-1), Heading::NE);
        assert_eq!(Heading::E.turn(-1), Heading::SE);
        assert_eq!(Heading::E.turn(4), Heading::W);
        assert_eq!(Heading::N.delta(), (0, 1));
        assert!(Heading::N.is_axis());
        assert!(!Heading::SW.is_axis());
        for h in Heading::ALL {
            assert_eq!(Heading::parse(h.name()), Some(h));
        }
    }

    #[test]
    fn uneven_tiling_owns_every_cell_once() {
        let t = Tiling::even(53, 31, 3, 2, 4).unwrap();
        assert_eq!(t.xs, vec![0, 18, 36, 53]);
        assert_eq!(t.ys, vec![0, 16, 31]);
        let mut count = vec![0; 53 * 31];
        for tile in t.tiles() {
            for c in t.rect(tile).cells() {
                assert_eq!(t.owner(c), tile);
                count[(c.y * 53 + c.x) as usize] += 1;
            }
        }
        assert!(count.iter().all(|&n| n == 1));
    }

    #[test]
    fn tiling_rejects_narrow_tiles_and_bad_specs() {
        assert!(matches!(Tiling::even(10, 10, 4, 1, 4), Err(TilingError::TooNarrow { .. })));
        assert!(Tiling::parse_spec("2x").is_err());
        assert!(Tiling::parse_spec("0x2").is_err());
        assert_eq!(Tiling::parse_spec("3x2").unwrap(), (3, 2));
    }

    #[test]
    fn rect_distance() {
        let r = Rect::new(10, 10, 5, 5);
        assert_eq!(r.dist2_to(Cell::new(12, 12)), 0);
        assert_eq!(r.dist2_to(Cell::new(8, 12)), 4);
        assert_eq!(r.dist2_to(Cell::new(16, 16)), 8);
    }

    #[test]
    fn hull_holds_both_and_ignores_empty_rects() {
        let (a, b) = (Rect::new(2, 3, 4, 2), Rect::new(-1, 4, 2, 5));
        let h = a.hull(&b);
        assert_eq!(h, Rect::new(-1, 3, 7, 6));
        assert!(a.cells().chain(b.cells()).all(|c| h.contains(c)));
        assert_eq!(b.hull(&a), h);
        let empty = Rect::new(50, 50, 0, 3);
        assert_eq!(a.hull(&empty), a);
        assert_eq!(empty.hull(&a), a);
    }

    #[test]
    fn neighbours_of_corner_and_middle() {
        let t = Tiling::even(30, 30, 3, 3, 4).unwrap();
        assert_eq!(t.neighbours(TileId::new(0, 0)).len(), 3);
        assert_eq!(t.neighbours(TileId::new(1, 1)).len(), 8);
        assert_eq!(t.neighbours(TileId::new(1, 0)).len(), 5);
    }
}
