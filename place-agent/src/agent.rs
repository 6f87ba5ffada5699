//! The place-agent process: a thin iceoryx2 adapter around [`TileModel`].
//!
//! Step `t` of one tile (see ARCHITECTURE.md, "The life of a step"):
//! 1. **Serve** (once the orchestrator's clock allows `t`): answer the window query of every
//!    UAV whose cell `p(t-1)` is in the tile, then collect each one's report of its move.
//! 2. **Exchange**: publish the moves with the strips of `S(t-1)` to the neighbours
//!    ([`ToNeighbours`], one message a step); wait for theirs.
//! 3. **Update**: take the strips into the halo, then [`TileModel::step`] with every move
//!    that matters advances the tile and its halo band to `S(t)`. In the same wake-up step
//!    `t+1` is served first (its UAVs wait for it), then the [`StepReport`] goes out.
//!
//! After a roll-back to step `s` a tile has its own cells of `S(s)` only: it sends its
//! strips of `S(s)` (**Halo**) and waits for its neighbours' before it serves `s+1`.
//!
//! Everything received is decoded and checked (version, run, step, sender); what fails is
//! counted and dropped. The process sleeps on one iceoryx2 listener between messages.

use crate::tile::TileModel;
use anyhow::{bail, Context, Result};
use msgs::board::ProgressBoard;
use msgs::ipc::{self, Bus, Flow, Listener, Notifier, Publisher, Request, RunBus, Server, Subscriber, WaitStats, Waiter, Wake};
use msgs::progress::{completes, progress, Exchange};
use msgs::{
    hosts::TopicRoute, service, Control, Move, Role, RunConfig, Stamped, StepReport, Strip, TileId, ToNeighbours, ToOrchestrator,
    UavRequest, UavState, Window,
};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::time::{Duration, Instant};

use tracing::{debug, info, warn};

/// How a place agent is started.
#[derive(Debug, Clone)]
pub struct AgentArgs {
    pub run: String,
    pub tile: TileId,
    /// How long to look for the run's orchestrator before giving up.
    pub connect_timeout: Duration,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Serve,
    Exchange,
    Halo,
    Done,
}

/// What a neighbour sent for one exchange: its moves and the strips for this tile.
struct Received {
    moves: Vec<Move>,
    strips: Vec<Strip>,
}

/// Where the progress of a tile two away is read: its slot on this host's board, or, for a
/// tile on another host, its topic.
enum Progress {
    Board(usize),
    Topic(Subscriber<u64>),
}

/// Where a neighbour's message belongs: `(epoch, exchange, step, from)`.
type InboxKey = (u32, Exchange, u32, TileId);

