//! The place agent's protocol state, without its ports: what a tile waits for in each phase,
//! and every transition that needs no IPC. `agent.rs` reads the ports, calls these, and sends
//! what they hand back (windows, moves, reports, `Located` answers); the unit tests below drive
//! them with no process at all.
//!
//! A held query's reply handle is the type parameter `R` (the iceoryx2 request in the process,
//! anything in the tests), so this module names no `msgs::ipc` type.

use crate::tile::{StepOutcome, TileModel};
use anyhow::{bail, Result};
use msgs::layout::StripRef;
use msgs::progress::Exchange;
use msgs::{Move, RunConfig, Strip, TileCheckpoint, TileId, UavState, Window, WireError};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use tracing::{debug, info, warn};

/// Where a tile is in its step [`Tile::step`]; what only one phase needs lives in its variant.
pub(super) enum Phase {
    /// Step `step` is served once the clock allows it: `served` are the UAVs whose windows went
    /// out, `reports` their moves reported so far. `report` is the step before's, sent as soon
    /// as this step's windows are (its UAVs wait for those; the orchestrator is `lookahead`
    /// steps behind).
    Serve { served: Served, reports: Reports, report: Option<PendingReport> },
    /// The moves of step `step` (`reports`, every expected UAV's) are published with the strips
    /// of `S(step-1)`; collecting the neighbours' `Step` messages.
    Exchange { reports: Reports },
    /// Rolled back to the end of step `step`: its strips of `S(step)` are published; collecting
    /// the neighbours' `Halo` messages.
    Halo,
    /// Past the last step (`report`: the last step's, about to go out), or a replacement
    /// waiting for its roll-back.
    Done { report: Option<PendingReport> },
}

/// The UAVs whose windows went out this step, as a sorted vector: unlike a `BTreeSet`, it
/// keeps its allocation from one step to the next (the tile hands it on).
#[derive(Debug, Default)]
pub(super) struct Served(Vec<u16>);

impl Served {
    pub(super) fn contains(&self, k: &u16) -> bool {
        self.0.binary_search(k).is_ok()
    }
    fn insert(&mut self, k: u16) {
        if let Err(i) = self.0.binary_search(&k) {
            self.0.insert(i, k);
        }
    }
    fn remove(&mut self, k: &u16) {
        if let Ok(i) = self.0.binary_search(k) {
            self.0.remove(i);
        }
    }
}

/// The moves reported this step, one per UAV, sorted by UAV: the order a `BTreeMap` by UAV
/// gave, in a vector that becomes the step report's moves and comes back for a later step
/// (no allocation per step).
#[derive(Debug, Default)]
pub(super) struct Reports(Vec<Move>);

impl Reports {
    fn at(&self, k: u16) -> Result<usize, usize> {
        self.0.binary_search_by_key(&k, |m| m.uav)
    }
    pub(super) fn len(&self) -> usize {
        self.0.len()
    }
    pub(super) fn contains_key(&self, k: &u16) -> bool {
        self.at(*k).is_ok()
    }
    pub(super) fn get(&self, k: &u16) -> Option<&Move> {
        self.at(*k).ok().map(|i| &self.0[i])
    }
    /// `m` as UAV `m.uav`'s move (in place of one it had).
    fn insert(&mut self, m: Move) {
        match self.at(m.uav) {
            Ok(i) => self.0[i] = m,
            Err(i) => self.0.insert(i, m),
        }
    }
    /// The moves in UAV order.
    pub(super) fn values(&self) -> std::slice::Iter<'_, Move> {
        self.0.iter()
    }
}

impl Phase {
    /// The moves reported so far (`Serve`), or all of the step (`Exchange`).
    pub(super) fn reports(&self) -> Option<&Reports> {
        match self {
            Phase::Serve { reports, .. } | Phase::Exchange { reports } => Some(reports),
            Phase::Halo | Phase::Done { .. } => None,
        }
    }

    pub(super) fn name(&self) -> &'static str {
        match self {
            Phase::Serve { .. } => "Serve",
            Phase::Exchange { .. } => "Exchange",
            Phase::Halo => "Halo",
            Phase::Done { .. } => "Done",
        }
    }
}

/// A step's report, waiting until the queries of the next step are answered.
pub(super) struct PendingReport {
    pub(super) step: u32,
    pub(super) moves: Vec<Move>,
    pub(super) out: StepOutcome,
}

/// What a neighbour sent for one exchange: its moves and the strips for this tile (none when
/// they went into the halo straight from the port).
pub(super) struct Received {
    pub(super) moves: Vec<Move>,
    pub(super) strips: Vec<Strip>,
}

/// Where a neighbour's message belongs: `(epoch, exchange, step, from)`.
pub(super) type InboxKey = (u32, Exchange, u32, TileId);

/// A UAV's query for the window of `step` at `state`, held until that step is served.
pub(super) struct Held<R> {
    pub(super) step: u32,
    pub(super) state: UavState,
    pub(super) reply: R,
}

/// The tile's own cells at the end of a step (the halo comes back from the neighbours on a
/// roll-back), and the UAVs it expects next.
pub(super) struct Snapshot {
    pub(super) step: u32,
    pub(super) cp: TileCheckpoint,
}

