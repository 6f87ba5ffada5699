//! The uav-agent process: a thin iceoryx2 adapter around [`act`].
//!
//! Per step the UAV wakes once: the window of step `t` arrives from the place agent that
//! owns its cell; it decides, reports the move to that place agent, and asks the owner of
//! its new cell for the window of `t+1` (one `Advance` request when that is the same tile). It never talks to other UAVs, and to no place
//! agent but the one owning its current cell. Every query has a deadline: a place agent
//! that stopped answering (a killed server still looks connected) ends the UAV with an
//! error the orchestrator reports.
//!
//! Navigation (Section 5): the leader publishes its state after every step on its own
//! broadcast service (`swarm/leader`, with history for followers that join late) and wakes
//! the followers; a follower decides step `t` once it has both its window and the leader's
//! state after `t-1`.
//!
//! The states of one UAV ([`Phase`]), and what moves it on:
//!
//! ```text
//! Idle ──first RunUntil──▶ Ready ──query sent──▶ Querying ──window──▶ Served
//! Served ──beacon of t-1 (if a follower)──▶ decide t, report ──▶ Ready (t+1) | Finished
//! a restarted UAV starts in Ready; Rollback{epoch > own} ──▶ Ready (the step after it)
//! Shutdown, SIGINT, SIGTERM ──▶ exit 0;  orchestrator gone, no window in time ──▶ exit 1
//! ```

use crate::{act, Brain, Route};
use anyhow::{anyhow, bail, Context, Result};
use msgs::ipc::{self, Bus, Client, Flow, Notifier, Publisher, Reply, RunBus, Subscriber, WaitStats, Waiter, Wake};
use msgs::layout::{WindowMsg, WindowRef};
use msgs::{service, Beacon, Control, Nav, Role, RunConfig, Stamped, Strategy, TileId, UavRequest, UavState, Window};
use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

#[derive(Debug, Clone)]
pub struct AgentArgs {
    pub run: String,
    pub id: u16,
    pub connect_timeout: Duration,
    /// How long a query may wait for its window (time the process spent stopped, as under
    /// Ctrl-Z, does not count).
    pub request_timeout: Duration,
}

/// The ports to one place agent, opened the first time the UAV is in its tile.
struct Link {
    client: Client<Stamped<UavRequest>, WindowMsg>,
    event: Notifier,
}

/// Where one UAV is in its step.
enum Phase {
    /// Waiting for the clock to start (every server exists by then).
    Idle,
    /// About to ask the owner of its cell for the window of `step`.
    Ready,
    /// The query is pending at `tile`; `asked` is when, on the pause-free clock.
    Querying { pending: Reply<WindowMsg>, tile: TileId, asked: Duration },
    /// The window of `step` is here (in [`Uav::window`]); a follower may still wait for the
    /// leader's beacon.
    Served { tile: TileId, since: Instant },
    /// Every step is decided; waiting for `Shutdown`.
    Finished,
}

/// The leader's radio (leader) or receiver of it (followers).
// One per process: the size of the leader's ports does not matter.
#[allow(clippy::large_enum_variant)]
enum Radio {
    None,
    Leader { publisher: Publisher<Stamped<Beacon>>, event: Notifier },
    Follower { subscriber: Subscriber<Stamped<Beacon>> },
}

/// The protocol state of one UAV.
struct Uav {
    id: u16,
    cfg: RunConfig,
    run: u64,
    request_timeout: Duration,
    brain: Brain,
    route: Option<Route>,
    phase: Phase,
    /// The step being decided, and the state after the step before it.
    step: u32,
    state: UavState,
    epoch: u32,
    /// The state after each recent step: what a roll-back returns to.
    history: VecDeque<(u32, UavState)>,
    /// The leader's state after each step, as broadcast; after step 0 everyone knows it.
    beacons: BTreeMap<u32, Option<Nav>>,
    leader_lost: bool,
    links: Links,
    radio: Radio,
    control: Subscriber<Control>,
    /// Whether `control` holds anything new (read in its place: `msgs::board::ControlGate`).
    control_gate: msgs::board::ControlGate,
    /// Reused by `on_control` and `on_beacons`: no allocation per step.
    control_buf: Vec<Result<Control, msgs::WireError>>,
    beacon_buf: Vec<Result<Stamped<Beacon>, msgs::WireError>>,
    dropped: u32,
    /// The window being decided, copied out of its response (the sample goes back to the
    /// tile at once; a follower may hold the window while it waits for the beacon). Its
    /// vectors are reused: no allocation once they have grown.
    window: Window,
    stats: WaitStats,
    /// Where this UAV's healed wake-ups reach the orchestrator, and how many it has added.
    heals: (msgs::board::ProgressBoard, u64),
    started: Instant,
    /// When the last clock message (`RunUntil`) came, on [`Uav::clock`]: a query's timeout
    /// counts from it too. The orchestrator repeats the clock while it replaces agents, so a
    /// swarm that waits for a slow replacement is not taken for a lost window.
    last_clock: Duration,
    /// The orchestrator, looked at on every tick.
    orchestrator: ipc::ProcessWatch,
}

