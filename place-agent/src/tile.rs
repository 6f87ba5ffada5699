//! The state of one place agent: a tile of the map plus a halo, and the step of
//! MODEL-NOTES applied to it (marks, Eqs. 1-8, coverage). Pure: no IPC, no clock.
//!
//! Layout. `own` is the tile's rectangle; `band` is `own` grown by the halo radius
//! `R` (the largest window served: `SD`, or the leader's), and `ext` is `band` grown by one
//! more (all clipped to the map). The fields, the known-obstacle flags and the target records
//! are held over `ext`. `own` cells are authoritative. The rest of `ext` holds copies that the
//! neighbours send in [`Strip`]s: of `S(t-1)` before step `t`, with their moves of step `t`
//! (one exchange per step).
//!
//! [`TileModel::step`] advances `band`, not only `own`, because step `t+1`'s windows read
//! `S(t)` up to `R` beyond `own` (only the part they read: [`TileModel::needed`]). That needs
//! `S(t-1)` one ring further out, over `ext`, which is why the strips reach `R + 1` into the
//! neighbour.
//! The band's copy of `S(t)` is the neighbours' own `S(t)` bit for bit, by construction:
//! - the same per-cell functions run over the same inputs;
//! - the marks, deposits and visits come from the same moves;
//! - the next exchange overwrites it with the authoritative values anyway.
//!
//! Events, coverage and found targets count own cells only.
//!
//! Invariant: given every move that [`TileModel::wants`] (its `from` within SD of `ext`,
//! its `to` in `ext`, or its `to` within D0 of `band`), and the neighbours' strips of
//! `S(t-1)` over `ext`, [`TileModel::step`] produces the same bits over `band` as the whole
//! map in one tile does.

use crate::field::{deposit, nav_warmup, path_update_with, Diffuser, Diffusion, PathParams, PathScratch};
use msgs::layout::{CellSink, StripHead, StripSource};
use msgs::{
    window_offsets, Cell, CellFields, Event, Move, Peer, Rect, Scenario, SensedTarget, Strip, TargetRecord, TileCheckpoint, TileId, Tiling,
    UavState, Window,
};

/// What one step of a tile produced.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    pub events: Vec<Event>,
    pub covered_free: u32,
    pub found: u32,
}

/// Parameters a tile needs, taken from the scenario.
#[derive(Debug, Clone)]
pub struct TileParams {
    pub map: Rect,
    pub sd: i32,
    /// The halo radius: the largest window served (`sd`, or the leader's when navigating).
    pub halo: i32,
    pub period: u32,
    pub tau: Diffusion,
    pub eps: Diffusion,
    pub path: PathParams,
    pub nav: Option<NavTileParams>,
}

/// What a tile needs of the navigation (Section 5).
#[derive(Debug, Clone)]
pub struct NavTileParams {
    /// The guiding field's evaporation, diffusion and deposit.
    pub field: Diffusion,
    /// The target region, whose free cells emit the guiding field.
    pub region: Rect,
    /// The leader's window radius.
    pub leader_window: i32,
    /// r: the followers' communication radius.
    pub comm_r: f64,
    /// The largest distance a UAV moves in a step.
    pub max_speed: f64,
    /// `nav_field = "free"`: the guiding field lives among free cells only.
    pub free_cells: bool,
    /// `nav_sight = "line"`: a follower's peers are those in its line of sight.
    pub line_of_sight: bool,
    /// `nav_follow = "field"`: every navigating UAV's window carries the guiding field.
    pub followers_read_field: bool,
}

impl NavTileParams {
    /// How far (cells) outside the tile a follower's cell may be and still be a peer of a
    /// UAV in the tile: positions within `r` of each other, each within half a diagonal of
    /// its cell's point, are cells within `r + sqrt 2`.
    pub fn reach(&self) -> i32 {
        (self.comm_r + std::f64::consts::SQRT_2).ceil() as i32
    }
}

impl TileParams {
    pub fn from_scenario(s: &Scenario) -> Self {
        TileParams {
            map: s.bounds(),
            sd: s.sd,
            period: s.period,
            tau: Diffusion { e: s.e_tau, g: s.g_tau, d: s.d_tau },
            eps: Diffusion { e: s.e_eps, g: s.g_eps, d: s.d_eps },
            path: PathParams { sigma0: s.sigma0, sigma_min: s.sigma_min, d0: s.d0, q: s.q, recovery: s.path_recovery },
            halo: s.halo(),
            nav: s.navigates().then(|| NavTileParams {
                field: Diffusion { e: s.nav_e, g: s.nav_g, d: s.nav_d },
                region: s.region(),
                leader_window: s.leader_window(),
                comm_r: s.comm_r,
                max_speed: s.max_speed(),
                free_cells: s.nav_field() == msgs::scenario::NavField::Free,
                line_of_sight: s.nav_sight() == msgs::scenario::NavSight::Line,
                followers_read_field: s.nav_follow() == msgs::scenario::NavFollow::Field,
            }),
        }
    }

    /// The most cells (Chebyshev) one move covers.
    pub fn hop(&self) -> i32 {
        self.nav.as_ref().map_or(1, |n| n.max_speed.ceil() as i32)
    }

    /// How far (Chebyshev) outside a tile a move's `from` may lie and still matter to it
    /// ([`TileModel::wants`]): within SD of `ext` (`R + 1` out), or one move from `ext`, or
    /// one move from D0 of `band` (`R` out); a navigating follower also within reach of its
    /// peers. Tiles must be at least this wide, so that every such move is reported to the
    /// tile itself or to one of its 8 neighbours.
    pub fn move_margin(&self) -> i32 {
        let r = self.halo;
        let hop = self.hop();
        let detect = (r + 1 + self.sd).max(r + 1 + hop).max(r + self.path.d0.floor() as i32 + hop);
        match &self.nav {
            Some(n) => detect.max(n.reach() + hop + 1),
            None => detect,
        }
    }
}

/// The index range of each row of `part` in an array laid out over `layout` (row-major;
/// `part` must lie inside `layout`).
fn rows(layout: &Rect, part: &Rect) -> impl Iterator<Item = std::ops::Range<usize>> {
    let (layout, part) = (*layout, *part);
    (part.y0..part.y0 + part.h).filter(move |_| part.w > 0).map(move |y| {
        let i = layout.index(Cell::new(part.x0, y));
        i..i + part.w as usize
    })
}