/// What to do with a message on a neighbour's port ([`Cursor::sort`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Sorted {
    /// Of an earlier epoch: dropped.
    Old,
    /// Of the exchange this tile is collecting: nothing reads the halo until it moves on, so
    /// its strips go in now, read in place.
    Collecting,
    /// Of a later exchange or epoch: kept in the inbox, strips decoded.
    Later,
    /// Of an exchange this tile is past, or from another sender than the port's: dropped.
    Stray,
}

/// Where a tile is, as far as its neighbours' messages are concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Cursor {
    pub(super) epoch: u32,
    pub(super) step: u32,
    /// The exchange of `step` this tile has published its own message of and now collects.
    pub(super) collecting: Option<Exchange>,
}

impl Cursor {
    /// A message `(epoch, exchange, step)` from `sender` on the port of neighbour `port`.
    pub(super) fn sort(&self, port: TileId, sender: TileId, epoch: u32, exchange: Exchange, step: u32) -> Sorted {
        if epoch < self.epoch {
            Sorted::Old
        } else if sender != port {
            Sorted::Stray
        } else if epoch == self.epoch && step == self.step && self.collecting == Some(exchange) {
            Sorted::Collecting
        } else if epoch > self.epoch || step >= self.step {
            Sorted::Later
        } else {
            Sorted::Stray
        }
    }
}

/// The protocol state of one tile.
pub(super) struct Tile<R> {
    pub(super) cfg: RunConfig,
    pub(super) id: TileId,
    pub(super) model: TileModel,
    pub(super) neighbours: Vec<TileId>,
    pub(super) step: u32,
    pub(super) phase: Phase,
    /// See [`msgs::Stamped`]: messages of another epoch are dropped.
    pub(super) epoch: u32,
    pub(super) run_until: u32,
    pub(super) shutdown: bool,
    /// UAVs whose cell at `expected_step() - 1` is in this tile, and that cell.
    pub(super) expected: BTreeMap<u16, UavState>,
    /// Queries for a later step, kept until that step is served.
    pub(super) early: Vec<Held<R>>,
    /// The neighbours' messages of this exchange and later ones (a neighbour is at most one
    /// exchange ahead; a roll-back's `Halo` may come before this tile has rolled back).
    pub(super) inbox: BTreeMap<InboxKey, Received>,
    /// The tile as it was at the end of each recent checkpoint step (and at its start step):
    /// what a roll-back returns to.
    pub(super) snapshots: VecDeque<Snapshot>,
    /// UAVs that died for good (`--no-respawn`).
    pub(super) lost: BTreeSet<u16>,
    /// Messages counted and dropped.
    pub(super) dropped: u32,
    /// Every window is built here before it is written into its response (no allocation
    /// once the vectors have grown).
    window: Window,
    /// The queries of the step being served (reused).
    held: Vec<Held<R>>,
    /// Vectors of moves handed back once used: a neighbour's exchange is decoded into one
    /// (`spare_moves`), so that reading exchanges allocates nothing.
    spare: Vec<Vec<Move>>,
    /// Strips handed back, and vectors of them: see [`Tile::keep_strips`].
    spare_strips: Vec<Strip>,
    spare_strip_vecs: Vec<Vec<Strip>>,
    /// The vector of the UAVs served, handed from one step to the next.
    spare_served: Vec<u16>,
    /// Reused by `update` and `take_halo`: the neighbours' messages of the exchange, the
    /// step's moves, and those the model needs.
    got: Vec<(TileId, Received)>,
    all: Vec<Move>,
    wanted: Vec<Move>,
}

impl<R> Tile<R> {
    /// Tile `id` at the start of the run, or, for a replacement, at the orchestrator's copy
    /// (`cfg.tile_resume`; the start itself when no copy was recorded yet), waiting in the
    /// epoch before `cfg.epoch` for the roll-back to it.
    pub(super) fn new(cfg: RunConfig, id: TileId) -> Result<Tile<R>> {
        let neighbours = cfg.tiling.neighbours(id);
        let mut model = TileModel::new(&cfg.scenario, &cfg.tiling, id);
        let own = model.own();
        let mut expected: BTreeMap<u16, UavState> =
            crate::tile::start_states(&cfg.scenario).into_iter().filter(|u| own.contains(u.cell)).map(|u| (u.uav, u)).collect();
        let mut start_step = 0;
        if let Some(cp) = &cfg.tile_resume {
            if !model.restore(cp) {
                bail!("tile {id}: the checkpoint of step {} does not fit this tile", cp.step);
            }
            expected = cp.expected.iter().map(|u| (u.uav, *u)).collect();
            start_step = cp.step;
            info!(step = cp.step, "restored from checkpoint");
        }
        let snapshots =
            VecDeque::from([Snapshot { step: start_step, cp: model.checkpoint(start_step, expected.values().copied().collect()) }]);
        // Only a replacement gets an epoch above 0 (the orchestrator's first epoch). One started
        // before the first checkpoint was recorded gets no copy, but it must still take part
        // in the roll-back to step 0: its neighbours wait for its `Halo(0)`.
        let resumed = cfg.tile_resume.is_some() || cfg.epoch > 0;
        Ok(Tile {
            id,
            model,
            neighbours,
            step: start_step + 1,
            // a replacement waits for the roll-back before it does anything
            phase: match resumed {
                true => Phase::Done { report: None },
                false => Phase::Serve { served: Served::default(), reports: Reports::default(), report: None },
            },
            epoch: if resumed { cfg.epoch.saturating_sub(1) } else { cfg.epoch },
            run_until: 0,
            shutdown: false,
            expected,
            early: Vec::new(),
            inbox: BTreeMap::new(),
            snapshots,
            lost: BTreeSet::new(),
            dropped: 0,
            window: msgs::empty_window(),
            held: Vec::new(),
            spare: Vec::new(),
            spare_strips: Vec::new(),
            spare_strip_vecs: Vec::new(),
            spare_served: Vec::new(),
            got: Vec::new(),
            all: Vec::new(),
            wanted: Vec::new(),
            cfg,
        })
    }