struct Ports {
    server: Server<Stamped<UavRequest>, Stamped<Window>>,
    neighbours_pub: Publisher<Stamped<ToNeighbours<'static>>>,
    report_pub: Publisher<ToOrchestrator>,
    control: Subscriber<Control>,
    neighbour_subs: Vec<(TileId, Subscriber<Stamped<ToNeighbours<'static>>>)>,
    neighbour_events: Vec<Notifier>,
    /// This tile's progress: its slot on its host's board, and its topic when a tile two away
    /// lives on another host (the gateways carry that; `msgs::board`).
    board: ProgressBoard,
    slot: usize,
    progress: Option<Publisher<u64>>,
    /// The progress of the tiles two away that are no neighbours of it (a neighbour's shows
    /// in its exchange port), with the newest value read so far of each.
    boards: Vec<(TileId, Progress, std::cell::Cell<u64>)>,
    /// For each neighbour (in `neighbours` order), its neighbours other than this tile.
    second: Vec<Vec<TileId>>,
    orchestrator_event: Notifier,
    uav_events: HashMap<u16, Notifier>,
}

/// The protocol state of one tile.
struct Agent {
    run: u64,
    cfg: RunConfig,
    id: TileId,
    model: TileModel,
    neighbours: Vec<TileId>,
    step: u32,
    phase: Phase,
    run_until: u32,
    shutdown: bool,
    /// UAVs whose cell at `step - 1` is in this tile, and that cell.
    expected: BTreeMap<u16, UavState>,
    /// The step `expected` is for.
    expected_step: u32,
    served: BTreeMap<u16, ()>,
    reports: BTreeMap<u16, Move>,
    /// Queries for a later step, kept until that step is served.
    early: Vec<(u32, UavState, Request<Stamped<Window>>)>,
    /// The neighbours' messages of this exchange and later ones (a neighbour is at most one
    /// exchange ahead; a roll-back's `Halo` may come before this tile has rolled back).
    inbox: BTreeMap<InboxKey, Received>,
    dropped: u32,
    messages: u64,
    /// See [`msgs::Stamped`]: messages of another epoch are dropped.
    epoch: u32,
    /// The tile as it was at the end of each recent step (and at step 0): what a roll-back
    /// returns to.
    snapshots: VecDeque<Snapshot>,
    /// UAVs that died for good (`--no-respawn`).
    lost: std::collections::BTreeSet<u16>,
    /// The waiter's counters, as of the last wake.
    wait_stats: WaitStats,
    /// Reused for reading progress values.
    board_buf: Vec<Result<u64, msgs::WireError>>,
    /// Reused for encoding strips.
    strip_scratch: Strip,
    strip_bytes: Vec<u8>,
    /// The report of the step just updated, sent once the next step's windows are served
    /// (the UAVs wait for those; the orchestrator is `lookahead` steps behind).
    pending_report: Option<PendingReport>,
    /// The exchange this tile last published its own message of: `(epoch, exchange, step)`.
    published: Option<(u32, Exchange, u32)>,
}

/// A step's report, waiting until the queries of the next step are answered.
struct PendingReport {
    step: u32,
    moves: Vec<Move>,
    out: crate::tile::StepOutcome,
}

/// The tile's own cells at the end of a step (the halo comes back from the neighbours on a
/// roll-back), and the UAVs it expects next.
struct Snapshot {
    step: u32,
    cp: msgs::TileCheckpoint,
}

pub fn run(args: AgentArgs) -> Result<()> {
    let span = tracing::info_span!("place_agent", tile = %args.tile);
    let _g = span.enter();
    let bus = Bus::new(&args.run, &format!("place-{}", args.tile)).with_context(|| format!("joining run {}", args.run))?;
    let (cfg, config_client) = ipc::fetch_config(&bus, Role::Place(args.tile), args.connect_timeout)
        .with_context(|| format!("place agent {}: run {}", args.tile, args.run))?;
    cfg.tiling.check(args.tile).with_context(|| format!("place agent for tile {}", args.tile))?;
    let home = cfg.plan().tile_host(args.tile);
    if bus.host != home {
        bail!("place agent {}: its tile lives on host {home}, not on host {} ({})", args.tile, bus.host, ipc::HOST_VAR);
    }
    let bus = bus.for_run(&cfg);
    let id = args.tile;
    let neighbours = cfg.tiling.neighbours(id);
    let mut model = TileModel::new(&cfg.scenario, &cfg.tiling, id);
    let own = model.own();
    let mut expected: BTreeMap<u16, UavState> =
        crate::tile::start_states(&cfg.scenario).into_iter().filter(|u| own.contains(u.cell)).map(|u| (u.uav, u)).collect();
    // A replacement starts from the copy the orchestrator kept, and waits for the roll-back
    // to that step; an original agent starts at step 0.
    let mut start_step = 0;
    if let Some(cp) = &cfg.tile_resume {
        if !model.restore(cp) {
            bail!("tile {id}: the checkpoint of step {} does not fit this tile", cp.step);
        }
        expected = cp.expected.iter().map(|u| (u.uav, *u)).collect();
        start_step = cp.step;
        info!(step = cp.step, "restored from checkpoint");
    }
    let snapshots = VecDeque::from([Snapshot { step: start_step, cp: model.checkpoint(start_step, expected.values().copied().collect()) }]);
    let resumed = cfg.tile_resume.is_some();
    let epoch = if resumed { cfg.epoch.saturating_sub(1) } else { cfg.epoch };
    let ports = open_ports(&bus, &cfg, id, &neighbours)?;
    let listener = bus.listener(&service::tile_event(id)).context("tile listener")?;
    let mut agent = Agent {
        run: bus.run,
        cfg,
        id,
        model,
        neighbours,
        step: start_step + 1,
        // a replacement waits for the roll-back before it does anything
        phase: if resumed { Phase::Done } else { Phase::Serve },
        run_until: 0,
        shutdown: false,
        expected,
        expected_step: start_step + 1,
        served: BTreeMap::new(),
        reports: BTreeMap::new(),
        early: Vec::new(),
        inbox: BTreeMap::new(),
        dropped: 0,
        messages: 0,
        epoch,
        snapshots,
        lost: Default::default(),
        wait_stats: WaitStats::default(),
        board_buf: Vec::new(),
        strip_scratch: crate::tile::empty_strip(),
        strip_bytes: Vec::new(),
        pending_report: None,
        published: None,
    };
    ipc::announce_ready(&config_client, &bus, Role::Place(id)).context("announcing readiness")?;
    // the run's policy once started up (see `ipc::set_sched`)
    ipc::set_sched(agent.cfg.sched).with_context(|| format!("place agent {}", args.tile))?;
    info!(own = ?agent.model.own(), neighbours = agent.neighbours.len(), "ready");
    let result = agent.event_loop(&bus, ports, listener);
    info!(step = agent.step, dropped = agent.dropped, "exiting");
    result
}

fn open_ports(bus: &RunBus, cfg: &RunConfig, id: TileId, neighbours: &[TileId]) -> Result<Ports> {
    let c = |what: &str| format!("tile {id}: opening {what}");
    let s = &cfg.scenario;
    let second: Vec<Vec<TileId>> =
        neighbours.iter().map(|&n| cfg.tiling.neighbours(n).into_iter().filter(|&m| m != id).collect()).collect();
    let plan = bus.plan();
    Ok(Ports {
        server: bus.server(&service::tile_requests(s, id)).with_context(|| c("request server"))?,
        neighbours_pub: bus.publisher(&service::tile_neighbours(s, &cfg.tiling, id)).with_context(|| c("neighbours publisher"))?,
        report_pub: bus.publisher(&service::reports(s, &cfg.tiling)).with_context(|| c("report publisher"))?,
        control: bus.subscriber(&service::control()).with_context(|| c("control subscriber"))?,
        neighbour_subs: neighbours
            .iter()
            .map(|&n| Ok((n, bus.subscriber(&service::tile_neighbours(s, &cfg.tiling, n))?)))
            .collect::<Result<_, ipc::IpcError>>()
            .with_context(|| c("neighbour subscribers"))?,
        neighbour_events: neighbours
            .iter()
            .map(|&n| bus.notifier(&service::tile_event(n)))
            .collect::<Result<_, _>>()
            .with_context(|| c("neighbour events"))?,
        board: ProgressBoard::open(&bus.cfg.global.prefix.to_string(), cfg.tiling.count()).with_context(|| c("progress board"))?,
        slot: cfg.tiling.slot(id),
        progress: match plan {
            Some(plan) if !plan.topic_hosts(TopicRoute::Progress(id)).1.is_empty() => {
                Some(bus.publisher(&service::tile_progress(id)).with_context(|| c("progress publisher"))?)
            }
            _ => None,
        },
        boards: second
            .iter()
            .flatten()
            .filter(|t| !neighbours.contains(t))
            .copied()
            .collect::<std::collections::BTreeSet<TileId>>()
            .into_iter()
            .map(|t| {
                let source = match plan {
                    Some(plan) if plan.tile_host(t) != bus.host => Progress::Topic(bus.subscriber(&service::tile_progress(t))?),
                    _ => Progress::Board(cfg.tiling.slot(t)),
                };
                Ok((t, source, std::cell::Cell::new(0)))
            })
            .collect::<Result<_, ipc::IpcError>>()
            .with_context(|| c("progress subscribers"))?,
        second,
        orchestrator_event: bus.notifier(&service::orchestrator_event()).with_context(|| c("orchestrator event"))?,
        uav_events: HashMap::new(),
    })
}

fn drop_msg(counter: &mut u32, what: &str, why: impl std::fmt::Display) {
    *counter += 1;
    warn!(what, %why, "dropped a message");
}

impl Agent {
    /// Sleep on the tile's listener; after every wake take in what arrived and advance as
    /// far as the protocol allows. The tick checks that the orchestrator lives.
    fn event_loop(&mut self, bus: &RunBus, mut ports: Ports, listener: Listener) -> Result<()> {
        let mut waiter = Waiter::new(vec![listener], ipc::AGENT_TICK)?.with_idle_backoff(ipc::IDLE_TICK);
        let mut last_progress = Instant::now();
        let mut last_step = 0;
        let orchestrator = ipc::ProcessWatch::new(self.cfg.orchestrator_pid);
        let end = waiter.run(|wake, stats| -> Result<Flow> {
            self.wait_stats = *stats;
            if wake == Wake::Tick {
                if !orchestrator.alive() {
                    bail!("tile {}: the orchestrator (pid {}) is gone; exiting", self.id, self.cfg.orchestrator_pid);
                }
                if last_progress.elapsed() > Duration::from_secs(10) && self.phase != Phase::Done {
                    warn!(step = self.step, phase = ?self.phase, expected = self.expected.len(), reports = self.reports.len(), "no progress for 10 s");
                    last_progress = Instant::now();
                }
            }
            let before = (self.step, self.phase);
            self.pump(bus, &mut ports)?;
            if self.step != last_step {
                last_step = self.step;
                last_progress = Instant::now();
            }
            Ok(match (self.shutdown, (self.step, self.phase) != before) {
                (true, _) => Flow::Stop,
                (false, true) => Flow::Progressed,
                (false, false) => Flow::Continue,
            })
        })?;
        if end == Wake::Terminate {
            info!("termination requested");
        }
        Ok(())
    }