/// One tile's state `S(t)`.
#[derive(Debug, Clone)]
pub struct TileModel {
    pub id: TileId,
    p: TileParams,
    own: Rect,
    /// `own` grown by the halo radius: the cells a step advances (see the module docs).
    band: Rect,
    /// `band` grown by one: every cell held; the diffusion into `band` reads all of them.
    ext: Rect,
    tau: Vec<f64>,
    eps: Vec<f64>,
    sigma: Vec<f64>,
    known: Vec<bool>,
    obstacle: Vec<bool>,
    /// Index into `targets` of the target on each `ext` cell.
    target_at: Vec<Option<u16>>,
    /// Records of every target in `ext`, by target id order.
    targets: Vec<TargetRecord>,
    covered: Vec<bool>,
    /// Covered free own cells.
    covered_free: u32,
    /// The guiding field over `ext` (navigation; empty otherwise) and its sources.
    nav: Vec<f64>,
    nav_source: Vec<bool>,
    diffuse_nav: Option<Diffuser>,
    pre_nav: Vec<f64>,
    /// Navigating followers within reach of the tile at `S(t)`, by UAV id.
    peers: Vec<Peer>,
    offsets: Vec<(i32, i32)>,
    diffuse_tau: Diffuser,
    diffuse_eps: Diffuser,
    /// The deposits of the step (`pre_j` of Eq. 1), kept to avoid allocation per step.
    pre_tau: Vec<f64>,
    pre_eps: Vec<f64>,
    /// The UAVs' cells of the step and the sums of Eq. (7) (`path_update_with`).
    uav_cells: Vec<Cell>,
    path_scratch: PathScratch,
    /// The events' vector of a step whose report went out (`give_back_events`), for the
    /// next step's.
    spare_events: Vec<Event>,
}

impl TileModel {
    /// The tile `id` of `tiling` at step 0 (when navigating, this computes the warm-up of
    /// the guiding field; see [`TileModel::with_warmup`]).
    pub fn new(s: &Scenario, tiling: &Tiling, id: TileId) -> TileModel {
        let warm = s.navigates().then(|| warmup(s));
        TileModel::with_warmup(s, tiling, id, warm.as_deref())
    }

    /// The tile `id` at step 0, given the whole map's guiding field after the warm-up
    /// ([`warmup`], needed when navigating).
    pub fn with_warmup(s: &Scenario, tiling: &Tiling, id: TileId, warm: Option<&[f64]>) -> TileModel {
        let p = TileParams::from_scenario(s);
        let map = p.map;
        let own = tiling.rect(id);
        let band = own.grow_clipped(p.halo, &map);
        let ext = own.grow_clipped(p.halo + 1, &map);
        let mask = s.obstacle_mask();
        let obstacle: Vec<bool> = ext.cells().map(|c| mask[map.index(c)]).collect();
        let mut target_at = vec![None; ext.area()];
        let mut targets = Vec::new();
        for (i, c) in s.target_cells().into_iter().enumerate() {
            if ext.contains(c) {
                target_at[ext.index(c)] = Some(targets.len() as u16);
                targets.push(TargetRecord::new(i as u16, c));
            }
        }
        let (nav, nav_source, diffuse_nav) = match (&p.nav, warm) {
            (Some(n), Some(warm)) => {
                assert_eq!(warm.len(), map.area(), "the warm-up covers the whole map");
                let field: Vec<f64> = ext.cells().map(|c| warm[map.index(c)]).collect();
                let src: Vec<bool> = ext.cells().map(|c| n.region.contains(c) && !mask[map.index(c)]).collect();
                let diffuser = if n.free_cells {
                    Diffuser::free_cells(&map, &ext, &band, n.field, &|c: Cell| mask[map.index(c)])
                } else {
                    Diffuser::new(&map, &ext, &band, n.field)
                };
                (field, src, Some(diffuser))
            }
            (Some(_), None) => panic!("a navigating tile needs the warm-up of the guiding field"),
            _ => (Vec::new(), Vec::new(), None),
        };
        let nav_len = |a: usize| if p.nav.is_some() { a } else { 0 };
        let mut tile = TileModel {
            id,
            own,
            band,
            ext,
            tau: vec![0.0; ext.area()],
            eps: vec![0.0; ext.area()],
            sigma: vec![p.path.sigma0; ext.area()],
            known: vec![false; ext.area()],
            obstacle,
            target_at,
            targets,
            covered: vec![false; own.area()],
            covered_free: 0,
            offsets: window_offsets(p.sd),
            pre_tau: vec![0.0; ext.area()],
            pre_eps: vec![0.0; ext.area()],
            diffuse_tau: Diffuser::new(&map, &ext, &band, p.tau),
            diffuse_eps: Diffuser::new(&map, &ext, &band, p.eps),
            pre_nav: vec![0.0; nav_len(ext.area())],
            nav,
            nav_source,
            diffuse_nav,
            peers: Vec::new(),
            uav_cells: Vec::new(),
            path_scratch: PathScratch::default(),
            spare_events: Vec::new(),
            p,
        };
        if tile.p.nav.is_some() {
            let starts: Vec<UavState> = start_states(s);
            tile.peers = starts.iter().filter_map(|u| tile.peer_of(u.uav, u.cell, u.nav.as_ref())).collect();
        }
        tile
    }

    /// `Some` if UAV `uav` (in `cell`, with continuous state `nav`) is a navigating
    /// follower within reach of this tile.
    fn peer_of(&self, uav: u16, cell: Cell, nav: Option<&msgs::Nav>) -> Option<Peer> {
        let n = self.p.nav.as_ref()?;
        let nav = nav?;
        let reach = n.reach() as i64;
        (uav != 0 && self.own.dist2_to(cell) <= reach * reach).then_some(Peer { uav, pos: nav.pos, vel: nav.vel })
    }

    /// The events of a [`StepOutcome`] that is done with, for a later step to reuse.
    pub fn give_back_events(&mut self, events: Vec<Event>) {
        if events.capacity() > self.spare_events.capacity() {
            self.spare_events = events;
        }
    }

    pub fn own(&self) -> Rect {
        self.own
    }

