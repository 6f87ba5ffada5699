//! The whole mission of one UAV at one step: detection (Section 4) or navigation
//! (Section 5) and the switch between them, as one pure function of the served window, the
//! UAV's state, the step and, for a follower, the leader's broadcast state.

use crate::decide::{decide, UavParams, WindowError, ESCAPE, FORWARD};
use crate::nav::{self, NavParams, Point};
use crate::route::Route;
use glam::DVec2;
use msgs::{cell_of, window_offsets, Cell, Mode, Move, Nav, Scenario, UavState, Window};

/// Everything a UAV needs of the scenario to act.
#[derive(Debug, Clone)]
pub struct Brain {
    /// Detection over the whole map (Section 4).
    pub detect: UavParams,
    /// Detection after the leader's arrival: moves stay inside the target region.
    pub region: Option<UavParams>,
    pub nav: Option<NavParams>,
}

impl Brain {
    pub fn from_scenario(s: &Scenario) -> Brain {
        let detect = UavParams::from_scenario(s);
        let (region, nav) = if s.navigates() {
            let mut r = detect.clone();
            r.area = s.region();
            (Some(r), Some(NavParams::from_scenario(s)))
        } else {
            (None, None)
        };
        Brain { detect, region, nav }
    }
}

/// Act at step `step` from the window of `S(t-1)`. `leader` is, for a navigating follower,
/// the leader's state after step `t-1` (`None` once it has stopped leading).
pub fn act(b: &Brain, route: Option<&Route>, w: &Window, state: UavState, step: u32, leader: Option<&Nav>) -> Result<Move, WindowError> {
    let (Some(np), Some(region)) = (&b.nav, &b.region) else {
        return decide(&b.detect, route, w, state, step);
    };
    let Some(me) = state.nav else {
        return detect_in_region(b, region, w, state, step);
    };
    if state.uav == 0 {
        if me.arrived {
            return detect_in_region(b, region, w, state, step);
        }
        return lead(np, w, state, me, step);
    }
    match leader {
        Some(l) if !l.arrived => follow(np, w, state, me, step, l),
        _ => detect_in_region(b, region, w, state, step),
    }
}

/// After the leader's arrival: Section 4 inside the region, or a transit into it.
fn detect_in_region(b: &Brain, region: &UavParams, w: &Window, state: UavState, step: u32) -> Result<Move, WindowError> {
    let mut st = state;
    st.nav = None;
    if region.area.contains(state.cell) {
        return decide(region, None, w, st, step);
    }
    // Transit: the accessible neighbour nearest the region (ties: forward orientations in
    // their order, then the escapes).
    check(w, &state, step)?;
    let view = crate::decide::Accessible::new(&b.detect, w)?;
    let here = state.cell;
    let best = FORWARD
        .iter()
        .chain(ESCAPE.iter())
        .map(|&t| state.heading.turn(t))
        .filter(|&h| view.accessible(h))
        .min_by_key(|&h| region.area.dist2_to(here.step(h)));
    Ok(match best {
        Some(h) => {
            Move { step, uav: state.uav, from: here, to: here.step(h), heading: h, mode: Mode::Transit, route: state.route, nav: None }
        }
        None => {
            Move { step, uav: state.uav, from: here, to: here, heading: state.heading, mode: Mode::Stay, route: state.route, nav: None }
        }
    })
}

/// The window of a navigating UAV laid out as a square: concentrations and which cells are
/// blocked (outside the map, an obstacle, or not in the window).
struct Grid {
    center: Cell,
    r: i32,
    side: usize,
    cells: Vec<Option<usize>>,
}

impl Grid {
    fn new(np: &NavParams, w: &Window, r: i32, with_nav: bool) -> Result<Grid, WindowError> {
        let side = (2 * r + 1) as usize;
        let mut cells = vec![None; side * side];
        let mut n = 0;
        for (dx, dy) in window_offsets(r) {
            if np.map.contains(w.center.offset(dx, dy)) {
                cells[(dy + r) as usize * side + (dx + r) as usize] = Some(n);
                n += 1;
            }
        }
        let mut lens = vec![w.tau.len(), w.eps.len(), w.sigma.len(), w.obstacle.len()];
        if with_nav {
            lens.push(w.nav.len());
        }
        if let Some(&bad) = lens.iter().find(|&&l| l != n) {
            return Err(WindowError::Size { got: bad, expected: n });
        }
        Ok(Grid { center: w.center, r, side, cells })
    }

