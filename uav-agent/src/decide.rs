//! A UAV's decision at one step (MODEL-NOTES stage 1, Eqs. 9-11, Algorithm 1), as plain
//! functions: the window it was served, its state, the step, and the random generator
//! derived from `(seed, uav, step)` go in; its move comes out.

use crate::route::Route;
use msgs::{window_offsets, Cell, Heading, Mode, Move, Rect, Scenario, Strategy, UavState, Window};
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The five forward orientations as turns in eighths (positive = left), in tie order:
/// straight, left 45, right 45, left 90, right 90.
pub const FORWARD: [i32; 5] = [0, 1, -1, 2, -2];
/// Escape orientations when none of the five is accessible: back-left 135, back-right 135,
/// back 180.
pub const ESCAPE: [i32; 3] = [3, -3, 4];

/// Eq. (11) times Eq. (10): `eta_ijk` for a move along `h` after a turn of `turn` eighths.
pub fn eta(h: Heading, turn: i32) -> f64 {
    let eta_ij = if h.is_axis() { 1.4 } else { 1.0 };
    let factor = match turn.abs() {
        0 => 1.0 / 4.0,
        1 => 5.0 / 24.0,
        2 => 1.0 / 6.0,
        _ => 0.0,
    };
    eta_ij * factor
}

/// The sector (an absolute heading) of the bearing from the UAV to offset `(dx, dy)`:
/// bearings in `[dir - 22.5, dir + 22.5)` degrees belong to `dir`. `None` for `(0, 0)`.
pub fn sector_of(dx: i32, dy: i32) -> Option<Heading> {
    if dx == 0 && dy == 0 {
        return None;
    }
    let bearing = (dy as f64).atan2(dx as f64).to_degrees();
    let b = (bearing + 22.5).rem_euclid(360.0);
    Some(Heading::from_index((b / 45.0).floor() as i32))
}

/// The random generator of UAV `uav` at step `step`: a function of `(seed, uav, step)`
/// alone, so a restarted agent draws the same numbers.
pub fn step_rng(seed: u64, uav: u16, step: u32) -> ChaCha8Rng {
    let key = splitmix64(splitmix64(splitmix64(seed) ^ uav as u64) ^ step as u64);
    ChaCha8Rng::seed_from_u64(key)
}

/// A uniform draw in `[0, 1)` with 53 random bits.
pub fn unit(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// What a UAV needs of the scenario to decide.
#[derive(Debug, Clone)]
pub struct UavParams {
    pub map: Rect,
    /// Where moves may go (the map; the target region after a navigation).
    pub area: Rect,
    pub sd: i32,
    pub seed: u64,
    pub strategy: Strategy,
    pub lambda_ta: f64,
    pub lambda_th: f64,
    pub lambda_tr: f64,
    pub alpha: f64,
    pub beta: f64,
    pub p_random: f64,
    offsets: Vec<(i32, i32)>,
    sectors: Vec<Option<Heading>>,
}

impl UavParams {
    pub fn from_scenario(s: &Scenario) -> Self {
        let offsets = window_offsets(s.sd);
        let sectors = offsets.iter().map(|&(dx, dy)| sector_of(dx, dy)).collect();
        UavParams {
            map: s.bounds(),
            area: s.bounds(),
            sd: s.sd,
            seed: s.seed,
            strategy: s.strategy,
            lambda_ta: s.lambda_ta,
            lambda_th: s.lambda_th,
            lambda_tr: s.lambda_tr,
            alpha: s.alpha,
            beta: s.beta,
            p_random: s.p_random,
            offsets,
            sectors,
        }
    }
}

/// Why a served window cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WindowError {
    #[error("window for step {got_step} / uav {got_uav} at {got_cell}, expected step {step} / uav {uav} at {cell}")]
    Mismatch { step: u32, uav: u16, cell: Cell, got_step: u32, got_uav: u16, got_cell: Cell },
    #[error("window has {got} cells, expected {expected}")]
    Size { got: usize, expected: usize },
}