    /// The cells from which one move can reach `own`: `own` grown by [`TileParams::hop`],
    /// clipped to the map. A UAV whose cell lies here may ask this tile for its window
    /// after its next move.
    pub fn approach(&self) -> Rect {
        self.own.grow_clipped(self.p.hop(), &self.p.map)
    }

    pub fn params(&self) -> &TileParams {
        &self.p
    }

    fn target_on(&self, c: Cell) -> Option<usize> {
        if self.ext.contains(c) {
            self.target_at[self.ext.index(c)].map(usize::from)
        } else {
            None
        }
    }

    /// Whether a move matters to this tile: it senses a cell of `ext` (whose `k(j, t)` the
    /// diffusion into `band` reads), visits a cell of `ext`, or lowers the path pheromone of
    /// a cell of `band` (Eq. 7).
    pub fn wants(&self, m: &Move) -> bool {
        let sd = self.p.sd as i64;
        let d0 = self.p.path.d0;
        self.ext.dist2_to(m.from) <= sd * sd
            || self.ext.contains(m.to)
            || (self.band.dist2_to(m.to) as f64) <= d0 * d0
            || self.peer_of(m.uav, m.to, m.nav.as_ref()).is_some()
    }

    /// The sensor window of UAV `state` (in an own cell), from `S(t-1)`: radius `sd`, or
    /// the leader's window with the guiding field while it leads; a navigating follower
    /// also gets its peers within `comm_r` (Eq. 17).
    pub fn window(&self, step: u32, state: &UavState) -> Window {
        let mut w = msgs::empty_window();
        self.window_into(step, state, &mut w);
        w
    }

    /// [`TileModel::window`] into `w`, reusing its vectors (a place agent serves every
    /// window from one buffer: no allocation once it has grown).
    pub fn window_into(&self, step: u32, state: &UavState, w: &mut Window) {
        let (uav, center) = (state.uav, state.cell);
        debug_assert!(self.own.contains(center));
        let leading = self.p.nav.is_some() && state.leading();
        let leader_offsets;
        let offsets = if leading {
            leader_offsets = window_offsets(self.p.nav.as_ref().map_or(self.p.sd, |n| n.leader_window));
            &leader_offsets
        } else {
            &self.offsets
        };
        (w.step, w.uav, w.center) = (step, uav, center);
        for v in [&mut w.tau, &mut w.eps, &mut w.sigma, &mut w.nav] {
            v.clear();
        }
        w.obstacle.clear();
        w.targets.clear();
        w.peers.clear();
        if let (Some(np), Some(me), false) = (&self.p.nav, &state.nav, leading) {
            let r2 = np.comm_r * np.comm_r;
            // in line of sight: the segment meets no obstacle cell (both ends lie within
            // `reach` of `own`, so every cell it meets lies in `ext`)
            let blocked = |c: Cell| self.ext.contains(c) && self.obstacle[self.ext.index(c)];
            w.peers.extend(
                self.peers
                    .iter()
                    .filter(|p| p.uav != uav && (p.pos - me.pos).length_squared() < r2)
                    .filter(|p| !np.line_of_sight || msgs::sight::segment_clear(me.pos, p.pos, &blocked))
                    .copied(),
            );
        }
        let with_field = leading || self.p.nav.as_ref().is_some_and(|n| n.followers_read_field) && state.nav.is_some_and(|n| !n.arrived);
        for &(dx, dy) in offsets {
            let c = center.offset(dx, dy);
            if !self.p.map.contains(c) {
                continue;
            }
            let i = self.ext.index(c);
            w.tau.push(self.tau[i]);
            w.eps.push(self.eps[i]);
            w.sigma.push(self.sigma[i]);
            w.obstacle.push(self.obstacle[i]);
            if with_field {
                w.nav.push(self.nav[i]);
            }
            if let Some(t) = self.target_at[i] {
                let rec = &self.targets[t as usize];
                if rec.wanted() {
                    w.targets.push(SensedTarget { id: rec.id, cell: c });
                }
            }
        }
        w.targets.sort_by_key(|t| t.id);
    }

