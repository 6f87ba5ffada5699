//! The multi-process run's supervisor: the step clock, the handshake, merging step reports
//! into the run folder, and replacing agents that die. It never computes pheromones or
//! decisions.
//!
//! ```text
//!            every role ready                      last step recorded
//! Handshake ─────────────────▶ Running ───────────────────────────────▶ done (Shutdown)
//!                               │   ▲
//!      a place agent dies       │   │ every replacement ready: Rollback{epoch, frozen}
//!                               ▼   │
//!                  Recovering { frozen, replacing }   (another death joins it: epoch + 1)
//! ```
//!
//! A UAV that dies does not change the phase: it is located and restarted while the clock
//! runs ([`Supervisor::on_death`], [`Supervisor::answer_located`]). Each method below
//! handles one kind of event; [`Supervisor::on_wake`] calls them in a fixed order.

use crate::runtime::children::{proc_stats, role_name, Children, Launcher};
use crate::runtime::cleanup::{Ended, Rounds};
use crate::runtime::multi::MultiOptions;
use crate::runtime::record::{merge, Recorder};
use crate::runtime::run::progress_bar;
use crate::runtime::view::ViewPublisher;
use crate::runtime::world::start_states;
use crate::runtime::RunOptions;
use crate::schema::{self, Fault, FaultLine};
use anyhow::{anyhow, bail, Context, Result};
use msgs::ipc::{self, Bus, Flow, Notifier, Publisher, Request, RunBus, Server, Subscriber, WaitStats, Waiter, Wake};
use msgs::{service, Control, Hello, Role, RunConfig, StepReport, TileCheckpoint, TileId, ToOrchestrator, UavState};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Where the run is.
enum Phase {
    /// Agents are starting: each hello is answered with the configuration; the clock starts
    /// once every role has said `ready`.
    Handshake,
    /// The clock runs.
    Running,
    /// Place agents or gateways are being replaced; the run is frozen at `frozen`, the
    /// last recorded step, which every agent rolls back to once every replacement is ready.
    Recovering { frozen: u32, replacing: BTreeMap<Role, PlaceRestart> },
}

/// A place agent or a gateway being replaced.
struct PlaceRestart {
    died: Instant,
    ready: bool,
}

/// A UAV being restarted.
struct Restart {
    died: Instant,
    /// The replacement's hello, answered once the UAV is located.
    hello: Option<Request<RunConfig>>,
    located: Option<(u32, UavState)>,
    /// When `Locate` was last published for it (asked again every second until answered).
    asked: Instant,
}

/// Who a control message wakes.
#[derive(Clone, Copy)]
enum Audience {
    Tiles,
    All,
}

/// The orchestrator's ports.
struct Ports {
    config: Server<Hello, RunConfig>,
    control: Publisher<Control>,
    reports: Subscriber<ToOrchestrator>,
    tile_events: Vec<Notifier>,
    uav_events: Vec<Notifier>,
}

/// Figures of the run, for `summary.json`'s `"runtime"`.
#[derive(Default)]
struct Tally {
    dropped: u32,
    /// The tiles' own counters, as of the last merged step.
    agent_dropped: u32,
    messages: u64,
    place_wakeups: u64,
    healed: u64,
    stale: u64,
    chaos_kills: u32,
    /// When the last chaos kill was sent, and how long each death took to be noticed.
    killed_at: Option<Instant>,
    detections: Vec<f64>,
    recoveries: Vec<f64>,
    lost: BTreeSet<u16>,
    /// Each gateway's latest figures.
    gateways: BTreeMap<u16, msgs::GatewayStats>,
}

pub struct Supervisor<'a> {
    o: &'a RunOptions,
    m: &'a MultiOptions,
    children: &'a mut Children,
    launcher: Launcher,
    bus: RunBus,
    ports: Ports,
    rec: Recorder,
    run_cfg: RunConfig,
    tiles: Vec<TileId>,
    by_tile: HashMap<TileId, usize>,
    roles: Vec<Role>,
    phase: Phase,
    hello: BTreeMap<Role, u32>,
    ready: BTreeSet<Role>,
    restarting: BTreeMap<u16, Restart>,
    /// The answer each restarted UAV's process (by pid) got: a hello it sends again, because
    /// the answer crossed its resent hello, gets the same (`ipc::fetch_config` resends after
    /// 500 ms), never the start-of-run configuration.
    resumed: BTreeMap<u16, (u32, RunConfig)>,
    /// Each tile's state after the last recorded step: what its replacement starts from.
    checkpoints: HashMap<TileId, TileCheckpoint>,
    epoch: u32,
    /// The next step to record, and the reports received for it and later ones.
    next: u32,
    pending: BTreeMap<u32, Vec<StepReport>>,
    /// The last `RunUntil` published.
    published: u32,
    /// The last step each tile has reported (this epoch).
    reached: HashMap<TileId, u32>,
    begin: Instant,
    started: Option<Instant>,
    last_progress: Instant,
    chaos_state: u64,
    tally: Tally,
    stats: WaitStats,
    pb: indicatif::ProgressBar,
    /// Frames for `orchestrator watch` (never blocks, never changes the run).
    view: ViewPublisher,
    /// The run's secret: a hello without it is not from an agent of this run.
    token: u64,
    /// Per role: the step of its last death and how many deaths at that step.
    deaths: HashMap<Role, (u32, u32)>,
    /// iceoryx2's dead-node cleanup in every host's namespace, in rounds on a thread of
    /// its own; a replacement starts once a round that began after the death came back.
    cleanup: Rounds<usize>,
    /// Dead agents whose replacement waits for its cleanup round, in the order they died.
    deferred: Vec<Deferred>,
    /// When the clock was last repeated for UAVs that wait for a replacement.
    clock_repeated: Option<Instant>,
}

