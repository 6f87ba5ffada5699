//! The place-agent process: a thin iceoryx2 adapter around [`TileModel`](crate::tile::TileModel).
//!
//! Step `t` of one tile (see ARCHITECTURE.md, "The life of a step"):
//! 1. **Serve** (once the orchestrator's clock allows `t`): answer the window query of every
//!    UAV whose cell `p(t-1)` is in the tile, then collect each one's report of its move.
//! 2. **Exchange**: publish the moves with the strips of `S(t-1)` to the neighbours
//!    (one message a step, in the layout of [`msgs::layout`]); wait for theirs.
//! 3. **Update**: take the strips into the halo, then [`TileModel::step`](crate::tile::TileModel::step) with every move
//!    that matters advances the tile and its halo band to `S(t)`. In the same wake-up step
//!    `t+1` is served first (its UAVs wait for it), then the [`StepReport`] goes out.
//!
//! After a roll-back to step `s` a tile has its own cells of `S(s)` only: it sends its
//! strips of `S(s)` (**Halo**) and waits for its neighbours' before it serves `s+1`.
//!
//! The phases and what each waits for are [`protocol::Phase`]; every transition that needs
//! no port is a method of [`protocol::Tile`] (unit-tested there). This file reads the ports,
//! calls those, and sends what they hand back.
//!
//! Everything received is decoded and checked (version, run, step, sender); what fails is
//! counted and dropped. The process sleeps on one iceoryx2 listener between messages.

mod protocol;

use anyhow::{bail, Context, Result};
use msgs::board::{ControlGate, ProgressBoard};
use msgs::ipc::{self, Bus, Flow, Listener, Notifier, Publisher, Request, RunBus, Server, Subscriber, WaitStats, Waiter, Wake};
use msgs::layout::{ExchangeMsg, ExchangeRef, Stamp, StripHead, WindowMsg};
use msgs::progress::{completes, progress, Exchange};
use msgs::{hosts::TopicRoute, service, Control, Move, Role, RunConfig, Stamped, StepReport, TileId, ToOrchestrator, UavRequest};
use protocol::{drop_msg, drop_old, Held, PendingReport, Phase, Received, Sorted, Tile};
use std::time::{Duration, Instant};

use tracing::{info, warn};

/// How a place agent is started.
#[derive(Debug, Clone)]
pub struct AgentArgs {
    pub run: String,
    pub tile: TileId,
    /// How long to look for the run's orchestrator before giving up.
    pub connect_timeout: Duration,
}

/// Where the progress of a tile two away is read: its slot on this host's board, or, for a
/// tile on another host, its topic.
enum Progress {
    Board(usize),
    Topic(Subscriber<u64>),
}

struct Ports {
    server: Server<Stamped<UavRequest>, WindowMsg>,
    neighbours_pub: Publisher<ExchangeMsg>,
    report_pub: Publisher<ToOrchestrator>,
    control: Subscriber<Control>,
    /// Whether `control` holds anything new (read in its place: `msgs::board::ControlGate`).
    control_gate: ControlGate,
    /// Each neighbour's exchange port, with its slot on this host's progress board when it
    /// lives on this host (its progress is raised only after its exchange is sent, so a slot
    /// below the exchange collected means an empty port: it is not read).
    neighbour_subs: Vec<(TileId, Subscriber<ExchangeMsg>, Option<usize>)>,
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
    uav_events: UavEvents,
}

impl Ports {
    /// Connect every notifier to its listeners now, not at its first notification: the
    /// notifiers opened before the clock may have been opened before their listeners (the
    /// agents start side by side), and a tile notifies a UAV first when the UAV first
    /// enters it, which on a small tiling can be any step of the run. What connecting
    /// allocates counts with the notifiers' openings, not with the steps.
    fn connect_notifiers(&mut self) {
        let uavs = self.uav_events.notifiers.iter().flatten();
        let ((), n) = msgs::alloc::counted(|| {
            for n in self.neighbour_events.iter().chain([&self.orchestrator_event]).chain(uavs) {
                ipc::connect(n);
            }
        });
        self.uav_events.allocations += n;
    }
}

