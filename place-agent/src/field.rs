//! The pheromone field equations as plain functions over plain arrays (no IPC, no state).
//!
//! * Eqs. (1)-(4): target and obstacle pheromones, deposit + evaporation + diffusion:
//!   `new_i = (1-E) * ((1-G) * pre_i + sum_{j in N(i)} G/|N(j)| * pre_j)`, `pre_j = old_j + k_j*d`.
//! * Eqs. (5)-(8): path pheromone, lowered around every UAV and clamped to `[sigma_min, sigma0]`.
//!
//! Arrays are row-major over a [`Rect`]; the functions take the rectangle of their input and
//! of their output, so one code path serves the whole map and any tile of it alike.

use msgs::{Cell, Rect};

/// Evaporation, diffusion and deposit of one semantic pheromone (Eqs. 1-4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diffusion {
    /// E: evaporation coefficient in [0, 1).
    pub e: f64,
    /// G: diffusion coefficient in [0, 1).
    pub g: f64,
    /// d: concentration deposited by a source in one step.
    pub d: f64,
}

/// The path pheromone parameters (Eqs. 5-8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathParams {
    pub sigma0: f64,
    pub sigma_min: f64,
    /// D_0: range of influence.
    pub d0: f64,
    /// Q: attenuation coefficient.
    pub q: f64,
    /// Optional per-step recovery toward sigma0 (0 = the paper: no recovery).
    pub recovery: f64,
}

/// The Moore neighbourhood offsets in the fixed summation order: `dy` outer, `dx` inner,
/// from south-west to north-east. Every implementation must sum in this order to get the
/// same bits.
pub const NEIGHBOUR_ORDER: [(i32, i32); 8] = [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)];

/// `|N(c)|`: the number of Moore neighbours of `c` inside the map (3 at a corner, 5 on an
/// edge, 8 inside).
pub fn neighbour_count(map: &Rect, c: Cell) -> u32 {
    NEIGHBOUR_ORDER.iter().filter(|&&(dx, dy)| map.contains(c.offset(dx, dy))).count() as u32
}

/// `pre_j = old_j + k_j * d`: the value a cell holds after this step's deposit.
#[inline]
pub fn deposit(old: f64, source: bool, d: f64) -> f64 {
    if source {
        old + d
    } else {
        old
    }
}

/// Eqs. (1)-(4) for the cells of `out_rect`, from `pre` laid out over `pre_rect`.
/// `pre_rect` must hold every in-map neighbour of every cell of `out_rect`.
pub fn diffuse(map: &Rect, pre_rect: &Rect, pre: &[f64], out_rect: &Rect, p: Diffusion, out: &mut [f64]) {
    Diffuser::new(map, pre_rect, out_rect, p).apply(pre, out);
}

/// [`diffuse`] with the per-cell shares `G/|N(j)|` computed once, for a fixed layout.
#[derive(Debug, Clone)]
pub struct Diffuser {
    pre_rect: Rect,
    out_rect: Rect,
    map: Rect,
    keep: f64,
    scale: f64,
    /// `G/|N(j)|` for every cell of `pre_rect` (`G/8`, or 0 for an obstacle cell, among
    /// free cells only).
    share: Vec<f64>,
    /// Among free cells only ([`Diffuser::free_cells`]): the share each cell of `out_rect`
    /// keeps, `1 - G + b G/8` with `b` its directions that meet an obstacle or the edge.
    /// Empty otherwise (every cell keeps `1 - G`).
    keep_at: Vec<f64>,
    /// Among free cells only: the obstacle cells of `out_rect`, which hold nothing.
    hold_nothing: Vec<Cell>,
    /// Reused: the terms `G/|N(j)| * pre_j` over `pre_rect`, each computed once for the up to
    /// eight cells that add it.
    term: Vec<f64>,
}

impl Diffuser {
    pub fn new(map: &Rect, pre_rect: &Rect, out_rect: &Rect, p: Diffusion) -> Diffuser {
        let share = pre_rect.cells().map(|c| p.g / neighbour_count(map, c) as f64).collect();
        Diffuser {
            pre_rect: *pre_rect,
            out_rect: *out_rect,
            map: *map,
            keep: 1.0 - p.g,
            scale: 1.0 - p.e,
            share,
            keep_at: Vec::new(),
            hold_nothing: Vec::new(),
            term: Vec::new(),
        }
    }