/// A death whose replacement waits for the dead-node cleanup round `round`.
struct Deferred {
    role: Role,
    pid: u32,
    status: String,
    round: u64,
    died: Instant,
    /// The step being recorded when it died.
    step: u32,
}

/// iceoryx2's dead-node cleanup of run `run` in each of its `hosts` namespaces, as rounds.
/// `SWARM_CLEANUP_DELAY_MS` (fault injection, for tests): every round takes at least that
/// long, as on a machine too loaded to give the cleanup its time.
fn cleanup_rounds(run: &str, hosts: u16) -> Result<Rounds<usize>> {
    let cfgs: Vec<_> = (0..hosts).filter_map(|h| ipc::run_config_on(run, h).ok()).collect();
    let delay = match std::env::var(CLEANUP_DELAY_VAR) {
        Ok(v) => Duration::from_millis(v.parse().map_err(|e| anyhow!("{CLEANUP_DELAY_VAR}={v:?}: not a number of milliseconds ({e})"))?),
        Err(_) => Duration::ZERO,
    };
    Ok(Rounds::new(move || {
        let t = Instant::now();
        // the replacements wait for it, and the agents of a busy run would take most of its
        // time slices: ahead of them where allowed (as root), at their share otherwise
        ipc::raise_this_thread(CLEANUP_NICE);
        let n = cfgs.iter().map(ipc::cleanup_dead_in).sum::<usize>();
        std::thread::sleep(delay.saturating_sub(t.elapsed()));
        n
    }))
}

/// See [`cleanup_rounds`].
pub const CLEANUP_DELAY_VAR: &str = "SWARM_CLEANUP_DELAY_MS";

/// Deaths of one agent while the run stays at one step, before the run gives up.
const MAX_DEATHS_AT_ONE_STEP: u32 = 5;

/// How long the supervisor stands still for iceoryx2's dead-node cleanup after a death (it
/// takes milliseconds; under load with dozens of dead nodes, seconds). Longer, and the
/// replacement waits for the round on the supervisor's ticks instead.
const CLEANUP_WAIT: Duration = Duration::from_millis(500);

/// How often the clock is repeated while agents are replaced (a UAV's query timeout is 5 s).
const CLOCK_REPEAT: Duration = Duration::from_secs(1);

/// The nice value of the cleanup's thread, where the process may lower it.
const CLEANUP_NICE: i32 = -10;

/// How long a replacement waits for a cleanup round that does not come back (a hang inside
/// iceoryx2) before it starts without it.
const CLEANUP_GIVE_UP: Duration = Duration::from_secs(60);

impl<'a> Supervisor<'a> {
    /// Open the orchestrator's ports, start the agents (unless a launch script does) and
    /// write step 0.
    pub fn start(o: &'a RunOptions, m: &'a MultiOptions, children: &'a mut Children) -> Result<(Supervisor<'a>, Waiter)> {
        let tiles: Vec<TileId> = o.tiling.tiles().collect();
        let n_uavs = o.scenario.n_uavs();
        let begin = Instant::now();
        let run_cfg = RunConfig {
            scenario: o.scenario.clone(),
            tiling: o.tiling.clone(),
            steps: o.steps,
            dump_steps: o.dump_steps.clone(),
            lookahead: o.lookahead,
            resume: None,
            orchestrator_pid: std::process::id(),
            epoch: 0,
            tile_resume: None,
            checkpoints: m.restart_places,
            lose_at: o.lose_at,
            lose_uavs: o.lose_uavs.clone(),
            hosts: m.hosts.hosts,
            sched: m.sched,
        };
        let bus = Bus::new_on(&o.run_name, "orchestrator", 0)
            .with_context(|| format!("creating the node of run {}", o.run_name))?
            .for_run(&run_cfg);
        let ports = Ports {
            config: bus.server(&service::config_served(&run_cfg)).context("creating the config service")?,
            control: bus.publisher(&service::control()).context("control publisher")?,
            reports: bus.subscriber(&service::reports(&o.scenario, &o.tiling)).context("reports subscriber")?,
            tile_events: tiles
                .iter()
                .map(|&t| bus.notifier(&service::tile_event(t)))
                .collect::<Result<_, _>>()
                .context("tile notifiers")?,
            uav_events: (0..n_uavs as u16)
                .map(|k| bus.notifier(&service::uav_event(k)))
                .collect::<Result<_, _>>()
                .context("uav notifiers")?,
        };
        let waiter = Waiter::new(vec![bus.listener(&service::orchestrator_event()).context("orchestrator listener")?], ipc::AGENT_TICK)?;
        info!(ms = begin.elapsed().as_millis() as u64, "start-up: the orchestrator's services are up");
        // The gateways first: every agent of another host reaches the orchestrator through its own.
        let plan = run_cfg.plan();
        let mut roles: Vec<Role> = if plan.is_multi_host() { (0..plan.hosts()).map(Role::Gateway).collect() } else { Vec::new() };
        roles.extend(tiles.iter().map(|&t| Role::Place(t)));
        roles.extend((0..n_uavs as u16).map(Role::Uav));
        // Replacements are started from here even when a launch script started the originals.
        let bin = crate::runtime::children::bin_dir(o)?;
        // A launcher that starts the agents itself hands them and us the same token.
        let token = match ipc::run_token() {
            0 => ipc::new_run_token(),
            t => t,
        };
        let launcher = Launcher {
            bin,
            run: o.run_name.clone(),
            token,
            router: router_endpoint(&m.hosts)?,
            netns: m.hosts.netns.clone(),
            plan: plan.is_multi_host().then_some(plan),
        };
        if m.spawn {
            for &role in &roles {
                children.spawn(role, launcher.cmd(role)?)?;
            }
            info!(agents = roles.len(), ms = begin.elapsed().as_millis() as u64, "start-up: agents spawned");
        }
        let hosts = launcher.plan.as_ref().map_or(1, |p| p.hosts());
        let mut rec = Recorder::create(&o.out, &o.scenario, &start_states(&o.scenario))?;
        rec.plan_loss(o.lose_at, &o.lose_uavs);
        let view = ViewPublisher::new(&bus, o, &roles);
        let sup = Supervisor {
            token,
            deaths: HashMap::new(),
            view,
            by_tile: tiles.iter().enumerate().map(|(i, t)| (*t, i)).collect(),
            tiles,
            roles,
            launcher,
            bus,
            ports,
            rec,
            run_cfg,
            phase: Phase::Handshake,
            hello: BTreeMap::new(),
            ready: BTreeSet::new(),
            restarting: BTreeMap::new(),
            resumed: BTreeMap::new(),
            checkpoints: HashMap::new(),
            epoch: 0,
            next: 1,
            pending: BTreeMap::new(),
            published: 0,
            reached: HashMap::new(),
            begin,
            started: None,
            last_progress: Instant::now(),
            chaos_state: m.chaos_seed ^ 0x9e37_79b9_7f4a_7c15,
            cleanup: cleanup_rounds(&o.run_name, hosts)?,
            deferred: Vec::new(),
            clock_repeated: None,
            tally: Tally::default(),
            stats: WaitStats::default(),
            pb: progress_bar(o.progress, o.steps),
            o,
            m,
            children,
        };
        Ok((sup, waiter))
    }