/// The window laid over the full offset table. A window lists the cells of the offsets that
/// fall inside the map, in offset order, so where the whole disc lies inside the map (`full`)
/// offset `k` is window entry `k`, and elsewhere it is the count of inside offsets before `k`.
/// No table is built: deciding a step allocates nothing.
struct View<'a> {
    w: &'a Window,
    p: &'a UavParams,
    full: bool,
}

impl<'a> View<'a> {
    fn new(p: &'a UavParams, w: &'a Window) -> Result<Self, WindowError> {
        let c = w.center;
        let full = p.map.contains(c.offset(-p.sd, -p.sd)) && p.map.contains(c.offset(p.sd, p.sd));
        let n = if full { p.offsets.len() } else { p.offsets.iter().filter(|&&(dx, dy)| p.map.contains(c.offset(dx, dy))).count() };
        let lens = [w.tau.len(), w.eps.len(), w.sigma.len(), w.obstacle.len()];
        if let Some(&got) = lens.iter().find(|&&l| l != n) {
            return Err(WindowError::Size { got, expected: n });
        }
        Ok(View { w, p, full })
    }

    /// Whether offset `k` lies inside the map.
    fn inside(&self, k: usize) -> bool {
        let (dx, dy) = self.p.offsets[k];
        self.full || self.p.map.contains(self.w.center.offset(dx, dy))
    }

    /// The window entry of offset `k`, `None` where it falls outside the map.
    fn index(&self, k: usize) -> Option<usize> {
        match (self.full, self.inside(k)) {
            (true, _) => Some(k),
            (false, false) => None,
            (false, true) => Some((0..k).filter(|&j| self.inside(j)).count()),
        }
    }

    fn entry(&self, dx: i32, dy: i32) -> Option<usize> {
        let r = self.p.sd;
        if dx * dx + dy * dy > r * r {
            return None;
        }
        // Position of (dx, dy) in the offset table: binary search on (dy, dx) order.
        let k = self.p.offsets.binary_search_by(|&(ox, oy)| (oy, ox).cmp(&(dy, dx))).ok()?;
        self.index(k)
    }

    fn accessible(&self, h: Heading) -> bool {
        let (dx, dy) = h.delta();
        self.entry(dx, dy).is_some_and(|i| !self.w.obstacle[i]) && self.p.area.contains(self.w.center.offset(dx, dy))
    }

    /// Mean of tau, eps, sigma over the sensed cells of sector `h`.
    fn sector_means(&self, h: Heading) -> (f64, f64, f64) {
        let (mut t, mut e, mut s, mut n) = (0.0, 0.0, 0.0, 0u32);
        // `i`: the window entry of offset `k`, counted along (see `View`)
        let mut i = 0;
        for (k, sec) in self.p.sectors.iter().enumerate() {
            if !self.inside(k) {
                continue;
            }
            if *sec == Some(h) {
                t += self.w.tau[i];
                e += self.w.eps[i];
                s += self.w.sigma[i];
                n += 1;
            }
            i += 1;
        }
        if n == 0 {
            return (0.0, 0.0, 0.0);
        }
        let n = n as f64;
        (t / n, e / n, s / n)
    }
}

/// Which orientations of a served window are accessible (in the map and the area, not an
/// obstacle).
pub struct Accessible<'a>(View<'a>);

impl<'a> Accessible<'a> {
    pub fn new(p: &'a UavParams, w: &'a Window) -> Result<Self, WindowError> {
        View::new(p, w).map(Accessible)
    }
    pub fn accessible(&self, h: Heading) -> bool {
        self.0.accessible(h)
    }
}

/// Eq. (9) numerator for one orientation: `max(b_j, 1e-9)^alpha * eta_ijk^beta`.
pub fn info_weight(p: &UavParams, means: (f64, f64, f64), eta: f64) -> f64 {
    let b = p.lambda_ta * means.0 + p.lambda_th * means.1 + p.lambda_tr * means.2;
    b.max(1e-9).powf(p.alpha) * eta.powf(p.beta)
}