pub fn run(args: AgentArgs) -> Result<()> {
    let span = tracing::info_span!("uav", id = args.id);
    let _g = span.enter();
    let bus = Bus::new(&args.run, &format!("uav-{}", args.id)).with_context(|| format!("joining run {}", args.run))?;
    let (cfg, config_client) =
        ipc::fetch_config(&bus, Role::Uav(args.id), args.connect_timeout).with_context(|| format!("uav {}: run {}", args.id, args.run))?;
    let n = cfg.scenario.n_uavs();
    if args.id as usize >= n {
        bail!("uav {} does not exist: the scenario has {n} UAVs (ids 0..{})", args.id, n.saturating_sub(1));
    }
    let home = cfg.plan().uav_host(args.id);
    if bus.host != home {
        bail!("uav {}: it lives on host {home}, not on host {} ({})", args.id, bus.host, ipc::HOST_VAR);
    }
    let bus = bus.for_run(&cfg);
    let control = (
        bus.subscriber(&service::control()).context("control subscriber")?,
        msgs::board::ControlGate::open(&bus.cfg.global.prefix.to_string()).context("control board")?,
    );
    let mut listeners = vec![bus.listener(&service::uav_event(args.id)).context("uav listener")?];
    let navigates = cfg.scenario.navigates();
    let radio = match (navigates, args.id == 0) {
        (false, _) => Radio::None,
        (true, true) => Radio::Leader {
            publisher: bus.publisher(&service::leader_beacon()).context("leader beacon publisher")?,
            event: bus.notifier(&service::leader_event()).context("leader event notifier")?,
        },
        (true, false) => {
            listeners.push(bus.listener(&service::leader_event()).context("leader event listener")?);
            Radio::Follower { subscriber: bus.subscriber(&service::leader_beacon()).context("leader beacon subscriber")? }
        }
    };
    let sched = cfg.sched;
    let heals = msgs::board::ProgressBoard::open_heals(&bus.cfg.global.prefix.to_string(), cfg.scenario.n_uavs()).context("heal board")?;
    let mut uav = Uav::new(&args, cfg, bus.run, control, radio, heals);
    // on a small tiling, the ports to every tile before the clock: none opened in the run
    if uav.cfg.tiling.links_all() {
        uav.link_all(&bus)?;
    }
    ipc::announce_ready(&config_client, &bus, Role::Uav(args.id)).context("announcing readiness")?;
    // the run's policy once started up (see `ipc::set_sched`)
    ipc::set_sched(sched).with_context(|| format!("uav {}", args.id))?;
    // A (re)started leader says where it is, for followers that wait on it.
    uav.publish_beacon(uav.step - 1)?;
    let mut waiter = Waiter::new(listeners, ipc::AGENT_TICK)?.with_idle_backoff(ipc::IDLE_TICK);
    let (first, allocs) = (uav.step, msgs::alloc::allocations());
    let end = waiter.run(|wake, stats| uav.on_wake(&bus, wake, stats))?;
    // the step's own allocations: those of opening and closing links to tiles apart
    let opened = uav.links.1;
    let allocations_per_step =
        msgs::alloc::per_step(allocs.map(|a| a + opened.allocations), msgs::alloc::allocations(), uav.step.saturating_sub(first));
    info!(
        step = uav.step,
        dropped = uav.dropped,
        ?allocations_per_step,
        links_opened = opened.links,
        link_allocations = opened.allocations,
        "exiting"
    );
    if end == Wake::Terminate {
        info!("termination requested");
    }
    Ok(())
}