    /// Run to the end: the finished run's summary, or an error naming what went wrong.
    pub fn run(mut self, mut waiter: Waiter) -> Result<schema::Summary> {
        let end = waiter.run(|wake, stats| {
            self.stats = *stats;
            self.on_wake(wake)
        })?;
        if end == Wake::Terminate {
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!("interrupted at step {}; the run folder holds steps 1..{}", self.next, self.next - 1);
        }
        self.finish()
    }

    /// Everything one wake-up can move on, in order.
    fn on_wake(&mut self, wake: Wake) -> Result<Flow> {
        let before = (self.hello.len(), self.ready.len());
        self.on_hellos()?;
        if matches!(self.phase, Phase::Handshake) && (self.hello.len(), self.ready.len()) != before {
            // the handshake's deadline counts from the last agent that moved it on
            self.last_progress = Instant::now();
            if self.hello.len() == self.roles.len() && before.0 < self.roles.len() {
                info!(agents = self.roles.len(), ms = self.begin.elapsed().as_millis() as u64, "start-up: every agent said hello");
            }
        }
        if matches!(self.phase, Phase::Handshake) && self.ready.len() == self.roles.len() {
            self.start_clock()?;
        }
        self.on_reports()?;
        self.record_complete_steps()?;
        self.ask_locate_again()?;
        self.finish_recovery()?;
        self.answer_located()?;
        if self.next > self.o.steps && !matches!(self.phase, Phase::Recovering { .. }) {
            return Ok(Flow::Stop);
        }
        self.advance_clock()?;
        if wake == Wake::Tick {
            self.on_tick()?;
            self.view.publish_health(self.next - 1, &self.hello, &self.busy(), &self.tally.lost);
        }
        Ok(Flow::Continue)
    }

    /// Publish `c` on the control service and wake its audience.
    fn broadcast(&self, c: Control, to: Audience) -> Result<()> {
        self.ports.control.send(self.bus.run, &c)?;
        match to {
            Audience::Tiles => self.ports.tile_events.iter().for_each(ipc::notify),
            Audience::All => self.ports.tile_events.iter().chain(&self.ports.uav_events).for_each(ipc::notify),
        }
        Ok(())
    }

    /// Answer a hello. One whose agent let it go (it died, or sent its hello again because
    /// the answer was slow) needs no answer.
    fn respond(&self, active: &Request<RunConfig>, cfg: &RunConfig) -> Result<()> {
        if !active.is_connected() {
            return Ok(());
        }
        if let Err(e) = active.respond(self.bus.run, cfg) {
            warn!(%e, "a hello could not be answered; its agent asks again or times out");
        }
        Ok(())
    }

    /// Hellos: hand out the configuration; note who is ready.
    fn on_hellos(&mut self) -> Result<()> {
        while let Some((hello, active)) = self.ports.config.receive(self.bus.run).map_err(|e| anyhow!("config service: {e}"))? {
            let h = match hello {
                Ok(h) => h,
                Err(e) => {
                    self.tally.dropped += 1;
                    warn!(%e, "dropped a hello");
                    continue;
                }
            };
            if h.token != self.token {
                // Not started by this run's launcher: ignored (it gives up after its
                // connect timeout) and counted.
                self.tally.dropped += 1;
                warn!(role = ?h.role, pid = h.pid, "hello without this run's token ignored");
                continue;
            }
            let known = self.roles.contains(&h.role);
            let taken = !h.ready && self.hello.get(&h.role).is_some_and(|&p| p != h.pid) && !self.being_replaced(h.role);
            if taken {
                // One agent per role: the one that said hello first keeps it.
                self.tally.dropped += 1;
                warn!(role = %role_name(h.role), pid = h.pid, "a second agent for a role that has one; ignored");
                continue;
            }
            match h.role {
                role @ (Role::Place(_) | Role::Gateway(_)) if self.replacing_role(role) => self.replacement_hello(role, h, &active)?,
                _ if known && h.ready => {
                    if self.hello.get(&h.role) == Some(&h.pid) {
                        self.ready.insert(h.role);
                    } else {
                        self.tally.dropped += 1;
                        warn!(role = %role_name(h.role), pid = h.pid, "ready from an agent that did not say hello");
                    }
                }
                Role::Uav(k) if self.restarting.contains_key(&k) => {
                    self.hello.insert(h.role, h.pid);
                    self.restarting.get_mut(&k).expect("checked").hello = Some(active);
                    write_agents(&self.o.out, &self.hello)?;
                }
                Role::Uav(k) if self.resumed.get(&k).is_some_and(|(pid, _)| *pid == h.pid) => {
                    let cfg = self.resumed[&k].1.clone();
                    self.respond(&active, &cfg)?;
                }
                _ if known => {
                    self.respond(&active, &self.run_cfg)?;
                    self.hello.insert(h.role, h.pid);
                }
                _ => {
                    // Answer anyway: the agent checks its role against the run and exits
                    // with an error that says why.
                    self.respond(&active, &self.run_cfg)?;
                    self.tally.dropped += 1;
                    warn!(role = ?h.role, "hello from an agent this run does not have");
                }
            }
        }
        Ok(())
    }

