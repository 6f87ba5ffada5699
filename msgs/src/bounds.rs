//! Upper bounds on encoded message sizes, computed by encoding worst-case instances with the
//! real encoder. Senders size their shared-memory samples with these once, statically: a
//! fixed-size data segment keeps the connection bookkeeping small (a growing one multiplies
//! it by the number of possible reallocations).

use crate::grid::{Cell, Heading, Rect, TileId, Tiling};
use crate::wire::*;
use crate::{encode, window_offsets, Scenario};
use glam::DVec2;

const FAR: Cell = Cell { x: i32::MIN, y: i32::MIN };
const NAV: Nav = Nav { pos: DVec2::MAX, vel: DVec2::MAX, arrived: true };

fn worst_move() -> Move {
    Move { step: u32::MAX, uav: u16::MAX, from: FAR, to: FAR, heading: Heading::SE, mode: Mode::Transit, route: u32::MAX, nav: Some(NAV) }
}

fn worst_state() -> UavState {
    UavState { uav: u16::MAX, cell: FAR, heading: Heading::SE, route: u32::MAX, nav: Some(NAV) }
}

fn worst_peer() -> Peer {
    Peer { uav: u16::MAX, pos: DVec2::MAX, vel: DVec2::MAX }
}

fn worst_record() -> TargetRecord {
    TargetRecord { id: u16::MAX, cell: FAR, found: Some(u32::MAX), last_visit: u32::MAX, signal: Some(u32::MAX) }
}

fn len<T: serde::Serialize>(v: &T) -> usize {
    encode(u64::MAX, v).len()
}

/// The largest [`Window`] a place agent of scenario `s` serves.
pub fn window_for(s: &Scenario) -> usize {
    if s.navigates() {
        window_sized(s.halo(), s.targets.len(), s.n_uavs(), true)
    } else {
        window_sized(s.sd, s.targets.len(), 0, false)
    }
}

/// A [`Window`] of radius `sd` in a scenario with `targets` targets (detection).
pub fn window(sd: i32, targets: usize) -> usize {
    window_sized(sd, targets, 0, false)
}

fn window_sized(sd: i32, targets: usize, uavs: usize, nav: bool) -> usize {
    let n = window_offsets(sd).len();
    crate::layout::window_len(n, nav, targets.min(n), uavs)
}

/// Any [`UavRequest`].
pub fn uav_request() -> usize {
    let q = UavRequest::Query { step: u32::MAX, state: worst_state() };
    let m = worst_move();
    [UavRequest::Report(m), UavRequest::Advance(m), q].into_iter().map(|body| len(&Stamped { epoch: u32::MAX, body })).max().expect("three")
}

/// Any [`Beacon`].
pub fn beacon() -> usize {
    len(&Stamped { epoch: u32::MAX, body: Beacon { step: u32::MAX, nav: Some(NAV) } })
}

/// Any [`Control`] message.
pub fn control() -> usize {
    [
        Control::RunUntil(u32::MAX),
        Control::Shutdown,
        Control::Locate(u16::MAX),
        Control::Lost(u16::MAX),
        Control::Rollback { epoch: u32::MAX, step: u32::MAX },
    ]
    .iter()
    .map(len)
    .max()
    .expect("non-empty")
}

/// Any [`Hello`].
pub fn hello() -> usize {
    len(&Hello { role: Role::Place(TileId::new(u16::MAX, u16::MAX)), pid: u32::MAX, ready: true, token: u64::MAX })
}

/// The [`RunConfig`] `cfg` with any resume point (a restarted UAV's) or tile checkpoint;
/// `checkpoint_len` bounds the largest tile checkpoint (see [`step_report`]).
pub fn run_config(cfg: &RunConfig, checkpoint_len: usize) -> usize {
    let worst = RunConfig { resume: Some((u32::MAX, worst_state())), epoch: u32::MAX, ..cfg.clone() };
    len(&worst).max(len(cfg)) + checkpoint_len
}