    /// Step `t` of MODEL-NOTES, stages 3-5, for this tile. `moves` must hold every move of
    /// step `t` that [`TileModel::wants`] (more is harmless), in UAV id order.
    pub fn step(&mut self, t: u32, moves: &[Move]) -> StepOutcome {
        debug_assert!(moves.windows(2).all(|w| w[0].uav < w[1].uav), "moves must be in UAV id order");
        let sd2 = (self.p.sd * self.p.sd) as i64;
        let mut events = std::mem::take(&mut self.spare_events);
        events.clear();

        // 3. Mark, in UAV id order: obstacles sensed from p(t-1), then the visit at p(t).
        for m in moves {
            for &(dx, dy) in &self.offsets {
                let c = m.from.offset(dx, dy);
                if !self.ext.contains(c) {
                    continue;
                }
                debug_assert!((dx * dx + dy * dy) as i64 <= sd2);
                let i = self.ext.index(c);
                let mine = self.own.contains(c);
                if mine {
                    let k = self.own.index(c);
                    if !self.covered[k] {
                        self.covered[k] = true;
                        self.covered_free += u32::from(!self.obstacle[i]);
                    }
                }
                if self.obstacle[i] && !self.known[i] {
                    self.known[i] = true;
                    if mine {
                        events.push(Event::ObstacleMarked { uav: m.uav, cell: c });
                    }
                }
            }
            if self.ext.contains(m.to) {
                if let Some(ti) = self.target_on(m.to) {
                    let mine = self.own.contains(m.to);
                    let rec = &mut self.targets[ti];
                    if rec.found.is_none() {
                        rec.found = Some(t);
                        if mine {
                            events.push(Event::TargetFound { target: rec.id, uav: m.uav });
                        }
                    } else if let Some(s) = rec.signal {
                        if mine {
                            events.push(Event::TargetRevisited { target: rec.id, uav: m.uav, response: t - s });
                        }
                    }
                    rec.last_visit = t;
                    rec.signal = None;
                }
            }
            if m.nav.is_some_and(|n| n.arrived) && self.own.contains(m.to) {
                events.push(Event::LeaderArrived { uav: m.uav });
            }
        }
        for rec in &mut self.targets {
            if self.ext.contains(rec.cell) && rec.found.is_some() && rec.signal.is_none() && t - rec.last_visit >= self.p.period {
                rec.signal = Some(t);
                if self.own.contains(rec.cell) {
                    events.push(Event::RevisitSignal { target: rec.id });
                }
            }
        }

        // 4. Fields from S(t-1): deposit, then diffuse into the cells of `band` that are read
        // before the next exchange overwrites the halo (see `TileModel::needed`).
        let ext = self.ext;
        let need = self.needed(moves);
        // the diffusion into `need` reads the deposits one ring further out
        let pre = need.grow_clipped(1, &ext);
        for i in rows(&ext, &pre).flatten() {
            let signal = self.target_at[i].is_some_and(|ti| self.targets[ti as usize].signal.is_some());
            self.pre_tau[i] = deposit(self.tau[i], signal, self.p.tau.d);
            self.pre_eps[i] = deposit(self.eps[i], self.known[i], self.p.eps.d);
        }
        // S(t-1) of `pre` now lives in the deposits, so the diffusion writes S(t) straight
        // into the fields
        self.diffuse_tau.apply_part_into(&self.pre_tau, &mut self.tau, &ext, &need);
        self.diffuse_eps.apply_part_into(&self.pre_eps, &mut self.eps, &ext, &need);
        if let (Some(np), Some(diffuse)) = (&self.p.nav, &mut self.diffuse_nav) {
            for i in rows(&ext, &pre).flatten() {
                self.pre_nav[i] = deposit(self.nav[i], self.nav_source[i], np.field.d);
            }
            diffuse.apply_part_into(&self.pre_nav, &mut self.nav, &ext, &need);
            let mut peers = std::mem::take(&mut self.peers);
            peers.clear();
            peers.extend(moves.iter().filter_map(|m| self.peer_of(m.uav, m.to, m.nav.as_ref())));
            self.peers = peers;
        }
        self.uav_cells.clear();
        self.uav_cells.extend(moves.iter().map(|m| m.to));
        path_update_with(&ext, &need, &mut self.sigma, &self.uav_cells, &self.p.path, &mut self.path_scratch);

        // 5. Coverage (kept incrementally above) and targets found.
        let own = self.own;
        let found = self.targets.iter().filter(|r| own.contains(r.cell) && r.found.is_some()).count() as u32;
        StepOutcome { events, covered_free: self.covered_free, found }
    }

    /// The cells whose fields step `t` must compute, given its moves: `own`, and the part
    /// of `band` within the halo radius of a UAV that ends the step in `own` (the windows
    /// served before the next exchange, the only readers of the band). The rest of the band
    /// keeps older values that nothing reads: the next exchange overwrites all of
    /// `ext \ own` with the neighbours' own cells before the step after reads it. Every
    /// computed cell gets the same bits as when the whole band is computed.
    pub fn needed(&self, moves: &[Move]) -> Rect {
        let (own, band) = (self.own, self.band);
        moves
            .iter()
            .filter(|m| own.contains(m.to))
            .fold(own, |need, m| need.hull(&Rect::new(m.to.x, m.to.y, 1, 1).grow_clipped(self.p.halo, &band)))
    }

    /// The strip of own cells that neighbour `to` (with rectangle `to_rect`) holds: those
    /// within `R + 1` of it.
    pub fn strip_for(&self, to: TileId, to_rect: &Rect) -> Strip {
        let mut s = empty_strip();
        self.strip_into(to, to_rect, &mut s);
        s
    }

    /// [`TileModel::strip_for`] into `s`, reusing its vectors.
    pub fn strip_into(&self, to: TileId, to_rect: &Rect, s: &mut Strip) {
        let rect = self.strip_head(to, to_rect).rect;
        s.to = to;
        s.rect = rect;
        self.gather_fields(&rect, [&mut s.tau, &mut s.eps, &mut s.sigma, &mut s.nav], &mut s.known);
        s.targets.clear();
        s.targets.extend(self.targets_in(rect).copied());
    }

    /// The head of the strip for neighbour `to` (with rectangle `to_rect`): its cells are
    /// those within `R + 1` of it; an empty strip carries no guiding field (as
    /// `gather_fields` leaves it).
    fn strip_head(&self, to: TileId, to_rect: &Rect) -> StripHead {
        let rect = msgs::bounds::strip_rect(&self.own, to_rect, self.p.halo + 1, &self.p.map);
        let nav = self.p.nav.is_some() && rect.area() > 0;
        StripHead { to, rect, nav, targets: self.targets_in(rect).count() }
    }

    /// The target records whose cell lies in `rect`.
    fn targets_in(&self, rect: Rect) -> impl Iterator<Item = &TargetRecord> {
        self.targets.iter().filter(move |r| rect.contains(r.cell))
    }

    /// The fields (tau, eps, sigma, and the guiding field when navigating, else nothing) and
    /// the known-obstacle flags of the cells of `part`, row-major, into reused vectors.
    fn gather_fields(&self, part: &Rect, [tau, eps, sigma, nav]: [&mut Vec<f64>; 4], known: &mut Vec<bool>) {
        gather(&self.ext, part, &self.tau, tau);
        gather(&self.ext, part, &self.eps, eps);
        gather(&self.ext, part, &self.sigma, sigma);
        gather(&self.ext, part, &self.known, known);
        nav.clear();
        if self.p.nav.is_some() {
            gather(&self.ext, part, &self.nav, nav);
        }
    }

    /// Every neighbour's strip of the current state into `strips` (one per neighbour, in
    /// `neighbours` order), reusing their vectors.
    pub fn strips_into(&self, tiling: &Tiling, neighbours: &[TileId], strips: &mut Vec<Strip>) {
        strips.resize_with(neighbours.len(), empty_strip);
        for (&n, s) in neighbours.iter().zip(strips.iter_mut()) {
            self.strip_into(n, &tiling.rect(n), s);
        }
    }

    /// The heads of every neighbour's strip of the current state (one per neighbour, in
    /// `neighbours` order) into `heads`: with [`TileModel::strips`], what an exchange is
    /// written from, the cells read where they lie.
    pub fn strip_heads_into(&self, tiling: &Tiling, neighbours: &[TileId], heads: &mut Vec<StripHead>) {
        heads.clear();
        heads.extend(neighbours.iter().map(|&n| self.strip_head(n, &tiling.rect(n))));
    }