    /// The agents being replaced right now (for the live view).
    fn busy(&self) -> Vec<Role> {
        let mut v: Vec<Role> = self.restarting.keys().map(|&k| Role::Uav(k)).collect();
        v.extend(self.deferred.iter().map(|d| d.role));
        if let Phase::Recovering { replacing, .. } = &self.phase {
            v.extend(replacing.keys().copied());
        }
        v
    }

    /// Whether a new agent for `role` is expected (a restart or a replacement under way).
    fn being_replaced(&self, role: Role) -> bool {
        match role {
            Role::Uav(k) => self.restarting.contains_key(&k),
            r => self.replacing_role(r),
        }
    }

    fn replacing_role(&self, r: Role) -> bool {
        matches!(&self.phase, Phase::Recovering { replacing, .. } if replacing.contains_key(&r))
    }

    /// A replacement place agent: its first hello gets the kept checkpoint and the new
    /// epoch; its `ready` counts towards the roll-back.
    fn replacement_hello(&mut self, role: Role, h: Hello, active: &Request<RunConfig>) -> Result<()> {
        let Phase::Recovering { frozen, replacing } = &mut self.phase else { unreachable!("checked by replacing_role()") };
        if h.ready {
            replacing.get_mut(&role).expect("checked").ready = true;
            return Ok(());
        }
        let tile_resume = match role {
            Role::Place(t) => (*frozen > 0).then(|| self.checkpoints[&t].clone()),
            _ => None,
        };
        self.hello.insert(h.role, h.pid);
        write_agents(&self.o.out, &self.hello)?;
        let cfg = RunConfig { epoch: self.epoch, tile_resume, ..self.run_cfg.clone() };
        self.respond(active, &cfg)
    }

    /// Every agent is ready: the clock starts, so no message is sent before its receivers exist.
    fn start_clock(&mut self) -> Result<()> {
        write_agents(&self.o.out, &self.hello)?;
        self.published = self.o.steps.min(self.o.lookahead);
        self.broadcast(Control::RunUntil(self.published), Audience::All)?;
        self.phase = Phase::Running;
        self.started = Some(Instant::now());
        self.last_progress = Instant::now();
        info!(agents = self.roles.len(), ms = self.begin.elapsed().as_millis() as u64, "start-up: every agent ready; clock started");
        Ok(())
    }

    /// Step reports (and `Located` answers) from the place agents.
    fn on_reports(&mut self) -> Result<()> {
        let mut got: Vec<Result<ToOrchestrator, _>> = Vec::new();
        self.ports.reports.drain(self.bus.run, &mut got)?;
        let recovering = matches!(self.phase, Phase::Recovering { .. });
        for r in got {
            match r {
                // During a recovery the answer is of the old epoch: the UAV resumes from
                // the checkpoints instead (finish_recovery).
                Ok(ToOrchestrator::Located { uav, step, state }) if !recovering => {
                    if let Some(r) = self.restarting.get_mut(&uav) {
                        r.located = Some((step, state));
                    }
                }
                Ok(ToOrchestrator::Located { .. }) => {}
                Ok(ToOrchestrator::Gateway(g)) => {
                    self.tally.gateways.insert(g.host, g);
                }
                Ok(ToOrchestrator::Step { epoch, .. }) if epoch != self.epoch || recovering => self.tally.stale += 1,
                // a step redone after a roll-back to the last checkpoint, recorded already
                Ok(ToOrchestrator::Step { report: r, .. }) if r.step < self.next && self.by_tile.contains_key(&r.tile) => {
                    let reached = self.reached.entry(r.tile).or_default();
                    *reached = (*reached).max(r.step);
                    self.tally.stale += 1;
                }
                Ok(ToOrchestrator::Step { report: r, .. })
                    if r.step >= self.next && r.step <= self.o.steps && self.by_tile.contains_key(&r.tile) =>
                {
                    let reached = self.reached.entry(r.tile).or_default();
                    *reached = (*reached).max(r.step);
                    let v = self.pending.entry(r.step).or_default();
                    if v.iter().any(|x| x.tile == r.tile) {
                        self.tally.dropped += 1;
                        warn!(step = r.step, tile = %r.tile, "duplicate report dropped");
                    } else {
                        v.push(*r);
                    }
                }
                Ok(ToOrchestrator::Step { report: r, .. }) => {
                    self.tally.dropped += 1;
                    warn!(step = r.step, tile = %r.tile, "report for no pending step dropped");
                }
                Err(e) => {
                    self.tally.dropped += 1;
                    warn!(%e, "dropped a report");
                }
            }
        }
        Ok(())
    }