/// The notifiers that wake UAVs, indexed by UAV id: a lookup on the step path is one
/// load, not a hash of the id and a probe of a table. With them, how many were opened and
/// the allocations that took (iceoryx2 opens a service with some hundreds), kept apart
/// from the step's own.
#[derive(Default)]
struct UavEvents {
    notifiers: Vec<Option<Notifier>>,
    opened: u64,
    allocations: u64,
}

impl UavEvents {
    fn has(&self, k: u16) -> bool {
        self.notifiers.get(usize::from(k)).is_some_and(Option::is_some)
    }

    /// The notifier that wakes UAV `k`, opened the first time it is needed.
    fn get(&mut self, bus: &RunBus, k: u16) -> Result<&Notifier> {
        let i = usize::from(k);
        if self.notifiers.len() <= i {
            self.notifiers.resize_with(i + 1, || None);
        }
        let slot = &mut self.notifiers[i];
        if slot.is_none() {
            let (notifier, n) = msgs::alloc::counted(|| bus.notifier(&service::uav_event(k)));
            *slot = Some(notifier.context("uav notifier")?);
            self.opened += 1;
            self.allocations += n;
        }
        Ok(slot.as_ref().expect("opened above"))
    }
}

/// One tile's process: its protocol state, and what only the ports need.
struct Agent {
    run: u64,
    tile: Tile<Request<WindowMsg>>,
    messages: u64,
    /// The waiter's counters, as of the last wake.
    wait_stats: WaitStats,
    /// Reused for reading progress values.
    board_buf: Vec<Result<u64, msgs::WireError>>,
    /// The heads of the next exchange's strips, one per neighbour, and its moves (reused).
    strips: Vec<StripHead>,
    moves: Vec<Move>,
    /// Reused by `announce` and `receive_control`: no allocation per step.
    fresh: Vec<bool>,
    others: Vec<u64>,
    control: Vec<Result<Control, msgs::WireError>>,
    /// UAVs that may enter this tile with their next move (a neighbour's move ends within
    /// one move of it, `TileModel::approach`) that it has no notifier to yet: opened while
    /// the tile waits (`open_ahead`), a step before the UAV can ask, not when it serves
    /// them (a move that ends in the tile itself asks in the same step).
    arriving: Vec<u16>,
    /// The step report's box, reused (the report goes out by reference), and the vector of
    /// its last field dump.
    report_box: Option<Box<StepReport>>,
    spare_fields: Vec<msgs::CellFields>,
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
    let tile = Tile::new(cfg, id)?;
    let ports = open_ports(&bus, &tile.cfg, id, &tile.neighbours)?;
    let listener = bus.listener(&service::tile_event(id)).context("tile listener")?;
    let mut agent = Agent {
        run: bus.run,
        tile,
        messages: 0,
        wait_stats: WaitStats::default(),
        board_buf: Vec::new(),
        strips: Vec::new(),
        moves: Vec::new(),
        fresh: Vec::new(),
        others: Vec::new(),
        control: Vec::new(),
        arriving: Vec::new(),
        report_box: None,
        spare_fields: Vec::new(),
    };
    // the notifiers of the UAVs that start in the tile (or resume in it), before the clock
    // runs; on a small tiling those of every UAV, as every UAV links every tile
    // (`Tiling::links_all`): none is opened in the run
    let mut ports = ports;
    for &k in agent.tile.expected.keys() {
        ports.uav_events.get(&bus, k)?;
    }
    if agent.tile.cfg.tiling.links_all() {
        for k in 0..agent.tile.cfg.scenario.n_uavs() {
            ports.uav_events.get(&bus, k as u16)?;
        }
    }
    ipc::announce_ready(&config_client, &bus, Role::Place(id)).context("announcing readiness")?;
    // the run's policy once started up (see `ipc::set_sched`)
    ipc::set_sched(agent.tile.cfg.sched).with_context(|| format!("place agent {}", args.tile))?;
    info!(own = ?agent.tile.model.own(), neighbours = agent.tile.neighbours.len(), "ready");
    let (first, allocs) = (agent.tile.step, msgs::alloc::allocations());
    let (opened_before, opening_before) = (ports.uav_events.opened, ports.uav_events.allocations);
    let mut at_end = None;
    let result = agent.event_loop(&bus, &mut ports, listener, &mut at_end);
    // the step's own: those of opening notifiers to arriving UAVs apart
    let (opened, opening) = (ports.uav_events.opened - opened_before, ports.uav_events.allocations - opening_before);
    let allocations_per_step = msgs::alloc::per_step(allocs.map(|a| a + opening), at_end, agent.tile.step.saturating_sub(first));
    info!(
        step = agent.tile.step,
        dropped = agent.tile.dropped,
        ?allocations_per_step,
        notifiers_opened = opened,
        notifier_allocations = opening,
        "exiting"
    );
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
        control_gate: ControlGate::open(&bus.cfg.global.prefix.to_string()).with_context(|| c("control board"))?,
        neighbour_subs: neighbours
            .iter()
            .map(|&n| {
                let local = plan.is_none_or(|plan| plan.tile_host(n) == bus.host);
                Ok((n, bus.subscriber(&service::tile_neighbours(s, &cfg.tiling, n))?, local.then(|| cfg.tiling.slot(n))))
            })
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
        uav_events: UavEvents::default(),
    })
}