    /// The field among free cells only (`nav_field = "free"`): an obstacle cell holds
    /// nothing and passes nothing on; a free cell `i` gives `G/8` to each of its 8
    /// directions and keeps the share of each direction that meets an obstacle cell or the
    /// map's edge:
    /// `new_i = (1-E) * ((1 - G + b_i G/8) * pre_i + sum_{j free in N(i)} G/8 * pre_j)`.
    /// Its steady state has no local maximum away from the sources (MODEL-NOTES' hint;
    /// docs/MODEL.md, "Grounded navigation"). `blocked` must be known over `pre_rect`.
    pub fn free_cells(map: &Rect, pre_rect: &Rect, out_rect: &Rect, p: Diffusion, blocked: &impl Fn(Cell) -> bool) -> Diffuser {
        let mut d = Diffuser::new(map, pre_rect, out_rect, p);
        let g8 = p.g / 8.0;
        d.share = pre_rect.cells().map(|c| if blocked(c) { 0.0 } else { g8 }).collect();
        d.keep_at = out_rect
            .cells()
            .map(|c| {
                let b = NEIGHBOUR_ORDER.iter().filter(|&&(dx, dy)| !map.contains(c.offset(dx, dy)) || blocked(c.offset(dx, dy))).count();
                (1.0 - p.g) + b as f64 * g8
            })
            .collect();
        d.hold_nothing = out_rect.cells().filter(|&c| blocked(c)).collect();
        d
    }

    /// `out_i = (1-E) * ((1-G) * pre_i + sum_{j in N(i)} G/|N(j)| * pre_j)`, the neighbours
    /// summed in [`NEIGHBOUR_ORDER`]. Cells with all 8 neighbours in the map take a
    /// branch-free path that adds the same terms in the same order.
    pub fn apply(&mut self, pre: &[f64], out: &mut [f64]) {
        let all = self.out_rect;
        self.apply_part(pre, out, &all);
    }

    /// [`Diffuser::apply`] for the cells of `part` only (a rectangle inside `out_rect`);
    /// `out` is still laid out over `out_rect`, and its other cells are left as they are.
    /// Each cell gets the same bits as from `apply`.
    ///
    /// Each term `G/|N(j)| * pre_j` is computed once (the same product every neighbour of `j`
    /// would compute), then every cell adds its neighbours' terms to `0.0` in
    /// [`NEIGHBOUR_ORDER`]: the same operations in the same order as one product per
    /// neighbour, so the same bits. Cells with all 8 neighbours in the map take a loop over
    /// whole row segments that the compiler vectorises.
    pub fn apply_part(&mut self, pre: &[f64], out: &mut [f64], part: &Rect) {
        let or = self.out_rect;
        self.apply_part_into(pre, out, &or, part);
    }

    /// [`Diffuser::apply_part`] into `out` laid out over `layout` (a rectangle holding
    /// `part`) instead of `out_rect`: a tile diffuses straight into its field, whose
    /// deposits were taken out into `pre` first, with no copy back. Each cell gets the same
    /// bits as from `apply`; the cells of `out` outside `part` are left as they are.
    pub fn apply_part_into(&mut self, pre: &[f64], out: &mut [f64], layout: &Rect, part: &Rect) {
        let (pr, or, map) = (self.pre_rect, self.out_rect, self.map);
        debug_assert_eq!(pre.len(), pr.area());
        debug_assert_eq!(out.len(), layout.area());
        let inside =
            |r: &Rect| r.contains(Cell::new(part.x0, part.y0)) && r.contains(Cell::new(part.x0 + part.w - 1, part.y0 + part.h - 1));
        debug_assert!(part.area() == 0 || (inside(&or) && inside(layout)));
        if part.area() == 0 {
            return;
        }
        let stride = pr.w as usize;
        let (mx0, my0, mx1, my1) = (map.x0, map.y0, map.x0 + map.w, map.y0 + map.h);
        let (keep, scale) = (self.keep, self.scale);
        // the terms of the cells read: the part and its ring, inside `pre_rect`
        self.term.resize(pr.area(), 0.0);
        let read = part.grow_clipped(1, &pr);
        for y in read.y0..read.y0 + read.h {
            let s = pr.index(Cell::new(read.x0, y));
            let e = s + read.w as usize;
            for ((t, &sh), &p) in self.term[s..e].iter_mut().zip(&self.share[s..e]).zip(&pre[s..e]) {
                *t = sh * p;
            }
        }
        let term = &self.term[..];
        let keep_at = &self.keep_at[..];
        let (px0, px1) = (part.x0, part.x0 + part.w);
        for y in part.y0..part.y0 + part.h {
            let start = layout.index(Cell::new(part.x0, y));
            let out_row = &mut out[start..start + part.w as usize];
            // the cells of this row with all 8 neighbours in the map: `fx0..fx1`
            let (fx0, fx1) = if y > my0 && y < my1 - 1 { (px0.max(mx0 + 1), px1.min(mx1 - 1)) } else { (px1, px1) };
            let (fx0, fx1) = if fx0 < fx1 { (fx0, fx1) } else { (px1, px1) };
            let index = |x: i32| (y - pr.y0) as usize * stride + (x - pr.x0) as usize;
            for x in (px0..fx0).chain(fx1..px1) {
                let i = index(x);
                let mut sum = 0.0;
                for &(dx, dy) in &NEIGHBOUR_ORDER {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < mx0 || nx >= mx1 || ny < my0 || ny >= my1 {
                        continue;
                    }
                    sum += term[(i as isize + dy as isize * stride as isize + dx as isize) as usize];
                }
                let kp = if keep_at.is_empty() { keep } else { keep_at[or.index(Cell::new(x, y))] };
                out_row[(x - px0) as usize] = scale * (kp * pre[i] + sum);
            }
            if fx0 < fx1 {
                let (i, n) = (index(fx0), (fx1 - fx0) as usize);
                let (b, m, t) = (&term[i - stride - 1..][..n + 2], &term[i - 1..][..n + 2], &term[i + stride - 1..][..n + 2]);
                let (pm, o) = (&pre[i..][..n], &mut out_row[(fx0 - px0) as usize..][..n]);
                if keep_at.is_empty() {
                    for k in 0..n {
                        let sum = 0.0 + b[k] + b[k + 1] + b[k + 2] + m[k] + m[k + 2] + t[k] + t[k + 1] + t[k + 2];
                        o[k] = scale * (keep * pm[k] + sum);
                    }
                } else {
                    let ka = &keep_at[or.index(Cell::new(fx0, y))..][..n];
                    for k in 0..n {
                        let sum = 0.0 + b[k] + b[k + 1] + b[k + 2] + m[k] + m[k + 2] + t[k] + t[k + 1] + t[k + 2];
                        o[k] = scale * (ka[k] * pm[k] + sum);
                    }
                }
            }
        }
        for &c in &self.hold_nothing {
            if part.contains(c) {
                out[layout.index(c)] = 0.0;
            }
        }
    }
}