    /// The strips of `heads` (from [`TileModel::strip_heads_into`]), read from this tile's
    /// fields as an exchange is written: the same bytes as the strips of
    /// [`TileModel::strips_into`] (the reference the tests hold it to), without the copy
    /// into them.
    pub fn strips<'a>(&'a self, heads: &'a [StripHead]) -> StripsOf<'a> {
        StripsOf { model: self, heads }
    }

    /// Take a neighbour's strip into the halo. Returns false (and changes nothing) if the
    /// strip does not fit this tile's halo.
    pub fn apply_strip(&mut self, s: &Strip) -> bool {
        let lens = [s.tau.len(), s.eps.len(), s.sigma.len(), s.known.len(), s.nav.len()];
        self.apply_rows(s.rect, s.targets.iter().copied(), lens, |k, row| {
            let w = row.tau.len();
            row.tau.copy_from_slice(&s.tau[k..k + w]);
            row.eps.copy_from_slice(&s.eps[k..k + w]);
            row.sigma.copy_from_slice(&s.sigma[k..k + w]);
            row.known.copy_from_slice(&s.known[k..k + w]);
            if let Some(nav) = row.nav {
                nav.copy_from_slice(&s.nav[k..k + w]);
            }
        })
    }

    /// [`Self::apply_strip`] straight from a received message's bytes.
    pub fn apply_strip_ref(&mut self, s: &msgs::layout::StripRef) -> bool {
        let lens = [s.tau.len(), s.eps.len(), s.sigma.len(), s.known.len(), s.nav.len()];
        self.apply_rows(s.rect, s.targets.iter(), lens, |k, row| {
            s.tau.copy_to(k, row.tau);
            s.eps.copy_to(k, row.eps);
            s.sigma.copy_to(k, row.sigma);
            s.known.copy_to(k, row.known);
            if let Some(nav) = row.nav {
                s.nav.copy_to(k, nav);
            }
        })
    }

    /// The body of both `apply_strip`s: `lens` are the lengths of tau, eps, sigma, known and
    /// nav; `row(k, dst)` copies the strip's cells `k..k + w` (one row of its rectangle, `w`
    /// its width) into the halo's row `dst` (nav `None` without navigation).
    fn apply_rows(
        &mut self,
        rect: Rect,
        targets: impl Iterator<Item = TargetRecord> + Clone,
        lens: [usize; 5],
        row: impl Fn(usize, HaloRow<'_>),
    ) -> bool {
        let n = rect.area();
        let fits = rect.w >= 0
            && rect.h >= 0
            && (n == 0
                || (self.ext.contains(Cell::new(rect.x0, rect.y0))
                    && self.ext.contains(Cell::new(rect.x0 + rect.w - 1, rect.y0 + rect.h - 1))))
            && lens[..4].iter().all(|&l| l == n)
            && lens[4] == if self.p.nav.is_some() { n } else { 0 }
            && targets.clone().all(|r| rect.contains(r.cell) && self.target_on(r.cell).is_some_and(|ti| self.targets[ti].id == r.id));
        if !fits {
            return false;
        }
        if n > 0 {
            let w = rect.w as usize;
            for (r, y) in (rect.y0..rect.y0 + rect.h).enumerate() {
                let i = self.ext.index(Cell::new(rect.x0, y));
                let nav = (lens[4] > 0).then(|| &mut self.nav[i..i + w]);
                row(
                    r * w,
                    HaloRow {
                        tau: &mut self.tau[i..i + w],
                        eps: &mut self.eps[i..i + w],
                        sigma: &mut self.sigma[i..i + w],
                        known: &mut self.known[i..i + w],
                        nav,
                    },
                );
            }
        }
        for r in targets {
            let ti = self.target_on(r.cell).expect("checked above");
            self.targets[ti] = r;
        }
        true
    }

    /// The own cells' fields in row-major order.
    pub fn fields(&self) -> Vec<CellFields> {
        let mut out = Vec::new();
        self.fields_into(&mut out);
        out
    }

    /// [`TileModel::fields`] into `out`, reusing it.
    pub fn fields_into(&self, out: &mut Vec<CellFields>) {
        out.clear();
        out.extend(self.own.cells().map(|c| {
            let i = self.ext.index(c);
            CellFields { tau: self.tau[i], eps: self.eps[i], sigma: self.sigma[i], nav: self.nav.get(i).copied().unwrap_or(0.0) }
        }));
    }

    /// The own cells' state after step `step` (everything a replacement needs besides the
    /// halo, which the neighbours send again).
    pub fn checkpoint(&self, step: u32, expected: Vec<msgs::UavState>) -> TileCheckpoint {
        let mut cp = TileCheckpoint::default();
        self.checkpoint_into(step, expected, &mut cp);
        cp
    }

    /// [`TileModel::checkpoint`] into `cp`, reusing its vectors.
    pub fn checkpoint_into(&self, step: u32, expected: impl IntoIterator<Item = msgs::UavState>, cp: &mut TileCheckpoint) {
        cp.step = step;
        cp.tile = self.id;
        self.gather_fields(&self.own, [&mut cp.tau, &mut cp.eps, &mut cp.sigma, &mut cp.nav], &mut cp.known);
        cp.covered.clone_from(&self.covered);
        cp.targets.clear();
        cp.targets.extend(self.own_targets().copied());
        cp.peers.clone_from(&self.peers);
        cp.expected.clear();
        cp.expected.extend(expected);
    }

    /// Take a checkpoint of this tile back. Returns false (and changes nothing) if it does
    /// not fit.
    pub fn restore(&mut self, cp: &TileCheckpoint) -> bool {
        let n = self.own.area();
        let fits = cp.tile == self.id
            && [cp.tau.len(), cp.eps.len(), cp.sigma.len(), cp.known.len(), cp.covered.len()].iter().all(|&l| l == n)
            && cp.nav.len() == if self.p.nav.is_some() { n } else { 0 }
            && cp.targets.iter().all(|r| self.own.contains(r.cell) && self.target_on(r.cell).is_some_and(|ti| self.targets[ti].id == r.id));
        if !fits {
            return false;
        }
        for (k, c) in self.own.cells().enumerate() {
            let i = self.ext.index(c);
            self.tau[i] = cp.tau[k];
            self.eps[i] = cp.eps[k];
            self.sigma[i] = cp.sigma[k];
            self.known[i] = cp.known[k];
            if !cp.nav.is_empty() {
                self.nav[i] = cp.nav[k];
            }
        }
        self.peers.clone_from(&cp.peers);
        self.covered.clone_from(&cp.covered);
        self.covered_free =
            self.own.cells().enumerate().filter(|&(k, c)| self.covered[k] && !self.obstacle[self.ext.index(c)]).count() as u32;
        for r in &cp.targets {
            let ti = self.target_on(r.cell).expect("checked above");
            self.targets[ti] = *r;
        }
        true
    }

    /// Records of the targets on own cells.
    pub fn own_targets(&self) -> impl Iterator<Item = &TargetRecord> {
        self.targets.iter().filter(|r| self.own.contains(r.cell))
    }
}

/// One row of a strip's rectangle in the halo's fields, as [`TileModel::apply_strip`] fills it.
struct HaloRow<'a> {
    tau: &'a mut [f64],
    eps: &'a mut [f64],
    sigma: &'a mut [f64],
    known: &'a mut [bool],
    nav: Option<&'a mut [f64]>,
}