    pub(super) fn drop_msg(&mut self, what: &str, why: impl std::fmt::Display) {
        drop_msg(&mut self.dropped, what, why);
    }

    /// The step and the phase (without its data): the protocol moved on when these change.
    pub(super) fn at(&self) -> (u32, std::mem::Discriminant<Phase>) {
        (self.step, std::mem::discriminant(&self.phase))
    }

    /// The step `expected` is for: the one served next.
    pub(super) fn expected_step(&self) -> u32 {
        match self.phase {
            Phase::Halo => self.step + 1,
            _ => self.step,
        }
    }

    /// The move UAV `k` reported for the current step, if it did.
    pub(super) fn reported(&self, k: u16) -> Option<&Move> {
        self.phase.reports().and_then(|r| r.get(&k))
    }

    pub(super) fn cursor(&self) -> Cursor {
        let collecting = match self.phase {
            Phase::Exchange { .. } => Some(Exchange::Step),
            Phase::Halo => Some(Exchange::Halo),
            Phase::Serve { .. } | Phase::Done { .. } => None,
        };
        Cursor { epoch: self.epoch, step: self.step, collecting }
    }

    /// Keep UAV `m.uav`'s report of the current step, if it is one this tile waits for
    /// (otherwise it is counted and dropped).
    pub(super) fn take_report(&mut self, m: Move) -> bool {
        let cell = self.expected.get(&m.uav).map(|u| u.cell);
        if let Phase::Serve { served, reports, .. } = &mut self.phase {
            if m.step == self.step && served.contains(&m.uav) && !reports.contains_key(&m.uav) && cell == Some(m.from) {
                reports.insert(m);
                return true;
            }
        }
        let why = format!("uav {} step {} from {} (tile at step {}, {})", m.uav, m.step, m.from, self.step, self.phase.name());
        self.drop_msg("report", why);
        false
    }

    /// `Advance(m)`: the report `m`, and with it the query of the next step at `m.to`.
    pub(super) fn take_advance(&mut self, m: Move, reply: R) {
        if self.take_report(m) {
            self.early.push(Held { step: m.step + 1, state: m.state_after(), reply });
        }
    }

    /// Whether the orchestrator's clock allows the current step.
    pub(super) fn clock_allows(&self) -> bool {
        self.step <= self.run_until
    }

    /// `Serve`: take the report of the step before out, to be sent once this step's windows
    /// are.
    pub(super) fn take_pending_report(&mut self) -> Option<PendingReport> {
        match &mut self.phase {
            Phase::Serve { report, .. } | Phase::Done { report } => report.take(),
            Phase::Exchange { .. } | Phase::Halo => None,
        }
    }

    /// `Serve`: answer (through `answer`, in the order they came) the held queries for the
    /// current step that fit; keep those for later steps, drop the others.
    pub(super) fn serve_queries(&mut self, mut answer: impl FnMut(&UavState, &Window, R) -> Result<()>) -> Result<()> {
        let t = self.step;
        let Phase::Serve { served, reports, .. } = &mut self.phase else { return Ok(()) };
        // the queries swap between two vectors: both keep their allocations
        std::mem::swap(&mut self.early, &mut self.held);
        for Held { step, state, reply } in self.held.drain(..) {
            if step > t {
                self.early.push(Held { step, state, reply });
                continue;
            }
            // A UAV may ask again for a window it was served but did not report on: it was
            // restarted, and the window (of S(t-1), unchanged until every report is in) is
            // the same.
            let fits = step == t && self.expected.get(&state.uav) == Some(&state) && !reports.contains_key(&state.uav);
            if !fits {
                drop_msg(&mut self.dropped, "query", format!("uav {} step {} at {} (tile at step {t})", state.uav, step, state.cell));
                continue;
            }
            self.model.window_into(t, &state, &mut self.window);
            answer(&state, &self.window, reply)?;
            served.insert(state.uav);
        }
        Ok(())
    }

    /// `Serve`: once every expected UAV has reported, on to `Exchange`, whose reports are the
    /// moves to publish ([`Phase::reports`]); whether it moved on.
    pub(super) fn finish_serving(&mut self) -> bool {
        let Phase::Serve { reports, served, .. } = &mut self.phase else { return false };
        if reports.len() < self.expected.len() {
            return false;
        }
        let reports = std::mem::take(reports);
        self.spare_served = std::mem::take(&mut served.0);
        self.phase = Phase::Exchange { reports };
        true
    }

    /// An empty vector for the moves of a neighbour's exchange (one handed back, if any).
    pub(super) fn spare_moves(&mut self) -> Vec<Move> {
        self.spare.pop().unwrap_or_default()
    }