impl Uav {
    fn new(
        args: &AgentArgs,
        cfg: RunConfig,
        run: u64,
        control: (Subscriber<Control>, msgs::board::ControlGate),
        radio: Radio,
        heals: msgs::board::ProgressBoard,
    ) -> Uav {
        let starts = msgs::start_states_of(&cfg.scenario);
        let (step, state) = cfg.resume.unwrap_or((1, starts[args.id as usize]));
        let route = (cfg.scenario.strategy == Strategy::Exhaustive).then(|| Route::plan(&cfg.scenario, args.id));
        Uav {
            id: args.id,
            run,
            request_timeout: args.request_timeout,
            brain: Brain::from_scenario(&cfg.scenario),
            route,
            // A restarted UAV joins a running clock.
            phase: match cfg.resume {
                Some((step, _)) if step > cfg.steps => Phase::Finished,
                Some(_) => Phase::Ready,
                None => Phase::Idle,
            },
            step,
            state,
            epoch: cfg.epoch,
            history: VecDeque::from([(step - 1, state)]),
            beacons: BTreeMap::from([(0, starts[0].nav)]),
            leader_lost: false,
            links: Links::default(),
            radio,
            control: control.0,
            control_gate: control.1,
            control_buf: Vec::new(),
            beacon_buf: Vec::new(),
            dropped: 0,
            window: msgs::empty_window(),
            stats: WaitStats::default(),
            heals: (heals, 0),
            started: Instant::now(),
            last_clock: Duration::ZERO,
            orchestrator: ipc::ProcessWatch::new(cfg.orchestrator_pid),
            cfg,
        }
    }

    fn on_wake(&mut self, bus: &RunBus, wake: Wake, stats: &WaitStats) -> Result<Flow> {
        self.stats = *stats;
        if stats.healed > self.heals.1 {
            self.heals.0.add(self.id as usize, stats.healed - self.heals.1);
            self.heals.1 = stats.healed;
        }
        if wake == Wake::Tick {
            if !self.orchestrator.alive() {
                bail!("uav {}: the orchestrator (pid {}) is gone; exiting (dropped {})", self.id, self.cfg.orchestrator_pid, self.dropped);
            }
            // deliver the beacon history to followers that joined since (restarts)
            if let Radio::Leader { publisher, .. } = &self.radio {
                publisher.update_connections();
            }
        }
        if self.on_control()? == Flow::Stop {
            return Ok(Flow::Stop);
        }
        self.on_beacons()?;
        let before = (self.step, std::mem::discriminant(&self.phase));
        self.advance(bus)?;
        if matches!(self.phase, Phase::Querying { .. }) {
            self.open_ahead(bus)?;
        }
        Ok(if (self.step, std::mem::discriminant(&self.phase)) != before { Flow::Progressed } else { Flow::Continue })
    }

    /// Control messages: the clock, roll-backs, the leader's loss, shutdown.
    fn on_control(&mut self) -> Result<Flow> {
        if !self.control_gate.moved() {
            return Ok(Flow::Continue);
        }
        let mut ctl = std::mem::take(&mut self.control_buf);
        self.control.drain(self.run, &mut ctl)?;
        // drained by `take_control`, whether it stops early or not
        let flow = self.take_control(&mut ctl);
        self.control_buf = ctl;
        flow
    }

    fn take_control(&mut self, ctl: &mut Vec<Result<Control, msgs::WireError>>) -> Result<Flow> {
        let now = self.clock();
        for c in ctl.drain(..) {
            match c {
                Ok(Control::RunUntil(_)) => {
                    self.last_clock = now;
                    if matches!(self.phase, Phase::Idle) {
                        self.phase = Phase::Ready;
                    }
                }
                // The leader is gone for good (`--no-respawn`): no beacon will come; its
                // followers stop following and detect (when depends on timing, as every
                // no-respawn loss does).
                Ok(Control::Lost(0)) if matches!(self.radio, Radio::Follower { .. }) => {
                    if !self.leader_lost {
                        warn!(step = self.step, "the leader is lost; following ends");
                    }
                    self.leader_lost = true;
                }
                Ok(Control::Locate(_) | Control::Lost(_)) => {}
                Ok(Control::Rollback { epoch, step }) if epoch > self.epoch => self.rollback(epoch, step)?,
                Ok(Control::Rollback { .. }) => {}
                Ok(Control::Shutdown) => {
                    info!(step = self.step, "shutdown");
                    return Ok(Flow::Stop);
                }
                Err(e) => {
                    self.dropped += 1;
                    warn!(%e, "dropped a control message");
                }
            }
        }
        Ok(Flow::Continue)
    }