    fn drop_msg(&mut self, what: &str, why: impl std::fmt::Display) {
        drop_msg(&mut self.dropped, what, why);
    }

    /// Take in what the current phase waits for and advance the protocol as far as it
    /// goes; repeat while the phase changes, and after a step report went out (the clock is
    /// read after every report: see `receive_control`). Messages for a later phase stay queued in
    /// their ports (a neighbour is never more than one exchange ahead).
    fn pump(&mut self, bus: &RunBus, p: &mut Ports) -> Result<()> {
        // The control topic is read once per wake-up and again after each report (which may
        // have brought this tile to the end of the clock), not on every round.
        let mut read_control = true;
        loop {
            let before = (self.step, self.phase);
            self.receive(p, read_control)?;
            self.advance(bus, p)?;
            let reported = self.flush_report(p)?;
            if self.shutdown || (!reported && (self.step, self.phase) == before) {
                return Ok(());
            }
            read_control = reported;
        }
    }

    /// Send the report kept back by `update`, if any.
    fn flush_report(&mut self, p: &mut Ports) -> Result<bool> {
        let Some(r) = self.pending_report.take() else { return Ok(false) };
        self.publish_report(p, r)?;
        Ok(true)
    }

    fn receive(&mut self, p: &mut Ports, read_control: bool) -> Result<()> {
        if read_control {
            self.receive_control(p)?;
        }
        match self.phase {
            Phase::Serve => self.receive_requests(p),
            Phase::Exchange => self.receive_neighbours(p, Exchange::Step),
            Phase::Halo => self.receive_neighbours(p, Exchange::Halo),
            Phase::Done => Ok(()),
        }
    }