    /// Hand back the vector of moves of a message that was used or dropped.
    pub(super) fn give_back(&mut self, mut moves: Vec<Move>) {
        // as many as there can be messages in the inbox and in flight
        if self.spare.len() < 4 * self.neighbours.len() + 4 {
            moves.clear();
            self.spare.push(moves);
        }
    }

    /// The strips of a message kept in the inbox, copied into strips and a vector handed
    /// back (if any): a neighbour one exchange ahead costs no allocation. The first strip
    /// that does not parse drops them all.
    pub(super) fn keep_strips<'a>(
        &mut self,
        strips: impl Iterator<Item = Result<StripRef<'a>, WireError>>,
    ) -> Result<Vec<Strip>, WireError> {
        let mut kept = self.spare_strip_vecs.pop().unwrap_or_default();
        for s in strips {
            match s {
                Ok(s) => kept.push(match self.spare_strips.pop() {
                    Some(mut st) => {
                        s.copy_into(&mut st);
                        st
                    }
                    None => s.to_strip(),
                }),
                Err(e) => {
                    self.give_back_strips(kept);
                    return Err(e);
                }
            }
        }
        Ok(kept)
    }

    /// Hand back the strips of a message that was used or dropped, and their vector.
    fn give_back_strips(&mut self, mut strips: Vec<Strip>) {
        // as many as there can be messages in the inbox and in flight, a strip or two each
        let room = 4 * self.neighbours.len() + 4;
        let keep = strips.len().min((2 * room).saturating_sub(self.spare_strips.len()));
        self.spare_strips.extend(strips.drain(..keep));
        strips.clear();
        if strips.capacity() > 0 && self.spare_strip_vecs.len() < room {
            self.spare_strip_vecs.push(strips);
        }
    }

    /// Every neighbour's message of `exchange` at the current step into `got`, in the order
    /// of `neighbours`, if all have arrived.
    fn take_inbox(&mut self, exchange: Exchange) -> bool {
        let (epoch, step) = (self.epoch, self.step);
        let key = |n: TileId| (epoch, exchange, step, n);
        if !self.neighbours.iter().all(|&n| self.inbox.contains_key(&key(n))) {
            return false;
        }
        self.got.clear();
        for &n in &self.neighbours {
            self.got.push((n, self.inbox.remove(&key(n)).expect("checked")));
        }
        true
    }

    /// Take neighbour strips into the halo (one that does not fit is counted and dropped).
    fn apply_strips(&mut self, from: TileId, strips: &[Strip]) {
        for s in strips {
            if !self.model.apply_strip(s) {
                self.drop_msg("strip", format!("from {from} does not fit the halo"));
            }
        }
    }

    /// `Exchange`: with every neighbour's message, take their strips of `S(t-1)` into the
    /// halo, step the model, keep a snapshot if `t` is a checkpoint step, and serve `t+1`
    /// with the report of `t` pending.
    pub(super) fn update(&mut self) -> bool {
        if !matches!(self.phase, Phase::Exchange { .. }) {
            return false;
        }
        let t = self.step;
        if !self.take_inbox(Exchange::Step) {
            return false;
        }
        let Phase::Exchange { reports } = std::mem::replace(&mut self.phase, Phase::Halo) else { unreachable!("checked") };
        let (mut got, mut all, mut wanted) =
            (std::mem::take(&mut self.got), std::mem::take(&mut self.all), std::mem::take(&mut self.wanted));
        all.clear();
        all.extend(reports.values().copied());
        for (n, r) in got.drain(..) {
            self.apply_strips(n, &r.strips);
            all.extend_from_slice(&r.moves);
            self.give_back(r.moves);
            self.give_back_strips(r.strips);
        }
        // stable, and within its stack scratch for the moves of a step: no allocation
        all.sort_by_key(|m| m.uav);
        all.dedup_by_key(|m| m.uav);
        // the UAVs that end the step in the tile, updated in place: the map keeps its nodes
        let (own, lost) = (self.model.own(), &self.lost);
        let stays = |m: &Move| own.contains(m.to) && !lost.contains(&m.uav);
        self.expected.retain(|k, _| all.binary_search_by_key(k, |m| m.uav).is_ok_and(|i| stays(&all[i])));
        for m in all.iter().filter(|m| stays(m)) {
            self.expected.insert(m.uav, m.state_after());
        }
        wanted.clear();
        wanted.extend(all.iter().filter(|m| self.model.wants(m)));
        let out = self.model.step(t, &wanted);
        (self.got, self.all, self.wanted) = (got, all, wanted);
        self.snapshot(t);
        // the moves in UAV order, the reports' own vector (it comes back through `give_back`)
        self.next_step(Some(PendingReport { step: t, moves: reports.0, out }));
        true
    }

    /// Keep the tile as it is at the end of step `t`, if that is a checkpoint step.
    fn snapshot(&mut self, t: u32) {
        // Roll-backs (and so snapshots) exist only when the run keeps copies.
        if !(self.cfg.checkpoints && t.is_multiple_of(self.cfg.checkpoint_every())) {
            return;
        }
        // the oldest snapshot's vectors are reused once the window is full
        let keep = self.cfg.history_len() / self.cfg.checkpoint_every() as usize + 2;
        let mut snap = match self.snapshots.len() >= keep {
            true => self.snapshots.pop_front().expect("non-empty"),
            false => Snapshot { step: t, cp: TileCheckpoint::default() },
        };
        snap.step = t;
        self.model.checkpoint_into(t, self.expected.values().copied(), &mut snap.cp);
        self.snapshots.push_back(snap);
    }

    /// `Halo`: with every neighbour's strips of `S(s)` in the halo, step `s+1` can be served.
    pub(super) fn take_halo(&mut self) -> bool {
        if !matches!(self.phase, Phase::Halo) {
            return false;
        }
        if !self.take_inbox(Exchange::Halo) {
            return false;
        }
        let mut got = std::mem::take(&mut self.got);
        for (n, r) in got.drain(..) {
            self.apply_strips(n, &r.strips);
            self.give_back(r.moves);
            self.give_back_strips(r.strips);
        }
        self.got = got;
        self.next_step(None);
        true
    }

    fn next_step(&mut self, report: Option<PendingReport>) {
        self.step += 1;
        self.phase = match self.step > self.cfg.steps {
            true => Phase::Done { report },
            false => {
                let mut served = std::mem::take(&mut self.spare_served);
                served.clear();
                Phase::Serve { served: Served(served), reports: Reports(self.spare_moves()), report }
            }
        };
        debug!(step = self.step, "step complete");
    }

    /// Return to the end of step `step` in epoch `epoch`: the snapshot of that step, then
    /// `Halo` (the caller publishes this tile's strips; the halo comes back from the
    /// neighbours). `false` if this tile is in that epoch or a later one already.
    pub(super) fn rollback(&mut self, epoch: u32, step: u32) -> Result<bool> {
        if epoch <= self.epoch {
            return Ok(false);
        }
        let Some(snap) = self.snapshots.iter().find(|s| s.step == step) else {
            let have: Vec<u32> = self.snapshots.iter().map(|s| s.step).collect();
            bail!("tile {}: cannot roll back to step {step}: snapshots of steps {have:?} only", self.id);
        };
        if !self.model.restore(&snap.cp) {
            bail!("tile {}: its own snapshot of step {step} does not fit", self.id);
        }
        self.expected = snap.cp.expected.iter().filter(|u| !self.lost.contains(&u.uav)).map(|u| (u.uav, *u)).collect();
        self.snapshots.retain(|s| s.step <= step);
        self.epoch = epoch;
        self.step = step;
        self.early.clear();
        // what a neighbour that rolled back first has sent already stays
        self.inbox.retain(|k, _| k.0 >= epoch);
        self.phase = Phase::Halo;
        Ok(true)
    }

    /// UAV `k` is gone for good: stop expecting it (a move it already reported stands).
    pub(super) fn lose(&mut self, k: u16) {
        self.lost.insert(k);
        match &mut self.phase {
            Phase::Serve { reports, .. } if reports.contains_key(&k) => {}
            Phase::Serve { served, .. } => {
                served.remove(&k);
                self.expected.remove(&k);
            }
            Phase::Exchange { .. } | Phase::Halo | Phase::Done { .. } => {
                self.expected.remove(&k);
            }
        }
        info!(uav = k, step = self.step, "uav lost");
    }

    /// Where UAV `k` resumes, if this tile knows: it reported its move of the current step
    /// here (`(step + 1, after the move)`), or this tile expects its next query. The queries of
    /// UAV `k` held here are the dead process's (its replacement asks only once it is
    /// located): they are let go of, unanswered.
    pub(super) fn locate(&mut self, k: u16) -> Option<(u32, UavState)> {
        // Answered, a window would reach whichever client holds that connection slot by now
        // (docs/upstream-iceoryx2-response-slot.md).
        let held = self.early.len();
        self.early.retain(|q| q.state.uav != k);
        if self.early.len() < held {
            debug!(uav = k, dropped = held - self.early.len(), "queries of a dead UAV let go");
        }
        match self.reported(k) {
            Some(m) => Some((self.step + 1, m.state_after())),
            None => self.expected.get(&k).map(|s| (self.expected_step(), *s)),
        }
    }
}