/// A [`StepReport`] of tile `t`, fields included.
pub fn step_report(s: &Scenario, tiling: &Tiling, t: TileId) -> usize {
    let own = tiling.rect(t);
    let mask = s.obstacle_mask();
    let map = s.bounds();
    let obstacles = own.cells().filter(|c| mask[map.index(*c)]).count();
    let uavs = s.n_uavs();
    let mut events = vec![Event::ObstacleMarked { uav: u16::MAX, cell: FAR }; obstacles];
    events.extend(vec![Event::TargetRevisited { target: u16::MAX, uav: u16::MAX, response: u32::MAX }; uavs]);
    events.extend(vec![Event::RevisitSignal { target: u16::MAX }; s.targets.len()]);
    let n = own.area();
    let targets = s.target_cells().iter().filter(|c| own.contains(**c)).count();
    let nav = if s.navigates() { n } else { 0 };
    events.extend(vec![Event::LeaderArrived { uav: u16::MAX }; usize::from(s.navigates())]);
    let checkpoint = TileCheckpoint {
        step: u32::MAX,
        tile: TileId::new(u16::MAX, u16::MAX),
        tau: vec![0.0; n],
        eps: vec![0.0; n],
        sigma: vec![0.0; n],
        known: vec![true; n],
        covered: vec![true; n],
        targets: vec![worst_record(); targets],
        nav: vec![0.0; nav],
        peers: vec![worst_peer(); if s.navigates() { uavs } else { 0 }],
        expected: vec![worst_state(); uavs],
    };
    len(&ToOrchestrator::Step {
        epoch: u32::MAX,
        report: Box::new(StepReport {
            step: u32::MAX,
            tile: TileId::new(u16::MAX, u16::MAX),
            moves: vec![worst_move(); uavs],
            events,
            covered_free: u32::MAX,
            found: u32::MAX,
            fields: Some(vec![CellFields { tau: 0.0, eps: 0.0, sigma: 0.0, nav: 0.0 }; own.area()]),
            dropped: u32::MAX,
            messages: u64::MAX,
            wakeups: u64::MAX,
            healed: u32::MAX,
            checkpoint: Some(checkpoint),
        }),
    })
}

/// A tile's progress ([`crate::progress`]).
pub fn progress() -> usize {
    len(&u64::MAX)
}

/// The neighbour exchange tile `t` sends its neighbours ([`crate::layout`]): every UAV's
/// move (a [`Exchange::Step`] is the larger kind) and the strips within `R + 1` of each
/// neighbour.
pub fn neighbours(s: &Scenario, tiling: &Tiling, t: TileId) -> usize {
    let own = tiling.rect(t);
    let map = s.bounds();
    let strips: Vec<Strip> = tiling
        .neighbours(t)
        .into_iter()
        .map(|n| {
            let rect = strip_rect(&own, &tiling.rect(n), s.halo() + 1, &map);
            let k = rect.area();
            Strip {
                to: TileId::new(u16::MAX, u16::MAX),
                rect,
                tau: vec![0.0; k],
                eps: vec![0.0; k],
                sigma: vec![0.0; k],
                known: vec![true; k],
                targets: vec![worst_record(); s.target_cells().iter().filter(|c| rect.contains(**c)).count()],
                nav: vec![0.0; if s.navigates() { k } else { 0 }],
            }
        })
        .collect();
    crate::layout::exchange_len(crate::layout::moves_len(&vec![worst_move(); s.n_uavs()]), &strips)
}

/// The part of `own` a neighbour with rectangle `to` needs in its halo of radius `r`.
pub fn strip_rect(own: &Rect, to: &Rect, r: i32, map: &Rect) -> Rect {
    let need = to.grow_clipped(r, map);
    let x0 = need.x0.max(own.x0);
    let y0 = need.y0.max(own.y0);
    let x1 = (need.x0 + need.w).min(own.x0 + own.w);
    let y1 = (need.y0 + need.h).min(own.y0 + own.h);
    Rect::new(x0, y0, (x1 - x0).max(0), (y1 - y0).max(0))
}