impl Agent {
    /// Sleep on the tile's listener; after every wake take in what arrived and advance as
    /// far as the protocol allows. The tick checks that the orchestrator lives.
    /// `at_end`: the allocations so far, read when the loop ends, before its listener is
    /// closed (the ports are the caller's).
    fn event_loop(&mut self, bus: &RunBus, ports: &mut Ports, listener: Listener, at_end: &mut Option<u64>) -> Result<()> {
        let mut waiter = Waiter::new(vec![listener], ipc::AGENT_TICK)?.with_idle_backoff(ipc::IDLE_TICK);
        let mut last_progress = Instant::now();
        let mut last_step = 0;
        let orchestrator = ipc::ProcessWatch::new(self.tile.cfg.orchestrator_pid);
        let end = waiter.run(|wake, stats| -> Result<Flow> {
            self.wait_stats = *stats;
            let tile = &self.tile;
            if wake == Wake::Tick {
                if !orchestrator.alive() {
                    bail!("tile {}: the orchestrator (pid {}) is gone; exiting", tile.id, tile.cfg.orchestrator_pid);
                }
                // the step is compared tick by tick: no clock read on the step path
                if tile.step != last_step {
                    last_step = tile.step;
                    last_progress = Instant::now();
                } else if last_progress.elapsed() > Duration::from_secs(10) && !matches!(tile.phase, Phase::Done { .. }) {
                    let (phase, expected, reports) = (tile.phase.name(), tile.expected.len(), tile.phase.reports().map_or(0, |r| r.len()));
                    warn!(step = tile.step, phase, expected, reports, "no progress for 10 s");
                    last_progress = Instant::now();
                }
            }
            let before = tile.at();
            self.pump(bus, ports)?;
            self.open_ahead(bus, ports)?;
            Ok(match (self.tile.shutdown, self.tile.at() != before) {
                (true, _) => Flow::Stop,
                (false, true) => Flow::Progressed,
                (false, false) => Flow::Continue,
            })
        });
        *at_end = msgs::alloc::allocations();
        if end? == Wake::Terminate {
            info!("termination requested");
        }
        Ok(())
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
            let before = self.tile.at();
            self.receive(p, read_control)?;
            let reported = self.advance(bus, p)?;
            if self.tile.shutdown || (!reported && self.tile.at() == before) {
                return Ok(());
            }
            read_control = reported;
        }
    }

    fn receive(&mut self, p: &mut Ports, read_control: bool) -> Result<()> {
        if read_control {
            self.receive_control(p)?;
        }
        match self.tile.phase {
            Phase::Serve { .. } => self.receive_requests(p),
            Phase::Exchange { .. } => self.receive_neighbours(p, Exchange::Step),
            Phase::Halo => self.receive_neighbours(p, Exchange::Halo),
            Phase::Done { .. } => Ok(()),
        }
    }

    fn receive_control(&mut self, p: &mut Ports) -> Result<()> {
        // A report published before this point is seen by an orchestrator that publishes the
        // clock and then looks at the reports, or this read sees its clock (see the
        // supervisor's `advance_clock`).
        std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
        if !p.control_gate.moved() {
            return Ok(());
        }
        let mut ctl = std::mem::take(&mut self.control);
        p.control.drain(self.run, &mut ctl)?;
        for c in ctl.drain(..) {
            self.messages += 1;
            match c {
                Ok(Control::RunUntil(s)) => {
                    if self.tile.run_until == 0 {
                        // The clock starts: every agent is up, with its listeners.
                        p.connect_notifiers();
                    }
                    self.tile.run_until = self.tile.run_until.max(s);
                }
                Ok(Control::Shutdown) => self.tile.shutdown = true,
                Ok(Control::Locate(k)) => self.locate(p, k)?,
                Ok(Control::Lost(k)) => self.tile.lose(k),
                Ok(Control::Rollback { epoch, step }) => {
                    if self.tile.rollback(epoch, step)? {
                        self.publish_exchange(p, Exchange::Halo, step, false)?;
                        info!(epoch, step, "rolled back");
                    }
                }
                Err(e) => self.tile.drop_msg("control", e),
            }
        }
        self.control = ctl;
        Ok(())
    }

    /// Read the neighbours' ports into the inbox, except those whose message of the current
    /// `exchange` is held already (what they sent since waits in their port). A message of an
    /// earlier epoch, or of an exchange this tile is past, is dropped; one of a later epoch is
    /// kept (its sender rolled back first).
    fn receive_neighbours(&mut self, p: &Ports, exchange: Exchange) -> Result<()> {
        let (run, me, at) = (self.run, self.tile.id, self.tile.cursor());
        let (epoch, step) = (at.epoch, at.step);
        let tile = &mut self.tile;
        let (messages, arriving) = (&mut self.messages, &mut self.arriving);
        let approach = tile.model.approach();
        let want = progress(epoch, step, exchange);
        for (from, sub, slot) in &p.neighbour_subs {
            if tile.inbox.contains_key(&(epoch, exchange, step, *from)) {
                continue;
            }
            // a neighbour on this host that has not published the exchange yet: its port
            // holds nothing to collect (what it holds of older epochs waits there), and an
            // empty receive touches a dozen cold lines of iceoryx2's state
            if slot.is_some_and(|s| p.board.read(s) < want) {
                continue;
            }
            // up to the message of the exchange collected: what came after it stays queued
            // (a neighbour is at most one exchange ahead), and no receive finds the port empty
            sub.take_while(|bytes| {
                *messages += 1;
                // decoded into a vector handed back after use: no allocation
                let m = match ExchangeRef::parse_with(run, bytes, tile.spare_moves()) {
                    Ok(m) => m,
                    Err(e) => {
                        drop_msg(&mut tile.dropped, "exchange", e);
                        return true;
                    }
                };
                let e = m.epoch;
                let key = (e, m.exchange, m.step, *from);
                let sorted = at.sort(*from, m.from, e, m.exchange, m.step);
                // the strips to keep with the message in the inbox, or none: it is dropped
                let kept = match sorted {
                    // sent before a roll-back: expected while a neighbour recovers, counted only
                    Sorted::Old => {
                        drop_old(&mut tile.dropped, "exchange", format!("of epoch {e} (now {epoch})"));
                        None
                    }
                    // nothing reads the halo until this tile moves on: the strips go in now
                    Sorted::Collecting => {
                        arriving.extend(m.moves.iter().filter(|mv| approach.contains(mv.to) && !p.uav_events.has(mv.uav)).map(|mv| mv.uav));
                        for s in m.strips_for(me) {
                            match s {
                                Ok(s) if tile.model.apply_strip_ref(&s) => {}
                                Ok(_) => drop_msg(&mut tile.dropped, "strip", format!("from {from} does not fit the halo")),
                                Err(e) => drop_msg(&mut tile.dropped, "strip", format!("from {from}: {e}")),
                            }
                        }
                        Some(Vec::new())
                    }
                    // copied into strips handed back: no allocation
                    Sorted::Later => match tile.keep_strips(m.strips_for(me)) {
                        Ok(strips) => Some(strips),
                        Err(e) => {
                            drop_msg(&mut tile.dropped, "strip", format!("from {from}: {e}"));
                            None
                        }
                    },
                    Sorted::Stray => {
                        drop_msg(
                            &mut tile.dropped,
                            "exchange",
                            format!("{:?} from {} for step {} on the port of {from} (at step {step})", m.exchange, m.from, m.step),
                        );
                        None
                    }
                };
                match kept {
                    Some(strips) => {
                        tile.inbox.insert(key, Received { moves: m.moves, strips });
                    }
                    None => tile.give_back(m.moves),
                }
                // the message collected ends the reading of this port
                sorted != Sorted::Collecting
            })?;
        }
        Ok(())
    }

    /// Publish this tile's message of `exchange` at `step`, with its strips (the phase that
    /// collects the neighbours' messages of it is set already: see [`Tile::cursor`]).
    /// `with_moves`: the moves of the step (the reports of `Exchange`), or none (`Halo`).
    fn publish_exchange(&mut self, p: &mut Ports, exchange: Exchange, step: u32, with_moves: bool) -> Result<()> {
        // the strips of the tile as it is: S(step - 1) before a step, S(step) after a roll-back
        let t = &self.tile;
        t.model.strip_heads_into(&t.cfg.tiling, &t.neighbours, &mut self.strips);
        let mut moves = std::mem::take(&mut self.moves);
        moves.clear();
        if with_moves {
            moves.extend(t.phase.reports().into_iter().flat_map(|r| r.values()));
        }
        let stamp = Stamp { run: self.run, epoch: t.epoch, step };
        // the cells go from the fields straight into the loaned sample
        let sent = p.neighbours_pub.send_exchange(stamp, exchange, t.id, &moves, &t.model.strips(&self.strips));
        self.moves = moves;
        sent?;
        self.messages += 1;
        self.announce(p, exchange, step)
    }

    /// After publishing `exchange` at `step`: write this tile's progress, then wake each
    /// neighbour whose input for that exchange is now complete, and only those
    /// ([`msgs::progress`]). Whether a neighbour has published shows in its own port (read
    /// here, after the fence: its sample is sent before its progress is written); the boards
    /// are read only for the tiles two away that are no neighbours of this one.
    fn announce(&mut self, p: &Ports, exchange: Exchange, step: u32) -> Result<()> {
        let mine = progress(self.tile.epoch, step, exchange);
        p.board.raise(p.slot, mine);
        if let Some(topic) = &p.progress {
            topic.send(self.run, &mine)?;
        }
        std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
        self.receive_neighbours(p, exchange)?;
        let tile = &mut self.tile;
        let epoch = tile.epoch;
        let inbox = &tile.inbox;
        let published = |n: TileId| if inbox.contains_key(&(epoch, exchange, step, n)) { mine } else { 0 };
        // Read lazily: a neighbour that has not published this exchange rules itself out
        // before its own neighbours are read.
        let fresh = &mut self.fresh;
        fresh.clear();
        fresh.resize(p.boards.len(), false);
        let (run, dropped, buf, neighbours) = (self.run, &mut tile.dropped, &mut self.board_buf, &tile.neighbours);
        let mut read = |t: &TileId| -> Result<u64> {
            if neighbours.contains(t) {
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
        for (i, &n) in neighbours.iter().enumerate() {
            let theirs = published(n);
            if theirs < mine {
                continue;
            }
            let others = &mut self.others;
            others.clear();
            for m in &p.second[i] {
                others.push(read(m)?);
            }
            if completes(mine, theirs, others.iter().copied()) {
                ipc::notify(&p.neighbour_events[i]);
            }
        }
        Ok(())
    }

    /// Open the notifier of one UAV about to arrive (see `arriving`), if any: called once
    /// the tile can go no further, so that it never delays a step.
    fn open_ahead(&mut self, bus: &RunBus, p: &mut Ports) -> Result<()> {
        while let Some(k) = self.arriving.pop() {
            if !p.uav_events.has(k) {
                p.uav_events.get(bus, k)?;
                tracing::debug!(uav = k, "opened the notifier of an arriving UAV");
                return Ok(());
            }
        }
        Ok(())
    }

    /// Say where UAV `k` resumes, if this tile knows (see [`Tile::locate`]).
    fn locate(&mut self, p: &mut Ports, k: u16) -> Result<()> {
        if let Some((step, state)) = self.tile.locate(k) {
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
                Err(e) => bail!("tile {}: receiving requests: {e}", self.tile.id),
            };
            self.messages += 1;
            let tile = &mut self.tile;
            match req {
                Ok(s) if s.epoch != tile.epoch => tile.drop_msg("request", format!("of epoch {} (now {})", s.epoch, tile.epoch)),
                Ok(Stamped { body: UavRequest::Query { step, state }, .. }) => tile.early.push(Held { step, state, reply: active }),
                Ok(Stamped { body: UavRequest::Report(m), .. }) => {
                    tile.take_report(m);
                }
                Ok(Stamped { body: UavRequest::Advance(m), .. }) => tile.take_advance(m, active),
                Err(e) => tile.drop_msg("request", e),
            }
        }
    }

    /// Move through the phases as far as what has arrived allows; whether a step report
    /// went out:
    ///
    /// ```text
    /// Serve(t)    --clock allows t, every expected UAV reported--> publish Step(t)     --> Exchange(t)
    ///             (then, or as soon as its windows are served, StepReport(t-1) goes out)
    /// Exchange(t) --every neighbour's Step(t)--> strips into the halo, step the model  --> Serve(t+1) | Done
    /// Halo(s)     --every neighbour's Halo(s)--> strips into the halo                  --> Serve(s+1) | Done
    /// Done        --> StepReport of the last step, if it waits
    /// ```
    /// (`rollback` to `s` puts any phase to `Halo(s)`, after publishing its own.)
    fn advance(&mut self, bus: &RunBus, p: &mut Ports) -> Result<bool> {
        let mut reported = false;
        loop {
            let moved_on = match self.tile.phase {
                Phase::Done { .. } => {
                    if let Some(r) = self.tile.take_pending_report() {
                        self.publish_report(p, r)?;
                        reported = true;
                    }
                    false
                }
                Phase::Serve { .. } => {
                    let (moved_on, report) = self.serve(bus, p)?;
                    reported |= report;
                    moved_on
                }
                Phase::Exchange { .. } => self.tile.update(),
                Phase::Halo => self.tile.take_halo(),
            };
            if !moved_on {
                return Ok(reported);
            }
        }
    }

    /// `Serve`: answer the queries of step `t`; once every expected UAV has reported, pass
    /// the moves on to the neighbours, with the strips of `S(t-1)`. The report of `t-1` goes
    /// out after this step's windows (and after the exchange, if the step is complete): the
    /// UAVs wait for the windows, the orchestrator is `lookahead` steps behind. Whether the
    /// phase moved on, and whether a report went out.
    fn serve(&mut self, bus: &RunBus, p: &mut Ports) -> Result<(bool, bool)> {
        let report = self.tile.take_pending_report();
        let moved_on = self.tile.clock_allows() && {
            self.serve_queries(bus, p)?;
            self.tile.finish_serving() && {
                self.publish_exchange(p, Exchange::Step, self.tile.step, true)?;
                true
            }
        };
        let reported = report.is_some();
        if let Some(r) = report {
            self.publish_report(p, r)?;
        }
        Ok((moved_on, reported))
    }

    /// Answer the queries for the current step; keep those for later steps.
    fn serve_queries(&mut self, bus: &RunBus, p: &mut Ports) -> Result<()> {
        let (run, epoch, messages) = (self.run, self.tile.epoch, &mut self.messages);
        self.tile.serve_queries(|state, w, active| {
            // The notifier first (opening one takes up to a millisecond): the window and its
            // notification go out back to back, so the UAV's tick can hardly fall between.
            if !p.uav_events.has(state.uav) {
                // not foreseen (`arriving`): a first window, a restart, a jump
                tracing::debug!(uav = state.uav, "opened the notifier of a UAV while serving it");
            }
            let n = p.uav_events.get(bus, state.uav)?;
            if let Err(e) = active.respond_window(run, epoch, w) {
                // the UAV died since it asked; its replacement will ask again
                warn!(uav = state.uav, %e, "window not delivered");
            }
            ipc::notify(n);
            drop(active);
            *messages += 1;
            Ok(())
        })
    }

    fn publish_report(&mut self, p: &mut Ports, r: PendingReport) -> Result<()> {
        let PendingReport { step: t, moves, out } = r;
        let tile = &mut self.tile;
        let cfg = &tile.cfg;
        let dump = cfg.dump_steps.binary_search(&t).is_ok();
        let report = StepReport {
            step: t,
            tile: tile.id,
            moves,
            events: out.events,
            covered_free: out.covered_free,
            found: out.found,
            fields: dump.then(|| {
                let mut v = std::mem::take(&mut self.spare_fields);
                tile.model.fields_into(&mut v);
                v
            }),
            dropped: tile.dropped,
            messages: self.messages + 1,
            wakeups: self.wait_stats.wakeups,
            healed: self.wait_stats.healed as u32,
            // lent for the encoding, given back below
            checkpoint: match (cfg.checkpoints, tile.snapshots.back_mut()) {
                (true, Some(s)) if s.step == t => Some(std::mem::take(&mut s.cp)),
                _ => None,
            },
        };
        let boxed = match self.report_box.take() {
            Some(mut b) => {
                *b = report;
                b
            }
            None => Box::new(report),
        };
        let msg = ToOrchestrator::Step { epoch: tile.epoch, report: boxed };
        let sent = p.report_pub.send(self.run, &msg);
        // the checkpoint, the moves' vector and the box come back for later steps
        let ToOrchestrator::Step { report: mut boxed, .. } = msg else { unreachable!("built above") };
        if let (Some(cp), Some(s)) = (boxed.checkpoint.take(), tile.snapshots.back_mut().filter(|s| s.step == t)) {
            s.cp = cp;
        }
        tile.give_back(std::mem::take(&mut boxed.moves));
        tile.model.give_back_events(std::mem::take(&mut boxed.events));
        if let Some(f) = boxed.fields.take() {
            self.spare_fields = f;
        }
        self.report_box = Some(boxed);
        sent?;
        self.messages += 1;
        // The orchestrator needs waking only every half lookahead, and when this tile is
        // about to wait for the clock.
        let half = (tile.cfg.lookahead / 2).max(1);
        if t.is_multiple_of(half) || t >= tile.run_until || t == tile.cfg.steps {
            ipc::notify(&p.orchestrator_event);
        }
        Ok(())
    }
}