pub(super) fn drop_msg(counter: &mut u32, what: &str, why: impl std::fmt::Display) {
    *counter += 1;
    warn!(what, %why, "dropped a message");
}

/// A message of an epoch before the current one (sent before a roll-back): dropped and
/// counted like any other, but expected while a run recovers from a death, so only a debug
/// line.
pub(super) fn drop_old(counter: &mut u32, what: &str, why: impl std::fmt::Display) {
    *counter += 1;
    tracing::debug!(what, %why, "dropped a message of an old epoch");
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::grid::Tiling;
    use msgs::Cell;

    /// paper-50 on 2x2 tiles: tile (0, 0) starts with UAVs 0-3 at (17..=23, 1); its neighbours
    /// are (1, 0), (0, 1) and (1, 1). Half the lookahead is 1: every step is a checkpoint step.
    fn config(steps: u32) -> RunConfig {
        RunConfig {
            scenario: msgs::scenario::paper_50(),
            tiling: Tiling::even(50, 50, 2, 2, 1).unwrap(),
            steps,
            dump_steps: vec![],
            lookahead: 2,
            resume: None,
            orchestrator_pid: 0,
            epoch: 0,
            tile_resume: None,
            checkpoints: true,
            lose_at: 0,
            lose_uavs: vec![],
            hosts: 1,
            sched: Default::default(),
        }
    }

    const ME: TileId = TileId::new(0, 0);
    const EAST: TileId = TileId::new(1, 0);
    const NORTH: TileId = TileId::new(0, 1);
    const CORNER: TileId = TileId::new(1, 1);

    /// A tile whose held queries are tagged by a number.
    fn tile(steps: u32) -> Tile<u32> {
        Tile::new(config(steps), ME).unwrap()
    }

    fn north(s: &UavState, step: u32) -> Move {
        let to = s.cell.offset(0, 1);
        Move { step, uav: s.uav, from: s.cell, to, heading: msgs::Heading::N, mode: msgs::Mode::Info, route: 0, nav: None }
    }

    /// Serve the held queries; the tags answered, with the UAV and step of each window.
    fn serve(t: &mut Tile<u32>) -> Vec<(u32, u16, u32)> {
        let mut answered = Vec::new();
        t.serve_queries(|s, w, tag| {
            assert_eq!((w.uav, w.center), (s.uav, s.cell));
            answered.push((tag, w.uav, w.step));
            Ok(())
        })
        .unwrap();
        answered
    }

    /// The neighbour `from`'s message of `exchange` at `step` in `epoch`, with `moves`.
    fn receive(t: &mut Tile<u32>, epoch: u32, exchange: Exchange, step: u32, from: TileId, moves: Vec<Move>) {
        t.inbox.insert((epoch, exchange, step, from), Received { moves, strips: Vec::new() });
    }

    /// One whole step: every expected UAV asks, is served, moves north; every neighbour's
    /// `Step` comes without moves.
    fn play_step(t: &mut Tile<u32>) {
        let step = t.step;
        t.run_until = t.run_until.max(step);
        let expected: Vec<UavState> = t.expected.values().copied().collect();
        t.early.extend(expected.iter().map(|&state| Held { step, state, reply: 0 }));
        assert_eq!(serve(t).len(), expected.len());
        for s in &expected {
            assert!(t.take_report(north(s, step)));
        }
        assert!(t.finish_serving());
        for n in t.neighbours.clone() {
            receive(t, t.epoch, Exchange::Step, step, n, vec![]);
        }
        assert!(t.update());
        t.take_pending_report().expect("the report of the step");
    }

    #[test]
    fn serve_waits_for_the_clock_answers_the_queries_of_its_step_and_keeps_later_ones() {
        let mut t = tile(10);
        let starts: Vec<UavState> = t.expected.values().copied().collect();
        assert_eq!(starts.iter().map(|s| s.uav).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
        let mut elsewhere = starts[2];
        elsewhere.cell = elsewhere.cell.offset(1, 0);
        let mut stranger = starts[3];
        stranger.uav = 6;
        t.early.push(Held { step: 1, state: starts[0], reply: 10 });
        t.early.push(Held { step: 2, state: starts[1], reply: 11 });
        t.early.push(Held { step: 1, state: elsewhere, reply: 12 });
        t.early.push(Held { step: 1, state: stranger, reply: 13 });
        t.early.push(Held { step: 1, state: starts[3], reply: 14 });
        assert!(!t.clock_allows(), "no clock yet");
        t.run_until = 1;
        assert!(t.clock_allows());
        assert_eq!(serve(&mut t), vec![(10, 0, 1), (14, 3, 1)]);
        assert_eq!(t.early.iter().map(|q| q.reply).collect::<Vec<_>>(), vec![11], "the query of step 2 waits");
        assert_eq!(t.dropped, 2, "a query from another cell and one from a UAV not expected here");
        // nobody reported yet
        assert!(!t.finish_serving());
        assert_eq!(t.phase.name(), "Serve");
        assert_eq!(t.cursor().collecting, None);
    }

    #[test]
    fn a_report_counts_once_from_a_served_uav_at_its_cell_then_the_moves_go_out() {
        let mut t = tile(10);
        let starts: Vec<UavState> = t.expected.values().copied().collect();
        t.run_until = 1;
        t.early.extend(starts[..3].iter().map(|&state| Held { step: 1, state, reply: 0 }));
        assert_eq!(serve(&mut t).len(), 3);
        assert!(!t.take_report(north(&starts[3], 1)), "UAV 3 was not served");
        assert!(!t.take_report(north(&starts[0], 2)), "a report of another step");
        let mut astray = north(&starts[0], 1);
        astray.from = astray.from.offset(-1, 0);
        assert!(!t.take_report(astray), "a report from another cell");
        assert!(t.take_report(north(&starts[0], 1)));
        assert!(!t.take_report(north(&starts[0], 1)), "a second report");
        assert_eq!(t.dropped, 4);
        // Advance: the report, and the query of step 2 where it ends
        t.take_advance(north(&starts[1], 1), 21);
        assert_eq!(
            t.early.iter().map(|q| (q.step, q.state, q.reply)).collect::<Vec<_>>(),
            vec![(2, north(&starts[1], 1).state_after(), 21)]
        );
        t.take_advance(north(&starts[1], 1), 22);
        assert_eq!(t.early.len(), 1, "a refused Advance holds no query");
        assert!(t.take_report(north(&starts[2], 1)));
        assert!(!t.finish_serving(), "UAV 3 has not reported");
        // UAV 3 is lost: nobody waits for it; UAV 0 is lost after reporting: its move stands
        t.lose(3);
        t.lose(0);
        assert_eq!(t.expected.keys().copied().collect::<Vec<_>>(), vec![0, 1, 2]);
        assert!(t.finish_serving(), "every expected UAV reported");
        let moves: Vec<Move> = t.phase.reports().expect("Exchange").values().copied().collect();
        assert_eq!(moves, starts[..3].iter().map(|s| north(s, 1)).collect::<Vec<_>>());
        assert_eq!(t.phase.name(), "Exchange");
        assert_eq!(t.cursor(), Cursor { epoch: 0, step: 1, collecting: Some(Exchange::Step) });
        assert!(!t.take_report(north(&starts[3], 1)), "no reports outside Serve");
    }

    #[test]
    fn update_waits_for_every_neighbour_and_leaves_the_next_exchange_in_the_inbox() {
        let mut t = tile(10);
        let starts: Vec<UavState> = t.expected.values().copied().collect();
        t.run_until = 5;
        t.early.extend(starts.iter().map(|&state| Held { step: 1, state, reply: 0 }));
        serve(&mut t);
        for s in &starts {
            t.take_report(north(s, 1));
        }
        assert!(t.finish_serving());
        let own_moves: Vec<Move> = t.phase.reports().expect("Exchange").values().copied().collect();
        assert!(!t.update(), "no neighbour has sent");
        receive(&mut t, 0, Exchange::Step, 1, EAST, vec![]);
        receive(&mut t, 0, Exchange::Step, 1, NORTH, vec![]);
        // the corner is one exchange ahead already
        receive(&mut t, 0, Exchange::Step, 2, CORNER, vec![]);
        assert!(!t.update(), "the corner's Step(1) is missing");
        assert_eq!(t.phase.name(), "Exchange");
        // UAV 4 crosses from the east into this tile, UAV 5 stays there
        let s = |uav: u16, x: i32| UavState { uav, cell: Cell::new(x, 1), heading: msgs::Heading::N, route: 0, nav: None };
        let into = Move { to: Cell::new(24, 1), heading: msgs::Heading::W, ..north(&s(4, 25), 1) };
        receive(&mut t, 0, Exchange::Step, 1, EAST, vec![into, north(&s(5, 27), 1)]);
        receive(&mut t, 0, Exchange::Step, 1, CORNER, vec![]);
        assert!(t.update());
        assert_eq!((t.step, t.phase.name()), (2, "Serve"));
        assert_eq!(t.expected.keys().copied().collect::<Vec<_>>(), vec![0, 1, 2, 3, 4]);
        assert_eq!(t.expected[&4], into.state_after());
        assert_eq!(t.expected[&0].cell, Cell::new(17, 2));
        assert_eq!(t.inbox.keys().copied().collect::<Vec<_>>(), vec![(0, Exchange::Step, 2, CORNER)]);
        // the report of step 1 (this tile's own moves) waits in Serve(2), once
        let r = t.take_pending_report().expect("the report of step 1");
        assert_eq!((r.step, r.moves), (1, own_moves));
        assert!(t.take_pending_report().is_none());
        assert_eq!(t.snapshots.back().map(|s| (s.step, s.cp.expected.len())), Some((1, 5)), "step 1 is a checkpoint step");
    }

    #[test]
    fn the_last_step_ends_in_done_with_its_report() {
        let mut t = tile(1);
        t.run_until = 1;
        t.early.extend(t.expected.values().map(|&state| Held { step: 1, state, reply: 0 }).collect::<Vec<_>>());
        serve(&mut t);
        for s in t.expected.values().copied().collect::<Vec<_>>() {
            t.take_report(north(&s, 1));
        }
        assert!(t.finish_serving());
        for n in [EAST, NORTH, CORNER] {
            receive(&mut t, 0, Exchange::Step, 1, n, vec![]);
        }
        assert!(t.update());
        assert_eq!((t.step, t.phase.name()), (2, "Done"));
        assert_eq!(t.take_pending_report().map(|r| r.step), Some(1));
        assert!(!t.update() && !t.take_halo(), "nothing moves a finished tile on");
    }

    #[test]
    fn a_rollback_restores_the_snapshot_and_collects_the_halo_before_serving_again() {
        let mut t = tile(10);
        play_step(&mut t);
        let after_1 = t.model.checkpoint(1, t.expected.values().copied().collect());
        play_step(&mut t);
        assert_ne!(t.model.checkpoint(1, t.expected.values().copied().collect()), after_1);
        t.lose(2);
        t.early.push(Held { step: 3, state: t.expected[&0], reply: 30 });
        // an old exchange, and the Halo of a neighbour that rolled back first
        receive(&mut t, 0, Exchange::Step, 3, EAST, vec![]);
        receive(&mut t, 1, Exchange::Halo, 1, NORTH, vec![]);
        assert!(t.rollback(1, 9).is_err(), "no snapshot of step 9");
        assert!(t.rollback(1, 1).unwrap());
        assert_eq!((t.step, t.phase.name(), t.expected_step()), (1, "Halo", 2));
        assert_eq!(t.cursor(), Cursor { epoch: 1, step: 1, collecting: Some(Exchange::Halo) });
        let mut want = after_1.clone();
        want.expected.retain(|u| u.uav != 2);
        assert_eq!(t.model.checkpoint(1, t.expected.values().copied().collect()), want, "the cells of step 1, without the lost UAV");
        assert!(t.early.is_empty(), "queries of the old epoch are let go");
        assert_eq!(t.inbox.keys().copied().collect::<Vec<_>>(), vec![(1, Exchange::Halo, 1, NORTH)]);
        assert_eq!(t.snapshots.iter().map(|s| s.step).collect::<Vec<_>>(), vec![0, 1]);
        assert!(!t.rollback(1, 0).unwrap(), "a roll-back of an epoch this tile is in already");
        assert_eq!(t.step, 1);
        assert_eq!(t.locate(0), Some((2, after_1.expected[0])), "UAV 0 resumes at step 2");
        assert!(!t.take_halo());
        receive(&mut t, 1, Exchange::Halo, 1, EAST, vec![]);
        receive(&mut t, 1, Exchange::Halo, 1, CORNER, vec![]);
        assert!(t.take_halo());
        assert_eq!((t.step, t.phase.name(), t.expected_step()), (2, "Serve", 2));
        assert!(t.take_pending_report().is_none(), "step 1 was reported before the roll-back");
    }

    #[test]
    fn locate_answers_from_the_report_or_the_expected_cell_and_lets_go_of_held_queries() {
        let mut t = tile(10);
        let starts: Vec<UavState> = t.expected.values().copied().collect();
        t.run_until = 1;
        t.early.push(Held { step: 1, state: starts[0], reply: 0 });
        serve(&mut t);
        t.take_report(north(&starts[0], 1));
        t.early.push(Held { step: 1, state: starts[1], reply: 1 });
        t.early.push(Held { step: 1, state: starts[2], reply: 2 });
        assert_eq!(t.locate(0), Some((2, north(&starts[0], 1).state_after())));
        assert_eq!(t.locate(1), Some((1, starts[1])));
        assert_eq!(t.locate(7), None, "UAV 7 is not here");
        assert_eq!(t.early.iter().map(|q| q.reply).collect::<Vec<_>>(), vec![2], "UAV 1's query was the dead process's");
    }

    #[test]
    fn neighbour_messages_are_sorted_by_epoch_exchange_step_and_sender() {
        let c = Cursor { epoch: 1, step: 5, collecting: Some(Exchange::Step) };
        assert_eq!(c.sort(EAST, EAST, 0, Exchange::Step, 5), Sorted::Old);
        assert_eq!(c.sort(EAST, EAST, 1, Exchange::Step, 5), Sorted::Collecting);
        assert_eq!(c.sort(EAST, EAST, 1, Exchange::Step, 6), Sorted::Later, "one exchange ahead");
        assert_eq!(c.sort(EAST, EAST, 1, Exchange::Halo, 5), Sorted::Later);
        assert_eq!(c.sort(EAST, EAST, 2, Exchange::Halo, 3), Sorted::Later, "rolled back first");
        assert_eq!(c.sort(EAST, EAST, 1, Exchange::Step, 4), Sorted::Stray, "an exchange this tile is past");
        assert_eq!(c.sort(EAST, NORTH, 1, Exchange::Step, 5), Sorted::Stray, "on another tile's port");
        let serving = Cursor { collecting: None, ..c };
        assert_eq!(serving.sort(EAST, EAST, 1, Exchange::Step, 5), Sorted::Later);
    }

    #[test]
    fn a_replacement_before_the_first_checkpoint_starts_from_the_start_and_rolls_back_to_step_0() {
        let fresh = tile(10);
        let mut cfg = config(10);
        cfg.epoch = 1;
        let mut r = Tile::<u32>::new(cfg, ME).unwrap();
        assert_eq!((r.step, r.epoch, r.phase.name()), (1, 0, "Done"), "it waits for the roll-back");
        assert!(r.rollback(1, 0).unwrap());
        assert_eq!((r.step, r.epoch, r.phase.name()), (0, 1, "Halo"));
        assert_eq!(r.cursor().collecting, Some(Exchange::Halo), "its neighbours get its Halo(0)");
        assert_eq!(r.expected, fresh.expected);
        assert_eq!(r.model.checkpoint(0, vec![]), fresh.model.checkpoint(0, vec![]));
    }

    #[test]
    fn a_replacement_waits_in_done_for_the_rollback_to_its_checkpoint() {
        let mut t = tile(10);
        play_step(&mut t);
        let cp = t.model.checkpoint(1, t.expected.values().copied().collect());
        let mut cfg = config(10);
        cfg.epoch = 3;
        cfg.tile_resume = Some(cp.clone());
        assert!(Tile::<u32>::new(cfg.clone(), EAST).is_err(), "the checkpoint of another tile");
        let mut r = Tile::<u32>::new(cfg, ME).unwrap();
        assert_eq!((r.step, r.epoch, r.phase.name()), (2, 2, "Done"));
        assert_eq!(r.locate(0), Some((2, cp.expected[0])));
        assert!(!r.update() && !r.take_halo() && r.take_pending_report().is_none());
        assert!(r.rollback(3, 1).unwrap());
        assert_eq!((r.step, r.epoch, r.phase.name()), (1, 3, "Halo"));
        assert_eq!(r.model.checkpoint(1, r.expected.values().copied().collect()), cp);
    }
}