    /// Merge every step all tiles have reported into the run folder, in order.
    fn record_complete_steps(&mut self) -> Result<()> {
        while self.pending.get(&self.next).is_some_and(|v| v.len() == self.tiles.len()) {
            let mut v = self.pending.remove(&self.next).expect("checked");
            for r in &mut v {
                if let Some(cp) = r.checkpoint.take() {
                    self.checkpoints.insert(r.tile, cp);
                }
            }
            v.sort_by_key(|r| self.by_tile[&r.tile]);
            self.tally.agent_dropped = v.iter().map(|r| r.dropped).sum();
            self.tally.messages = v.iter().map(|r| r.messages).sum();
            self.tally.place_wakeups = v.iter().map(|r| r.wakeups).sum();
            self.tally.healed = v.iter().map(|r| r.healed as u64).sum();
            let record = merge(self.next, v, &self.o.tiling, &self.o.scenario);
            self.rec.step(&record)?;
            self.view.publish_step(&record, &self.checkpoints, &self.hello, &self.busy(), &self.tally.lost);
            self.chaos_kill();
            self.next += 1;
            self.last_progress = Instant::now();
            if self.next.is_multiple_of(64) {
                self.pb.set_position(self.next as u64);
            }
        }
        Ok(())
    }

    /// `--chaos-every N`: after recording a multiple of N (not the last step), with no
    /// recovery under way, SIGKILL one child chosen by an LCG of the chaos seed.
    fn chaos_kill(&mut self) {
        let (every, next) = (self.m.chaos_every, self.next);
        let calm = matches!(self.phase, Phase::Running) && self.restarting.is_empty();
        if every == 0 || !next.is_multiple_of(every) || next >= self.o.steps || !calm {
            return;
        }
        self.chaos_state = self.chaos_state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let i = ((self.chaos_state >> 33) as usize) % self.children.list.len().max(1);
        if let Some((role, c)) = self.children.list.get_mut(i) {
            info!(victim = %role_name(*role), pid = c.id(), step = next, "chaos: SIGKILL");
            let _ = c.kill();
            self.tally.chaos_kills += 1;
            self.tally.killed_at = Some(Instant::now());
        }
    }

    /// A place agent always knows where a UAV is (the one that expects its next query,
    /// also after the last step); a `Locate` lost to a full control buffer is asked again.
    fn ask_locate_again(&mut self) -> Result<()> {
        if matches!(self.phase, Phase::Recovering { .. }) {
            return Ok(()); // the checkpoints will say (finish_recovery)
        }
        let again: Vec<u16> = self
            .restarting
            .iter()
            .filter(|(_, r)| r.located.is_none() && r.asked.elapsed() > Duration::from_secs(1))
            .map(|(k, _)| *k)
            .collect();
        for k in again {
            self.broadcast(Control::Locate(k), Audience::Tiles)?;
            self.restarting.get_mut(&k).expect("listed").asked = Instant::now();
        }
        Ok(())
    }

    /// Restarting UAVs: answer the replacement's hello once a place agent has said where
    /// it resumes.
    fn answer_located(&mut self) -> Result<()> {
        if matches!(self.phase, Phase::Recovering { .. }) {
            return Ok(());
        }
        let done: Vec<u16> = self.restarting.iter().filter(|(_, r)| r.hello.is_some() && r.located.is_some()).map(|(k, _)| *k).collect();
        for k in done {
            let r = self.restarting.remove(&k).expect("listed");
            let resume = r.located.expect("filtered");
            let cfg = RunConfig { resume: Some(resume), epoch: self.epoch, ..self.run_cfg.clone() };
            self.respond(r.hello.as_ref().expect("filtered"), &cfg)?;
            let ms = r.died.elapsed().as_secs_f64() * 1e3;
            self.tally.recoveries.push(ms);
            let pid = self.hello.get(&Role::Uav(k));
            if let Some(&p) = pid {
                self.resumed.insert(k, (p, cfg));
            }
            let event = Fault::AgentRestarted { pid: pid.copied(), recovery_ms: ms, resume_step: resume.0, step: self.next };
            self.rec.note_event(&FaultLine { agent: format!("uav {k}"), epoch: None, event })?;
            info!(uav = k, resume_step = resume.0, ms, "uav restarted");
        }
        Ok(())
    }

    /// Once every replacement is ready, everyone rolls back to the last recorded step.
    fn finish_recovery(&mut self) -> Result<()> {
        let Phase::Recovering { frozen, replacing } = &self.phase else { return Ok(()) };
        if !replacing.values().all(|r| r.ready) {
            return Ok(());
        }
        let frozen = *frozen;
        let Phase::Recovering { replacing, .. } = std::mem::replace(&mut self.phase, Phase::Running) else { unreachable!() };
        self.broadcast(Control::Rollback { epoch: self.epoch, step: frozen }, Audience::All)?;
        // A replacement knows the clock only from what it receives: the control history (one
        // sample) may hold a `Locate` by now, so say it again.
        self.broadcast(Control::RunUntil(self.published), Audience::Tiles)?;
        // A UAV restarting meanwhile resumes where the roll-back puts it: its state after
        // `frozen`, from the checkpoints (whatever a place agent said before is of the old
        // epoch). Its hello is answered now that the roll-back is published.
        let after = self.states_after(frozen);
        for (k, r) in self.restarting.iter_mut() {
            r.located = after.get(k).map(|s| (frozen + 1, *s));
        }
        for (role, r) in replacing {
            let ms = r.died.elapsed().as_secs_f64() * 1e3;
            self.tally.recoveries.push(ms);
            let pid = self.hello.get(&role);
            let event = Fault::AgentRestarted { pid: pid.copied(), recovery_ms: ms, resume_step: frozen + 1, step: self.next };
            self.rec.note_event(&FaultLine { agent: role_label(role), epoch: Some(self.epoch), event })?;
            info!(agent = %role_name(role), epoch = self.epoch, step = frozen, ms, "replaced; rolled back");
        }
        self.last_progress = Instant::now();
        Ok(())
    }

    /// The step of the kept checkpoints (every tile's is of the same step: they come with
    /// the reports of one step, merged together), or 0 before the first.
    fn checkpoint_step(&self) -> u32 {
        let step = self.checkpoints.values().map(|c| c.step).max().unwrap_or(0);
        debug_assert!(self.checkpoints.values().all(|c| c.step == step), "the checkpoints are of one step");
        step
    }