/// Decide step `step` for a UAV in `state`, from the window it was served (`S(t-1)` around
/// `state.cell`). `route` is the exhaustive baseline's route (ignored by the pheromone
/// strategy).
pub fn decide(p: &UavParams, route: Option<&Route>, w: &Window, state: UavState, step: u32) -> Result<Move, WindowError> {
    if w.step != step || w.uav != state.uav || w.center != state.cell {
        return Err(WindowError::Mismatch { step, uav: state.uav, cell: state.cell, got_step: w.step, got_uav: w.uav, got_cell: w.center });
    }
    let view = View::new(p, w)?;
    let here = state.cell;
    let done =
        |to: Cell, heading: Heading, mode: Mode, route: u32| Move { step, uav: state.uav, from: here, to, heading, mode, route, nav: None };

    if let (Strategy::Exhaustive, Some(r)) = (p.strategy, route) {
        let (next, idx) = r.next_move(here, state.heading, state.route);
        return Ok(match next {
            Some(h) => done(here.step(h), h, Mode::Sweep, idx),
            None => done(here, state.heading, Mode::Stay, idx),
        });
    }

    // the accessible forward orientations, in FORWARD's order (on the stack)
    let mut ahead = [(Heading::N, 0); FORWARD.len()];
    let mut len = 0;
    for &t in &FORWARD {
        let h = state.heading.turn(t);
        if view.accessible(h) {
            ahead[len] = (h, t);
            len += 1;
        }
    }
    let forward = &ahead[..len];
    if forward.is_empty() {
        return Ok(match ESCAPE.iter().map(|&t| state.heading.turn(t)).find(|&h| view.accessible(h)) {
            Some(h) => done(here.step(h), h, Mode::Escape, state.route),
            None => done(here, state.heading, Mode::Stay, state.route),
        });
    }

    // Target seeking: the nearest wanted target (ties: lowest id), then the accessible
    // orientation whose cell is nearest it (ties: orientation order).
    if let Some(target) = w.targets.iter().min_by_key(|t| (here.dist2(t.cell), t.id)) {
        let (h, _) = *forward.iter().min_by_key(|(h, _)| here.step(*h).dist2(target.cell)).expect("non-empty");
        return Ok(done(here.step(h), h, Mode::Target, state.route));
    }

    let mut rng = step_rng(p.seed, state.uav, step);
    if unit(&mut rng) < p.p_random {
        // Random subgroup: physical costs only, P proportional to eta^beta.
        let mut weights = [0.0; FORWARD.len()];
        for (w, &(h, t)) in weights.iter_mut().zip(forward) {
            *w = eta(h, t).powf(p.beta);
        }
        let weights = &weights[..len];
        let total: f64 = weights.iter().sum();
        let u = unit(&mut rng) * total;
        let mut acc = 0.0;
        let mut pick = forward[forward.len() - 1].0;
        for (&(h, _), wgt) in forward.iter().zip(weights) {
            acc += wgt;
            if u < acc {
                pick = h;
                break;
            }
        }
        return Ok(done(here.step(pick), pick, Mode::Random, state.route));
    }

    // Information subgroup: the largest Eq. (9) numerator (ties: orientation order).
    let mut best = forward[0].0;
    let mut best_w = f64::NEG_INFINITY;
    for &(h, t) in forward {
        let wgt = info_weight(p, view.sector_means(h), eta(h, t));
        if wgt > best_w {
            best_w = wgt;
            best = h;
        }
    }
    Ok(done(here.step(best), best, Mode::Info, state.route))
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::SensedTarget;

    #[test]
    fn eta_table() {
        assert_eq!(eta(Heading::N, 0), 1.4 / 4.0);
        assert_eq!(eta(Heading::NE, 0), 1.0 / 4.0);
        assert_eq!(eta(Heading::NW, 1), 5.0 / 24.0);
        assert_eq!(eta(Heading::W, 2), 1.4 / 6.0);
        assert_eq!(eta(Heading::E, -2), 1.4 / 6.0);
        assert_eq!(eta(Heading::S, 4), 0.0);
        assert_eq!(eta(Heading::N, 1), 1.4 * 5.0 / 24.0);
    }

    #[test]
    fn sectors_split_at_22_5_degrees() {
        assert_eq!(sector_of(1, 0), Some(Heading::E));
        assert_eq!(sector_of(2, 1), Some(Heading::NE)); // 26.6 deg
        assert_eq!(sector_of(3, 1), Some(Heading::E)); // 18.4 deg
        assert_eq!(sector_of(0, 3), Some(Heading::N));
        assert_eq!(sector_of(-1, -1), Some(Heading::SW));
        assert_eq!(sector_of(3, -1), Some(Heading::E)); // -18.4 deg
        assert_eq!(sector_of(2, -1), Some(Heading::SE)); // -26.6 deg
        assert_eq!(sector_of(0, 0), None);
        // every cell of radius 4 is in exactly one sector; the 8 sectors are symmetric
        let mut count = [0; 8];
        for (dx, dy) in window_offsets(4) {
            if let Some(h) = sector_of(dx, dy) {
                count[h as usize] += 1;
            }
        }
        assert_eq!(count.iter().sum::<i32>(), 48);
        assert!(count.iter().all(|&c| c == 6), "{count:?}");
    }

    #[test]
    fn rng_depends_on_seed_uav_and_step_only() {
        let a = unit(&mut step_rng(1, 2, 3));
        assert_eq!(a, unit(&mut step_rng(1, 2, 3)));
        assert_ne!(a, unit(&mut step_rng(1, 2, 4)));
        assert_ne!(a, unit(&mut step_rng(1, 3, 3)));
        assert_ne!(a, unit(&mut step_rng(2, 2, 3)));
        assert!((0.0..1.0).contains(&a));
    }

    fn scenario() -> Scenario {
        let mut s = msgs::scenario::paper_50();
        s.obstacles.clear();
        s
    }

    /// A window at `c` over a uniform field, with obstacles at `blocked`.
    fn window(p: &UavParams, c: Cell, blocked: &[Cell], field: impl Fn(Cell) -> (f64, f64, f64)) -> Window {
        let mut w = Window {
            step: 1,
            uav: 0,
            center: c,
            tau: vec![],
            eps: vec![],
            sigma: vec![],
            obstacle: vec![],
            targets: vec![],
            nav: vec![],
            peers: vec![],
        };
        for &(dx, dy) in &p.offsets {
            let q = c.offset(dx, dy);
            if p.map.contains(q) {
                let (t, e, s) = field(q);
                w.tau.push(t);
                w.eps.push(e);
                w.sigma.push(s);
                w.obstacle.push(blocked.contains(&q));
            }
        }
        w
    }

    fn state(c: Cell, h: Heading) -> UavState {
        UavState { uav: 0, cell: c, heading: h, route: 0, nav: None }
    }

    #[test]
    fn the_view_finds_every_offset_where_a_table_would() {
        let p = UavParams::from_scenario(&scenario());
        let (w0, h0) = (p.map.x0 + p.map.w - 1, p.map.y0 + p.map.h - 1);
        // interior, edges, corners and one cell in from them: full and partial discs
        for c in [
            Cell::new(20, 20),
            Cell::new(0, 0),
            Cell::new(1, 2),
            Cell::new(w0, 10),
            Cell::new(10, h0),
            Cell::new(w0, h0),
            Cell::new(3, h0 - 1),
        ] {
            let w = window(&p, c, &[], |q| (q.x as f64, q.y as f64, 1.0));
            let view = View::new(&p, &w).unwrap();
            // the table a window implies: entry n for the n-th offset inside the map
            let mut n = 0;
            for (k, &(dx, dy)) in p.offsets.iter().enumerate() {
                let want = p.map.contains(c.offset(dx, dy)).then(|| {
                    n += 1;
                    n - 1
                });
                assert_eq!(view.index(k), want, "offset {k} ({dx}, {dy}) at {c}");
                assert_eq!(view.entry(dx, dy), want);
                if let Some(i) = want {
                    assert_eq!((w.tau[i], w.eps[i]), ((c.x + dx) as f64, (c.y + dy) as f64));
                }
            }
            assert_eq!(n, w.tau.len());
        }
    }

    #[test]
    fn info_prefers_straight_on_a_uniform_field() {
        let mut s = scenario();
        s.p_random = 0.0;
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 20);
        let w = window(&p, c, &[], |_| (0.0, 0.0, 2.0));
        let m = decide(&p, None, &w, state(c, Heading::N), 1).unwrap();
        assert_eq!((m.to, m.heading, m.mode), (Cell::new(20, 21), Heading::N, Mode::Info));
    }

    #[test]
    fn info_follows_target_pheromone() {
        let mut s = scenario();
        s.p_random = 0.0;
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 20);
        // strong target pheromone to the west: left 90 wins despite its cost
        let w = window(&p, c, &[], |q| (if q.x < 20 && q.y == 20 { 5.0 } else { 0.0 }, 0.0, 2.0));
        let m = decide(&p, None, &w, state(c, Heading::N), 1).unwrap();
        assert_eq!(m.heading, Heading::W);
        assert_eq!(m.mode, Mode::Info);
    }

    #[test]
    fn target_seeking_takes_the_nearest_wanted_target() {
        let s = scenario();
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 20);
        let mut w = window(&p, c, &[], |_| (0.0, 0.0, 2.0));
        w.targets = vec![SensedTarget { id: 3, cell: Cell::new(23, 20) }, SensedTarget { id: 1, cell: Cell::new(17, 23) }];
        let m = decide(&p, None, &w, state(c, Heading::N), 1).unwrap();
        // (23,20) is at distance 3, (17,23) at 4.24: go east-ish; among N, NW, NE, W, E the
        // nearest to (23,20) is E.
        assert_eq!((m.heading, m.mode), (Heading::E, Mode::Target));
    }

    #[test]
    fn escape_and_stay() {
        let s = scenario();
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 20);
        let fwd: Vec<Cell> = FORWARD.iter().map(|&t| c.step(Heading::N.turn(t))).collect();
        let w = window(&p, c, &fwd, |_| (0.0, 0.0, 2.0));
        let m = decide(&p, None, &w, state(c, Heading::N), 1).unwrap();
        assert_eq!((m.heading, m.mode), (Heading::SW, Mode::Escape)); // back-left 135
        let all: Vec<Cell> = Heading::ALL.iter().map(|&h| c.step(h)).collect();
        let w = window(&p, c, &all, |_| (0.0, 0.0, 2.0));
        let m = decide(&p, None, &w, state(c, Heading::N), 1).unwrap();
        assert_eq!((m.to, m.heading, m.mode), (c, Heading::N, Mode::Stay));
    }

    #[test]
    fn map_edge_is_not_accessible() {
        let mut s = scenario();
        s.p_random = 0.0;
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 49);
        let w = window(&p, c, &[], |_| (0.0, 0.0, 2.0));
        let m = decide(&p, None, &w, state(c, Heading::N), 1).unwrap();
        // N, NW, NE leave the map: W and E remain, W first in tie order
        assert_eq!(m.heading, Heading::W);
    }

    #[test]
    fn random_subgroup_frequencies_follow_eta() {
        let mut s = scenario();
        s.p_random = 1.0;
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 20);
        let w0 = window(&p, c, &[], |_| (0.0, 0.0, 2.0));
        let mut counts = std::collections::HashMap::new();
        let n = 20_000;
        for step in 1..=n {
            let mut w = w0.clone();
            w.step = step;
            let m = decide(&p, None, &w, state(c, Heading::N), step).unwrap();
            assert_eq!(m.mode, Mode::Random);
            *counts.entry(m.heading).or_insert(0u32) += 1;
        }
        let total: f64 = FORWARD.iter().map(|&t| eta(Heading::N.turn(t), t)).sum();
        for &t in &FORWARD {
            let h = Heading::N.turn(t);
            let expect = eta(h, t) / total;
            let got = counts[&h] as f64 / n as f64;
            assert!((got - expect).abs() < 0.015, "{h}: {got} vs {expect}");
        }
    }

    #[test]
    fn a_mismatched_window_is_refused() {
        let s = scenario();
        let p = UavParams::from_scenario(&s);
        let c = Cell::new(20, 20);
        let w = window(&p, c, &[], |_| (0.0, 0.0, 2.0));
        assert!(decide(&p, None, &w, state(c, Heading::N), 2).is_err());
        let mut short = w.clone();
        short.tau.pop();
        assert!(matches!(decide(&p, None, &short, state(c, Heading::N), 1), Err(WindowError::Size { .. })));
    }
}