pub use msgs::start_states_of as start_states;

/// The values of the cells of `part` (row-major) out of `src`, laid out over `layout`, into
/// `dst` (cleared first, its allocation kept).
fn gather<T: Copy>(layout: &Rect, part: &Rect, src: &[T], dst: &mut Vec<T>) {
    dst.clear();
    for y in part.y0..part.y0 + part.h {
        let i = layout.index(Cell::new(part.x0, y));
        dst.extend_from_slice(&src[i..i + part.w as usize]);
    }
}

/// A tile's strips for its neighbours, read from its fields where they lie
/// ([`TileModel::strips`]).
pub struct StripsOf<'a> {
    model: &'a TileModel,
    heads: &'a [StripHead],
}

impl StripSource for StripsOf<'_> {
    fn count(&self) -> usize {
        self.heads.len()
    }
    fn head(&self, i: usize) -> StripHead {
        self.heads[i]
    }
    fn cells(&self, i: usize, out: &mut CellSink<'_, '_>) {
        let (m, h) = (self.model, &self.heads[i]);
        let nav: &[f64] = if h.nav { &m.nav } else { &[] };
        // the layout's order: tau, eps, sigma, the guiding field if any, the flags
        for plane in [&m.tau[..], &m.eps, &m.sigma].into_iter().chain(h.nav.then_some(nav)) {
            rows(&m.ext, &h.rect).for_each(|r| out.f64s(&plane[r]));
        }
        rows(&m.ext, &h.rect).for_each(|r| out.flags(&m.known[r]));
    }
    fn targets(&self, i: usize, f: &mut dyn FnMut(&TargetRecord)) {
        self.model.targets_in(self.heads[i].rect).for_each(f);
    }
}

/// A strip with nothing in it, to be filled by [`TileModel::strip_into`].
pub fn empty_strip() -> Strip {
    Strip {
        to: TileId::new(0, 0),
        rect: Rect::new(0, 0, 0, 0),
        tau: vec![],
        eps: vec![],
        sigma: vec![],
        known: vec![],
        targets: vec![],
        nav: vec![],
    }
}