    /// Every UAV's state after step `r`, the last recorded one: the start states, or the
    /// `expected` of the tiles' checkpoints of `r`.
    fn states_after(&self, r: u32) -> HashMap<u16, UavState> {
        if r == 0 {
            return start_states(&self.o.scenario).into_iter().map(|u| (u.uav, u)).collect();
        }
        self.checkpoints.values().filter(|cp| cp.step == r).flat_map(|cp| cp.expected.iter().map(|u| (u.uav, *u))).collect()
    }

    /// Open the clock up to `lookahead` steps past the last recorded one, half a lookahead
    /// at a time (or to the end).
    fn advance_clock(&mut self) -> Result<()> {
        if self.started.is_none() {
            return Ok(());
        }
        let want = self.o.steps.min(self.next - 1 + self.o.lookahead);
        if want > self.published && (want - self.published >= (self.o.lookahead / 2).max(1) || want == self.o.steps) {
            let old = std::mem::replace(&mut self.published, want);
            self.ports.control.send(self.bus.run, &Control::RunUntil(want))?;
            // Wake only the tiles that have reached the old limit: a tile reads the clock
            // after it publishes its report (with a fence between), and we read the reports
            // after publishing the clock, so a tile we do not see at the limit sees the new
            // one itself when it gets there.
            std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
            self.on_reports()?;
            for (i, t) in self.tiles.iter().enumerate() {
                if self.reached.get(t).is_some_and(|&r| r >= old) {
                    ipc::notify(&self.ports.tile_events[i]);
                }
            }
        }
        Ok(())
    }

    /// Supervision: deaths, a handshake that does not complete, a run that makes no progress.
    fn on_tick(&mut self) -> Result<()> {
        while let Some((role, pid, status)) = self.next_death() {
            self.on_death(role, pid, status)?;
        }
        self.replace_deferred()?;
        self.repeat_clock()?;
        // A slow start is not a failure: dead agents are noticed by their pids above, so the
        // handshake fails only when no agent has moved it on for the whole timeout.
        if matches!(self.phase, Phase::Handshake) && self.last_progress.elapsed() > self.m.handshake_timeout {
            let missing: Vec<String> = self.roles.iter().filter(|r| !self.ready.contains(r)).map(|r| role_name(*r)).collect();
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!(
                "the start-up made no progress for {:?} ({} of {} agents ready); not ready: {}",
                self.m.handshake_timeout,
                self.ready.len(),
                self.roles.len(),
                missing.join(", ")
            );
        }
        if self.started.is_some() && self.last_progress.elapsed() > self.m.stall_timeout {
            let have: Vec<TileId> = self.pending.get(&self.next).map(|v| v.iter().map(|r| r.tile).collect()).unwrap_or_default();
            let missing: Vec<String> = self.tiles.iter().filter(|t| !have.contains(t)).map(|t| t.to_string()).collect();
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!("no progress for {:?} at step {}: no report yet from tiles {}", self.m.stall_timeout, self.next, missing.join(", "));
        }
        Ok(())
    }

    /// A child that exited, or (agents started by a launch script) an agent whose process
    /// is gone or a zombie its launcher has not reaped yet.
    fn next_death(&mut self) -> Option<(Role, u32, String)> {
        if let Some((r, p, st)) = self.children.first_exited() {
            return Some((r, p, st.to_string()));
        }
        if self.m.spawn {
            return None;
        }
        self.hello
            .iter()
            .filter(|(role, _)| !self.children.list.iter().any(|(r, _)| r == *role))
            .filter(|(role, _)| match role {
                Role::Uav(k) => !self.restarting.contains_key(k) && !self.tally.lost.contains(k),
                r => !self.replacing_role(**r),
            })
            .filter(|(role, _)| !self.deferred.iter().any(|d| d.role == **role))
            // gone, or a zombie nobody has reaped yet
            .find(|(_, pid)| !ipc::process_alive(**pid))
            .map(|(r, p)| (*r, *p, "gone".to_string()))
    }

    fn on_death(&mut self, role: Role, pid: u32, status: String) -> Result<()> {
        if let Some(k) = self.tally.killed_at.take() {
            self.tally.detections.push(k.elapsed().as_secs_f64() * 1e3);
        }
        let next = self.next;
        // A replacement that dies again and again before the run moves on (it cannot open
        // its ports, say) would be restarted for ever: give up, saying why.
        let d = self.deaths.entry(role).or_insert((next, 0));
        *d = if d.0 == next { (next, d.1 + 1) } else { (next, 1) };
        let deaths = *d;
        if deaths.1 > MAX_DEATHS_AT_ONE_STEP {
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!(
                "{} died {} times at step {next} (last: pid {pid}, {status}); giving up; the run folder holds steps 1..{}",
                role_name(role),
                deaths.1,
                next - 1
            );
        }
        // What the dead node left (ports in every service it used) goes before a replacement
        // opens the same services (no process scans for dead nodes itself): by a cleanup
        // round that starts after the death. The supervisor waits for it a little; a slow
        // round (dozens of dead nodes on a loaded machine) is waited for on the ticks, and the
        // replacement starts when it is back ([`Supervisor::replace_deferred`]).
        let (round, died) = (self.cleanup.want(), Instant::now());
        if self.deferred.is_empty() && self.cleanup.wait(round, CLEANUP_WAIT) {
            self.note_cleanups();
            return self.replace(role, pid, status, (died, next));
        }
        info!(agent = %role_name(role), round, "the dead-node cleanup is still running; the replacement waits for it");
        self.deferred.push(Deferred { role, pid, status, round, died, step: next });
        Ok(())
    }