    fn receive_control(&mut self, p: &mut Ports) -> Result<()> {
        // A report published before this point is seen by an orchestrator that publishes the
        // clock and then looks at the reports, or this read sees its clock (see the
        // supervisor's `advance_clock`).
        std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
        let mut ctl: Vec<Result<Control, _>> = Vec::new();
        p.control.drain(self.run, &mut ctl)?;
        for c in ctl {
            self.messages += 1;
            match c {
                Ok(Control::RunUntil(s)) => self.run_until = self.run_until.max(s),
                Ok(Control::Shutdown) => self.shutdown = true,
                Ok(Control::Locate(k)) => self.locate(p, k)?,
                Ok(Control::Lost(k)) => self.lose(k),
                Ok(Control::Rollback { epoch, step }) => self.rollback(p, epoch, step)?,
                Err(e) => self.drop_msg("control", e),
            }
        }
        Ok(())
    }

    /// Read the neighbours' ports into the inbox, except those whose message of the current
    /// `exchange` is held already (what they sent since waits in their port). A message of an
    /// earlier epoch, or of an exchange this tile is past, is dropped; one of a later epoch is
    /// kept (its sender rolled back first).
    fn receive_neighbours(&mut self, p: &Ports, exchange: Exchange) -> Result<()> {
        let (run, epoch, step, me, published) = (self.run, self.epoch, self.step, self.id, self.published);
        let (dropped, messages, inbox, model) = (&mut self.dropped, &mut self.messages, &mut self.inbox, &mut self.model);
        for (from, sub) in &p.neighbour_subs {
            if inbox.contains_key(&(epoch, exchange, step, *from)) {
                continue;
            }
            sub.for_each_sample(|bytes| {
                *messages += 1;
                match msgs::decode::<Stamped<ToNeighbours>>(run, bytes) {
                    Ok(s) if s.epoch < epoch => drop_msg(dropped, "exchange", format!("of epoch {} (now {epoch})", s.epoch)),
                    // The exchange this tile has published its own message of: nothing reads
                    // the halo until it moves on, so the strips go in now, read in place.
                    Ok(Stamped { epoch: e, body: m }) if m.from == *from && published == Some((e, m.exchange, m.step)) => {
                        for s in m.strip_refs_for(me) {
                            match s {
                                Ok(s) if model.apply_strip_ref(&s) => {}
                                Ok(_) => drop_msg(dropped, "strip", format!("from {from} does not fit the halo")),
                                Err(e) => drop_msg(dropped, "strip", format!("from {from}: {e}")),
                            }
                        }
                        inbox.insert((e, m.exchange, m.step, *from), Received { moves: m.moves, strips: Vec::new() });
                    }
                    Ok(Stamped { epoch: e, body: m }) if m.from == *from && (e > epoch || m.step >= step) => match m.strips_for(me) {
                        Ok(strips) => {
                            inbox.insert((e, m.exchange, m.step, *from), Received { moves: m.moves, strips });
                        }
                        Err(e) => drop_msg(dropped, "strip", format!("from {from}: {e}")),
                    },
                    Ok(Stamped { body: m, .. }) => drop_msg(
                        dropped,
                        "exchange",
                        format!("{:?} from {} for step {} on the port of {from} (at step {step})", m.exchange, m.from, m.step),
                    ),
                    Err(e) => drop_msg(dropped, "exchange", e),
                }
            })?;
        }
        Ok(())
    }

