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
    if np.follow_field && !me.arrived && !region.area.contains(state.cell) && leader.is_none_or(|l| l.arrived) && state.uav != 0 {
        // after the arrival (or the leader's loss): up the guiding field into the region
        return climb_to_region(np, w, state, me, step);
    }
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

    /// The obstacle cells the window shows (cells beyond it are not known to be blocked).
    fn seen_obstacle<'a>(&'a self, w: &'a Window) -> impl Fn(Cell) -> bool + 'a {
        move |c| self.entry(c).is_some_and(|i| w.obstacle[i])
    }

    /// The sensed points within `radius` of `q` (its own cell excluded), with the leader's
    /// three concentrations (the guiding field added to the target pheromone). In line of
    /// sight (`nav_sight = "line"`): free cells whose segment from `q` meets no obstacle.
    fn points(&self, np: &NavParams, w: &Window, own: Cell, q: DVec2, radius: f64) -> Vec<Point> {
        let seen = self.seen_obstacle(w);
        let mut points = Vec::with_capacity(w.tau.len());
        for (dx, dy) in window_offsets(self.r) {
            let c = self.center.offset(dx, dy);
            let Some(i) = self.entry(c) else { continue };
            let qc = DVec2::new(c.x as f64, c.y as f64);
            if c == own || (qc - q).length() > radius {
                continue;
            }
            if np.line_of_sight && (w.obstacle[i] || !nav::segment_clear(q, qc, &seen)) {
                continue;
            }
            points.push(Point { q: qc, tau: w.nav[i] + w.tau[i], eps: w.eps[i], sigma: w.sigma[i] });
        }
        points
    }

    /// The concentrations at the UAV's own cell.
    fn here(&self, w: &Window, own: Cell) -> (f64, f64, f64) {
        let i = self.entry(own).expect("a UAV's own cell is in its window");
        (w.nav[i] + w.tau[i], w.eps[i], w.sigma[i])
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
    let points = g.points(np, w, state.cell, q, np.sensor_ld);
    let v = match np.leader {
        msgs::scenario::LeaderMode::Vector => nav::vector_velocity(&nav::sector_vectors(np, q, g.here(w, state.cell), &points), np.rho),
        msgs::scenario::LeaderMode::Scalar => nav::scalar_velocity(np, q, &points),
    };
    let d = nav::constrained(q, v, &blocked);
    Ok(moved(&state, step, &me, d, Mode::Leader, false, None))
}

/// Algorithm 3: a follower, by Eqs. (17)-(24). With `nav_follow = "field"`, a follower
/// whose window shows an obstacle cell on the straight segment to the leader climbs the
/// guiding field instead (Algorithm 3's input includes "the local pheromone map").
fn follow(np: &NavParams, w: &Window, state: UavState, me: Nav, step: u32, leader: &Nav) -> Result<Move, WindowError> {
    check(w, &state, step)?;
    let g = Grid::new(np, w, np.sd, np.follow_field)?;
    let v = if np.follow_field && !nav::segment_clear(me.pos, leader.pos, &g.seen_obstacle(w)) {
        climb(np, &g, w, state.cell, me.pos)
    } else {
        nav::follower_velocity(np, me.pos, me.vel, &w.peers, (leader.pos, leader.vel))
    };
    let d = nav::constrained(me.pos, v, &g.blocked(w));
    Ok(moved(&state, step, &me, d, Mode::Follower, false, None))
}

/// The leader's law (Eqs. 12-15, vector pheromones) over a follower's own window (radius
/// `sd`), at the speed `min(rho, v_max)`.
fn climb(np: &NavParams, g: &Grid, w: &Window, own: Cell, q: DVec2) -> DVec2 {
    let points = g.points(np, w, own, q, np.sd as f64);
    nav::vector_velocity(&nav::sector_vectors(np, q, g.here(w, own), &points), np.rho.min(np.v_max))
}

/// `nav_follow = "field"` after the arrival: a navigating UAV outside the region climbs the
/// guiding field (mode `transit`) until its cell is in the region, where it detects.
fn climb_to_region(np: &NavParams, w: &Window, state: UavState, me: Nav, step: u32) -> Result<Move, WindowError> {
    check(w, &state, step)?;
    let g = Grid::new(np, w, np.sd, true)?;
    let v = climb(np, &g, w, state.cell, me.pos);
    let d = nav::constrained(me.pos, v, &g.blocked(w));
    Ok(moved(&state, step, &me, d, Mode::Transit, false, None))
}