    /// Start the replacements whose cleanup round came back, in the order their agents died
    /// (or, after [`CLEANUP_GIVE_UP`], without it). While some wait, the run is not stalled.
    fn replace_deferred(&mut self) -> Result<()> {
        if self.deferred.is_empty() {
            return Ok(());
        }
        self.cleanup.poll();
        self.note_cleanups();
        self.last_progress = Instant::now();
        let cleanup = &self.cleanup;
        let (ready, waiting): (Vec<_>, Vec<_>) =
            std::mem::take(&mut self.deferred).into_iter().partition(|d| cleanup.done(d.round) || d.died.elapsed() > CLEANUP_GIVE_UP);
        self.deferred = waiting;
        for d in ready {
            if !self.cleanup.done(d.round) {
                warn!(agent = %role_name(d.role), limit = ?CLEANUP_GIVE_UP, "the dead-node cleanup did not come back; replacing without it");
            }
            self.replace(d.role, d.pid, d.status, (d.died, d.step))?;
        }
        Ok(())
    }

    /// While UAVs are being restarted (or wait for their cleanup), the swarm waits for them:
    /// repeat the clock once a second so that a UAV whose query waits counts that as the run
    /// going on, not as a lost window (its query timeout counts from the last clock message).
    /// The UAVs read it on their ticks; nothing is woken for it.
    fn repeat_clock(&mut self) -> Result<()> {
        let replacing = !self.deferred.is_empty() || !self.restarting.is_empty();
        if self.started.is_none() || !replacing || matches!(self.phase, Phase::Recovering { .. }) {
            return Ok(());
        }
        if self.clock_repeated.is_some_and(|t| t.elapsed() < CLOCK_REPEAT) {
            return Ok(());
        }
        self.clock_repeated = Some(Instant::now());
        self.ports.control.send(self.bus.run, &Control::RunUntil(self.published))?;
        Ok(())
    }

    /// Log what the cleanup rounds that came back removed.
    fn note_cleanups(&mut self) {
        for (ended, took) in self.cleanup.take_ended() {
            let ms = took.as_millis() as u64;
            match ended {
                Ended::Returned(cleaned) => info!(cleaned, ms, "removed what dead nodes left"),
                Ended::Panicked => warn!(ms, "the dead-node cleanup panicked"),
            }
        }
    }

    /// Replace (or, for good, lose) an agent that died at `died`, while step `next` was being
    /// recorded, once what it left is gone.
    fn replace(&mut self, role: Role, pid: u32, status: String, (died, next): (Instant, u32)) -> Result<()> {
        if matches!(self.phase, Phase::Handshake) {
            return self.restart_during_handshake(role, pid, status);
        }
        match role {
            // A planned loss (--lose-uavs) is never replaced.
            Role::Uav(k) if self.m.respawn_uavs && !self.o.lose_uavs.contains(&k) => {
                warn!(uav = k, pid, %status, "uav died; restarting it");
                self.rec.note_event(&FaultLine {
                    agent: format!("uav {k}"),
                    epoch: None,
                    event: Fault::AgentDied { pid, status, step: next },
                })?;
                self.children.spawn(role, self.launcher.cmd(role)?)?;
                self.restarting.insert(k, Restart { died, hello: None, located: None, asked: Instant::now() });
                self.broadcast(Control::Locate(k), Audience::Tiles)
            }
            Role::Uav(k) => {
                warn!(uav = k, pid, %status, "uav died; the swarm carries on without it");
                self.rec.note_event(&FaultLine {
                    agent: format!("uav {k}"),
                    epoch: None,
                    event: Fault::AgentLost { pid, status, step: next },
                })?;
                self.tally.lost.insert(k);
                self.broadcast(Control::Lost(k), Audience::Tiles)
            }
            // A gateway's death loses what was in flight between hosts: the same roll-back.
            Role::Place(_) | Role::Gateway(_) if self.m.restart_places => {
                warn!(agent = %role_name(role), pid, %status, "died; replacing it");
                self.rec.note_event(&FaultLine {
                    agent: role_label(role),
                    epoch: None,
                    event: Fault::AgentDied { pid, status, step: next },
                })?;
                if !matches!(self.phase, Phase::Recovering { .. }) {
                    // roll back to the last checkpoint recorded; what came after is redone
                    // (the steps recorded since, again, and their reports are not written twice)
                    let frozen = self.checkpoint_step();
                    self.phase = Phase::Recovering { frozen, replacing: BTreeMap::new() };
                    self.pending.clear();
                    self.reached.clear();
                }
                self.epoch += 1;
                self.children.spawn(role, self.launcher.cmd(role)?)?;
                if let Phase::Recovering { replacing, .. } = &mut self.phase {
                    replacing.insert(role, PlaceRestart { died, ready: false });
                }
                Ok(())
            }
            Role::Place(_) | Role::Gateway(_) => {
                let _ = self.broadcast(Control::Shutdown, Audience::All);
                bail!("{} (pid {pid}) exited with {status} at step {next}; the run folder holds steps 1..{}", role_name(role), next - 1)
            }
        }
    }

    /// Before the clock starts nothing has happened that a replacement would need: start
    /// the agent again as if for the first time (a UAV that must not be replaced is lost).
    fn restart_during_handshake(&mut self, role: Role, pid: u32, status: String) -> Result<()> {
        self.hello.remove(&role);
        self.ready.remove(&role);
        let replace = match role {
            Role::Uav(k) => self.m.respawn_uavs && !self.o.lose_uavs.contains(&k),
            Role::Place(_) | Role::Gateway(_) => self.m.restart_places,
        };
        if !replace {
            let _ = self.broadcast(Control::Shutdown, Audience::All);
            bail!("{} (pid {pid}) exited with {status} before the run started", role_name(role));
        }
        warn!(agent = %role_name(role), pid, %status, "agent died before the run started; starting it again");
        self.rec.note_event(&FaultLine { agent: role_label(role), epoch: None, event: Fault::AgentDied { pid, status, step: 0 } })?;
        self.children.spawn(role, self.launcher.cmd(role)?)?;
        Ok(())
    }