/// The guiding field of the target region after `steps` steps of emission from zero, over
/// the whole `map` (row-major): Eqs. (1)-(4) with the field's own `p`, every cell with
/// `sources[i]` depositing `p.d` each step; among free cells only when `obstacle` is given
/// ([`Diffuser::free_cells`]). Every place agent computes the same bits, so the warm-up
/// needs no exchange (it is the field the region has been emitting before the mission
/// starts).
pub fn nav_warmup(map: &Rect, sources: &[bool], obstacle: Option<&[bool]>, p: Diffusion, steps: u32) -> Vec<f64> {
    let mut field = vec![0.0; map.area()];
    let mut pre = vec![0.0; map.area()];
    let mut d = match obstacle {
        Some(o) => Diffuser::free_cells(map, map, map, p, &|c: Cell| o[map.index(c)]),
        None => Diffuser::new(map, map, map, p),
    };
    for _ in 0..steps {
        for ((q, &f), &src) in pre.iter_mut().zip(&field).zip(sources) {
            *q = deposit(f, src, p.d);
        }
        d.apply(&pre, &mut field);
    }
    field
}

/// Eq. (7): the decrease of path pheromone at distance `dist` from a UAV.
/// `delta(0) = 0.9*sigma0`; `sigma0 * exp(-((Q/D)^2)/2) / (2*sqrt(2*pi))` for `0 < D <= D0`;
/// 0 beyond. As printed, with Q = 1 it *grows* with D (kept as printed; see docs/MODEL.md).
pub fn path_delta(dist: f64, p: &PathParams) -> f64 {
    if dist == 0.0 {
        0.9 * p.sigma0
    } else if dist <= p.d0 {
        let r = p.q / dist;
        p.sigma0 * (-(r * r) / 2.0).exp() / (2.0 * (2.0 * std::f64::consts::PI).sqrt())
    } else {
        0.0
    }
}

/// The offsets `(dy, dx)` within `reach` of `u` (both in `-reach..=reach`) that land in
/// `clip`: the same cells, in the same order, as the whole square filtered by
/// `clip.contains`, so that a large D0 costs no more than the clip (issue 11: `d0 = 1e4`
/// took 11.5 s for 3 steps of paper-50).
pub fn offsets_within(clip: &Rect, u: Cell, reach: i32) -> (std::ops::RangeInclusive<i32>, std::ops::RangeInclusive<i32>) {
    let dys = (clip.y0 - u.y).max(-reach)..=(clip.y0 + clip.h - 1 - u.y).min(reach);
    let dxs = (clip.x0 - u.x).max(-reach)..=(clip.x0 + clip.w - 1 - u.x).min(reach);
    (dys, dxs)
}