    /// Publish this tile's message of `exchange` at `step`, with its strips.
    fn publish_exchange(&mut self, p: &mut Ports, exchange: Exchange, step: u32, moves: Vec<Move>) -> Result<()> {
        // the strips of the tile as it is: S(step - 1) before a step, S(step) after a roll-back
        let ranges = self.model.encode_strips(&self.cfg.tiling, &self.neighbours, &mut self.strip_scratch, &mut self.strip_bytes);
        let strips = self.neighbours.iter().zip(ranges).map(|(&to, r)| (to, &self.strip_bytes[r])).collect();
        let body = ToNeighbours { exchange, step, from: self.id, moves, strips };
        p.neighbours_pub.send_exchange(self.run, &Stamped { epoch: self.epoch, body })?;
        self.messages += 1;
        self.published = Some((self.epoch, exchange, step));
        self.announce(p, exchange, step)
    }

    /// Every neighbour's message of `exchange` at the current step, if all have arrived.
    fn take_inbox(&mut self, exchange: Exchange) -> Option<Vec<(TileId, Received)>> {
        let key = |n: TileId| (self.epoch, exchange, self.step, n);
        if !self.neighbours.iter().all(|&n| self.inbox.contains_key(&key(n))) {
            return None;
        }
        Some(self.neighbours.iter().map(|&n| (n, self.inbox.remove(&key(n)).expect("checked"))).collect())
    }

    /// Take neighbour strips into the halo (one that does not fit is counted and dropped).
    fn apply_strips(&mut self, from: TileId, strips: &[Strip]) {
        for s in strips {
            if !self.model.apply_strip(s) {
                self.drop_msg("strip", format!("from {from} does not fit the halo"));
            }
        }
    }