/// The whole map's guiding field after the scenario's warm-up (see [`nav_warmup`]).
pub fn warmup(s: &Scenario) -> Vec<f64> {
    let map = s.bounds();
    let region = s.region();
    let mask = s.obstacle_mask();
    let sources: Vec<bool> = map.cells().map(|c| region.contains(c) && !mask[map.index(c)]).collect();
    let free = (s.nav_field() == msgs::scenario::NavField::Free).then_some(&mask[..]);
    nav_warmup(&map, &sources, free, Diffusion { e: s.nav_e, g: s.nav_g, d: s.nav_d }, s.nav_warmup)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nav_scenario() -> Scenario {
        let mut s = msgs::scenario::nav_100();
        s.nav_warmup = 20; // the test is about windows, not the warm-up
        s
    }

    #[test]
    fn a_follower_is_served_its_peers_within_r() {
        let s = nav_scenario();
        let tile = TileModel::new(&s, &Tiling::single(100, 100), TileId::new(0, 0));
        let starts = start_states(&s);
        // follower 1 at (6, 8): followers 2 (8, 8) and 5 (6, 10) at 2, 6 (8, 10) at 2.83;
        // 3 (10, 8) at exactly r = 4 is out (Eq. 17 is strict), the leader is never a peer
        let w = tile.window(1, &starts[1]);
        assert_eq!(w.peers.iter().map(|p| p.uav).collect::<Vec<_>>(), vec![2, 5, 6]);
        assert_eq!(w.tau.len(), window_offsets(s.sd).len());
        assert!(w.nav.is_empty());
    }

    #[test]
    fn the_leader_gets_its_wider_window_with_the_guiding_field() {
        let s = nav_scenario();
        let tile = TileModel::new(&s, &Tiling::single(100, 100), TileId::new(0, 0));
        let leader = start_states(&s)[0];
        assert!(leader.leading());
        let w = tile.window(1, &leader);
        let n = window_offsets(s.leader_window()).len();
        assert_eq!((w.tau.len(), w.nav.len(), w.peers.len()), (n, n, 0));
        // the field grows toward the region (north-east of the leader at (14, 14))
        let at = |dx: i32, dy: i32| w.nav[window_offsets(s.leader_window()).iter().position(|&o| o == (dx, dy)).unwrap()];
        assert!(at(0, 0) >= 0.0);
        // an arrived leader is served a detection window
        let mut arrived = leader;
        arrived.nav.as_mut().unwrap().arrived = true;
        assert_eq!(tile.window(1, &arrived).tau.len(), window_offsets(s.sd).len());
    }

    /// A tile some steps into a run, with fields, known obstacles and targets in its strips.
    fn busy_tile() -> (Scenario, Tiling, TileModel) {
        let s = msgs::scenario::paper_50();
        let tiling = Tiling::even(50, 50, 2, 2, 1).unwrap();
        let id = TileId::new(0, 0);
        let mut tile = TileModel::new(&s, &tiling, id);
        for t in 1..=6 {
            // a UAV by the obstacle area on the tile's east edge ([21, 26) x [12, 21)) senses it
            let from = Cell::new(19 + t as i32 % 4, 13 + t as i32);
            tile.step(t, &[Move { step: t, ..move_to(1, from, from.offset(1, 0)) }]);
        }
        (s, tiling, tile)
    }

    /// The tile's strips for `neighbours` as the bytes of a neighbour exchange.
    fn exchange_of(tile: &TileModel, tiling: &Tiling, neighbours: &[TileId]) -> Vec<u8> {
        let mut strips = vec![empty_strip(); 2];
        tile.strips_into(tiling, neighbours, &mut strips);
        assert_eq!(strips.len(), neighbours.len());
        let stamp = msgs::layout::Stamp { run: 7, epoch: 0, step: 7 };
        msgs::layout::exchange_bytes(stamp, msgs::Exchange::Step, tile.id, &[], &strips)
    }

    fn move_to(uav: u16, from: Cell, to: Cell) -> Move {
        Move { step: 1, uav, from, to, heading: msgs::Heading::E, mode: msgs::Mode::Info, route: 0, nav: None }
    }

    #[test]
    fn the_approach_holds_every_cell_one_move_from_own_and_no_other() {
        let s = msgs::scenario::paper_50();
        let tiling = Tiling::even(50, 50, 2, 2, 1).unwrap();
        for id in tiling.tiles() {
            let tile = TileModel::new(&s, &tiling, id);
            let (own, approach, map) = (tile.own(), tile.approach(), tile.p.map);
            for c in map.cells() {
                // a move without navigation goes to one of the 8 cells around (or stays)
                let reaches = (-1..=1).any(|dy| (-1..=1).any(|dx| own.contains(c.offset(dx, dy))));
                assert_eq!(approach.contains(c), reaches, "tile {id}, cell {c}");
            }
        }
        // navigating UAVs move farther: the approach grows with the largest move
        let nav = nav_scenario();
        let tiling = Tiling::even(100, 100, 2, 2, 1).unwrap();
        let tile = TileModel::new(&nav, &tiling, TileId::new(0, 0));
        let hop = nav.max_speed().ceil() as i32;
        assert!(hop > 1, "nav-100 moves more than a cell a step");
        assert_eq!(tile.approach(), tile.own().grow_clipped(hop, &tile.p.map));
        assert!(tile.approach().contains(Cell::new(tile.own().x0 + tile.own().w - 1 + hop, 0)));
    }

    #[test]
    fn a_step_computes_own_cells_and_the_windows_it_serves_next() {
        let s = msgs::scenario::paper_50();
        let tiling = Tiling::even(50, 50, 2, 2, 1).unwrap();
        let tile = TileModel::new(&s, &tiling, TileId::new(0, 0));
        let (own, band) = (tile.own, tile.band);
        // no UAV: the own cells only
        assert_eq!(tile.needed(&[]), own);
        // one that ends inside, by the east edge, and one that ends outside: only the window
        // of the first (it is served next) reaches into the band
        let inside = move_to(1, Cell::new(23, 10), Cell::new(24, 10));
        let outside = move_to(2, Cell::new(26, 30), Cell::new(27, 30));
        let need = tile.needed(&[inside, outside]);
        for &(dx, dy) in &window_offsets(s.sd) {
            let c = inside.to.offset(dx, dy);
            if tile.p.map.contains(c) {
                assert!(need.contains(c), "window cell {c} of the UAV served next is not computed");
            }
        }
        assert!(own.cells().all(|c| need.contains(c)));
        assert!(need.cells().all(|c| band.contains(c)));
        assert!(!need.contains(outside.to), "a UAV that leaves the tile is served by another");
        assert!(need.area() < band.area());
    }

    #[test]
    fn encoded_strips_decode_to_the_strips() {
        let (_, tiling, tile) = busy_tile();
        let neighbours = tiling.neighbours(tile.id);
        let bytes = exchange_of(&tile, &tiling, &neighbours);
        let wire = msgs::layout::ExchangeRef::parse(7, &bytes).unwrap();
        for &n in &neighbours {
            let want = tile.strip_for(n, &tiling.rect(n));
            assert!(want.tau.iter().any(|&v| v != 0.0) || want.eps.iter().any(|&v| v != 0.0), "the strip for {n} carries something");
            assert_eq!(wire.strips_for(n).map(|s| s.unwrap().to_strip()).collect::<Vec<_>>(), vec![want]);
        }
    }

    /// The exchange written from the fields where they lie has the bytes of the one written
    /// from gathered strips: with and without the guiding field, on an interior tile (eight
    /// neighbours) and on edge and corner tiles, with targets in the strips.
    #[test]
    fn strips_written_in_place_are_the_bytes_of_gathered_strips() {
        let stamp = msgs::layout::Stamp { run: 7, epoch: 2, step: 9 };
        let nav = nav_scenario();
        let nav_tiling = Tiling::even(100, 100, 3, 3, 1).unwrap();
        let (s, tiling, busy) = busy_tile();
        let mut cases = vec![(s, tiling, busy)];
        for id in [TileId::new(1, 1), TileId::new(0, 2)] {
            let mut t = TileModel::new(&nav, &nav_tiling, id);
            let c = nav_tiling.rect(id).cells().nth(40).unwrap();
            t.step(1, &[Move { step: 1, ..move_to(0, c, c.offset(1, 0)) }]);
            cases.push((nav.clone(), nav_tiling.clone(), t));
        }
        // every tile of swarm-200 on 8x8: targets lie in some strips
        let swarm = msgs::Scenario::preset("swarm-200").unwrap();
        let swarm_tiling = Tiling::even(200, 200, 8, 8, 1).unwrap();
        cases.extend(swarm_tiling.tiles().map(|id| (swarm.clone(), swarm_tiling.clone(), TileModel::new(&swarm, &swarm_tiling, id))));
        let mut heads = Vec::new();
        let mut carried = (0, 0);
        for (_, tiling, tile) in &cases {
            let neighbours = tiling.neighbours(tile.id);
            let mut strips = Vec::new();
            tile.strips_into(tiling, &neighbours, &mut strips);
            let moves = [move_to(3, Cell::new(1, 1), Cell::new(2, 1))];
            let want = msgs::layout::exchange_bytes(stamp, msgs::Exchange::Step, tile.id, &moves, &strips);
            tile.strip_heads_into(tiling, &neighbours, &mut heads);
            let src = tile.strips(&heads);
            let len = msgs::layout::exchange_len_from(msgs::layout::moves_len(&moves), &src);
            let mut got = vec![std::mem::MaybeUninit::new(0xAAu8); len];
            msgs::layout::write_exchange_from(&mut got, stamp, msgs::Exchange::Step, tile.id, &moves, &src);
            // SAFETY: initialised above (and every byte written since)
            let got: Vec<u8> = got.into_iter().map(|b| unsafe { b.assume_init() }).collect();
            assert_eq!(got, want, "tile {} ({} neighbours)", tile.id, neighbours.len());
            carried.0 += strips.iter().filter(|s| !s.nav.is_empty()).count();
            carried.1 += strips.iter().map(|s| s.targets.len()).sum::<usize>();
        }
        assert!(carried.0 > 0, "some strip carries the guiding field");
        assert!(carried.1 > 0, "some strip carries target records");
    }

    #[test]
    fn strips_read_in_place_go_into_the_halo_as_the_decoded_ones() {
        let (s, tiling, tile) = busy_tile();
        let neighbours = tiling.neighbours(tile.id);
        let bytes = exchange_of(&tile, &tiling, &neighbours);
        let wire = msgs::layout::ExchangeRef::parse(7, &bytes).unwrap();
        let mut refused = 0;
        for &n in &neighbours {
            let owned = tile.strip_for(n, &tiling.rect(n));
            let by_ref = wire.strips_for(n).next().expect("one strip").unwrap();
            let mut a = TileModel::new(&s, &tiling, n);
            let mut b = a.clone();
            assert!(a.apply_strip(&owned) && b.apply_strip_ref(&by_ref));
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "tile {n}");
            assert_ne!(format!("{a:?}"), format!("{:?}", TileModel::new(&s, &tiling, n)), "the strip for {n} changed its halo");
            // every cell of the strip's rectangle now holds the sender's values there
            assert!(owned.rect.area() > 0);
            for c in owned.rect.cells() {
                let (i, j) = (b.ext.index(c), tile.ext.index(c));
                assert_eq!(
                    (b.tau[i].to_bits(), b.eps[i].to_bits(), b.sigma[i].to_bits(), b.known[i]),
                    (tile.tau[j].to_bits(), tile.eps[j].to_bits(), tile.sigma[j].to_bits(), tile.known[j]),
                    "cell {c} of the strip for {n}"
                );
            }
            // on every tile of the map both take the strip, or both refuse it and change nothing
            for m in tiling.tiles() {
                let fresh = TileModel::new(&s, &tiling, m);
                let (mut c, mut d) = (fresh.clone(), fresh.clone());
                let took = c.apply_strip(&owned);
                assert_eq!(took, d.apply_strip_ref(&by_ref), "strip for {n} on tile {m}");
                assert_eq!(format!("{c:?}"), format!("{d:?}"));
                refused += usize::from(!took);
                if !took {
                    assert_eq!(format!("{d:?}"), format!("{fresh:?}"));
                }
            }
        }
        assert!(refused > 0, "some tile's halo is too far for some strip");
    }

    #[test]
    fn a_reused_window_equals_a_fresh_one() {
        let (s, _, tile) = busy_tile();
        let starts = start_states(&s);
        let inside: Vec<_> = starts.iter().filter(|u| tile.own().contains(u.cell)).collect();
        assert!(inside.len() >= 2, "two UAVs start in the tile");
        // one buffer, filled for one UAV and then for another: the second equals a fresh one
        let mut w = tile.window(3, inside[0]);
        w.targets.push(SensedTarget { id: 99, cell: Cell::new(0, 0) });
        w.peers.push(Peer { uav: 7, pos: msgs::DVec2::ZERO, vel: msgs::DVec2::ZERO });
        tile.window_into(4, inside[1], &mut w);
        assert_eq!(w, tile.window(4, inside[1]));
        // and the window read back from its wire bytes is the same again
        let bytes = msgs::layout::window_bytes(5, 2, &w);
        assert_eq!(msgs::layout::WindowRef::parse(5, &bytes).unwrap().to_window(), w);
    }

    #[test]
    fn a_reused_checkpoint_equals_a_fresh_one() {
        let (s, tiling, tile) = busy_tile();
        let expected = start_states(&s)[..2].to_vec();
        let fresh = tile.checkpoint(6, expected.clone());
        // a checkpoint of another tile and step, with longer vectors, reused
        let other = TileModel::new(&msgs::scenario::paper_100(), &Tiling::single(100, 100), TileId::new(0, 0));
        let mut reused = other.checkpoint(99, start_states(&msgs::scenario::paper_100()));
        tile.checkpoint_into(6, expected, &mut reused);
        assert_eq!(reused, fresh);
        let mut back = TileModel::new(&s, &tiling, tile.id);
        assert!(back.restore(&reused));
        assert_eq!(back.fields(), tile.fields());
    }

    #[test]
    fn the_move_margin_covers_the_band_and_its_ring() {
        // R + 1 + SD with R = SD = D0 = 4: 9 (docs/MODEL.md section 4)
        assert_eq!(TileParams::from_scenario(&msgs::scenario::paper_50()).move_margin(), 9);
        assert_eq!(TileParams::from_scenario(&msgs::scenario::swarm_200()).move_margin(), 9);
        // navigating: R = 6 (the leader's window), a move covers up to 3 cells: R + D0 + 3
        assert_eq!(TileParams::from_scenario(&msgs::scenario::nav_100()).move_margin(), 13);
    }

    #[test]
    fn only_the_region_emits_the_guiding_field() {
        let mut s = nav_scenario();
        s.nav_warmup = 3;
        let warm = warmup(&s);
        let map = s.bounds();
        let r = s.region();
        // after 3 steps the field reaches at most 3 Moore steps beyond the region
        let reach = r.grow_clipped(3, &map);
        for c in map.cells() {
            let v = warm[map.index(c)];
            if !reach.contains(c) {
                assert_eq!(v, 0.0, "{c} holds {v}");
            }
        }
        assert!(warm[map.index(s.region_centre())] > 0.0);
    }
}