    fn rollback(&mut self, epoch: u32, r: u32) -> Result<()> {
        let Some(&(_, s)) = self.history.iter().find(|(t, _)| *t == r) else {
            let have: Vec<u32> = self.history.iter().map(|(t, _)| *t).collect();
            bail!("uav {}: cannot roll back to step {r}: states of steps {have:?} only", self.id);
        };
        info!(epoch, step = r, "rolled back");
        self.epoch = epoch;
        self.state = s;
        self.step = r + 1;
        self.history.retain(|(t, _)| *t <= r);
        self.phase = if self.step > self.cfg.steps { Phase::Finished } else { Phase::Ready };
        Ok(())
    }

    fn on_beacons(&mut self) -> Result<()> {
        let Radio::Follower { subscriber } = &self.radio else { return Ok(()) };
        let mut got = std::mem::take(&mut self.beacon_buf);
        subscriber.drain(self.run, &mut got)?;
        for b in got.drain(..) {
            match b {
                // The leader is deterministic: a beacon of any epoch holds the same state.
                Ok(b) => {
                    self.beacons.insert(b.body.step, b.body.nav);
                }
                Err(e) => {
                    self.dropped += 1;
                    warn!(%e, "dropped a beacon");
                }
            }
        }
        self.beacon_buf = got;
        let keep = self.step.saturating_sub(self.cfg.lookahead + 16);
        self.beacons.retain(|&t, _| t >= keep);
        Ok(())
    }

    /// Move through the phases as far as what has arrived allows.
    fn advance(&mut self, bus: &RunBus) -> Result<()> {
        loop {
            let next = match std::mem::replace(&mut self.phase, Phase::Idle) {
                Phase::Ready => self.query(bus)?,
                Phase::Querying { pending, tile, asked } => self.await_window(pending, tile, asked)?,
                Phase::Served { tile, since } => self.decide(bus, tile, since)?,
                idle_or_finished => {
                    self.phase = idle_or_finished;
                    return Ok(());
                }
            };
            let (phase, moved_on) = next;
            self.phase = phase;
            if !moved_on {
                return Ok(());
            }
        }
    }

    /// The pause-free clock: time since the process started, minus time it was stopped.
    fn clock(&self) -> Duration {
        self.started.elapsed().saturating_sub(self.stats.paused)
    }

    /// Ask the owner of the UAV's cell for the window of `step`.
    fn query(&mut self, bus: &RunBus) -> Result<(Phase, bool)> {
        let tile = self.cfg.tiling.owner(self.state.cell);
        let l = self.links.get(bus, &self.cfg.scenario, tile)?;
        let body = Stamped { epoch: self.epoch, body: UavRequest::Query { step: self.step, state: self.state } };
        let pending = l.client.request(self.run, &body)?;
        ipc::notify(&l.event);
        Ok((Phase::Querying { pending, tile, asked: self.clock() }, true))
    }