/// Eqs. (5), (6), (8) for the cells of `clip`: `sigma_i = clamp(sigma_i - Delta_i, sigma_min,
/// sigma0)`, `Delta_i` the sum of Eq. (7) over the UAV cells `uavs`, which must be given in
/// UAV id order (the summation order). `sigma` is laid out over `layout` (which holds `clip`)
/// and updated in place; cells outside `clip` are left alone.
pub fn path_update(layout: &Rect, clip: &Rect, sigma: &mut [f64], uavs: &[Cell], p: &PathParams) {
    path_update_with(layout, clip, sigma, uavs, p, &mut PathScratch::default());
}

/// The sums of Eq. (7) over a clip and the cells they touched: [`path_update_with`] reuses
/// them, so that a step allocates nothing once they have grown.
#[derive(Debug, Default, Clone)]
pub struct PathScratch {
    delta: Vec<f64>,
    touched: Vec<usize>,
}

/// [`path_update`] with its sums in `scratch` (what it held is overwritten).
pub fn path_update_with(layout: &Rect, clip: &Rect, sigma: &mut [f64], uavs: &[Cell], p: &PathParams, scratch: &mut PathScratch) {
    debug_assert_eq!(sigma.len(), layout.area());
    let reach = p.d0.floor() as i32;
    let PathScratch { delta, touched } = scratch;
    delta.clear();
    delta.resize(clip.area(), 0.0);
    touched.clear();
    // Each UAV adds to the cells within D0 of it; visiting UAVs in id order makes every
    // cell's sum run in id order, exactly as `sum over k` does.
    for &u in uavs {
        let (dys, dxs) = offsets_within(clip, u, reach);
        for dy in dys {
            for dx in dxs.clone() {
                let c = u.offset(dx, dy);
                debug_assert!(clip.contains(c));
                let dist = ((dx * dx + dy * dy) as f64).sqrt();
                let d = path_delta(dist, p);
                if d != 0.0 {
                    let k = clip.index(c);
                    if delta[k] == 0.0 {
                        touched.push(k);
                    }
                    delta[k] += d;
                }
            }
        }
    }
    let update = |v: f64, d: f64| {
        let mut v = v;
        if p.recovery > 0.0 {
            v += p.recovery * (p.sigma0 - v);
        }
        (v - d).clamp(p.sigma_min, p.sigma0)
    };
    if p.recovery > 0.0 {
        for (k, c) in clip.cells().enumerate() {
            let i = layout.index(c);
            sigma[i] = update(sigma[i], delta[k]);
        }
    } else {
        // Without recovery an untouched cell keeps its value (it already lies in
        // [sigma_min, sigma0]), so only the touched cells need the update.
        for &k in touched.iter() {
            let c = Cell::new(clip.x0 + (k as i32 % clip.w), clip.y0 + (k as i32 / clip.w));
            let i = layout.index(c);
            sigma[i] = update(sigma[i], delta[k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const MAP3: Rect = Rect::new(0, 0, 3, 3);
    const P: Diffusion = Diffusion { e: 0.2, g: 0.2, d: 1.0 };

    fn step(map: &Rect, old: &[f64], sources: &[bool], p: Diffusion) -> Vec<f64> {
        let pre: Vec<f64> = old.iter().zip(sources).map(|(&o, &s)| deposit(o, s, p.d)).collect();
        let mut out = vec![0.0; map.area()];
        diffuse(map, map, &pre, map, p, &mut out);
        out
    }

    #[test]
    fn neighbour_counts_corner_edge_inside() {
        let map = Rect::new(0, 0, 5, 4);
        assert_eq!(neighbour_count(&map, Cell::new(0, 0)), 3);
        assert_eq!(neighbour_count(&map, Cell::new(4, 3)), 3);
        assert_eq!(neighbour_count(&map, Cell::new(2, 0)), 5);
        assert_eq!(neighbour_count(&map, Cell::new(0, 2)), 5);
        assert_eq!(neighbour_count(&map, Cell::new(2, 2)), 8);
    }

    /// A single deposit in the centre of a 3x3 map, by hand.
    /// Step 1: centre pre = 1, everything else 0.
    ///   centre: 0.8 * (0.8 * 1) = 0.64
    ///   corner (|N(centre)| = 8): 0.8 * (0.2/8 * 1) = 0.02; edges the same.
    #[test]
    fn single_deposit_one_step() {
        let mut src = vec![false; 9];
        src[4] = true;
        let t1 = step(&MAP3, &[0.0; 9], &src, P);
        assert_eq!(t1[4], 0.8 * (0.8 * 1.0));
        for i in [0, 1, 2, 3, 5, 6, 7, 8] {
            assert_eq!(t1[i], 0.8 * (0.2 / 8.0 * 1.0), "cell {i}");
        }
    }

    /// Step 2 with the source switched off, by hand:
    ///   centre: 0.8 * (0.8*0.64 + 4 * 0.2/3 * 0.02 + 4 * 0.2/5 * 0.02)
    ///   corner (0,0): 0.8 * (0.8*0.02 + 0.2/5*0.02 [edge (1,0)] + 0.2/5*0.02 [edge (0,1)] + 0.2/8*0.64)
    ///   edge (1,0): 0.8 * (0.8*0.02 + 2 * 0.2/3 * 0.02 [corners] + 2*0.2/5*0.02 [edges] + 0.2/8*0.64)
    #[test]
    fn single_deposit_two_steps() {
        let mut src = vec![false; 9];
        src[4] = true;
        let t1 = step(&MAP3, &[0.0; 9], &src, P);
        let t2 = step(&MAP3, &t1, &[false; 9], P);
        let (c, e, m) = (0.02f64, 0.02f64, 0.64f64);
        let centre = 0.8 * (0.8 * m + 4.0 * (0.2 / 3.0 * c) + 4.0 * (0.2 / 5.0 * e));
        let corner = 0.8 * (0.8 * c + 2.0 * (0.2 / 5.0 * e) + 0.2 / 8.0 * m);
        let edge = 0.8 * (0.8 * e + 2.0 * (0.2 / 3.0 * c) + 2.0 * (0.2 / 5.0 * e) + 0.2 / 8.0 * m);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(close(t2[4], centre), "{} {}", t2[4], centre);
        for i in [0, 2, 6, 8] {
            assert!(close(t2[i], corner), "corner {i}: {} {}", t2[i], corner);
        }
        for i in [1, 3, 5, 7] {
            assert!(close(t2[i], edge), "edge {i}: {} {}", t2[i], edge);
        }
    }

    #[test]
    fn a_kept_source_keeps_emitting() {
        let mut src = vec![false; 9];
        src[0] = true;
        let mut f = vec![0.0; 9];
        for _ in 0..200 {
            f = step(&MAP3, &f, &src, P);
        }
        // converges to a fixed point with the corner largest
        let g = step(&MAP3, &f, &src, P);
        assert!((g[0] - f[0]).abs() < 1e-12);
        assert!(f[0] > f[1] && f[1] > 0.0 && f[4] > 0.0);
        assert!(f[0] > 0.5);
    }

    #[test]
    fn path_delta_values() {
        let p = PathParams { sigma0: 2.0, sigma_min: 0.1, d0: 4.0, q: 1.0, recovery: 0.0 };
        assert_eq!(path_delta(0.0, &p), 1.8);
        let k = 2.0 / (2.0 * (2.0 * std::f64::consts::PI).sqrt());
        assert!((path_delta(1.0, &p) - k * (-0.5f64).exp()).abs() < 1e-15);
        assert!((path_delta(2.0, &p) - k * (-0.125f64).exp()).abs() < 1e-15);
        assert!(path_delta(2.0, &p) > path_delta(1.0, &p), "Eq. 7 as printed grows with D");
        assert!(path_delta(4.0, &p) > 0.0);
        assert_eq!(path_delta(4.0001, &p), 0.0);
        assert_eq!(path_delta(17f64.sqrt(), &p), 0.0);
    }

    #[test]
    fn a_path_range_beyond_the_map_visits_the_clip_only() {
        // issue 11: d0 = 1e4 made every UAV visit (2*10^4+1)^2 offsets a step
        let clip = Rect::new(0, 0, 50, 50);
        let (dys, dxs) = offsets_within(&clip, Cell::new(25, 1), 10_000);
        assert_eq!((dys, dxs), (-1..=48, -25..=24));
        let (dys, dxs) = offsets_within(&clip, Cell::new(25, 1), 2);
        assert_eq!((dys, dxs), (-1..=2, -2..=2));
        let (dys, _) = offsets_within(&Rect::new(100, 100, 5, 5), Cell::new(0, 0), 4);
        assert!(dys.is_empty(), "a clip out of reach visits nothing");
    }

    #[test]
    fn path_clamps_at_sigma_min() {
        let p = PathParams { sigma0: 2.0, sigma_min: 0.1, d0: 4.0, q: 1.0, recovery: 0.0 };
        let rect = Rect::new(0, 0, 9, 9);
        let mut s = vec![2.0; 81];
        let u = Cell::new(4, 4);
        path_update(&rect, &rect, &mut s, &[u], &p);
        assert!((s[rect.index(u)] - 0.2).abs() < 1e-15); // 2 - 1.8
        path_update(&rect, &rect, &mut s, &[u], &p);
        assert_eq!(s[rect.index(u)], 0.1); // 0.2 - 1.8 clamps to sigma_min
        assert_eq!(s[rect.index(Cell::new(0, 0))], 2.0); // sqrt(32) > D0: untouched
        let d1 = path_delta(1.0, &p);
        assert_eq!(s[rect.index(Cell::new(5, 4))], 2.0 - d1 - d1);
        // two UAVs on one cell add up
        let mut s2 = vec![2.0; 81];
        path_update(&rect, &rect, &mut s2, &[u, u], &p);
        assert_eq!(s2[rect.index(u)], 0.1);
    }

    #[test]
    fn path_recovery_is_off_by_default_and_pulls_back_when_on() {
        let mut p = PathParams { sigma0: 2.0, sigma_min: 0.1, d0: 4.0, q: 1.0, recovery: 0.0 };
        let rect = Rect::new(0, 0, 3, 3);
        let mut s = vec![1.0; 9];
        path_update(&rect, &rect, &mut s, &[], &p);
        assert_eq!(s, vec![1.0; 9]);
        p.recovery = 0.5;
        path_update(&rect, &rect, &mut s, &[], &p);
        assert_eq!(s, vec![1.5; 9]);
    }

    proptest! {
        /// With E = 0 diffusion moves pheromone but keeps the total.
        #[test]
        fn diffusion_without_evaporation_conserves(w in 2i32..9, h in 2i32..9, seed in proptest::collection::vec(0.0f64..10.0, 81), g in 0.0f64..0.99) {
            let map = Rect::new(0, 0, w, h);
            let old: Vec<f64> = seed[..map.area()].to_vec();
            let p = Diffusion { e: 0.0, g, d: 0.0 };
            let new = step(&map, &old, &vec![false; map.area()], p);
            let (a, b): (f64, f64) = (old.iter().sum(), new.iter().sum());
            prop_assert!((a - b).abs() <= 1e-9 * a.max(1.0), "{} vs {}", a, b);
        }

        /// Fields never go negative.
        #[test]
        fn fields_stay_non_negative(w in 2i32..9, h in 2i32..9, seed in proptest::collection::vec(0.0f64..10.0, 81), src in proptest::collection::vec(any::<bool>(), 81), e in 0.0f64..0.99, g in 0.0f64..0.99) {
            let map = Rect::new(0, 0, w, h);
            let n = map.area();
            let p = Diffusion { e, g, d: 1.0 };
            let mut f = seed[..n].to_vec();
            for _ in 0..5 {
                f = step(&map, &f, &src[..n], p);
                prop_assert!(f.iter().all(|v| *v >= 0.0));
            }
            let pp = PathParams { sigma0: 2.0, sigma_min: 0.1, d0: 4.0, q: 1.0, recovery: 0.0 };
            let mut s = vec![2.0; n];
            path_update(&map, &map, &mut s, &[Cell::new(0, 0), Cell::new(1, 1), Cell::new(1, 1)], &pp);
            prop_assert!(s.iter().all(|v| *v >= 0.1 && *v <= 2.0));
        }

        /// `apply_part` on a tile's layout (`pre_rect` = the part's rectangle grown by one,
        /// inside the map) gives the bits of Eqs. (1)-(4) written out as they read: for each
        /// cell, `G/|N(j)|` times `pre_j` for each in-map neighbour `j` in
        /// [`NEIGHBOUR_ORDER`], added to `0.0` one by one.
        #[test]
        fn diffusion_gives_the_bits_of_the_equation_as_written(w in 1i32..14, h in 1i32..14, ox in 0i32..13, oy in 0i32..13, ow in 1i32..14, oh in 1i32..14, seed in proptest::collection::vec(0.0f64..10.0, 196), e in 0.0f64..0.99, g in 0.0f64..0.99) {
            let map = Rect::new(0, 0, w, h);
            let out_rect = Rect::new(ox, oy, ow, oh).grow_clipped(0, &map);
            prop_assume!(out_rect.area() > 0);
            let pre_rect = out_rect.grow_clipped(1, &map);
            let pre: Vec<f64> = pre_rect.cells().map(|c| seed[map.index(c)]).collect();
            let mut d = Diffuser::new(&map, &pre_rect, &out_rect, Diffusion { e, g, d: 0.0 });
            let mut got = vec![0.0; out_rect.area()];
            d.apply(&pre, &mut got);
            for c in out_rect.cells() {
                let mut sum = 0.0;
                for &(dx, dy) in &NEIGHBOUR_ORDER {
                    let j = c.offset(dx, dy);
                    if map.contains(j) {
                        sum += g / neighbour_count(&map, j) as f64 * pre[pre_rect.index(j)];
                    }
                }
                let want = (1.0 - e) * ((1.0 - g) * pre[pre_rect.index(c)] + sum);
                prop_assert_eq!(got[out_rect.index(c)].to_bits(), want.to_bits(), "cell {}", c);
            }
        }

        /// `apply_part` writes the cells of the part, with the bits `apply` gives them, and
        /// leaves every other cell alone; so does `apply_part_into` a field laid out over a
        /// larger rectangle (a tile's `ext` around its `band`).
        #[test]
        fn diffusing_a_part_gives_the_bits_of_the_whole(w in 3i32..10, h in 3i32..10, seed in proptest::collection::vec(0.0f64..10.0, 100), px in 0i32..9, py in 0i32..9, pw in 0i32..9, ph in 0i32..9, e in 0.0f64..0.99, g in 0.0f64..0.99) {
            let map = Rect::new(0, 0, w, h);
            let out_rect = Rect::new(1, 1, w - 2, h - 2).grow_clipped(1, &map);
            let part = Rect::new(px, py, pw, ph).grow_clipped(0, &out_rect);
            let pre = &seed[..map.area()];
            let mut d = Diffuser::new(&map, &map, &out_rect, Diffusion { e, g, d: 0.0 });
            let mut whole = vec![0.0; out_rect.area()];
            d.apply(pre, &mut whole);
            let mut some = vec![-1.0; out_rect.area()];
            d.apply_part(pre, &mut some, &part);
            let mut field = vec![-2.0; map.area()];
            d.apply_part_into(pre, &mut field, &map, &part);
            for c in out_rect.cells() {
                let (a, b) = (whole[out_rect.index(c)], some[out_rect.index(c)]);
                if part.contains(c) {
                    prop_assert_eq!(a.to_bits(), b.to_bits(), "cell {}", c);
                } else {
                    prop_assert_eq!(b, -1.0, "cell {} outside the part was written", c);
                }
            }
            for c in map.cells() {
                let f = field[map.index(c)];
                if part.contains(c) {
                    prop_assert_eq!(f.to_bits(), some[out_rect.index(c)].to_bits(), "cell {} of the larger field", c);
                } else {
                    prop_assert_eq!(f, -2.0, "cell {} of the larger field outside the part was written", c);
                }
            }
        }

        /// The clipped loop of `path_update` gives the bits of the whole-square loop, for
        /// any D0, clip and UAVs (in or out of the clip).
        #[test]
        fn clipped_path_update_equals_the_whole_square(x0 in 0i32..6, y0 in 0i32..6, w in 1i32..8, h in 1i32..8, d0 in 0.0f64..12.0, recovery in prop_oneof![Just(0.0), 0.0f64..0.5], uavs in proptest::collection::vec((-4i32..18, -4i32..18), 0..5)) {
            let layout = Rect::new(0, 0, 16, 16);
            let clip = Rect::new(x0, y0, w, h);
            let p = PathParams { sigma0: 2.0, sigma_min: 0.1, d0, q: 1.0, recovery };
            let cells: Vec<Cell> = uavs.iter().map(|&(x, y)| Cell::new(x, y)).collect();
            let mut got = vec![1.5; layout.area()];
            path_update(&layout, &clip, &mut got, &cells, &p);
            // the reference: every offset of the square, in order, filtered by the clip
            let reach = d0.floor() as i32;
            let mut delta = vec![0.0f64; clip.area()];
            for &u in &cells {
                for dy in -reach..=reach {
                    for dx in -reach..=reach {
                        let c = u.offset(dx, dy);
                        if clip.contains(c) {
                            delta[clip.index(c)] += path_delta(((dx * dx + dy * dy) as f64).sqrt(), &p);
                        }
                    }
                }
            }
            let mut want = vec![1.5; layout.area()];
            for (k, c) in clip.cells().enumerate() {
                let mut v = want[layout.index(c)];
                if recovery > 0.0 {
                    v += recovery * (p.sigma0 - v);
                }
                want[layout.index(c)] = if recovery > 0.0 || delta[k] != 0.0 { (v - delta[k]).clamp(p.sigma_min, p.sigma0) } else { v };
            }
            prop_assert_eq!(got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        }

        /// The field among free cells only, against a plain loop written from its definition
        /// (free-cell neighbours only, `G/8` each way, the blocked ways' shares kept), to
        /// 1e-12 after a few steps, on any map, obstacle layout and set of sources.
        #[test]
        fn free_cell_field_matches_a_plain_loop(w in 2i32..12, h in 2i32..12, walls in proptest::collection::vec(any::<bool>(), 144), srcs in proptest::collection::vec(any::<bool>(), 144), steps in 1u32..30, e in 0.0f64..0.5, g in 0.0f64..0.99) {
            let map = Rect::new(0, 0, w, h);
            let n = map.area();
            let obstacle: Vec<bool> = (0..n).map(|i| walls[i] && i % 3 == 0).collect();
            let sources: Vec<bool> = (0..n).map(|i| srcs[i] && !obstacle[i]).collect();
            let p = Diffusion { e, g, d: 5.0 };
            let got = nav_warmup(&map, &sources, Some(&obstacle), p, steps);
            let mut want = vec![0.0f64; n];
            for _ in 0..steps {
                let pre: Vec<f64> = (0..n).map(|i| want[i] + if sources[i] { p.d } else { 0.0 }).collect();
                let mut next = vec![0.0f64; n];
                for c in map.cells() {
                    let i = map.index(c);
                    if obstacle[i] {
                        continue;
                    }
                    let (mut kept, mut sum) = (1.0 - g, 0.0);
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            if (dx, dy) == (0, 0) {
                                continue;
                            }
                            let j = c.offset(dx, dy);
                            if map.contains(j) && !obstacle[map.index(j)] {
                                sum += g / 8.0 * pre[map.index(j)];
                            } else {
                                kept += g / 8.0;
                            }
                        }
                    }
                    next[i] = (1.0 - e) * (kept * pre[i] + sum);
                }
                want = next;
            }
            for i in 0..n {
                prop_assert!((got[i] - want[i]).abs() <= 1e-12 * want[i].abs().max(1.0), "cell {i}: {} against {}", got[i], want[i]);
                if obstacle[i] {
                    prop_assert_eq!(got[i], 0.0);
                }
            }
        }

        /// Among free cells, a source's steady field has no local maximum away from the
        /// sources: every free cell without a source that holds any field has a free
        /// neighbour holding more, a source counted with its deposit (MODEL-NOTES' hint, so
        /// a climber cannot stall; next to a source a cell may hold more than the source's
        /// own value after the step, which gives most of its deposit away).
        #[test]
        fn free_cell_field_has_no_maximum_away_from_its_sources(walls in proptest::collection::vec(any::<bool>(), 144), sx in 0i32..12, sy in 0i32..12) {
            let map = Rect::new(0, 0, 12, 12);
            let src = Cell::new(sx, sy);
            let obstacle: Vec<bool> = map.cells().map(|c| c != src && walls[map.index(c)] && (c.x + c.y) % 4 == 0).collect();
            let sources: Vec<bool> = map.cells().map(|c| c == src).collect();
            let f = nav_warmup(&map, &sources, Some(&obstacle), Diffusion { e: 0.05, g: 0.9, d: 1.0 }, 3000);
            for c in map.cells() {
                let v = f[map.index(c)];
                if c == src || obstacle[map.index(c)] || v == 0.0 {
                    continue;
                }
                // a source holds its field plus the step's deposit when it gives to its
                // neighbours (the argument compares with what a cell receives from)
                let held = |j: Cell| f[map.index(j)] + if j == src { 1.0 } else { 0.0 };
                let higher = NEIGHBOUR_ORDER.iter().map(|&(dx, dy)| c.offset(dx, dy)).any(|j| map.contains(j) && held(j) > v);
                prop_assert!(higher, "cell {c:?} ({v}) is a local maximum");
            }
        }
    }

    /// The printed field passes through an obstacle; the free-cell field goes around it.
    #[test]
    fn free_cells_bend_the_field_around_a_wall() {
        // a wall across x = 5 except at y = 9: the source at (2, 2), the probe at (8, 2)
        let map = Rect::new(0, 0, 11, 10);
        let obstacle: Vec<bool> = map.cells().map(|c| c.x == 5 && c.y < 9).collect();
        let sources: Vec<bool> = map.cells().map(|c| c == Cell::new(2, 2)).collect();
        let p = Diffusion { e: 0.01, g: 0.9, d: 1.0 };
        let printed = nav_warmup(&map, &sources, None, p, 400);
        let free = nav_warmup(&map, &sources, Some(&obstacle), p, 400);
        let at = |f: &[f64], x, y| f[map.index(Cell::new(x, y))];
        // printed: straight across, so (8, 2) holds more than (8, 8)
        assert!(at(&printed, 8, 2) > at(&printed, 8, 8));
        // free cells: around the gap at the top, so (8, 8) holds more than (8, 2), and the
        // wall holds nothing
        assert!(at(&free, 8, 8) > at(&free, 8, 2), "{} {}", at(&free, 8, 8), at(&free, 8, 2));
        assert_eq!(at(&free, 5, 2), 0.0);
        assert!(at(&printed, 5, 2) > 0.0);
    }
}