    fn entry(&self, c: Cell) -> Option<usize> {
        let (dx, dy) = (c.x - self.center.x, c.y - self.center.y);
        if dx.abs() > self.r || dy.abs() > self.r {
            return None;
        }
        self.cells[(dy + self.r) as usize * self.side + (dx + self.r) as usize]
    }

    fn blocked<'a>(&'a self, w: &'a Window) -> impl Fn(Cell) -> bool + 'a {
        move |c| self.entry(c).is_none_or(|i| w.obstacle[i])
    }
}

fn check(w: &Window, state: &UavState, step: u32) -> Result<(), WindowError> {
    if w.step != step || w.uav != state.uav || w.center != state.cell {
        return Err(WindowError::Mismatch { step, uav: state.uav, cell: state.cell, got_step: w.step, got_uav: w.uav, got_cell: w.center });
    }
    Ok(())
}

fn moved(state: &UavState, step: u32, me: &Nav, d: DVec2, mode: Mode, arrived: bool, exact: Option<DVec2>) -> Move {
    let pos = exact.unwrap_or(me.pos + d);
    let heading = nav::sector(d).map(nav::heading_of).unwrap_or(state.heading);
    Move {
        step,
        uav: state.uav,
        from: state.cell,
        to: cell_of(pos),
        heading,
        mode,
        route: state.route,
        nav: Some(Nav { pos, vel: d, arrived }),
    }
}

/// Algorithm 2: the leader.
fn lead(np: &NavParams, w: &Window, state: UavState, me: Nav, step: u32) -> Result<Move, WindowError> {
    check(w, &state, step)?;
    let g = Grid::new(np, w, np.leader_window, true)?;
    let blocked = g.blocked(w);
    let q = me.pos;
    // 1-5: the centre within sensorLD: go there (at rho), arrive, stop leading.
    let to_centre = np.centre - q;
    if to_centre.length() <= np.sensor_ld {
        let dist = to_centre.length();
        let want = if dist <= np.rho { to_centre } else { to_centre * (np.rho / dist) };
        let d = nav::constrained(q, want, &blocked);
        let arrived = d == to_centre;
        return Ok(moved(&state, step, &me, d, Mode::Leader, arrived, arrived.then_some(np.centre)));
    }
    // 6-10: the eight sectors of the sensor disc.
    let here = g.entry(state.cell).expect("the leader's own cell is in its window");
    let value = |i: usize| (w.nav[i] + w.tau[i], w.eps[i], w.sigma[i]);
    let mut points = Vec::with_capacity(w.tau.len());
    for (dx, dy) in window_offsets(np.leader_window) {
        let c = w.center.offset(dx, dy);
        let Some(i) = g.entry(c) else { continue };
        let qc = DVec2::new(c.x as f64, c.y as f64);
        if c == state.cell || (qc - q).length() > np.sensor_ld {
            continue;
        }
        let (tau, eps, sigma) = value(i);
        points.push(Point { q: qc, tau, eps, sigma });
    }
    let v = match np.leader {
        msgs::scenario::LeaderMode::Vector => nav::vector_velocity(&nav::sector_vectors(np, q, value(here), &points), np.rho),
        msgs::scenario::LeaderMode::Scalar => nav::scalar_velocity(np, q, &points),
    };
    let d = nav::constrained(q, v, &blocked);
    Ok(moved(&state, step, &me, d, Mode::Leader, false, None))
}

/// Algorithm 3: a follower, by Eqs. (17)-(24).
fn follow(np: &NavParams, w: &Window, state: UavState, me: Nav, step: u32, leader: &Nav) -> Result<Move, WindowError> {
    check(w, &state, step)?;
    let g = Grid::new(np, w, np.sd, false)?;
    let v = nav::follower_velocity(np, me.pos, me.vel, &w.peers, (leader.pos, leader.vel));
    let d = nav::constrained(me.pos, v, &g.blocked(w));
    Ok(moved(&state, step, &me, d, Mode::Follower, false, None))
}