    fn await_window(&mut self, pending: Reply<WindowMsg>, tile: TileId, asked: Duration) -> Result<(Phase, bool)> {
        let mut served = false;
        let (run, epoch, id, step) = (self.run, self.epoch, self.id, self.step);
        let (window, dropped) = (&mut self.window, &mut self.dropped);
        pending
            .receive_bytes(|bytes| match WindowRef::parse(run, bytes) {
                // read where it lies, copied once into the reused window
                Ok(w) if w.epoch == epoch && w.uav == id && w.step == step => {
                    w.copy_into(window);
                    served = true;
                }
                // iceoryx2 delivers a response by connection slot: one a tile still sent to a
                // UAV that died can reach the client that took over its slot (docs/upstream-
                // iceoryx2-response-slot.md); it is not this UAV's window
                Ok(w) if w.epoch == epoch => {
                    *dropped += 1;
                    warn!(uav = w.uav, step = w.step, "dropped a window for another UAV or step");
                }
                Ok(w) => {
                    *dropped += 1;
                    warn!(epoch = w.epoch, "dropped a window of another epoch");
                }
                Err(e) => {
                    *dropped += 1;
                    warn!(%e, "dropped a window");
                }
            })
            .map_err(|e| anyhow!("window from tile {tile}: {e}"))?;
        match served {
            true => Ok((Phase::Served { tile, since: Instant::now() }, true)),
            false if self.clock().saturating_sub(asked.max(self.last_clock)) > self.request_timeout => bail!(
                "uav {}: place agent {tile} did not answer the query for step {} within {:?}",
                self.id,
                self.step,
                self.request_timeout
            ),
            false => Ok((Phase::Querying { pending, tile, asked }, false)),
        }
    }

    /// Decide the step once the leader's state after the step before is known (followers),
    /// report the move to the tile that served the window, and move on.
    fn decide(&mut self, bus: &RunBus, tile: TileId, since: Instant) -> Result<(Phase, bool)> {
        let step = self.step;
        let needs_beacon = matches!(self.radio, Radio::Follower { .. }) && self.state.nav.is_some();
        let leader = match self.beacons.get(&(step - 1)) {
            _ if !needs_beacon => Some(None),
            Some(b) => Some(*b),
            None if self.leader_lost => Some(None),
            None => None,
        };
        let Some(leader) = leader else {
            if since.elapsed() > Duration::from_secs(10) {
                warn!(step, "still waiting for the leader's state after step {}", step - 1);
                return Ok((Phase::Served { tile, since: Instant::now() }, false));
            }
            return Ok((Phase::Served { tile, since }, false));
        };
        let m = act(&self.brain, self.route.as_ref(), &self.window, self.state, step, leader.as_ref())
            .with_context(|| format!("uav {} step {step}", self.id))?;
        let l = self.links.get(bus, &self.cfg.scenario, tile)?;
        self.state = m.state_after();
        let last = step == self.cfg.steps;
        let dies = step == self.cfg.lose_at && self.cfg.lose_uavs.contains(&self.id);
        // The new cell usually lies in the tile that served the window: then one request
        // reports the move and asks for the next window, and one notification wakes the tile.
        let advance = !last && !dies && self.cfg.tiling.owner(self.state.cell) == tile;
        let next = if advance {
            let pending = l.client.request(self.run, &Stamped { epoch: self.epoch, body: UavRequest::Advance(m) })?;
            ipc::notify(&l.event);
            Phase::Querying { pending, tile, asked: self.clock() }
        } else {
            drop(l.client.request(self.run, &Stamped { epoch: self.epoch, body: UavRequest::Report(m) })?);
            ipc::notify(&l.event);
            Phase::Ready
        };
        debug!(step, to = %m.to, mode = m.mode.name(), "moved");
        self.publish_beacon(step)?;
        self.history.push_back((step, self.state));
        while self.history.len() > self.cfg.history_len() {
            self.history.pop_front();
        }
        if dies {
            // A planned failure (--lose-uavs): die like a crash, after this step.
            warn!(step, "planned loss: this UAV dies now");
            ipc::kill_self();
        }
        if last {
            return Ok((Phase::Finished, false));
        }
        self.step += 1;
        Ok((next, true))
    }