    /// After publishing `exchange` at `step`: write this tile's progress, then wake each
    /// neighbour whose input for that exchange is now complete, and only those
    /// ([`msgs::progress`]). Whether a neighbour has published shows in its own port (read
    /// here, after the fence: its sample is sent before its progress is written); the boards
    /// are read only for the tiles two away that are no neighbours of this one.
    fn announce(&mut self, p: &Ports, exchange: Exchange, step: u32) -> Result<()> {
        let mine = progress(self.epoch, step, exchange);
        p.board.raise(p.slot, mine);
        if let Some(topic) = &p.progress {
            topic.send(self.run, &mine)?;
        }
        std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
        self.receive_neighbours(p, exchange)?;
        let epoch = self.epoch;
        let inbox = &self.inbox;
        let published = |n: TileId| if inbox.contains_key(&(epoch, exchange, step, n)) { mine } else { 0 };
        // Read lazily: a neighbour that has not published this exchange rules itself out
        // before its own neighbours are read.
        let mut fresh = vec![false; p.boards.len()];
        let (run, dropped, buf) = (self.run, &mut self.dropped, &mut self.board_buf);
        let mut read = |t: &TileId| -> Result<u64> {
            if self.neighbours.contains(t) {
                return Ok(published(*t));
            }
            let Ok(i) = p.boards.binary_search_by_key(t, |(b, _, _)| *b) else { return Ok(0) };
            let (_, source, last) = &p.boards[i];
            if !fresh[i] {
                fresh[i] = true;
                match source {
                    Progress::Board(slot) => last.set(last.get().max(p.board.read(*slot))),
                    Progress::Topic(sub) => {
                        buf.clear();
                        sub.drain(run, buf)?;
                        for v in buf.drain(..) {
                            match v {
                                Ok(v) => last.set(last.get().max(v)),
                                Err(e) => drop_msg(dropped, "progress", format!("from {t}: {e}")),
                            }
                        }
                    }
                }
            }
            Ok(last.get())
        };
        for (i, &n) in self.neighbours.iter().enumerate() {
            let theirs = published(n);
            if theirs < mine {
                continue;
            }
            let mut others = Vec::with_capacity(p.second[i].len());
            for m in &p.second[i] {
                others.push(read(m)?);
            }
            if completes(mine, theirs, others) {
                ipc::notify(&p.neighbour_events[i]);
            }
        }
        Ok(())
    }