    /// The last step is recorded: read the agents' figures while they live, end them, write
    /// `summary.json`.
    fn finish(self) -> Result<schema::Summary> {
        let shm = ipc::shm_usage(&self.o.run_name);
        let census = ipc::census(&self.o.run_name);
        let stats: HashMap<Role, (u64, u64)> = self.hello.iter().filter_map(|(role, pid)| Some((*role, proc_stats(*pid)?))).collect();
        let scheds: HashMap<Role, msgs::Sched> = self.hello.iter().filter_map(|(role, pid)| Some((*role, ipc::sched_of(*pid)?))).collect();
        self.broadcast(Control::Shutdown, Audience::All)?;
        self.pb.finish_and_clear();
        let o = self.o;
        let secs = self.started.map(|s| s.elapsed().as_secs_f64()).unwrap_or(0.0);
        let agents: Vec<schema::AgentStats> = self
            .hello
            .iter()
            .map(|(role, pid)| {
                let s = stats.get(role);
                schema::AgentStats {
                    context_switches: s.map(|s| s.1),
                    peak_rss_kib: s.map(|s| s.0),
                    pid: *pid,
                    role: role_name(*role),
                    sched: scheds.get(role).map(|p| p.name().to_string()),
                }
            })
            .collect();
        let switches: u64 = stats.values().map(|s| s.1).sum();
        let t = &self.tally;
        let per_step = |x: f64| x / o.steps.max(1) as f64;
        self.rec.finish(schema::Runtime::MultiProcess(schema::MultiRuntime {
            agent_context_switches_per_step: per_step(switches as f64),
            agents,
            chaos_kills: t.chaos_kills,
            checkpoints: self.m.restart_places,
            detection_ms: t.detections.clone(),
            dropped_messages: t.dropped + t.agent_dropped + t.gateways.values().map(|g| g.dropped as u32).sum::<u32>(),
            healed_wakeups: t.healed + self.stats.healed,
            hosts: self.launcher.plan.as_ref().map(|p| {
                let g = t.gateways.values();
                let sum = |f: fn(&msgs::GatewayStats) -> u64| g.clone().map(f).sum::<u64>() as f64;
                schema::HostsRuntime {
                    batches_per_step: per_step(sum(|s| s.batches_out)),
                    bytes_per_step: per_step(sum(|s| s.bytes_out)),
                    frames_per_step: per_step(sum(|s| s.frames_out)),
                    hop_latency_us: sum(|s| s.hop_us_sum) / sum(|s| s.batches_in).max(1.0),
                    hosts: p.hosts(),
                }
            }),
            lost_uavs: t.lost.iter().copied().collect(),
            messages_per_step: per_step(t.messages as f64),
            mode: "multi-process".into(),
            orchestrator_wakeups_per_step: per_step(self.stats.wakeups as f64),
            place_wakeups_per_step: per_step(t.place_wakeups as f64) / self.tiles.len() as f64,
            processes: (self.roles.len() + 1) as u32,
            recovery_ms: t.recoveries.clone(),
            restarts: t.recoveries.len() as u32,
            sched: self.m.sched.name().to_string(),
            setup_s: self.started.map(|s| (s - self.begin).as_secs_f64()),
            services: census.services,
            ports: census.ports,
            connections: census.connections,
            shm_bytes: shm.1,
            shm_files: shm.0 as u64,
            shm_mapped_bytes: shm.2,
            stale_reports: t.stale,
            steps_per_s: o.steps as f64 / secs.max(1e-9),
            tiles: format!("{}x{}", o.tiles_spec.0, o.tiles_spec.1),
            wall_clock_s: secs,
        }))
    }
}

/// How `events.jsonl` names an agent: `uav K`, `place TX_TY`.
fn role_label(role: Role) -> String {
    match role {
        Role::Uav(k) => format!("uav {k}"),
        Role::Place(t) => format!("place {t}"),
        Role::Gateway(h) => format!("gateway {h}"),
    }
}

/// Host 0's Zenoh endpoint: `--router-addr` and `--router-port`, or a port free now.
fn router_endpoint(h: &crate::runtime::multi::HostOptions) -> Result<String> {
    let port = match h.router_port {
        0 if h.hosts > 1 => std::net::TcpListener::bind((h.router_addr, 0))
            .and_then(|l| l.local_addr())
            .with_context(|| format!("finding a free port on {} for the Zenoh router", h.router_addr))?
            .port(),
        p => p,
    };
    Ok(match h.router_addr {
        std::net::IpAddr::V6(a) => format!("tcp/[{a}]:{port}"),
        a => format!("tcp/{a}:{port}"),
    })
}

fn write_agents(dir: &Path, hello: &BTreeMap<Role, u32>) -> Result<()> {
    let agents = hello
        .iter()
        .map(|(role, &pid)| match role {
            Role::Place(t) => {
                schema::AgentEntry { id: None, kind: schema::AgentKind::Place, pid, tile: Some(format!("{},{}", t.tx, t.ty)) }
            }
            Role::Uav(k) => schema::AgentEntry { id: Some(*k), kind: schema::AgentKind::Uav, pid, tile: None },
            Role::Gateway(h) => schema::AgentEntry { id: Some(*h), kind: schema::AgentKind::Gateway, pid, tile: None },
        })
        .collect();
    let all = schema::Agents { agents, orchestrator: std::process::id() };
    // Written aside and renamed, so that a reader (kill-agent.sh, a test) never sees half a file.
    crate::runtime::record::write_atomically(&dir.join("agents.json"), &schema::pretty(&all))
}