    /// While the UAV waits for its window: open the ports to one tile it may enter with its
    /// next move (the owner of a cell next to its own) that it has none to yet, so that the
    /// step after never waits for them (opening costs about a millisecond of files and
    /// mappings). One a wake-up, and none when every such tile is linked.
    fn open_ahead(&mut self, bus: &RunBus) -> Result<()> {
        let (c, map) = (self.state.cell, self.cfg.scenario.bounds());
        let next = (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| c.offset(dx, dy)))
            .filter(|n| map.contains(*n))
            .map(|n| self.cfg.tiling.owner(n))
            .find(|t| !self.links.has(*t));
        if let Some(t) = next {
            self.links.open_ahead(bus, &self.cfg.scenario, t)?;
            debug!(tile = %t, "opened the ports to a tile ahead");
        }
        Ok(())
    }

    /// Open the ports to every tile of the run not linked yet ([`msgs::Tiling::links_all`]).
    fn link_all(&mut self, bus: &RunBus) -> Result<()> {
        let tiles: Vec<TileId> = self.cfg.tiling.tiles().filter(|t| !self.links.has(*t)).collect();
        for t in tiles {
            self.links.open_ahead(bus, &self.cfg.scenario, t)?;
        }
        debug!(links = self.links.0.len(), "linked every tile");
        Ok(())
    }

    fn publish_beacon(&self, step: u32) -> Result<()> {
        if let Radio::Leader { publisher, event } = &self.radio {
            publisher.send(self.run, &Stamped { epoch: self.epoch, body: Beacon { step, nav: self.state.nav } })?;
            ipc::notify(event);
        }
        Ok(())
    }
}

/// The ports to the tiles this UAV used last, newest first. A UAV needs two at a time
/// (the tile that served its window and the owner of its new cell). Opening them costs
/// about a millisecond (files, mappings), so the last [`msgs::grid::LINKED_TILES`] (16) are
/// kept: more than a 3x3 block of tiles, within which a UAV crosses borders back and forth
/// without opening anything, and every tile of a tiling of up to 4x4, which a UAV links
/// before the clock ([`msgs::Tiling::links_all`]). Older ones are closed, so that a tile's
/// server only ever has the nearby UAVs as clients and shared memory stays bounded however
/// long the run.
#[derive(Default)]
struct Links(Vec<(TileId, Link)>, Opened);

/// The links opened so far, and the allocations opening and closing them took (iceoryx2
/// opens a service with some thousands of them), kept apart from the step's own.
#[derive(Default, Clone, Copy)]
struct Opened {
    links: u64,
    allocations: u64,
}

impl Links {
    const KEEP: usize = msgs::grid::LINKED_TILES;

    fn get(&mut self, bus: &RunBus, scenario: &msgs::Scenario, tile: TileId) -> Result<&Link> {
        match self.0.iter().position(|(t, _)| *t == tile) {
            // most recently used first; nothing moves when it is first already
            Some(i) => self.0[..=i].rotate_right(1),
            None => {
                let link = self.open(bus, scenario, tile)?;
                self.0.insert(0, (tile, link));
                self.close_oldest();
            }
        }
        Ok(&self.0[0].1)
    }

    fn open(&mut self, bus: &RunBus, scenario: &msgs::Scenario, tile: TileId) -> Result<Link> {
        let (link, n) = msgs::alloc::counted(|| Link::open(bus, scenario, tile));
        let link = link?;
        self.1.links += 1;
        self.1.allocations += n;
        Ok(link)
    }

    fn has(&self, tile: TileId) -> bool {
        self.0.iter().any(|(t, _)| *t == tile)
    }

    /// Open the ports to `tile` before they are needed: right after the link in use, so
    /// that the oldest link goes when all are taken. (As the oldest itself, it would go
    /// again at the next opening: by a corner, with all nine links taken, two tiles ahead
    /// would be closed and reopened in turn.)
    fn open_ahead(&mut self, bus: &RunBus, scenario: &msgs::Scenario, tile: TileId) -> Result<()> {
        let link = (tile, self.open(bus, scenario, tile)?);
        self.0.insert(self.0.len().min(1), link);
        self.close_oldest();
        Ok(())
    }

    /// Close the links past the last [`Links::KEEP`]; what closing them allocates (iceoryx2
    /// names the files it removes) counts with the openings, not with the steps.
    fn close_oldest(&mut self) {
        let ((), n) = msgs::alloc::counted(|| self.0.truncate(Self::KEEP));
        self.1.allocations += n;
    }
}

impl Link {
    fn open(bus: &RunBus, scenario: &msgs::Scenario, tile: TileId) -> Result<Link> {
        let client = bus.client(&service::tile_requests(scenario, tile)).with_context(|| format!("client of tile {tile}"))?;
        let event = bus.notifier(&service::tile_event(tile)).with_context(|| format!("notifier of tile {tile}"))?;
        Ok(Link { client, event })
    }
}