    /// Return to the end of step `step` in epoch `epoch`: the snapshot of that step, then the
    /// `Halo` exchange (the halo comes back from the neighbours).
    fn rollback(&mut self, p: &mut Ports, epoch: u32, step: u32) -> Result<()> {
        if epoch <= self.epoch {
            return Ok(());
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
        self.expected_step = step + 1;
        self.epoch = epoch;
        self.step = step;
        self.early.clear();
        self.served.clear();
        self.reports.clear();
        // what a neighbour that rolled back first has sent already stays
        self.inbox.retain(|k, _| k.0 >= epoch);
        self.publish_exchange(p, Exchange::Halo, step, Vec::new())?;
        self.phase = Phase::Halo;
        info!(epoch, step, "rolled back");
        Ok(())
    }

    /// UAV `k` is gone for good: stop expecting it (a move it already reported stands).
    fn lose(&mut self, k: u16) {
        self.lost.insert(k);
        let reported_now = self.phase == Phase::Serve && self.reports.contains_key(&k);
        if !reported_now {
            self.expected.remove(&k);
            self.served.remove(&k);
        }
        info!(uav = k, step = self.step, "uav lost");
    }

    /// Say where UAV `k` resumes, if this tile knows: it reported its move of the current
    /// step here, or this tile expects its next query.
    fn locate(&mut self, p: &mut Ports, k: u16) -> Result<()> {
        // The queries of UAV k held here are the dead process's (its replacement asks only
        // once it is located). Answered, a window would reach whichever client holds that
        // connection slot by now (docs/upstream-iceoryx2-response-slot.md).
        let held = self.early.len();
        self.early.retain(|(_, state, _)| state.uav != k);
        if self.early.len() < held {
            debug!(uav = k, dropped = held - self.early.len(), "queries of a dead UAV let go");
        }
        let answer = if let Some(m) = self.reports.get(&k) {
            Some((self.step + 1, m.state_after()))
        } else {
            self.expected.get(&k).map(|s| (self.expected_step, *s))
        };
        if let Some((step, state)) = answer {
            p.report_pub.send(self.run, &ToOrchestrator::Located { uav: k, step, state })?;
            ipc::notify(&p.orchestrator_event);
            info!(uav = k, step, cell = %state.cell, "located a restarting UAV");
        }
        Ok(())
    }

    fn receive_requests(&mut self, p: &mut Ports) -> Result<()> {
        loop {
            let (req, active) = match p.server.receive(self.run) {
                Ok(Some(r)) => r,
                Ok(None) => return Ok(()),
                Err(e) => bail!("tile {}: receiving requests: {e}", self.id),
            };
            self.messages += 1;
            match req {
                Ok(s) if s.epoch != self.epoch => self.drop_msg("request", format!("of epoch {} (now {})", s.epoch, self.epoch)),
                Ok(Stamped { body: UavRequest::Query { step, state }, .. }) => self.early.push((step, state, active)),
                Ok(Stamped { body: UavRequest::Report(m), .. }) => {
                    self.take_report(m);
                }
                Ok(Stamped { body: UavRequest::Advance(m), .. }) => {
                    if self.take_report(m) {
                        self.early.push((m.step + 1, m.state_after(), active));
                    }
                }
                Err(e) => self.drop_msg("request", e),
            }
        }
    }

    /// Keep UAV `m.uav`'s report of the current step, if it is one this tile waits for
    /// (otherwise it is counted and dropped).
    fn take_report(&mut self, m: Move) -> bool {
        let ok =
            self.phase == Phase::Serve && m.step == self.step && self.served.contains_key(&m.uav) && !self.reports.contains_key(&m.uav);
        if ok && self.expected.get(&m.uav).map(|u| u.cell) == Some(m.from) {
            self.reports.insert(m.uav, m);
            return true;
        }
        self.drop_msg("report", format!("uav {} step {} from {} (tile at step {}, {:?})", m.uav, m.step, m.from, self.step, self.phase));
        false
    }

    /// Move through the phases as far as what has arrived allows:
    ///
    /// ```text
    /// Serve(t)    --clock allows t, every expected UAV reported--> publish Step(t)     --> Exchange(t)
    /// Exchange(t) --every neighbour's Step(t)--> strips into the halo, step the model,
    ///                                             publish StepReport(t)                --> Serve(t+1) | Done
    /// Halo(s)     --every neighbour's Halo(s)--> strips into the halo                  --> Serve(s+1) | Done
    /// ```
    /// (`rollback` to `s` puts any phase to `Halo(s)`, after publishing its own.)
    fn advance(&mut self, bus: &RunBus, p: &mut Ports) -> Result<()> {
        loop {
            let moved_on = match self.phase {
                Phase::Done => false,
                Phase::Serve => self.serve(bus, p)?,
                Phase::Exchange => self.update(p)?,
                Phase::Halo => self.take_halo(),
            };
            if !moved_on {
                return Ok(());
            }
        }
    }

    /// `Serve`: answer the queries of step `t`; once every expected UAV has reported, pass
    /// the moves on to the neighbours, with the strips of `S(t-1)`.
    fn serve(&mut self, bus: &RunBus, p: &mut Ports) -> Result<bool> {
        if self.step > self.run_until {
            return Ok(false);
        }
        self.serve_queries(bus, p)?;
        if self.reports.len() < self.expected.len() {
            return Ok(false);
        }
        let moves: Vec<Move> = self.reports.values().copied().collect();
        self.publish_exchange(p, Exchange::Step, self.step, moves)?;
        self.phase = Phase::Exchange;
        Ok(true)
    }

    /// `Exchange`: with every neighbour's message, take their strips of `S(t-1)` into the
    /// halo, step the model and publish the step report.
    fn update(&mut self, p: &mut Ports) -> Result<bool> {
        let t = self.step;
        let Some(got) = self.take_inbox(Exchange::Step) else { return Ok(false) };
        // At most one report waits, and it describes the tile as it is now: one still here (a
        // tile without UAVs may step twice in one go) goes before the model moves on.
        self.flush_report(p)?;
        let mut all: Vec<Move> = self.reports.values().copied().collect();
        for (n, r) in got {
            self.apply_strips(n, &r.strips);
            all.extend(r.moves);
        }
        all.sort_by_key(|m| m.uav);
        all.dedup_by_key(|m| m.uav);
        let own = self.model.own();
        self.expected =
            all.iter().filter(|m| own.contains(m.to) && !self.lost.contains(&m.uav)).map(|m| (m.uav, m.state_after())).collect();
        self.expected_step = t + 1;
        let wanted: Vec<Move> = all.into_iter().filter(|m| self.model.wants(m)).collect();
        let out = self.model.step(t, &wanted);
        // Roll-backs (and so snapshots) exist only when the run keeps copies.
        if self.cfg.checkpoints && t.is_multiple_of(self.cfg.checkpoint_every()) {
            // the oldest snapshot's vectors are reused once the window is full
            let keep = self.cfg.history_len() / self.cfg.checkpoint_every() as usize + 2;
            let mut snap = match self.snapshots.len() >= keep {
                true => self.snapshots.pop_front().expect("non-empty"),
                false => Snapshot { step: t, cp: msgs::TileCheckpoint::default() },
            };
            snap.step = t;
            self.model.checkpoint_into(t, self.expected.values().copied(), &mut snap.cp);
            self.snapshots.push_back(snap);
        }
        self.pending_report = Some(PendingReport { step: t, moves: self.reports.values().copied().collect(), out });
        self.next_step();
        Ok(true)
    }

    fn next_step(&mut self) {
        self.served.clear();
        self.reports.clear();
        self.step += 1;
        self.phase = if self.step > self.cfg.steps { Phase::Done } else { Phase::Serve };
        debug!(step = self.step, "step complete");
    }

    fn publish_report(&mut self, p: &mut Ports, r: PendingReport) -> Result<()> {
        let PendingReport { step: t, moves, out } = r;
        let dump = self.cfg.dump_steps.binary_search(&t).is_ok();
        let report = StepReport {
            step: t,
            tile: self.id,
            moves,
            events: out.events,
            covered_free: out.covered_free,
            found: out.found,
            fields: dump.then(|| self.model.fields()),
            dropped: self.dropped,
            messages: self.messages + 1,
            wakeups: self.wait_stats.wakeups,
            healed: self.wait_stats.healed as u32,
            // lent for the encoding, given back below
            checkpoint: match (self.cfg.checkpoints, self.snapshots.back_mut()) {
                (true, Some(s)) if s.step == t => Some(std::mem::take(&mut s.cp)),
                _ => None,
            },
        };
        let mut msg = ToOrchestrator::Step { epoch: self.epoch, report: Box::new(report) };
        let sent = p.report_pub.send(self.run, &msg);
        if let (ToOrchestrator::Step { report, .. }, Some(s)) = (&mut msg, self.snapshots.back_mut().filter(|s| s.step == t)) {
            if let Some(cp) = report.checkpoint.take() {
                s.cp = cp;
            }
        }
        sent?;
        self.messages += 1;
        // The orchestrator needs waking only every half lookahead, and when this tile is
        // about to wait for the clock.
        let half = (self.cfg.lookahead / 2).max(1);
        if t.is_multiple_of(half) || t >= self.run_until || t == self.cfg.steps {
            ipc::notify(&p.orchestrator_event);
        }
        Ok(())
    }

    /// `Halo`: with every neighbour's strips of `S(s)` in the halo, step `s+1` can be served.
    fn take_halo(&mut self) -> bool {
        let Some(got) = self.take_inbox(Exchange::Halo) else { return false };
        for (n, r) in got {
            self.apply_strips(n, &r.strips);
        }
        self.next_step();
        true
    }

    /// Answer the queries for the current step; keep those for later steps.
    fn serve_queries(&mut self, bus: &RunBus, p: &mut Ports) -> Result<()> {
        let t = self.step;
        let early = std::mem::take(&mut self.early);
        for (step, state, active) in early {
            if step > t {
                self.early.push((step, state, active));
                continue;
            }
            // A UAV may ask again for a window it was served but did not report on: it was
            // restarted, and the window (of S(t-1), unchanged until every report is in) is
            // the same.
            let fits = step == t && self.expected.get(&state.uav) == Some(&state) && !self.reports.contains_key(&state.uav);
            if !fits {
                self.drop_msg("query", format!("uav {} step {} at {} (tile at step {t})", state.uav, step, state.cell));
                continue;
            }
            let w = self.model.window(t, &state);
            if let Err(e) = active.respond(self.run, &Stamped { epoch: self.epoch, body: w }) {
                // the UAV died since it asked; its replacement will ask again
                warn!(uav = state.uav, %e, "window not delivered");
            }
            drop(active);
            self.messages += 1;
            self.served.insert(state.uav, ());
            let n = match p.uav_events.entry(state.uav) {
                std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(bus.notifier(&service::uav_event(state.uav)).context("uav notifier")?)
                }
            };
            ipc::notify(n);
        }
        Ok(())
    }
}
